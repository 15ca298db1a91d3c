//! The analytic test's contacts read off the target cloud instead of the mesh: what the
//! learned classifier is given beside its images. The images show the cloud at 5 cm cells,
//! too coarse to tell where within 2 cm a jaw first touches or what the surface's normal is
//! there, and those decide force closure. So each jaw's rays are cast at the points between
//! the jaws (a ray meets a point within [`BAND`] of it, at the point's depth), the
//! contacts, antipodality and Ferrari–Canny epsilon follow as on the mesh
//! ([`super::closure::closure_on`]), and a few figures of them go to the network.

use super::closure::{Closure, ClosureParams, Contact, JawRays, Surface, closure_on, patch, patch_centre, verdict};
use super::gripper::{GripperModel, Jaws};
use cairn_drivers::geometry::{Point, Vector};
use cairn_drivers::machine::GripperDesc;

/// How far from a ray a point still meets it, m: about the target cloud's point spacing (2 cm
/// voxels), so that a ray across the surface meets a point or two.
pub const BAND: f64 = 0.02;
/// Figures per grasp ([`features`]).
pub const FEATURES: usize = 14;

/// The points between the jaws (grasp frame, with outward normals), as the analytic test's
/// rays meet them. For parallel jaws each point is offered to the one ray it can meet as it
/// comes (`RayGrid`), and none is kept; otherwise they are kept for the rays to be cast at.
#[derive(Debug, Clone, Default)]
pub struct CloudSurface {
    points: Vec<(Point, Vector)>,
    grid: Option<RayGrid>,
}

/// Two parallel jaws' rays: along ±y from one grid in x–z whose lines lie further apart than
/// twice `BAND`, so that the only ray a point can meet is the one nearest it across, and most
/// points are near none. (Cast ray by ray at every point, the contacts took longer than the
/// images.)
#[derive(Debug, Clone)]
struct RayGrid {
    rays: [JawRays; 2],
    /// The first ray's origin, the lines' spacing along x and z and its inverse, and their
    /// counts.
    o0: Point,
    step: (f64, f64),
    per: (f64, f64),
    lines: (usize, usize),
    /// Each ray's first hit so far (distance, normal), per jaw.
    best: [Vec<Option<(f64, Vector)>>; 2],
}

impl RayGrid {
    /// The grid of `m`'s jaws, if they are parallel and their rays lie on one.
    fn new(m: &GripperModel, p: &ClosureParams) -> Option<Self> {
        if m.jaws != Jaws::Parallel {
            return None;
        }
        let rays = [1, 2].map(|part| JawRays::new(m, part, p));
        let (nu, nv) = (p.grid.0.max(1), p.grid.1.max(1));
        let o = &rays[0].origins;
        let (o0, last_u, last_v) = (*o.first()?, *o.get((nu - 1) * nv)?, *o.get(nv - 1)?);
        let step = ((last_u.x - o0.x) / (nu.max(2) - 1) as f64, (last_v.z - o0.z) / (nv.max(2) - 1) as f64);
        let on_grid = rays.iter().all(|r| {
            r.dir.x == 0.0
                && r.dir.z == 0.0
                && r.origins.len() == nu * nv
                && r.origins.iter().enumerate().all(|(at, q)| {
                    let (i, k) = (at / nv, at % nv);
                    (q.x - o0.x - i as f64 * step.0).abs() < 1e-9 && (q.z - o0.z - k as f64 * step.1).abs() < 1e-9
                })
        });
        let apart = |d: f64, n: usize| n == 1 || d.abs() > 2.0 * BAND;
        (on_grid && apart(step.0, nu) && apart(step.1, nv)).then(|| RayGrid {
            rays,
            o0,
            step,
            per: (1.0 / step.0, 1.0 / step.1),
            lines: (nu, nv),
            best: [vec![None; nu * nv], vec![None; nu * nv]],
        })
    }

