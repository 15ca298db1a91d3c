//! Analytic inverse kinematics of an excavator arm shaped like HEAP's: turn (z), boom, dipper
//! (y), telescope (x), pitch (y), tilt (z), rotator (x), then the gripper fixed.
//!
//! The end-effector's orientation is `R_z(turn) · R_y(φ) · R_z(tilt) · R_x(rotator)` with
//! φ = boom + dipper + pitch. The boom pivot sits off the turn axis (HEAP: 0.292 m to the
//! right), so the arm plane misses the axis; the turn is the angle at which the end-effector,
//! less the rotator offset along the tool's x, lies in that offset plane (two roots: reaching
//! forward and over the back). Given the turn, the tool's x axis gives tilt and φ, the rest of
//! the rotation the rotator; the pitch pivot follows, and boom and dipper are a two-link arm
//! in the plane (elbow one way or the other) whose second link's length the telescope sets.
//!
//! **Redundancy rule:** the telescope is the least extension at which every joint lies at least
//! `margin` (5 cm or 0.05 rad) inside its limits; failing that, the least within the limits.
//! A short telescope keeps the arm compact (stiffer, lower moment on the boom) and the margin
//! leaves a trajectory room to move.

use cairn_drivers::geometry::{Point, Pose, Rotation, Vector};
use cairn_drivers::machine::{JointKind, JointState, MachineDescription};
use nalgebra::{Matrix3, Rotation3};
use std::f64::consts::{PI, TAU};

/// Joint order of a state: the machine's moving joints.
const TURN: usize = 0;
const BOOM: usize = 1;
const DIPPER: usize = 2;
const TELE: usize = 3;
const PITCH: usize = 4;
const TILT: usize = 5;
const ROTATOR: usize = 6;

/// Why a machine's arm does not fit this solver.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("inverse kinematics: {0}")]
pub struct StructureError(String);

/// Why a pose has no solution.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Unreachable {
    /// The pose is too far from (or too close to) the machine for the arm at any extension.
    #[error("out of reach: the pitch pivot would be {distance:.2} m from the boom pivot (reach {min:.2}–{max:.2} m)")]
    OutOfReach {
        /// Distance from the boom pivot to where the pitch pivot must be, m.
        distance: f64,
        /// The least and largest the arm can span, m.
        min: f64,
        /// See `min`.
        max: f64,
    },
    /// The tool's axis leans sideways more than the tilt joint allows.
    #[error("tilt limit: the pose needs tilt {needed:.3} rad (limits ±{limit:.3})")]
    TiltLimit {
        /// The tilt the pose needs, rad (of the better turn root).
        needed: f64,
        /// The tilt limit, rad.
        limit: f64,
    },
    /// A joint would leave its limits at every extension.
    #[error("joint limit: {joint} would be {value:.3} (limits {lo:.3} … {hi:.3})")]
    JointLimit {
        /// The joint.
        joint: String,
        /// Its value in the nearest solution.
        value: f64,
        /// Its limits.
        lo: f64,
        /// See `lo`.
        hi: f64,
    },
    /// The pose is not finite.
    #[error("the pose is not finite")]
    NotFinite,
}

/// One solution.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// Joint values in the machine's order.
    pub q: JointState,
    /// Which turn root: the arm reaching towards the pose (true) or over the back.
    pub forward: bool,
    /// Which elbow: dipper angle on the `+acos` branch (true) or the other.
    pub elbow_up: bool,
}

/// A branch that found no solution: the reason at once, or what to work it out from later
/// (only when no branch succeeds).
enum Miss {
    Now(Unreachable),
    Arm((f64, f64), f64, bool),
}

/// One turn root of a pose and what follows from it.
#[derive(Debug, Clone, Copy)]
struct Branch {
    turn: f64,
    forward: bool,
    tilt: f64,
    phi: f64,
    yaw: f64,
    /// The pitch pivot (x, z) in the arm plane from the boom pivot.
    target: (f64, f64),
}

