//! The driver's side of the protocol, shared by the simulator and the hardware bridge: the
//! inbound keys (commands, heartbeats, the commander's liveliness) delivered into the driver
//! loop's channel, the driver's liveliness token, the outbound publishers with the QoS of
//! docs/protocol.md, and the watchdog that decides when the commander is lost.

use crate::wire::keys::Keys;
use crate::wire::messages::{DriverState, Feedback, GripperState, Heartbeat, Mode, Status, VERSION, decode_versioned};
use crate::wire::ros::{Clock, JointState as RosJointState, Time};
use crate::wire::{WireError, encode};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Sender;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::{CongestionControl, Priority};
use zenoh::sample::SampleKind;
use zenoh::{Session, Wait};

/// What arrives from the commander.
#[derive(Debug)]
pub enum Inbound {
    /// A command's bytes.
    Command(Vec<u8>),
    /// A heartbeat's bytes.
    Heartbeat(Vec<u8>),
    /// The commander's liveliness token appeared (true) or went (false).
    Commander(bool),
}

/// The driver's inbound declarations and liveliness token; dropping it undeclares them.
pub struct Ports {
    _inbound: [Subscriber<()>; 3],
    _token: LivelinessToken,
}

/// The driver's publishers.
pub struct Outputs {
    feedback: Publisher<'static>,
    joints: Publisher<'static>,
    gripper: Publisher<'static>,
    state: Publisher<'static>,
    clock: Publisher<'static>,
}

/// A publisher with the driver's QoS: interactive-high, `cc` congestion control, batched
/// (not express: an express put is its own write to the socket, 0.25 ms each over loopback
/// TCP on this machine, which cost a simulator at 50 Hz of joint and gripper states more than
/// its physics; batched, the transmit thread takes what has queued in one write).
pub fn publisher(session: &Session, key: String, cc: CongestionControl) -> zenoh::Result<Publisher<'static>> {
    session.declare_publisher(key).congestion_control(cc).priority(Priority::InteractiveHigh).express(false).wait()
}

impl Ports {
    /// Declares the driver's keys on `session`: what arrives goes into `tx` through `wrap`;
    /// returns the declarations to keep, and the publishers.
    pub fn declare<T: Send + 'static>(
        session: &Session,
        keys: &Keys,
        tx: Sender<T>,
        wrap: fn(Inbound) -> T,
    ) -> zenoh::Result<(Ports, Outputs)> {
        let t = tx.clone();
        let commands = session
            .declare_subscriber(keys.command())
            .callback(move |s| {
                let _ = t.send(wrap(Inbound::Command(s.payload().to_bytes().into_owned())));
            })
            .wait()?;
        let t = tx.clone();
        let heartbeats = session
            .declare_subscriber(keys.heartbeat())
            .callback(move |s| {
                let _ = t.send(wrap(Inbound::Heartbeat(s.payload().to_bytes().into_owned())));
            })
            .wait()?;
        let commander = session
            .liveliness()
            .declare_subscriber(keys.commander_alive())
            .history(true)
            .callback(move |s| {
                let _ = tx.send(wrap(Inbound::Commander(s.kind() == SampleKind::Put)));
            })
            .wait()?;
        let token = session.liveliness().declare_token(keys.driver_alive()).wait()?;
        let out = Outputs {
            feedback: publisher(session, keys.feedback(), CongestionControl::Block)?,
            joints: publisher(session, keys.joint_states(), CongestionControl::Drop)?,
            gripper: publisher(session, keys.gripper_state(), CongestionControl::Drop)?,
            state: publisher(session, keys.driver_state(), CongestionControl::Block)?,
            clock: publisher(session, keys.clock(), CongestionControl::Block)?,
        };
        Ok((Ports { _inbound: [commands, heartbeats, commander], _token: token }, out))
    }
}

impl Outputs {
    /// Sends one command's feedback.
    pub fn feedback(&self, id: u64, now: f64, status: Status) {
        let f = Feedback { version: VERSION, id, stamp: Time::from_secs(now), status };
        if let Err(e) = self.feedback.put(encode(&f)).wait() {
            tracing::warn!("feedback for command {id} not sent: {e}");
        }
    }

