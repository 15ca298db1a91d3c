//! A scripted stand-in for a HEAP-like machine's ROS 2 controllers, speaking on zenoh what
//! zenoh-bridge-ros2dds would carry: a FollowJointTrajectory action server (send_goal,
//! get_result answered when the goal ends, cancel_goal holding where the arm is, feedback at
//! 10 Hz), joint states at 50 Hz, a gripper that follows GripperCommand at a fixed rate and
//! stalls on a scripted object, the load, an e-stop input and LiDAR clouds at 10 Hz. It stands
//! in for the machine, not for zenoh: the bridge under test talks to it over real sessions.
//! Everything it is told is logged with the wall time, for tests to measure.

use crate::format::hardware::ControllerDoc;
use crate::geometry::Point;
use crate::hardware::ActionKeys;
use crate::serve::LoopThread;
use crate::wire::action::Float64;
use crate::wire::action::{
    Bool, CancelGoalRequest, CancelGoalResponse, FeedbackMessage, FollowJointTrajectoryFeedback,
    FollowJointTrajectoryGoal, FollowJointTrajectoryResult, GetResultRequest, GetResultResponse, GoalInfo,
    GripperCommand, SendGoalRequest, SendGoalResponse, Uuid, error_code, goal_status,
};
use crate::wire::ros::{Header, JointState, JointTrajectory, JointTrajectoryPoint, PointCloud2, Time};
use crate::wire::{decode, encode};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use zenoh::query::Query;
use zenoh::{Session, Wait};

/// How the fake machine behaves.
#[derive(Debug, Clone, PartialEq)]
pub struct FakeMachine {
    /// The controller's joint names and initial positions.
    pub joints: Vec<(String, f64)>,
    /// The gripper joint's name and initial angle, rad.
    pub gripper: (String, f64),
    /// Jaw speed, rad/s.
    pub jaw_rate: f64,
    /// Closing stalls at this angle (an object between the jaws), if any.
    pub object_at: Option<f64>,
    /// The load reported, N.
    pub load: f64,
    /// The cloud each LiDAR reports, in its own frame.
    pub cloud: Vec<Point>,
    /// Refuse every goal (a controller that is not ready).
    pub refuse_goals: bool,
}

impl FakeMachine {
    /// The machine of `config` at rest in joint state `q` (ours), jaws open, nothing in them,
    /// no load, a 1 m square of ground 2 m in front of each LiDAR.
    pub fn new(
        machine: &crate::machine::MachineDescription,
        config: &crate::format::hardware::HardwareConfig,
        q: &[f64],
    ) -> Self {
        let names: Vec<String> = match machine.kinematics() {
            Ok(k) => k.joint_names().iter().map(|n| config.controller_joint(n).to_owned()).collect(),
            Err(_) => Vec::new(),
        };
        let g = &machine.gripper;
        let open = g.angle_for_aperture(g.max_aperture.value * 0.95).unwrap_or(g.jaw_angle_limits.value[1]);
        let cloud =
            (0..100).map(|k| Point::new(2.0, (k % 10) as f64 * 0.1 - 0.5, (k / 10) as f64 * 0.1 - 0.5)).collect();
        FakeMachine {
            joints: names.into_iter().zip(q.iter().copied()).collect(),
            gripper: (config.controller.gripper_joint.value.clone(), open),
            jaw_rate: 1.0,
            object_at: None,
            load: 0.0,
            cloud,
            refuse_goals: false,
        }
    }
}

/// What the fake was told, with when.
#[derive(Debug, Clone, Default)]
pub struct FakeLog {
    /// Goals received: when, id, trajectory.
    pub goals: Vec<(Instant, Uuid, JointTrajectory)>,
    /// Cancels received: when, id.
    pub cancels: Vec<(Instant, Uuid)>,
    /// Gripper commands: when, command.
    pub gripper: Vec<(Instant, GripperCommand)>,
    /// E-stop inputs: when, value.
    pub estop: Vec<(Instant, bool)>,
    /// When the arm last moved.
    pub last_motion: Option<Instant>,
    /// The arm's joint positions now (controller order).
    pub q: Vec<f64>,
}

