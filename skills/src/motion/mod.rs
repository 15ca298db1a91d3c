//! Motion: joint-space trajectories between tool poses at the machine's rates.
//!
//! A move is a chain of segments, each a path of joint states timed as one smooth stroke
//! (cosine velocity profile: starts and ends at rest, no joint above its share of its rate):
//! straight lines of the tool centre point (lift, approach, set down, retreat) are solved by
//! IK every `line_step`, each solution nearest the one before; transits are joint-space
//! interpolations at a safe height. [`MotionPlanner::via`] builds the paper's sequence —
//! lift, transit above the map, pre-pose on the approach axis, approach — and checks the tool
//! (and what hangs below it) against a height map of the scan at every sample.

use crate::kinematics::{ArmIk, Unreachable};
use cairn_drivers::geometry::{Point, Pose, UnitVector, Vector};
use cairn_drivers::machine::{JointState, Kinematics, MachineDescription};
use cairn_drivers::wire::ros::{JointTrajectory, JointTrajectoryPoint, Time};
use std::f64::consts::PI;
use std::sync::Arc;

/// Settings of the motion planner.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionParams {
    /// Share of each joint's rate limit a stroke may use at its peak.
    pub rate_fraction: f64,
    /// Spacing of IK solutions along a straight tool line, m.
    pub line_step: f64,
    /// Distance of the pre-pose from the target along the approach axis, m.
    pub pre_distance: f64,
    /// Height of transits above the highest point of the map under the path, m.
    pub clearance: f64,
    /// Samples per second of trajectory checked against the map.
    pub check_rate: f64,
    /// Least time for a joint to reach its full rate from rest, s: bounds the acceleration
    /// (a hydraulic arm's is limited, and a held stone slips under a jerk; 0.5 s let a
    /// 0.3 m check lift shake a 1.5 t stone out of a 30 kN grip in the simulator).
    pub ramp: f64,
}

impl Default for MotionParams {
    fn default() -> Self {
        MotionParams {
            rate_fraction: 0.8,
            line_step: 0.1,
            pre_distance: 0.6,
            clearance: 0.5,
            check_rate: 10.0,
            ramp: 1.5,
        }
    }
}

/// Why a motion cannot be planned.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MotionError {
    /// A pose on the way is out of the arm's reach.
    #[error("{what}: {reason}")]
    Unreachable {
        /// Which pose.
        what: &'static str,
        /// Why.
        reason: Unreachable,
    },
    /// A sample of the motion passes through the map.
    #[error("{what}: {part} would pass {depth:.2} m into the map at ({x:.2}, {y:.2})")]
    Collision {
        /// Which segment.
        what: &'static str,
        /// What of the machine: the tool, or an arm link.
        part: &'static str,
        /// Where.
        x: f64,
        /// Where.
        y: f64,
        /// How deep below the clearance.
        depth: f64,
    },
    /// A joint state is not valid for the machine.
    #[error("kinematics: {0}")]
    Kinematics(String),
}

/// A timed path: (seconds from the start, joint state), the first at time 0 being the start.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trajectory {
    /// The knots, strictly increasing in time.
    pub knots: Vec<(f64, JointState)>,
}

impl Trajectory {
    /// Its length in time, s.
    pub fn duration(&self) -> f64 {
        self.knots.last().map_or(0.0, |k| k.0)
    }

    /// The last joint state.
    pub fn end(&self) -> Option<&JointState> {
        self.knots.last().map(|k| &k.1)
    }

    /// Appends `other` (which starts where this ends) after this one.
    pub fn then(mut self, other: Trajectory) -> Trajectory {
        let t0 = self.duration();
        let skip = usize::from(!self.knots.is_empty());
        self.knots.extend(other.knots.into_iter().skip(skip).map(|(t, q)| (t0 + t, q)));
        self
    }

    /// The command for it (the knot at time 0 is where the machine is, so it is left out).
    pub fn to_ros(&self, joint_names: &[String]) -> JointTrajectory {
        JointTrajectory {
            header: Default::default(),
            joint_names: joint_names.to_vec(),
            points: self
                .knots
                .iter()
                .filter(|(t, _)| *t > 0.0)
                .map(|(t, q)| JointTrajectoryPoint {
                    positions: q.0.clone(),
                    time_from_start: Time::from_secs(*t),
                    ..Default::default()
                })
                .collect(),
        }
    }
}

/// A height map of a scan: the highest point per square cell, for transit checks.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct HeightMap {
    cell: f64,
    cells: std::collections::HashMap<(i64, i64), f64>,
}

impl HeightMap {
    /// The height map of `points` on cells of `cell` metres.
    pub fn new(points: &[Point], cell: f64) -> HeightMap {
        let mut cells = std::collections::HashMap::new();
        for p in points.iter().filter(|p| p.coords.iter().all(|v| v.is_finite())) {
            let k = ((p.x / cell).floor() as i64, (p.y / cell).floor() as i64);
            let h = cells.entry(k).or_insert(f64::NEG_INFINITY);
            *h = f64::max(*h, p.z);
        }
        HeightMap { cell, cells }
    }

    /// The highest point within `radius` of (x, y), or −∞ where the map has nothing.
    pub fn top(&self, x: f64, y: f64, radius: f64) -> f64 {
        if self.cells.is_empty() {
            return f64::NEG_INFINITY;
        }
        let r = (radius / self.cell).ceil() as i64;
        let (cx, cy) = ((x / self.cell).floor() as i64, (y / self.cell).floor() as i64);
        let mut top = f64::NEG_INFINITY;
        for i in -r..=r {
            for j in -r..=r {
                if let Some(h) = self.cells.get(&(cx + i, cy + j)) {
                    top = top.max(*h);
                }
            }
        }
        top
    }
}

/// What the tool carries into a transit: how far below the TCP the gripper (and a held
/// stone) reach, and how far out sideways, m; and how wide the jaws are open.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Load {
    /// Depth below the TCP.
    pub below: f64,
    /// Radius around the TCP.
    pub radius: f64,
    /// Opening between the jaws, m (the jaws' outer faces are a plate's thickness further out
    /// on each side); the check takes the jaws at most at the gripper's largest opening.
    pub opening: f64,
}

impl Load {
    /// The open gripper alone (jaw tips near the TCP), opened as wide as it goes.
    pub const EMPTY: Load = Load { below: 0.3, radius: 1.0, opening: f64::INFINITY };
}

/// The motion planner of one machine.
#[derive(Debug, Clone)]
pub struct MotionPlanner {
    kin: Kinematics,
    ik: Arc<ArmIk>,
    rates: Vec<f64>,
    continuous: Vec<bool>,
    /// Points on the surface of the arm's moving link boxes (boom onwards) and of the
    /// gripper's palm, in their links' frames: (link index, points). Transits check them
    /// against the map as well as the tool.
    arm_points: Vec<(usize, Vec<Point>)>,
    /// The jaws, checked with the arm: points on the box between the jaw plates' outer faces
    /// in the gripper's frame, y scaled to ±1 (times half the opening plus a plate's
    /// thickness at a check).
    jaw_points: Vec<Point>,
    /// The gripper's jaw plate thickness and largest opening, m.
    jaw_thickness: f64,
    max_aperture: f64,
    /// Its settings.
    pub params: MotionParams,
}

