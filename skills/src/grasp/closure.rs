//! Analytic force closure on the stone's mesh: where each jaw's inner face first touches the
//! stone as the jaws close (rays from a grid on the face along its inward normal; parallel
//! jaws slide along it, pivoting ones are stepped shut by the least gap until they touch; the
//! hits within `patch` of the first make the contact patch), friction cones of `cone_edges`
//! edges at coefficient `mu`, wrenches with torques divided by the stone's radius of gyration,
//! and the Ferrari–Canny epsilon: the distance from the origin to the boundary of the convex
//! hull of those wrenches in 6-D ([`super::hull`]). A grasp is force-closed when it is antipodal (the
//! line between the two patches lies inside both friction cones) and epsilon is positive.
//! The rays are cast at a [`Surface`]: the mesh here, the target cloud for the learned
//! classifier's inputs ([`super::touch`]).

use super::gripper::{GripperModel, Jaws};
use cairn_drivers::geometry::convert::{from_glam_vector, to_glam_point, to_glam_pose, to_glam_vector};
use cairn_drivers::geometry::{Point, Pose, Vector};
use cairn_drivers::machine::GripperDesc;
use cairn_drivers::mesh::TriMesh;
use parry3d::query::{Ray, RayCast};

/// Force-closure settings.
#[derive(Debug, Clone, PartialEq)]
pub struct ClosureParams {
    /// Coulomb friction coefficient, stone on jaw (0.5).
    pub mu: f64,
    /// Edges of the linearised friction cone (8).
    pub cone_edges: usize,
    /// Ray grid on each jaw face: along the jaw (ends included), across it (8 × 3).
    pub grid: (usize, usize),
    /// Hits within this distance of a jaw's first contact belong to its patch, m (0.02).
    pub patch: f64,
    /// Contacts kept per jaw, the first touched (4).
    pub contacts_per_jaw: usize,
}

impl Default for ClosureParams {
    fn default() -> Self {
        ClosureParams { mu: 0.5, cone_edges: 8, grid: (8, 3), patch: 0.02, contacts_per_jaw: 4 }
    }
}

/// A contact: where, and the normal pointing into the stone (the way the jaw pushes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// Contact point, grasp frame.
    pub point: Point,
    /// Unit inward normal, grasp frame.
    pub normal: Vector,
}

/// The verdict on one grasp.
#[derive(Debug, Clone, PartialEq)]
pub struct Closure {
    /// The contacts of jaw 0 and of jaw 1.
    pub contacts: [Vec<Contact>; 2],
    /// The line between the patches lies in both friction cones.
    pub antipodal: bool,
    /// Ferrari–Canny epsilon (≤ 0: the origin is not inside the wrench hull; 0 when the grasp
    /// is not antipodal, where it is not computed).
    pub epsilon: f64,
}

impl Closure {
    /// Antipodal, and the wrench hull holds the origin inside.
    pub fn force_closed(&self) -> bool {
        self.antipodal && self.epsilon > 0.0
    }
}

/// The verdict for gripper `m` at a grasp whose frame sees the stone at `t_grasp_stone`; the
/// stone's mesh is in its own frame with the centre of mass at `com` and radius of gyration
/// `rho`.
pub fn force_closure(
    mesh: &parry3d::shape::TriMesh,
    t_grasp_stone: &Pose,
    com: &Point,
    rho: f64,
    g: &GripperDesc,
    m: &GripperModel,
    p: &ClosureParams,
) -> Closure {
    let surface = MeshSurface { mesh, pose: to_glam_pose(t_grasp_stone) };
    closure_on(&surface, &(t_grasp_stone * com), rho, g, m, p)
}

/// What the jaws' rays meet, in the grasp frame: the first hit along a ray within `max` (its
/// distance) and the surface normal there (either way round).
pub trait Surface {
    /// The first hit of the ray from `origin` along unit `dir`, within `max`.
    fn cast(&self, origin: &Point, dir: &Vector, max: f64) -> Option<(f64, Vector)>;
}

/// A stone's mesh seen from a grasp frame.
struct MeshSurface<'a> {
    mesh: &'a parry3d::shape::TriMesh,
    /// `T_grasp_stone`.
    pose: parry3d::math::Pose,
}

