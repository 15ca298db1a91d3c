//! The hardware bridge: our protocol on one side; on the other, a HEAP-like machine's ROS 2
//! controllers as zenoh-bridge-ros2dds shows them. Arm trajectories go out as
//! control_msgs/FollowJointTrajectory goals (queries on the action's `send_goal`,
//! `get_result` and `cancel_goal` keys, progress from its `feedback` topic), jaw commands as
//! control_msgs/GripperCommand on the gripper's topic; joint states, gripper state, load and
//! LiDAR clouds come back and are republished on our keys (a scan answers with the LiDAR's
//! next cloud and its pose from the joint state). Every key is named in the configuration
//! ([`crate::format::hardware`]).
//!
//! Safety is the simulator's ([`crate::safety`], [`crate::serve::Watchdog`]): every command is
//! checked before anything is sent; the commander lost cancels the running goal (the
//! controller holds); a latched e-stop cancels and refuses everything until resume. Time is
//! the host's clock (seconds since the Unix epoch), published on our clock key at 100 Hz.
//!
//! [`fake`] is a scripted stand-in for the machine's controllers, for tests and trials.

pub mod fake;

use crate::format::hardware::HardwareConfig;
use crate::machine::{JointState, Kinematics, MachineDescription};
use crate::safety::{self, Workspace};
use crate::serve::{Inbound, LoopThread, Outputs, Ports, Watchdog, publisher};
use crate::wire::action::{Bool, Float64};
use crate::wire::action::{
    CancelGoalRequest, FeedbackMessage, FollowJointTrajectoryFeedback, FollowJointTrajectoryGoal,
    FollowJointTrajectoryResult, GetResultRequest, GetResultResponse, GoalInfo, GripperCommand, SendGoalRequest,
    SendGoalResponse, Uuid, goal_status,
};
use crate::wire::keys::Keys;
use crate::wire::messages::{Action, Command, GripperState, Mode, Status, VERSION, decode_versioned};
use crate::wire::ros::{Header, JointState as RosJointState, JointTrajectory, JointTrajectoryPoint, PointCloud2};
use crate::wire::ros::{PoseStamped, RosPose, Time};
use crate::wire::{decode, encode};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::time::{Duration, Instant};
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::CongestionControl;
use zenoh::query::{ConsolidationMode, Query, Queryable};
use zenoh::{Session, Wait};

/// A jaw command ends once the jaws have been still this long.
const SETTLE: Duration = Duration::from_millis(150);
/// A jaw command that has not settled in this long is aborted.
const JAW_TIMEOUT: Duration = Duration::from_secs(20);
/// Jaw angle changes below this between two gripper states count as still, rad.
const STILL: f64 = 2e-4;

/// The keys of the controller's FollowJointTrajectory action, as zenoh-bridge-ros2dds maps
/// an action `<name>`.
#[derive(Debug, Clone, PartialEq)]
pub struct ActionKeys {
    /// `<name>/_action/send_goal` (query).
    pub send_goal: String,
    /// `<name>/_action/get_result` (query, answered when the goal ends).
    pub get_result: String,
    /// `<name>/_action/cancel_goal` (query).
    pub cancel_goal: String,
    /// `<name>/_action/feedback` (topic).
    pub feedback: String,
}

impl ActionKeys {
    /// The keys of action `name`.
    pub fn new(name: &str) -> Self {
        let k = |s: &str| format!("{name}/_action/{s}");
        ActionKeys {
            send_goal: k("send_goal"),
            get_result: k("get_result"),
            cancel_goal: k("cancel_goal"),
            feedback: k("feedback"),
        }
    }
}

/// Why the bridge could not start.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HardwareError {
    /// The configuration does not fit the machine.
    #[error("hardware configuration: {0}")]
    Config(String),
    /// A zenoh declaration failed.
    #[error("zenoh: {0}")]
    Zenoh(String),
}

/// A running bridge; dropping it stops it.
pub struct HardwareBridge {
    worker: LoopThread,
}

enum Inbox {
    Ours(Inbound),
    Joints(Vec<u8>),
    Gripper(Vec<u8>),
    Load(Vec<u8>),
    Cloud(usize, Vec<u8>),
    Capture(usize, Query),
    GoalAnswer(Uuid, Result<Vec<u8>, String>),
    ResultAnswer(Uuid, Result<Vec<u8>, String>),
    CancelAnswer(Uuid, Result<Vec<u8>, String>),
    ActionFeedback(Vec<u8>),
}