/// The solver for one machine.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmIk {
    names: Vec<String>,
    limits: [[f64; 2]; 7],
    /// `T_world_base` with the turn joint's origin.
    t_world_turn: Pose,
    /// Boom pivot in the cabin frame.
    boom: Vector,
    /// Link 1 (boom pivot → dipper pivot) in the boom's x–z plane: length, angle.
    link1: (f64, f64),
    /// Telescope origin (x, z) in the dipper frame; pitch pivot x, z in the tele frame.
    tele: (f64, f64),
    pitch: (f64, f64),
    /// Tilt pivot (x, z) in the pitch (roto_base) frame; rotator origin x in the tilt frame.
    roto: (f64, f64),
    yaw_x: f64,
    /// `T_ee_tcp`: the tool centre point in the rotator's (end-effector) frame.
    t_ee_tcp: Pose,
    /// Joint margin of the redundancy rule (rad or m).
    pub margin: f64,
    /// Whether the dipper's limits admit the elbow down (index 0) and up (1) at some
    /// extension: HEAP's admit only the elbow down, and the redundancy rule's search over the
    /// other found nothing at twice the cost.
    elbows: [bool; 2],
}

fn wrap(a: f64) -> f64 {
    let mut a = a % (2.0 * PI);
    if a > PI {
        a -= 2.0 * PI;
    } else if a <= -PI {
        a += 2.0 * PI;
    }
    a
}

impl ArmIk {
    /// The solver for `m`, checking that its chain has the shape this solver assumes.
    pub fn new(m: &MachineDescription) -> Result<Self, StructureError> {
        let bad = |s: String| StructureError(s);
        let moving: Vec<_> = m.joints.iter().filter(|j| j.kind != JointKind::Fixed).collect();
        let want = [
            (JointKind::Continuous, [0.0, 0.0, 1.0]),
            (JointKind::Revolute, [0.0, 1.0, 0.0]),
            (JointKind::Revolute, [0.0, 1.0, 0.0]),
            (JointKind::Prismatic, [1.0, 0.0, 0.0]),
            (JointKind::Revolute, [0.0, 1.0, 0.0]),
            (JointKind::Revolute, [0.0, 0.0, 1.0]),
            (JointKind::Continuous, [1.0, 0.0, 0.0]),
        ];
        if moving.len() != want.len() {
            return Err(bad(format!("{} moving joints; the solver is for 7 (turn … rotator)", moving.len())));
        }
        for (k, (j, (kind, axis))) in moving.iter().zip(want).enumerate() {
            let a = j.axis.as_ref().map(|a| a.value).unwrap_or([0.0; 3]);
            if j.kind != kind || a != axis || j.origin.rpy != [0.0; 3] {
                return Err(bad(format!(
                    "joint {} ({}) is not a {:?} joint about {:?} with rpy 0",
                    k, j.name.value, kind, axis
                )));
            }
            if k > 0
                && m.joints
                    .iter()
                    .position(|x| std::ptr::eq(x, *j))
                    .is_some_and(|i| m.joints[i].parent.value != moving[k - 1].child.value)
            {
                return Err(bad(format!("joint {} does not follow {}", j.name.value, moving[k - 1].name.value)));
            }
        }
        let o = |k: usize| moving[k].origin.xyz;
        // The arm's parts must lie in its plane (y = 0) past the boom pivot, and the turn
        // joint on the base's z axis.
        for (k, what) in
            [(0, "turn origin"), (2, "dipper origin"), (3, "telescope origin"), (4, "pitch origin"), (5, "tilt origin")]
        {
            let y = o(k)[1];
            let x0 = if k == 0 { o(k)[0] } else { 0.0 };
            if y.abs() > 1e-12 || x0.abs() > 1e-12 {
                return Err(bad(format!("{what} {:?} is off the arm plane", o(k))));
            }
        }
        if o(6)[1].abs() > 1e-12 || o(6)[2].abs() > 1e-12 {
            return Err(bad(format!("rotator origin {:?} is off the tilt frame's x axis", o(6))));
        }
        let mut limits = [[-PI, PI]; 7];
        let mut names = Vec::new();
        for (k, j) in moving.iter().enumerate() {
            names.push(j.name.value.clone());
            if let Some(l) = &j.limits {
                limits[k] = l.value;
            } else if j.kind != JointKind::Continuous {
                return Err(bad(format!("joint {} has no limits", j.name.value)));
            }
        }
        let kin = m.kinematics().map_err(|e| bad(e.to_string()))?;
        let q0 = kin.zero_state();
        let ee = kin.link_pose(&q0, &moving[6].child.value).map_err(|e| bad(e.to_string()))?;
        let tcp = kin.tcp_pose(&q0).map_err(|e| bad(e.to_string()))?;
        let d = o(2);
        let link1 = ((d[0] * d[0] + d[2] * d[2]).sqrt(), d[2].atan2(d[0]));
        let elbows = elbows(limits[DIPPER], limits[TELE], link1.1, (o(3)[0], o(3)[2]), (o(4)[0], o(4)[2]));
        Ok(ArmIk {
            names,
            limits,
            t_world_turn: kin.t_world_base() * Pose::translation(0.0, 0.0, o(0)[2]),
            boom: Vector::from(o(1)),
            link1,
            tele: (o(3)[0], o(3)[2]),
            pitch: (o(4)[0], o(4)[2]),
            roto: (o(5)[0], o(5)[2]),
            yaw_x: o(6)[0],
            t_ee_tcp: ee.inverse() * tcp,
            margin: 0.05,
            elbows,
        })
    }

