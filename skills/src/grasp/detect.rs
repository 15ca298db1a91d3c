//! Grasp detection (Section III-B): at surface samples of the target, local frames; at each,
//! the gripper in several orientations and openings, moved along its approach until a part
//! touches the target or comes within a clearance of any other point; kept when its closing
//! region then holds points of the target only, and enough of them.
//!
//! Orientations: the frame turned about its z (the axis of least curvature) by `turns_z`
//! angles spread over (−π/2, π/2), times `turns_y` tilts about its y over [0, π/4], times
//! `rolls` about its x (the approach) over [0, π/2] — by default 5 × 1 × 2 = 10 per sample.
//! The gripper approaches along −x of the turned frame (into the surface), closes along its y.
//! The rolls are ours: on flat faces the axis of least curvature is arbitrary, and with it the
//! closing direction; a stone set between wall neighbours must be gripped closing across the
//! wall, which turns about y and z alone would find only by chance.

use super::frames::{LocalFrame, local_frame, sample_indices};
use super::gripper::{GripperError, GripperModel, Jaws};
use crate::perception::index::PointIndex;
use crate::perception::par_chunks;
use cairn_drivers::cloud::PointCloud;
use cairn_drivers::geometry::{Point, Pose, Rotation, Vector};
use cairn_drivers::machine::GripperDesc;
use nalgebra::{Matrix3, Rotation3, Translation3};

/// Detection settings; the paper's where it gives them.
#[derive(Debug, Clone, PartialEq)]
pub struct DetectParams {
    /// Surface samples on the target (paper: 2000).
    pub samples: usize,
    /// Radius of the ball the local frame is computed over, m (0.1).
    pub frame_radius: f64,
    /// Turns about the frame's z per sample (5).
    pub turns_z: usize,
    /// Tilts about the frame's y per sample (1: none).
    pub turns_y: usize,
    /// Rolls about the approach per sample (2: 0 and π/2).
    pub rolls: usize,
    /// Openings tried, evenly up to the full aperture (3).
    pub openings: usize,
    /// Fewest target points the closing region must hold (10).
    pub min_points: usize,
    /// The jaw tips start this far before the sample, m (0.05).
    pub stand_off: f64,
    /// The gripper stops this far short of the first obstacle point it would touch, m (0.015):
    /// jaw tips set on the ground at the desired pose end on the ground at a pick in the same
    /// orientation, where they cannot close (the pick check keeps 0.01 from the ground plane;
    /// 0.04 made grasps on thin stones too shallow to hold).
    pub clearance: f64,
    /// How the jaws move (parallel, as the simulator moves them).
    pub jaws: Jaws,
    /// Seed of the sampling.
    pub seed: u64,
}

impl Default for DetectParams {
    fn default() -> Self {
        DetectParams {
            samples: 2000,
            frame_radius: 0.1,
            turns_z: 5,
            turns_y: 1,
            rolls: 2,
            openings: 3,
            min_points: 10,
            stand_off: 0.05,
            clearance: 0.015,
            jaws: Jaws::Parallel,
            seed: 0,
        }
    }
}

/// A grasp hypothesis in the cloud's frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Hypothesis {
    /// Index of the sample point in the cloud.
    pub sample: usize,
    /// `T_cloud_grasp`: the TCP at the grasp, x the approach, y the closing direction.
    pub pose: Pose,
    /// Opening, m, and jaw angle, rad.
    pub aperture: f64,
    /// Jaw angle for it, rad.
    pub angle: f64,
    /// Target points in the closing region.
    pub enclosed: usize,
}

impl Hypothesis {
    /// The approach direction (unit, cloud frame).
    pub fn approach(&self) -> Vector {
        self.pose.rotation * Vector::x()
    }

    /// The closing direction (unit, cloud frame).
    pub fn closing(&self) -> Vector {
        self.pose.rotation * Vector::y()
    }
}