/// Seconds since the Unix epoch: the machine time of a real machine.
pub fn host_time() -> f64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0.0, |d| d.as_secs_f64())
}

impl HardwareBridge {
    /// Starts the bridge on its own thread over `session` (both sides: our keys and the ROS
    /// keys of zenoh-bridge-ros2dds, which is reached through the same zenoh network).
    pub fn spawn(
        session: &Session,
        machine: MachineDescription,
        config: HardwareConfig,
    ) -> Result<Self, HardwareError> {
        let mut c = crate::format::Checker::new("hardware configuration");
        config.check_machine(&machine, &mut c);
        c.finish(()).map_err(|e| HardwareError::Config(e.to_string()))?;
        let kin = machine.kinematics().map_err(|e| HardwareError::Config(e.to_string()))?;
        let keys = Keys::new(&config.machine.value).map_err(|e| HardwareError::Config(e.to_string()))?;
        let z = |e: zenoh::Error| HardwareError::Zenoh(e.to_string());
        let (tx, rx) = mpsc::channel::<Inbox>();
        let (ports, out) = Ports::declare(session, &keys, tx.clone(), Inbox::Ours).map_err(z)?;
        let k = &config.controller;
        let sub = |key: &str, wrap: fn(Vec<u8>) -> Inbox| {
            let t = tx.clone();
            session
                .declare_subscriber(key.to_owned())
                .callback(move |s| {
                    let _ = t.send(wrap(s.payload().to_bytes().into_owned()));
                })
                .wait()
        };
        let action = ActionKeys::new(&k.arm_action.value);
        let mut subs = vec![
            sub(&k.joint_states.value, Inbox::Joints).map_err(z)?,
            sub(&k.gripper_state.value, Inbox::Gripper).map_err(z)?,
            sub(&k.load.value, Inbox::Load).map_err(z)?,
            sub(&action.feedback, Inbox::ActionFeedback).map_err(z)?,
        ];
        // LiDARs in the machine's order; those without a topic answer scans with an error.
        let lidars: Vec<String> = machine.lidars.iter().map(|l| l.name.value.clone()).collect();
        let mut captures = Vec::new();
        let mut streams = Vec::new();
        for (i, name) in lidars.iter().enumerate() {
            if let Some(topic) = k.lidars.get(name) {
                let t = tx.clone();
                subs.push(
                    session
                        .declare_subscriber(topic.value.clone())
                        .callback(move |s| {
                            let _ = t.send(Inbox::Cloud(i, s.payload().to_bytes().into_owned()));
                        })
                        .wait()
                        .map_err(z)?,
                );
            }
            let t = tx.clone();
            captures.push(
                session
                    .declare_queryable(keys.lidar_capture(name))
                    .callback(move |q| {
                        let _ = t.send(Inbox::Capture(i, q));
                    })
                    .wait()
                    .map_err(z)?,
            );
            streams.push((
                publisher(session, keys.lidar_points(name), CongestionControl::Block).map_err(z)?,
                publisher(session, keys.lidar_pose(name), CongestionControl::Block).map_err(z)?,
            ));
        }
        let gripper_command =
            publisher(session, k.gripper_command.value.clone(), CongestionControl::Block).map_err(z)?;
        let estop = match &k.estop {
            Some(key) => Some(publisher(session, key.value.clone(), CongestionControl::Block).map_err(z)?),
            None => None,
        };
        let t = &config.timing;
        let ms = |v: u64| Duration::from_millis(v);
        let bridge = Bridge {
            session: session.clone(),
            tx,
            watchdog: Watchdog::new(ms(t.heartbeat_timeout_ms.value)),
            state_timeout: ms(t.state_timeout_ms.value),
            goal_timeout: ms(t.goal_timeout_ms.value),
            capture_timeout: ms(t.capture_timeout_ms.value),
            names: kin.joint_names().iter().map(|n| n.to_string()).collect(),
            controller_names: kin.joint_names().iter().map(|n| config.controller_joint(n).to_owned()).collect(),
            gripper_joint: k.gripper_joint.value.clone(),
            open_effort: k.open_effort.value,
            machine,
            kin,
            workspace: Workspace::default(),
            action,
            lidars,
            out,
            streams,
            gripper_command,
            estop,
            q: None,
            jaw: None,
            load: None,
            arm: None,
            jaws: None,
            pending: Vec::new(),
            estopped: false,
            lost: true,
            goal_seed: (host_time() * 1e9) as u128,
            goals: 0,
            warned_names: false,
        };
        let worker = LoopThread::spawn("cairn-hardware", move |stop| {
            let _keep: (Vec<Subscriber<()>>, Vec<Queryable<()>>, Ports) = (subs, captures, ports);
            bridge.run(rx, stop);
        })
        .map_err(|e| HardwareError::Zenoh(e.to_string()))?;
        Ok(HardwareBridge { worker })
    }