    /// Point `q` (its normal from `n`, asked for only if it is met) to the ray it meets, if
    /// any: what [`Surface::cast`] finds, to the last bit.
    #[inline]
    fn offer(&mut self, q: &Point, n: impl FnOnce() -> Vector) {
        // The nearest grid line across, and whether it lies within BAND of it (a little more:
        // the exact test is against the ray's own origin, below). Without branches: most
        // points are near no line, and a branch per test mispredicted most of this test's time.
        // (To i32, not usize: the saturating cast to 64 bits unsigned was a third of it.)
        let line = |w: f64, d: f64, per: f64, n: usize| -> (usize, bool) {
            let a = if n == 1 { 0.0 } else { w * per + 0.5 };
            let i = a as i32;
            (i as usize, (a >= 0.0) & (i < n as i32) & ((w - f64::from(i) * d).abs() <= 2.0 * BAND))
        };
        let (i, near_x) = line(q.x - self.o0.x, self.step.0, self.per.0, self.lines.0);
        let (k, near_z) = line(q.z - self.o0.z, self.step.1, self.per.1, self.lines.1);
        if !(near_x & near_z) {
            return;
        }
        let at = i * self.lines.1 + k;
        let mut normal = None;
        let mut n = Some(n);
        for (r, b) in self.rays.iter().zip(&mut self.best) {
            let w = q - r.origins[at];
            let t = w.y * r.dir.y;
            if w.x * w.x + w.z * w.z <= BAND * BAND && (0.0..=r.max).contains(&t) && b[at].is_none_or(|b| t < b.0) {
                let v = *normal.get_or_insert_with(|| n.take().map_or_else(Vector::zeros, |f| f()));
                b[at] = Some((t, v));
            }
        }
    }

    /// Each jaw's hits.
    fn hits(&self, j: usize) -> Vec<(f64, Contact)> {
        let r = &self.rays[j];
        self.best[j].iter().zip(&r.origins).filter_map(|(b, o)| b.map(|h| r.contact(o, h))).collect()
    }
}

impl CloudSurface {
    /// Empties it for the points of gripper `m`'s closing region, keeping its memory.
    pub fn begin(&mut self, m: &GripperModel, p: &ClosureParams) {
        self.points.clear();
        self.grid = RayGrid::new(m, p);
    }

    /// Adds a point and its outward normal (grasp frame; `n` gives it, called only if it is
    /// needed: most points meet no ray).
    #[inline]
    pub fn push(&mut self, q: Point, n: impl FnOnce() -> Vector) {
        match &mut self.grid {
            Some(g) => g.offer(&q, n),
            None => self.points.push((q, n())),
        }
    }

    /// The analytic verdict on the points pushed since [`CloudSurface::begin`] for gripper
    /// `m` (the one begun with), the centre of mass at `com` (grasp frame), radius of gyration
    /// `rho`.
    pub fn closure(&self, com: &Point, rho: f64, g: &GripperDesc, m: &GripperModel, p: &ClosureParams) -> Closure {
        match &self.grid {
            Some(grid) => verdict([patch(grid.hits(0), p).1, patch(grid.hits(1), p).1], com, rho, p),
            None => closure_on(self, com, rho, g, m, p),
        }
    }
}

impl Surface for CloudSurface {
    /// The nearest point within `BAND` of the ray, met at its own depth along the ray. (Met
    /// where the ray crosses the point's tangent plane instead, the verdicts agreed with the
    /// mesh's no better: F1 0.81 against 0.82 on 60 held-out cases.)
    fn cast(&self, origin: &Point, dir: &Vector, max: f64) -> Option<(f64, Vector)> {
        let mut best: Option<(f64, Vector)> = None;
        for (p, n) in &self.points {
            let w = p - origin;
            let t = w.dot(dir);
            if !(0.0..=max).contains(&t) || (w - dir * t).norm_squared() > BAND * BAND {
                continue;
            }
            if best.is_none_or(|b| t < b.0) {
                best = Some((t, *n));
            }
        }
        best
    }
}

