//! The wall planner: a simple stand-in for the paper's reference \[5\] (a wall planner that
//! chose each stone's pose from a catalog of scanned stones). Stones are laid course by course
//! along the footprint's centre line, each settled in rapier (the simulator's colliders, via
//! [`crate::physics::settle()`]) onto the ground and the stones already planned, so that every
//! desired pose is at rest and leans on what is below it; neighbours in a course are set
//! `gap` apart before settling, so they touch or nearly.
//!
//! Orientation: by default each stone lies flat (largest face down) at a seeded yaw, as a
//! planner that ignores where the stone lies now would choose — the paper's planner did, and
//! 52 % of its placements needed a reorientation. With `prefer_current`, the stone keeps its
//! current up-direction and only turns about the vertical (the paper's own suggested
//! improvement): a stone at rest on flat ground stays at rest so, and a grasp from above at
//! the pick is one from above at the wall. A stone with no seat so is tried lying flat before
//! it is left out (it will need a reorientation).

use crate::physics::settle::{SettleError, SettleParams, Settled, released, settle};
use cairn_drivers::format::plan::{PlannedStone, WallPlan};
use cairn_drivers::format::scenario::Terrain;
use cairn_drivers::geometry::convert::to_glam_pose;
use cairn_drivers::geometry::{Pose, Rotation, UnitVector, Vector};
use cairn_drivers::physics;
use cairn_drivers::scene::lying_flat;
use cairn_drivers::stone::{Stone, StoneId};
use parry3d::query::intersection_test;
use rand::{Rng, SeedableRng};

/// Where the wall goes: a straight footprint on flat ground.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Footprint {
    /// World (x, y) of the wall's start, on its centre line, m.
    pub start: [f64; 2],
    /// Direction along the wall, rad about world z.
    pub heading: f64,
    /// Length, m.
    pub length: f64,
    /// Most courses.
    pub courses: usize,
    /// Ground height, m.
    pub ground: f64,
}

/// Settings of the wall planner.
#[derive(Debug, Clone, PartialEq)]
pub struct WallParams {
    /// Gap between neighbours in a course before settling, m (0.08: a stone set down a
    /// few centimetres off its plan must not land on its neighbour).
    pub gap: f64,
    /// Keep each stone's current up-direction (only a turn about the vertical).
    pub prefer_current: bool,
    /// Seed of the yaws.
    pub seed: u64,
    /// How far a settled stone may end from the centre line, m.
    pub max_offset: f64,
    /// The release errors a seat must forgive ([`ReleaseErrors::SET_DOWN`]).
    pub release: ReleaseErrors,
    /// A seat re-planned on the wall as built ([`replan_on`]) where none forgives `release`:
    /// the first that forgives these (`None`: none).
    pub fallback: Option<ReleaseErrors>,
    /// Settling.
    pub settle: SettleParams,
}

impl Default for WallParams {
    fn default() -> Self {
        WallParams {
            gap: 0.08,
            prefer_current: false,
            seed: 1,
            max_offset: 0.4,
            release: ReleaseErrors::SET_DOWN,
            fallback: None,
            settle: SettleParams::default(),
        }
    }
}

/// The errors of a release a seat must forgive: let go 2 cm above its seat, tilted by `tilt`
/// each of eight ways and shifted by `shift` each of four ways, the stone must settle within
/// 3 cm and 4° of the seat (shifted).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReleaseErrors {
    /// Tilt, rad.
    pub tilt: f64,
    /// Shift, m (0: none tried).
    pub shift: f64,
    /// Settle damped as the simulator damps a resting stone (`SettleParams::confirm`), not
    /// with settling's heavy damping, which slows a stone rolling off its seat to a stop.
    pub as_simulated: bool,
}

impl ReleaseErrors {
    /// What the machine's set-downs leave, which the planner's seats forgive: 3° and 2 cm,
    /// damped as simulated. Seed 1's set-downs let stones go 2–3 cm and 2–5° off their seats,
    /// and a seat on a rounded underside that forgave a 2° tilt under heavy damping rocked such
    /// a stone over: `b003`, let go 23 mm and 2.6° off, rolled to 63 mm and 9.7°.
    pub const SET_DOWN: ReleaseErrors =
        ReleaseErrors { tilt: 0.052_359_877_559_829_89, shift: 0.02, as_simulated: true };
    /// What a seat re-planned on the wall as built ([`replan_on`]) must forgive: 4° and 3 cm,
    /// damped as simulated. Its stone is set down up to 3.5 cm off (the in-hand estimate's
    /// error), on stones placed a centimetre or two off their plan: asked to forgive only
    /// [`ReleaseErrors::SET_DOWN`], 8 of the 19 stones so re-planned on seeds 1–12 rolled off
    /// their seats as the jaws let go and were left in the wall, against 6 of the 55 on
    /// planned seats. Over seeds 1–24, left in the wall 24 → 15, given up for want of a seat
    /// 14 → 29, placed 115 → 116 of 200.
    pub const AS_BUILT: ReleaseErrors =
        ReleaseErrors { tilt: 0.069_813_170_079_773_18, shift: 0.03, as_simulated: true };
    /// What a seat on the wall as built must forgive for its stone to be fetched at all: 2°,
    /// heavily damped. Asking the planner's test there gave up a ground stone of seed 1 that
    /// the plan had passed, and with it every stone planned over it.
    pub const STANDS: ReleaseErrors = ReleaseErrors { tilt: 0.034_906_585_039_886_59, shift: 0.0, as_simulated: false };
}

/// The planner's answer: the plan, and the stones it could not use with the reason.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedWall {
    /// The wall plan (stones in build order).
    pub plan: WallPlan,
    /// The course of each plan stone.
    pub course: Vec<usize>,
    /// Stones left out, with why.
    pub left_out: Vec<(StoneId, String)>,
}

