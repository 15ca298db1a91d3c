//! `MachineClient`: what skills use to drive a machine over zenoh — send a command and follow
//! it to its result (with timeout and cancel), read the latest joint, gripper and driver
//! state, follow the machine clock, and keep the heartbeat going.
//!
//! The heartbeat runs on its own thread, at 20 Hz and whenever its stamp has moved on 20 ms
//! of machine time. Its stamp is the machine time the commander
//! has caught up with: by default the latest clock it received ([`Pacing::Free`]: a simulator
//! runs as fast as it can), or the time the tick loop last acknowledged
//! ([`Pacing::Acknowledged`]: a simulator never runs more than 250 ms ahead of the tree, so
//! planning costs no simulated time). In that mode the beat also stops when the tick loop has
//! not acknowledged for more than a second of machine time, so a hung tree stops the machine.

use crate::cloud::PointCloud;
use crate::geometry::Pose;
use crate::wire::keys::Keys;
use crate::wire::messages::{
    Action, Command, DriverState, Feedback, GripperState, Heartbeat, Status, VERSION, decode_versioned,
};
use crate::wire::ros::{Clock, JointState, PointCloud2, PoseStamped, Time};
use crate::wire::{WireError, decode, encode};
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use zenoh::qos::{CongestionControl, Priority};
use zenoh::sample::SampleKind;
use zenoh::{Session, Wait};

/// The heartbeat's period when its stamp stands still.
const BEAT_EVERY: Duration = Duration::from_millis(50);
/// How far the stamp moves on, machine seconds, before a beat goes out at once.
const BEAT_STEP: f64 = 0.02;
/// How often the heartbeat looks at the stamp.
const BEAT_POLL: Duration = Duration::from_millis(3);

/// How the heartbeat's stamp follows the machine clock.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pacing {
    /// The latest clock received.
    Free,
    /// The time last passed to [`MachineClient::acknowledge`].
    Acknowledged,
}

/// Why a client call failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ClientError {
    /// The driver refused the command; nothing moved.
    #[error("command {id} ({what}) rejected: {reason}")]
    Rejected {
        /// Command id.
        id: u64,
        /// Command kind.
        what: &'static str,
        /// The driver's reason.
        reason: String,
    },
    /// The command ended without finishing.
    #[error("command {id} ({what}) aborted: {reason}")]
    Aborted {
        /// Command id.
        id: u64,
        /// Command kind.
        what: &'static str,
        /// The driver's reason.
        reason: String,
    },
    /// No answer in time.
    #[error("timed out after {0:?} waiting for {1}")]
    Timeout(Duration, String),
    /// The driver's liveliness token is gone.
    #[error("the driver is gone")]
    DriverLost,
    /// A zenoh call failed.
    #[error("zenoh: {0}")]
    Zenoh(String),
    /// A reply could not be decoded.
    #[error(transparent)]
    Wire(#[from] WireError),
}

#[derive(Default)]
struct State {
    feedback: HashMap<u64, Status>,
    joints: Option<JointState>,
    gripper: Option<GripperState>,
    driver: Option<DriverState>,
    clock: Option<f64>,
    acknowledged: f64,
    driver_alive: Option<bool>,
}

struct Shared {
    state: Mutex<State>,
    changed: Condvar,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn update(&self, f: impl FnOnce(&mut State)) {
        f(&mut self.lock());
        self.changed.notify_all();
    }
}

/// Subscribes to `key`, decoding each sample with `decode` and folding it into the shared
/// state with `apply` (undecodable samples are dropped with a warning).
fn subscribe<T: 'static>(
    session: &Session,
    key: String,
    shared: &Arc<Shared>,
    decode: fn(&[u8]) -> Result<T, WireError>,
    apply: fn(&mut State, T),
) -> zenoh::Result<zenoh::pubsub::Subscriber<()>> {
    let sh = shared.clone();
    session
        .declare_subscriber(key)
        .callback(move |sample| match decode(&sample.payload().to_bytes()) {
            Ok(m) => sh.update(|s| apply(s, m)),
            Err(e) => tracing::warn!("{}: {e}", sample.key_expr()),
        })
        .wait()
}