    /// Stops the bridge (cancelling a running goal) and waits for its thread.
    pub fn stop(self) {
        self.worker.stop();
    }
}

/// The arm goal in flight.
struct ArmGoal {
    cmd: u64,
    goal: Uuid,
    duration: f64,
    /// Accepted by the controller (else still asking).
    accepted: bool,
    /// When we asked, or when it was accepted.
    since: Instant,
    last_progress: Instant,
}

/// The jaw command in flight.
struct JawCmd {
    cmd: u64,
    started: Instant,
    /// An opening move (held where it is when halted; a clamp keeps clamping).
    opening: bool,
    still_since: Option<Instant>,
}

struct Bridge {
    session: Session,
    tx: Sender<Inbox>,
    watchdog: Watchdog,
    state_timeout: Duration,
    goal_timeout: Duration,
    capture_timeout: Duration,
    /// Our joint names, in the machine's order, and the controller's for each.
    names: Vec<String>,
    controller_names: Vec<String>,
    gripper_joint: String,
    open_effort: f64,
    machine: MachineDescription,
    kin: Kinematics,
    workspace: Workspace,
    action: ActionKeys,
    lidars: Vec<String>,
    out: Outputs,
    streams: Vec<(Publisher<'static>, Publisher<'static>)>,
    gripper_command: Publisher<'static>,
    estop: Option<Publisher<'static>>,
    /// Latest arm joint state (ours), jaw (angle, effort) and load, with when they came.
    q: Option<(JointState, Instant)>,
    jaw: Option<(f64, f64, Instant)>,
    load: Option<(f64, Instant)>,
    arm: Option<ArmGoal>,
    jaws: Option<JawCmd>,
    /// Scans waiting for their LiDAR's next cloud: (lidar, query, deadline).
    pending: Vec<(usize, Query, Instant)>,
    estopped: bool,
    lost: bool,
    goal_seed: u128,
    goals: u64,
    warned_names: bool,
}