/// Plans a wall from `stones` (each with its current pose, when known), in the given order.
///
/// Each stone takes the lowest course that has a seat for it, and in that course the seat it
/// settled into with the least travel (and, on the ground, the least wall length it takes).
/// Seats are tried with the stone turned by eighths of a turn about the vertical from its
/// orientation (its current one with `prefer_current`); a stone that has none so is tried lying
/// flat (it will need reorientation) before it is left out.
pub fn plan_wall(stones: &[(Stone, Option<Pose>)], fp: &Footprint, p: &WallParams) -> Result<PlannedWall, String> {
    if !(fp.length > 0.0 && fp.length.is_finite() && fp.courses > 0) {
        return Err("the footprint needs a positive length and at least one course".into());
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(p.seed);
    let mut wall = Courses { fp, p, placed: Vec::new(), course_of: Vec::new(), taken: vec![Vec::new(); fp.courses] };
    let mut out = Vec::new();
    let mut left_out = Vec::new();
    for (stone, current) in stones {
        let yaw = fp.heading + rng.random_range(-0.3..0.3);
        let mut bases = vec![orientation(stone, current.as_ref(), yaw, p.prefer_current)];
        if p.prefer_current && current.is_some() {
            bases.push(lying_flat(stone, yaw));
        }
        match bases.iter().find_map(|base| wall.seat(stone, base)) {
            Some(seat) => {
                wall.taken[seat.course].push(seat.span);
                wall.course_of.push(seat.course);
                out.push(PlannedStone::new(stone.id().clone(), &seat.pose, None));
                wall.placed.push((stone, seat.pose));
            }
            None => left_out.push((
                stone.id().clone(),
                "no seat in the footprint where it rests, stands and settles back when released".into(),
            )),
        }
    }
    Ok(PlannedWall { plan: WallPlan::new(out), course: wall.course_of, left_out })
}

/// The wall as planned so far.
struct Courses<'a> {
    fp: &'a Footprint,
    p: &'a WallParams,
    /// The planned stones at their seats, in build order …
    placed: Vec<(&'a Stone, Pose)>,
    /// … and the course of each.
    course_of: Vec<usize>,
    /// Per course: the along-wall intervals its stones take.
    taken: Vec<Vec<(f64, f64)>>,
}

/// A seat found for a stone.
struct Seat {
    course: usize,
    pose: Pose,
    /// The along-wall interval it takes.
    span: (f64, f64),
    /// Lower is better.
    score: f64,
}

impl Courses<'_> {
    fn along(&self) -> Vector {
        Vector::new(self.fp.heading.cos(), self.fp.heading.sin(), 0.0)
    }

    fn origin(&self) -> Vector {
        Vector::new(self.fp.start[0], self.fp.start[1], 0.0)
    }

    /// The seat for `stone`, turned from `base` about the vertical, in the lowest course that
    /// has one. The candidates of a course settle in parallel; the test that a seat stands is
    /// the costly one, so it runs in score order and stops at the first that passes.
    fn seat(&self, stone: &Stone, base: &Rotation) -> Option<Seat> {
        let (fp, p, along) = (self.fp, self.p, self.along());
        // Why candidate seats failed: outside or taken, no rest, off the line or under the
        // course, not standing.
        let mut failed = [0usize; 4];
        let mut found = None;
        for course in 0..fp.courses {
            let Some(spots) = self.spots(course) else { continue };
            let turns = (0..4)
                .map(|k| Rotation::from_axis_angle(&Vector::z_axis(), k as f64 * std::f64::consts::FRAC_PI_4) * base);
            let mut tries: Vec<(Rotation, f64)> = Vec::new();
            for r in turns {
                let (lo, hi) = range_along(stone, &r, &along);
                for &spot in &spots {
                    // The stone's centre along the wall: at the spot (a start edge for the
                    // "after" spots), inside the footprint, clear of the course's stones.
                    let taken = &self.taken[course];
                    let s = if spot == f64::NEG_INFINITY {
                        -lo
                    } else if taken.iter().any(|t| (t.1 + p.gap - spot).abs() < 1e-9) {
                        spot - lo
                    } else {
                        spot
                    };
                    let free = taken.iter().all(|t| s + hi + p.gap <= t.0 + 1e-9 || s + lo >= t.1 + p.gap - 1e-9);
                    if s + lo < -1e-9 || s + hi > fp.length || !free {
                        failed[0] += 1;
                    } else {
                        tries.push((r, s));
                    }
                }
            }
            let settled = crate::parallel::par_chunks(tries.len(), 1, |range| {
                range.map(|i| self.candidate(stone, course, &tries[i].0, tries[i].1)).collect::<Vec<_>>()
            });
            let mut seats: Vec<Seat> = Vec::new();
            for c in settled.into_iter().flatten() {
                match c {
                    Ok(seat) => seats.push(seat),
                    Err(k) => failed[k] += 1,
                }
            }
            seats.sort_by(|a, b| a.score.total_cmp(&b.score));
            // The best that stands: an upper stone where the stones under it, free, do not rock
            // under it; a stone on the ground where it stands alone (one that settled leaning
            // on its neighbour rolled 13 cm and 17° when released beside it as built).
            let on = if course == 0 { &[][..] } else { &self.placed[..] };
            for seat in seats {
                if stands(stone, &seat.pose, on, fp.ground, &p.release, &p.settle) {
                    found = Some(seat);
                    break;
                }
                failed[3] += 1;
            }
            if found.is_some() {
                break; // placed in the lowest course that takes it
            }
        }
        tracing::debug!(
            stone = stone.id().as_str(),
            ?failed,
            course = ?found.as_ref().map(|s| s.course),
            "wall planner: seats tried (failed: outside or taken, no rest, off the line or under the course, not standing)"
        );
        found
    }

    /// Along-wall positions to try in `course`: at the footprint's start and right after each
    /// stone of the course; above, also over the joints of the course below, its stones'
    /// centres and the quarters between them (stones bridge the joints under them). None for
    /// an upper course over an empty one.
    fn spots(&self, course: usize) -> Option<Vec<f64>> {
        let (along, origin) = (self.along(), self.origin());
        let mut below: Vec<f64> = self
            .placed
            .iter()
            .zip(&self.course_of)
            .filter(|(_, c)| course > 0 && **c == course - 1)
            .map(|((_, pose), _)| (pose.translation.vector - origin).dot(&along))
            .collect();
        if course > 0 && below.is_empty() {
            return None;
        }
        below.sort_by(f64::total_cmp);
        let mut spots: Vec<f64> = below
            .windows(2)
            .flat_map(|w| [0.25, 0.5, 0.75].map(|f| w[0] + (w[1] - w[0]) * f))
            .chain(below.iter().copied())
            .collect();
        spots.push(f64::NEG_INFINITY);
        spots.extend(self.taken[course].iter().map(|t| t.1 + self.p.gap));
        Some(spots)
    }

    /// `stone`, turned by `r`, dropped with its centre `s` along the wall onto what is planned:
    /// the seat it settles into, or which test it failed (an index into the planner's counts).
    fn candidate(&self, stone: &Stone, course: usize, r: &Rotation, s: f64) -> Result<Seat, usize> {
        let (fp, p, along, origin) = (self.fp, self.p, self.along(), self.origin());
        let c = origin + along * s;
        let settled = drop_onto(stone, r, &c, &self.placed, fp.ground, &p.settle).map_err(|_| 1usize)?;
        let line = on_line(stone, &settled.pose, &origin, &along);
        let lowest = stone.lowest_at(&settled.pose);
        // An upper-course stone must rest on the course below, not slide off it.
        if line.offset > p.max_offset || (course > 0 && lowest < fp.ground + 0.15) {
            return Err(2);
        }
        // Lower courses first, then the least travel while settling, and on the ground the
        // least length of wall taken (a stone set askew there leaves less room for the rest).
        let length = if course == 0 { line.span.1 - line.span.0 } else { 0.0 };
        let score = course as f64 * 10.0 + settled.travel + 0.5 * length;
        Ok(Seat { course, pose: settled.pose, span: line.span, score })
    }
}

/// Where a stone at `pose` lies against the footprint's centre line (from `origin` along
/// `along`): how far off it, m; where along it its centre is; the span along it it covers.
struct OnLine {
    offset: f64,
    u: f64,
    span: (f64, f64),
}

fn on_line(stone: &Stone, pose: &Pose, origin: &Vector, along: &Vector) -> OnLine {
    let d = pose.translation.vector - origin;
    let u = d.dot(along);
    let (lo, hi) = range_along(stone, &pose.rotation, along);
    OnLine { offset: (d - along * u).xy().norm(), u, span: (u + lo, u + hi) }
}

/// Whether `stone` at `seat` stands as the simulator will have it: its [`rest_on_wall`] lies
/// within 1 cm and 2° of the seat. The planner settles a stone onto the ones below held fixed;
/// in the simulator they are free, and a rounded boulder rocks under a stone seated off its
/// centre: the build lost one such stone four runs out of four.
fn stands(
    stone: &Stone,
    seat: &Pose,
    placed: &[(&Stone, Pose)],
    ground: f64,
    e: &ReleaseErrors,
    p: &SettleParams,
) -> bool {
    rest_on_wall(stone, seat, placed, ground, e, p).is_some_and(|rest| {
        (rest.translation.vector - seat.translation.vector).norm() < 0.01
            && rest.rotation.angle_to(&seat.rotation) < 2f64.to_radians()
    })
}

