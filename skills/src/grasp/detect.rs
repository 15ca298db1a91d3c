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
//!
//! The sweep is exact per point, but not over every point: the cloud is bucketed in 10 cm
//! cells; at each orientation a cell is turned as a whole, and its points only when a sweep
//! can reach them. A collision at the start (85 % of hypotheses on a boulder in a wall
//! course) is looked for first, over the cells the parts cover, in any order; only the rest
//! order their cells by x and sweep nearest the palm first, each part passing over cells
//! beyond the contact found so far, and the sweep ends where nothing further ahead can touch
//! sooner. Exact throughout: the same hypotheses as sweeping every point (a property test).

use super::frames::{LocalFrame, local_frame, sample_indices};
use super::gripper::{GripperBox, GripperError, GripperModel, Jaws};
use crate::parallel::par_chunks;
use crate::perception::index::PointIndex;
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
    /// Dropped: the gripper reaches beyond the constraint plane. Tested first where it is
    /// decided before the sweep (beyond the plane wherever the gripper would stop), else last.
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
    pub(crate) fn crossed_by(&self, m: &GripperModel, pose: &Pose) -> bool {
        m.parts.iter().flat_map(|b| b.corners()).any(|c| (pose * c - self.point).dot(&self.normal) > self.margin + 1e-9)
    }

    /// Whether the gripper whose parts' corners (grasp frame) are `corners`, starting at
    /// `start` and moving up to `travel` along its approach, is beyond the plane wherever it
    /// stops: how far its farthest corner reaches past the plane changes linearly with the
    /// advance, so it is beyond at every stop when it is at both ends. Decided before the
    /// sweep, this spares the sweep of hypotheses [`Forbidden::crossed_by`] would drop after it
    /// (on a flat placement most of them: the jaws reach below the stone's foot). With a
    /// micrometre's slack, so that it never drops one the exact test keeps.
    fn crossed_throughout(&self, corners: &[Point], start: &Pose, travel: f64) -> bool {
        let n = start.rotation.inverse() * self.normal;
        let reach = corners.iter().map(|c| c.coords.dot(&n)).fold(f64::NEG_INFINITY, f64::max);
        let at_start = (start.translation.vector - self.point.coords).dot(&self.normal) + reach;
        at_start.min(at_start + travel * n.x) > self.margin + 1e-6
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
    // Everything the gripper can touch, target points first, bucketed in cells.
    let nt = target.len();
    let all: Vec<Point> = target.points.iter().chain(obstacles).copied().collect();
    let cells = Cells::new(&all, nt, CELL).ok_or(DetectError::NoTarget)?;
    let models: Vec<GripperModel> =
        openings(g, p.openings).into_iter().map(|a| GripperModel::with_jaws(g, a, p.jaws)).collect::<Result<_, _>>()?;
    let turns = orientations(p);
    let candidates: Vec<usize> = (0..nt).collect();
    let samples = sample_indices(&candidates, p.samples, p.seed);
    let major = major_axis(&target.points);
    let ctx = Context {
        target,
        cells: &cells,
        frames_index: &frames_index,
        models: &models,
        turns: &turns,
        forbidden,
        p,
        sweep: Sweep::new(&models, p.stand_off),
        corners: models.iter().map(|m| m.parts.iter().flat_map(|b| b.corners()).collect()).collect(),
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

/// Bounds that hold nothing: [x0, x1, y0, y1, z0, z1] = [∞, −∞, …].
const EMPTY: [f64; 6] =
    [f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY];

/// The bounds holding both `a` and `b`.
fn merged(a: &[f64; 6], b: &[f64; 6]) -> [f64; 6] {
    [a[0].min(b[0]), a[1].max(b[1]), a[2].min(b[2]), a[3].max(b[3]), a[4].min(b[4]), a[5].max(b[5])]
}

/// Bounds `b` moved along x: its back by `back`, its front by `front`.
fn stretched(b: &[f64; 6], back: f64, front: f64) -> [f64; 6] {
    [b[0] + back, b[1] + front, b[2], b[3], b[4], b[5]]
}

/// Bounds `b` grown by `pad` on every side.
fn padded(b: &[f64; 6], pad: f64) -> [f64; 6] {
    [b[0] - pad, b[1] + pad, b[2] - pad, b[3] + pad, b[4] - pad, b[5] + pad]
}

/// The bounding box of `points`: [x0, x1, y0, y1, z0, z1].
fn box_bounds(points: &[Point]) -> [f64; 6] {
    let mut b = EMPTY;
    for q in points {
        for k in 0..3 {
            b[2 * k] = b[2 * k].min(q[k]);
            b[2 * k + 1] = b[2 * k + 1].max(q[k]);
        }
    }
    b
}

/// A cell that reaches into the sweep's union at one orientation: its centre relative to the
/// sample (grasp frame), and its points' range in the orientation's list once turned.
struct Active {
    cell: usize,
    centre: Vector,
    points: Option<std::ops::Range<usize>>,
}

/// The cells near a sample at one orientation, their points turned on first use.
struct Oriented<'a> {
    cells: &'a Cells,
    origin: Point,
    /// World → grasp frame.
    inv: Matrix3<f64>,
    /// The cells reaching into the sweep's union.
    active: Vec<Active>,
    /// Those that can reach a part at the start of some opening's sweep (indices in `active`).
    at_start: Vec<u32>,
    /// Every active cell's index, with a bound its x and every later cell's x are at least,
    /// in order of x (to within [`SLICE`]) once [`Oriented::order_by_x`] ran.
    by_x: Vec<(f64, u32)>,
    /// How many active cells fall in each slice along x (the order's scratch).
    slices: Vec<u32>,
    turned: Vec<(Vector, bool)>,
}

/// The width of the slices along x the sweep takes cells in, m: cells in one slice come in any
/// order, and the sweep stops at a slice's lower bound, so it looks at up to a slice more
/// than an exact sort would have it, for a counting sort in place of a comparison sort (the
/// sort was an eighth of detection).
const SLICE: f64 = 0.02;

impl Oriented<'_> {
    /// Orders the active cells by x (nearest the palm first), slice by slice: what the sweep
    /// needs to stop early.
    fn order_by_x(&mut self) {
        self.by_x.clear();
        let lo = self.active.iter().map(|a| a.centre.x).fold(f64::INFINITY, f64::min);
        let hi = self.active.iter().map(|a| a.centre.x).fold(f64::NEG_INFINITY, f64::max);
        if !(hi >= lo) {
            return;
        }
        let slice = |x: f64| ((x - lo) / SLICE) as usize;
        self.slices.clear();
        self.slices.resize(slice(hi) + 2, 0);
        for a in &self.active {
            self.slices[slice(a.centre.x) + 1] += 1;
        }
        for k in 1..self.slices.len() {
            self.slices[k] += self.slices[k - 1];
        }
        self.by_x.resize(self.active.len(), (0.0, 0));
        for (i, a) in self.active.iter().enumerate() {
            let k = slice(a.centre.x);
            // The slice's lower bound, a hair under (rounding must not put it above its cells).
            self.by_x[self.slices[k] as usize] = (lo + k as f64 * SLICE - 1e-9, i as u32);
            self.slices[k] += 1;
        }
    }

    /// The points of active cell `i` relative to the sample (grasp frame), and whether each
    /// is the target's.
    fn points(&mut self, i: usize) -> &[(Vector, bool)] {
        let range = match &self.active[i].points {
            Some(r) => r.clone(),
            None => {
                let first = self.turned.len();
                let (points, on_target) = self.cells.points_of(self.active[i].cell);
                let (inv, origin) = (self.inv, self.origin);
                self.turned.extend(points.iter().zip(on_target).map(|(p, t)| (inv * (p - origin), *t)));
                let r = first..self.turned.len();
                self.active[i].points = Some(r.clone());
                r
            }
        };
        &self.turned[range]
    }
}