impl Surface for MeshSurface<'_> {
    fn cast(&self, origin: &Point, dir: &Vector, max: f64) -> Option<(f64, Vector)> {
        let ray = Ray::new(to_glam_point(origin), to_glam_vector(dir));
        let hit = self.mesh.cast_ray_and_get_normal(&self.pose, &ray, max as f32, false)?;
        Some((hit.time_of_impact as f64, from_glam_vector(hit.normal)))
    }
}

/// [`force_closure`] on any surface the rays can be cast at: the stone's centre of mass at
/// `com` (grasp frame), radius of gyration `rho`.
pub fn closure_on(
    surface: &impl Surface,
    com: &Point,
    rho: f64,
    g: &GripperDesc,
    m: &GripperModel,
    p: &ClosureParams,
) -> Closure {
    let contacts = [0, 1].map(|j| match m.jaws {
        // Plates slide along their normals: the first touch is the least gap, as they stand.
        Jaws::Parallel => jaw_contacts(surface, m, j + 1, p).1,
        Jaws::Pivoting => closing_contacts(surface, g, m.angle, j + 1, p),
    });
    verdict(contacts, com, rho, p)
}

/// The verdict on the contacts of both jaws (grasp frame), the centre of mass at `com`.
pub fn verdict(contacts: [Vec<Contact>; 2], com: &Point, rho: f64, p: &ClosureParams) -> Closure {
    let antipodal = antipodal(&contacts, p.mu);
    // The hull only when it can decide: a grasp that is not antipodal is not force-closed
    // whatever its epsilon (most hypotheses; the hull was most of this test's time).
    let epsilon = if !antipodal || contacts.iter().any(Vec::is_empty) || !(rho > 0.0) {
        0.0
    } else {
        ferrari_canny(&contacts, com, rho, p)
    };
    Closure { contacts, antipodal, epsilon }
}

/// The jaw closes from `open` (rad) about its pivot until its face is within `TOUCH` of the
/// stone; its contacts there. None if it closes to its limit without touching.
fn closing_contacts(
    surface: &impl Surface,
    g: &GripperDesc,
    open: f64,
    part: usize,
    p: &ClosureParams,
) -> Vec<Contact> {
    const TOUCH: f64 = 0.01;
    let lowest = g.jaw_angle_limits.value[0];
    let reach = g.jaw.length + g.jaw.thickness;
    let mut angle = open;
    for _ in 0..200 {
        let m = GripperModel::at_angle(g, angle);
        let (gap, contacts) = jaw_contacts(surface, &m, part, p);
        if gap <= TOUCH {
            return contacts;
        }
        if angle <= lowest {
            return Vec::new();
        }
        // No face point moves more than `reach` per radian: this step cannot pass the stone.
        // (No hit at all: the face does not look at the stone yet; turn on by a small step.)
        let step = if gap.is_finite() { (gap - TOUCH / 2.0).max(0.002) / reach } else { 0.05 };
        angle = (angle - step).max(lowest);
    }
    Vec::new()
}

/// The least gap from jaw `part` (1 or 2 in `m.parts`) to the stone along its inward normal,
/// and the patch within `patch` of it.
fn jaw_contacts(surface: &impl Surface, m: &GripperModel, part: usize, p: &ClosureParams) -> (f64, Vec<Contact>) {
    let rays = JawRays::new(m, part, p);
    let hits =
        rays.origins.iter().filter_map(|o| Some(rays.contact(o, surface.cast(o, &rays.dir, rays.max)?))).collect();
    patch(hits, p)
}

/// The rays a jaw's inner face casts: from a grid on the face, along its inward normal.
#[derive(Debug, Clone, PartialEq)]
pub struct JawRays {
    /// Where they start (grasp frame), along the jaw first: `origins[i * grid.1 + k]`.
    pub origins: Vec<Point>,
    /// Their direction, towards the other jaw.
    pub dir: Vector,
    /// How far they reach: across to the other jaw's line (the stone lies between).
    pub max: f64,
}