/// A connection to one machine's driver.
pub struct MachineClient {
    session: Session,
    keys: Keys,
    commands: zenoh::pubsub::Publisher<'static>,
    shared: Arc<Shared>,
    next_id: AtomicU64,
    stop: Arc<AtomicBool>,
    beat: Option<JoinHandle<()>>,
    _subscribers: Vec<zenoh::pubsub::Subscriber<()>>,
    _driver_watch: zenoh::pubsub::Subscriber<()>,
    _token: zenoh::liveliness::LivelinessToken,
}

impl MachineClient {
    /// Connects to `machine`'s driver over `session`: declares the commander's liveliness
    /// token, starts the heartbeat, and waits until the driver is there and its clock runs.
    pub fn connect(session: &Session, machine: &str, pacing: Pacing, timeout: Duration) -> Result<Self, ClientError> {
        let keys = Keys::new(machine)?;
        let z = |e: zenoh::Error| ClientError::Zenoh(e.to_string());
        let shared = Arc::new(Shared { state: Mutex::new(State::default()), changed: Condvar::new() });
        let subs = vec![
            subscribe(session, keys.feedback(), &shared, decode_versioned::<Feedback>, |s, f| {
                // A final status is never overwritten by a late progress report.
                if !s.feedback.get(&f.id).is_some_and(Status::is_final) {
                    s.feedback.insert(f.id, f.status);
                }
            })
            .map_err(z)?,
            subscribe(session, keys.joint_states(), &shared, decode::<JointState>, |s, j| s.joints = Some(j))
                .map_err(z)?,
            subscribe(session, keys.gripper_state(), &shared, decode_versioned::<GripperState>, |s, g| {
                s.gripper = Some(g)
            })
            .map_err(z)?,
            subscribe(session, keys.driver_state(), &shared, decode_versioned::<DriverState>, |s, d| {
                s.driver = Some(d)
            })
            .map_err(z)?,
            subscribe(session, keys.clock(), &shared, decode::<Clock>, |s, c| {
                let t = c.clock.as_secs();
                s.clock = Some(s.clock.map_or(t, |c| c.max(t)));
            })
            .map_err(z)?,
        ];
        let sh = shared.clone();
        let driver_watch = session
            .liveliness()
            .declare_subscriber(keys.driver_alive())
            .history(true)
            .callback(move |s| {
                let alive = s.kind() == SampleKind::Put;
                sh.update(|st| st.driver_alive = Some(alive));
            })
            .wait()
            .map_err(z)?;
        let token = session.liveliness().declare_token(keys.commander_alive()).wait().map_err(z)?;
        let express = |key: String| {
            session
                .declare_publisher(key)
                .congestion_control(CongestionControl::Block)
                .priority(Priority::InteractiveHigh)
                .express(true)
                .wait()
        };
        let commands = express(keys.command()).map_err(z)?;
        let heartbeat = express(keys.heartbeat()).map_err(z)?;
        let stop = Arc::new(AtomicBool::new(false));
        let (st, sh) = (stop.clone(), shared.clone());
        let beat = std::thread::Builder::new()
            .name("cairn-heartbeat".into())
            .spawn(move || {
                let mut seq = 0u64;
                let mut last: Option<(f64, Instant)> = None;
                while !st.load(Ordering::SeqCst) {
                    let stamp = {
                        let s = sh.lock();
                        let clock = s.clock.unwrap_or(0.0);
                        match pacing {
                            Pacing::Free => Some(clock),
                            // A tree that stopped acknowledging for a second of machine time
                            // is hung: stop beating so that the driver stops the machine.
                            Pacing::Acknowledged => (clock - s.acknowledged <= 1.0).then_some(s.acknowledged),
                        }
                    };
                    // A beat at least every `BEAT_EVERY`, and as soon as the stamp has moved
                    // on by `BEAT_STEP`: a simulator paced by the beat runs as fast as its
                    // physics, not at most the lead and look-ahead per beat period (with a
                    // beat every 50 ms, about 9× real time).
                    let due = |stamp: f64| {
                        last.is_none_or(|(s, at): (f64, Instant)| stamp - s >= BEAT_STEP || at.elapsed() >= BEAT_EVERY)
                    };
                    if let Some(stamp) = stamp.filter(|&s| due(s)) {
                        seq += 1;
                        let hb = Heartbeat { version: VERSION, seq, stamp: Time::from_secs(stamp) };
                        let _ = heartbeat.put(encode(&hb)).wait();
                        last = Some((stamp, Instant::now()));
                    }
                    std::thread::sleep(BEAT_POLL);
                }
            })
            .map_err(|e| ClientError::Zenoh(e.to_string()))?;
        let client = MachineClient {
            session: session.clone(),
            keys,
            commands,
            shared,
            next_id: AtomicU64::new(1),
            stop,
            beat: Some(beat),
            _subscribers: subs,
            _driver_watch: driver_watch,
            _token: token,
        };
        client.wait_for(timeout, "the driver and its clock", |s| {
            s.driver_alive == Some(true) && s.clock.is_some() && s.driver.is_some()
        })?;
        // Let the first heartbeats arrive before any command does.
        std::thread::sleep(Duration::from_millis(120));
        Ok(client)
    }