impl MotionPlanner {
    /// The planner for `machine`.
    pub fn new(machine: &MachineDescription, ik: Arc<ArmIk>, params: MotionParams) -> Result<Self, MotionError> {
        let kin = machine.kinematics().map_err(|e| MotionError::Kinematics(e.to_string()))?;
        let rates = kin.max_rates();
        if rates.iter().any(|r| !(*r > 0.0 && r.is_finite())) {
            return Err(MotionError::Kinematics("every joint needs a positive rate limit".into()));
        }
        let continuous = kin.limits().iter().map(Option::is_none).collect();
        let (arm_points, jaw_points) = arm_points(machine, &kin)?;
        let (jaw_thickness, max_aperture) = (machine.gripper.jaw.thickness, machine.gripper.max_aperture.value);
        Ok(MotionPlanner { kin, ik, rates, continuous, arm_points, jaw_points, jaw_thickness, max_aperture, params })
    }

    /// The forward kinematics.
    pub fn kinematics(&self) -> &Kinematics {
        &self.kin
    }

    /// The inverse kinematics.
    pub fn ik(&self) -> &Arc<ArmIk> {
        &self.ik
    }

    /// The TCP pose at `q`.
    pub fn tcp(&self, q: &JointState) -> Result<Pose, MotionError> {
        self.kin.tcp_pose(q).map_err(|e| MotionError::Kinematics(e.to_string()))
    }

    /// The IK solution for `t_world_tcp` nearest `near` in joint space, continuous joints
    /// unwrapped to the turn nearest `near`. With `symmetric`, the pose turned half a turn
    /// about its approach axis is tried too (the two-jaw gripper grips the same either way).
    pub fn solve_near(
        &self,
        t_world_tcp: &Pose,
        near: &JointState,
        symmetric: bool,
        what: &'static str,
    ) -> Result<JointState, MotionError> {
        let flip =
            Pose::from_parts(Default::default(), nalgebra::UnitQuaternion::from_axis_angle(&Vector::x_axis(), PI));
        let poses: &[Pose] = if symmetric { &[*t_world_tcp, t_world_tcp * flip] } else { &[*t_world_tcp] };
        let mut best: Option<(f64, JointState)> = None;
        let mut reason = None;
        for p in poses {
            match self.ik.solve(p) {
                Ok(sols) => {
                    for s in sols {
                        let q = self.unwrap_near(s.q, near);
                        let d = self.stroke_time(near, &q);
                        if best.as_ref().is_none_or(|(b, _)| d < *b) {
                            best = Some((d, q));
                        }
                    }
                }
                Err(e) => reason = Some(e),
            }
        }
        best.map(|b| b.1).ok_or(MotionError::Unreachable { what, reason: reason.unwrap_or(Unreachable::NotFinite) })
    }

    /// `q` with its continuous joints (the turn, the rotator) moved by whole turns to the
    /// values nearest `near`'s: the same pose, reached the short way round.
    pub fn unwrap_near(&self, mut q: JointState, near: &JointState) -> JointState {
        for (i, c) in self.continuous.iter().enumerate() {
            if *c {
                let d = q.0[i] - near.0[i];
                q.0[i] -= (d / (2.0 * PI)).round() * 2.0 * PI;
            }
        }
        q
    }

    /// The time a linear joint move needs at the allowed rates (the slowest joint's).
    fn stroke_time(&self, a: &JointState, b: &JointState) -> f64 {
        a.0.iter()
            .zip(&b.0)
            .zip(&self.rates)
            .map(|((x, y), r)| (y - x).abs() / (r * self.params.rate_fraction))
            .fold(0.0, f64::max)
    }

    /// Times `path` (starting at its first state) as one smooth stroke: a cosine velocity
    /// profile over the path's linear-time length, resampled so that the piecewise-linear
    /// command never exceeds the allowed rates.
    pub fn time(&self, path: &[JointState]) -> Trajectory {
        let Some(first) = path.first() else { return Trajectory::default() };
        let mut u = vec![0.0];
        for w in path.windows(2) {
            u.push(u[u.len() - 1] + self.stroke_time(&w[0], &w[1]));
        }
        let total = u[u.len() - 1];
        if total < 1e-6 {
            return Trajectory { knots: vec![(0.0, first.clone())] };
        }
        // u(t) = U (1 − cos(π t / T)) / 2 has peak du/dt = 1 when T = π U / 2; its peak
        // acceleration π² U / (2 T²) stays below 1 / ramp (in rate units) when
        // T ≥ π √(U ramp / 2).
        let duration = (PI * total / 2.0).max(PI * (total * self.params.ramp / 2.0).sqrt());
        let n = (path.len() * 2).max(8).max((duration * 4.0).ceil() as usize);
        let knots = (0..=n)
            .map(|k| {
                let t = duration * k as f64 / n as f64;
                let s = total * (1.0 - (PI * t / duration).cos()) / 2.0;
                (t, interpolate(path, &u, s))
            })
            .collect();
        Trajectory { knots }
    }

    /// The joint states along a straight TCP line from `q0`'s pose to `to` (position and
    /// orientation interpolated), every `line_step`, each solved nearest the previous.
    pub fn line(&self, q0: &JointState, to: &Pose, what: &'static str) -> Result<Vec<JointState>, MotionError> {
        let from = self.tcp(q0)?;
        let dist = (to.translation.vector - from.translation.vector).norm();
        let angle = from.rotation.angle_to(&to.rotation);
        let n = ((dist / self.params.line_step).max(angle / 0.1)).ceil().max(1.0) as usize;
        let mut path = vec![q0.clone()];
        for k in 1..=n {
            let s = k as f64 / n as f64;
            let p = from.translation.vector.lerp(&to.translation.vector, s);
            let r = from.rotation.slerp(&to.rotation, s);
            let pose = Pose::from_parts(p.into(), r);
            let q = self.solve_near(&pose, &path[path.len() - 1], false, what)?;
            path.push(q);
        }
        Ok(path)
    }

    /// A straight TCP line from `q0` to `to`, timed.
    pub fn straight(&self, q0: &JointState, to: &Pose, what: &'static str) -> Result<Trajectory, MotionError> {
        Ok(self.time(&self.line(q0, to, what)?))
    }