    /// The joint names, in state order.
    pub fn joint_names(&self) -> &[String] {
        &self.names
    }

    /// Every solution for the tool centre point at `t_world_tcp`, best first (forward turn,
    /// then the elbow branch within limits); or why there is none.
    pub fn solve(&self, t_world_tcp: &Pose) -> Result<Vec<Solution>, Unreachable> {
        let mut failures = Vec::new();
        let mut out = Vec::new();
        self.each(t_world_tcp, &mut |r| match r {
            Ok(s) => {
                out.push(s);
                false
            }
            Err(e) => {
                failures.push(e);
                false
            }
        })?;
        if out.is_empty() { Err(self.reason(failures)) } else { Ok(out) }
    }

    /// The first solution (by the order of [`ArmIk::solve`]), or why there is none; stops at
    /// the first found.
    pub fn first(&self, t_world_tcp: &Pose) -> Result<Solution, Unreachable> {
        let mut failures = Vec::new();
        let mut found = None;
        self.each(t_world_tcp, &mut |r| match r {
            Ok(s) => {
                found = Some(s);
                true
            }
            Err(e) => {
                failures.push(e);
                false
            }
        })?;
        found.ok_or_else(|| self.reason(failures))
    }

    /// Whether the pose is reachable.
    pub fn reachable(&self, t_world_tcp: &Pose) -> bool {
        self.first(t_world_tcp).is_ok()
    }

    /// Calls `f` with each branch's result until it returns true.
    fn each(&self, t_world_tcp: &Pose, f: &mut dyn FnMut(Result<Solution, Miss>) -> bool) -> Result<(), Unreachable> {
        for branch in self.turn_branches(t_world_tcp)? {
            let b = match branch {
                Ok(b) => b,
                Err(e) => {
                    if f(Err(Miss::Now(e))) {
                        return Ok(());
                    }
                    continue;
                }
            };
            for elbow_up in [true, false] {
                // An elbow the dipper's limits rule out finds nothing: a miss without the search.
                let solved =
                    if self.elbows[usize::from(elbow_up)] { self.arm(b.target, b.phi, elbow_up) } else { None };
                let r = solved.ok_or(Miss::Arm(b.target, b.phi, elbow_up)).map(|[boom, dipper, tele, pitch]| {
                    let mut q = vec![0.0; 7];
                    q[TURN] = b.turn;
                    q[BOOM] = boom;
                    q[DIPPER] = dipper;
                    q[TELE] = tele;
                    q[PITCH] = pitch;
                    q[TILT] = b.tilt;
                    q[ROTATOR] = b.yaw;
                    Solution { q: JointState(q), forward: b.forward, elbow_up }
                });
                if f(r) {
                    return Ok(());
                }
            }
        }
        Ok(())
    }

