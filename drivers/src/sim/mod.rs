//! The simulation driver: a simulated machine stepped in simulated time behind the real
//! protocol. It subscribes to commands and the commander's heartbeat, answers with feedback,
//! publishes the clock, joint and gripper states and its mode, and enforces the safety rules
//! of docs/protocol.md: commands checked before anything moves; the commander lost (heartbeat
//! older than 250 ms of wall time, or its liveliness token gone) stops and holds the machine;
//! the simulated clock never runs more than 250 ms past the last heartbeat's stamp.
//!
//! [`SimDriver::spawn`] starts it on a thread over a given session (the embedded, in-process
//! default); `cairn sim` runs it as its own process.

pub mod lidar;
pub mod machine;
pub mod world;

use crate::format::scenario::SensorNoise;
use crate::geometry::Pose;
use crate::machine::{JointState, MachineDescription};
use crate::serve::{Inbound, LoopThread, Outputs, Ports, Watchdog, publisher};
use crate::stone::Stone;
use crate::wire::keys::Keys;
use crate::wire::messages::{Command, GripperState, Status, StoneTruth, Truth, VERSION};
use crate::wire::ros::{Header, JointState as RosJointState, PointCloud2, PoseStamped, RosPose, Time};
use crate::wire::{encode, messages::decode_versioned};
use machine::{Said, SimMachine};
use rand::SeedableRng;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use zenoh::pubsub::Publisher;
use zenoh::qos::CongestionControl;
use zenoh::{Session, Wait};

/// Settings of the simulation driver.
#[derive(Debug, Clone, PartialEq)]
pub struct SimOptions {
    /// The machine's name in the keys.
    pub machine_name: String,
    /// Simulation step, s (the physics step: see [`world::PHYSICS_DT`]).
    pub dt: f64,
    /// Pace simulated time to wall time (else as fast as the heartbeat allows).
    pub realtime: bool,
    /// A heartbeat older than this (wall time) means the commander is lost.
    pub heartbeat_timeout: Duration,
    /// How far simulated time may run past the last heartbeat's stamp, s.
    pub lead: f64,
    /// Initial joint state (None: a carry pose, gripper high in front of the cabin).
    pub initial: Option<JointState>,
    /// The ground and the physics.
    pub around: world::Surroundings,
    /// LiDAR noise.
    pub noise: SensorNoise,
    /// Seed of the sensor noise.
    pub seed: u64,
}

impl Default for SimOptions {
    fn default() -> Self {
        SimOptions {
            machine_name: "heap".into(),
            dt: world::PHYSICS_DT,
            realtime: false,
            heartbeat_timeout: Duration::from_millis(250),
            lead: 0.25,
            initial: None,
            around: world::Surroundings::default(),
            noise: SensorNoise::default(),
            seed: 0,
        }
    }
}

/// The carry pose the simulator starts in: boom up, gripper about 1.9 m above the ground
/// 6.3 m in front of the turn axis, jaws open.
pub fn carry_pose() -> JointState {
    JointState(vec![0.0, -0.8, 1.2, 0.5, 0.6, 0.0, 0.0])
}

/// The stones of a scenario's world at their true poses, from its catalog; stones missing from
/// the catalog are named in the error.
pub fn world_stones(
    world: &crate::format::scenario::World,
    catalog: &crate::stone::catalog::Catalog,
) -> Result<Vec<(Stone, Pose)>, String> {
    world
        .stones
        .iter()
        .map(|s| {
            let stone = catalog.get(&s.id).ok_or_else(|| format!("stone `{}` is not in the catalog", s.id.value))?;
            Ok((stone.clone(), s.pose.to_pose()))
        })
        .collect()
}

/// Something the driver did, for tests and logs: when (wall and simulated time) and what.
#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    /// Wall time since the driver started.
    pub wall: Duration,
    /// Simulated time, s.
    pub sim: f64,
    /// What happened.
    pub what: EventKind,
}