/// How far gripper `m` (its parts' bounds `boxes`), starting with the sample at `x = back`,
/// moves along its approach before it touches a target point or comes within `clearance` of
/// another (at most `travel`: `∞` when nothing is ahead); `None` when a point is inside a part
/// at the start.
/// `o` holds the cells (radius `rc`), ordered by x. Exactly the per-point sweep: cells only
/// skip points that cannot matter.
fn sweep(
    m: &GripperModel,
    boxes: &[[f64; 6]; 3],
    back: f64,
    travel: f64,
    rc: f64,
    clearance: f64,
    o: &mut Oriented<'_>,
) -> Option<f64> {
    let aligned = m.parts.iter().all(GripperBox::axis_aligned);
    let b = &boxes.iter().fold(EMPTY, |u, p| merged(&u, p));
    // The farthest front face of any part at the start.
    let front = b[1];
    let mut advance = f64::INFINITY;
    for k in 0..o.by_x.len() {
        let (at_least, i) = o.by_x[k];
        let i = i as usize;
        // Wholly ahead of every part, and no nearer than the contact found so far (or the
        // travel), or beyond the travel: a cell at x changes nothing. When that holds at the
        // bound on this and every later cell's x, nothing further does.
        let changes_nothing = |x: f64, advance: f64| {
            let ahead = x - rc - front;
            (ahead > 0.0 && ahead - clearance >= advance.min(travel)) || x > b[1] + travel + rc
        };
        if changes_nothing(at_least + back, advance) {
            break;
        }
        let centre = o.active[i].centre;
        let c = Point::new(centre.x + back, centre.y, centre.z);
        // Nothing of the cell within the swept bounds.
        if c.y < b[2] - rc || c.y > b[3] + rc || c.z < b[4] - rc || c.z > b[5] + rc || c.x < b[0] - rc {
            continue;
        }
        if changes_nothing(c.x, advance) {
            continue;
        }
        // The parts whose swept cross-section the cell reaches (all, for turned boxes); a cell
        // wholly inside an axis-aligned part at the start collides.
        let mut near = [true; 3];
        if aligned {
            for (k, part) in m.parts.iter().enumerate() {
                let (o, h) = (part.pose.translation.vector, part.half);
                let (dy, dz) = ((c.y - o.y).abs(), (c.z - o.z).abs());
                near[k] = dy <= h.y + rc && dz <= h.z + rc;
                if (c.x - o.x).abs() <= h.x - rc && dy <= h.y - rc && dz <= h.z - rc {
                    return None;
                }
            }
        }
        // A part the cell is wholly ahead of, farther than the contact found so far, cannot
        // change it (the palm trails the jaw tips by most of a metre: the stone between the
        // jaws lies in its path, but beyond where the tips stop).
        for (n, pb) in near.iter_mut().zip(boxes) {
            let ahead = c.x - rc - pb[1];
            if ahead > 0.0 && ahead - clearance >= advance.min(travel) {
                *n = false;
            }
        }
        if !near.iter().any(|n| *n) {
            continue;
        }
        for (r, on_target) in o.points(i) {
            let q = Point::new(r.x + back, r.y, r.z);
            if !(q.y >= b[2] && q.y <= b[3] && q.z >= b[4] && q.z <= b[5] && q.x >= b[0] && q.x <= b[1] + travel) {
                continue;
            }
            // (Over borrowed slices: zipping the array by value copied it per point, a tenth
            // of detection.)
            for (part, &n) in m.parts.iter().zip(&near) {
                if !n {
                    continue;
                }
                if let Some((lo, hi)) = part.sweep_interval(&q) {
                    if lo <= 0.0 && hi >= 0.0 {
                        return None;
                    }
                    if lo > 0.0 {
                        // An obstacle (the ground, a neighbour) stops the gripper short.
                        advance = advance.min(if *on_target { lo } else { lo - clearance });
                    }
                }
            }
        }
    }
    Some(advance)
}

