//! Grasp images, the learned classifier's input (after GPD's, sized for our budget): the
//! target's points in a hypothesis' closing region, in the grasp frame (x approach, y closing,
//! z across the jaws), over `SIDE` × `SIDE` cells spanning the closing region, in four views of
//! five channels each (occupancy, depth 0 to 1, surface normal x, y, z):
//!
//! - along z onto x–y and along x onto y–z: the mean depth and mean normal of the points in a
//!   cell (GPD's projections);
//! - from each jaw, along y onto x–z: the point nearest that jaw's face in the cell, its
//!   distance from the face and its normal — what the jaw meets as it closes, the cells being
//!   the analytic test's ray grid (contact position and normal decide antipodality).
//!
//! Beside the image, scalars: the centre of mass in the grasp frame over the radius of
//! gyration (the analytic test's torques depend on it), the opening over the full aperture,
//! and the analytic test's contacts read off the same points ([`super::touch`]), which 5 cm
//! cells are too coarse to show.

use super::cells::PointCells;
use super::closure::ClosureParams;
use super::detect::Hypothesis;
use super::gripper::GripperModel;
use super::scene::PlanningCloud;
use super::touch::{CloudSurface, FEATURES, features};
use crate::parallel::{par_chunks, par_fill_pair};
use cairn_drivers::cloud::PointCloud;
use cairn_drivers::geometry::{Point, Vector};
use cairn_drivers::machine::GripperDesc;
use cairn_drivers::stone::Stone;
use nalgebra::{Matrix3, Vector3};

/// Cells along each side of a projection.
pub const SIDE: usize = 16;
/// Channels per view: occupancy, depth, normal x, y, z.
pub const PER_VIEW: usize = 5;
/// Views: along z, along x, from the +y jaw, from the −y jaw.
pub const VIEWS: usize = 4;
/// Channels of an image.
pub const CHANNELS: usize = VIEWS * PER_VIEW;
/// Floats per image.
pub const IMAGE_LEN: usize = CHANNELS * SIDE * SIDE;
/// Scalars beside each image: centre of mass (3, over the radius of gyration), opening (1),
/// the contacts on the cloud ([`FEATURES`]).
pub const EXTRAS: usize = 4 + FEATURES;
/// Points a cell must hold to count as fully occupied.
const FULL: f32 = 3.0;

/// Images and scalars of a batch of hypotheses, row-major (`n` × `CHANNELS` × `SIDE` × `SIDE`
/// and `n` × `EXTRAS`), as the network takes them.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Batch {
    /// How many.
    pub n: usize,
    /// The images.
    pub images: Vec<f32>,
    /// The scalars.
    pub extras: Vec<f32>,
}

/// What the images are computed from: the target cloud (with normals) and its cells, the
/// centre of mass and radius of gyration (cloud frame), the gripper and the analytic test's
/// settings.
pub struct ImageSource<'a> {
    /// Target points with outward normals.
    pub target: &'a PointCloud,
    /// The cells of `target.points`.
    pub cells: &'a PointCells,
    /// Centre of mass, cloud frame.
    pub com: Point,
    /// Radius of gyration, m.
    pub rho: f64,
    /// The gripper (its full aperture scales the opening; its jaws close for the contacts).
    pub gripper: GripperDesc,
    /// The analytic test's settings, for the contacts on the cloud.
    pub closure: ClosureParams,
    /// Each point (from `origin`) and its normal (zero without normals), single precision,
    /// in the cells' order: an image reads a cell's points in one run instead of one lookup
    /// each, and turns them with single-precision products (a tenth of a micrometre off
    /// within metres of `origin`; from the world's origin it was micrometres at 12 m).
    packed: Vec<[f32; 6]>,
    /// The first point, which the packed ones are measured from.
    origin: Vector,
}