    /// Publishes the joint states.
    pub fn joints(&self, js: &RosJointState) {
        let _ = self.joints.put(encode(js)).wait();
    }

    /// Publishes the gripper state.
    pub fn gripper(&self, g: &GripperState) {
        let _ = self.gripper.put(encode(g)).wait();
    }

    /// Publishes the driver's mode, and the clock with it (so that a commander learns the time
    /// even while time stands still).
    pub fn mode(&self, now: f64, mode: Mode, active: u64) {
        let s = DriverState { version: VERSION, stamp: Time::from_secs(now), mode, active };
        let _ = self.state.put(encode(&s)).wait();
        self.clock(now);
    }

    /// Publishes the clock.
    pub fn clock(&self, now: f64) {
        let _ = self.clock.put(encode(&Clock { clock: Time::from_secs(now) })).wait();
    }
}

/// A driver's loop on its own thread and the flag that stops it; dropping it stops the loop
/// and waits for the thread.
pub struct LoopThread {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl LoopThread {
    /// Runs `body` on a thread named `name`; `body` returns when the flag it is given is set.
    pub fn spawn(name: &str, body: impl FnOnce(&AtomicBool) + Send + 'static) -> std::io::Result<Self> {
        let stop = Arc::new(AtomicBool::new(false));
        let s = stop.clone();
        let thread = std::thread::Builder::new().name(name.into()).spawn(move || body(&s))?;
        Ok(LoopThread { stop, thread: Some(thread) })
    }

    /// Stops the loop and waits for its thread.
    pub fn stop(self) {}
}

impl Drop for LoopThread {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Decides whether the commander is lost: no heartbeat for longer than the timeout (wall
/// time), or its liveliness token gone. Before the first heartbeat it is lost.
#[derive(Debug, Clone)]
pub struct Watchdog {
    timeout: Duration,
    /// Wall time of the last heartbeat and the latest stamp seen.
    last: Option<(Instant, f64)>,
    /// Whether the token is there (None: never seen).
    token: Option<bool>,
}

impl Watchdog {
    /// A watchdog with this heartbeat timeout.
    pub fn new(timeout: Duration) -> Self {
        Watchdog { timeout, last: None, token: None }
    }

    /// Takes in a heartbeat's bytes; returns its stamp.
    pub fn beat(&mut self, bytes: &[u8]) -> Result<f64, WireError> {
        let h = decode_versioned::<Heartbeat>(bytes)?;
        let stamp = h.stamp.as_secs();
        self.last = Some((Instant::now(), self.last.map_or(stamp, |(_, s)| s.max(stamp))));
        Ok(stamp)
    }

    /// The commander's token appeared or went.
    pub fn token(&mut self, alive: bool) {
        self.token = Some(alive);
    }

    /// The latest heartbeat stamp (the commander's reading of the machine clock).
    pub fn last_stamp(&self) -> Option<f64> {
        self.last.map(|(_, s)| s)
    }

    /// Whether the commander is lost now.
    pub fn lost(&self) -> bool {
        let stale = self.last.is_none_or(|(wall, _)| wall.elapsed() > self.timeout);
        stale || self.token == Some(false)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_commander_is_lost_before_its_first_beat_after_a_stale_one_and_without_its_token() {
        let mut w = Watchdog::new(Duration::from_millis(30));
        assert!(w.lost());
        let hb = Heartbeat { version: VERSION, seq: 1, stamp: Time::from_secs(2.5) };
        assert_eq!(w.beat(&encode(&hb)).unwrap(), 2.5);
        assert!(!w.lost());
        w.token(false);
        assert!(w.lost());
        w.token(true);
        assert!(!w.lost());
        std::thread::sleep(Duration::from_millis(40));
        assert!(w.lost());
        assert!(w.beat(&[0, 1, 0]).is_err());
        assert_eq!(w.last_stamp(), Some(2.5));
    }
}