/// The kinds of [`Event`].
#[derive(Debug, Clone, PartialEq)]
pub enum EventKind {
    /// A heartbeat arrived with this stamp.
    Heartbeat(f64),
    /// A command arrived.
    Command(u64, &'static str),
    /// Feedback was sent.
    Feedback(u64, Status),
    /// The commander was declared lost (the machine halted).
    CommanderLost,
    /// The commander is back.
    CommanderBack,
    /// The arm moved during this step (last position change of the joints).
    Moved,
}

/// Why the driver could not start.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// The machine or its initial state is not valid.
    #[error("simulated machine: {0}")]
    Machine(String),
    /// A zenoh declaration failed.
    #[error("zenoh: {0}")]
    Zenoh(String),
}

/// A running simulation driver; dropping it stops the driver.
pub struct SimDriver {
    worker: LoopThread,
    events: Arc<Mutex<Vec<Event>>>,
    inbox: Mutex<mpsc::Sender<Inbox>>,
}

enum Inbox {
    Ours(Inbound),
    Capture(usize, zenoh::query::Query),
    Snapshot(mpsc::Sender<Result<Vec<u8>, String>>),
}

impl SimDriver {
    /// Starts the driver on its own thread, declaring its keys on `session`, with `stones` at
    /// their true poses.
    pub fn spawn(
        session: &Session,
        machine: MachineDescription,
        stones: &[(Stone, Pose)],
        opts: SimOptions,
    ) -> Result<SimDriver, SimError> {
        let q = opts.initial.clone().unwrap_or_else(carry_pose);
        let sim = SimMachine::new(machine, q, &opts.around, stones, opts.dt).map_err(SimError::Machine)?;
        Self::start(session, sim, 0.0, opts)
    }

    /// Starts the driver from a snapshot ([`SimDriver::snapshot`]): the same world, the clock
    /// going on from the snapshot's time (never back).
    pub fn resume(
        session: &Session,
        machine: MachineDescription,
        snapshot: &[u8],
        opts: SimOptions,
    ) -> Result<SimDriver, SimError> {
        let (sim, now) = SimMachine::resume(machine, snapshot).map_err(SimError::Machine)?;
        Self::start(session, sim, now, opts)
    }

    /// Writes the world as it is now (running commands go on, but are not in the snapshot).
    pub fn snapshot(&self, timeout: Duration) -> Result<Vec<u8>, SimError> {
        let (tx, rx) = mpsc::channel();
        self.inbox
            .lock()
            .map_err(|_| SimError::Machine("driver gone".into()))?
            .send(Inbox::Snapshot(tx))
            .map_err(|_| SimError::Machine("driver gone".into()))?;
        rx.recv_timeout(timeout)
            .map_err(|_| SimError::Machine("no snapshot in time".into()))?
            .map_err(SimError::Machine)
    }

    fn start(session: &Session, sim: SimMachine, now: f64, opts: SimOptions) -> Result<SimDriver, SimError> {
        let keys = Keys::new(&opts.machine_name).map_err(|e| SimError::Machine(e.to_string()))?;
        let z = |e: zenoh::Error| SimError::Zenoh(e.to_string());
        let (tx, rx) = mpsc::channel::<Inbox>();
        let (ports, out) = Ports::declare(session, &keys, tx.clone(), Inbox::Ours).map_err(z)?;
        let mut captures = Vec::new();
        for (k, l) in sim.description().lidars.iter().enumerate() {
            let t = tx.clone();
            captures.push(
                session
                    .declare_queryable(keys.lidar_capture(&l.name.value))
                    .callback(move |q| {
                        let _ = t.send(Inbox::Capture(k, q));
                    })
                    .wait()
                    .map_err(z)?,
            );
        }
        let inbox = Mutex::new(tx);
        let truth = publisher(session, keys.truth(), CongestionControl::Block).map_err(z)?;
        let events = Arc::new(Mutex::new(Vec::new()));
        let e = events.clone();
        let worker = LoopThread::spawn("cairn-sim", move |stop| {
            let _keep = (ports, captures);
            let watchdog = Watchdog::new(opts.heartbeat_timeout);
            let l = Loop { opts, out, truth, events: e, started: Instant::now(), start_time: now, now, watchdog };
            run(sim, l, rx, stop);
        })
        .map_err(|e| SimError::Zenoh(e.to_string()))?;
        Ok(SimDriver { worker, events, inbox })
    }

