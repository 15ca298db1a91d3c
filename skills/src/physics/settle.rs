//! Settling: a stone's mesh released in a rapier world onto the ground (flat or a height
//! field) and optionally onto other stones held fixed, stepped until rapier puts it to sleep.
//! The reorientation planner settles stones into intermediate poses with it; the wall planner
//! settles each course's stones. Colliders come from `cairn_drivers::physics`, the simulator's
//! own, so a pose found here is one the simulator keeps.

use cairn_drivers::format::scenario::Terrain;
use cairn_drivers::geometry::Pose;
use cairn_drivers::geometry::convert::{from_glam_pose, to_glam_pose};
use cairn_drivers::physics;
use cairn_drivers::stone::Stone;
use rapier3d::prelude::*;

/// Settling settings.
#[derive(Debug, Clone, PartialEq)]
pub struct SettleParams {
    /// Physics step, s (1/240, the simulator's).
    pub dt: f64,
    /// Solver iterations (8).
    pub iterations: usize,
    /// How long the stone must stay still before it counts as settled, s (0.5).
    pub still_for: f64,
    /// Mean speed of its farthest point below which it counts as still, m/s (0.01; rapier's
    /// default 0.05 puts a slowly rolling boulder to sleep).
    pub still_speed: f64,
    /// Give up after this much simulated time, s (20).
    pub max_time: f64,
    /// Friction, stone on ground and stone (the simulator's default).
    pub friction: f64,
    /// Angular and linear damping, 1/s (5, 1): rolling resistance, which rapier lacks — a
    /// rounded boulder on flat ground otherwise rocks for tens of seconds. A rest pose is a
    /// rest pose whatever the damping: the tests re-release settled stones without it.
    pub damping: (f64, f64),
    /// Angular and linear damping of a second release from the rest found (the simulator's
    /// rolling resistance while a stone rests: (1, 0)), settled until it stays; `None` skips
    /// it. Heavy damping slows a stone that is toppling off a seat enough to pass for still:
    /// two placements of the build tipped over in the simulator from seats found so.
    pub confirm: Option<(f64, f64)>,
    /// With `confirm`, how many releases at most to find a rest that stays (0: the rest after
    /// one). With N > 0, the rest returned is one from which the confirming release moves the
    /// stone by less than a still window allows (`still_speed` × `still_for`, at its farthest
    /// point); a release that moves it more is followed by another from where it stopped, and
    /// a stone still moving after N has not settled. A stone alone balanced near a tipping
    /// point may roll on by a centimetre or two when let go once more (seed 52 of
    /// `tests/reorient.rs`: 15 mm and 2°); a stone among others jolts by a few millimetres at
    /// every release, so the wall planner, which tests its seats by releases of its own,
    /// keeps 0.
    pub quiet_releases: usize,
}

impl Default for SettleParams {
    fn default() -> Self {
        SettleParams {
            dt: 1.0 / 240.0,
            iterations: 8,
            still_for: 0.5,
            still_speed: 0.01,
            max_time: 20.0,
            friction: f64::from(physics::STONE_FRICTION),
            damping: (5.0, 1.0),
            confirm: Some((1.0, 0.0)),
            quiet_releases: 0,
        }
    }
}

/// Where the stone came to rest.
#[derive(Debug, Clone, PartialEq)]
pub struct Settled {
    /// `T_world_stone` at rest.
    pub pose: Pose,
    /// Simulated time until asleep, s.
    pub time: f64,
    /// How far its centre moved from the release pose, m.
    pub travel: f64,
}

/// Why settling failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SettleError {
    /// The ground cannot be built.
    #[error("ground: {0}")]
    Ground(String),
    /// A pose or setting is not usable.
    #[error("{0}")]
    Invalid(String),
    /// Still moving when time ran out.
    #[error("the stone was still moving after {0:.1} s")]
    NotSettled(f64),
    /// It fell off the ground (below it by more than its size).
    #[error("the stone fell below the ground")]
    Fell,
}

