//! The gripper as the planner sees it: convex boxes (the palm and the two jaws at a given
//! opening) in the *grasp frame* — origin at the tool centre point, x the approach direction,
//! y the closing direction, z along the jaws' width — and the *closing region* between the
//! jaws. Built from the machine description ([`GripperDesc`]), so the planner grips with the
//! machine's real jaws.
//!
//! Moving the gripper along its approach until it touches the cloud is an exact per-point
//! sweep: for a box and a point, the advances at which the box contains the point form an
//! interval, found by the slab method along the approach axis; the first contact is the least
//! interval start over all boxes and points.

use cairn_drivers::geometry::{Point, Pose, Vector};
use cairn_drivers::machine::GripperDesc;

/// A box: its pose in the grasp frame and its half extents.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GripperBox {
    /// `T_grasp_box`.
    pub pose: Pose,
    /// Half extents along the box's axes, m.
    pub half: Vector,
}

impl GripperBox {
    /// Advances `d` along the grasp frame's +x (the approach) at which this box contains
    /// `p` (grasp frame): `[lo, hi]`, or `None` if it never does.
    /// (Inlined: detection's hot loop calls it per point; the turned case stays out of line.)
    #[inline]
    pub fn sweep_interval(&self, p: &Point) -> Option<(f64, f64)> {
        if self.axis_aligned() {
            // Axis-aligned (the palm, parallel jaws): the same slabs without rotating anything,
            // the exact same figures (detection's hot loop; 40 % of a plan before).
            let q = p - self.pose.translation.vector;
            if q.y.abs() > self.half.y || q.z.abs() > self.half.z {
                return None;
            }
            return Some((q.x - self.half.x, q.x + self.half.x));
        }
        self.turned_sweep_interval(p)
    }

    /// [`GripperBox::sweep_interval`] for a box turned in the grasp frame.
    #[inline(never)]
    fn turned_sweep_interval(&self, p: &Point) -> Option<(f64, f64)> {
        self.interval_along(p, &Vector::x())
    }

    /// Advances `d` along `dir` (grasp frame) at which this box contains `p` (grasp frame):
    /// `[lo, hi]`, or `None` if it never does. The slab method, as
    /// [`GripperBox::sweep_interval`] along the approach.
    pub fn interval_along(&self, p: &Point, dir: &Vector) -> Option<(f64, f64)> {
        // In the box frame the gripper moves by d·a; the point moves by −d·a relative to it.
        let q = self.pose.inverse_transform_point(p);
        let a = self.pose.inverse_transform_vector(dir);
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        for k in 0..3 {
            // q_k − d·a_k ∈ [−h_k, h_k]
            let (qk, ak, hk) = (q[k], a[k], self.half[k]);
            if ak.abs() < 1e-12 {
                if qk.abs() > hk {
                    return None;
                }
                continue;
            }
            let (t0, t1) = ((qk - hk) / ak, (qk + hk) / ak);
            let (t0, t1) = if t0 <= t1 { (t0, t1) } else { (t1, t0) };
            lo = lo.max(t0);
            hi = hi.min(t1);
            if lo > hi {
                return None;
            }
        }
        Some((lo, hi))
    }

    /// Whether its axes are the grasp frame's (the palm, parallel jaws): sweeps need no
    /// rotation then.
    #[inline]
    pub fn axis_aligned(&self) -> bool {
        let r = &self.pose.rotation;
        r.i == 0.0 && r.j == 0.0 && r.k == 0.0
    }

    /// Its eight corners in the grasp frame.
    pub fn corners(&self) -> [Point; 8] {
        std::array::from_fn(|c| {
            let s = |bit: usize| if c & bit == 0 { -1.0 } else { 1.0 };
            self.pose * Point::new(s(1) * self.half.x, s(2) * self.half.y, s(4) * self.half.z)
        })
    }

    /// Whether the box contains `p` (grasp frame).
    #[inline]
    pub fn contains(&self, p: &Point) -> bool {
        if self.axis_aligned() {
            let q = p - self.pose.translation.vector;
            return (0..3).all(|k| q[k].abs() <= self.half[k]);
        }
        let q = self.pose.inverse_transform_point(p);
        (0..3).all(|k| q[k].abs() <= self.half[k])
    }
}