/// What detection found, with the counts per stage.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Detection {
    /// Hypotheses kept.
    pub kept: Vec<Hypothesis>,
    /// Samples with a local frame.
    pub frames: usize,
    /// Hypotheses tried (frames × orientations × openings).
    pub tried: usize,
    /// Dropped: the gripper collides where the sweep starts.
    pub start_collides: usize,
    /// Dropped: the closing region holds points of something else.
    pub foreign_points: usize,
    /// Dropped: the closing region holds too few target points.
    pub too_few_points: usize,
    /// Dropped: the gripper reaches beyond the constraint plane.
    pub beyond_plane: usize,
}

/// Why detection cannot run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DetectError {
    /// A cloud is malformed.
    #[error("grasp planning cloud: {0}")]
    Cloud(String),
    /// The target has no points.
    #[error("the target has no surface points")]
    NoTarget,
    /// An opening is impossible.
    #[error(transparent)]
    Gripper(#[from] GripperError),
    /// A parameter is out of range.
    #[error("{0}")]
    Params(String),
}

/// The openings tried: `n` evenly spaced up to the full aperture (the largest first).
pub fn openings(g: &GripperDesc, n: usize) -> Vec<f64> {
    let max = g.max_aperture.value;
    (0..n).map(|k| max * (n - k) as f64 / n as f64).collect()
}

/// The orientations tried at a frame: rotations applied in the frame (about z, then y).
pub fn orientations(p: &DetectParams) -> Vec<Rotation3<f64>> {
    let spread = |n: usize, k: usize, max: f64| if n > 1 { max * k as f64 / (n - 1) as f64 } else { 0.0 };
    let mut out = Vec::with_capacity(p.turns_z * p.turns_y.max(1) * p.rolls.max(1));
    for i in 0..p.turns_z {
        let a = -std::f64::consts::FRAC_PI_2 + std::f64::consts::PI * (i as f64 + 0.5) / p.turns_z as f64;
        for k in 0..p.turns_y.max(1) {
            let b = spread(p.turns_y, k, std::f64::consts::FRAC_PI_4);
            for r in 0..p.rolls.max(1) {
                let c = spread(p.rolls, r, std::f64::consts::FRAC_PI_2);
                out.push(
                    Rotation3::from_axis_angle(&Vector::z_axis(), a)
                        * Rotation3::from_axis_angle(&Vector::y_axis(), b)
                        * Rotation3::from_axis_angle(&Vector::x_axis(), c),
                );
            }
        }
    }
    out
}

/// The grasp frame's rotation for a local frame turned by `turn`: approach = −x', closing =
/// y', and z = approach × closing = −z'.
fn grasp_rotation(f: &LocalFrame, turn: &Rotation3<f64>) -> Rotation {
    let m = (f.axes * turn).into_inner();
    let (x, y, z) = (m.column(0).into_owned(), m.column(1).into_owned(), m.column(2).into_owned());
    let r = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[-x, y, -z]));
    Rotation::from_rotation_matrix(&r)
}

/// A half-space the gripper must stay out of: points `x` with `(x − point) · normal > margin`
/// (the constraint plane at the object's lowest point along the placement direction).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Forbidden {
    /// A point on the plane.
    pub point: Point,
    /// Unit normal, pointing into the forbidden side.
    pub normal: Vector,
    /// How far past the plane a part may reach, m: a ray-cast placement direction is a few
    /// degrees uncertain, which tilts the plane by centimetres across the jaws (the planning
    /// cloud uses 0.03; the map's own points still stop the gripper at the real support).
    pub margin: f64,
}

impl Forbidden {
    /// Whether any corner of the gripper at `pose` (grasp frame → cloud) is beyond the plane.
    fn crossed_by(&self, m: &GripperModel, pose: &Pose) -> bool {
        m.parts.iter().flat_map(|b| b.corners()).any(|c| (pose * c - self.point).dot(&self.normal) > self.margin + 1e-9)
    }
}