/// Drops `stone` from `release` onto `terrain` among `fixed` stones (held where they are),
/// and steps until it sleeps; then, with `p.confirm`, releases it again from there with that
/// damping until it stays.
pub fn settle(
    stone: &Stone,
    release: &Pose,
    terrain: &Terrain,
    fixed: &[(&Stone, Pose)],
    p: &SettleParams,
) -> Result<Settled, SettleError> {
    let first = settle_once(stone, release, terrain, fixed, p)?;
    let Some(damping) = p.confirm else { return Ok(first) };
    let confirm = SettleParams { damping, confirm: None, ..p.clone() };
    if p.quiet_releases == 0 {
        let again = settle_once(stone, &first.pose, terrain, fixed, &confirm)?;
        return Ok(Settled {
            pose: again.pose,
            time: first.time + again.time,
            travel: (again.pose.translation.vector - release.translation.vector).norm(),
        });
    }
    let reach = farthest(stone);
    let (mut pose, mut time) = (first.pose, first.time);
    for _ in 0..p.quiet_releases {
        let again = settle_once(stone, &pose, terrain, fixed, &confirm)?;
        let moved = (again.pose.translation.vector - pose.translation.vector).norm()
            + again.pose.rotation.angle_to(&pose.rotation) * reach;
        time += again.time;
        if moved < p.still_speed * p.still_for.max(p.dt) {
            // The pose the quiet release started from: released from it (the same world, the
            // same steps), the stone stays.
            return Ok(Settled { pose, time, travel: (pose.translation.vector - release.translation.vector).norm() });
        }
        pose = again.pose;
    }
    Err(SettleError::NotSettled(time))
}

/// The distance from the stone's origin (its centre of mass) to its farthest vertex, m.
fn farthest(stone: &Stone) -> f64 {
    stone.mesh().vertices().iter().map(|v| v.coords.norm()).fold(0.0, f64::max)
}

/// Where each of `moving`, released where it is, free, lies after `seconds` among `fixed`
/// stones on `terrain`, damped by `p.confirm` (the simulator's rolling resistance; else
/// `p.damping`): whether a group of stones stands as the simulator will have it, the stones
/// under a new one free to rock as they are there.
pub fn released(
    moving: &[(&Stone, Pose)],
    fixed: &[(&Stone, Pose)],
    terrain: &Terrain,
    seconds: f64,
    p: &SettleParams,
) -> Result<Vec<Pose>, SettleError> {
    if !(p.dt > 0.0 && p.dt.is_finite() && seconds.is_finite() && seconds >= 0.0) {
        return Err(SettleError::Invalid("dt must be positive, the time finite".into()));
    }
    let friction = p.friction as f32;
    let damping = p.confirm.unwrap_or(p.damping);
    let mut w = fixed_world(terrain, fixed, p)?;
    let mut bodies = Vec::new();
    for (s, pose) in moving {
        if !pose.to_homogeneous().iter().all(|v| v.is_finite()) {
            return Err(SettleError::Invalid("a pose is not finite".into()));
        }
        let b = w.insert_body(
            RigidBodyBuilder::dynamic()
                .pose(to_glam_pose(pose))
                .angular_damping(damping.0 as f32)
                .linear_damping(damping.1 as f32),
        );
        w.insert_collider(physics::stone_collider(s).friction(friction), Some(b));
        bodies.push(b);
    }
    for _ in 0..(seconds / p.dt).ceil() as usize {
        w.step();
    }
    Ok(bodies.iter().map(|b| from_glam_pose(w.bodies[*b].position())).collect())
}

/// A rapier world with the ground and the `fixed` stones (held where they are).
fn fixed_world(terrain: &Terrain, fixed: &[(&Stone, Pose)], p: &SettleParams) -> Result<PhysicsWorld, SettleError> {
    let friction = p.friction as f32;
    let mut w = physics::world(p.dt, p.iterations);
    let (gb, gc) = physics::ground(terrain).map_err(SettleError::Ground)?;
    let g = w.insert_body(gb);
    w.insert_collider(gc.friction(friction), Some(g));
    for (s, pose) in fixed {
        let b = w.insert_body(RigidBodyBuilder::fixed().pose(to_glam_pose(pose)));
        w.insert_collider(physics::stone_collider(s).friction(friction), Some(b));
    }
    Ok(w)
}