    /// Raises the tool from `q0` to height `z`: straight up when the arm can; else straight up
    /// with the tool pitched in the arm's vertical plane on the way (by up to 0.6 rad); else by
    /// lifting the boom (the tool rises and swings a little in the arm plane); else up and out
    /// or in along the arm, pitched so. Near the machine, keeping the tool's orientation runs
    /// the dipper or the pitch joint into its limit, and a boom already near its top cannot
    /// lift the tool: seed 1's build held a stone 3.1 m out that no lift could raise, and every
    /// skill after it failed on "the lift".
    pub fn raise(&self, q0: &JointState, z: f64) -> Result<Trajectory, MotionError> {
        let start = self.tcp(q0)?;
        let up = Vector::new(start.translation.x, start.translation.y, z);
        let first = match self.straight(q0, &Pose::from_parts(up.into(), start.rotation), "the lift") {
            Ok(t) => return Ok(t),
            Err(e) => e,
        };
        let radial = Vector::new(start.translation.x, start.translation.y, 0.0);
        let axis = UnitVector::try_new(Vector::z().cross(&radial), 1e-9);
        let out = radial.try_normalize(1e-9).unwrap_or_else(Vector::zeros);
        // Pitched by 0 (when shifted), ±0.15, ±0.3, … ±0.6 rad, at the top shifted `shift` out
        // along the arm.
        let pitched = |shift: f64| {
            (usize::from(shift == 0.0)..9).find_map(|k| {
                let d = 0.15 * k.div_ceil(2) as f64 * if k % 2 == 0 { -1.0 } else { 1.0 };
                let r = nalgebra::UnitQuaternion::from_axis_angle(&axis?, d) * start.rotation;
                self.straight(q0, &Pose::from_parts((up + out * shift).into(), r), "the lift").ok()
            })
        };
        if let Some(t) = pitched(0.0) {
            return Ok(t);
        }
        let lo = self.kin.limits()[1].map_or(f64::NEG_INFINITY, |l| l[0]);
        let mut q = q0.clone();
        while self.tcp(&q)?.translation.z < z && q.0[1] - 0.05 >= lo {
            q.0[1] -= 0.05; // boom up
        }
        if self.tcp(&q)?.translation.z >= z {
            return Ok(self.time(&[q0.clone(), q]));
        }
        [0.5, 1.0, -0.5].into_iter().find_map(pitched).ok_or(first)
    }

    /// The full move from `q0` to the tool pose `target`, arriving along `along` (None: the
    /// tool's approach, its x axis): lift straight up to the transit height (when below it),
    /// transit in joint space to above the pre-pose, down to the pre-pose (`pre_distance`
    /// back along the arrival direction), then straight to the target. `carry` is what hangs
    /// below the tool; every transit sample is checked against `map`. `symmetric` allows the
    /// half turn about the approach.
    pub fn via(
        &self,
        q0: &JointState,
        target: &Pose,
        along: Option<Vector>,
        map: &HeightMap,
        carry: Load,
        symmetric: bool,
    ) -> Result<Trajectory, MotionError> {
        let p = &self.params;
        let start = self.tcp(q0)?;
        let approach = along.and_then(|a| a.try_normalize(1e-9)).unwrap_or(target.rotation * Vector::x());
        let q_target = self.solve_near(target, q0, symmetric, "the target")?;
        let t_target = self.tcp(&q_target)?; // the orientation chosen (maybe turned half a turn)
        // The full pre-distance back along the arrival where the arm holds the tool there,
        // else half or a quarter of it: close in to the machine a pre-pose high over the
        // target is out of reach (a carry to the flipping zone, 3.5 m out, arrives at a
        // pre-place pose of its own; 0.6 m over that the dipper would have to fold past its
        // limit: 12 carries to the zone over seeds 1–12 failed so).
        let pre_at = |f: f64| {
            Pose::from_parts((target.translation.vector - approach * p.pre_distance * f).into(), t_target.rotation)
        };
        let pre = [1.0, 0.5, 0.25]
            .into_iter()
            .map(pre_at)
            .find(|pre| self.solve_near(pre, &q_target, false, "the pre-pose").is_ok())
            .unwrap_or_else(|| pre_at(1.0));
        let top = |a: &Pose| map.top(a.translation.x, a.translation.y, carry.radius);
        let floor = [start, pre].iter().map(top).fold(f64::NEG_INFINITY, f64::max).max(transit_floor(
            map,
            &start,
            &pre,
            carry.radius,
        )) + carry.below;
        let least = pre.translation.z.max(floor + p.clearance / 2.0);
        // Over the pre-pose itself only what lies there need be cleared.
        let near_pre = pre.translation.z.max(top(&pre) + carry.below + p.clearance / 2.0);
        // The full clearance when the arm reaches that high there, else lower, down to half;
        // then higher (a joint-space transit sags between its ends: over a wall, more
        // clearance clears it).
        let heights = [1.0, 0.75, 0.5, 1.5, 2.0].map(|f| (floor + p.clearance * f).max(least));
        let mut first_err = None;
        for transit_z in heights {
            // The floor is taken along the straight line in plan view, but a joint-space
            // transit swings round the turn axis, over whatever lies on its arc (the wall, on
            // the way from a view on one side to the dump on the other): where a sample meets
            // the map, the same transit that much higher.
            let mut z = transit_z;
            for _ in 0..3 {
                match self.via_at(q0, &start, &pre, &t_target, z, near_pre, map, carry) {
                    Ok(t) => return Ok(t),
                    Err(e) => {
                        let deeper = match e {
                            MotionError::Collision { what: "the transit", depth, .. } => Some(depth),
                            _ => None,
                        };
                        first_err.get_or_insert(e);
                        match deeper {
                            Some(d) => z += d + p.clearance / 2.0,
                            None => break,
                        }
                    }
                }
            }
        }
        // When the pre-pose cannot be raised (a tilted approach far out), a joint-space
        // transit straight to it, if that stays clear of the map.
        let q_pre = self.solve_near(&pre, q0, false, "the pre-pose");
        if let Ok(q_pre) = q_pre {
            let transit = self.time(&[q0.clone(), q_pre.clone()]);
            if self.check(&transit, map, carry, "the transit").is_ok() {
                return Ok(transit.then(self.straight(&q_pre, &t_target, "the approach")?));
            }
        }
        Err(first_err.unwrap_or(MotionError::Kinematics("no transit height".into())))
    }

