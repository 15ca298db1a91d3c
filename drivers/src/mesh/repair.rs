//! Mesh hygiene for real scans: weld duplicated vertices, drop degenerate and duplicated
//! triangles, find open and non-manifold edges, make the orientation consistent and outward,
//! fill holes, drop small loose fragments, or reject the mesh with the reason.

use super::{MeshError, TriMesh};
use crate::geometry::Point;
use std::collections::{HashMap, HashSet, VecDeque};
use std::fmt;

/// Edge and component counts of a mesh.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Topology {
    /// Edges used by exactly one triangle.
    pub open_edges: usize,
    /// Edges used by more than two triangles.
    pub non_manifold_edges: usize,
    /// Edges whose two triangles traverse them in the same direction (inconsistent winding).
    pub misoriented_edges: usize,
    /// Connected components (by shared edges).
    pub components: usize,
}

impl Topology {
    /// Closed, manifold and consistently wound: the volume is well defined.
    pub fn is_closed(&self) -> bool {
        self.open_edges == 0 && self.non_manifold_edges == 0 && self.misoriented_edges == 0
    }
}

/// Undirected edge key.
fn edge(a: u32, b: u32) -> (u32, u32) {
    if a < b { (a, b) } else { (b, a) }
}

/// For each undirected edge: the triangles using it and whether each runs it low→high.
fn edge_map(triangles: &[[u32; 3]]) -> HashMap<(u32, u32), Vec<(usize, bool)>> {
    let mut map: HashMap<(u32, u32), Vec<(usize, bool)>> = HashMap::with_capacity(triangles.len() * 3 / 2);
    for (t, tri) in triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            map.entry(edge(a, b)).or_default().push((t, a < b));
        }
    }
    map
}

fn components(n: usize, edges: &HashMap<(u32, u32), Vec<(usize, bool)>>) -> Vec<usize> {
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    for users in edges.values() {
        for w in users.windows(2) {
            let (a, b) = (find(&mut parent, w[0].0), find(&mut parent, w[1].0));
            parent[a] = b;
        }
    }
    (0..n).map(|i| find(&mut parent, i)).collect()
}

/// Counts open, non-manifold and misoriented edges and components.
pub fn topology(mesh: &TriMesh) -> Topology {
    let edges = edge_map(mesh.triangles());
    let mut t = Topology::default();
    for users in edges.values() {
        match users.len() {
            1 => t.open_edges += 1,
            2 if users[0].1 == users[1].1 => t.misoriented_edges += 1,
            2 => {}
            _ => t.non_manifold_edges += 1,
        }
    }
    let comp = components(mesh.triangles().len(), &edges);
    t.components = comp.iter().collect::<HashSet<_>>().len();
    t
}

/// Knobs of [`repair`].
#[derive(Debug, Clone, Copy)]
pub struct RepairOptions {
    /// Vertices closer than this fraction of the bounding-box diagonal are welded.
    pub weld_tolerance: f64,
    /// Holes bounded by at most this many edges are filled.
    pub max_hole_edges: usize,
    /// Components with less than this fraction of the total area are dropped.
    pub min_fragment_area: f64,
}

impl Default for RepairOptions {
    fn default() -> Self {
        RepairOptions { weld_tolerance: 1e-6, max_hole_edges: 400, min_fragment_area: 0.02 }
    }
}

/// What [`repair`] found and did.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RepairReport {
    /// Vertices and triangles read.
    pub input: (usize, usize),
    /// Vertices and triangles after repair.
    pub output: (usize, usize),
    /// Topology as read.
    pub before: Topology,
    /// Topology after repair.
    pub after: Topology,
    /// Vertices merged into another within the weld tolerance.
    pub welded_vertices: usize,
    /// Triangles dropped for repeated corners or zero area.
    pub degenerate_triangles: usize,
    /// Triangles dropped as exact duplicates.
    pub duplicate_triangles: usize,
    /// Triangles dropped to resolve edges shared by more than two.
    pub non_manifold_triangles: usize,
    /// Components dropped as small loose fragments.
    pub fragments_removed: usize,
    /// Triangles whose winding was reversed for consistency.
    pub flipped_triangles: usize,
    /// Whether the whole mesh was turned inside out to face outwards.
    pub inverted: bool,
    /// Holes filled and triangles added for them.
    pub holes_filled: usize,
    /// Triangles added to fill holes.
    pub fill_triangles: usize,
    /// Holes left open (too large to fill).
    pub holes_left: usize,
}

