//! Centring a grasp between the jaws. The simulator's jaws (like a parallel gripper's) close
//! symmetrically about the tool centre point, so a stone gripped off-centre is pushed across
//! by half the difference of the two jaws' gaps before both touch it: a grasp detected with
//! one jaw beside the stone and the other far from it moved its stone 0.2–0.4 m in the jaws
//! and turned it by up to 50° (seed 1's `b008`, which then dropped out on the swing). Centred,
//! the jaws meet the stone near where the plan says. The force-closure verdict does not
//! change: the contacts of jaws sliding along the closing axis are the same wherever along it
//! they start. A small push is left: it turns a stone into the jaws rather than out of them.
//!
//! The grasp is moved along its closing axis towards where both jaws' gaps to the target's
//! points in the closing region are equal, to within [`KEEP`] of it, and kept there when the
//! moved gripper clears every other point by the detection's clearance, keeps only target points between its jaws, and stays
//! out of the forbidden half-space; else the largest fraction of the move (¾, ½, ¼) that does;
//! else as detected.

use super::cells::PointCells;
use super::detect::{Forbidden, Hypothesis};
use super::gripper::{GripperBox, GripperModel};
use cairn_drivers::geometry::{Point, Pose};

/// How far off centre a grasp is left, m: the first jaw's push across that much turns a stone
/// into the jaws rather than out of them (centred exactly, 9 of 16 real stones held when
/// lifted, against 11 as detected).
pub const KEEP: f64 = 0.1;

/// The points a centring move is checked against: the target's and everything else's.
pub struct Surroundings<'a> {
    /// The target's points, and their cells.
    pub target: (&'a [Point], &'a PointCells),
    /// Every other point, and their cells (none: nothing else).
    pub obstacles: (&'a [Point], Option<&'a PointCells>),
    /// The half-space the gripper must stay out of.
    pub forbidden: Option<&'a Forbidden>,
    /// How far the gripper's parts keep from every point not the target's, m.
    pub clearance: f64,
}

/// How far along its closing axis (grasp y) `h` must move for both jaws to touch the target at
/// once: the middle of the target's points in its closing region; None when it holds none.
pub fn off_centre(h: &Hypothesis, m: &GripperModel, s: &Surroundings<'_>) -> Option<f64> {
    let (points, cells) = s.target;
    let (lo, hi) = bounds(&m.closing.corners());
    let (mut low, mut high) = (f64::INFINITY, f64::NEG_INFINITY);
    cells.near_box(&h.pose, &lo, &hi, |i| {
        let q = h.pose.inverse_transform_point(&points[i]);
        if m.closing.contains(&q) {
            (low, high) = (low.min(q.y), high.max(q.y));
        }
        true
    });
    (low <= high).then_some((low + high) / 2.0)
}

/// The bounds of `points`.
fn bounds(points: &[Point]) -> (Point, Point) {
    let first = points.first().copied().unwrap_or_else(Point::origin);
    points.iter().fold((first, first), |(lo, hi), p| (lo.inf(p), hi.sup(p)))
}

/// The fractions of the move to the centre tried, the largest first.
const FRACTIONS: [f64; 4] = [1.0, 0.75, 0.5, 0.25];

/// `h` moved to within [`KEEP`] of the centre between its jaws, or as far towards it as the
/// surroundings allow (unchanged when it already is within that, or no move is free).
pub fn centred(h: &Hypothesis, m: &GripperModel, s: &Surroundings<'_>) -> Hypothesis {
    let Some(off) = off_centre(h, m, s) else { return h.clone() };
    if off.abs() <= KEEP {
        return h.clone();
    }
    let shift = off - KEEP * off.signum();
    let moves = FRACTIONS.map(|f| shift * f);
    free_moves(h, m, s, &moves)
        .into_iter()
        .zip(moves)
        .find_map(|(enclosed, dy)| {
            enclosed.map(|enclosed| Hypothesis {
                pose: h.pose * Pose::translation(0.0, dy, 0.0),
                enclosed,
                ..h.clone()
            })
        })
        .unwrap_or_else(|| h.clone())
}