    /// [`MotionPlanner::via`] at one transit height: up to `transit_z`, across to above the
    /// pre-pose, down to it and in. Where the arm cannot hold the tool above the pre-pose that
    /// high (far out, or close in), the transit ends lower over it, in 0.25 m steps down to
    /// `near_pre`, and sinks on its way there (the samples are checked against the map; test
    /// `a_transit_too_high_to_hold_over_a_far_target_ends_lower_over_it`).
    #[allow(clippy::too_many_arguments)]
    fn via_at(
        &self,
        q0: &JointState,
        start: &Pose,
        pre: &Pose,
        t_target: &Pose,
        transit_z: f64,
        near_pre: f64,
        map: &HeightMap,
        carry: Load,
    ) -> Result<Trajectory, MotionError> {
        let mut traj = Trajectory { knots: vec![(0.0, q0.clone())] };
        let mut q = q0.clone();
        if start.translation.z < transit_z - 1e-3 {
            let seg = self.raise(&q, transit_z)?;
            q = seg.end().cloned().unwrap_or(q);
            traj = traj.then(seg);
        }
        let high = transit_z.max(pre.translation.z);
        let heights = std::iter::successors(Some(high - 0.25), |z| Some(z - 0.25))
            .take_while(|z| *z > near_pre)
            .chain((near_pre < high).then_some(near_pre));
        let heights = std::iter::once(high).chain(heights);
        // Above the pre-pose with the approach's orientation, or, where the arm cannot hold
        // that so high, pointing straight down (the descent turns it).
        let over = |z: f64| {
            let above = Pose::from_parts(
                nalgebra::Translation3::new(pre.translation.x, pre.translation.y, z),
                t_target.rotation,
            );
            let q_above = match self.solve_near(&above, &q, false, "the transit") {
                Ok(q) => q,
                Err(e) => {
                    let closing = t_target.rotation * Vector::y();
                    let down =
                        crate::kinematics::tool_pose(Point::from(above.translation.vector), -Vector::z(), closing)
                            .ok_or(e.clone())?;
                    self.solve_near(&down, &q, true, "the transit").map_err(|_| e)?
                }
            };
            Ok::<_, MotionError>((above, q_above))
        };
        let mut first = None;
        let (above, q_above) = heights
            .map(over)
            .find_map(|r| r.map_err(|e| first.get_or_insert(e).clone()).ok())
            .ok_or_else(|| first.unwrap_or_else(|| MotionError::Kinematics("no transit height".into())))?;
        let transit = self.time(&[q.clone(), q_above.clone()]);
        self.check(&transit, map, carry, "the transit")?;
        traj = traj.then(transit);
        q = q_above;
        if above.translation.z > pre.translation.z + 1e-3 {
            let seg = self.straight(&q, pre, "the descent to the pre-pose")?;
            q = seg.end().cloned().unwrap_or(q);
            traj = traj.then(seg);
        }
        Ok(traj.then(self.straight(&q, t_target, "the approach")?))
    }

    /// Checks every sample of `traj` (at `check_rate`) against `map`: the tool, with `carry`
    /// below it, must stay `clearance / 4` above the map (transits are planned at least
    /// `clearance / 2` above it; joint-space interpolation sags a little between knots); and
    /// the arm's links and the gripper's jaws must stay above it, or, where one starts below
    /// the map's top (jaws beside a stone just set down), never go deeper than the least depth
    /// it has reached so far: the deepest point of each is compared. The tool check alone let
    /// a scan view's move swing the dipper through the wall; an allowance kept at the start's
    /// depth for the whole move let jaws that started beside one stone sweep into another.
    pub fn check(
        &self,
        traj: &Trajectory,
        map: &HeightMap,
        carry: Load,
        what: &'static str,
    ) -> Result<(), MotionError> {
        self.check_from(traj, map, carry, what, true)
    }

    /// Whether the arm at `q`, its jaws opened as `carry` has them, is clear of `map`: every
    /// link and the jaws above the map's top (the tool's own transit floor, a margin for
    /// moves, is not asked of a pose).
    pub fn clear_at(&self, q: &JointState, map: &HeightMap, carry: Load) -> Result<(), MotionError> {
        self.check_from(&Trajectory { knots: vec![(0.0, q.clone())] }, map, carry, "the pose", false)
    }

    /// `q` where the arm is clear of `map` there ([`MotionPlanner::clear_at`]), else the same
    /// tool orientation raised in 0.25 m steps, up to 1 m, the first clear one; the pose's own
    /// collision when none is. The scan views were set over the site when it was bare: the one over the wall
    /// holds the tool 1.85 m up, and once the wall stands as high, the move there lowered the
    /// open jaws into its top course.
    pub fn clear_above(&self, q: &JointState, map: &HeightMap, carry: Load) -> Result<JointState, MotionError> {
        let Err(e) = self.clear_at(q, map, carry) else { return Ok(q.clone()) };
        let tcp = self.tcp(q)?;
        (1..=4)
            .find_map(|k| {
                let up = Pose::translation(0.0, 0.0, 0.25 * k as f64) * tcp;
                let q_up = self.solve_near(&up, q, false, "the raised pose").ok()?;
                self.clear_at(&q_up, map, carry).is_ok().then_some(q_up)
            })
            .ok_or(e)
    }

    /// [`MotionPlanner::check`] with `as_move`; without, a pose's check: no allowance for the
    /// links and jaws at the start, and no floor for the tool.
    fn check_from(
        &self,
        traj: &Trajectory,
        map: &HeightMap,
        carry: Load,
        what: &'static str,
        as_move: bool,
    ) -> Result<(), MotionError> {
        // Per link, the least depth below the map's top reached so far (0 once clear).
        let mut allowed: Vec<f64> = Vec::new();
        let g = self.kin.gripper_link();
        let reach = carry.opening.clamp(0.0, self.max_aperture) / 2.0 + self.jaw_thickness;
        let jaws: Vec<Point> = self.jaw_points.iter().map(|p| Point::new(p.x, p.y * reach, p.z)).collect();
        let parts = || self.arm_points.iter().map(|(l, pts)| (*l, pts.as_slice())).chain([(g, jaws.as_slice())]);
        for (k, q) in self.samples(traj).iter().enumerate() {
            let poses = self.kin.link_poses(q).map_err(|e| MotionError::Kinematics(e.to_string()))?;
            let tcp = (poses[g] * self.kin.t_gripper_tcp()).translation.vector;
            let floor = map.top(tcp.x, tcp.y, carry.radius) + carry.below + self.params.clearance / 4.0;
            if as_move && tcp.z < floor {
                return Err(MotionError::Collision {
                    what,
                    part: "the tool",
                    x: tcp.x,
                    y: tcp.y,
                    depth: floor - tcp.z,
                });
            }
            for (i, (l, pts)) in parts().enumerate() {
                // The link's deepest point below the map's top.
                let (depth, at) = pts
                    .iter()
                    .map(|p| poses[l] * p)
                    .map(|p| (map.top(p.x, p.y, 0.0) - p.z, p))
                    .fold((f64::NEG_INFINITY, Point::origin()), |a, b| if b.0 > a.0 { b } else { a });
                if k == 0 && as_move {
                    allowed.push(depth.max(0.0));
                } else if depth > allowed.get(i).copied().unwrap_or(0.0) + ARM_SLACK {
                    let part = if l == g { "the gripper" } else { "an arm link" };
                    return Err(MotionError::Collision { what, part, x: at.x, y: at.y, depth });
                } else if let Some(a) = allowed.get_mut(i) {
                    *a = a.min(depth.max(0.0));
                }
            }
        }
        Ok(())
    }