fn settle_once(
    stone: &Stone,
    release: &Pose,
    terrain: &Terrain,
    fixed: &[(&Stone, Pose)],
    p: &SettleParams,
) -> Result<Settled, SettleError> {
    if !release.to_homogeneous().iter().all(|v| v.is_finite()) {
        return Err(SettleError::Invalid("the release pose is not finite".into()));
    }
    if !(p.dt > 0.0 && p.dt.is_finite() && p.max_time.is_finite() && p.still_for >= 0.0) {
        return Err(SettleError::Invalid("dt must be positive, max_time finite, still_for not negative".into()));
    }
    let friction = p.friction as f32;
    let mut w = fixed_world(terrain, fixed, p)?;
    let body = w.insert_body(
        RigidBodyBuilder::dynamic()
            .pose(to_glam_pose(release))
            .angular_damping(p.damping.0 as f32)
            .linear_damping(p.damping.1 as f32),
    );
    let a = w.bodies[body].activation_mut();
    a.time_until_sleep = p.still_for as f32;
    a.normalized_linear_threshold = p.still_speed as f32;
    w.insert_collider(physics::stone_collider(stone).friction(friction), Some(body));
    let floor = release.translation.vector.z - 10.0 * stone.extents().max().max(0.1);
    let reach = farthest(stone);
    let steps = (p.max_time / p.dt).ceil() as usize;
    let window = ((p.still_for / p.dt).ceil() as usize).max(1);
    let mut window_start = *release;
    for k in 1..=steps {
        w.step();
        let b = &w.bodies[body];
        let pose = from_glam_pose(b.position());
        if pose.translation.vector.z < floor {
            return Err(SettleError::Fell);
        }
        // Still: asleep, or its farthest point moved less than `still_speed` on average over
        // the last window (rapier's solver lets a resting stone creep by a millimetre per
        // second, which keeps it from sleeping at a strict threshold).
        let still = b.is_sleeping()
            || (k % window == 0 && {
                let moved = (pose.translation.vector - window_start.translation.vector).norm()
                    + pose.rotation.angle_to(&window_start.rotation) * reach;
                window_start = pose;
                moved < p.still_speed * window as f64 * p.dt
            });
        if still {
            return Ok(Settled {
                pose,
                time: k as f64 * p.dt,
                travel: (pose.translation.vector - release.translation.vector).norm(),
            });
        }
    }
    Err(SettleError::NotSettled(p.max_time))
}

#[cfg(test)]
mod tests {
    use super::*;
    use cairn_drivers::geometry::Vector;
    use cairn_drivers::stone::procedural::{BoulderParams, boulder};
    use nalgebra::UnitQuaternion;

    fn lowest(stone: &Stone, pose: &Pose) -> f64 {
        stone.lowest_at(pose)
    }

    #[test]
    fn boulders_dropped_in_any_orientation_rest_on_the_ground_and_stay_there() {
        let flat = Terrain::Flat { height: 0.2 };
        for seed in 1..=6u64 {
            let stone = boulder(format!("s{seed}").parse().unwrap(), seed, &BoulderParams::default()).unwrap();
            let r = UnitQuaternion::from_euler_angles(seed as f64, 2.0 * seed as f64, 0.5);
            let mut release = Pose::from_parts(Default::default(), r);
            release.translation.vector.z += 0.2 + 0.05 - lowest(&stone, &release);
            let s = settle(&stone, &release, &flat, &[], &SettleParams::default()).unwrap();
            let low = lowest(&stone, &s.pose);
            assert!((low - 0.2).abs() < 0.02, "seed {seed}: lowest at {low}");
            // Stable: released again from where it rests, it stays.
            let undamped = SettleParams { damping: (0.0, 0.0), confirm: None, ..SettleParams::default() };
            let again = settle(&stone, &s.pose, &flat, &[], &undamped).unwrap();
            let moved = (again.pose.translation.vector - s.pose.translation.vector).norm();
            let turned = again.pose.rotation.angle_to(&s.pose.rotation);
            assert!(moved < 0.01 && turned < 1f64.to_radians(), "seed {seed}: {moved} m, {turned} rad");
            eprintln!("seed {seed}: asleep after {:.2} s, travelled {:.2} m", s.time, s.travel);
        }
    }