/// Whether a point lies inside a part of gripper `m` (the parts' bounds `boxes`) with the
/// sample at `x = back`: exactly when [`sweep`] gives `None`, found without ordering the cells
/// (most hypotheses end here, so the sort the sweep needs is only paid for the rest).
fn collides_at_start(m: &GripperModel, boxes: &[[f64; 6]; 3], back: f64, rc: f64, o: &mut Oriented<'_>) -> bool {
    for k in 0..o.at_start.len() {
        let i = o.at_start[k] as usize;
        let c = o.active[i].centre + Vector::x() * back;
        let near = boxes.map(|b| (0..3).all(|a| c[a] >= b[2 * a] - rc && c[a] <= b[2 * a + 1] + rc));
        if !near.iter().any(|n| *n) {
            continue;
        }
        for (r, _) in o.points(i) {
            let q = Point::new(r.x + back, r.y, r.z);
            for (part, &n) in m.parts.iter().zip(&near) {
                if n && part.sweep_interval(&q).is_some_and(|(lo, hi)| lo <= 0.0 && hi >= 0.0) {
                    return true;
                }
            }
        }
    }
    false
}

/// The target points in the closing region of `m` with the sample at `x = at` (grasp frame),
/// and whether a point of something else is in it (counting stops there).
fn enclosed(m: &GripperModel, at: f64, rc: f64, o: &mut Oriented<'_>) -> (usize, bool) {
    let corners = m.closing.corners();
    let (lo, hi) =
        corners.iter().fold((Vector::repeat(f64::INFINITY), Vector::repeat(f64::NEG_INFINITY)), |(l, h), q| {
            (l.inf(&q.coords), h.sup(&q.coords))
        });
    // A box-shaped region (parallel jaws) holds every point of a cell wholly inside it: such
    // cells count whole, unturned (the middle of a stone between the jaws is most of them).
    let boxed = m.closing.is_box();
    let mut inside = 0;
    for i in 0..o.active.len() {
        let c = o.active[i].centre + Vector::x() * at;
        if (0..3).any(|k| c[k] < lo[k] - rc || c[k] > hi[k] + rc) {
            continue;
        }
        if boxed && (0..3).all(|k| c[k] - rc > lo[k] && c[k] + rc < hi[k] - 1e-9) {
            let (all, targets) = o.cells.counts(o.active[i].cell);
            if targets < all {
                return (inside, true);
            }
            inside += all;
            continue;
        }
        for (r, on_target) in o.points(i) {
            if m.closing.contains(&Point::new(r.x + at, r.y, r.z)) {
                if !*on_target {
                    return (inside, true);
                }
                inside += 1;
            }
        }
    }
    (inside, false)
}