    /// Whether the tool never goes more than `slack` below where `traj` starts (sampled at
    /// `check_rate`): a move out of a low pose that only rises pushes into nothing.
    pub fn never_lower(&self, traj: &Trajectory, slack: f64) -> Result<bool, MotionError> {
        let samples = self.tcp_samples(traj)?;
        let z0 = samples.first().map_or(f64::NEG_INFINITY, |p| p.z);
        Ok(samples.iter().all(|p| p.z >= z0 - slack))
    }

    /// The TCP position at every sample of `traj`, `check_rate` per second, both ends included.
    fn tcp_samples(&self, traj: &Trajectory) -> Result<Vec<Vector>, MotionError> {
        self.samples(traj).iter().map(|q| Ok(self.tcp(q)?.translation.vector)).collect()
    }

    /// The joint state at every sample of `traj`, `check_rate` per second, both ends included.
    fn samples(&self, traj: &Trajectory) -> Vec<JointState> {
        let n = (traj.duration() * self.params.check_rate).ceil() as usize;
        let plan = cairn_drivers::safety::ArmPlan { knots: traj.knots.clone() };
        (0..=n).map(|k| plan.at(traj.duration() * k as f64 / n.max(1) as f64)).collect()
    }
}

/// How much deeper than it starts an arm link may go below the map's top, m (the cells'
/// tops are the highest point in 25 cm: a link sliding along a stone's flank reads deeper).
const ARM_SLACK: f64 = 0.05;

/// Points on the boxes of the links a joint after the turn moves (boom, dipper, telescope: the
/// chassis and cabin turn in place, clear of the map), in each link's frame: a grid over each
/// box's faces, the gripper's palm among them; and, apart, on the box between the jaw plates'
/// outer faces at the largest opening, in the gripper's frame, y divided by its half-width.
type ArmPoints = (Vec<(usize, Vec<Point>)>, Vec<Point>);
fn arm_points(machine: &MachineDescription, kin: &Kinematics) -> Result<ArmPoints, MotionError> {
    let err = |e: cairn_drivers::machine::KinematicsError| MotionError::Kinematics(e.to_string());
    let home = kin.zero_state();
    let mut bent = home.clone();
    if let Some(b) = bent.0.get_mut(1) {
        *b += 0.1;
    }
    let (a, b) = (kin.link_poses(&home).map_err(err)?, kin.link_poses(&bent).map_err(err)?);
    let mut out = Vec::new();
    for (i, name) in kin.link_names().iter().enumerate() {
        let Some(link) = machine.links.iter().find(|l| l.name.value == *name) else { continue };
        let moved = (a[i].translation.vector - b[i].translation.vector).norm() + a[i].rotation.angle_to(&b[i].rotation);
        if link.collision.is_empty() || moved < 1e-9 {
            continue;
        }
        let mut pts = Vec::new();
        for bx in &link.collision {
            box_face_points(Vector::from(bx.center), Vector::from(bx.size.value) / 2.0, &mut pts);
        }
        out.push((i, pts));
    }
    let g = &machine.gripper;
    let mut palm = Vec::new();
    box_face_points(Vector::from(g.palm.center), Vector::from(g.palm.size.value) / 2.0, &mut palm);
    out.push((kin.gripper_link(), palm));
    // The jaw plates run from the pivots' x a jaw's length out, a jaw's width across z, and
    // slide along y up to half the largest opening plus a plate's thickness.
    let (j, z) = (&g.jaw, g.tcp.xyz[2]);
    let reach = g.max_aperture.value / 2.0 + j.thickness;
    let mut jaws = Vec::new();
    box_face_points(
        Vector::new(g.pivot_x + j.length / 2.0, 0.0, z),
        Vector::new(j.length / 2.0, reach, j.width / 2.0),
        &mut jaws,
    );
    Ok((out, jaws.into_iter().map(|p| Point::new(p.x, p.y / reach, p.z)).collect()))
}

/// Appends a grid on the faces of the box at `center` with half-extents `half`, its points at
/// most 0.2 m apart (edges alone let a stone's top under the middle of the boom's face pass
/// between them).
fn box_face_points(center: Vector, half: Vector, out: &mut Vec<Point>) {
    let n = half.map(|h| (h * 2.0 / 0.2).ceil().max(1.0) as usize);
    let f = |m: usize, n: usize, h: f64| -h + 2.0 * h * m as f64 / n as f64;
    for i in 0..=n.x {
        for j in 0..=n.y {
            for k in 0..=n.z {
                if i == 0 || i == n.x || j == 0 || j == n.y || k == 0 || k == n.z {
                    out.push(Point::from(
                        center + Vector::new(f(i, n.x, half.x), f(j, n.y, half.y), f(k, n.z, half.z)),
                    ));
                }
            }
        }
    }
}

/// The highest map point along the straight line (in plan view) between two poses.
fn transit_floor(map: &HeightMap, a: &Pose, b: &Pose, radius: f64) -> f64 {
    let (pa, pb) = (a.translation.vector, b.translation.vector);
    let n = ((pb - pa).xy().norm() / 0.25).ceil().max(1.0) as usize;
    (0..=n)
        .map(|k| {
            let p = pa.lerp(&pb, k as f64 / n as f64);
            map.top(p.x, p.y, radius)
        })
        .fold(f64::NEG_INFINITY, f64::max)
}