    /// The two turn roots of a pose (forward first), each with what follows from it: tilt,
    /// φ, rotator and the pitch pivot's place in the arm plane; or the tilt it would need.
    fn turn_branches(&self, t_world_tcp: &Pose) -> Result<Vec<Result<Branch, Unreachable>>, Unreachable> {
        if !t_world_tcp.to_homogeneous().iter().all(|v| v.is_finite()) {
            return Err(Unreachable::NotFinite);
        }
        // The end-effector in the turn joint's frame (the base at the turn's origin).
        let ee = self.t_world_turn.inverse() * t_world_tcp * self.t_ee_tcp.inverse();
        let r = ee.rotation.to_rotation_matrix().into_inner();
        let a = r.column(0).into_owned();
        let e = ee.translation.vector;
        // Turn: the point w = e − yaw_x·a must lie at y = boom.y in the cabin frame:
        // −sin θ w.x + cos θ w.y = boom.y.
        let (wx, wy) = (e.x - self.yaw_x * a.x, e.y - self.yaw_x * a.y);
        let norm = (wx * wx + wy * wy).sqrt();
        let off = self.boom.y;
        if norm <= off.abs() {
            return Err(Unreachable::OutOfReach { distance: 0.0, min: off.abs(), max: f64::INFINITY });
        }
        let beta = wx.atan2(wy);
        let gamma = (off / norm).clamp(-1.0, 1.0).acos();
        let mut out: Vec<Result<Branch, Unreachable>> = Vec::with_capacity(2);
        for turn in [wrap(-beta - gamma), wrap(-beta + gamma)] {
            let (s, c) = turn.sin_cos();
            // Forward: the arm plane's x points at w.
            let forward = c * wx + s * wy > 0.0;
            let to_cabin = |v: Vector| Vector::new(c * v.x + s * v.y, -s * v.x + c * v.y, v.z);
            let ac = to_cabin(a);
            let tilt = ac.y.clamp(-1.0, 1.0).asin();
            if tilt < self.limits[TILT][0] || tilt > self.limits[TILT][1] {
                out.push(Err(Unreachable::TiltLimit { needed: tilt, limit: self.limits[TILT][1] }));
                continue;
            }
            let phi = (-ac.z).atan2(ac.x);
            // Rotator: R_x(yaw) = (R_z(turn) R_y(φ) R_z(tilt))ᵀ R.
            let pre = Rotation3::from_axis_angle(&Vector::z_axis(), turn)
                * Rotation3::from_axis_angle(&Vector::y_axis(), phi)
                * Rotation3::from_axis_angle(&Vector::z_axis(), tilt);
            let mx: Matrix3<f64> = pre.inverse().into_inner() * r;
            let yaw = wrap(mx[(2, 1)].atan2(mx[(1, 1)]));
            // The pitch pivot, cabin frame, in the arm plane relative to the boom pivot.
            let (sp, cp) = phi.sin_cos();
            let roto_off = Vector::new(cp * self.roto.0 + sp * self.roto.1, 0.0, -sp * self.roto.0 + cp * self.roto.1);
            let pp = to_cabin(e) - ac * self.yaw_x - roto_off - self.boom;
            out.push(Ok(Branch { turn, forward, tilt, phi, yaw, target: (pp.x, pp.z) }));
        }
        out.sort_by_key(|b| !b.as_ref().is_ok_and(|b| b.forward));
        Ok(out)
    }

    /// Why no branch fits, from the misses of a call (computed only when no branch fits).
    fn reason(&self, misses: Vec<Miss>) -> Unreachable {
        pick_reason(
            misses
                .into_iter()
                .map(|m| match m {
                    Miss::Now(e) => e,
                    Miss::Arm(target, phi, elbow_up) => self.arm_reason(target, phi, elbow_up),
                })
                .collect(),
        )
    }

    /// Boom, dipper, telescope, pitch putting the pitch pivot at `target` (x, z in the arm
    /// plane from the boom pivot) with the pitch chain at total angle `phi`, by the
    /// redundancy rule; none when no extension fits.
    fn arm(&self, target: (f64, f64), phi: f64, elbow_up: bool) -> Option<[f64; 4]> {
        let [lo, hi] = self.limits[TELE];
        let eval = |tele: f64| self.planar(target, phi, tele, elbow_up).ok();
        let fits = |q: &[f64; 4], margin: f64| self.violation(q, margin).is_none();
        // One scan for both rules: the first extension that fits with the margin, and the first
        // that fits at all (used only if none fits with the margin).
        let steps = 18;
        let at = |k: usize| lo + (hi - lo) * k as f64 / steps as f64;
        let mut any: Option<usize> = None;
        for k in 0..=steps {
            let Some(q) = eval(at(k)) else { continue };
            if fits(&q, self.margin) {
                return Some(if k == 0 { q } else { self.boundary(at(k - 1), at(k), q, self.margin, &eval) });
            }
            if any.is_none() && fits(&q, 0.0) {
                any = Some(k);
            }
        }
        let k = any?;
        let q = eval(at(k))?;
        Some(if k == 0 { q } else { self.boundary(at(k - 1), at(k), q, 0.0, &eval) })
    }

