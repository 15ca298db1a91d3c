//! The driver's safety checks: every command is checked against the machine before anything
//! moves — joint names and limits, joint rates, the workspace, NaN or infinity, clamp force and
//! aperture, the payload — and refused with a reason a person can act on. Both drivers (the
//! simulator and the hardware bridge) call these, so they refuse the same things.

use crate::machine::{JointState, Kinematics, MachineDescription};
use crate::wire::ros::JointTrajectory;

/// Where the tool may go.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Workspace {
    /// Lowest TCP height, m (the ground is at 0; stones are gripped just above it).
    pub min_tcp_z: f64,
    /// Farthest TCP from the turn axis, m.
    pub max_radius: f64,
    /// Longest trajectory, s.
    pub max_duration: f64,
}

impl Default for Workspace {
    fn default() -> Self {
        Workspace { min_tcp_z: -0.3, max_radius: 12.0, max_duration: 600.0 }
    }
}

/// A trajectory resolved to full joint states: the current state at time 0, then each point.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmPlan {
    /// (seconds from start, full joint state), strictly increasing in time.
    pub knots: Vec<(f64, JointState)>,
}

impl ArmPlan {
    /// Total duration, s.
    pub fn duration(&self) -> f64 {
        self.knots.last().map_or(0.0, |k| k.0)
    }

    /// The state at `t` seconds from the start: linear between knots, the last knot after the
    /// end.
    pub fn at(&self, t: f64) -> JointState {
        let k = &self.knots;
        let Some(i) = k.iter().position(|(tk, _)| *tk >= t) else {
            return k.last().map_or(JointState(Vec::new()), |l| l.1.clone());
        };
        if i == 0 {
            return k[0].1.clone();
        }
        let ((t0, q0), (t1, q1)) = (&k[i - 1], &k[i]);
        let s = ((t - t0) / (t1 - t0)).clamp(0.0, 1.0);
        JointState(q0.0.iter().zip(&q1.0).map(|(a, b)| a + (b - a) * s).collect())
    }
}

/// Rate checks allow this much over the machine's rates (rounding in a planner's timing).
const RATE_SLACK: f64 = 1.01;

/// Checks a trajectory from the current state `q` and resolves it. Joints the trajectory does
/// not name hold their current position. `load` is the measured gripper load (N).
pub fn check_trajectory(
    machine: &MachineDescription,
    kin: &Kinematics,
    ws: &Workspace,
    q: &JointState,
    load: f64,
    traj: &JointTrajectory,
) -> Result<ArmPlan, String> {
    traj.validate().map_err(|e| e.to_string())?;
    let names = kin.joint_names();
    let index: Vec<usize> = traj
        .joint_names
        .iter()
        .map(|n| {
            names
                .iter()
                .position(|m| m == n)
                .ok_or_else(|| format!("no joint named `{n}` (joints: {})", names.join(", ")))
        })
        .collect::<Result<_, _>>()?;
    let capacity = machine.payload_max.value * 9.81;
    if load > capacity {
        return Err(format!(
            "payload {:.0} kg is above the machine's capacity of {:.0} kg",
            load / 9.81,
            machine.payload_max.value
        ));
    }
    let mut knots = vec![(0.0, q.clone())];
    for (k, p) in traj.points.iter().enumerate() {
        let t = p.time_from_start.as_secs();
        if !(t.is_finite() && t <= ws.max_duration) {
            return Err(format!("point {k}: time {t} s is beyond the {:.0} s limit", ws.max_duration));
        }
        let mut full = knots[knots.len() - 1].1.clone();
        for (&i, v) in index.iter().zip(&p.positions) {
            if !v.is_finite() {
                return Err(format!("point {k}: joint `{}` position is not finite", names[i]));
            }
            full.0[i] = *v;
        }
        for v in p.velocities.iter().chain(&p.accelerations).chain(&p.effort) {
            if !v.is_finite() {
                return Err(format!("point {k}: a velocity, acceleration or effort is not finite"));
            }
        }
        kin.check_limits(&full).map_err(|e| format!("point {k}: {e}"))?;
        if t <= 0.0 {
            // A point at time 0 must be where the machine is.
            if full.0.iter().zip(&q.0).any(|(a, b)| (a - b).abs() > 1e-3) {
                return Err(format!("point {k} at time 0 is not the current state"));
            }
            continue;
        }
        knots.push((t, full));
    }
    let rates = kin.max_rates();
    for w in knots.windows(2) {
        let ((t0, q0), (t1, q1)) = (&w[0], &w[1]);
        let dt = t1 - t0;
        for (j, (a, b)) in q0.0.iter().zip(&q1.0).enumerate() {
            let rate = (b - a).abs() / dt;
            if rate > rates[j] * RATE_SLACK {
                return Err(format!(
                    "joint `{}` moves at {rate:.3}/s between {t0:.2} s and {t1:.2} s; its rate limit is {:.3}/s",
                    names[j], rates[j]
                ));
            }
        }
    }
    let plan = ArmPlan { knots };
    // The workspace along the way, every 0.1 s and at every knot.
    let steps = (plan.duration() / 0.1).ceil() as usize;
    let times = (0..=steps).map(|i| i as f64 * 0.1).chain(plan.knots.iter().map(|k| k.0));
    for t in times {
        let tcp = kin.tcp_pose(&plan.at(t)).map_err(|e| e.to_string())?.translation.vector;
        if tcp.z < ws.min_tcp_z {
            return Err(format!(
                "the TCP goes to z = {:.3} m at {t:.2} s, below the workspace floor {:.2} m",
                tcp.z, ws.min_tcp_z
            ));
        }
        let r = tcp.xy().norm();
        if r > ws.max_radius {
            return Err(format!("the TCP goes {r:.2} m from the turn axis at {t:.2} s, beyond {:.2} m", ws.max_radius));
        }
    }
    Ok(plan)
}