/// A running fake; dropping it stops it.
pub struct FakeController {
    _worker: LoopThread,
    log: Arc<Mutex<FakeLog>>,
}

enum In {
    SendGoal(Query),
    GetResult(Query),
    Cancel(Query),
    Gripper(Vec<u8>),
    EStop(Vec<u8>),
}

impl FakeController {
    /// Starts the fake on `session` at the keys of `keys`.
    pub fn spawn(session: &Session, keys: &ControllerDoc, machine: FakeMachine) -> zenoh::Result<FakeController> {
        let (tx, rx) = mpsc::channel::<In>();
        let action = ActionKeys::new(&keys.arm_action.value);
        let queryable = |key: String, wrap: fn(Query) -> In| {
            let t = tx.clone();
            session.declare_queryable(key).callback(move |q| {
                let _ = t.send(wrap(q));
            })
        };
        let queryables = vec![
            queryable(action.send_goal.clone(), In::SendGoal).wait()?,
            queryable(action.get_result.clone(), In::GetResult).wait()?,
            queryable(action.cancel_goal.clone(), In::Cancel).wait()?,
        ];
        let subscriber = |key: String, wrap: fn(Vec<u8>) -> In| {
            let t = tx.clone();
            session.declare_subscriber(key).callback(move |s| {
                let _ = t.send(wrap(s.payload().to_bytes().into_owned()));
            })
        };
        let mut subscribers = vec![subscriber(keys.gripper_command.value.clone(), In::Gripper).wait()?];
        if let Some(e) = &keys.estop {
            subscribers.push(subscriber(e.value.clone(), In::EStop).wait()?);
        }
        let p = |key: &str| session.declare_publisher(key.to_owned()).wait();
        let out = FakeOut {
            joints: p(&keys.joint_states.value)?,
            gripper: p(&keys.gripper_state.value)?,
            load: p(&keys.load.value)?,
            feedback: p(&action.feedback)?,
            lidars: keys.lidars.values().map(|k| p(&k.value)).collect::<Result<_, _>>()?,
        };
        let log =
            Arc::new(Mutex::new(FakeLog { q: machine.joints.iter().map(|j| j.1).collect(), ..Default::default() }));
        let l = log.clone();
        let worker = LoopThread::spawn("cairn-fake-controller", move |stop| {
            let _keep = (queryables, subscribers);
            run(machine, out, rx, stop, &l);
        })
        .map_err(|e| zenoh::Error::from(e.to_string()))?;
        Ok(FakeController { _worker: worker, log })
    }

    /// What it has been told so far.
    pub fn log(&self) -> FakeLog {
        self.log.lock().map(|l| l.clone()).unwrap_or_default()
    }
}

struct FakeOut {
    joints: zenoh::pubsub::Publisher<'static>,
    gripper: zenoh::pubsub::Publisher<'static>,
    load: zenoh::pubsub::Publisher<'static>,
    feedback: zenoh::pubsub::Publisher<'static>,
    lidars: Vec<zenoh::pubsub::Publisher<'static>>,
}

/// The goal being followed.
struct Active {
    id: Uuid,
    names: Vec<String>,
    /// Start positions (controller order) and the points mapped to it.
    from: Vec<f64>,
    points: Vec<(f64, Vec<f64>)>,
    started: Instant,
}

impl Active {
    /// Positions `t` s after the start: linear between points.
    fn at(&self, t: f64) -> Vec<f64> {
        let mut prev = (0.0, &self.from);
        for (tk, qk) in &self.points {
            if t <= *tk {
                let s = if *tk > prev.0 { (t - prev.0) / (tk - prev.0) } else { 1.0 };
                return prev.1.iter().zip(qk).map(|(a, b)| a + (b - a) * s.clamp(0.0, 1.0)).collect();
            }
            prev = (*tk, qk);
        }
        prev.1.clone()
    }

    fn duration(&self) -> f64 {
        self.points.last().map_or(0.0, |p| p.0)
    }
}