    /// What the driver has done so far.
    pub fn events(&self) -> Vec<Event> {
        self.events.lock().map(|e| e.clone()).unwrap_or_default()
    }

    /// Stops the driver and waits for its thread.
    pub fn stop(self) {
        self.worker.stop();
    }
}

/// The driver loop's state beyond the machine.
struct Loop {
    opts: SimOptions,
    out: Outputs,
    truth: Publisher<'static>,
    events: Arc<Mutex<Vec<Event>>>,
    started: Instant,
    now: f64,
    /// Heartbeats and the commander's token.
    watchdog: Watchdog,
    /// Simulated time when the loop started (0, or a snapshot's time).
    start_time: f64,
}

impl Loop {
    fn log(&self, what: EventKind) {
        if let Ok(mut e) = self.events.lock() {
            e.push(Event { wall: self.started.elapsed(), sim: self.now, what });
        }
    }

    fn say(&self, said: Said) {
        for (id, status) in said {
            self.out.feedback(id, self.now, status.clone());
            self.log(EventKind::Feedback(id, status));
        }
    }

    /// Whether the next step is allowed: a live commander, and simulated time no more than
    /// the lead past its last heartbeat's stamp.
    fn may_step(&self) -> bool {
        let limit = self.watchdog.last_stamp().map_or(self.opts.lead, |s| s + self.opts.lead);
        !self.watchdog.lost() && self.now + self.opts.dt <= limit + 1e-9
    }

    fn publish_state(&self, sim: &SimMachine) {
        let names = sim.kinematics().joint_names().iter().map(|s| s.to_string()).collect();
        let js = RosJointState {
            header: Header::new(self.now, "base"),
            name: names,
            position: sim.q.0.clone(),
            velocity: Vec::new(),
            effort: Vec::new(),
        };
        self.out.joints(&js);
        let g = GripperState {
            version: VERSION,
            stamp: Time::from_secs(self.now),
            opening: sim.aperture(),
            clamp_force: sim.clamp_force(),
            load: sim.load(),
        };
        self.out.gripper(&g);
    }

    /// Takes one scan with LiDAR `k` at the current state and answers `query` with it.
    fn capture(&self, sim: &SimMachine, k: usize, query: &zenoh::query::Query, rng: &mut impl rand::Rng) {
        let lidar = &sim.description().lidars[k];
        let name = &lidar.name.value;
        let answer = sim.kinematics().sensor_pose(&sim.q, name).map(|t_world_sensor| {
            let points = lidar::capture(&sim.world, lidar, &t_world_sensor, &self.opts.noise, rng);
            let cloud = PointCloud2::from_points(Header::new(self.now, name), &points);
            let pose = PoseStamped { header: Header::new(self.now, "world"), pose: RosPose::from(&t_world_sensor) };
            (cloud, pose)
        });
        let sent = match answer {
            Ok((cloud, pose)) => query.reply(query.key_expr().clone(), encode(&cloud)).attachment(encode(&pose)).wait(),
            Err(e) => query.reply_err(e.to_string()).wait(),
        };
        if let Err(e) = sent {
            tracing::warn!("scan reply from {name} not sent: {e}");
        }
    }

    /// The true stone poses on the evaluation key.
    fn publish_truth(&self, sim: &SimMachine) {
        let held = sim.world.held();
        let stones = sim
            .world
            .stone_ids()
            .into_iter()
            .enumerate()
            .map(|(i, id)| StoneTruth {
                id: id.to_string(),
                pose: RosPose::from(&sim.world.stone_pose(i)),
                in_jaws: held.contains(&i),
            })
            .collect();
        let t = Truth { version: VERSION, stamp: Time::from_secs(self.now), stones };
        let _ = self.truth.put(encode(&t)).wait();
    }