impl RepairReport {
    /// Whether anything had to change.
    pub fn changed(&self) -> bool {
        self.welded_vertices
            + self.degenerate_triangles
            + self.duplicate_triangles
            + self.non_manifold_triangles
            + self.fragments_removed
            + self.flipped_triangles
            + self.holes_filled
            > 0
            || self.inverted
    }
}

impl fmt::Display for RepairReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let b = &self.before;
        writeln!(
            f,
            "  read: {} vertices, {} triangles; {} open edges, {} non-manifold, {} misoriented, {} components",
            self.input.0, self.input.1, b.open_edges, b.non_manifold_edges, b.misoriented_edges, b.components
        )?;
        let mut did = Vec::new();
        let mut note = |n: usize, what: &str| {
            if n > 0 {
                did.push(format!("{n} {what}"))
            }
        };
        note(self.welded_vertices, "vertices welded");
        note(self.degenerate_triangles, "degenerate triangles dropped");
        note(self.duplicate_triangles, "duplicate triangles dropped");
        note(self.non_manifold_triangles, "non-manifold triangles dropped");
        note(self.fragments_removed, "loose fragments dropped");
        note(self.flipped_triangles, "triangles re-wound");
        note(self.holes_filled, "holes filled");
        note(self.fill_triangles, "fill triangles added");
        if self.inverted {
            did.push("turned outward".into());
        }
        if did.is_empty() {
            writeln!(f, "  repaired: nothing to do")?;
        } else {
            writeln!(f, "  repaired: {}", did.join(", "))?;
        }
        let a = &self.after;
        write!(
            f,
            "  result: {} vertices, {} triangles; {}",
            self.output.0,
            self.output.1,
            if a.is_closed() {
                "closed and manifold".to_string()
            } else {
                format!(
                    "still open: {} open edges ({} holes too large), {} non-manifold",
                    a.open_edges, self.holes_left, a.non_manifold_edges
                )
            }
        )
    }
}