/// Detects grasp hypotheses on `target` (its surface points, with outward normals) among
/// `obstacles` (every other point of the planning cloud), for gripper `g`; with `forbidden`,
/// grasps reaching beyond that plane are dropped.
pub fn detect(
    target: &PointCloud,
    obstacles: &[Point],
    forbidden: Option<&Forbidden>,
    g: &GripperDesc,
    p: &DetectParams,
) -> Result<Detection, DetectError> {
    if target.normals.is_none() {
        return Err(DetectError::Cloud("the target's points need normals".into()));
    }
    target.validate().map_err(|e| DetectError::Cloud(e.to_string()))?;
    if target.is_empty() {
        return Err(DetectError::NoTarget);
    }
    if let Some(i) = obstacles.iter().position(|q| !q.coords.iter().all(|c| c.is_finite())) {
        return Err(DetectError::Cloud(format!("obstacle point {i} is not finite")));
    }
    if !(p.frame_radius.is_finite() && p.frame_radius > 0.0 && p.stand_off.is_finite() && p.stand_off >= 0.0) {
        return Err(DetectError::Params("frame_radius must be positive, stand_off not negative".into()));
    }
    let frames_index = PointIndex::new(&target.points).ok_or(DetectError::NoTarget)?;
    // One index over everything the gripper can touch: target points first.
    let nt = target.len();
    let all: Vec<Point> = target.points.iter().chain(obstacles).copied().collect();
    let index = PointIndex::new(&all).ok_or(DetectError::NoTarget)?;
    let models: Vec<GripperModel> =
        openings(g, p.openings).into_iter().map(|a| GripperModel::with_jaws(g, a, p.jaws)).collect::<Result<_, _>>()?;
    let turns = orientations(p);
    let bounds: Vec<[f64; 6]> = models.iter().map(part_bounds).collect();
    let candidates: Vec<usize> = (0..nt).collect();
    let samples = sample_indices(&candidates, p.samples, p.seed);
    let major = major_axis(&target.points);
    let ctx = Context {
        target,
        all: &all,
        nt,
        index: &index,
        frames_index: &frames_index,
        models: &models,
        bounds: &bounds,
        turns: &turns,
        forbidden,
        p,
        sweep: Sweep::new(&models, &bounds, p.stand_off),
        major,
    };
    // Samples in parallel, merged in order (the result does not depend on the core count).
    let parts = par_chunks(samples.len(), 8, |r| {
        let mut out = Detection::default();
        for &s in &samples[r] {
            ctx.sample(s, &mut out);
        }
        out
    });
    let mut out = Detection::default();
    for d in parts {
        out.kept.extend(d.kept);
        out.frames += d.frames;
        out.tried += d.tried;
        out.start_collides += d.start_collides;
        out.foreign_points += d.foreign_points;
        out.too_few_points += d.too_few_points;
        out.beyond_plane += d.beyond_plane;
    }
    Ok(out)
}

/// The principal axis of largest spread of `points`.
fn major_axis(points: &[Point]) -> Vector {
    let n = points.len().max(1) as f64;
    let c = points.iter().fold(Vector::zeros(), |a, p| a + p.coords) / n;
    let cov = points.iter().fold(Matrix3::zeros(), |a, p| {
        let d = p.coords - c;
        a + d * d.transpose()
    });
    let e = nalgebra::SymmetricEigen::new(cov);
    let k = (0..3).max_by(|&a, &b| e.eigenvalues[a].total_cmp(&e.eigenvalues[b])).unwrap_or(0);
    e.eigenvectors.column(k).into_owned()
}

/// The bounding box of a gripper's parts in the grasp frame: [x0, x1, y0, y1, z0, z1].
fn part_bounds(m: &GripperModel) -> [f64; 6] {
    let mut b = [f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY];
    for part in &m.parts {
        for c in 0..8 {
            let s = |bit: usize| if c & bit == 0 { -1.0 } else { 1.0 };
            let q = part.pose * Point::new(s(1) * part.half.x, s(2) * part.half.y, s(4) * part.half.z);
            for k in 0..3 {
                b[2 * k] = b[2 * k].min(q[k]);
                b[2 * k + 1] = b[2 * k + 1].max(q[k]);
            }
        }
    }
    b
}