/// Edge of the cells detection buckets the cloud in, m: about 25 points of a 2 cm surface.
const CELL: f64 = 0.1;

/// The planning cloud bucketed in cubic cells, each cell's points contiguous.
struct Cells {
    centres: Vec<Point>,
    /// Each cell's points: `start..end` in `points`.
    ranges: Vec<(usize, usize)>,
    points: Vec<Point>,
    on_target: Vec<bool>,
    /// Each cell's count of target points.
    targets: Vec<usize>,
    /// Every point of a cell lies within this of its centre.
    radius: f64,
}

impl Cells {
    /// `all` bucketed by cells of edge `edge`; its first `nt` points are the target's.
    fn new(all: &[Point], nt: usize, edge: f64) -> Option<Self> {
        let (order, cells) = super::cells::bucket(all, edge);
        if cells.is_empty() {
            return None;
        }
        let on_target: Vec<bool> = order.iter().map(|&i| (i as usize) < nt).collect();
        let ranges: Vec<(usize, usize)> = cells.iter().map(|&(_, (a, b))| (a as usize, b as usize)).collect();
        Some(Cells {
            centres: cells.iter().map(|c| c.0).collect(),
            targets: ranges.iter().map(|&(a, b)| on_target[a..b].iter().filter(|t| **t).count()).collect(),
            ranges,
            points: order.iter().map(|&i| all[i as usize]).collect(),
            on_target,
            radius: edge * 3f64.sqrt() / 2.0 + 1e-9,
        })
    }

    /// How many points cell `c` holds, and how many of them are the target's.
    fn counts(&self, c: usize) -> (usize, usize) {
        let (a, b) = self.ranges[c];
        (b - a, self.targets[c])
    }