fn run(m: FakeMachine, out: FakeOut, rx: Receiver<In>, stop: &AtomicBool, log: &Mutex<FakeLog>) {
    let names: Vec<String> = m.joints.iter().map(|j| j.0.clone()).collect();
    let mut q: Vec<f64> = m.joints.iter().map(|j| j.1).collect();
    let mut jaw = m.gripper.1;
    let mut jaw_cmd: Option<GripperCommand> = None;
    let mut active: Option<Active> = None;
    // Results of ended goals, and get_result queries waiting for theirs.
    let mut ended: Vec<(Uuid, i8, FollowJointTrajectoryResult)> = Vec::new();
    let mut waiting: Vec<(Uuid, Query)> = Vec::new();
    let started = Instant::now();
    let (mut tick, mut last) = (0u64, Instant::now());
    let record = |f: &mut dyn FnMut(&mut FakeLog)| {
        if let Ok(mut l) = log.lock() {
            f(&mut l)
        }
    };
    while !stop.load(Ordering::SeqCst) {
        let deadline = started + Duration::from_millis(10 * (tick + 1));
        loop {
            let wait = deadline.saturating_duration_since(Instant::now());
            let msg = match rx.recv_timeout(wait) {
                Ok(m) => m,
                Err(RecvTimeoutError::Timeout) => break,
                Err(RecvTimeoutError::Disconnected) => return,
            };
            match msg {
                In::SendGoal(query) => {
                    let req =
                        query.payload().map(|p| decode::<SendGoalRequest<FollowJointTrajectoryGoal>>(&p.to_bytes()));
                    let accepted = match req {
                        Some(Ok(r)) if !m.refuse_goals => {
                            let t = &r.goal.trajectory;
                            let map: Option<Vec<usize>> =
                                t.joint_names.iter().map(|n| names.iter().position(|m| m == n)).collect();
                            record(&mut |l| l.goals.push((Instant::now(), r.goal_id, t.clone())));
                            match map {
                                Some(map) if t.validate().is_ok() => {
                                    if let Some(old) = active.take() {
                                        ended.push((old.id, goal_status::ABORTED, result(-1, "preempted")));
                                    }
                                    let points = t
                                        .points
                                        .iter()
                                        .map(|p| {
                                            let mut full = q.clone();
                                            for (k, &j) in map.iter().enumerate() {
                                                full[j] = p.positions[k];
                                            }
                                            (p.time_from_start.as_secs(), full)
                                        })
                                        .collect();
                                    active = Some(Active {
                                        id: r.goal_id,
                                        names: names.clone(),
                                        from: q.clone(),
                                        points,
                                        started: Instant::now(),
                                    });
                                    true
                                }
                                _ => {
                                    ended.push((
                                        r.goal_id,
                                        goal_status::ABORTED,
                                        result(error_code::INVALID_JOINTS, "unknown joints"),
                                    ));
                                    false
                                }
                            }
                        }
                        _ => false,
                    };
                    let stamp = Time::from_secs(started.elapsed().as_secs_f64());
                    let _ = query.reply(query.key_expr().clone(), encode(&SendGoalResponse { accepted, stamp })).wait();
                }
                In::GetResult(query) => match query.payload().map(|p| decode::<GetResultRequest>(&p.to_bytes())) {
                    Some(Ok(r)) => waiting.push((r.goal_id, query)),
                    _ => {
                        let _ = query.reply_err("malformed get_result request").wait();
                    }
                },
                In::Cancel(query) => {
                    let req = query.payload().map(|p| decode::<CancelGoalRequest>(&p.to_bytes()));
                    let Some(Ok(req)) = req else {
                        let _ = query.reply_err("malformed cancel request").wait();
                        continue;
                    };
                    let id = req.goal_info.goal_id;
                    record(&mut |l| l.cancels.push((Instant::now(), id)));
                    let mut canceling = Vec::new();
                    if let Some(a) = active.take_if(|a| a.id == id || id == [0; 16]) {
                        // Hold where the arm is now.
                        canceling.push(GoalInfo { goal_id: a.id, stamp: Time::default() });
                        ended.push((a.id, goal_status::CANCELED, result(0, "canceled")));
                    }
                    let code = if canceling.is_empty() { 2 } else { 0 };
                    let reply = CancelGoalResponse { return_code: code, goals_canceling: canceling };
                    let _ = query.reply(query.key_expr().clone(), encode(&reply)).wait();
                }
                In::Gripper(b) => {
                    if let Ok(c) = decode::<GripperCommand>(&b) {
                        record(&mut |l| l.gripper.push((Instant::now(), c)));
                        jaw_cmd = Some(c);
                    }
                }
                In::EStop(b) => {
                    if let Ok(e) = decode::<Bool>(&b) {
                        record(&mut |l| l.estop.push((Instant::now(), e.data)));
                        if e.data {
                            if let Some(a) = active.take() {
                                ended.push((a.id, goal_status::ABORTED, result(-1, "e-stop")));
                            }
                            jaw_cmd = None;
                        }
                    }
                }
            }
        }
        // 100 Hz: the arm along its goal, the jaws towards their target.
        tick += 1;
        let dt = last.elapsed().as_secs_f64();
        last = Instant::now();
        if let Some(a) = &active {
            let t = a.started.elapsed().as_secs_f64();
            let next = a.at(t);
            if next != q {
                record(&mut |l| l.last_motion = Some(Instant::now()));
            }
            q = next;
            if tick % 10 == 0 {
                let desired = JointTrajectoryPoint {
                    positions: q.clone(),
                    time_from_start: Time::from_secs(t),
                    ..Default::default()
                };
                let f = FollowJointTrajectoryFeedback {
                    header: Header::new(t, ""),
                    joint_names: a.names.clone(),
                    actual: desired.clone(),
                    desired,
                    ..Default::default()
                };
                let _ = out.feedback.put(encode(&FeedbackMessage { goal_id: a.id, feedback: f })).wait();
            }
            if t >= a.duration() {
                ended.push((a.id, goal_status::SUCCEEDED, result(0, "")));
                active = None;
            }
        }
        let qn = q.clone();
        record(&mut |l| l.q = qn.clone());
        let mut effort = 0.0;
        if let Some(c) = jaw_cmd {
            let target = match m.object_at {
                Some(stall) if c.position < jaw + 1e-9 && stall <= jaw + 1e-9 => c.position.max(stall),
                _ => c.position,
            };
            let step = m.jaw_rate * dt;
            jaw += (target - jaw).clamp(-step, step);
            if m.object_at.is_some_and(|s| (jaw - s).abs() < 1e-9) && c.position < jaw + 1e-9 {
                effort = c.max_effort;
            }
        }
        // Goals that ended answer their waiting get_result queries.
        waiting.retain(|(id, query)| match ended.iter().find(|e| e.0 == *id) {
            Some((_, status, r)) => {
                let reply = GetResultResponse { status: *status, result: r.clone() };
                let _ = query.reply(query.key_expr().clone(), encode(&reply)).wait();
                false
            }
            None => true,
        });
        if tick % 2 == 0 {
            let stamp = started.elapsed().as_secs_f64();
            let js = JointState {
                header: Header::new(stamp, "base"),
                name: names.clone(),
                position: q.clone(),
                velocity: vec![],
                effort: vec![],
            };
            let _ = out.joints.put(encode(&js)).wait();
            let g = JointState {
                header: Header::new(stamp, "gripper"),
                name: vec![m.gripper.0.clone()],
                position: vec![jaw],
                velocity: vec![],
                effort: vec![effort],
            };
            let _ = out.gripper.put(encode(&g)).wait();
            let _ = out.load.put(encode(&Float64 { data: m.load })).wait();
        }
        if tick % 10 == 0 {
            let stamp = started.elapsed().as_secs_f64();
            for p in &out.lidars {
                let _ = p.put(encode(&PointCloud2::from_points(Header::new(stamp, "lidar"), &m.cloud))).wait();
            }
        }
    }
}

fn result(code: i32, why: &str) -> FollowJointTrajectoryResult {
    FollowJointTrajectoryResult { error_code: code, error_string: why.into() }
}