/// The sweep's extent, the same at every sample: each model starts with the sample at
/// `x = back` (its jaw tips `stand_off` before it) and travels until its palm's front reaches it.
struct Sweep {
    backs: Vec<f64>,
    travels: Vec<f64>,
    /// What any opening could touch or enclose, relative to the sample in the grasp frame:
    /// the union of the parts' swept boxes, [x0, x1, y0, y1, z0, z1].
    union: [f64; 6],
    /// The distance from the sample to the union's farthest corner: the neighbourhood every
    /// orientation's sweep lies in.
    radius: f64,
}

impl Sweep {
    fn new(models: &[GripperModel], bounds: &[[f64; 6]], stand_off: f64) -> Self {
        let backs: Vec<f64> = models.iter().map(|m| m.closing.x.1 + stand_off).collect();
        let travels: Vec<f64> = models.iter().zip(&backs).map(|(m, b)| b - m.closing.x.0).collect();
        let union = bounds.iter().zip(backs.iter().zip(&travels)).fold(
            [f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY],
            |u, (b, (back, travel))| {
                [
                    u[0].min(b[0] - back),
                    u[1].max(b[1] + travel - back),
                    u[2].min(b[2]),
                    u[3].max(b[3]),
                    u[4].min(b[4]),
                    u[5].max(b[5]),
                ]
            },
        );
        let far = |lo: f64, hi: f64| lo.abs().max(hi.abs());
        let radius = Vector::new(far(union[0], union[1]), far(union[2], union[3]), far(union[4], union[5])).norm();
        Sweep { backs, travels, union, radius }
    }
}

/// What every sample's search reads.
struct Context<'a> {
    target: &'a PointCloud,
    /// Target points, then obstacles.
    all: &'a [Point],
    nt: usize,
    index: &'a PointIndex,
    frames_index: &'a PointIndex,
    models: &'a [GripperModel],
    bounds: &'a [[f64; 6]],
    turns: &'a [Rotation3<f64>],
    forbidden: Option<&'a Forbidden>,
    p: &'a DetectParams,
    sweep: Sweep,
    /// The target's longest principal axis (frames on flat faces follow it).
    major: Vector,
}