/// Where `stone`, released at `seat` with the `placed` stones near it free in rapier (the rest
/// held), comes to rest — when that rest is a seat: after 2 s, and then over each next second
/// until all of them are still (less than 5 mm and 1° in that second; at most three more
/// seconds), the stone has moved less than 3 cm and 4° (it did not slide or roll off) and the
/// stones near it less than 1.5 cm and 2° (it does not push the wall about); and the rest is
/// [`forgiving`]. A seat found with the stones under it held settles a little further once
/// they are free; taking that rest instead of refusing the seat kept upper stones that a test
/// of "moves less than 1 cm" gave up by a millimetre or two (seed 2: 12 mm, 1.5°), and the
/// seconds more kept one still settling in, 7–9 mm in its third second, which a single second
/// gave up.
fn rest_on_wall(
    stone: &Stone,
    seat: &Pose,
    placed: &[(&Stone, Pose)],
    ground: f64,
    e: &ReleaseErrors,
    p: &SettleParams,
) -> Option<Pose> {
    let (rest, wall) = settled_on_wall(stone, seat, placed, ground, p)?;
    wall.forgives(stone, &rest, ground, e, p).then_some(rest)
}

/// The wall a rest on it was found on: the stones near it, free, where they rest with it, and
/// the rest, held.
struct RestingWall<'a> {
    free: Vec<(&'a Stone, Pose)>,
    fixed: Vec<(&'a Stone, Pose)>,
}

impl RestingWall<'_> {
    /// Whether `seat` on this wall is [`forgiving`]: with the stones near it free where the
    /// errors are the machine's (`e.as_simulated`), as they are in the simulator, else held.
    fn forgives(&self, stone: &Stone, seat: &Pose, ground: f64, e: &ReleaseErrors, p: &SettleParams) -> bool {
        if e.as_simulated {
            forgiving_among(stone, seat, &self.free, &self.fixed, ground, e, p)
        } else {
            let all: Vec<(&Stone, Pose)> = self.fixed.iter().chain(&self.free).copied().collect();
            forgiving(stone, seat, &all, ground, e, p)
        }
    }
}

/// [`rest_on_wall`] before the test that the rest is [`forgiving`]: the rest, and the wall
/// (the `placed` stones where they rest with it) that test is made on.
fn settled_on_wall<'a>(
    stone: &Stone,
    seat: &Pose,
    placed: &[(&'a Stone, Pose)],
    ground: f64,
    p: &SettleParams,
) -> Option<(Pose, RestingWall<'a>)> {
    let near = |o: &Stone, pose: &Pose| {
        (pose.translation.vector - seat.translation.vector).norm() < o.bounding_radius() + stone.bounding_radius()
    };
    let mut moving = vec![(stone, *seat)];
    let (mut freed, mut fixed): (Vec<&'a Stone>, Vec<(&'a Stone, Pose)>) = (Vec::new(), Vec::new());
    for (o, pose) in placed {
        if near(o, pose) {
            moving.push((*o, *pose));
            freed.push(*o);
        } else {
            fixed.push((*o, *pose))
        }
    }
    let terrain = Terrain::Flat { height: ground };
    let off =
        |a: &Pose, b: &Pose| ((a.translation.vector - b.translation.vector).norm(), a.rotation.angle_to(&b.rotation));
    let mut now = released(&moving, &fixed, &terrain, 2.0, p).ok()?;
    for second in 0..=3 {
        let moved: Vec<(f64, f64)> = moving.iter().zip(&now).map(|((_, start), now)| off(start, now)).collect();
        tracing::debug!(stone = stone.id().as_str(), second, ?moved, "rest on the wall: how far each stone moved");
        let (d, a) = moved[0];
        if d > 0.03 || a > 4f64.to_radians() || moved[1..].iter().any(|(d, a)| *d > 0.015 || *a > 2f64.to_radians()) {
            return None;
        }
        let rest: Vec<(&Stone, Pose)> = moving.iter().zip(&now).map(|((s, _), now)| (*s, *now)).collect();
        if second == 3 {
            return None; // still moving
        }
        let next = released(&rest, &fixed, &terrain, 1.0, p).ok()?;
        if rest.iter().zip(&next).all(|((_, a), b)| {
            let (d, turn) = off(a, b);
            d < 0.005 && turn < 1f64.to_radians()
        }) {
            let free = freed.into_iter().zip(rest[1..].iter().map(|(_, pose)| *pose)).collect();
            return Some((rest[0].1, RestingWall { free, fixed }));
        }
        now = next;
    }
    None
}

/// Whether the seat forgives the placement's errors `e`: released 2 cm above it (the
/// machine's release height), tilted each of eight ways and shifted each of four ways, with the
/// `placed` stones held, the stone settles within 3 cm and 4° of the seat (of the seat shifted
/// so, for a shifted release).
fn forgiving(
    stone: &Stone,
    seat: &Pose,
    placed: &[(&Stone, Pose)],
    ground: f64,
    e: &ReleaseErrors,
    p: &SettleParams,
) -> bool {
    let damped =
        SettleParams { damping: if e.as_simulated { p.confirm.unwrap_or(p.damping) } else { p.damping }, ..p.clone() };
    every_release(seat, e, |release, at| {
        settle(stone, release, &Terrain::Flat { height: ground }, placed, &damped).is_ok_and(|s| {
            (s.pose.translation.vector - at).norm() < 0.03
                && s.pose.rotation.angle_to(&seat.rotation) < 4f64.to_radians()
        })
    })
}

/// Whether `passes` holds for every release of a stone at `seat` with the errors `e`: 2 cm
/// above it, tilted each of eight ways (about horizontal axes 45° apart) and shifted each of
/// four ways (`passes` is given the release and the seat's centre shifted so). The releases
/// run on both cores; the first that fails stops the rest.
///
/// Tilts about the two world axes alone let seats with a narrow rest through: settling is
/// chaotic on a rounded underside, and seed 1's `b003`, on a seat that passed them, rolled
/// to 57–89 mm and 7–10° from tilts of 1–3° about 7 of 16 axes, and to 75 mm and 10° in the
/// simulator build after build. Its verdict flipped with a 10 µm shift of the seat.
fn every_release(seat: &Pose, e: &ReleaseErrors, passes: impl Fn(&Pose, &Vector) -> bool + Sync) -> bool {
    let c = seat.translation.vector;
    let ways = [Vector::x_axis(), -Vector::x_axis(), Vector::y_axis(), -Vector::y_axis()];
    let tilts = (0..8).map(|k| {
        let a = k as f64 * std::f64::consts::FRAC_PI_4;
        let axis = nalgebra::Unit::new_unchecked(Vector::new(a.cos(), a.sin(), 0.0));
        (Vector::zeros(), Rotation::from_axis_angle(&axis, e.tilt))
    });
    let shifts = ways.iter().filter(|_| e.shift > 0.0).map(|way| (way.into_inner() * e.shift, Rotation::identity()));
    let releases: Vec<(Vector, Rotation)> = tilts.chain(shifts).collect();
    let failed = std::sync::atomic::AtomicBool::new(false);
    let passed = crate::parallel::par_chunks(releases.len(), 1, |range| {
        releases[range].iter().all(|(shift, tilt)| {
            if failed.load(std::sync::atomic::Ordering::Relaxed) {
                return false;
            }
            let release = Pose::from_parts((c + shift + Vector::z() * 0.02).into(), tilt * seat.rotation);
            let ok = passes(&release, &(c + shift));
            if !ok {
                failed.store(true, std::sync::atomic::Ordering::Relaxed);
            }
            ok
        })
    });
    passed.into_iter().all(|ok| ok)
}