    /// Bisects between an extension `a` that does not fit (with `margin`) and one, `b`, that
    /// does (giving `best`), to the least that fits.
    fn boundary(
        &self,
        mut a: f64,
        mut b: f64,
        mut best: [f64; 4],
        margin: f64,
        eval: &dyn Fn(f64) -> Option<[f64; 4]>,
    ) -> [f64; 4] {
        for _ in 0..7 {
            let mid = 0.5 * (a + b);
            match eval(mid).filter(|q| self.violation(q, margin).is_none()) {
                Some(q) => {
                    best = q;
                    b = mid;
                }
                None => a = mid,
            }
        }
        best
    }

    /// Why [`ArmIk::arm`] found nothing: the joint nearest its limits over the extensions, or
    /// the reach.
    fn arm_reason(&self, target: (f64, f64), phi: f64, elbow_up: bool) -> Unreachable {
        let [lo, hi] = self.limits[TELE];
        let eval = |tele: f64| self.planar(target, phi, tele, elbow_up);
        // No extension fits: the reason from the extensions tried.
        let mut reach = None;
        let mut limit: Option<(usize, f64, f64)> = None;
        for k in 0..=18 {
            let s = lo + (hi - lo) * k as f64 / 18.0;
            match eval(s) {
                Err(e) => reach = Some(e),
                Ok(q) => {
                    if let Some((j, v, by)) = self.violation(&q, 0.0)
                        && limit.is_none_or(|(_, _, b)| by < b)
                    {
                        limit = Some((j, v, by));
                    }
                }
            }
        }
        match (limit, reach) {
            (Some((j, v, _)), _) => Unreachable::JointLimit {
                joint: self.names[j].clone(),
                value: v,
                lo: self.limits[j][0],
                hi: self.limits[j][1],
            },
            (None, Some(e)) => e,
            (None, None) => Unreachable::OutOfReach { distance: f64::NAN, min: 0.0, max: 0.0 },
        }
    }

    /// The two-link solution at one telescope extension: [boom, dipper, tele, pitch].
    fn planar(&self, (px, pz): (f64, f64), phi: f64, tele: f64, elbow_up: bool) -> Result<[f64; 4], Unreachable> {
        let (r1, psi1) = self.link1;
        let (l, h) = (self.tele.0 + tele + self.pitch.0, self.tele.1 + self.pitch.1);
        let r2 = (l * l + h * h).sqrt();
        let psi2 = h.atan2(l);
        let dist2 = px * px + pz * pz;
        let c = (dist2 - r1 * r1 - r2 * r2) / (2.0 * r1 * r2);
        if !(-1.0..=1.0).contains(&c) {
            return Err(Unreachable::OutOfReach { distance: dist2.sqrt(), min: (r1 - r2).abs(), max: r1 + r2 });
        }
        // Standard angles (counter-clockwise in x–z from x): α = ψ − joint sum. The elbow's
        // cosine is c and its sine ±√(1 − c²): no sin or cos of the angle (this runs at every
        // extension the redundancy rule tries).
        let (rel, sin_rel) =
            if elbow_up { (c.acos(), (1.0 - c * c).sqrt()) } else { (-c.acos(), -(1.0 - c * c).sqrt()) };
        let dipper = psi2 - psi1 - rel;
        // α1 = atan2(pz, px) − atan2(r2 sin rel, r1 + r2 cos rel); boom = ψ1 − α1.
        let alpha1 = pz.atan2(px) - (r2 * sin_rel).atan2(r1 + r2 * c);
        let boom = wrap(psi1 - alpha1);
        let dipper = wrap(dipper);
        let pitch = wrap(phi - boom - dipper);
        Ok([boom, dipper, tele, pitch])
    }