/// Repairs a scanned mesh. Returns the repaired mesh (outward-oriented, unreferenced vertices
/// dropped) and a report; the mesh may still be open when holes exceed
/// [`RepairOptions::max_hole_edges`] (see [`Topology::is_closed`]). Rejects a mesh that is
/// empty after cleaning or cannot be oriented (a Möbius-like surface).
pub fn repair(mesh: &TriMesh, opts: &RepairOptions) -> Result<(TriMesh, RepairReport), MeshError> {
    let mut report = RepairReport {
        input: (mesh.vertices().len(), mesh.triangles().len()),
        before: topology(mesh),
        ..RepairReport::default()
    };
    let diag = mesh.aabb().map_or(0.0, |b| b.extents().norm());
    if diag <= 0.0 || !diag.is_finite() {
        return Err(MeshError::Rejected("the mesh has no extent".into()));
    }
    // 1. Weld.
    let (mut vertices, remap) = weld(mesh.vertices(), opts.weld_tolerance * diag);
    report.welded_vertices = mesh.vertices().len() - vertices.len();
    let mut tris: Vec<[u32; 3]> = mesh.triangles().iter().map(|t| t.map(|i| remap[i as usize])).collect();

    // 2. Degenerate and duplicate triangles.
    let area_eps = (diag * 1e-9).powi(2);
    let before = tris.len();
    tris.retain(|&[a, b, c]| {
        a != b && b != c && a != c && {
            let (pa, pb, pc) = (vertices[a as usize], vertices[b as usize], vertices[c as usize]);
            (pb - pa).cross(&(pc - pa)).norm() > area_eps
        }
    });
    report.degenerate_triangles = before - tris.len();
    let mut seen = HashSet::with_capacity(tris.len());
    let before = tris.len();
    tris.retain(|t| {
        let mut k = *t;
        k.sort_unstable();
        seen.insert(k)
    });
    report.duplicate_triangles = before - tris.len();

    // 3. Non-manifold edges: keep the first two triangles of each, drop the rest.
    let edges = edge_map(&tris);
    let mut drop: HashSet<usize> = HashSet::new();
    for users in edges.values() {
        if users.len() > 2 {
            drop.extend(users[2..].iter().map(|u| u.0));
        }
    }
    report.non_manifold_triangles = drop.len();
    if !drop.is_empty() {
        tris = tris.into_iter().enumerate().filter(|(i, _)| !drop.contains(i)).map(|(_, t)| t).collect();
    }

    // 4. Small loose fragments.
    let edges = edge_map(&tris);
    let comp = components(tris.len(), &edges);
    let area = |t: &[u32; 3]| {
        let (pa, pb, pc) = (vertices[t[0] as usize], vertices[t[1] as usize], vertices[t[2] as usize]);
        0.5 * (pb - pa).cross(&(pc - pa)).norm()
    };
    let mut comp_area: HashMap<usize, f64> = HashMap::new();
    for (i, t) in tris.iter().enumerate() {
        *comp_area.entry(comp[i]).or_default() += area(t);
    }
    let total: f64 = comp_area.values().sum();
    let small: HashSet<usize> =
        comp_area.iter().filter(|(_, a)| **a < opts.min_fragment_area * total).map(|(c, _)| *c).collect();
    report.fragments_removed = small.len();
    if !small.is_empty() {
        tris = tris.into_iter().enumerate().filter(|(i, _)| !small.contains(&comp[*i])).map(|(_, t)| t).collect();
    }
    if tris.len() < 4 {
        return Err(MeshError::Rejected(format!("only {} usable triangles remain after cleaning", tris.len())));
    }

    // 5. Consistent winding, component by component (breadth-first over shared edges).
    report.flipped_triangles = orient(&mut tris)?;

    // 6. Fill holes.
    let (filled, added, left) = fill_holes(&mut vertices, &mut tris, opts.max_hole_edges);
    report.holes_filled = filled;
    report.fill_triangles = added;
    report.holes_left = left;

    // 7. Compact and turn outward.
    let mut out = compact(vertices, tris)?;
    if super::mass::signed_volume(&out) < 0.0 {
        out = out.flipped();
        report.inverted = true;
    }
    report.after = topology(&out);
    report.output = (out.vertices().len(), out.triangles().len());
    Ok((out, report))
}

/// Merges vertices within `tol` of each other (spatial hash over cells of size `tol`).
/// Returns the kept vertices and the map from old to new indices.
pub fn weld(points: &[Point], tol: f64) -> (Vec<Point>, Vec<u32>) {
    let cell = |p: &Point| {
        if tol > 0.0 {
            [(p.x / tol).floor() as i64, (p.y / tol).floor() as i64, (p.z / tol).floor() as i64]
        } else {
            [p.x.to_bits() as i64, p.y.to_bits() as i64, p.z.to_bits() as i64]
        }
    };
    let mut grid: HashMap<[i64; 3], Vec<u32>> = HashMap::with_capacity(points.len());
    let mut kept: Vec<Point> = Vec::with_capacity(points.len());
    let mut remap = Vec::with_capacity(points.len());
    for p in points {
        let c = cell(p);
        let mut found = None;
        'search: for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let key = if tol > 0.0 { [c[0] + dx, c[1] + dy, c[2] + dz] } else { c };
                    if let Some(list) = grid.get(&key)
                        && let Some(&k) = list.iter().find(|&&k| (kept[k as usize] - p).norm() <= tol)
                    {
                        found = Some(k);
                        break 'search;
                    }
                    if tol <= 0.0 {
                        break 'search;
                    }
                }
            }
        }
        let k = found.unwrap_or_else(|| {
            let k = kept.len() as u32;
            kept.push(*p);
            grid.entry(c).or_default().push(k);
            k
        });
        remap.push(k);
    }
    (kept, remap)
}