/// How the planner moves the jaws.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Jaws {
    /// Parallel plates sliding along y, their inner faces at ±aperture/2 over their whole
    /// length from the pivots to the tips: how the simulator moves HEAP's jaws (see
    /// `cairn_drivers::sim::world`), so that what is planned is what is executed.
    #[default]
    Parallel,
    /// Turning about their pivots, as HEAP's jaws do: open, they form a wedge that narrows
    /// towards the palm.
    Pivoting,
}

/// The gripper at one opening.
#[derive(Debug, Clone, PartialEq)]
pub struct GripperModel {
    /// How the jaws move.
    pub jaws: Jaws,
    /// Jaw angle, rad (outward positive).
    pub angle: f64,
    /// Opening between the jaw tips' inner faces, m.
    pub aperture: f64,
    /// Palm, jaw 0 (+y side), jaw 1.
    pub parts: [GripperBox; 3],
    /// The closing region: between the jaws' inner faces, from the palm's front to the jaw
    /// tips, as wide as the jaws.
    pub closing: ClosingRegion,
}

/// The space between the jaws (grasp frame): what a grasp closes on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClosingRegion {
    /// From the palm's front face to the jaw tips, along x.
    pub x: (f64, f64),
    /// Half the jaws' width, along z.
    pub half_z: f64,
    /// Each jaw box and the sign of its local y towards the other jaw.
    jaws: [(GripperBox, f64); 2],
}

impl ClosingRegion {
    /// Its corners (grasp frame): on each jaw's inner face, at the palm's front and at the
    /// tips, at either edge of the jaws' width. The region is their convex hull, so its lowest
    /// or farthest point is one of them.
    pub fn corners(&self) -> [Point; 8] {
        std::array::from_fn(|c| {
            let (b, inward) = &self.jaws[c / 4];
            let x = if c & 1 == 0 { self.x.0 } else { self.x.1 };
            let z = if c & 2 == 0 { -self.half_z } else { self.half_z };
            // The inner face's plane, solved for y at (x, z).
            let n = b.pose.rotation * Vector::y();
            let on = b.pose * Point::new(0.0, inward * b.half.y, 0.0);
            Point::new(x, (n.dot(&on.coords) - n.x * x - n.z * z) / n.y, z)
        })
    }

    /// Whether the region is the box its corners bound (parallel jaws; turned jaws make a
    /// wedge).
    pub fn is_box(&self) -> bool {
        self.jaws.iter().all(|(b, _)| b.axis_aligned())
    }

    /// Whether `p` (grasp frame) lies between the jaws. The tips' plane is not inside: a point
    /// there is touched end-on by a jaw (the jaw stands on it), not enclosed. (Inlined:
    /// detection counts millions of points here.)
    #[inline]
    pub fn contains(&self, p: &Point) -> bool {
        if p.x < self.x.0 || p.x >= self.x.1 - 1e-9 || p.z.abs() > self.half_z {
            return false;
        }
        self.jaws.iter().all(|(b, inward)| {
            // Parallel jaws need no rotation (detection counts millions of points here).
            let y = if b.axis_aligned() { p.y - b.pose.translation.y } else { b.pose.inverse_transform_point(p).y };
            y * inward > b.half.y
        })
    }
}

/// Why a gripper model cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GripperError {
    /// The aperture is not one the jaws can open to.
    #[error("aperture {0} m is outside what the jaws allow (0 to {1} m)")]
    Aperture(f64, f64),
}

impl GripperModel {
    /// The gripper opened to `aperture` (m between the jaw tips' inner faces), jaws parallel.
    pub fn new(g: &GripperDesc, aperture: f64) -> Result<Self, GripperError> {
        Self::with_jaws(g, aperture, Jaws::Parallel)
    }

    /// The gripper opened to `aperture`, its jaws moving as `jaws` says.
    pub fn with_jaws(g: &GripperDesc, aperture: f64, jaws: Jaws) -> Result<Self, GripperError> {
        let angle = g.angle_for_aperture(aperture).ok_or(GripperError::Aperture(aperture, g.max_aperture.value))?;
        Ok(match jaws {
            Jaws::Pivoting => Self::at_angle(g, angle),
            Jaws::Parallel => {
                let j = &g.jaw;
                let half = aperture / 2.0 + j.thickness / 2.0;
                let plate = |side: f64| Pose::translation(g.pivot_x, side * half, g.tcp.xyz[2]);
                Self::build(g, angle, aperture, [plate(1.0), plate(-1.0)], Jaws::Parallel)
            }
        })
    }