impl Bridge {
    fn run(mut self, rx: Receiver<Inbox>, stop: &AtomicBool) {
        let mut clock_sent = Instant::now() - Duration::from_secs(1);
        let mut mode_sent = clock_sent;
        let mut last_mode = self.mode();
        while !stop.load(Ordering::SeqCst) {
            match rx.recv_timeout(Duration::from_millis(5)) {
                Ok(m) => {
                    self.handle(m);
                    for m in rx.try_iter().collect::<Vec<_>>() {
                        self.handle(m);
                    }
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => break,
            }
            self.watch();
            if clock_sent.elapsed() >= Duration::from_millis(10) {
                self.out.clock(host_time());
                clock_sent = Instant::now();
            }
            let mode = self.mode();
            if mode != last_mode || mode_sent.elapsed() >= Duration::from_millis(100) {
                self.out.mode(host_time(), mode.0.clone(), mode.1);
                last_mode = mode;
                mode_sent = Instant::now();
            }
        }
        self.halt("the driver stopped");
    }

    fn mode(&self) -> (Mode, u64) {
        let active = self.arm.as_ref().map(|a| a.cmd).or(self.jaws.as_ref().map(|j| j.cmd)).unwrap_or(0);
        (Mode::of(self.estopped, self.lost, active), active)
    }

    fn say(&self, id: u64, status: Status) {
        self.out.feedback(id, host_time(), status);
    }

    fn handle(&mut self, m: Inbox) {
        match m {
            Inbox::Ours(Inbound::Heartbeat(b)) => {
                if let Err(e) = self.watchdog.beat(&b) {
                    tracing::warn!("bad heartbeat: {e}");
                }
            }
            Inbox::Ours(Inbound::Commander(alive)) => self.watchdog.token(alive),
            Inbox::Ours(Inbound::Command(b)) => match decode_versioned::<Command>(&b) {
                Ok(c) => {
                    // Judged with the commander's liveness as of now.
                    self.watch();
                    self.command(c.id, &c.action);
                }
                Err(e) => tracing::warn!("undecodable command ignored: {e}"),
            },
            Inbox::Joints(b) => self.joints(&b),
            Inbox::Gripper(b) => self.gripper(&b),
            Inbox::Load(b) => match decode::<Float64>(&b) {
                Ok(l) if l.data.is_finite() => {
                    self.load = Some((l.data, Instant::now()));
                }
                Ok(_) => tracing::warn!("non-finite load ignored"),
                Err(e) => tracing::warn!("bad load message: {e}"),
            },
            Inbox::Cloud(i, b) => self.cloud(i, &b),
            Inbox::Capture(i, q) => self.pending.push((i, q, Instant::now() + self.capture_timeout)),
            Inbox::GoalAnswer(goal, answer) => self.goal_answer(goal, answer),
            Inbox::ResultAnswer(goal, answer) => self.result_answer(goal, answer),
            Inbox::CancelAnswer(goal, answer) => {
                if let Err(e) = answer {
                    tracing::warn!("cancel of goal {} not confirmed: {e}", hex(&goal));
                }
            }
            Inbox::ActionFeedback(b) => self.action_feedback(&b),
        }
    }

    /// The fresh arm joint state, or why there is none.
    fn fresh_q(&self) -> Result<&JointState, String> {
        match &self.q {
            Some((q, at)) if at.elapsed() <= self.state_timeout => Ok(q),
            Some((_, at)) => Err(format!("no joint state from the machine for {} ms", at.elapsed().as_millis())),
            None => Err("no joint state from the machine yet".into()),
        }
    }

    fn load_now(&self) -> Result<f64, String> {
        match self.load {
            Some((l, at)) if at.elapsed() <= self.state_timeout => Ok(l),
            _ => Err("no recent gripper load from the machine (needed for the payload check)".into()),
        }
    }

    fn command(&mut self, id: u64, action: &Action) {
        match action {
            Action::EStop => {
                self.halt("e-stop");
                self.estopped = true;
                if let Some(p) = &self.estop {
                    let _ = p.put(encode(&Bool { data: true })).wait();
                }
                return self.say(id, Status::Succeeded);
            }
            Action::Resume => {
                self.estopped = false;
                if let Some(p) = &self.estop {
                    let _ = p.put(encode(&Bool { data: false })).wait();
                }
                return self.say(id, Status::Succeeded);
            }
            _ if self.estopped => {
                return self.say(id, Status::Rejected("the machine is e-stopped; send resume first".into()));
            }
            _ if self.lost => return self.say(id, Status::Rejected("commander lost: no recent heartbeat".into())),
            Action::Stop => {
                self.halt("stopped");
                return self.say(id, Status::Succeeded);
            }
            _ => {}
        }
        let result = match action {
            Action::Trajectory(t) => self.trajectory(id, t),
            Action::Close { force } => safety::check_close(&self.machine, *force).map(|()| {
                let closed = self.machine.gripper.jaw_angle_limits.value[0];
                self.start_jaws(id, GripperCommand { position: closed, max_effort: *force }, false);
            }),
            Action::Open { aperture } => safety::check_open(&self.machine, *aperture).map(|angle| {
                self.start_jaws(id, GripperCommand { position: angle, max_effort: self.open_effort }, true);
            }),
            _ => Ok(()),
        };
        if let Err(why) = result {
            self.say(id, Status::Rejected(why));
        }
    }

    /// Checks a trajectory and sends it as a goal; `Accepted` follows the controller's.
    fn trajectory(&mut self, id: u64, t: &JointTrajectory) -> Result<(), String> {
        let q = self.fresh_q()?.clone();
        let load = self.load_now()?;
        let plan = safety::check_trajectory(&self.machine, &self.kin, &self.workspace, &q, load, t)?;
        // The whole resolved plan, every joint named: what was checked is what is sent.
        let trajectory = JointTrajectory {
            header: Header::default(),
            joint_names: self.controller_names.clone(),
            points: plan.knots[1..]
                .iter()
                .map(|(s, q)| JointTrajectoryPoint {
                    positions: q.0.clone(),
                    time_from_start: Time::from_secs(*s),
                    ..Default::default()
                })
                .collect(),
        };
        if let Some(old) = self.arm.take() {
            self.cancel(old.goal);
            self.say(old.cmd, Status::Aborted(format!("replaced by {id}")));
        }
        self.goals += 1;
        let goal = (self.goal_seed ^ ((self.goals as u128) << 64) ^ self.goals as u128).to_le_bytes();
        let request =
            SendGoalRequest { goal_id: goal, goal: FollowJointTrajectoryGoal { trajectory, ..Default::default() } };
        self.ask(&self.action.send_goal.clone(), encode(&request), self.goal_timeout, goal, Inbox::GoalAnswer)
            .map_err(|e| format!("the goal could not be sent: {e}"))?;
        let now = Instant::now();
        self.arm =
            Some(ArmGoal { cmd: id, goal, duration: plan.duration(), accepted: false, since: now, last_progress: now });
        Ok(())
    }

    /// Sends a query; its answer comes back into the loop through `wrap`.
    fn ask(
        &self,
        key: &str,
        payload: Vec<u8>,
        timeout: Duration,
        goal: Uuid,
        wrap: fn(Uuid, Result<Vec<u8>, String>) -> Inbox,
    ) -> zenoh::Result<()> {
        let tx = self.tx.clone();
        self.session
            .get(key.to_owned())
            .payload(payload)
            .consolidation(ConsolidationMode::None)
            .timeout(timeout)
            .callback(move |reply| {
                let answer = match reply.result() {
                    Ok(s) => Ok(s.payload().to_bytes().into_owned()),
                    Err(e) => Err(String::from_utf8_lossy(&e.payload().to_bytes()).into_owned()),
                };
                let _ = tx.send(wrap(goal, answer));
            })
            .wait()
    }

    fn cancel(&self, goal: Uuid) {
        let req = CancelGoalRequest { goal_info: GoalInfo { goal_id: goal, stamp: Time::default() } };
        if let Err(e) = self.ask(&self.action.cancel_goal, encode(&req), self.goal_timeout, goal, Inbox::CancelAnswer) {
            tracing::error!("cancel of goal {} not sent: {e}", hex(&goal));
        }
    }

    fn goal_answer(&mut self, goal: Uuid, answer: Result<Vec<u8>, String>) {
        let Some(arm) = self.arm.as_mut().filter(|a| a.goal == goal && !a.accepted) else {
            // An answer for a goal we no longer want: if it was taken, cancel it.
            if let Ok(Ok(SendGoalResponse { accepted: true, .. })) = answer.as_deref().map(decode::<SendGoalResponse>) {
                self.cancel(goal);
            }
            return;
        };
        let cmd = arm.cmd;
        match answer.map(|b| decode::<SendGoalResponse>(&b)) {
            Ok(Ok(r)) if r.accepted => {
                arm.accepted = true;
                arm.since = Instant::now();
                let wait = Duration::from_secs_f64(arm.duration) + self.goal_timeout + Duration::from_secs(5);
                let req = GetResultRequest { goal_id: goal };
                if let Err(e) = self.ask(&self.action.get_result.clone(), encode(&req), wait, goal, Inbox::ResultAnswer)
                {
                    self.arm = None;
                    self.cancel(goal);
                    return self.say(cmd, Status::Rejected(format!("the result could not be asked for: {e}")));
                }
                self.say(cmd, Status::Accepted);
            }
            Ok(Ok(_)) => {
                self.arm = None;
                self.say(cmd, Status::Rejected("the arm controller refused the goal".into()));
            }
            Ok(Err(e)) => {
                self.arm = None;
                self.cancel(goal);
                self.say(cmd, Status::Rejected(format!("the arm controller's answer is malformed: {e}")));
            }
            Err(e) => {
                self.arm = None;
                self.say(cmd, Status::Rejected(format!("the arm controller answered with an error: {e}")));
            }
        }
    }

    fn result_answer(&mut self, goal: Uuid, answer: Result<Vec<u8>, String>) {
        let Some(arm) = self.arm.take_if(|a| a.goal == goal && a.accepted) else { return };
        let status = match answer.map(|b| decode::<GetResultResponse<FollowJointTrajectoryResult>>(&b)) {
            Ok(Ok(r)) if r.status == goal_status::SUCCEEDED && r.result.error_code == 0 => Status::Succeeded,
            Ok(Ok(r)) => {
                let what = match r.status {
                    goal_status::CANCELED => "canceled by the controller",
                    goal_status::ABORTED => "aborted by the controller",
                    _ => "ended by the controller",
                };
                Status::Aborted(format!(
                    "{what} (status {}, error {}: {})",
                    r.status, r.result.error_code, r.result.error_string
                ))
            }
            Ok(Err(e)) => Status::Aborted(format!("the controller's result is malformed: {e}")),
            Err(e) => Status::Aborted(format!("no result from the controller: {e}")),
        };
        self.say(arm.cmd, status);
    }

    fn action_feedback(&mut self, b: &[u8]) {
        let Ok(f) = decode::<FeedbackMessage<FollowJointTrajectoryFeedback>>(b) else {
            return tracing::warn!("bad trajectory feedback ignored");
        };
        let Some(arm) = self.arm.as_mut().filter(|a| a.goal == f.goal_id && a.accepted) else { return };
        if arm.last_progress.elapsed() < Duration::from_millis(100) {
            return;
        }
        arm.last_progress = Instant::now();
        let along = f.feedback.desired.time_from_start.as_secs();
        let fraction = if arm.duration > 0.0 { (along / arm.duration).clamp(0.0, 1.0) } else { 1.0 };
        let cmd = arm.cmd;
        self.say(cmd, Status::Progress(fraction));
    }

    fn start_jaws(&mut self, id: u64, command: GripperCommand, opening: bool) {
        if let Some(old) = self.jaws.take() {
            self.say(old.cmd, Status::Aborted(format!("replaced by {id}")));
        }
        if let Err(e) = self.gripper_command.put(encode(&command)).wait() {
            return self.say(id, Status::Rejected(format!("the gripper command could not be sent: {e}")));
        }
        self.say(id, Status::Accepted);
        self.jaws = Some(JawCmd { cmd: id, started: Instant::now(), opening, still_since: None });
    }

    /// Stops every motion: the arm goal canceled (the controller holds), an opening held where
    /// it is (a clamp keeps clamping: letting go is not safe).
    fn halt(&mut self, why: &str) {
        if let Some(a) = self.arm.take() {
            self.cancel(a.goal);
            self.say(a.cmd, Status::Aborted(why.into()));
        }
        if let Some(j) = self.jaws.take() {
            if let (true, Some((angle, _, _))) = (j.opening, self.jaw) {
                let hold = GripperCommand { position: angle, max_effort: self.open_effort };
                let _ = self.gripper_command.put(encode(&hold)).wait();
            }
            self.say(j.cmd, Status::Aborted(why.into()));
        }
    }

    /// The commander's liveness, the machine's, and the timeouts.
    fn watch(&mut self) {
        let lost = self.watchdog.lost();
        if lost && !self.lost {
            self.halt("commander lost");
        }
        self.lost = lost;
        if let (Some(_), Err(why)) = (&self.arm, self.fresh_q()) {
            self.halt(&why);
        }
        let goal_timeout = self.goal_timeout;
        let unanswered = |a: &mut ArmGoal| !a.accepted && a.since.elapsed() > goal_timeout;
        if let Some(a) = self.arm.take_if(unanswered) {
            self.cancel(a.goal);
            self.say(a.cmd, Status::Rejected("the arm controller did not answer in time".into()));
        }
        let overdue = |a: &mut ArmGoal| {
            a.accepted
                && a.since.elapsed() > Duration::from_secs_f64(a.duration) + goal_timeout + Duration::from_secs(5)
        };
        if let Some(a) = self.arm.take_if(overdue) {
            self.cancel(a.goal);
            self.say(a.cmd, Status::Aborted("no result from the arm controller in time".into()));
        }
        let settled =
            |j: &JawCmd| j.started.elapsed() >= SETTLE && j.still_since.is_some_and(|t| t.elapsed() >= SETTLE);
        if let Some(j) = self.jaws.take_if(|j| settled(j) || j.started.elapsed() > JAW_TIMEOUT) {
            let status =
                if settled(&j) { Status::Succeeded } else { Status::Aborted("the jaws did not settle".into()) };
            self.say(j.cmd, status);
        }
        let now = Instant::now();
        let lidars = &self.lidars;
        self.pending.retain(|(i, q, deadline)| {
            if now < *deadline {
                return true;
            }
            let _ = q.reply_err(format!("no cloud from LiDAR {} in time", lidars[*i])).wait();
            false
        });
    }

    fn joints(&mut self, b: &[u8]) {
        let js = match decode::<RosJointState>(b).map_err(|e| e.to_string()).and_then(|j| {
            j.validate().map_err(|e| e.to_string())?;
            Ok(j)
        }) {
            Ok(j) => j,
            Err(e) => return tracing::warn!("bad joint state ignored: {e}"),
        };
        let mut q = Vec::with_capacity(self.names.len());
        for c in &self.controller_names {
            match js.name.iter().position(|n| n == c).map(|i| js.position[i]) {
                Some(v) if v.is_finite() => q.push(v),
                _ => {
                    if !self.warned_names {
                        tracing::warn!("joint states without a finite `{c}` ignored (names: {})", js.name.join(", "));
                        self.warned_names = true;
                    }
                    return;
                }
            }
        }
        let ours = RosJointState {
            header: js.header.clone(),
            name: self.names.clone(),
            position: q.clone(),
            velocity: Vec::new(),
            effort: Vec::new(),
        };
        self.out.joints(&ours);
        self.q = Some((JointState(q), Instant::now()));
    }

    fn gripper(&mut self, b: &[u8]) {
        let Ok(js) = decode::<RosJointState>(b) else { return tracing::warn!("bad gripper state ignored") };
        let Some(i) = js.name.iter().position(|n| *n == self.gripper_joint) else { return };
        let (Some(&angle), effort) = (js.position.get(i), js.effort.get(i).copied().unwrap_or(0.0)) else { return };
        if !(angle.is_finite() && effort.is_finite()) {
            return;
        }
        let now = Instant::now();
        if let (Some(j), Some((last, _, _))) = (self.jaws.as_mut(), self.jaw) {
            j.still_since = if (angle - last).abs() < STILL { j.still_since.or(Some(now)) } else { None };
        }
        self.jaw = Some((angle, effort, now));
        let g = GripperState {
            version: VERSION,
            stamp: js.header.stamp,
            opening: self.machine.gripper.aperture_at(angle),
            clamp_force: effort.max(0.0),
            load: self.load.map_or(0.0, |l| l.0),
        };
        self.out.gripper(&g);
    }

    /// A LiDAR cloud: republished with its pose, and the answer to waiting scans.
    fn cloud(&mut self, i: usize, b: &[u8]) {
        let cloud = match decode::<PointCloud2>(b) {
            Ok(c) => c,
            Err(e) => return tracing::warn!("bad cloud from LiDAR {} ignored: {e}", self.lidars[i]),
        };
        if let Err(e) = cloud.to_cloud() {
            return tracing::warn!("unreadable cloud from LiDAR {} ignored: {e}", self.lidars[i]);
        }
        let pose = self.fresh_q().and_then(|q| self.kin.sensor_pose(q, &self.lidars[i]).map_err(|e| e.to_string()));
        let waiting: Vec<Query> = {
            let (mine, rest) = std::mem::take(&mut self.pending).into_iter().partition(|p| p.0 == i);
            self.pending = rest;
            mine.into_iter().map(|p| p.1).collect()
        };
        match pose {
            Ok(t) => {
                let pose = PoseStamped {
                    header: Header { stamp: cloud.header.stamp, frame_id: "world".into() },
                    pose: RosPose::from(&t),
                };
                let pose = encode(&pose);
                let (points, poses) = &self.streams[i];
                let _ = points.put(b.to_vec()).wait();
                let _ = poses.put(pose.clone()).wait();
                for q in waiting {
                    let _ = q.reply(q.key_expr().clone(), b.to_vec()).attachment(pose.clone()).wait();
                }
            }
            Err(why) => {
                for q in waiting {
                    let _ = q.reply_err(format!("the pose of LiDAR {} is unknown: {why}", self.lidars[i])).wait();
                }
            }
        }
    }
}

fn hex(id: &Uuid) -> String {
    id.iter().map(|b| format!("{b:02x}")).collect()
}
