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
//! Beside the image, scalars the points cannot show: the centre of mass in the grasp frame
//! over the radius of gyration (the analytic test's torques depend on it) and the opening over
//! the full aperture.

use super::cells::PointCells;
use super::detect::Hypothesis;
use super::gripper::GripperModel;
use super::scene::PlanningCloud;
use crate::parallel::par_chunks;
use cairn_drivers::cloud::PointCloud;
use cairn_drivers::geometry::{Point, Vector};
use cairn_drivers::machine::GripperDesc;
use cairn_drivers::stone::Stone;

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
/// Scalars beside each image: centre of mass (3, over the radius of gyration), opening (1).
pub const EXTRAS: usize = 4;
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
/// centre of mass and radius of gyration (cloud frame), the gripper's full aperture.
#[derive(Clone, Copy)]
pub struct ImageSource<'a> {
    /// Target points with outward normals.
    pub target: &'a PointCloud,
    /// The cells of `target.points`.
    pub cells: &'a PointCells,
    /// Centre of mass, cloud frame.
    pub com: Point,
    /// Radius of gyration, m.
    pub rho: f64,
    /// The gripper's full aperture, m.
    pub max_aperture: f64,
}

impl<'a> ImageSource<'a> {
    /// The source for a plan: its planning cloud's target (bucketed in `cells`), the stone's
    /// mass properties, gripper `g`'s aperture.
    pub fn for_plan(cloud: &'a PlanningCloud, cells: &'a PointCells, stone: &Stone, g: &GripperDesc) -> Self {
        ImageSource {
            target: &cloud.target,
            cells,
            com: cloud.com,
            rho: stone.mass_properties().radius_of_gyration(),
            max_aperture: g.max_aperture.value,
        }
    }

    /// The image and scalars of hypothesis `h` with gripper `m` (at `h`'s opening), appended
    /// to `image` and `extras`.
    pub fn write(&self, h: &Hypothesis, m: &GripperModel, image: &mut Vec<f32>, extras: &mut Vec<f32>) {
        let start = image.len();
        image.resize(start + IMAGE_LEN, 0.0);
        let img = &mut image[start..];
        let c = &m.closing;
        let half_y = (h.aperture / 2.0).max(1e-6);
        let (x0, x1) = (c.x.0, c.x.1.max(c.x.0 + 1e-6));
        let lo = Point::new(x0, -half_y, -c.half_z);
        let span = Vector::new(x1 - x0, 2.0 * half_y, 2.0 * c.half_z.max(1e-6));
        let normals = self.target.normals.as_deref().unwrap_or(&[]);
        let inv = h.pose.inverse();
        // As a matrix: each point is turned with 9 products, not a quaternion's 30.
        let (turn, shift) = (inv.rotation.to_rotation_matrix().into_inner(), inv.translation.vector);
        let plane = SIDE * SIDE;
        let cell = |a: f64| ((a * SIDE as f64) as usize).min(SIDE - 1);
        // Projections: sums per cell, averaged below. Jaw views: the nearest point per cell.
        let mut count = [[0.0f32; SIDE * SIDE]; 2];
        let mut nearest = [[(f64::INFINITY, Vector::zeros()); SIDE * SIDE]; 2];
        // The region's bounds (turned jaws make a wedge within them).
        let (mut blo, mut bhi) = (lo, lo + span);
        for k in c.corners() {
            blo = blo.inf(&k);
            bhi = bhi.sup(&k);
        }
        self.cells.near_box(&h.pose, &blo, &bhi, |i| {
            let q = Point::from(turn * self.target.points[i].coords + shift);
            if !c.contains(&q) {
                return true;
            }
            let u = (q - lo).component_div(&span);
            let n = normals.get(i).map_or(Vector::zeros(), |n| turn * n);
            // (row axis, column axis, depth axis) of each projection.
            for (k, (r, col, d)) in [(0, 1, 2), (1, 2, 0)].into_iter().enumerate() {
                let at = cell(u[r]) * SIDE + cell(u[col]);
                count[k][at] += 1.0;
                let base = k * PER_VIEW * plane;
                img[base + plane + at] += u[d] as f32;
                for j in 0..3 {
                    img[base + (2 + j) * plane + at] += n[j] as f32;
                }
            }
            let at = cell(u.x) * SIDE + cell(u.z);
            for (k, gap) in [1.0 - u.y, u.y].into_iter().enumerate() {
                if gap < nearest[k][at].0 {
                    nearest[k][at] = (gap, n);
                }
            }
            true
        });
        for (k, counts) in count.iter().enumerate() {
            let base = k * PER_VIEW * plane;
            for (at, &n) in counts.iter().enumerate() {
                if n > 0.0 {
                    img[base + at] = (n / FULL).min(1.0);
                    for ch in 1..PER_VIEW {
                        img[base + ch * plane + at] /= n;
                    }
                }
            }
        }
        for (k, cells) in nearest.iter().enumerate() {
            let base = (2 + k) * PER_VIEW * plane;
            for (at, (gap, n)) in cells.iter().enumerate() {
                if gap.is_finite() {
                    img[base + at] = 1.0;
                    img[base + plane + at] = *gap as f32;
                    for j in 0..3 {
                        img[base + (2 + j) * plane + at] = n[j] as f32;
                    }
                }
            }
        }
        let com = inv * self.com;
        let rho = self.rho.max(1e-6);
        extras.extend([
            (com.x / rho) as f32,
            (com.y / rho) as f32,
            (com.z / rho) as f32,
            (h.aperture / self.max_aperture.max(1e-6)) as f32,
        ]);
    }

    /// The batch of `hypotheses`, each with its gripper model from `model`, in parallel.
    pub fn batch<'m>(
        &self,
        hypotheses: &[Hypothesis],
        model: impl Fn(&Hypothesis) -> Option<&'m GripperModel> + Sync,
    ) -> Batch {
        let parts = par_chunks(hypotheses.len(), 32, |r| {
            let (mut images, mut extras) = (Vec::new(), Vec::new());
            for h in &hypotheses[r] {
                match model(h) {
                    Some(m) => self.write(h, m, &mut images, &mut extras),
                    None => {
                        images.resize(images.len() + IMAGE_LEN, 0.0);
                        extras.resize(extras.len() + EXTRAS, 0.0);
                    }
                }
            }
            (images, extras)
        });
        let mut b = Batch { n: hypotheses.len(), ..Batch::default() };
        for (i, e) in parts {
            b.images.extend(i);
            b.extras.extend(e);
        }
        b
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grasp::detect::{DetectParams, detect};
    use cairn_drivers::machine::MachineDescription;

    #[test]
    fn images_hold_the_enclosed_points_only_and_normals_in_the_grasp_frame() {
        let g = MachineDescription::heap().unwrap().gripper;
        let (target, ground) = crate::grasp::detect::tests::box_on_ground([0.8, 0.6, 0.6], 0.03);
        let p = DetectParams { samples: 60, ..DetectParams::default() };
        let d = detect(&target, &ground, None, &g, &p).unwrap();
        assert!(!d.kept.is_empty());
        let cells = PointCells::new(&target.points).unwrap();
        let src = ImageSource {
            target: &target,
            cells: &cells,
            com: Point::new(0.0, 0.0, 0.3),
            rho: 0.3,
            max_aperture: g.max_aperture.value,
        };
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
}