impl JawRays {
    /// The rays of jaw `part` (1 or 2 in `m.parts`) on the grid `p.grid`.
    pub fn new(m: &GripperModel, part: usize, p: &ClosureParams) -> Self {
        let jaw = &m.parts[part];
        let other = &m.parts[3 - part];
        // The jaw's inner side: its local y towards the other jaw.
        let towards = jaw.pose.inverse_transform_point(&Point::from(other.pose.translation.vector)).y.signum();
        let dir = jaw.pose.rotation * Vector::new(0.0, towards, 0.0);
        let max = (other.pose.translation.vector - jaw.pose.translation.vector).norm() + 2.0 * jaw.half.x;
        let (nu, nv) = (p.grid.0.max(1), p.grid.1.max(1));
        let origins = (0..nu)
            .flat_map(|i| {
                (0..nv).map(move |k| {
                    // Along the jaw from pivot to tip, both ends included (tip grasps touch there).
                    let u = -jaw.half.x + 2.0 * jaw.half.x * i as f64 / (nu.max(2) - 1) as f64;
                    let v = -jaw.half.z + 2.0 * jaw.half.z * (k as f64 + 0.5) / nv as f64;
                    jaw.pose * Point::new(u, towards * jaw.half.y, v)
                })
            })
            .collect();
        JawRays { origins, dir, max }
    }

    /// The hit of the ray from `origin` at `(t, normal)` as a gap and a contact, its normal
    /// turned the way the jaw pushes.
    pub fn contact(&self, origin: &Point, (t, n): (f64, Vector)) -> (f64, Contact) {
        let n = if n.dot(&self.dir) < 0.0 { -n } else { n };
        (t, Contact { point: origin + self.dir * t, normal: n.try_normalize(1e-9).unwrap_or(self.dir) })
    }
}

/// A jaw's contact patch from its rays' hits (gap, contact): the least gap, and the hits
/// within `patch` of it, the first touched first, at most `contacts_per_jaw`.
pub fn patch(mut hits: Vec<(f64, Contact)>, p: &ClosureParams) -> (f64, Vec<Contact>) {
    hits.sort_by(|a, b| a.0.total_cmp(&b.0));
    let Some(first) = hits.first().map(|h| h.0) else { return (f64::INFINITY, Vec::new()) };
    (first, hits.into_iter().filter(|h| h.0 <= first + p.patch).take(p.contacts_per_jaw).map(|h| h.1).collect())
}

/// The line between the two patches' centres lies inside both patches' friction cones.
fn antipodal(contacts: &[Vec<Contact>; 2], mu: f64) -> bool {
    let (Some((p0, n0)), Some((p1, n1))) = (patch_centre(&contacts[0]), patch_centre(&contacts[1])) else {
        return false;
    };
    let Some(line) = (p1 - p0).try_normalize(1e-9) else { return false };
    let half_angle = mu.atan();
    n0.angle(&line) <= half_angle && n1.angle(&-line) <= half_angle
}

/// A patch's centre and its mean pushing normal; None without contacts (or normals that
/// cancel).
pub fn patch_centre(c: &[Contact]) -> Option<(Point, Vector)> {
    if c.is_empty() {
        return None;
    }
    let p = c.iter().fold(Vector::zeros(), |a, x| a + x.point.coords) / c.len() as f64;
    let v = c.iter().fold(Vector::zeros(), |a, x| a + x.normal).try_normalize(1e-9)?;
    Some((Point::from(p), v))
}

/// Ferrari–Canny epsilon of the contacts' wrench space, torques over `rho`.
fn ferrari_canny(contacts: &[Vec<Contact>; 2], com: &Point, rho: f64, p: &ClosureParams) -> f64 {
    let mut wrenches: Vec<super::hull::W6> = Vec::new();
    for c in contacts.iter().flatten() {
        let n = c.normal;
        let t1 = n.cross(&if n.x.abs() < 0.9 { Vector::x() } else { Vector::y() }).normalize();
        let t2 = n.cross(&t1);
        for e in 0..p.cone_edges.max(3) {
            let a = std::f64::consts::TAU * e as f64 / p.cone_edges.max(3) as f64;
            let f = (n + (t1 * a.cos() + t2 * a.sin()) * p.mu).normalize();
            let tau = (c.point - com).cross(&f) / rho;
            wrenches.push(super::hull::W6::from_column_slice(&[f.x, f.y, f.z, tau.x, tau.y, tau.z]));
        }
    }
    super::hull::epsilon(&wrenches)
}