/// [`forgiving`] with the `free` stones (those near the seat, where they rest with it) free
/// to rock, as they are in the simulator, and the `fixed` ones held: released so, each way,
/// after 3 s the stone lies within 3 cm and 4° of the seat (shifted) and the free stones
/// within 1.5 cm and 2° of where they rested. With its neighbours held, a seat forgave errors
/// that, in the simulator, rocked them and rolled the stone off (seed 1's `b008`, let go 1 cm
/// and 3° off its seat, rolled off over two seconds and fell 0.75 m). Damped as simulated.
fn forgiving_among(
    stone: &Stone,
    seat: &Pose,
    free: &[(&Stone, Pose)],
    fixed: &[(&Stone, Pose)],
    ground: f64,
    e: &ReleaseErrors,
    p: &SettleParams,
) -> bool {
    if free.is_empty() {
        return forgiving(stone, seat, fixed, ground, e, p);
    }
    let terrain = Terrain::Flat { height: ground };
    every_release(seat, e, |release, at| {
        let moving: Vec<(&Stone, Pose)> = std::iter::once((stone, *release)).chain(free.iter().copied()).collect();
        released(&moving, fixed, &terrain, 3.0, p).is_ok_and(|now| {
            (now[0].translation.vector - at).norm() < 0.03
                && now[0].rotation.angle_to(&seat.rotation) < 4f64.to_radians()
                && free.iter().zip(&now[1..]).all(|((_, was), is)| {
                    (is.translation.vector - was.translation.vector).norm() < 0.015
                        && is.rotation.angle_to(&was.rotation) < 2f64.to_radians()
                })
        })
    })
}

/// Drops `stone`, turned by `r`, over world (x, y) of `c` from 3 cm above whatever lies under
/// it (the ground at `ground` and the `placed` stones), and settles it there.
fn drop_onto(
    stone: &Stone,
    r: &Rotation,
    c: &Vector,
    placed: &[(&Stone, Pose)],
    ground: f64,
    p: &SettleParams,
) -> Result<Settled, SettleError> {
    let bottom = stone.mesh().vertices().iter().map(|v| (r * v).z).fold(f64::INFINITY, f64::min);
    let under = placed
        .iter()
        .filter(|(o, pose)| (pose.translation.vector - c).xy().norm() < o.bounding_radius() + stone.bounding_radius())
        .map(|(o, pose)| o.mesh().vertices().iter().map(|v| (pose * v).z).fold(f64::NEG_INFINITY, f64::max))
        .fold(ground, f64::max);
    let release = Pose::from_parts(nalgebra::Translation3::new(c.x, c.y, under - bottom + 0.03), *r);
    settle(stone, &release, &Terrain::Flat { height: ground }, placed, p)
}

/// How far the wall as built may move a stone's desired pose before the stone is given up.
#[derive(Debug, Clone, PartialEq)]
pub struct AsBuiltParams {
    /// Differences below this are the plan's own, m (0.02: a planned pose released again
    /// settles within about a centimetre and a degree of itself) …
    pub keep_distance: f64,
    /// … and this, rad (2°).
    pub keep_angle: f64,
    /// Largest shift of the desired pose, m (0.25) …
    pub max_distance: f64,
    /// … and turn, rad (20°).
    pub max_angle: f64,
    /// The release errors its seat must forgive ([`ReleaseErrors::STANDS`]).
    pub release: ReleaseErrors,
    /// The errors a seat found so is then asked to forgive, and how far it may be moved to one
    /// that does (`None`: not asked). The set-down leaves a stone a centimetre or two off
    /// its seat, and on the wall as built a seat that stands only where it is tipped its
    /// stone when let go that far off: seed 1's `b004`, let go 18 mm off a seat that
    /// stood, turned 9° and was left in the wall. Where no seat nearby forgives them, the seat
    /// found stands.
    pub forgive: Option<(ReleaseErrors, f64)>,
    /// Settling.
    pub settle: SettleParams,
}

impl Default for AsBuiltParams {
    fn default() -> Self {
        AsBuiltParams {
            keep_distance: 0.02,
            keep_angle: 2f64.to_radians(),
            max_distance: 0.25,
            max_angle: 20f64.to_radians(),
            release: ReleaseErrors::STANDS,
            forgive: Some((ReleaseErrors::SET_DOWN, 0.04)),
            settle: SettleParams::default(),
        }
    }
}

/// A desired pose on the wall as built.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AsBuilt {
    /// The plan's pose holds.
    Planned,
    /// The stone rests here instead (the stones under it lie off their plan, or are missing).
    Moved(Pose),
}

/// The desired pose of a plan stone on the wall as it was built: the stone dropped over its
/// planned spot, in its planned orientation, onto the ground and the `built` stones where they
/// were measured. Placements are off by centimetres and some stones are never placed; a pose
/// planned on the ideal wall can float over a gap or sit inside a stone that ended higher, so
/// the plan is re-settled before each stone is fetched. An error when it would rest too far
/// from its plan (it slides off, or falls into a gap).
pub fn as_built(
    stone: &Stone,
    planned: &Pose,
    built: &[(&Stone, Pose)],
    ground: f64,
    p: &AsBuiltParams,
) -> Result<AsBuilt, String> {
    let c = planned.translation.vector;
    let rested = at_rest(built, ground, &p.settle);
    let built = &rested[..];
    // Released from its planned pose, raised as little as frees it from the stones as built.
    let shape = physics::stone_shape(stone.mesh());
    let clear = |pose: &Pose| {
        let at = to_glam_pose(pose);
        built.iter().all(|(o, op)| {
            intersection_test(&at, shape.as_ref(), &to_glam_pose(op), physics::stone_shape(o.mesh()).as_ref())
                .is_ok_and(|i| !i.intersecting)
        }) && stone.mesh().vertices().iter().all(|v| (pose * v).z > ground)
    };
    let release = [0.005, 0.02, 0.05, 0.1, 0.15, 0.2, 0.3]
        .into_iter()
        .map(|h| Pose::translation(0.0, 0.0, h) * planned)
        .find(clear)
        .ok_or("its place on the wall as built is taken (a stone as built sits inside it)")?;
    let settled = settle(stone, &release, &Terrain::Flat { height: ground }, built, &p.settle)
        .map_err(|e| format!("its place on the wall as built is not stable ({e})"))?;
    let d = (settled.pose.translation.vector - c).norm();
    let a = settled.pose.rotation.angle_to(&planned.rotation);
    // Settled on the stones held fixed where they were measured; in the simulator they are
    // free and lie off those poses by centimetres: upper stones kept at such poses fell off
    // in two builds of seed 1 (runs 25, 26). The pose must stand with its neighbours free.
    const ROCKS: &str = "on the wall as built it would rock the stones under it or slide off them";
    if d > p.max_distance || a > p.max_angle {
        return Err(format!(
            "on the wall as built it would rest {:.0} mm and {:.0}° from its plan (the stones under it are not \
             where the plan put them)",
            d * 1e3,
            a.to_degrees()
        ));
    }
    // A stone on the ground stands alone (see `plan_wall`); the first on an empty site as
    // the plan checked it.
    let lowest = |pose: &Pose| stone.lowest_at(pose);
    let on = |pose: &Pose| if lowest(pose) < ground + 0.05 { &[][..] } else { built };
    // Where no stone as built comes within 2 cm of it, the wall as built changes nothing the
    // plan's test of the seat saw: that test stands. (Seed 1's second ground stone, which the
    // plan had passed, failed the test again at fetch time with nothing within a metre of it:
    // a seat near the edge of the test, whose outcome the pose's last digits can flip. It was
    // given up, and with it every stone planned over it.)
    let gaps: Vec<f64> = built.iter().map(|(o, op)| crate::physics::gap(stone, planned, o, op)).collect();
    let untouched = gaps.iter().all(|g| *g > 0.02);
    tracing::debug!(
        stone = stone.id().as_str(),
        gaps_mm = ?gaps.iter().map(|g| (g * 1e3).round()).collect::<Vec<_>>(),
        settled_mm = (d * 1e3).round(),
        settled_deg = a.to_degrees(),
        "as built: the plan pose's gap to each stone as built, and where it settles released there"
    );
    if d <= p.keep_distance && a <= p.keep_angle && untouched {
        return Ok(AsBuilt::Planned);
    }
    // The plan's own pose; the plan's orientation where settling put the stone (the stones
    // under it lie lower or aside: it follows them); settling's own rest: the first whose rest
    // with its neighbours free is a seat near the plan.
    let shifted = Pose::from_parts(settled.pose.translation, planned.rotation);
    let near_plan = |rest: &Pose| {
        let (d, a) = ((rest.translation.vector - c).norm(), rest.rotation.angle_to(&planned.rotation));
        if d <= p.keep_distance && a <= p.keep_angle {
            Some(AsBuilt::Planned)
        } else {
            (d <= p.max_distance && a <= p.max_angle).then_some(AsBuilt::Moved(*rest))
        }
    };
    for from in [*planned, shifted, settled.pose] {
        let Some(rest) = rest_on_wall(stone, &from, on(&from), ground, &p.release, &p.settle) else { continue };
        let Some(found) = near_plan(&rest) else { continue };
        let Some((errors, reach)) = p.forgive else { return Ok(found) };
        let seat = match found {
            AsBuilt::Planned => *planned,
            AsBuilt::Moved(pose) => pose,
        };
        // The seat, then the seat shifted each of four ways across the floor, for a rest that
        // forgives the set-down's errors; the seat found where none does.
        let ways = [Vector::zeros(), Vector::x(), -Vector::x(), Vector::y(), -Vector::y()];
        let forgiven = ways.iter().find_map(|w| {
            let from = Pose::translation(w.x * reach, w.y * reach, 0.0) * seat;
            let rest = rest_on_wall(stone, &from, on(&from), ground, &errors, &p.settle)?;
            near_plan(&rest)
        });
        if forgiven.is_none() {
            tracing::debug!(stone = stone.id().as_str(), "no seat near it on the wall as built forgives the set-down");
        }
        return Ok(forgiven.unwrap_or(found));
    }
    Err(ROCKS.to_string())
}