    /// The gripper with its jaws at `angle` (rad, outward positive; not checked against the
    /// limits: closing sweeps use it).
    pub fn at_angle(g: &GripperDesc, angle: f64) -> Self {
        Self::build(g, angle, g.aperture_at(angle), g.jaw_poses(angle), Jaws::Pivoting)
    }

    /// The model with the jaw frames at `jaw_frames` (gripper frame; at the pivot, x along the
    /// jaw).
    fn build(g: &GripperDesc, angle: f64, aperture: f64, jaw_frames: [Pose; 2], jaws: Jaws) -> Self {
        // The grasp frame is the gripper frame moved to the TCP (same axes).
        let to_grasp = Pose::translation(-g.tcp.xyz[0], -g.tcp.xyz[1], -g.tcp.xyz[2]);
        let palm = GripperBox {
            pose: to_grasp * Pose::translation(g.palm.center[0], g.palm.center[1], g.palm.center[2]),
            half: Vector::from(g.palm.size.value) / 2.0,
        };
        let j = &g.jaw;
        // A jaw box runs along its frame's x from the pivot, centred on the jaw line (as
        // `GripperDesc::aperture_at` measures it).
        let jaw = |t_gripper_jaw: Pose| GripperBox {
            pose: to_grasp * t_gripper_jaw * Pose::translation(j.length / 2.0, 0.0, 0.0),
            half: Vector::new(j.length / 2.0, j.thickness / 2.0, j.width / 2.0),
        };
        let [p0, p1] = jaw_frames;
        let parts = [palm, jaw(p0), jaw(p1)];
        let front = palm.pose.translation.vector.x + palm.half.x;
        let tips = parts[1].pose * Point::new(parts[1].half.x, 0.0, 0.0);
        let inward = |b: &GripperBox| {
            let mid = Point::new(b.pose.translation.vector.x, 0.0, 0.0);
            b.pose.inverse_transform_point(&mid).y.signum()
        };
        let closing = ClosingRegion {
            x: (front, tips.x.max(front)),
            half_z: j.width / 2.0,
            jaws: [(parts[1], inward(&parts[1])), (parts[2], inward(&parts[2]))],
        };
        GripperModel { jaws, angle, aperture, parts, closing }
    }