    fn wait_for(&self, timeout: Duration, what: &str, mut done: impl FnMut(&State) -> bool) -> Result<(), ClientError> {
        let deadline = Instant::now() + timeout;
        let mut s = self.shared.lock();
        loop {
            if done(&s) {
                return Ok(());
            }
            if s.driver_alive == Some(false) {
                return Err(ClientError::DriverLost);
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Err(ClientError::Timeout(timeout, what.to_owned()));
            }
            s = self
                .shared
                .changed
                .wait_timeout(s, left.min(Duration::from_millis(50)))
                .map_or_else(|p| p.into_inner().0, |r| r.0);
        }
    }

    /// Sends a command; follow it with the returned handle.
    pub fn send(&self, action: Action) -> Result<CommandHandle<'_>, ClientError> {
        let id = self.next_id.fetch_add(1, Ordering::SeqCst);
        let what = action.name();
        let c = Command { version: VERSION, id, action };
        self.commands.put(encode(&c)).wait().map_err(|e| ClientError::Zenoh(e.to_string()))?;
        Ok(CommandHandle { client: self, id, what })
    }

    /// Sends a command and waits for its result.
    pub fn run(&self, action: Action, timeout: Duration) -> Result<(), ClientError> {
        self.send(action)?.wait(timeout)
    }

    /// Whether the driver's liveliness token is there (false once it is gone, until a driver
    /// declares it again: a restarted one).
    pub fn driver_alive(&self) -> bool {
        self.shared.lock().driver_alive == Some(true)
    }

    /// Waits for a driver (this one, or one restarted in its place) to be there with its clock
    /// running past the latest time received; returns that time. The commander's heartbeat
    /// keeps going meanwhile, so a resumed driver accepts commands at once.
    pub fn wait_for_driver(&self, timeout: Duration) -> Result<f64, ClientError> {
        let deadline = Instant::now() + timeout;
        let mut s = self.shared.lock();
        while s.driver_alive != Some(true) {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Err(ClientError::Timeout(timeout, "the driver to come back".into()));
            }
            s = self
                .shared
                .changed
                .wait_timeout(s, left.min(Duration::from_millis(50)))
                .map_or_else(|p| p.into_inner().0, |r| r.0);
        }
        let t = s.clock.unwrap_or(0.0);
        drop(s);
        // A resumed driver's clock starts at its snapshot's time, behind ours: let it catch up.
        self.acknowledge(t + 0.2);
        self.wait_until(t + 0.1, deadline.saturating_duration_since(Instant::now()).max(Duration::from_secs(1)))
    }

    /// The latest joint state.
    pub fn joints(&self) -> Option<JointState> {
        self.shared.lock().joints.clone()
    }

    /// The latest gripper state.
    pub fn gripper(&self) -> Option<GripperState> {
        self.shared.lock().gripper.clone()
    }

    /// The latest driver state.
    pub fn driver_state(&self) -> Option<DriverState> {
        self.shared.lock().driver.clone()
    }

    /// The machine clock, s (the latest received).
    pub fn clock(&self) -> Option<f64> {
        self.shared.lock().clock
    }

    /// Tells the heartbeat that the commander has acted on machine time `t` (for
    /// [`Pacing::Acknowledged`]).
    pub fn acknowledge(&self, t: f64) {
        self.shared.update(|s| s.acknowledged = s.acknowledged.max(t));
    }

    /// Waits until the machine clock reaches `t`.
    pub fn wait_until(&self, t: f64, timeout: Duration) -> Result<f64, ClientError> {
        self.wait_for(timeout, &format!("machine time {t:.3} s"), |s| s.clock.is_some_and(|c| c >= t))?;
        Ok(self.clock().unwrap_or(t))
    }

    /// Takes one scan with the LiDAR `lidar`: the points in the world frame, the sensor pose
    /// at capture and the capture time.
    pub fn scan(&self, lidar: &str, timeout: Duration) -> Result<(PointCloud, Pose, f64), ClientError> {
        let key = self.keys.lidar_capture(lidar);
        let replies = self.session.get(&key).timeout(timeout).wait().map_err(|e| ClientError::Zenoh(e.to_string()))?;
        let reply = replies.recv_timeout(timeout).map_err(|e| ClientError::Zenoh(e.to_string()))?;
        let Some(reply) = reply else { return Err(ClientError::Timeout(timeout, format!("a scan from {lidar}"))) };
        let sample = reply
            .result()
            .map_err(|e| ClientError::Zenoh(format!("{key}: {}", String::from_utf8_lossy(&e.payload().to_bytes()))))?;
        let cloud: PointCloud2 = decode(&sample.payload().to_bytes())?;
        let pose: PoseStamped = decode(&sample.attachment().map(|a| a.to_bytes().into_owned()).unwrap_or_default())?;
        let t_world_sensor = pose.pose.to_pose()?;
        let points = cloud.to_cloud()?.transformed(&t_world_sensor);
        Ok((points, t_world_sensor, cloud.header.stamp.as_secs()))
    }
}