    #[test]
    fn with_quiet_releases_the_rest_stays_when_let_go_once_more() {
        let flat = Terrain::Flat { height: 0.0 };
        let p = SettleParams { quiet_releases: 3, ..SettleParams::default() };
        let again = SettleParams { damping: p.confirm.unwrap(), confirm: None, ..p.clone() };
        let mut settled = 0;
        for seed in 1..=8u64 {
            let stone = boulder(format!("q{seed}").parse().unwrap(), seed, &BoulderParams::default()).unwrap();
            let r = UnitQuaternion::from_euler_angles(1.3 * seed as f64, 0.7 * seed as f64, 0.2);
            let mut release = Pose::from_parts(Default::default(), r);
            release.translation.vector.z += 0.05 - lowest(&stone, &release);
            let rest = match settle(&stone, &release, &flat, &[], &p) {
                Ok(s) => s.pose,
                Err(SettleError::NotSettled(_)) => continue,
                Err(e) => panic!("seed {seed}: {e}"),
            };
            let after = settle(&stone, &rest, &flat, &[], &again).unwrap().pose;
            let reach = farthest(&stone);
            let moved = (after.translation.vector - rest.translation.vector).norm()
                + after.rotation.angle_to(&rest.rotation) * reach;
            assert!(moved < p.still_speed * p.still_for, "seed {seed}: moved {moved:.4} m at its farthest point");
            settled += 1;
        }
        assert!(settled >= 7, "{settled} of 8 settled");
    }

    #[test]
    fn a_stone_dropped_on_a_fixed_one_rests_on_top_of_it() {
        let flat = Terrain::Flat { height: 0.0 };
        let base =
            Stone::from_mesh("b".parse().unwrap(), cairn_drivers::mesh::box_mesh([1.2, 1.2, 0.4]), 2700.0).unwrap().0;
        let top =
            Stone::from_mesh("t".parse().unwrap(), cairn_drivers::mesh::box_mesh([0.5, 0.5, 0.3]), 2700.0).unwrap().0;
        let base_pose = Pose::translation(0.0, 0.0, 0.2);
        let s = settle(&top, &Pose::translation(0.1, 0.0, 0.7), &flat, &[(&base, base_pose)], &SettleParams::default())
            .unwrap();
        assert!((lowest(&top, &s.pose) - 0.4).abs() < 0.02, "{}", s.pose);
        assert!((s.pose.rotation * Vector::z()).z > 0.999);
    }

    #[test]
    fn bad_poses_and_settings_are_errors() {
        let stone = boulder("x".parse().unwrap(), 3, &BoulderParams::default()).unwrap();
        let flat = Terrain::Flat { height: 0.0 };
        let nan = Pose::translation(f64::NAN, 0.0, 1.0);
        assert!(matches!(settle(&stone, &nan, &flat, &[], &SettleParams::default()), Err(SettleError::Invalid(_))));
        let p = SettleParams { dt: 0.0, ..SettleParams::default() };
        assert!(matches!(settle(&stone, &Pose::identity(), &flat, &[], &p), Err(SettleError::Invalid(_))));
        let short = SettleParams { max_time: 0.05, ..SettleParams::default() };
        let high = Pose::translation(0.0, 0.0, 3.0);
        assert!(matches!(settle(&stone, &high, &flat, &[], &short), Err(SettleError::NotSettled(_))));
    }
}