/// What the network is given of a verdict: epsilon (capped at 1) and whether the grasp is
/// antipodal; per jaw (jaw 0, the +y one, first) its contacts over the most kept, how far the
/// line between the patches lies inside its friction cone (cosines: positive inside), the
/// patch's centre along x and z (m), how squarely its normal faces the jaw, and its first
/// touch's gap over the aperture. The gripper's mirror symmetries act on them simply: across
/// z the centres' z change sign, with the jaws swapped the two jaws' blocks swap.
pub fn features(c: &Closure, aperture: f64, p: &ClosureParams) -> [f32; FEATURES] {
    let mut f = [0.0f32; FEATURES];
    f[0] = c.epsilon.clamp(0.0, 1.0) as f32;
    f[1] = f32::from(u8::from(c.antipodal));
    let patches = [patch_centre(&c.contacts[0]), patch_centre(&c.contacts[1])];
    let line = match patches {
        [Some((a, _)), Some((b, _))] => (b - a).try_normalize(1e-9),
        _ => None,
    };
    let cone = 1.0 / (1.0 + p.mu * p.mu).sqrt();
    for (k, side) in [(0usize, 1.0f64), (1, -1.0)] {
        let o = 2 + 6 * k;
        f[o] = c.contacts[k].len() as f32 / p.contacts_per_jaw.max(1) as f32;
        let Some((centre, normal)) = patches[k] else {
            f[o + 1] = -1.0;
            continue;
        };
        // Jaw 0's patch pushes along the line to jaw 1's, jaw 1's against it.
        f[o + 1] = line.map_or(-1.0, |l| (normal.dot(&(l * side)) - cone) as f32);
        f[o + 2] = centre.x as f32;
        f[o + 3] = centre.z as f32;
        f[o + 4] = (-side * normal.y) as f32;
        f[o + 5] = ((aperture / 2.0 - side * centre.y) / aperture.max(1e-6)) as f32;
    }
    f
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grasp::closure::{force_closure, ray_mesh};
    use crate::grasp::detect::{DetectParams, detect};
    use cairn_drivers::geometry::Pose;
    use cairn_drivers::machine::MachineDescription;
    use cairn_drivers::mesh::box_mesh;

    /// A box's faces sampled every 2 cm, with outward normals (grasp frame = box frame).
    fn box_cloud(size: [f64; 3]) -> CloudSurface {
        let mut s = CloudSurface::default();
        let h = size.map(|v| v / 2.0);
        for axis in 0..3 {
            let (a, b) = ((axis + 1) % 3, (axis + 2) % 3);
            let steps = |k: usize| (size[k] / 0.02).round() as usize;
            for i in 0..=steps(a) {
                for j in 0..=steps(b) {
                    for sign in [-1.0, 1.0] {
                        let mut p = Vector::zeros();
                        p[axis] = sign * h[axis];
                        p[a] = -h[a] + size[a] * i as f64 / steps(a) as f64;
                        p[b] = -h[b] + size[b] * j as f64 / steps(b) as f64;
                        let mut n = Vector::zeros();
                        n[axis] = sign;
                        s.push(Point::from(p), || n);
                    }
                }
            }
        }
        s
    }

    #[test]
    fn a_ray_meets_the_cloud_where_it_meets_the_mesh() {
        let s = box_cloud([0.5, 0.7, 0.5]);
        // Down −y from above the +y face, and at a slant.
        let (t, n) = s.cast(&Point::new(0.03, 1.0, -0.11), &-Vector::y(), 2.0).unwrap();
        assert!((t - 0.65).abs() < 1e-9 && n == Vector::y(), "{t} {n:?}");
        let dir = Vector::new(0.0, -1.0, 0.2).normalize();
        let (t, _) = s.cast(&Point::new(0.03, 1.0, -0.11), &dir, 2.0).unwrap();
        assert!((t * dir.y + 0.65).abs() < BAND, "{t}");
        // Beside the box, and short of it.
        assert!(s.cast(&Point::new(0.3, 1.0, 0.0), &-Vector::y(), 2.0).is_none());
        assert!(s.cast(&Point::new(0.0, 1.0, 0.0), &-Vector::y(), 0.5).is_none());
        assert!(CloudSurface::default().cast(&Point::origin(), &Vector::y(), 1.0).is_none());
    }

    #[test]
    fn the_cloud_verdict_is_the_mesh_verdict_on_a_box() {
        let g = MachineDescription::heap().unwrap().gripper;
        let p = ClosureParams::default();
        // Edges 4 cm or more from the rays (an edge's points face two ways at one depth).
        let size = [0.4, 0.7, 0.5];
        let (cloud, mesh) = (box_cloud(size), ray_mesh(&box_mesh(size)).unwrap());
        for (aperture, at) in [(1.2, Pose::identity()), (1.2, Pose::translation(0.0, 1.2, 0.0))] {
            let m = GripperModel::new(&g, aperture).unwrap();
            let on_mesh = force_closure(&mesh, &at, &Point::origin(), 0.3, &g, &m, &p);
            let mut moved = CloudSurface::default();
            moved.begin(&m, &p);
            for (q, n) in &cloud.points {
                moved.push(at * q, || *n);
            }
            let on_cloud = moved.closure(&(at * Point::origin()), 0.3, &g, &m, &p);
            assert_eq!(on_cloud.force_closed(), on_mesh.force_closed(), "{on_cloud:?} {on_mesh:?}");
            assert!((on_cloud.epsilon - on_mesh.epsilon).abs() < 0.02, "{on_cloud:?} {on_mesh:?}");
            let f = features(&on_cloud, aperture, &p);
            assert!(f.iter().all(|v| v.is_finite()));
            if on_mesh.force_closed() {
                assert_eq!(f[1], 1.0);
                // Squarely on both faces, 0.25 m in from each jaw of 1.2 m.
                for o in [2, 8] {
                    assert!(f[o + 1] > 0.0 && (f[o + 4] - 1.0).abs() < 1e-6, "{f:?}");
                    assert!((f[o + 5] - 0.25 / 1.2).abs() < 1e-6, "{f:?}");
                }
            }
        }
    }

    /// Point by point (parallel jaws) the contacts are those of casting every ray at every
    /// point: on a boulder's hypotheses, the same verdicts to the last bit.
    #[test]
    fn contacts_found_point_by_point_are_those_of_every_ray_cast() {
        use cairn_drivers::stone::procedural::{BoulderParams, boulder};
        let g = MachineDescription::heap().unwrap().gripper;
        let p = ClosureParams::default();
        let stone = boulder("b1".parse().unwrap(), 11, &BoulderParams::default()).unwrap();
        let place = Pose::translation(2.0, 1.0, 0.6);
        let cloud = crate::grasp::scene::planning_cloud(&stone, &place, &[], &[], None, &Default::default()).unwrap();
        let d = detect(&cloud.target, &cloud.obstacles, None, &g, &DetectParams { samples: 60, ..Default::default() })
            .unwrap();
        let normals = cloud.target.normals.as_ref().unwrap();
        let (mut closed, mut touched) = (0, 0);
        for h in &d.kept {
            let m = GripperModel::new(&g, h.aperture).unwrap();
            let (mut fast, mut every) = (CloudSurface::default(), CloudSurface::default());
            fast.begin(&m, &p);
            assert!(fast.grid.is_some(), "not on the point-by-point path");
            for (q, n) in cloud.target.points.iter().zip(normals) {
                let q = h.pose.inverse_transform_point(q);
                if m.closing.contains(&q) {
                    fast.push(q, || h.pose.inverse_transform_vector(n));
                    every.push(q, || h.pose.inverse_transform_vector(n));
                }
            }
            let com = h.pose.inverse() * cloud.com;
            let fast = fast.closure(&com, 0.3, &g, &m, &p);
            assert_eq!(fast, closure_on(&every, &com, 0.3, &g, &m, &p));
            closed += usize::from(fast.force_closed());
            touched += usize::from(fast.contacts.iter().all(|c| !c.is_empty()));
        }
        assert!(closed > 0 && touched > d.kept.len() / 2, "{closed} closed, {touched} touched of {}", d.kept.len());
    }
}