impl<'a> ImageSource<'a> {
    /// The source of `target`'s images (bucketed in `cells`), for a stone of centre of mass
    /// `com` and radius of gyration `rho`, gripped by `gripper` (the analytic test's default
    /// settings; the field `closure` changes them).
    pub fn new(target: &'a PointCloud, cells: &'a PointCells, com: Point, rho: f64, gripper: &GripperDesc) -> Self {
        let normals = target.normals.as_deref().unwrap_or(&[]);
        let origin = target.points.first().map_or(Vector::zeros(), |p| p.coords);
        let packed = cells
            .order()
            .iter()
            .map(|&i| {
                let (p, n) =
                    (target.points[i as usize], normals.get(i as usize).copied().unwrap_or_else(Vector::zeros));
                let p = p.coords - origin;
                [p.x as f32, p.y as f32, p.z as f32, n.x as f32, n.y as f32, n.z as f32]
            })
            .collect();
        let (gripper, closure) = (gripper.clone(), ClosureParams::default());
        ImageSource { target, cells, com, rho, gripper, closure, packed, origin }
    }

    /// The source for a plan: its planning cloud's target (bucketed in `cells`), the stone's
    /// mass properties, gripper `g`'s aperture.
    pub fn for_plan(cloud: &'a PlanningCloud, cells: &'a PointCells, stone: &Stone, g: &GripperDesc) -> Self {
        Self::new(&cloud.target, cells, cloud.com, stone.mass_properties().radius_of_gyration(), g)
    }