    /// The joint most outside its limits (shrunk by `margin`) in `q` = [boom, dipper, tele,
    /// pitch]: (index, value, by how much).
    fn violation(&self, q: &[f64; 4], margin: f64) -> Option<(usize, f64, f64)> {
        [BOOM, DIPPER, TELE, PITCH]
            .into_iter()
            .zip(q)
            .filter_map(|(j, &v)| {
                let [lo, hi] = self.limits[j];
                // The telescope's own limits bound the search already; no margin at its ends.
                let m = if j == TELE { 0.0 } else { margin };
                let by = (lo + m - v).max(v - (hi - m));
                (by > 1e-12).then_some((j, v, by))
            })
            .max_by(|a, b| a.2.total_cmp(&b.2))
    }
}

/// Whether some extension in `tele` and some elbow angle put the dipper within `dipper` (its
/// limits), for the elbow down and up. [`ArmIk::planar`]'s dipper is ψ2 − ψ1 − rel with rel in
/// [0, π] (up) or [−π, 0] (down), wrapped into (−π, π]; ψ2 = atan2(h, l) is monotonic in the
/// extension, so each elbow's dippers fill one interval (before wrapping) between its ends.
fn elbows(dipper: [f64; 2], tele: [f64; 2], psi1: f64, tele_origin: (f64, f64), pitch: (f64, f64)) -> [bool; 2] {
    let h = tele_origin.1 + pitch.1;
    let psi2 = |t: f64| h.atan2(tele_origin.0 + t + pitch.0);
    let (a, b) = (psi2(tele[0]) - psi1, psi2(tele[1]) - psi1);
    let (lo, hi) = (a.min(b), a.max(b));
    // A little slack: a limit met to the last bit still admits the elbow.
    const SLACK: f64 = 1e-6;
    let meets = |from: f64, to: f64| {
        [-TAU, 0.0, TAU].iter().any(|k| from <= dipper[1] + k + SLACK && to >= dipper[0] + k - SLACK)
    };
    [meets(lo, hi + PI), meets(lo - PI, hi)]
}

/// The most telling reason among the branches' failures: a joint limit beats a tilt limit
/// beats being out of reach (the nearer the pose came to a solution, the more specific).
fn pick_reason(failures: Vec<Unreachable>) -> Unreachable {
    let rank = |e: &Unreachable| match e {
        Unreachable::JointLimit { .. } => 0,
        Unreachable::TiltLimit { .. } => 1,
        Unreachable::OutOfReach { .. } => 2,
        Unreachable::NotFinite => 3,
    };
    failures.into_iter().min_by_key(rank).unwrap_or(Unreachable::NotFinite)
}