/// The `built` stones where they come to rest, released together, free, from where they were
/// measured (damped as settling is, 2 s). A scan measures a stone within a centimetre or two
/// of where it lies: one measured floating drops when released and one measured in the ground
/// jumps out of it, and either, taken as measured, made every seat above it fail the test that
/// the stones under a new one stand (seed 2: all three upper stones given up over a ground
/// course placed within 4 cm). Poses that cannot be simulated are kept as measured.
fn at_rest<'a>(built: &[(&'a Stone, Pose)], ground: f64, p: &SettleParams) -> Vec<(&'a Stone, Pose)> {
    let damped = SettleParams { confirm: None, ..p.clone() };
    match released(built, &[], &Terrain::Flat { height: ground }, 2.0, &damped) {
        Ok(poses) => built.iter().zip(poses).map(|((s, _), pose)| (*s, pose)).collect(),
        Err(_) => built.to_vec(),
    }
}

/// A new desired pose for a stone whose planned place the wall as built no longer offers (a
/// stone under it was never placed, or lies elsewhere): the stone, in its planned orientation
/// in the one it lies in now (`current`, when known: a rest on flat ground, so a seat
/// where a ground stone is missing, and one it needs no turning over for) and lying flat (its
/// shortest axis up: the steadiest on the ground), each also turned by
/// eighths of a turn about the vertical, dropped over spots every `step` metres along
/// the footprint onto the ground and the `built` stones; of the spots where it comes to rest on
/// the centre line without sliding far, the lowest (the wall fills up course by course), then
/// the nearest to its planned place, the first whose rest on the wall is a seat (that rest),
/// forgiving `p.release`. An error when none is.
pub fn replan_on(
    stone: &Stone,
    planned: &Pose,
    built: &[(&Stone, Pose)],
    fp: &Footprint,
    current: Option<&Pose>,
    ground: f64,
    p: &WallParams,
) -> Result<Pose, String> {
    let along = Vector::new(fp.heading.cos(), fp.heading.sin(), 0.0);
    let origin = Vector::new(fp.start[0], fp.start[1], 0.0);
    let rested = at_rest(built, ground, &p.settle);
    let built = &rested[..];
    let step = 0.15;
    let n = (fp.length / step).floor() as usize;
    let planned_u = (planned.translation.vector - origin).dot(&along);
    // Each try: the orientation's index, the orientation, the spot along the wall.
    let mut tries: Vec<(usize, Rotation, f64)> = Vec::new();
    let bases = [Some(planned.rotation), current.map(|c| c.rotation), Some(lying_flat(stone, fp.heading))];
    let bases: Vec<Rotation> = bases.into_iter().flatten().collect();
    let (last_resort, orientations) = (bases.len() - 1, bases.len() * 4);
    let turned = bases.into_iter().flat_map(|b| [0.0, 1.0, 2.0, 3.0].map(|k| (b, k * std::f64::consts::FRAC_PI_4)));
    for (i, (base, turn)) in turned.enumerate() {
        let r = Rotation::from_axis_angle(&Vector::z_axis(), turn) * base;
        let (lo, hi) = range_along(stone, &r, &along);
        tries.extend(
            (0..=n).map(|k| k as f64 * step).filter(|u| u + lo >= 0.0 && u + hi <= fp.length).map(|u| (i, r, u)),
        );
    }
    // The drops are independent: one core each.
    let dropped = crate::parallel::par_chunks(tries.len(), 1, |range| {
        range
            .filter_map(|i| {
                let (o, r, u) = &tries[i];
                let settled = drop_onto(stone, r, &(origin + along * *u), built, ground, &p.settle).ok()?;
                let line = on_line(stone, &settled.pose, &origin, &along);
                let inside = line.span.0 >= -0.05 && line.span.1 <= fp.length + 0.05;
                (line.offset <= p.max_offset && settled.travel <= 0.5 && inside).then_some(Spot {
                    height: settled.pose.translation.z,
                    from_plan: (line.u - planned_u).abs(),
                    orientation: *o,
                    last_resort: *o / 4 == last_resort,
                    pose: settled.pose,
                })
            })
            .collect::<Vec<_>>()
    });
    let mut spots: Vec<Spot> = dropped.into_iter().flatten().collect();
    // Lying flat only where no other orientation stands (it is the lowest, but mostly one the
    // stone must be turned over for, and a flip costs more than any spot: lying flat first,
    // seeds 1–12 moved 42 stones to the flipping zone, not 25, and placed 56, not 61). Then
    // the lowest (within 5 cm), then the nearest its plan; of the first 36, one that stands
    // with its neighbours free (see `as_built`). An orientation whose rests rock fails at
    // every spot alike (seed 4's `b006` rolled on the ground at all twelve spots tried, in one
    // orientation): after three failures its other spots are passed over.
    let better = |a: &Spot, b: &Spot| {
        (!a.last_resort && b.last_resort)
            || (a.last_resort == b.last_resort
                && (a.height < b.height - 0.05 || (a.height < b.height + 0.05 && a.from_plan < b.from_plan)))
    };
    let mut failures = vec![0usize; orientations];
    let mut fallback = None;
    for _ in 0..36 {
        spots.retain(|s| failures[s.orientation] < 3);
        let Some(k) = (0..spots.len()).reduce(|b, k| if better(&spots[k], &spots[b]) { k } else { b }) else { break };
        let spot = spots.swap_remove(k);
        let settled = settled_on_wall(stone, &spot.pose, built, ground, &p.settle);
        let forgives = |e: &ReleaseErrors| {
            settled.as_ref().is_some_and(|(rest, wall)| wall.forgives(stone, rest, ground, e, &p.settle))
        };
        let ok = forgives(&p.release);
        tracing::debug!(stone = stone.id().as_str(), at = ?spot.pose.translation.vector, orientation = spot.orientation, settled = settled.is_some(), ok, "re-planned spot stands?");
        if ok {
            return Ok(settled.map_or(spot.pose, |(rest, _)| rest));
        }
        if fallback.is_none() && p.fallback.as_ref().is_some_and(forgives) {
            fallback = settled.map(|(rest, _)| rest);
        }
        failures[spot.orientation] += 1;
    }
    fallback.ok_or_else(|| "no spot in the footprint where it rests and stands on the wall as built".into())
}