    /// The image of hypothesis `h` with gripper `m` (at `h`'s opening), written over `img`
    /// (`IMAGE_LEN` values) when given, and its scalars over `extras` (`EXTRAS`); `touch` is
    /// memory to reuse. Without `img` only the scalars are computed (a model that takes no
    /// images, [`super::learned::GraspNet`]): the enclosed points are still visited, for the
    /// contacts, but nothing is projected.
    pub fn write(
        &self,
        h: &Hypothesis,
        m: &GripperModel,
        mut img: Option<&mut [f32]>,
        extras: &mut [f32],
        touch: &mut CloudSurface,
    ) {
        if let Some(img) = img.as_deref_mut() {
            img.fill(0.0);
        }
        touch.begin(m, &self.closure);
        let c = &m.closing;
        let half_y = (h.aperture / 2.0).max(1e-6);
        let (x0, x1) = (c.x.0, c.x.1.max(c.x.0 + 1e-6));
        let lo = Point::new(x0, -half_y, -c.half_z);
        let span = Vector::new(x1 - x0, 2.0 * half_y, 2.0 * c.half_z.max(1e-6));
        let inv = h.pose.inverse();
        let turn64 = inv.rotation.to_rotation_matrix().into_inner();
        let (turn, shift): (Matrix3<f32>, Vector3<f32>) =
            (turn64.cast(), (inv * Point::from(self.origin)).coords.cast());
        let (lo32, scale) = (lo.coords.cast::<f32>(), span.map(|s| SIDE as f64 / s).cast::<f32>());
        let cell = |a: f32| (a as usize).min(SIDE - 1);
        // The region's bounds (turned jaws make a wedge within them), which for parallel jaws
        // are the region: between the jaws' inner faces, from the palm to short of the tips.
        let corners = c.corners();
        let (mut blo, mut bhi) = (lo, lo + span);
        for k in corners {
            blo = blo.inf(&k);
            bhi = bhi.sup(&k);
        }
        let boxed = c.is_box();
        let y_between = corners.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), k| (a.min(k.y), b.max(k.y)));
        let (y0, y1) = (y_between.0 as f32, y_between.1 as f32);
        let (x_start, x_end, half_z) = (c.x.0 as f32, (c.x.1 - 1e-9) as f32, c.half_z as f32);
        // Projections: count, depth and (cloud-frame) normal summed per cell, averaged and
        // turned below. Jaw views: the gap to the nearest point per cell, and which point.
        // (Only when projecting: zeroing them for every hypothesis was a scalars-only
        // batch's memory traffic.)
        let mut views = img
            .as_ref()
            .map(|_| ([[[0.0f32; PER_VIEW]; SIDE * SIDE]; 2], [[(f32::INFINITY, u32::MAX); SIDE * SIDE]; 2]));
        self.cells.ranges_near_box(&h.pose, &blo, &bhi, |range| {
            for (i, pn) in (range.start as u32..).zip(&self.packed[range]) {
                let q = turn * Vector3::new(pn[0], pn[1], pn[2]) + shift;
                let inside = if boxed {
                    q.x >= x_start && q.x < x_end && q.z.abs() <= half_z && q.y > y0 && q.y < y1
                } else {
                    c.contains(&Point::from(q.cast::<f64>()))
                };
                if !inside {
                    continue;
                }
                touch.push(Point::from(q.cast::<f64>()), || (turn * Vector3::new(pn[3], pn[4], pn[5])).cast::<f64>());
                let Some((sums, nearest)) = views.as_mut() else { continue };
                let u = (q - lo32).component_mul(&scale);
                // (row axis, column axis, depth axis) of each projection.
                for (k, (r, col, d)) in [(0, 1, 2), (1, 2, 0)].into_iter().enumerate() {
                    let s = &mut sums[k][cell(u[r]) * SIDE + cell(u[col])];
                    s[0] += 1.0;
                    s[1] += u[d] / SIDE as f32;
                    s[2] += pn[3];
                    s[3] += pn[4];
                    s[4] += pn[5];
                }
                let at = cell(u.x) * SIDE + cell(u.z);
                let gy = u.y / SIDE as f32;
                for (k, gap) in [1.0 - gy, gy].into_iter().enumerate() {
                    if gap < nearest[k][at].0 {
                        nearest[k][at] = (gap, i);
                    }
                }
            }
            true
        });
        if let (Some(img), Some((sums, nearest))) = (img, &views) {
            self.write_views(img, sums, nearest, &turn);
        }
        let com = h.pose.inverse() * self.com;
        let rho = self.rho.max(1e-6);
        let verdict = touch.closure(&com, rho, &self.gripper, m, &self.closure);
        extras[..4].copy_from_slice(&[
            (com.x / rho) as f32,
            (com.y / rho) as f32,
            (com.z / rho) as f32,
            (h.aperture / self.gripper.max_aperture.value.max(1e-6)) as f32,
        ]);
        extras[4..].copy_from_slice(&features(&verdict, h.aperture, &self.closure));
    }

    /// The four views into `img` from the per-cell sums of the two projections and the
    /// nearest point per cell of the two jaw views, normals turned into the grasp frame.
    fn write_views(
        &self,
        img: &mut [f32],
        sums: &[[[f32; PER_VIEW]; SIDE * SIDE]; 2],
        nearest: &[[(f32, u32); SIDE * SIDE]; 2],
        turn: &Matrix3<f32>,
    ) {
        let plane = SIDE * SIDE;
        let turned = |n: [f32; 3]| turn * Vector3::from(n);
        for (k, cells) in sums.iter().enumerate() {
            let base = k * PER_VIEW * plane;
            for (at, s) in cells.iter().enumerate() {
                if s[0] > 0.0 {
                    img[base + at] = (s[0] / FULL).min(1.0);
                    img[base + plane + at] = s[1] / s[0];
                    let n = turned([s[2], s[3], s[4]]) / s[0];
                    for j in 0..3 {
                        img[base + (2 + j) * plane + at] = n[j];
                    }
                }
            }
        }
        for (k, cells) in nearest.iter().enumerate() {
            let base = (2 + k) * PER_VIEW * plane;
            for (at, &(gap, i)) in cells.iter().enumerate() {
                if let Some(pn) = self.packed.get(i as usize) {
                    let n = turned([pn[3], pn[4], pn[5]]);
                    img[base + at] = 1.0;
                    img[base + plane + at] = gap;
                    for j in 0..3 {
                        img[base + (2 + j) * plane + at] = n[j];
                    }
                }
            }
        }
    }

    /// The batch of `hypotheses` (images and scalars), each with its gripper model from
    /// `model`, in parallel.
    pub fn batch<'m>(
        &self,
        hypotheses: &[Hypothesis],
        model: impl Fn(&Hypothesis) -> Option<&'m GripperModel> + Sync,
    ) -> Batch {
        let mut b = Batch::default();
        self.fill(&mut b, hypotheses, model, true);
        b
    }

    /// [`ImageSource::batch`] into `b`, in place: a batch kept from plan to plan reuses its
    /// memory (the pages of 60 MB freshly mapped, zeroed and unmapped again were a third of
    /// the images' time). A hypothesis without a model gets an empty image. Without `images`
    /// the batch holds the scalars only (`b.images` empty).
    pub fn fill<'m>(
        &self,
        b: &mut Batch,
        hypotheses: &[Hypothesis],
        model: impl Fn(&Hypothesis) -> Option<&'m GripperModel> + Sync,
        images: bool,
    ) {
        let n = hypotheses.len();
        b.n = n;
        // Each image is written whole below: what the buffers held stays only until then.
        let one = |h: &Hypothesis, img: Option<&mut [f32]>, e: &mut [f32], touch: &mut CloudSurface| match model(h) {
            Some(m) => self.write(h, m, img, e, touch),
            None => {
                if let Some(img) = img {
                    img.fill(0.0);
                }
                e.fill(0.0);
            }
        };
        if images {
            b.images.resize(n * IMAGE_LEN, 0.0);
            b.extras.resize(n * EXTRAS, 0.0);
            par_fill_pair((&mut b.images, IMAGE_LEN), (&mut b.extras, EXTRAS), 32, |r, images, extras| {
                let mut touch = CloudSurface::default();
                for ((h, img), e) in
                    hypotheses[r].iter().zip(images.chunks_mut(IMAGE_LEN)).zip(extras.chunks_mut(EXTRAS))
                {
                    one(h, Some(img), e, &mut touch);
                }
            });
        } else {
            let blocks = par_chunks(n, 32, |r| {
                let (mut touch, mut extras) = (CloudSurface::default(), vec![0.0; r.len() * EXTRAS]);
                for (h, e) in hypotheses[r].iter().zip(extras.chunks_mut(EXTRAS)) {
                    one(h, None, e, &mut touch);
                }
                extras
            });
            b.images.clear();
            b.extras.clear();
            b.extras.extend(blocks.into_iter().flatten());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grasp::detect::{DetectParams, detect};
    use crate::grasp::gripper::Jaws;
    use cairn_drivers::machine::MachineDescription;

    #[test]
    fn images_hold_the_enclosed_points_only_and_normals_in_the_grasp_frame() {
        let g = MachineDescription::heap().unwrap().gripper;
        let (target, ground) = crate::grasp::detect::tests::box_on_ground([0.8, 0.6, 0.6], 0.03);
        let p = DetectParams { samples: 60, ..DetectParams::default() };
        let d = detect(&target, &ground, None, &g, &p).unwrap();
        assert!(!d.kept.is_empty());
        let cells = PointCells::new(&target.points).unwrap();
        let src = ImageSource::new(&target, &cells, Point::new(0.0, 0.0, 0.3), 0.3, &g);
        let models: Vec<GripperModel> = crate::grasp::detect::openings(&g, p.openings)
            .into_iter()
            .map(|a| GripperModel::with_jaws(&g, a, p.jaws).unwrap())
            .collect();
        let b = src.batch(&d.kept, |h| models.iter().find(|m| m.aperture == h.aperture));
        assert_eq!(b.images.len(), b.n * IMAGE_LEN);
        assert_eq!(b.extras.len(), b.n * EXTRAS);
        let plane = SIDE * SIDE;
        let (mut facing, mut seen) = ([0; 2], [0; 2]);
        for (k, h) in d.kept.iter().enumerate() {
            let img = &b.images[k * IMAGE_LEN..(k + 1) * IMAGE_LEN];
            // What each jaw meets: surfaces facing it (outward normals towards the jaw).
            for (j, (view, sign)) in [(2, 1.0f32), (3, -1.0)].into_iter().enumerate() {
                let occ = &img[view * PER_VIEW * plane..][..plane];
                let ny = &img[(view * PER_VIEW + 3) * plane..][..plane];
                facing[j] += occ.iter().zip(ny).filter(|(o, n)| **o > 0.0 && **n * sign > 0.5).count();
                seen[j] += occ.iter().filter(|o| **o > 0.0).count();
            }
            assert!(img.iter().all(|v| v.is_finite() && v.abs() <= 1.0 + 1e-5));
            // Every view sees some of the enclosed points.
            for view in 0..VIEWS {
                let occ = &img[view * PER_VIEW * SIDE * SIDE..][..SIDE * SIDE];
                assert!(occ.iter().any(|&v| v > 0.0), "view {view} of hypothesis {k} is empty");
            }
            // A grasp from above a box top sees the top face: normals back at the palm (−x).
            // (A cell's mean normal mixes in the few points of a side face in its height band.)
            if h.approach().z < -0.99 {
                let nx = &img[2 * SIDE * SIDE..3 * SIDE * SIDE];
                assert!(nx.iter().any(|&n| n < -0.8), "no top-face normal in hypothesis {k}");
            }
            let e = &b.extras[k * EXTRAS..(k + 1) * EXTRAS];
            assert!((e[3] as f64 - h.aperture / g.max_aperture.value).abs() < 1e-6);
        }
        // Most of what a jaw meets faces it (not all: a jaw flush with a face or past an edge
        // meets the top face first).
        for j in 0..2 {
            assert!(facing[j] * 3 >= seen[j] * 2, "jaw {j}: {} of {} cells face it", facing[j], seen[j]);
        }
    }

    /// The image of `h` by the module's definition, the slow way: every target point, each
    /// tested against the closing region and turned into the grasp frame in double precision.
    fn by_definition(src: &ImageSource, h: &Hypothesis, m: &GripperModel) -> Vec<f32> {
        let c = &m.closing;
        let half_y = h.aperture / 2.0;
        let lo = Point::new(c.x.0, -half_y, -c.half_z);
        let span = Vector::new(c.x.1 - c.x.0, 2.0 * half_y, 2.0 * c.half_z);
        let cell = |a: f64| ((a * SIDE as f64) as usize).min(SIDE - 1);
        let plane = SIDE * SIDE;
        let mut img = vec![0.0f32; IMAGE_LEN];
        let mut sums = vec![[0.0f64; PER_VIEW]; 2 * plane];
        let mut nearest = vec![(f64::INFINITY, Vector::zeros()); 2 * plane];
        let normals = src.target.normals.as_ref().unwrap();
        for (p, n) in src.target.points.iter().zip(normals) {
            let q = h.pose.inverse_transform_point(p);
            if !c.contains(&q) {
                continue;
            }
            let u = (q - lo).component_div(&span);
            let n = h.pose.inverse_transform_vector(n);
            for (k, (r, col, d)) in [(0, 1, 2), (1, 2, 0)].into_iter().enumerate() {
                let s = &mut sums[k * plane + cell(u[r]) * SIDE + cell(u[col])];
                s[0] += 1.0;
                s[1] += u[d];
                (0..3).for_each(|j| s[2 + j] += n[j]);
            }
            for (k, gap) in [1.0 - u.y, u.y].into_iter().enumerate() {
                let at = k * plane + cell(u.x) * SIDE + cell(u.z);
                if gap < nearest[at].0 {
                    nearest[at] = (gap, n);
                }
            }
        }
        for k in 0..2 {
            for at in 0..plane {
                let s = sums[k * plane + at];
                if s[0] > 0.0 {
                    let base = k * PER_VIEW * plane + at;
                    img[base] = (s[0] / FULL as f64).min(1.0) as f32;
                    (1..PER_VIEW).for_each(|ch| img[base + ch * plane] = (s[ch] / s[0]) as f32);
                }
                let (gap, n) = nearest[k * plane + at];
                if gap.is_finite() {
                    let base = (2 + k) * PER_VIEW * plane + at;
                    img[base] = 1.0;
                    img[base + plane] = gap as f32;
                    (0..3).for_each(|j| img[base + (2 + j) * plane] = n[j] as f32);
                }
            }
        }
        img
    }

    /// The fast images (points read cell by cell, turned in single precision) are the images
    /// by definition: on a boulder 12 m from the origin, with parallel and pivoting jaws, all
    /// but the odd cell a point on a cell's border puts on its other side (one in ten
    /// thousand) agree to 1e-4.
    #[test]
    fn images_are_those_of_every_point_tested_one_by_one() {
        use cairn_drivers::stone::procedural::{BoulderParams, boulder};
        let g = MachineDescription::heap().unwrap().gripper;
        let stone = boulder("b1".parse().unwrap(), 7, &BoulderParams::default()).unwrap();
        let place = cairn_drivers::geometry::Pose::translation(12.0, -3.0, 0.6);
        let cloud = crate::grasp::scene::planning_cloud(&stone, &place, &[], &[], None, &Default::default()).unwrap();
        let cells = PointCells::new(&cloud.target.points).unwrap();
        let src = ImageSource::for_plan(&cloud, &cells, &stone, &g);
        for jaws in [Jaws::Parallel, Jaws::Pivoting] {
            let p = DetectParams { samples: 80, jaws, ..DetectParams::default() };
            let mut d = detect(&cloud.target, &cloud.obstacles, None, &g, &p).unwrap();
            assert!(d.kept.len() > 50, "{} hypotheses", d.kept.len());
            // The sample lies on the grasp frame's y = 0 and z = 0, borders of the middle
            // cells, where rounding alone picks its side: moved off them.
            for h in &mut d.kept {
                h.pose *= nalgebra::Translation3::new(2.3e-4, 3.1e-4, 1.7e-4);
            }
            let models: Vec<GripperModel> = crate::grasp::detect::openings(&g, p.openings)
                .into_iter()
                .map(|a| GripperModel::with_jaws(&g, a, jaws).unwrap())
                .collect();
            let model = |h: &Hypothesis| models.iter().find(|m| m.aperture == h.aperture);
            let b = src.batch(&d.kept, model);
            // The scalars alone (for a model that takes no images) are the same scalars.
            let mut scalars = Batch::default();
            src.fill(&mut scalars, &d.kept, model, false);
            assert!(scalars.images.is_empty());
            assert_eq!((scalars.n, &scalars.extras), (b.n, &b.extras));
            let (mut cells_off, mut occupied) = (0, 0);
            for (k, h) in d.kept.iter().enumerate() {
                let want = by_definition(&src, h, model(h).unwrap());
                let got = &b.images[k * IMAGE_LEN..(k + 1) * IMAGE_LEN];
                let plane = SIDE * SIDE;
                for view in 0..VIEWS {
                    for at in 0..plane {
                        let ch = |img: &[f32], c: usize| img[(view * PER_VIEW + c) * plane + at];
                        occupied += usize::from(ch(&want, 0) > 0.0);
                        if (0..PER_VIEW).any(|c| (ch(got, c) - ch(&want, c)).abs() > 1e-4) {
                            cells_off += 1;
                        }
                    }
                }
            }
            assert!(occupied > 10_000, "{occupied} occupied cells");
            assert!(cells_off * 10_000 <= occupied, "{jaws:?}: {cells_off} of {occupied} occupied cells differ");
        }
    }
}