/// For each move `dy` of gripper `m` along the closing axis of `h`, whether it is free: no
/// target point inside a part, no other point inside a part grown by the clearance or between
/// the jaws, not beyond the forbidden plane; when it is, the number of target points between
/// its jaws. The points near every move are found once and turned into the grasp frame once
/// (a move there is a shift along y).
fn free_moves<const N: usize>(
    h: &Hypothesis,
    m: &GripperModel,
    s: &Surroundings<'_>,
    moves: &[f64; N],
) -> [Option<usize>; N] {
    let mut out: [Option<usize>; N] = std::array::from_fn(|k| {
        let crossed = s.forbidden.is_some_and(|f| f.crossed_by(m, &(h.pose * Pose::translation(0.0, moves[k], 0.0))));
        (!crossed).then_some(0)
    });
    let (lo, hi) = moves.iter().fold((0.0f64, 0.0f64), |(lo, hi), &d| (lo.min(d), hi.max(d)));
    let grown: Vec<GripperBox> =
        m.parts.iter().map(|b| GripperBox { half: b.half.add_scalar(s.clearance), ..*b }).collect();
    // What a point must lie in to matter to some move: the grown parts and the closing region,
    // stretched across the moves along y.
    let corners: Vec<Point> = grown.iter().flat_map(|b| b.corners()).chain(m.closing.corners()).collect();
    let (mut near_lo, mut near_hi) = bounds(&corners);
    (near_lo.y, near_hi.y) = (near_lo.y + lo, near_hi.y + hi);
    let (points, cells) = s.target;
    cells.near_box(&h.pose, &near_lo, &near_hi, |i| {
        let q = h.pose.inverse_transform_point(&points[i]);
        for (free, dy) in out.iter_mut().zip(moves) {
            let Some(enclosed) = free else { continue };
            let q = Point::new(q.x, q.y - dy, q.z);
            if m.parts.iter().any(|b| b.contains(&q)) {
                *free = None;
            } else {
                *enclosed += usize::from(m.closing.contains(&q));
            }
        }
        out.iter().any(Option::is_some)
    });
    if let (others, Some(cells)) = s.obstacles
        && out.iter().any(Option::is_some)
    {
        cells.near_box(&h.pose, &near_lo, &near_hi, |i| {
            let q = h.pose.inverse_transform_point(&others[i]);
            for (free, dy) in out.iter_mut().zip(moves) {
                let q = Point::new(q.x, q.y - dy, q.z);
                if free.is_some() && (m.closing.contains(&q) || grown.iter().any(|b| b.contains(&q))) {
                    *free = None;
                }
            }
            out.iter().any(Option::is_some)
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grasp::detect::tests::box_on_ground;
    use cairn_drivers::geometry::{Rotation, Vector};
    use cairn_drivers::machine::MachineDescription;

    /// A 0.4 m cube on the ground, its centre at (0, 0, 0.2), gripped from above closing
    /// along world y, opened 1.2 m.
    fn scene(tcp_y: f64) -> (Vec<Point>, Vec<Point>, GripperModel, Hypothesis) {
        let g = MachineDescription::heap().unwrap().gripper;
        let (target, ground) = box_on_ground([0.4, 0.4, 0.4], 0.02);
        let c = target.points.iter().fold(Vector::zeros(), |a, p| a + p.coords) / target.len() as f64;
        // Approach straight down (grasp x = −z), closing along world y.
        let r = Rotation::from_basis_unchecked(&[-Vector::z(), Vector::y(), Vector::x()]);
        let m = GripperModel::new(&g, 1.2).unwrap();
        let pose = Pose::from_parts((c + Vector::new(0.0, tcp_y, 0.1)).into(), r);
        let h = Hypothesis { sample: 0, pose, aperture: 1.2, angle: m.angle, enclosed: 0 };
        let others: Vec<Point> = ground.into_iter().filter(|p| p.z < c.z - 0.3).collect();
        (target.points, others, m, h)
    }

    fn centre_of(target: &[Point], others: &[Point], m: &GripperModel, h: &Hypothesis) -> (Option<f64>, Hypothesis) {
        let ti = PointCells::new(target).unwrap();
        let oi = PointCells::new(others);
        let s =
            Surroundings { target: (target, &ti), obstacles: (others, oi.as_ref()), forbidden: None, clearance: 0.015 };
        (off_centre(h, m, &s), centred(h, m, &s))
    }

    #[test]
    fn a_grasp_beside_the_stone_moves_to_where_both_jaws_touch_at_once() {
        let (target, others, m, h) = scene(0.35);
        let (off, c) = centre_of(&target, &others, &m, &h);
        assert!((off.unwrap() + 0.35).abs() < 0.03, "{off:?}");
        // Moved to within KEEP of the centre: the jaws' gaps differ by twice that.
        let (again, _) = centre_of(&target, &others, &m, &c);
        assert!((again.unwrap() + KEEP).abs() < 0.01, "{again:?}");
        assert!(c.enclosed > 0);
    }

    #[test]
    fn a_grasp_near_the_centre_is_left_as_it_is() {
        let (target, others, m, h) = scene(0.08);
        assert_eq!(centre_of(&target, &others, &m, &h).1, h);
    }

    #[test]
    fn a_move_that_would_put_a_jaw_into_a_neighbour_goes_only_as_far_as_is_free() {
        let (target, mut others, m, h) = scene(0.35);
        // A wall of points at y = −0.75: the jaw at −y (0.3 m thick) stands at −0.25 to −0.55
        // as detected, at −0.5 to −0.8 moved the whole 0.25 m to within KEEP, inside the wall;
        // moved half of that, it clears it.
        let c = target.iter().fold(Vector::zeros(), |a, p| a + p.coords) / target.len() as f64;
        for i in 0..20 {
            for k in 0..20 {
                others.push(Point::new(c.x - 0.5 + i as f64 * 0.05, c.y - 0.75, c.z - 0.2 + k as f64 * 0.05));
            }
        }
        let (_, moved) = centre_of(&target, &others, &m, &h);
        let shift = (h.pose.inverse() * moved.pose).translation.y;
        assert!((shift + 0.125).abs() < 0.02, "{shift}");
    }
}