    fn publish_mode(&self, sim: &SimMachine) {
        let (mode, active) = sim.mode();
        self.out.mode(self.now, mode, active);
    }
}

fn run(mut sim: SimMachine, mut l: Loop, rx: Receiver<Inbox>, stop: &AtomicBool) {
    l.started = Instant::now();
    let mut was_lost = true;
    let mut last_mode = sim.mode();
    let mut mode_sent = Instant::now();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(l.opts.seed);
    l.publish_state(&sim);
    l.publish_mode(&sim);
    while !stop.load(Ordering::SeqCst) {
        // Everything that arrived, in order.
        let mut inbox: Vec<Inbox> = rx.try_iter().collect();
        if inbox.is_empty() && !l.may_step() {
            // Nothing to do until a message arrives (a heartbeat lets time run on).
            match rx.recv_timeout(Duration::from_millis(2)) {
                Ok(m) => inbox.push(m),
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => break,
            }
        }
        for m in inbox {
            match m {
                Inbox::Ours(Inbound::Heartbeat(b)) => match l.watchdog.beat(&b) {
                    Ok(stamp) => l.log(EventKind::Heartbeat(stamp)),
                    Err(e) => tracing::warn!("bad heartbeat: {e}"),
                },
                Inbox::Ours(Inbound::Commander(alive)) => l.watchdog.token(alive),
                Inbox::Capture(k, query) => l.capture(&sim, k, &query, &mut rng),
                Inbox::Snapshot(reply) => {
                    let _ = reply.send(sim.snapshot(l.now));
                }
                Inbox::Ours(Inbound::Command(b)) => match decode_versioned::<Command>(&b) {
                    Ok(c) => {
                        l.log(EventKind::Command(c.id, c.action.name()));
                        let mut said = Vec::new();
                        // A command is judged with the commander's liveness as of now.
                        let lost = l.watchdog.lost();
                        sim.set_commander_lost(lost, &mut said);
                        said.extend(sim.apply(c.id, &c.action, l.now));
                        l.say(said);
                    }
                    Err(e) => tracing::warn!("undecodable command ignored: {e}"),
                },
            }
        }
        // The commander's liveness.
        let lost = l.watchdog.lost();
        if lost != was_lost {
            let mut said = Vec::new();
            sim.set_commander_lost(lost, &mut said);
            l.say(said);
            l.log(if lost { EventKind::CommanderLost } else { EventKind::CommanderBack });
            was_lost = lost;
        }
        // Time runs only as far as the heartbeat allows.
        if l.may_step() {
            if l.opts.realtime {
                let due = Duration::from_secs_f64(l.now + l.opts.dt - l.start_time);
                if let Some(wait) = due.checked_sub(l.started.elapsed()) {
                    std::thread::sleep(wait);
                }
            }
            let q0 = sim.q.clone();
            l.now += l.opts.dt;
            // Progress at 10 Hz and states at 50 Hz of simulated time.
            let crossed = |rate: f64| (l.now * rate).floor() > ((l.now - l.opts.dt) * rate).floor();
            let progress = crossed(10.0);
            let mut said = Vec::new();
            sim.step(l.now, progress, &mut said);
            if sim.q != q0 {
                l.log(EventKind::Moved);
            }
            l.say(said);
            // The clock with the states, and where time stops for the heartbeat (so that the
            // commander sees the time it is to catch up with): one per physics step was
            // 240 messages a simulated second for nothing.
            if crossed(50.0) || !l.may_step() {
                l.out.clock(l.now);
            }
            if crossed(50.0) {
                l.publish_state(&sim);
            }
            if crossed(10.0) {
                l.publish_truth(&sim);
            }
        }
        // The mode on every change, and at 10 Hz of wall time.
        let mode = sim.mode();
        if mode != last_mode || mode_sent.elapsed() >= Duration::from_millis(100) {
            l.publish_mode(&sim);
            last_mode = mode;
            mode_sent = Instant::now();
        }
    }
}