    /// The points of cell `c` and whether each is the target's.
    fn points_of(&self, c: usize) -> (&[Point], &[bool]) {
        let (a, b) = self.ranges[c];
        (&self.points[a..b], &self.on_target[a..b])
    }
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
    /// Each model's parts' bounds in the grasp frame.
    parts: Vec<[[f64; 6]; 3]>,
    /// What any opening's parts cover at the start, relative to the sample (grasp frame).
    start: [f64; 6],
}

impl Sweep {
    fn new(models: &[GripperModel], stand_off: f64) -> Self {
        let backs: Vec<f64> = models.iter().map(|m| m.closing.x.1 + stand_off).collect();
        let travels: Vec<f64> = models.iter().zip(&backs).map(|(m, b)| b - m.closing.x.0).collect();
        let parts: Vec<[[f64; 6]; 3]> =
            models.iter().map(|m| m.parts.map(|part| box_bounds(&part.corners()))).collect();
        let (mut union, mut start) = (EMPTY, EMPTY);
        for ((p, back), travel) in parts.iter().zip(&backs).zip(&travels) {
            for b in p {
                union = merged(&union, &stretched(b, -back, travel - back));
                start = merged(&start, &stretched(b, -back, -back));
            }
        }
        let far = |lo: f64, hi: f64| lo.abs().max(hi.abs());
        let radius = Vector::new(far(union[0], union[1]), far(union[2], union[3]), far(union[4], union[5])).norm();
        Sweep { backs, travels, union, radius, parts, start }
    }
}

/// The cells near a sample, their centres relative to it in columns: turning them all at each
/// orientation is a straight loop over arrays, the one step of detection that sees every cell.
struct Near {
    cell: Vec<usize>,
    /// The centres exactly, …
    centre: Vec<Vector>,
    /// … and in single precision, in columns, for the filter (twice the lanes).
    x: Vec<f32>,
    y: Vec<f32>,
    z: Vec<f32>,
}

/// How much wider the single-precision filter of [`Near::within`] takes its bounds, m: far
/// more than its rounding (a few metres in `f32` are good to a micrometre), so that it keeps
/// every cell the exact test keeps.
const F32_SLACK: f64 = 1e-4;

impl Near {
    fn new(cells: &Cells, near: Vec<usize>, origin: &Point) -> Self {
        let centre: Vec<Vector> = near.iter().map(|&c| cells.centres[c] - origin).collect();
        Near {
            x: centre.iter().map(|v| v.x as f32).collect(),
            y: centre.iter().map(|v| v.y as f32).collect(),
            z: centre.iter().map(|v| v.z as f32).collect(),
            centre,
            cell: near,
        }
    }

    /// Into `out`, the indices of the cells whose centre, turned by `inv`, lies within `b`
    /// (and a few within [`F32_SLACK`] of it). (Only indices: writing the turned centre of
    /// every cell, kept or not, cost more than turning the kept ones again.)
    fn within(&self, inv: &Matrix3<f64>, b: &[f64; 6], out: &mut Vec<u32>) {
        out.clear();
        out.resize(self.cell.len(), 0);
        let mut n = 0;
        let b: [f32; 6] = std::array::from_fn(|k| (b[k] + if k % 2 == 0 { -F32_SLACK } else { F32_SLACK }) as f32);
        let r = |k: usize| (inv[(k, 0)] as f32, inv[(k, 1)] as f32, inv[(k, 2)] as f32);
        let ((a0, a1, a2), (b0, b1, b2), (c0, c1, c2)) = (r(0), r(1), r(2));
        for (i, ((x, y), z)) in self.x.iter().zip(&self.y).zip(&self.z).enumerate() {
            let (qx, qy, qz) = (a0 * x + a1 * y + a2 * z, b0 * x + b1 * y + b2 * z, c0 * x + c1 * y + c2 * z);
            // Without branches: whether a cell is in is a coin toss.
            let keep = (qx >= b[0]) & (qx <= b[1]) & (qy >= b[2]) & (qy <= b[3]) & (qz >= b[4]) & (qz <= b[5]);
            out[n] = i as u32;
            n += keep as usize;
        }
        out.truncate(n);
    }
}