/// The parry mesh of a stone for ray casts.
pub fn ray_mesh(mesh: &TriMesh) -> Option<parry3d::shape::TriMesh> {
    mesh.to_parry().ok()
}

#[cfg(test)]
mod tests {
    use super::*;
    use cairn_drivers::machine::MachineDescription;
    use cairn_drivers::mesh::box_mesh;

    /// A prism along z whose cross-section is a trapezoid in x–y: `near` wide at x = −h/2
    /// (towards the palm), `far` wide at x = +h/2.
    fn trapezoid(near: f64, far: f64, h: f64, depth: f64) -> TriMesh {
        let (a, b, d) = (near / 2.0, far / 2.0, depth / 2.0);
        let v = vec![
            Point::new(-h / 2.0, -a, -d),
            Point::new(-h / 2.0, a, -d),
            Point::new(h / 2.0, b, -d),
            Point::new(h / 2.0, -b, -d),
            Point::new(-h / 2.0, -a, d),
            Point::new(-h / 2.0, a, d),
            Point::new(h / 2.0, b, d),
            Point::new(h / 2.0, -b, d),
        ];
        let t = vec![
            [0, 2, 1],
            [0, 3, 2],
            [4, 5, 6],
            [4, 6, 7],
            [0, 1, 5],
            [0, 5, 4],
            [1, 2, 6],
            [1, 6, 5],
            [2, 3, 7],
            [2, 7, 6],
            [3, 0, 4],
            [3, 4, 7],
        ];
        TriMesh::new(v, t).unwrap().flipped() // written clockwise; outward after the flip
    }

    fn verdict(mesh: &TriMesh, aperture: f64, at: Pose, mu: f64) -> Closure {
        let g = MachineDescription::heap().unwrap().gripper;
        let m = GripperModel::new(&g, aperture).unwrap();
        let props = cairn_drivers::mesh::mass::mass_properties(mesh).unwrap();
        let p = ClosureParams { mu, ..ClosureParams::default() };
        force_closure(&ray_mesh(mesh).unwrap(), &at, &props.center_of_mass, props.radius_of_gyration(), &g, &m, &p)
    }

    #[test]
    fn a_box_squeezed_across_its_centre_is_force_closed() {
        let c = verdict(&box_mesh([0.5, 0.7, 0.5]), 1.2, Pose::identity(), 0.5);
        assert!(c.contacts.iter().all(|j| j.len() >= 2), "{:?}", c.contacts);
        assert!(c.antipodal && c.epsilon > 0.01 && c.force_closed(), "{c:?}");
        // Off to one side, beyond the other jaw's reach: one jaw touches nothing.
        let aside = verdict(&box_mesh([0.5, 0.7, 0.5]), 1.2, Pose::translation(0.0, 1.2, 0.0), 0.5);
        assert!(!aside.force_closed(), "{aside:?}");
    }

    #[test]
    fn a_wedge_steeper_than_the_friction_cone_squirts_out_unless_friction_is_high() {
        // Faces 39.8° off the closing plane: outside a μ = 0.5 cone (26.6°), inside μ = 1 (45°).
        let wedge = trapezoid(0.2, 1.2, 0.6, 0.5);
        let low = verdict(&wedge, 1.6, Pose::identity(), 0.5);
        assert!(!low.antipodal && !low.force_closed(), "{low:?}");
        let high = verdict(&wedge, 1.6, Pose::identity(), 1.0);
        assert!(high.antipodal && high.force_closed(), "{high:?}");
        // A gentle taper (9.5°) holds at μ = 0.5.
        let taper = verdict(&trapezoid(0.6, 0.8, 0.6, 0.5), 1.2, Pose::identity(), 0.5);
        assert!(taper.force_closed(), "{taper:?}");
    }
}