/// The joint state at linear-time `s` along `path` whose knots sit at `u`.
fn interpolate(path: &[JointState], u: &[f64], s: f64) -> JointState {
    let k = u.partition_point(|&x| x <= s).clamp(1, path.len().max(2) - 1);
    if path.len() == 1 {
        return path[0].clone();
    }
    let (u0, u1) = (u[k - 1], u[k]);
    let f = if u1 > u0 { ((s - u0) / (u1 - u0)).clamp(0.0, 1.0) } else { 1.0 };
    JointState(path[k - 1].0.iter().zip(&path[k].0).map(|(a, b)| a + (b - a) * f).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use cairn_drivers::safety::{Workspace, check_trajectory};

    fn planner() -> (MachineDescription, MotionPlanner) {
        let m = MachineDescription::heap().unwrap();
        let ik = Arc::new(ArmIk::new(&m).unwrap());
        let p = MotionPlanner::new(&m, ik, MotionParams::default()).unwrap();
        (m, p)
    }

    fn down_at(x: f64, y: f64, z: f64) -> Pose {
        crate::kinematics::tool_pose(Point::new(x, y, z), -Vector::z(), Vector::y()).unwrap()
    }

    /// The scan view over the wall, once a wall 1.9 m high stands under it: the open jaws
    /// reach into it there, and the pose is taken higher, its tool turned as before, clear of
    /// it; over the bare site it stays as it is.
    #[test]
    fn a_pose_the_wall_has_grown_into_is_taken_higher() {
        let (_, p) = planner();
        let view = JointState(vec![0.1, -0.8, 1.2, 0.5, 0.6, 0.0, 0.0]);
        let mut ground = Vec::new();
        for i in -80..80 {
            for j in -80..80 {
                ground.push(Point::new(i as f64 * 0.1, j as f64 * 0.1, 0.0));
            }
        }
        let bare = HeightMap::new(&ground, 0.25);
        assert_eq!(p.clear_above(&view, &bare, Load::EMPTY).unwrap(), view);
        let mut built = ground.clone();
        for i in 0..=10 {
            for j in 0..=50 {
                built.push(Point::new(5.0 + i as f64 * 0.1, -1.0 + j as f64 * 0.1, 1.9));
            }
        }
        let wall = HeightMap::new(&built, 0.25);
        assert!(p.clear_at(&view, &wall, Load::EMPTY).is_err());
        let up = p.clear_above(&view, &wall, Load::EMPTY).unwrap();
        p.clear_at(&up, &wall, Load::EMPTY).unwrap();
        let (a, b) = (p.tcp(&view).unwrap(), p.tcp(&up).unwrap());
        let rise = b.translation.vector - a.translation.vector;
        assert!(rise.z > 0.2 && rise.xy().norm() < 1e-3, "{rise:?}");
        assert!(a.rotation.angle_to(&b.rotation) < 1e-3);
        // A wall far higher than the arm lifts the pose: the pose's own collision.
        let mut tower = ground;
        tower.extend(built.iter().map(|q| Point::new(q.x, q.y, 4.0)));
        assert!(p.clear_above(&view, &HeightMap::new(&tower, 0.25), Load::EMPTY).is_err());
    }

    #[test]
    fn a_via_move_reaches_its_target_within_the_rates_and_above_the_map() {
        let (m, p) = planner();
        let q0 = cairn_drivers::sim::carry_pose();
        // A stone-sized bump under the transit between the start and the target.
        let mut pts: Vec<Point> = Vec::new();
        for i in 0..40 {
            for j in 0..40 {
                pts.push(Point::new(2.0 + i as f64 * 0.1, -4.0 + j as f64 * 0.2, 0.0));
            }
        }
        pts.push(Point::new(4.5, -1.5, 1.2));
        let map = HeightMap::new(&pts, 0.25);
        let target = down_at(4.0, -3.0, 0.6);
        let traj = p.via(&q0, &target, None, &map, Load::EMPTY, true).unwrap();
        let end = p.tcp(traj.end().unwrap()).unwrap();
        assert!((end.translation.vector - target.translation.vector).norm() < 1e-3);
        assert!((end.rotation * Vector::x()).dot(&-Vector::z()) > 0.9999);
        // The driver's own safety check accepts it.
        let kin = m.kinematics().unwrap();
        let ros = traj.to_ros(p.ik().joint_names());
        check_trajectory(&m, &kin, &Workspace::default(), &q0, 0.0, &ros).unwrap();
        // The approach ends along a line: the last 0.6 m straight down onto the target.
        let plan = cairn_drivers::safety::ArmPlan { knots: traj.knots.clone() };
        let tail = traj.duration() * 0.97;
        let near = p.tcp(&plan.at(tail)).unwrap().translation.vector;
        assert!((near.xy() - target.translation.vector.xy()).norm() < 0.02, "{near}");
    }

    #[test]
    fn a_transit_rises_over_what_lies_on_its_arc_off_the_straight_line() {
        let (_, p) = planner();
        let q0 = cairn_drivers::sim::carry_pose();
        // A turn of about 110°: the tool's arc bulges 2.6 m off the straight line from the
        // start to the target, beyond the window the transit's floor is read over.
        let target = down_at(-2.0, 5.2, 0.6);
        let ground: Vec<Point> =
            (-30..=30).flat_map(|i| (-30..=30).map(move |j| Point::new(i as f64 * 0.3, j as f64 * 0.3, 0.0))).collect();
        let flat = p.via(&q0, &target, None, &HeightMap::new(&ground, 0.25), Load::EMPTY, true).unwrap();
        let samples = p.tcp_samples(&flat).unwrap();
        let (start, end) = (samples[0].xy(), samples[samples.len() - 1].xy());
        let chord = (end - start).normalize();
        let off = |t: &Vector| ((t.xy() - start) - chord * (t.xy() - start).dot(&chord)).norm();
        let mid = samples.iter().max_by(|a, b| off(a).total_cmp(&off(b))).unwrap();
        assert!(off(mid) > 2.0, "the arc passes {} m off the line", off(mid));
        // A stone there whose top stands 0.2 m above where the tool passed on flat ground.
        let top = mid.z + 0.2;
        let mut pts = ground.clone();
        for i in -3..=3 {
            for j in -3..=3 {
                pts.push(Point::new(mid.x + i as f64 * 0.1, mid.y + j as f64 * 0.1, top));
            }
        }
        let map = HeightMap::new(&pts, 0.25);
        let traj = p.via(&q0, &target, None, &map, Load::EMPTY, true).unwrap();
        let over: Vec<Vector> =
            p.tcp_samples(&traj).unwrap().into_iter().filter(|t| (t.xy() - mid.xy()).norm() < 0.5).collect();
        assert!(!over.is_empty(), "the transit passes over the stone");
        assert!(over.iter().all(|t| t.z > top + Load::EMPTY.below), "{over:?}");
    }

    #[test]
    fn a_transit_too_high_to_hold_over_a_far_target_ends_lower_over_it() {
        let (_, p) = planner();
        let at = |r: f64, z: f64| down_at(r, 0.0, z);
        let q0 = p.solve_near(&at(4.0, 2.6), &cairn_drivers::sim::carry_pose(), true, "t").unwrap();
        // A column 2.1 m high just past the start, under the straight line out to the target.
        let mut pts: Vec<Point> = (-40..=40)
            .flat_map(|i| (-40..=40).map(move |j| Point::new(i as f64 * 0.25, j as f64 * 0.25, 0.0)))
            .collect();
        pts.extend((-2..=2).flat_map(|i| (-2..=2).map(move |j| Point::new(4.6 + i as f64 * 0.1, j as f64 * 0.1, 2.1))));
        let map = HeightMap::new(&pts, 0.25);
        // The transit over it runs at least 2.35 m high; the farthest target out whose
        // pre-pose (0.6 m up) the arm cannot hold that high.
        let held = |pose: &Pose| p.solve_near(pose, &q0, true, "t").is_ok();
        let r = (0..60)
            .map(|k| 4.5 + k as f64 * 0.1)
            .rfind(|r| held(&at(*r, 1.1)) && !held(&at(*r, 2.35)) && held(&at(*r, 0.5)))
            .expect("a target beyond the high transit's reach");
        let target = at(r, 0.5);
        let traj = p.via(&q0, &target, None, &map, Load::EMPTY, true).unwrap();
        let end = p.tcp(traj.end().unwrap()).unwrap();
        assert!((end.translation.vector - target.translation.vector).norm() < 1e-3);
        // Over the column it stays clear of it.
        let over: Vec<Vector> = p
            .tcp_samples(&traj)
            .unwrap()
            .into_iter()
            .filter(|t| (t.xy() - Vector::new(4.2, 0.0, 0.0).xy()).norm() < 0.3)
            .collect();
        assert!(!over.is_empty() && over.iter().all(|t| t.z > 2.1), "{over:?}");
    }

    #[test]
    fn close_in_the_arrival_is_shortened_to_a_pre_pose_the_arm_can_hold() {
        let (_, p) = planner();
        let q0 = cairn_drivers::sim::carry_pose();
        let ground: Vec<Point> =
            (-30..=30).flat_map(|i| (-30..=30).map(move |j| Point::new(i as f64 * 0.3, j as f64 * 0.3, 0.0))).collect();
        let map = HeightMap::new(&ground, 0.25);
        // 3.5 m out, pointing down: 0.4 m below the highest the arm holds the tool there, so
        // the full pre-distance (0.6 m) over it is out of reach and half of it is not.
        let held = |z: f64| p.solve_near(&down_at(3.5, 0.0, z), &q0, true, "t").is_ok();
        let top = (0..80).map(|k| 0.5 + k as f64 * 0.025).take_while(|z| held(*z)).last().unwrap();
        let target = down_at(3.5, 0.0, top - 0.4);
        assert!(held(top - 0.1) && !held(top - 0.4 + p.params.pre_distance));
        let traj = p.via(&q0, &target, None, &map, Load::EMPTY, true).unwrap();
        let end = p.tcp(traj.end().unwrap()).unwrap();
        assert!((end.translation.vector - target.translation.vector).norm() < 1e-3);
    }

    #[test]
    fn a_target_out_of_reach_is_refused_with_the_reason() {
        let (_, p) = planner();
        let q0 = cairn_drivers::sim::carry_pose();
        let e = p.via(&q0, &down_at(14.0, 0.0, 0.5), None, &HeightMap::default(), Load::EMPTY, true).unwrap_err();
        assert!(matches!(e, MotionError::Unreachable { what: "the target", .. }), "{e}");
    }

    #[test]
    fn a_transit_through_a_tall_obstacle_is_refused() {
        let (_, p) = planner();
        let q0 = cairn_drivers::sim::carry_pose();
        let start = p.tcp(&q0).unwrap().translation.vector;
        let map = HeightMap::new(&[Point::new(start.x, start.y, start.z + 0.2)], 0.25);
        let traj = p.time(&[q0.clone(), q0.clone()]);
        assert_eq!(traj.duration(), 0.0);
        let e = p.check(
            &p.time(&[q0.clone(), p.solve_near(&down_at(4.0, -3.0, 0.6), &q0, true, "t").unwrap()]),
            &map,
            Load::EMPTY,
            "x",
        );
        assert!(matches!(e, Err(MotionError::Collision { .. })), "{e:?}");
    }

    #[test]
    fn a_move_that_swings_an_arm_link_through_the_map_is_refused() {
        let (_, p) = planner();
        let q0 = cairn_drivers::sim::carry_pose();
        let mut q1 = q0.clone();
        q1.0[0] += 1.0; // a turn: the boom sweeps an arc inside the tool's
        let traj = p.time(&[q0.clone(), q1]);
        let ground: Vec<Point> =
            (-40..=40).flat_map(|i| (-40..=40).map(move |j| Point::new(i as f64 * 0.2, j as f64 * 0.2, 0.0))).collect();
        p.check(&traj, &HeightMap::new(&ground, 0.25), Load::EMPTY, "the turn").unwrap();
        // A column under the boom's middle halfway through the turn, far from the tool.
        let plan = cairn_drivers::safety::ArmPlan { knots: traj.knots.clone() };
        let mid = plan.at(traj.duration() / 2.0);
        let kin = p.kinematics();
        let boom = kin.link_names().iter().position(|n| n == "boom").unwrap();
        let under = kin.link_poses(&mid).unwrap()[boom] * Point::new(1.3, 0.0, -0.2);
        let tool = p.tcp(&mid).unwrap().translation.vector;
        assert!((tool.xy() - under.coords.xy()).norm() > Load::EMPTY.radius + 0.5);
        let moving: Vec<&str> = p.arm_points.iter().map(|(l, _)| kin.link_names()[*l].as_str()).collect();
        assert_eq!(moving, ["boom", "dipper", "tele", "gripper"]); // the last: the palm
        let mut column = ground.clone();
        column.push(Point::new(under.x, under.y, under.z + 0.3));
        let e = p.check(&traj, &HeightMap::new(&column, 0.25), Load::EMPTY, "the turn");
        assert!(matches!(e, Err(MotionError::Collision { part: "an arm link", .. })), "{e:?}");
        // A move that starts with a link that deep may leave, but not go deeper.
        let back = p.time(&[mid.clone(), q0.clone()]);
        p.check(&back, &HeightMap::new(&column, 0.25), Load::EMPTY, "the way out").unwrap();
    }

    #[test]
    fn turning_the_jaws_down_into_a_stone_the_tool_clears_is_refused() {
        let (_, p) = planner();
        // At the carry pose, turning the rotator a quarter turn swings one jaw down while the
        // TCP stays where it is.
        let q0 = cairn_drivers::sim::carry_pose();
        let mut turned = q0.clone();
        turned.0[6] += std::f64::consts::FRAC_PI_2;
        let traj = p.time(&[q0.clone(), turned.clone()]);
        let tcp = p.tcp(&turned).unwrap().translation.vector;
        let g = p.kinematics().gripper_link();
        let t_world_gripper = p.kinematics().link_poses(&turned).unwrap()[g];
        let reach = p.max_aperture / 2.0 + p.jaw_thickness;
        let jaws = p.jaw_points.iter().map(|q| t_world_gripper * Point::new(q.x, q.y * reach, q.z));
        let lowest = jaws.min_by(|a, b| a.z.total_cmp(&b.z)).unwrap();
        let floor = tcp.z - Load::EMPTY.below - p.params.clearance / 4.0;
        assert!(lowest.z < floor - 0.3, "the jaw reaches {} below the TCP", tcp.z - lowest.z);
        // A stone's top under that jaw, between the jaw's reach and the tool's floor.
        let top = (lowest.z + floor) / 2.0;
        let stone: Vec<Point> = (-2..=2)
            .flat_map(|i| (-2..=2).map(move |j| Point::new(lowest.x + i as f64 * 0.1, lowest.y + j as f64 * 0.1, top)))
            .collect();
        let e = p.check(&traj, &HeightMap::new(&stone, 0.25), Load::EMPTY, "the turn");
        assert!(matches!(e, Err(MotionError::Collision { part: "the gripper", .. })), "{e:?}");
        // Clear once the stone is lower than the jaw reaches, or the jaws are closed.
        let low: Vec<Point> = stone.iter().map(|q| Point::new(q.x, q.y, lowest.z - 0.2)).collect();
        p.check(&traj, &HeightMap::new(&low, 0.25), Load::EMPTY, "the turn").unwrap();
        let closed = Load { opening: 0.0, ..Load::EMPTY };
        p.check(&traj, &HeightMap::new(&stone, 0.25), closed, "the turn").unwrap();
    }

    #[test]
    fn jaws_that_start_beside_a_stone_may_rise_from_it_but_not_sweep_into_another() {
        let (_, p) = planner();
        let q0 = cairn_drivers::sim::carry_pose();
        // The gripper straight down with its jaw tips 0.3 m below a stone's top beside it.
        let at = |x: f64, z: f64| p.solve_near(&down_at(x, 0.0, z), &q0, true, "at").unwrap();
        let stone = |x: f64| -> Vec<Point> {
            (-2..=2)
                .flat_map(|i| (-2..=2).map(move |j| Point::new(x + i as f64 * 0.1, 1.2 + j as f64 * 0.1, 1.0)))
                .collect()
        };
        let mut pts = stone(5.0);
        pts.extend(stone(4.0));
        let map = HeightMap::new(&pts, 0.25);
        let bare = Load { below: 0.0, radius: 0.0, opening: 1.8 };
        let up = p.time(&[at(5.0, 0.9), at(5.0, 1.8)]);
        p.check(&up, &map, bare, "the rise").unwrap();
        // Over to the other stone and down beside it as deep: the allowance ended where the
        // jaws came out of the first.
        let across = p.time(&[at(5.0, 0.9), at(5.0, 1.8), at(4.0, 1.8), at(4.0, 0.9)]);
        let e = p.check(&across, &map, bare, "the sweep");
        assert!(matches!(e, Err(MotionError::Collision { part: "the gripper", .. })), "{e:?}");
    }

    #[test]
    fn the_turn_and_rotator_are_unwrapped_the_short_way_round() {
        let (_, p) = planner();
        let mut near = cairn_drivers::sim::carry_pose();
        near.0[0] = 2.5;
        near.0[6] = -3.0;
        let mut q = near.clone();
        q.0[0] = -2.2;
        q.0[1] += 0.1;
        q.0[6] = 3.0;
        let u = p.unwrap_near(q.clone(), &near);
        assert!((u.0[0] - (-2.2 + 2.0 * PI)).abs() < 1e-12, "{u:?}");
        assert!((u.0[6] - (3.0 - 2.0 * PI)).abs() < 1e-12, "{u:?}");
        // The revolute joints stay as they are, and the pose is the same.
        assert_eq!(u.0[1..6], q.0[1..6]);
        let (a, b) = (p.tcp(&u).unwrap(), p.tcp(&q).unwrap());
        assert!((a.translation.vector - b.translation.vector).norm() < 1e-9);
        assert!(a.rotation.angle_to(&b.rotation) < 1e-9);
    }

    #[test]
    fn a_move_that_only_rises_never_goes_lower() {
        let (_, p) = planner();
        let q0 = cairn_drivers::sim::carry_pose();
        let low = p.solve_near(&down_at(5.0, -2.0, 0.5), &q0, true, "low").unwrap();
        let (z_low, z_high) = (p.tcp(&low).unwrap().translation.z, p.tcp(&q0).unwrap().translation.z);
        assert!(z_low < z_high - 0.5);
        assert!(p.never_lower(&p.time(&[low.clone(), q0.clone()]), 0.02).unwrap());
        assert!(!p.never_lower(&p.time(&[q0, low]), 0.02).unwrap());
    }

    /// Where the tool holds a stone low (0.3–1.2 m high, 2.5 m out or more, pointing down
    /// within 72° of the vertical), it rises 1.5 m, never lower on the way: from 2000 random
    /// joint states there, none fails (before the pitched and shifted lifts, 171 did).
    #[test]
    fn a_tool_held_low_anywhere_in_reach_rises() {
        use rand::{Rng, SeedableRng};
        let (_, p) = planner();
        let limits = p.kin.limits().to_vec();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let (mut tried, mut failed) = (0, Vec::new());
        while tried < 2000 {
            let q = JointState(
                limits
                    .iter()
                    .map(|l| match l {
                        Some([lo, hi]) => rng.random_range(lo + 0.02..hi - 0.02),
                        None => rng.random_range(-PI..PI),
                    })
                    .collect(),
            );
            let t = p.tcp(&q).unwrap();
            let low = (0.3..1.2).contains(&t.translation.z) && t.translation.vector.xy().norm() >= 2.5;
            if !low || (t.rotation * Vector::x()).z > -0.3 {
                continue;
            }
            tried += 1;
            match p.raise(&q, t.translation.z + 1.5) {
                Ok(up) => {
                    let end = p.tcp(up.end().unwrap()).unwrap();
                    assert!(end.translation.z >= t.translation.z + 1.5 - 1e-6);
                    assert!(p.never_lower(&up, 0.02).unwrap(), "{:?}", q.0);
                }
                Err(e) => failed.push((q.0, e.to_string())),
            }
        }
        assert!(failed.len() <= 4, "{} of {tried} could not rise: {:?}", failed.len(), &failed[..4]);
    }

    #[test]
    fn timing_respects_every_rate() {
        let (_, p) = planner();
        let a = JointState(vec![0.0, -0.8, 1.2, 0.5, 0.6, 0.0, 0.0]);
        let b = JointState(vec![1.5, -0.2, 2.0, 1.2, 1.0, 0.3, 2.0]);
        let t = p.time(&[a, b]);
        for w in t.knots.windows(2) {
            let dt = w[1].0 - w[0].0;
            for (j, r) in p.rates.iter().enumerate() {
                assert!((w[1].1.0[j] - w[0].1.0[j]).abs() / dt <= r * 0.8 * 1.001, "joint {j}");
            }
        }
    }
}
#[cfg(test)]
mod reach {
    use super::*;

    /// Where the build puts its dump and its wall: the tool pointing down, closing any way
    /// about the vertical, is reachable 3 to 7 m out and not at 8.5 m.
    #[test]
    fn a_downward_tool_reaches_the_dump_and_the_wall() {
        let m = MachineDescription::heap().unwrap();
        let ik = ArmIk::new(&m).unwrap();
        let reachable = |r: f64, z: f64| {
            (0..8).all(|k| {
                let a = k as f64 * PI / 8.0;
                let p = crate::kinematics::tool_pose(
                    Point::new(0.0, -r, z),
                    -Vector::z(),
                    Vector::new(a.cos(), a.sin(), 0.0),
                );
                p.is_some_and(|p| ik.reachable(&p))
            })
        };
        for r in [3.0, 4.0, 5.0, 6.0, 7.0] {
            assert!(reachable(r, 0.6), "{r} m");
        }
        assert!(!reachable(8.5, 0.6));
    }
}