/// What every sample's search reads.
struct Context<'a> {
    target: &'a PointCloud,
    /// Target points and obstacles.
    cells: &'a Cells,
    frames_index: &'a PointIndex,
    models: &'a [GripperModel],
    turns: &'a [Rotation3<f64>],
    forbidden: Option<&'a Forbidden>,
    p: &'a DetectParams,
    sweep: Sweep,
    /// Each model's parts' corners (grasp frame).
    corners: Vec<Vec<Point>>,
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
        let cells = self.cells;
        let rc = cells.radius;
        // The cells that can hold a point of the union at any orientation, relative to the sample.
        let reach = self.sweep.radius + rc;
        // A scan over the centres, not a kd-tree query: the ball holds most of the planning
        // cloud's cells, and testing each costs no more than the tree's walk to them.
        let o = frame.origin;
        let r2 = reach * reach;
        let within: Vec<usize> =
            cells.centres.iter().enumerate().filter(|(_, c)| (*c - o).norm_squared() <= r2).map(|(i, _)| i).collect();
        let near = Near::new(cells, within, &frame.origin);
        let mut inside: Vec<u32> = Vec::with_capacity(near.cell.len());
        // The union and the parts at the start, grown by a cell's radius: what a cell's centre
        // must lie in for the cell to matter.
        let (u, st) = (padded(union, rc), padded(&self.sweep.start, rc));
        let (backs, travels) = (&self.sweep.backs, &self.sweep.travels);
        let mut o = Oriented {
            cells,
            origin: frame.origin,
            inv: Matrix3::identity(),
            active: Vec::new(),
            at_start: Vec::new(),
            by_x: Vec::new(),
            slices: Vec::new(),
            turned: Vec::new(),
        };
        let parts = &self.sweep.parts;
        let mut beyond = vec![false; self.models.len()];
        for turn in self.turns {
            let rotation = grasp_rotation(&frame, turn);
            let start_at = |back: f64| {
                Pose::from_parts(Translation3::from(frame.origin.coords - rotation * Vector::x() * back), rotation)
            };
            // Beyond the plane wherever they stop: decided before the cells are turned, and
            // where every opening is (most orientations on a flat placement), they are not.
            for ((b, back), (corners, travel)) in beyond.iter_mut().zip(backs).zip(self.corners.iter().zip(travels)) {
                *b = self.forbidden.is_some_and(|f| f.crossed_throughout(corners, &start_at(*back), *travel));
            }
            out.tried += beyond.len();
            if beyond.iter().all(|b| *b) {
                out.beyond_plane += beyond.len();
                continue;
            }
            o.inv = rotation.inverse().to_rotation_matrix().into_inner();
            // Each cell turned once per orientation; the points of those reaching into the
            // union only when a sweep needs them: the same points as turning every point, a
            // fraction of the work.
            o.turned.clear();
            o.active.clear();
            o.at_start.clear();
            near.within(&o.inv, &u, &mut inside);
            for &k in &inside {
                let k = k as usize;
                let q = o.inv * near.centre[k];
                if q.x >= st[0] && q.x <= st[1] && q.y >= st[2] && q.y <= st[3] && q.z >= st[4] && q.z <= st[5] {
                    o.at_start.push(o.active.len() as u32);
                }
                o.active.push(Active { cell: near.cell[k], centre: q, points: None });
            }
            let mut sorted = false;
            for ((((m, boxes), back), travel), beyond) in
                self.models.iter().zip(parts).zip(backs).zip(travels).zip(&beyond)
            {
                let (back, travel) = (*back, *travel);
                if *beyond {
                    out.beyond_plane += 1;
                    continue;
                }
                let start = start_at(back);
                // In the start frame the sample is at x = back. A collision at the start
                // (most hypotheses end there), or the first contact ahead.
                if collides_at_start(m, boxes, back, rc, &mut o) {
                    out.start_collides += 1;
                    continue;
                }
                if !sorted {
                    o.order_by_x();
                    sorted = true;
                }
                let Some(advance) = sweep(m, boxes, back, travel, rc, p.clearance, &mut o) else {
                    out.start_collides += 1;
                    continue;
                };
                let d = advance.min(travel).max(0.0);
                let (inside, foreign) = enclosed(m, back - d, rc, &mut o);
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

    /// Every cell active (and a candidate at the start) at the orientation `inv`.
    fn every_cell(cells: &Cells, origin: Point, inv: Matrix3<f64>) -> Oriented<'_> {
        let mut o = Oriented {
            cells,
            origin,
            inv,
            active: Vec::new(),
            at_start: (0..cells.centres.len() as u32).collect(),
            by_x: Vec::new(),
            slices: Vec::new(),
            turned: Vec::new(),
        };
        for c in 0..cells.centres.len() {
            o.active.push(Active { cell: c, centre: inv * (cells.centres[c] - origin), points: None });
        }
        o
    }

    #[test]
    fn beyond_the_plane_throughout_means_beyond_it_wherever_the_sweep_stops() {
        use rand::{Rng, SeedableRng};
        let g = MachineDescription::heap().unwrap().gripper;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let (mut early, mut late) = (0, 0);
        for case in 0..3000 {
            let m = GripperModel::new(&g, [1.8, 1.2, 0.6][case % 3]).unwrap();
            let corners: Vec<Point> = m.parts.iter().flat_map(|b| b.corners()).collect();
            let normal = Vector::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), -1.0).normalize();
            let f = Forbidden { point: Point::new(0.0, 0.0, -0.5), normal, margin: 0.03 };
            let start = Pose::from_parts(
                Translation3::new(
                    rng.random_range(-2.0..2.0),
                    rng.random_range(-2.0..2.0),
                    rng.random_range(-2.0..2.0),
                ),
                Rotation::from_euler_angles(
                    rng.random_range(-3.0..3.0),
                    rng.random_range(-3.0..3.0),
                    rng.random_range(-3.0..3.0),
                ),
            );
            let travel = rng.random_range(0.0..2.0);
            let stops = [0.0, travel, rng.random_range(0.0..=travel)];
            let crossed = stops.map(|d| f.crossed_by(&m, &(start * Pose::translation(d, 0.0, 0.0))));
            if f.crossed_throughout(&corners, &start, travel) {
                early += 1;
                assert!(crossed.iter().all(|c| *c), "case {case}: {crossed:?}");
            } else if crossed[0] && crossed[1] {
                late += 1;
            }
        }
        // Decided early nearly whenever both ends are beyond (all but the micrometre's slack).
        assert!(early > 500 && late < early / 100, "{early} early, {late} late");
    }

    #[test]
    fn cells_wholly_between_the_jaws_count_as_their_points_do() {
        use rand::{Rng, SeedableRng};
        let g = MachineDescription::heap().unwrap().gripper;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut dense = 0;
        for case in 0..120 {
            // A solid block of target points 2.5 cm apart, sometimes with foreign points in it.
            let side: f64 = rng.random_range(0.2..1.0);
            let k = (side / 0.025) as i32;
            let mut all: Vec<Point> = Vec::new();
            for i in 0..k {
                for j in 0..k {
                    for l in 0..k {
                        let c = |n: i32| n as f64 * 0.025 - side / 2.0;
                        all.push(Point::new(c(i), c(j), c(l)));
                    }
                }
            }
            let nt = all.len();
            if case % 3 == 0 {
                let at = Point::new(rng.random_range(-0.3..0.3), rng.random_range(-0.3..0.3), 0.0);
                all.extend((0..5).map(|i| at + Vector::new(0.01 * i as f64, 0.0, 0.0)));
            }
            let cells = Cells::new(&all, nt, CELL).unwrap();
            let m = GripperModel::new(&g, [1.8, 1.2, 0.6][case % 3]).unwrap();
            let origin = Point::new(rng.random_range(-0.2..0.2), rng.random_range(-0.2..0.2), 0.0);
            let r = Rotation::from_euler_angles(
                rng.random_range(-0.5..0.5),
                rng.random_range(-0.5..0.5),
                rng.random_range(-3.0..3.0),
            );
            let inv = r.inverse().to_rotation_matrix().into_inner();
            let mut o = every_cell(&cells, origin, inv);
            let at = rng.random_range(m.closing.x.0..m.closing.x.1);
            let (inside, foreign) = enclosed(&m, at, cells.radius, &mut o);
            let local = |i: usize| Point::from(inv * (all[i] - origin) + Vector::x() * at);
            let all_in: Vec<usize> = (0..all.len()).filter(|&i| m.closing.contains(&local(i))).collect();
            assert_eq!(foreign, all_in.iter().any(|&i| i >= nt), "case {case}");
            if !foreign {
                assert_eq!(inside, all_in.len(), "case {case}");
                dense += usize::from(inside > 1000);
            }
        }
        assert!(dense > 10, "only {dense} cases held a dense block");
    }

    #[test]
    fn the_cell_sweep_finds_what_sweeping_every_point_finds() {
        use rand::{Rng, SeedableRng};
        let g = MachineDescription::heap().unwrap().gripper;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let (mut collided, mut swept) = (0, 0);
        for case in 0..600 {
            // A random cloud, some of it "target", and a random orientation at a random sample.
            let n = rng.random_range(10..400);
            let all: Vec<Point> = (0..n)
                .map(|_| {
                    Point::new(rng.random_range(-2.0..2.0), rng.random_range(-2.0..2.0), rng.random_range(-1.0..1.0))
                })
                .collect();
            let nt = n / 2;
            let cells = Cells::new(&all, nt, CELL).unwrap();
            let m = GripperModel::new(&g, [1.8, 1.2, 0.6][case % 3]).unwrap();
            let sweep_of = Sweep::new(std::slice::from_ref(&m), 0.05);
            let (back, travel) = (sweep_of.backs[0], sweep_of.travels[0]);
            let origin = Point::new(rng.random_range(-0.5..0.5), rng.random_range(-0.5..0.5), 0.0);
            let r = Rotation::from_euler_angles(
                rng.random_range(-3.0..3.0),
                rng.random_range(-3.0..3.0),
                rng.random_range(-3.0..3.0),
            );
            let inv = r.inverse().to_rotation_matrix().into_inner();
            let mut o = every_cell(&cells, origin, inv);
            o.order_by_x();
            let collides = collides_at_start(&m, &sweep_of.parts[0], back, cells.radius, &mut o);
            let got = sweep(&m, &sweep_of.parts[0], back, travel, cells.radius, 0.015, &mut o).map(|a| a.min(travel));
            assert_eq!(collides, got.is_none(), "case {case}");
            // Every point, no cells.
            let mut want = Some(f64::INFINITY);
            for (i, p) in all.iter().enumerate() {
                let q = Point::from(inv * (p - origin) + Vector::x() * back);
                for part in &m.parts {
                    if let Some((lo, hi)) = part.sweep_interval(&q) {
                        if lo <= 0.0 && hi >= 0.0 {
                            want = None;
                        } else if lo > 0.0 {
                            want = want.map(|w| w.min(if i < nt { lo } else { lo - 0.015 }));
                        }
                    }
                }
                if want.is_none() {
                    break;
                }
            }
            let want = want.map(|w| w.min(travel));
            assert_eq!(got.is_none(), want.is_none(), "case {case}: {got:?} vs {want:?}");
            if let (Some(a), Some(w)) = (got, want) {
                swept += 1;
                assert!((a - w).abs() < 1e-12, "case {case}: {a} vs {w}");
                let d = a.max(0.0);
                let (inside, foreign) = enclosed(&m, back - d, cells.radius, &mut o);
                let local = |i: usize| Point::from(inv * (all[i] - origin) + Vector::x() * (back - d));
                let all_in: Vec<usize> = (0..n).filter(|&i| m.closing.contains(&local(i))).collect();
                assert_eq!(foreign, all_in.iter().any(|&i| i >= nt), "case {case}");
                if !foreign {
                    assert_eq!(inside, all_in.len(), "case {case}");
                }
            } else {
                collided += 1;
            }
        }
        assert!(collided > 20 && swept > 20, "{collided} collided, {swept} swept");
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