/// Checks a close command's clamp force (N).
pub fn check_close(machine: &MachineDescription, force: f64) -> Result<(), String> {
    let max = machine.gripper.clamp_force.max;
    if !(force > 0.0 && force <= max) {
        return Err(format!("clamp force {force} N is outside (0, {max}] N"));
    }
    Ok(())
}

/// Checks an open command's aperture (m); returns the jaw angle for it.
pub fn check_open(machine: &MachineDescription, aperture: f64) -> Result<f64, String> {
    machine.gripper.angle_for_aperture(aperture).ok_or_else(|| {
        format!("aperture {aperture} m is outside what the jaws allow (up to {} m)", machine.gripper.max_aperture.value)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::ros::{Header, JointTrajectoryPoint, Time};

    fn setup() -> (MachineDescription, Kinematics, JointState) {
        let m = MachineDescription::heap().unwrap();
        let k = m.kinematics().unwrap();
        // Boom up, dipper folded: TCP well above the ground.
        let q = JointState(vec![0.0, -0.8, 1.2, 0.5, 0.6, 0.0, 0.0]);
        (m, k, q)
    }

    fn traj(points: &[(f64, f64)]) -> JointTrajectory {
        JointTrajectory {
            header: Header::default(),
            joint_names: vec!["turn".into()],
            points: points
                .iter()
                .map(|&(t, v)| JointTrajectoryPoint {
                    positions: vec![v],
                    time_from_start: Time::from_secs(t),
                    ..Default::default()
                })
                .collect(),
        }
    }

    #[test]
    fn a_slow_turn_passes_and_is_interpolated() {
        let (m, k, q) = setup();
        let plan = check_trajectory(&m, &k, &Workspace::default(), &q, 0.0, &traj(&[(1.0, 0.5), (2.0, 1.0)])).unwrap();
        assert_eq!(plan.knots.len(), 3);
        assert!((plan.at(0.5).0[0] - 0.25).abs() < 1e-12);
        assert_eq!(plan.at(5.0).0[0], 1.0);
        assert_eq!(plan.at(0.5).0[1], -0.8); // unnamed joints hold
    }

    #[test]
    fn refusals_say_why() {
        let (m, k, q) = setup();
        let ws = Workspace::default();
        let err = |t: &JointTrajectory, load: f64| check_trajectory(&m, &k, &ws, &q, load, t).unwrap_err();
        assert!(err(&traj(&[(0.1, 1.0)]), 0.0).contains("rate limit"));
        assert!(err(&traj(&[(1.0, f64::NAN)]), 0.0).contains("not finite"));
        assert!(err(&traj(&[(1.0, 0.1)]), 40_000.0).contains("capacity"));
        let mut boom = traj(&[(20.0, 0.9)]);
        boom.joint_names[0] = "boom".into();
        assert!(err(&boom, 0.0).contains("outside its limits"));
        boom.joint_names[0] = "stick".into();
        assert!(err(&boom, 0.0).contains("no joint named `stick`"));
        // Dipper stretched and boom down: the TCP dives into the ground.
        let mut dive = JointTrajectory { joint_names: vec!["boom".into(), "dipper".into()], ..traj(&[]) };
        dive.points = vec![JointTrajectoryPoint {
            positions: vec![0.4, 0.7],
            time_from_start: Time::from_secs(30.0),
            ..Default::default()
        }];
        assert!(err(&dive, 0.0).contains("workspace floor"));
        assert!(check_close(&m, 0.0).is_err() && check_close(&m, 1e9).is_err() && check_close(&m, 2e4).is_ok());
        assert!(check_open(&m, -1.0).is_err() && check_open(&m, 1.0).is_ok());
    }
}