/// Makes winding consistent within each component; returns how many triangles were flipped.
fn orient(tris: &mut [[u32; 3]]) -> Result<usize, MeshError> {
    let edges = edge_map(tris);
    let n = tris.len();
    let mut state: Vec<Option<bool>> = vec![None; n]; // Some(flip?)
    let mut flipped = 0;
    for start in 0..n {
        if state[start].is_some() {
            continue;
        }
        state[start] = Some(false);
        let mut queue = VecDeque::from([start]);
        while let Some(t) = queue.pop_front() {
            let flip_t = state[t] == Some(true);
            let tri = tris[t];
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                // Direction of this edge in t as it will be after t's flip.
                let forward = (a < b) != flip_t;
                let Some(users) = edges.get(&edge(a, b)) else {
                    continue;
                };
                if users.len() != 2 {
                    continue;
                }
                for &(u, u_forward) in users {
                    if u == t {
                        continue;
                    }
                    // Neighbour must run the edge the other way.
                    let need_flip = u_forward == forward;
                    match state[u] {
                        None => {
                            state[u] = Some(need_flip);
                            queue.push_back(u);
                        }
                        Some(s) if s != need_flip => {
                            return Err(MeshError::Rejected(
                                "the surface cannot be oriented consistently (non-orientable)".into(),
                            ));
                        }
                        Some(_) => {}
                    }
                }
            }
        }
    }
    for (t, s) in state.iter().enumerate() {
        if *s == Some(true) {
            tris[t] = [tris[t][0], tris[t][2], tris[t][1]];
            flipped += 1;
        }
    }
    Ok(flipped)
}

/// Fills boundary loops of at most `max_edges` edges with a fan around their centroid.
/// Returns (holes filled, triangles added, holes left open).
fn fill_holes(vertices: &mut Vec<Point>, tris: &mut Vec<[u32; 3]>, max_edges: usize) -> (usize, usize, usize) {
    let edges = edge_map(tris);
    // Boundary half-edges a→b (as the one triangle runs them); the fill runs them b→a.
    let mut next: HashMap<u32, Vec<u32>> = HashMap::new();
    for (&(lo, hi), users) in &edges {
        if let [(_, forward)] = users.as_slice() {
            let (a, b) = if *forward { (lo, hi) } else { (hi, lo) };
            next.entry(a).or_default().push(b);
        }
    }
    for targets in next.values_mut() {
        targets.sort_unstable(); // deterministic loops whatever the hash order
    }
    let (mut filled, mut added, mut left) = (0, 0, 0);
    let mut starts: Vec<u32> = next.keys().copied().collect();
    starts.sort_unstable();
    for s in starts {
        while let Some(first) = next.get_mut(&s).and_then(Vec::pop) {
            let mut lp = vec![s];
            let mut cur = first;
            let mut closed = false;
            for _ in 0..tris.len() * 3 {
                if cur == s {
                    closed = true;
                    break;
                }
                lp.push(cur);
                match next.get_mut(&cur).and_then(Vec::pop) {
                    Some(n) => cur = n,
                    None => break,
                }
            }
            if !closed {
                left += 1;
                continue;
            }
            if lp.len() > max_edges {
                left += 1;
                continue;
            }
            filled += 1;
            if lp.len() == 3 {
                tris.push([lp[2], lp[1], lp[0]]);
                added += 1;
                continue;
            }
            let c = lp.iter().fold(nalgebra::Vector3::zeros(), |acc, &i| acc + vertices[i as usize].coords)
                / lp.len() as f64;
            let ci = vertices.len() as u32;
            vertices.push(Point::from(c));
            for k in 0..lp.len() {
                let (a, b) = (lp[k], lp[(k + 1) % lp.len()]);
                tris.push([b, a, ci]);
                added += 1;
            }
        }
    }
    (filled, added, left)
}