impl Drop for MachineClient {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(b) = self.beat.take() {
            let _ = b.join();
        }
    }
}

/// A command in flight.
pub struct CommandHandle<'a> {
    client: &'a MachineClient,
    /// The command's id.
    pub id: u64,
    what: &'static str,
}

impl CommandHandle<'_> {
    /// The latest status, if the driver has said anything yet.
    pub fn status(&self) -> Option<Status> {
        self.client.shared.lock().feedback.get(&self.id).cloned()
    }

    /// Whether the command has ended (succeeded, rejected or aborted).
    pub fn is_done(&self) -> bool {
        self.status().is_some_and(|s| s.is_final())
    }

    /// Waits for the end: Ok when it succeeded.
    pub fn wait(&self, timeout: Duration) -> Result<(), ClientError> {
        let what = format!("command {} ({})", self.id, self.what);
        self.client.wait_for(timeout, &what, |s| s.feedback.get(&self.id).is_some_and(Status::is_final))?;
        match self.status() {
            Some(Status::Succeeded) => Ok(()),
            Some(Status::Rejected(reason)) => Err(ClientError::Rejected { id: self.id, what: self.what, reason }),
            Some(Status::Aborted(reason)) => Err(ClientError::Aborted { id: self.id, what: self.what, reason }),
            _ => Err(ClientError::Timeout(timeout, what)),
        }
    }

    /// Stops the machine (a tree node halted while this command ran).
    pub fn cancel(&self) -> Result<(), ClientError> {
        self.client.send(Action::Stop).map(|_| ())
    }
}