impl Context<'_> {
    /// Every hypothesis at sample `s`, counted into `out`.
    fn sample(&self, s: usize, out: &mut Detection) {
        let p = self.p;
        let Some(frame) =
            local_frame(self.target, self.frames_index, &self.target.points[s], p.frame_radius, Some(&self.major))
        else {
            return;
        };
        out.frames += 1;
        // One neighbourhood for every hypothesis here: the farthest corner of the swept union.
        let union = &self.sweep.union;
        let near = self.index.within(&frame.origin, self.sweep.radius);
        let rel: Vec<Vector> = near.iter().map(|&i| self.all[i] - frame.origin).collect();
        let (backs, travels) = (&self.sweep.backs, &self.sweep.travels);
        let mut turned: Vec<(Vector, bool)> = Vec::with_capacity(rel.len());
        let mut local: Vec<(Point, bool)> = Vec::with_capacity(rel.len());
        for turn in self.turns {
            let rotation = grasp_rotation(&frame, turn);
            let inv = rotation.inverse().to_rotation_matrix().into_inner();
            let (rx, ry, rz) = (inv.row(0).transpose(), inv.row(1).transpose(), inv.row(2).transpose());
            // Each point turned once per orientation, relative to the sample; the union's
            // thinnest side (across the jaws' width) first, so most points cost one dot product.
            turned.clear();
            for (k, r) in rel.iter().enumerate() {
                let z = rz.dot(r);
                if z < union[4] || z > union[5] {
                    continue;
                }
                let y = ry.dot(r);
                if y < union[2] || y > union[3] {
                    continue;
                }
                let x = rx.dot(r);
                if x >= union[0] && x <= union[1] {
                    turned.push((Vector::new(x, y, z), near[k] < self.nt));
                }
            }
            for (((m, b), back), travel) in self.models.iter().zip(self.bounds).zip(backs).zip(travels) {
                let (back, travel) = (*back, *travel);
                out.tried += 1;
                // In the start frame: the sample at x = back. Only points in the parts' swept
                // bounding box can be touched or enclosed.
                // The sweep, point by point: the first contact ahead, or a collision at the
                // start (most hypotheses end there, so stop at the first such point).
                local.clear();
                let mut advance = f64::INFINITY;
                let mut collides = false;
                // An obstacle (the ground, a neighbour) stops the gripper `clearance` short.
                let stop = |lo: f64, on_target: bool| if on_target { lo } else { lo - p.clearance };
                'points: for (r, on_target) in &turned {
                    let q = Point::new(r.x + back, r.y, r.z);
                    if !(q.y >= b[2]
                        && q.y <= b[3]
                        && q.z >= b[4]
                        && q.z <= b[5]
                        && q.x >= b[0]
                        && q.x <= b[1] + travel)
                    {
                        continue;
                    }
                    for part in &m.parts {
                        if let Some((lo, hi)) = part.sweep_interval(&q) {
                            if lo <= 0.0 && hi >= 0.0 {
                                collides = true;
                                break 'points;
                            }
                            if lo > 0.0 {
                                advance = advance.min(stop(lo, *on_target));
                            }
                        }
                    }
                    local.push((q, *on_target));
                }
                if collides {
                    out.start_collides += 1;
                    continue;
                }
                let d = advance.min(travel).max(0.0);
                let (mut inside, mut foreign) = (0, false);
                for (q, on_target) in &local {
                    if m.closing.contains(&(q - Vector::x() * d)) {
                        if *on_target {
                            inside += 1;
                        } else {
                            foreign = true;
                            break;
                        }
                    }
                }
                let start =
                    Pose::from_parts(Translation3::from(frame.origin.coords - rotation * Vector::x() * back), rotation);
                let pose = start * Pose::translation(d, 0.0, 0.0);
                if foreign {
                    out.foreign_points += 1;
                } else if inside < p.min_points {
                    out.too_few_points += 1;
                } else if self.forbidden.is_some_and(|f| f.crossed_by(m, &pose)) {
                    out.beyond_plane += 1;
                } else {
                    out.kept.push(Hypothesis {
                        sample: s,
                        pose,
                        aperture: m.aperture,
                        angle: m.angle,
                        enclosed: inside,
                    });
                }
            }
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::super::gripper::GripperBox;
    use super::*;
    use cairn_drivers::machine::MachineDescription;

    /// A box target of size `s` standing on a ground patch, surface points every `step`,
    /// normals outward; and the ground's points.
    pub(crate) fn box_on_ground(s: [f64; 3], step: f64) -> (PointCloud, Vec<Point>) {
        let (mut pts, mut nrm, mut ground) = (Vec::new(), Vec::new(), Vec::new());
        let n = |l: f64| (l / step + 1e-9).floor() as usize;
        let grid =
            |u: f64, v: f64| (0..=n(u)).flat_map(move |i| (0..=n(v)).map(move |k| (i as f64 * step, k as f64 * step)));
        let [a, b, c] = s;
        for (u, v) in grid(a, b) {
            pts.push(Point::new(u - a / 2.0, v - b / 2.0, c));
            nrm.push(Vector::z());
        }
        for (u, w) in grid(a, c) {
            for (y, ny) in [(-b / 2.0, -1.0), (b / 2.0, 1.0)] {
                pts.push(Point::new(u - a / 2.0, y, w));
                nrm.push(Vector::new(0.0, ny, 0.0));
            }
        }
        for (v, w) in grid(b, c) {
            for (x, nx) in [(-a / 2.0, -1.0), (a / 2.0, 1.0)] {
                pts.push(Point::new(x, v - b / 2.0, w));
                nrm.push(Vector::new(nx, 0.0, 0.0));
            }
        }
        for (u, v) in grid(6.0, 6.0) {
            let p = Point::new(u - 3.0, v - 3.0, 0.0);
            if p.x.abs() > a / 2.0 + 0.01 || p.y.abs() > b / 2.0 + 0.01 {
                ground.push(p);
            }
        }
        (PointCloud::new(pts, Some(nrm), None).unwrap(), ground)
    }

    #[test]
    fn grasps_on_a_box_enclose_it_collide_with_nothing_and_approach_into_it() {
        let g = MachineDescription::heap().unwrap().gripper;
        let (target, ground) = box_on_ground([0.8, 0.6, 0.7], 0.04);
        let p = DetectParams { samples: 120, ..DetectParams::default() };
        let d = detect(&target, &ground, None, &g, &p).unwrap();
        eprintln!(
            "{} frames, {} tried: {} kept, {} start collides, {} foreign, {} too few",
            d.frames,
            d.tried,
            d.kept.len(),
            d.start_collides,
            d.foreign_points,
            d.too_few_points
        );
        assert_eq!(d.tried, d.frames * orientations(&p).len() * p.openings);
        assert!(d.kept.len() > 20, "{}", d.kept.len());
        for h in &d.kept {
            let m = GripperModel::with_jaws(&g, h.aperture, p.jaws).unwrap();
            // Nothing inside a part: the sweep stopped at contact (touching, so back by 1 µm).
            let touching = h.pose * Pose::translation(-1e-6, 0.0, 0.0);
            let all: Vec<Point> = target.points.iter().chain(&ground).copied().collect();
            let local: Vec<Point> = all.iter().map(|q| touching.inverse_transform_point(q)).collect();
            for part in &m.parts {
                // (A jaw may slide flush along a face: shrink it by a micrometre.)
                let inner = GripperBox { half: part.half - Vector::repeat(1e-6), ..*part };
                assert!(local.iter().all(|q| !inner.contains(q)));
            }
            // The closing region holds the target only.
            let enclosed: Vec<usize> = (0..local.len()).filter(|&i| m.closing.contains(&local[i])).collect();
            assert!(enclosed.len() >= 10 && enclosed.iter().all(|&i| i < target.len()), "{} enclosed", enclosed.len());
        }
        // Approaches go into the surface (at edges the frame's averaged normal and the turns
        // let a few graze it).
        let normals = target.normals.as_ref().unwrap();
        let into = d.kept.iter().filter(|h| h.approach().dot(&normals[h.sample]) < 0.0).count();
        assert!(into as f64 > 0.9 * d.kept.len() as f64, "{into} of {}", d.kept.len());
        // Grasps from above exist (the box stands on the ground: from the side the jaws would
        // have to go into it).
        assert!(d.kept.iter().any(|h| h.approach().z < -0.9));
        // A constraint plane at the box's half height: no part may go below it.
        let f = Forbidden { point: Point::new(0.0, 0.0, 0.35), normal: -Vector::z(), margin: 0.0 };
        let d2 = detect(&target, &ground, Some(&f), &g, &p).unwrap();
        assert!(d2.beyond_plane > 0 && d2.kept.len() < d.kept.len());
        for h in &d2.kept {
            let m = GripperModel::with_jaws(&g, h.aperture, p.jaws).unwrap();
            assert!(!f.crossed_by(&m, &h.pose));
        }
    }

    #[test]
    fn bad_clouds_and_targets_are_errors() {
        let g = MachineDescription::heap().unwrap().gripper;
        let (target, ground) = box_on_ground([0.8, 0.6, 0.7], 0.1);
        let none = PointCloud { points: vec![], normals: Some(vec![]), labels: None };
        assert!(matches!(detect(&none, &ground, None, &g, &DetectParams::default()), Err(DetectError::NoTarget)));
        let bare = PointCloud { normals: None, ..target.clone() };
        assert!(matches!(detect(&bare, &ground, None, &g, &DetectParams::default()), Err(DetectError::Cloud(_))));
        let p = DetectParams { frame_radius: -1.0, ..DetectParams::default() };
        assert!(matches!(detect(&target, &ground, None, &g, &p), Err(DetectError::Params(_))));
        let nan = [Point::new(f64::NAN, 0.0, 0.0)];
        assert!(matches!(detect(&target, &nan, None, &g, &DetectParams::default()), Err(DetectError::Cloud(_))));
    }
}