/// Drops unreferenced vertices and renumbers.
fn compact(vertices: Vec<Point>, tris: Vec<[u32; 3]>) -> Result<TriMesh, MeshError> {
    let mut map = vec![u32::MAX; vertices.len()];
    let mut kept = Vec::new();
    let tris: Vec<[u32; 3]> = tris
        .into_iter()
        .map(|t| {
            t.map(|i| {
                if map[i as usize] == u32::MAX {
                    map[i as usize] = kept.len() as u32;
                    kept.push(vertices[i as usize]);
                }
                map[i as usize]
            })
        })
        .collect();
    TriMesh::new(kept, tris)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{box_mesh, mass};

    /// A box with its 24 corners duplicated per face, as a scan exporter writes it.
    fn unwelded_box() -> TriMesh {
        let b = box_mesh([1.0, 2.0, 0.5]);
        let mut v = Vec::new();
        let mut t = Vec::new();
        for tri in b.triangles() {
            let base = v.len() as u32;
            for &i in tri {
                v.push(b.vertices()[i as usize]);
            }
            t.push([base, base + 1, base + 2]);
        }
        TriMesh::new(v, t).unwrap()
    }

    #[test]
    fn welds_seams_into_a_closed_mesh() {
        let m = unwelded_box();
        assert_eq!(topology(&m).open_edges, 36);
        let (r, rep) = repair(&m, &RepairOptions::default()).unwrap();
        assert_eq!(rep.welded_vertices, 36 - 8);
        assert!(rep.after.is_closed(), "{rep}");
        assert!((mass::signed_volume(&r) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn fills_a_hole_and_reorients() {
        let b = box_mesh([1.0, 1.0, 1.0]);
        let (v, mut t) = b.into_parts();
        t.remove(2); // open one triangle on top
        t[0] = [t[0][0], t[0][2], t[0][1]]; // and wind one the wrong way
        let m = TriMesh::new(v, t).unwrap();
        let topo = topology(&m);
        assert_eq!(topo.open_edges, 3);
        assert!(topo.misoriented_edges > 0);
        let (r, rep) = repair(&m, &RepairOptions::default()).unwrap();
        assert_eq!(rep.holes_filled, 1);
        assert_eq!(rep.flipped_triangles.min(11 - rep.flipped_triangles), 1);
        assert!(rep.after.is_closed(), "{rep}");
        assert!((mass::signed_volume(&r) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn inside_out_meshes_are_turned_outward() {
        let (r, rep) = repair(&box_mesh([1.0; 3]).flipped(), &RepairOptions::default()).unwrap();
        assert!(rep.inverted);
        assert!(mass::signed_volume(&r) > 0.0);
    }

    #[test]
    fn fragments_are_dropped_and_empty_meshes_rejected() {
        let big = box_mesh([1.0; 3]);
        let small = box_mesh([0.05; 3]).transformed(&crate::geometry::pose_xyz_rpy([3.0, 0.0, 0.0], [0.0; 3]));
        let (mut v, mut t) = big.into_parts();
        let off = v.len() as u32;
        v.extend_from_slice(small.vertices());
        t.extend(small.triangles().iter().map(|x| x.map(|i| i + off)));
        let (r, rep) = repair(&TriMesh::new(v, t).unwrap(), &RepairOptions::default()).unwrap();
        assert_eq!(rep.fragments_removed, 1);
        assert_eq!(r.vertices().len(), 8);
        let p = Point::origin();
        let flat = TriMesh::new(vec![p, p, p], vec![[0, 1, 2]]).unwrap();
        assert!(matches!(repair(&flat, &RepairOptions::default()), Err(MeshError::Rejected(_))));
    }
}