/// A rest of a stone dropped over the footprint, found by [`replan_on`].
struct Spot {
    /// Height of its centre, m.
    height: f64,
    /// Distance along the wall from its planned place, m.
    from_plan: f64,
    /// Which orientation it was dropped in …
    orientation: usize,
    /// … and whether that is lying flat, tried where no other stands.
    last_resort: bool,
    pose: Pose,
}

/// The stone's orientation in the wall.
fn orientation(stone: &Stone, current: Option<&Pose>, yaw: f64, prefer_current: bool) -> Rotation {
    match current {
        Some(pose) if prefer_current => {
            // Keep the up-direction: turn about world z so the longest horizontal extent runs
            // along the wall.
            let r = pose.rotation;
            let best = (0..12)
                .map(|k| k as f64 * std::f64::consts::PI / 12.0)
                .map(|a| Rotation::from_axis_angle(&Vector::z_axis(), a) * r)
                .max_by(|a, b| {
                    let ext = |q: &Rotation| {
                        let (lo, hi) = range_along(stone, q, &Vector::x());
                        hi - lo
                    };
                    ext(a).total_cmp(&ext(b))
                })
                .unwrap_or(r);
            Rotation::from_axis_angle(&Vector::z_axis(), yaw) * best
        }
        _ => lying_flat(stone, yaw),
    }
}

/// The range of the rotated stone's vertices along `dir`.
fn range_along(stone: &Stone, r: &Rotation, dir: &Vector) -> (f64, f64) {
    stone.mesh().vertices().iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        let x = (r * v).coords.dot(dir);
        (lo.min(x), hi.max(x))
    })
}