    /// How far the gripper, starting where it is, can move along its approach (+x of the
    /// grasp frame) before a part touches one of `points` (grasp frame): `Some(d)` with `d ≥ 0`,
    /// `None` when a point is already inside a part (the start collides), `Some(∞)` when
    /// nothing is ever touched.
    pub fn free_advance<'a>(&self, points: impl IntoIterator<Item = &'a Point>) -> Option<f64> {
        let mut best = f64::INFINITY;
        for p in points {
            for part in &self.parts {
                if let Some((lo, hi)) = part.sweep_interval(p) {
                    if lo <= 0.0 && hi >= 0.0 {
                        return None;
                    }
                    if lo > 0.0 {
                        best = best.min(lo);
                    }
                }
            }
        }
        Some(best)
    }

    /// The reach of the gripper from the TCP: a sphere of this radius about the TCP holds
    /// every part.
    pub fn reach(&self) -> f64 {
        self.parts.iter().map(|b| b.pose.translation.vector.norm() + b.half.norm()).fold(0.0, f64::max)
    }

    /// The lowest world height any part reaches with the grasp frame at `t_world_grasp`.
    pub fn lowest(&self, t_world_grasp: &Pose) -> f64 {
        self.parts.iter().flat_map(|b| b.corners()).map(|c| (t_world_grasp * c).z).fold(f64::INFINITY, f64::min)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cairn_drivers::machine::MachineDescription;

    fn heap() -> GripperDesc {
        MachineDescription::heap().unwrap().gripper
    }

    #[test]
    fn the_closing_region_lies_between_the_jaws_and_in_front_of_the_palm() {
        for jaws in [Jaws::Parallel, Jaws::Pivoting] {
            let m = GripperModel::with_jaws(&heap(), 1.2, jaws).unwrap();
            let c = &m.closing;
            // The TCP (the grasp frame's origin) is inside the closing region.
            assert!(c.contains(&Point::origin()), "{c:?}");
            // No point of the region is inside a part: a grid through it.
            let mut inside = 0;
            for i in 0..=40 {
                for k in 0..=40 {
                    for l in [-0.25, 0.0, 0.25] {
                        let p = Point::new(c.x.0 + (c.x.1 - c.x.0) * i as f64 / 40.0, -0.9 + 1.8 * k as f64 / 40.0, l);
                        if c.contains(&p) {
                            inside += 1;
                            assert!(m.parts.iter().all(|b| !b.contains(&p)), "{p}");
                        }
                    }
                }
            }
            assert!(inside > 500, "{inside}");
            // Its corners bound it: every point inside lies within their box, and each corner
            // has points of the region within a centimetre.
            let corners = c.corners();
            let (lo, hi) = corners
                .iter()
                .fold((Point::from(Vector::repeat(f64::MAX)), Point::from(Vector::repeat(f64::MIN))), |(l, h), q| {
                    (l.inf(q), h.sup(q))
                });
            for i in 0..=40 {
                for k in 0..=40 {
                    for l in 0..=8 {
                        let p = Point::new(
                            -1.0 + 1.5 * i as f64 / 40.0,
                            -1.0 + 2.0 * k as f64 / 40.0,
                            -0.4 + 0.8 * l as f64 / 8.0,
                        );
                        if c.contains(&p) {
                            assert!(
                                (0..3).all(|d| p[d] >= lo[d] - 1e-9 && p[d] <= hi[d] + 1e-9),
                                "{p} outside the corners"
                            );
                        }
                    }
                }
            }
            for q in corners {
                let toward = (Point::new((c.x.0 + c.x.1) / 2.0, 0.0, 0.0) - q).normalize() * 0.01;
                assert!(c.contains(&(q + toward)), "{q} is not a corner of {c:?}");
            }
            // The jaws are on either side in y; the region is about as wide as the aperture at
            // the tips (the aperture is measured at the inner tip corners, a little further out).
            assert!(m.parts[1].pose.translation.vector.y > 0.3 && m.parts[2].pose.translation.vector.y < -0.3);
            assert!(
                c.contains(&Point::new(c.x.1 - 1e-6, 0.55, 0.0)) && !c.contains(&Point::new(c.x.1 - 1e-6, 0.62, 0.0))
            );
            // Parallel plates keep the aperture down to the palm; pivoting jaws narrow towards it.
            let near_palm = Point::new(c.x.0 + 0.05, 0.55, 0.0);
            assert_eq!(c.contains(&near_palm), jaws == Jaws::Parallel);
        }
        assert!(GripperModel::new(&heap(), -0.1).is_err() && GripperModel::new(&heap(), 2.5).is_err());
    }

    #[test]
    fn the_sweep_stops_exactly_at_first_contact() {
        let m = GripperModel::new(&heap(), 1.0).unwrap();
        // A wall of points 3 m ahead, 2 m wide: the jaw tips touch it first.
        let wall: Vec<Point> = (0..41)
            .flat_map(|i| (0..41).map(move |k| Point::new(3.0, -1.0 + i as f64 * 0.05, -1.0 + k as f64 * 0.05)))
            .collect();
        let d = m.free_advance(&wall).unwrap();
        let tip =
            m.parts.iter().map(|b| (0..8).map(|c| corner(b, c).x).fold(f64::MIN, f64::max)).fold(f64::MIN, f64::max);
        assert!((d - (3.0 - tip)).abs() < 1e-9, "{d} vs {}", 3.0 - tip);
        // Moved by d, no point is inside a part; a little further, one is.
        let moved = |e: f64| wall.iter().map(|p| p - Vector::x() * e).collect::<Vec<_>>();
        assert!(m.parts.iter().all(|b| moved(d - 1e-6).iter().all(|p| !b.contains(p))));
        assert!(m.parts.iter().any(|b| moved(d + 1e-3).iter().any(|p| b.contains(p))));
        // A point inside the palm at the start: the start collides.
        let palm = m.parts[0].pose.translation.vector;
        assert_eq!(m.free_advance(&[Point::from(palm)]), None);
        // A point between the jaws is reached by the palm; one beside the gripper never.
        let palm_front = m.parts[0].pose.translation.vector.x + m.parts[0].half.x;
        assert!((m.free_advance(&[Point::new(0.5, 0.0, 0.0)]).unwrap() - (0.5 - palm_front)).abs() < 1e-9);
        assert_eq!(m.free_advance(&[Point::new(0.5, 2.0, 0.0)]), Some(f64::INFINITY));
    }

    fn corner(b: &GripperBox, c: usize) -> Point {
        let s = |bit: usize| if c & bit == 0 { -1.0 } else { 1.0 };
        b.pose * Point::new(s(1) * b.half.x, s(2) * b.half.y, s(4) * b.half.z)
    }
}