/// A TCP pose from a position and the tool's approach (x) and closing (y) directions, the
/// approach made unit and the closing made orthogonal to it.
pub fn tool_pose(position: Point, approach: Vector, closing: Vector) -> Option<Pose> {
    let x = approach.try_normalize(1e-9)?;
    let y = (closing - x * x.dot(&closing)).try_normalize(1e-9)?;
    let z = x.cross(&y);
    let r = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
    Some(Pose::from_parts(position.coords.into(), Rotation::from_rotation_matrix(&r)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn heap() -> (MachineDescription, ArmIk) {
        let m = MachineDescription::heap().unwrap();
        let ik = ArmIk::new(&m).unwrap();
        (m, ik)
    }

    /// A random joint state within the limits (margin inside).
    fn random_state(ik: &ArmIk, rng: &mut impl Rng) -> JointState {
        JointState(
            ik.limits
                .iter()
                .map(|[lo, hi]| {
                    let m = ((hi - lo) * 0.02).min(0.05);
                    rng.random_range(lo + m..hi - m)
                })
                .collect(),
        )
    }

    fn pose_error(a: &Pose, b: &Pose) -> (f64, f64) {
        ((a.translation.vector - b.translation.vector).norm(), a.rotation.angle_to(&b.rotation))
    }

    #[test]
    fn fk_ik_round_trips_on_random_reachable_poses() {
        let (m, ik) = heap();
        let fk = m.kinematics().unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let (mut worst_p, mut worst_r) = (0.0f64, 0.0f64);
        for _ in 0..2000 {
            let q = random_state(&ik, &mut rng);
            let want = fk.tcp_pose(&q).unwrap();
            let sols = ik.solve(&want).unwrap_or_else(|e| panic!("{:?}: {e}", q.0));
            for s in &sols {
                fk.check_limits(&s.q).unwrap();
                let (dp, dr) = pose_error(&fk.tcp_pose(&s.q).unwrap(), &want);
                worst_p = worst_p.max(dp);
                worst_r = worst_r.max(dr);
            }
        }
        eprintln!("worst: {:.2e} m, {:.2e} rad", worst_p, worst_r);
        assert!(worst_p < 1e-3 && worst_r < 0.1f64.to_radians());
    }

    impl ArmIk {
        /// The arm joints of the branch of `s` at another telescope extension.
        fn arm_at(&self, pose: &Pose, tele: f64, forward: bool, elbow_up: bool) -> Option<[f64; 4]> {
            let b = self.turn_branches(pose).ok()?.into_iter().flatten().find(|b| b.forward == forward)?;
            self.planar(b.target, b.phi, tele, elbow_up).ok()
        }
    }

    #[test]
    fn skipping_the_elbow_the_limits_rule_out_changes_no_answer() {
        let (m, ik) = heap();
        // HEAP's dipper (0.58 … 2.78 rad) admits only the elbow down.
        assert_eq!(ik.elbows, [true, false]);
        let both = ArmIk { elbows: [true, true], ..ik.clone() };
        let fk = m.kinematics().unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(21);
        for k in 0..400 {
            let mut pose = fk.tcp_pose(&random_state(&ik, &mut rng)).unwrap();
            // Every fourth beyond reach or turned past the tilt limit.
            if k % 4 == 0 {
                pose = Pose::translation(rng.random_range(-4.0..4.0), 0.0, rng.random_range(-2.0..2.0)) * pose;
            }
            assert_eq!(ik.solve(&pose), both.solve(&pose), "pose {k}");
            assert_eq!(ik.first(&pose), both.first(&pose), "pose {k}");
        }
        // Limits wide enough for either elbow admit both.
        assert_eq!(elbows([-3.0, 3.0], [0.0, 1.8], 0.0, (1.0, 0.1), (0.3, 0.0)), [true, true]);
        assert_eq!(elbows([-2.5, -0.5], [0.0, 1.8], 0.0, (1.0, 0.1), (0.3, 0.0)), [false, true]);
    }

    #[test]
    fn the_telescope_is_the_least_extension_that_fits() {
        let (m, ik) = heap();
        let fk = m.kinematics().unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for _ in 0..300 {
            let q = random_state(&ik, &mut rng);
            let want = fk.tcp_pose(&q).unwrap();
            let s = ik.first(&want).unwrap();
            // A solution with the telescope 5 cm shorter does not fit with the margin.
            if s.q.0[TELE] > 0.05 {
                let shorter = ik.arm_at(&want, s.q.0[TELE] - 0.05, s.forward, s.elbow_up);
                assert!(shorter.is_none_or(|q| ik.violation(&q, ik.margin).is_some()), "{:?}", s.q.0);
            }
        }
    }

    #[test]
    fn poses_beyond_reach_or_tilt_are_rejected_with_the_reason() {
        let (_, ik) = heap();
        let down = tool_pose(Point::new(14.0, 0.0, 1.0), -Vector::z(), Vector::y()).unwrap();
        assert!(matches!(ik.solve(&down), Err(Unreachable::OutOfReach { .. })), "{:?}", ik.solve(&down));
        let near = tool_pose(Point::new(0.0, 0.0, 0.5), -Vector::z(), Vector::y()).unwrap();
        assert!(ik.solve(&near).is_err());
        // Approach horizontal but sideways to the arm at 5 m ahead: tilt would be π/2.
        let sideways = tool_pose(Point::new(5.0, 0.0, 1.5), Vector::y(), Vector::z()).unwrap();
        assert!(matches!(ik.solve(&sideways), Err(Unreachable::TiltLimit { .. })), "{:?}", ik.solve(&sideways));
        let nan = Pose::translation(f64::NAN, 0.0, 0.0);
        assert_eq!(ik.solve(&nan), Err(Unreachable::NotFinite));
        // A point straight down in front at 5 m is reachable.
        let ok = tool_pose(Point::new(5.0, -0.3, 0.5), -Vector::z(), Vector::y()).unwrap();
        assert!(ik.reachable(&ok));
    }

    #[test]
    fn machines_of_another_shape_are_refused() {
        let mut m = MachineDescription::heap().unwrap();
        m.joints[3].origin.xyz[1] = 0.1;
        assert!(ArmIk::new(&m).is_err());
    }
}