/// The unit vector of a heading.
pub fn heading_vector(heading: f64) -> UnitVector {
    UnitVector::new_normalize(Vector::new(heading.cos(), heading.sin(), 0.0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use cairn_drivers::stone::procedural::{BoulderParams, boulder};

    /// Seed 1's `b003` on the ground seat its plan gave it when the tilts were about the two
    /// world axes alone: tilted 1–3° about some of the axes between, it rolls 7–8 cm and 10°
    /// off, and the build left it so every time. Shifted by 10 µm, the seat failed that test
    /// too: a rounded underside makes the verdict a coin toss unless many ways are tried.
    #[test]
    fn a_seat_that_a_tilt_between_the_axes_rolls_off_does_not_stand() {
        let stone = boulder("b003".parse().unwrap(), 11_004_592_982_271_133_285, &BoulderParams::default()).unwrap();
        let q = nalgebra::Quaternion::new(
            0.441_202_136_029_752_2,
            -0.178_053_442_399_416_6,
            -0.295_344_364_004_281_5,
            0.828_498_251_937_448_5,
        );
        let seat = Pose::from_parts(
            nalgebra::Translation3::new(5.469_681_739_807_129, 0.669_029_176_235_199, 0.394_033_133_983_612_06),
            nalgebra::UnitQuaternion::from_quaternion(q),
        );
        let p = SettleParams::default();
        for dx in [0.0, 1e-5, 2e-5] {
            let at = Pose::translation(dx, 0.0, 0.0) * seat;
            assert!(!stands(&stone, &at, &[], 0.0, &ReleaseErrors::SET_DOWN, &p), "shifted {dx} m");
        }
    }

    #[test]
    fn a_stone_that_rocks_the_free_boulder_under_it_does_not_stand() {
        let p = SettleParams::default();
        let top = slab("t", [1.0, 0.8, 0.3]);
        // Centred on a broad block: it stands.
        let broad = slab("b", [1.2, 1.2, 0.5]);
        assert!(stands(
            &top,
            &Pose::translation(0.0, 0.0, 0.65),
            &[(&broad, Pose::translation(0.0, 0.0, 0.25))],
            0.0,
            &ReleaseErrors::SET_DOWN,
            &p
        ));
        // Seated off the top of a rounded boulder (a rest with the boulder held, as the seats
        // are found): some such seats rock the boulder once it is free.
        let (mut seats, mut rocking) = (0, 0);
        for seed in 1..=6u64 {
            let (base, base_pose) = boulder_at_rest(seed, &p);
            for off in [0.1, 0.25] {
                let c = base_pose.translation.vector + Vector::x() * off;
                let Ok(seat) = drop_onto(&top, &Rotation::identity(), &c, &[(&base, base_pose)], 0.0, &p) else {
                    continue;
                };
                if top.lowest_at(&seat.pose) < 0.15 {
                    continue; // slid off onto the ground
                }
                seats += 1;
                rocking +=
                    usize::from(!stands(&top, &seat.pose, &[(&base, base_pose)], 0.0, &ReleaseErrors::SET_DOWN, &p));
            }
        }
        eprintln!("{rocking} of {seats} seats rock their boulder");
        assert!(seats >= 2 && rocking >= 1, "{rocking} of {seats} seats rock their boulder");
    }

    #[test]
    fn a_seat_forgives_the_set_down_only_where_it_does_with_the_boulders_under_it_free() {
        let top = slab("t", [1.0, 0.8, 0.3]);
        let p = SettleParams::default();
        // Seats off the top of rounded boulders that rest with the boulder free: some forgive
        // the set-down's errors with the boulder held and not with it free to rock.
        let (mut seats, mut held_only) = (0, 0);
        for seed in 1..=12u64 {
            let (base, base_pose) = boulder_at_rest(seed, &p);
            for off in [Vector::zeros(), Vector::x() * 0.15, Vector::y() * 0.15, Vector::x() * 0.3] {
                let c = base_pose.translation.vector + off;
                let Ok(seat) = drop_onto(&top, &Rotation::identity(), &c, &[(&base, base_pose)], 0.0, &p) else {
                    continue;
                };
                let Some((rest, wall)) = settled_on_wall(&top, &seat.pose, &[(&base, base_pose)], 0.0, &p) else {
                    continue;
                };
                if top.lowest_at(&rest) < 0.15 || wall.free.is_empty() {
                    continue; // slid off onto the ground
                }
                seats += 1;
                let held: Vec<_> = wall.free.iter().chain(&wall.fixed).copied().collect();
                let e = ReleaseErrors::SET_DOWN;
                if forgiving(&top, &rest, &held, 0.0, &e, &p) && !wall.forgives(&top, &rest, 0.0, &e, &p) {
                    held_only += 1;
                }
            }
        }
        eprintln!("{held_only} of {seats} seats forgive only with their boulder held");
        assert!(seats >= 2 && held_only >= 1, "{held_only} of {seats} seats forgive only with their boulder held");
    }

    #[test]
    fn a_seat_forgives_the_set_down_where_it_is_broad_and_not_where_it_balances() {
        let p = SettleParams::default();
        let top = slab("t", [1.0, 0.8, 0.3]);
        // Flat on the ground.
        assert!(forgiving(&top, &Pose::translation(0.0, 0.0, 0.15), &[], 0.0, &ReleaseErrors::SET_DOWN, &p));
        // Balanced across a ridge: a block turned 45° about the wall's axis, its edge up.
        let ridge = slab("r", [1.2, 0.5, 0.5]);
        let turned = Rotation::from_axis_angle(&Vector::x_axis(), std::f64::consts::FRAC_PI_4);
        let edge = 0.25 * std::f64::consts::SQRT_2;
        let ridge_pose = Pose::from_parts(nalgebra::Translation3::new(0.0, 0.0, edge), turned);
        let on_ridge = Pose::translation(0.0, 0.0, 2.0 * edge + 0.15);
        assert!(!forgiving(&top, &on_ridge, &[(&ridge, ridge_pose)], 0.0, &ReleaseErrors::SET_DOWN, &p));
    }

    /// `n` boulders, each at rest where it fell on flat ground from 1.5 m, turned some way:
    /// as they lie in a dump.
    fn dumped(n: usize) -> Vec<(Stone, Option<Pose>)> {
        let terrain = Terrain::Flat { height: 0.0 };
        let mut st = stones(n);
        for (k, s) in st.iter_mut().enumerate() {
            let tilt = Rotation::from_euler_angles(0.4 + k as f64, -0.3, 1.0);
            let release = Pose::from_parts(nalgebra::Translation3::new(0.0, 0.0, 1.5), tilt);
            s.1 = Some(settle(&s.0, &release, &terrain, &[], &SettleParams::default()).unwrap().pose);
        }
        st
    }

    fn stones(n: usize) -> Vec<(Stone, Option<Pose>)> {
        (0..n)
            .map(|i| {
                (boulder(format!("s{i}").parse().unwrap(), 100 + i as u64, &BoulderParams::default()).unwrap(), None)
            })
            .collect()
    }

    #[test]
    fn a_course_is_at_rest_in_order_and_inside_the_footprint() {
        let fp = Footprint {
            start: [6.0, -3.0],
            heading: std::f64::consts::FRAC_PI_2,
            length: 6.0,
            courses: 2,
            ground: 0.0,
        };
        // As they lie in a dump, each kept the way up it lies (as `cairn plan-wall` plans).
        let st = dumped(5);
        let w = plan_wall(&st, &fp, &WallParams { prefer_current: true, ..WallParams::default() }).unwrap();
        assert!(w.plan.stones.len() >= 4, "{:?}", w.left_out);
        let mut last_y = f64::NEG_INFINITY;
        for (ps, c) in w.plan.stones.iter().zip(&w.course) {
            let t = ps.t_world_stone();
            assert!((t.translation.x - 6.0).abs() < 0.4);
            if *c == 0 {
                assert!(t.translation.y > last_y, "course order");
                last_y = t.translation.y;
            }
        }
        // Each planned pose is at rest: released there again (with the others fixed), it stays.
        let all: Vec<(&Stone, Pose)> = w
            .plan
            .stones
            .iter()
            .map(|ps| (&st.iter().find(|s| s.0.id() == &ps.id.value).unwrap().0, ps.t_world_stone()))
            .collect();
        let terrain = Terrain::Flat { height: 0.0 };
        for (i, (s, pose)) in all.iter().enumerate() {
            let others: Vec<(&Stone, Pose)> =
                all.iter().enumerate().filter(|(j, _)| *j != i).map(|(_, o)| (o.0, o.1)).collect();
            let again = settle(s, pose, &terrain, &others, &SettleParams::default()).unwrap();
            assert!(again.travel < 0.03, "{} moved {:.3} m", s.id().as_str(), again.travel);
        }
    }

    #[test]
    fn prefer_current_keeps_the_up_direction() {
        let fp = Footprint {
            start: [6.0, -3.0],
            heading: std::f64::consts::FRAC_PI_2,
            length: 8.0,
            courses: 1,
            ground: 0.0,
        };
        // Each stone at rest on the ground in some tilted orientation, as in a dump.
        let st = dumped(4);
        let p = WallParams { prefer_current: true, ..Default::default() };
        let w = plan_wall(&st, &fp, &p).unwrap();
        assert!(w.plan.stones.len() >= 3, "{:?}", w.left_out);
        // Kept, where the rest it lies in forgives a set-down's errors (else it is planned
        // lying flat, as a stone with no seat so is).
        let mut kept = 0;
        for ps in &w.plan.stones {
            let (stone, current) = st.iter().find(|s| s.0.id() == &ps.id.value).unwrap();
            let up_now = current.unwrap().rotation.inverse() * Vector::z();
            let up_wall = ps.t_world_stone().rotation.inverse() * Vector::z();
            if forgiving(stone, &current.unwrap(), &[], 0.0, &p.release, &p.settle) {
                assert!(up_now.dot(&up_wall) > 0.98, "{up_now} vs {up_wall}");
                kept += 1;
            }
        }
        assert!(kept >= 1, "no stone's current rest forgives a set-down");
    }

    #[test]
    fn a_replanned_seat_keeps_the_planned_up_direction_where_it_stands() {
        // A slab planned on its long edge (0.5 m up): lying flat (0.3 m up) it would rest
        // lower, but that is a stone turned over; on an empty footprint its own edge stands.
        let slab = slab("e", [1.0, 0.3, 0.5]);
        let fp = short_footprint();
        let planned = Pose::from_parts(
            nalgebra::Translation3::new(6.0, -1.0, 1.0),
            Rotation::from_axis_angle(&Vector::z_axis(), fp.heading),
        );
        let wp = WallParams { release: ReleaseErrors::STANDS, ..WallParams::default() };
        let new = replan_on(&slab, &planned, &[], &fp, None, 0.0, &wp).unwrap();
        let up = new.rotation.inverse() * Vector::z();
        assert!(up.z.abs() > 0.99, "the slab's own up-direction is kept: {up:?}");
        assert!((new.translation.z - 0.25).abs() < 0.02, "{new:?}");
    }

    #[test]
    fn where_no_seat_forgives_the_release_errors_the_replan_takes_one_that_forgives_the_fallback() {
        // No seat forgives a release turned a quarter turn (the box then lies on another
        // side); a box on the empty footprint forgives the plan's test of a seat.
        let block = slab("f", [0.8, 0.5, 0.4]);
        let fp = short_footprint();
        let planned = Pose::from_parts(
            nalgebra::Translation3::new(6.0, -1.0, 0.2),
            Rotation::from_axis_angle(&Vector::z_axis(), fp.heading),
        );
        let never = ReleaseErrors { tilt: std::f64::consts::FRAC_PI_2, shift: 0.0, as_simulated: false };
        let strict = WallParams { release: never, ..WallParams::default() };
        assert!(replan_on(&block, &planned, &[], &fp, None, 0.0, &strict).is_err());
        let with_fallback = WallParams { fallback: Some(ReleaseErrors::STANDS), ..strict.clone() };
        let seat = replan_on(&block, &planned, &[], &fp, None, 0.0, &with_fallback).unwrap();
        assert!(forgiving(&block, &seat, &[], 0.0, &ReleaseErrors::STANDS, &strict.settle));
        assert!((seat.translation.z - 0.2).abs() < 0.02, "on the ground, lying flat as planned: {seat:?}");
    }

    /// A granite box of `size` (m).
    fn slab(name: &str, size: [f64; 3]) -> Stone {
        Stone::from_mesh(name.parse().unwrap(), cairn_drivers::mesh::box_mesh(size), 2700.0).unwrap().0
    }

    /// Boulder `seed`, dropped from 2 cm onto flat ground at the origin, where it rests.
    fn boulder_at_rest(seed: u64, p: &SettleParams) -> (Stone, Pose) {
        let base = boulder(format!("r{seed}").parse().unwrap(), seed, &BoulderParams::default()).unwrap();
        let low = base.mesh().vertices().iter().map(|v| v.z).fold(f64::INFINITY, f64::min);
        let flat = Terrain::Flat { height: 0.0 };
        let pose = settle(&base, &Pose::translation(0.0, 0.0, 0.02 - low), &flat, &[], p).unwrap().pose;
        (base, pose)
    }

    /// A 3 m footprint of two courses.
    fn short_footprint() -> Footprint {
        Footprint { start: [6.0, -2.0], heading: std::f64::consts::FRAC_PI_2, length: 3.0, courses: 2, ground: 0.0 }
    }

    /// The plan holds on the wall as built, or moves to a seat near it: within the reach of
    /// the move to a seat that forgives the set-down (4 cm) and the 3 cm a rest on the wall
    /// may lie from where it was let go, and 5° (a seat can have two rests a few degrees
    /// apart; one measured 1.8 cm, 2.9°). Whether a seat forgives the set-down with the stones
    /// under it free to rock turns on millimetres: on the wall as planned, released once more,
    /// the planned seat of one test stone did not, and it moved 5.5 cm to one that did.
    fn assert_holds(found: Result<AsBuilt, String>, planned: &Pose) {
        match found {
            Ok(AsBuilt::Planned) => {}
            Ok(AsBuilt::Moved(m)) => {
                let (d, a) = (
                    (m.translation.vector - planned.translation.vector).norm(),
                    m.rotation.angle_to(&planned.rotation),
                );
                assert!(d < 0.07 && a < 5f64.to_radians(), "moved {d:.3} m, {:.1}°", a.to_degrees());
            }
            Err(e) => panic!("{e}"),
        }
    }

    #[test]
    fn the_plan_holds_on_a_wall_built_as_planned_and_moves_over_a_gap() {
        let fp = short_footprint();
        let st = dumped(7);
        let w = plan_wall(&st, &fp, &WallParams { prefer_current: true, ..WallParams::default() }).unwrap();
        let upper = w.course.iter().position(|c| *c == 1).expect("a stone in the second course");
        let stone_of = |k: usize| &st.iter().find(|s| s.0.id() == &w.plan.stones[k].id.value).unwrap().0;
        let built: Vec<(&Stone, Pose)> = (0..upper).map(|k| (stone_of(k), w.plan.stones[k].t_world_stone())).collect();
        let planned = w.plan.stones[upper].t_world_stone();
        let p = AsBuiltParams::default();
        assert_holds(as_built(stone_of(upper), &planned, &built, 0.0, &p), &planned);
        // Without the stones under it, it would fall to the ground: not its place any more.
        let under: Vec<usize> = (0..upper)
            .filter(|k| {
                (w.plan.stones[*k].t_world_stone().translation.vector - planned.translation.vector).xy().norm() < 1.2
            })
            .collect();
        assert!(!under.is_empty());
        let rest: Vec<(&Stone, Pose)> =
            built.iter().enumerate().filter(|(k, _)| !under.contains(k)).map(|(_, b)| *b).collect();
        match as_built(stone_of(upper), &planned, &rest, 0.0, &p) {
            Ok(AsBuilt::Planned) => panic!("the plan cannot hold over a gap"),
            Ok(AsBuilt::Moved(pose)) => assert!(pose.translation.z < planned.translation.z - 0.01),
            Err(e) => assert!(e.contains("from its plan") || e.contains("not stable"), "{e}"),
        }
        // A new place on the wall as built: at rest, on the footprint's line, inside it, and
        // standing with its neighbours free — or none. (Over this gap the spots on the
        // remaining stones, each at rest on them held fixed, all roll off them once free.)
        let wp = WallParams::default();
        let stands_only = WallParams { release: ReleaseErrors::STANDS, ..wp.clone() };
        let fits = |new: &Pose, on: &[(&Stone, Pose)]| {
            let d = new.translation.vector - Vector::new(6.0, -2.0, 0.0);
            assert!(d.x.abs() <= wp.max_offset && d.y > -0.05 && d.y < fp.length + 0.05, "{new:?}");
            let again = settle(stone_of(upper), new, &Terrain::Flat { height: 0.0 }, on, &SettleParams::default());
            assert!(again.unwrap().travel < 0.03);
            assert!(stands(stone_of(upper), new, on, 0.0, &ReleaseErrors::STANDS, &wp.settle));
        };
        match replan_on(stone_of(upper), &planned, &rest, &fp, None, 0.0, &stands_only) {
            Ok(new) => fits(&new, &rest),
            Err(e) => assert!(e.contains("stands"), "{e}"),
        }
        // On an empty footprint it finds the ground.
        let new = replan_on(stone_of(upper), &planned, &[], &fp, None, 0.0, &stands_only).unwrap();
        fits(&new, &[]);
        assert!(new.translation.z < planned.translation.z - 0.2, "{new:?}");
        // Built 5 cm lower than planned, the stone above follows them down.
        let lower: Vec<(&Stone, Pose)> =
            built.iter().map(|(s, pose)| (*s, Pose::translation(0.0, 0.0, -0.05) * pose)).collect();
        match as_built(stone_of(upper), &planned, &lower, -0.05, &p) {
            Ok(AsBuilt::Moved(pose)) => {
                assert!((pose.translation.z - (planned.translation.z - 0.05)).abs() < 0.02, "{pose:?}")
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn the_plan_holds_on_a_wall_measured_a_centimetre_off() {
        let fp = short_footprint();
        let st = stones(5);
        let w = plan_wall(&st, &fp, &WallParams::default()).unwrap();
        let stone_of = |k: usize| &st.iter().find(|s| s.0.id() == &w.plan.stones[k].id.value).unwrap().0;
        let p = AsBuiltParams::default();
        for upper in (0..w.plan.stones.len()).filter(|k| w.course[*k] == 1) {
            // Each stone under it measured as a scan finds it: a centimetre or so up or aside,
            // a degree turned.
            let built: Vec<(&Stone, Pose)> = (0..upper)
                .map(|k| {
                    let off = [
                        Pose::translation(0.0, 0.0, 0.012),
                        Pose::translation(0.01, 0.0, 0.004),
                        Pose::translation(0.0, -0.01, -0.003),
                    ][k % 3];
                    let turn = Pose::from_parts(
                        Default::default(),
                        Rotation::from_axis_angle(&Vector::x_axis(), 1f64.to_radians()),
                    );
                    let planned = w.plan.stones[k].t_world_stone();
                    let c = Pose::translation(planned.translation.x, planned.translation.y, planned.translation.z);
                    (stone_of(k), off * c * turn * c.inverse() * planned)
                })
                .collect();
            let planned = w.plan.stones[upper].t_world_stone();
            assert_holds(as_built(stone_of(upper), &planned, &built, 0.0, &p), &planned);
        }
    }

    #[test]
    fn a_seat_on_the_wall_as_built_that_stands_only_where_it_is_moves_to_one_that_forgives_the_set_down() {
        // A block on the ground, its edge at x = 0.5; a 0.4 m cube on it, its centre of mass
        // 5 cm inside that edge: it stands (6 mm nearer the edge it does not), but not let go
        // 2 cm further out or tilted 3°.
        let (block, cube) = (slab("l", [1.0, 1.0, 0.3]), slab("u", [0.4, 0.4, 0.4]));
        let built = [(&block, Pose::translation(0.0, 0.0, 0.15))];
        let planned = Pose::translation(0.45, 0.0, 0.5);
        let stands_only = AsBuiltParams { forgive: None, ..AsBuiltParams::default() };
        assert_eq!(as_built(&cube, &planned, &built, 0.0, &stands_only), Ok(AsBuilt::Planned));
        let p = AsBuiltParams::default();
        let reach = p.forgive.unwrap().1;
        match as_built(&cube, &planned, &built, 0.0, &p) {
            // Moved inwards, off the edge, by the reach.
            Ok(AsBuilt::Moved(seat)) => {
                let d = seat.translation.vector - planned.translation.vector;
                assert!((d.x + reach).abs() < 0.01 && d.y.abs() < 0.01 && d.z.abs() < 0.01, "{d:?}");
                assert!(forgiving(&cube, &seat, &built, 0.0, &ReleaseErrors::SET_DOWN, &p.settle));
            }
            other => panic!("{other:?}"),
        }
        assert!(!forgiving(&cube, &planned, &built, 0.0, &ReleaseErrors::SET_DOWN, &p.settle));
    }

    #[test]
    fn a_bad_footprint_is_refused() {
        let fp = Footprint { start: [0.0, 0.0], heading: 0.0, length: -1.0, courses: 1, ground: 0.0 };
        assert!(plan_wall(&stones(1), &fp, &WallParams::default()).is_err());
    }
}
