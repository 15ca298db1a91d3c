//! Reorientation on generated scenes: stones lying in the dump as the scene left them, to be
//! set into a wall course between neighbours. Where no direct plan exists, the planner must
//! produce a reorientation whose intermediate pose is stable in rapier (released again as the
//! simulator holds it, it stays) and from which a collision-free, reachable placement grasp exists.
//!
//! The target is 90 % of the cases that need one. On seeds 2–100 (release, the
//! planner's default 2000 samples) it reaches 71 of 78 (21 need none): four find no
//! reorientation grasp the arm reaches (seeds 14, 31, 62, 68), two no force-closed grasp at
//! the desired pose at all (34, 88), and from every intermediate pose seed 4 tries, each
//! force-closed placement grasp collides with the zone's ground. With 400 samples, 47 of 62
//! on seeds 26–100: the nominal and flip grasps need the denser sampling. Taking turns with
//! three distinct nominal grasps, the smallest flip first, lifted seeds 2–13 from 3 of 8 (the
//! best nominal grasp alone: its flip is often a half turn, which puts a jaw against the
//! ground); flip grasps that also close across the middle plane and level at the zone, at
//! every opening, from 9 of 11 (seed 10's flips of 40–50°). The floor asserted below (80 %)
//! guards against regression; every plan produced must pass the checks (seed 52's first
//! intermediate pose rolled on by 15 mm and 2° when released again, before settling
//! confirmed its rest by a release that stays).
//! Seeds: `CAIRN_SEEDS=A-B` (default 2–13); samples: `CAIRN_SAMPLES=N` (default 2000).

use cairn_drivers::format::scenario::Terrain;
use cairn_drivers::geometry::Pose;
use cairn_drivers::machine::MachineDescription;
use cairn_drivers::scene::{SceneParams, generate};
use cairn_skills::grasp::case::case_from_scene;
use cairn_skills::grasp::detect::DetectParams;
use cairn_skills::grasp::plan::{PlanParams, plan_grasps};
use cairn_skills::physics::{SettleParams, settle};
use cairn_skills::reorient::{ReorientParams, StonePlan, plan_stone, replan_flip};

fn seeds() -> std::ops::RangeInclusive<u64> {
    let s = std::env::var("CAIRN_SEEDS").unwrap_or_else(|_| "2-13".into());
    let (a, b) = s.split_once('-').unwrap_or((&s, &s));
    a.parse().unwrap()..=b.parse().unwrap()
}

#[test]
fn stones_that_cannot_be_placed_directly_are_reoriented_into_stable_poses() {
    let m = MachineDescription::heap().unwrap();
    let samples = std::env::var("CAIRN_SAMPLES").map_or(DetectParams::default().samples, |s| s.parse().unwrap());
    let p = ReorientParams {
        grasp: PlanParams { detect: DetectParams { samples, ..DetectParams::default() }, ..PlanParams::default() },
        ..ReorientParams::default()
    };
    let (mut direct, mut reoriented, mut failed, mut unstable) = (0, 0, Vec::new(), Vec::new());
    for seed in seeds() {
        let scene = generate(&SceneParams { seed, ..SceneParams::default() }).unwrap();
        let case = case_from_scene(&scene, None).unwrap();
        let t = std::time::Instant::now();
        match plan_stone(&case, &m, &ReorientParams { seed, ..p.clone() }) {
            Ok(StonePlan::Direct(plan)) => {
                direct += 1;
                assert!(!plan.grasps.is_empty());
                eprintln!("seed {seed}: direct ({} grasps) in {:?}", plan.grasps.len(), t.elapsed());
            }
            Ok(StonePlan::Reorient(r)) => {
                // Stable: released again where it settled, as the simulator holds it (its rolling
                // resistance, none of settling's extra damping), it stays.
                let ground = Terrain::Flat {
                    height: case
                        .stone
                        .mesh()
                        .vertices()
                        .iter()
                        .map(|v| (case.pick * v).z)
                        .fold(f64::INFINITY, f64::min),
                };
                let rolling = cairn_drivers::format::scenario::Physics::default().rolling_damping;
                let as_simulated = SettleParams { damping: (rolling, 0.0), confirm: None, ..SettleParams::default() };
                let again = settle(&case.stone, &r.intermediate, &ground, &[], &as_simulated).unwrap();
                let moved = (again.pose.translation.vector - r.intermediate.translation.vector).norm();
                let turned = again.pose.rotation.angle_to(&r.intermediate.rotation);
                // Stable: released again as the simulator holds it, it settles within 1 cm and
                // 2° (a stone let go rocks onto its rest by a few millimetres and about a
                // degree: seed 7 measured 4.8 mm, 1.1°; a toppling pose moves decimetres).
                assert!(!r.placement.grasps.is_empty() && r.to_zone.as_ref().is_some_and(|t| !t.grasps.is_empty()));
                if !(moved < 0.01 && turned < 2f64.to_radians()) {
                    eprintln!(
                        "seed {seed}: unstable: moved {moved:.4} m, {:.2}° when released again",
                        turned.to_degrees()
                    );
                    unstable.push(seed);
                    continue;
                }
                // Planned again where the stone lies in the zone (here: just where the plan
                // set it down), the flip's release is raised only as far as the new grasp
                // needs, not on top of the plan's own raise.
                if r.flip.is_some() {
                    let bottom = |pose: &Pose| case.stone.lowest_at(pose);
                    if let Ok((_, release)) = replan_flip(&case.stone, &r.zone, &r, &m, &p, &|_, _| true) {
                        let over = bottom(&release) - bottom(&r.zone) - p.drop_height;
                        assert!(
                            (-1e-6..=0.5 + 1e-6).contains(&over),
                            "seed {seed}: the replanned release is {over} m up"
                        );
                    }
                }
                reoriented += 1;
                eprintln!(
                    "seed {seed}: reoriented (settled in {} attempts, flip {:?}; {} placement grasps) in {:?}",
                    r.settle_attempts,
                    r.flip.as_ref().map(|f| (f.flip.to_degrees().round(), f.approach_down.to_degrees().round())),
                    r.placement.grasps.len(),
                    t.elapsed()
                );
            }
            Err(e) => {
                eprintln!("seed {seed}: no plan: {e} ({:?})", t.elapsed());
                failed.push(seed);
            }
        }
    }
    let needing = reoriented + failed.len() + unstable.len();
    eprintln!("{direct} direct, {reoriented} reoriented, {} failed ({failed:?}), unstable {unstable:?}", failed.len());
    assert!(unstable.is_empty(), "intermediate poses that do not stay: seeds {unstable:?}");
    assert!(needing > 0, "no case needed reorientation");
    assert!(reoriented as f64 >= 0.8 * needing as f64, "{reoriented} of {needing} reoriented");
}

/// A stone the carry set down in the flipping zone on another face than its plan's (here:
/// its zone pose turned a quarter turn about a horizontal axis and settled) is flipped from
/// where it lies, with no carry: the release is the stone turned about a horizontal axis by
/// the flip, over where it lies, raised only as far as the jaws need, and let go there it
/// settles where a placement grasp takes it to its desired pose. A stone the map boxes in
/// has no flip. (Replanned only towards the plan's release, flips of the 12-seed builds
/// found no grasp or only blocked ones 11 times in 29.)
#[test]
fn a_stone_lying_otherwise_in_the_zone_is_flipped_from_where_it_lies() {
    use cairn_drivers::geometry::{Point, Rotation, Vector};
    use cairn_skills::grasp::case::ground_grid;
    use cairn_skills::reorient::plan_flip_from;
    let m = MachineDescription::heap().unwrap();
    let p = ReorientParams::default();
    let (mut tried, mut flipped) = (0, 0);
    for seed in 2..=13 {
        if tried == 3 {
            break;
        }
        let scene = generate(&SceneParams { seed, ..SceneParams::default() }).unwrap();
        let case = case_from_scene(&scene, None).unwrap();
        let p = ReorientParams { seed, ..p.clone() };
        let Ok(StonePlan::Reorient(r)) = plan_stone(&case, &m, &p) else { continue };
        let ground = case.stone.lowest_at(&r.zone);
        let turned = Rotation::from_axis_angle(&Vector::x_axis(), std::f64::consts::FRAC_PI_2) * r.zone.rotation;
        let dropped = Pose::from_parts(r.zone.translation, turned);
        let dropped = Pose::translation(0.0, 0.0, ground + 0.05 - case.stone.lowest_at(&dropped)) * dropped;
        let rolling = cairn_drivers::format::scenario::Physics::default().rolling_damping;
        let free = SettleParams { damping: (rolling, 0.0), confirm: None, ..SettleParams::default() };
        let lying = settle(&case.stone, &dropped, &Terrain::Flat { height: ground }, &[], &free).unwrap().pose;
        let t = lying.translation.vector;
        let lying_case = cairn_skills::grasp::case::GraspCase {
            pick: lying,
            pick_obstacles: ground_grid(t.x, t.y, ground, 2.0, 0.05),
            pick_ground: Some(ground),
            ..case.clone()
        };
        tried += 1;
        let plan = match plan_flip_from(&lying_case, &m, &p) {
            Ok(plan) => plan,
            Err(e) => {
                eprintln!("seed {seed}: no flip from where it lies: {e}");
                continue;
            }
        };
        flipped += 1;
        assert!(plan.to_zone.is_none(), "seed {seed}: carried within the zone");
        // So the planner plans a stone it finds in the zone (unless it can be placed as it lies).
        if m.flipping_zone.contains(t.x, t.y)
            && let Ok(StonePlan::Reorient(r)) = plan_stone(&lying_case, &m, &p)
        {
            assert!(r.to_zone.is_none(), "seed {seed}: planned a carry from the zone to the zone");
        }
        let f = plan.flip.expect("a flip");
        let release = plan.release;
        let up = |pose: &Pose| pose.rotation.inverse() * Vector::z();
        let turn = up(&lying).angle(&up(&release));
        assert!((turn - f.flip).abs() < 1f64.to_radians(), "seed {seed}: turned {turn}, flip {}", f.flip);
        assert!(turn > 10f64.to_radians(), "seed {seed}: no flip");
        assert!((release.translation.vector - t).xy().norm() < 1e-6, "seed {seed}: released elsewhere");
        let over = case.stone.lowest_at(&release) - ground - p.drop_height;
        assert!((-1e-6..=0.5 + 1e-6).contains(&over), "seed {seed}: released {over} m up");
        // Let go there, it settles where a placement grasp takes it to its desired pose.
        let settled = settle(&case.stone, &release, &Terrain::Flat { height: ground }, &[], &p.settle).unwrap();
        let reach = Some(std::sync::Arc::new(cairn_skills::kinematics::ArmIk::new(&m).unwrap()));
        let gp = PlanParams { reach, ..p.grasp.clone() };
        let from = cairn_skills::grasp::plan::PickSite {
            pose: settled.pose,
            obstacles: &lying_case.pick_obstacles,
            ground: Some(ground),
        };
        let c = &case;
        let placing = plan_grasps(&c.stone, &c.place, &c.map, &c.neighbour_refs(), c.placement, &from, &m.gripper, &gp);
        assert!(placing.unwrap().none.is_none(), "seed {seed}: no placement grasp after the flip");
        // Boxed in: the map shows shells 5 to 65 cm off the stone's surface, 3 cm apart (its
        // surface samples pushed out from its centre), which every grasp's jaws meet on their
        // way in.
        let surface = cairn_skills::grasp::scene::surface_cloud(&case.stone, &lying, 0.05, 1).unwrap();
        let shell: Vec<Point> = (0..21)
            .flat_map(|k| {
                let off = 0.05 + 0.03 * k as f64;
                surface.points.iter().map(move |q| {
                    let out = q.coords - t;
                    Point::from(t + out * (1.0 + off / out.norm().max(1e-6)))
                })
            })
            .filter(|q| q.z > ground + 0.02)
            .collect();
        let boxed = cairn_skills::grasp::case::GraspCase {
            pick_obstacles: lying_case.pick_obstacles.iter().copied().chain(shell).collect(),
            ..lying_case.clone()
        };
        assert!(plan_flip_from(&boxed, &m, &p).is_err(), "seed {seed}: a flip through the map");
    }
    assert_eq!(tried, 3, "too few cases needing reorientation");
    assert!(flipped >= 2, "{flipped} of {tried} flipped from where they lie");
}

/// A measurement for the notes: on the default build's scenario (`CAIRN_SEEDS`, default 1),
/// each plan stone from the ground truth — direct, reoriented, or no plan with the reason.
/// `CAIRN_NOMINALS=N` sets how many nominal grasps the attempts take turns with;
/// `CAIRN_ZONE=X,Y` moves the flipping zone's centre.
/// `cargo test --release --test tests build_stones_reoriented -- --ignored --nocapture`
#[test]
#[ignore = "a measurement (minutes)"]
fn build_stones_reoriented() {
    use cairn_skills::wall::scenario::{BuildParams, generate as build, truth_case};
    let mut m = MachineDescription::heap().unwrap();
    if let Some((x, y)) = std::env::var("CAIRN_ZONE").ok().as_deref().and_then(|v| v.split_once(',')) {
        m.flipping_zone.center = [x.parse().unwrap(), y.parse().unwrap()];
    }
    let nominals = std::env::var("CAIRN_NOMINALS").ok().and_then(|v| v.parse().ok()).unwrap_or(3);
    let (mut direct, mut reoriented, mut failed) = (0, 0, 0);
    for seed in std::env::var("CAIRN_SEEDS").map_or(1..=1, |_| seeds()) {
        let b = build(&BuildParams { seed, ..BuildParams::default() }).unwrap();
        for k in 0..b.wall.plan.stones.len() {
            let case = truth_case(&b, k).unwrap();
            let t = std::time::Instant::now();
            let p = ReorientParams { seed: k as u64, nominals, ..ReorientParams::default() };
            let what = match plan_stone(&case, &m, &p) {
                Ok(StonePlan::Direct(_)) => {
                    direct += 1;
                    "direct".to_string()
                }
                Ok(StonePlan::Reorient(r)) => {
                    reoriented += 1;
                    format!(
                        "reoriented in {} attempts, flip {:?}",
                        r.settle_attempts,
                        r.flip.map(|f| f.flip.to_degrees().round())
                    )
                }
                Err(e) => {
                    failed += 1;
                    format!("no plan: {e}")
                }
            };
            eprintln!("seed {seed} stone {k}: {what} ({:.1} s)", t.elapsed().as_secs_f64());
        }
    }
    eprintln!("{direct} direct, {reoriented} reoriented, {failed} without a plan");
}

/// Where a flip's stone lands against where the plan said: each reorientation plan of seeds
/// 2–13 (`CAIRN_SEEDS`) flown in the simulator's own world with the gripper alone: closed on
/// the stone in the zone by the flip grasp, lifted, turned to the release, let go as the
/// excavator lets go (clamp eased, jaws opened by the release gap, backed out along the
/// approach), stepped until still, against the plan's intermediate pose; and the stone
/// dropped from the release with no jaws near it. `CAIRN_RELEASE` names the variant: with
/// `refined` the tool is turned at the release for where the stone sits in the jaws (as the
/// in-hand refinement has it), `open` skips the easing, `wide` opens the jaws all the way
/// (`refined-open-wide` is what the excavator does), `stay` leaves the tool where it let go.
/// Measured: as planned and eased, 0 of 10 flips land within 10 cm and 10° of the plan;
/// `refined` 0, `refined-wide` 1, `open-wide` 0, `refined-open-wide` 5; dropped free, 10. The
/// rest roll off the lower jaw (`CAIRN_TRACE` shows it touching stone and ground as they go).
/// A planner that preferred releases the jaws let go cleanly (each candidate let go by the
/// gripper in the simulator's world; tried, not kept) replanned 5 of the 10: 3 then landed as
/// planned and 2 slipped out on this flight, so 5 of 10 again.
#[test]
#[ignore = "a measurement (a minute)"]
fn flip_drops_land_where_planned() {
    use cairn_drivers::sim::world::{JawDrive, PHYSICS_DT, SimWorld};
    let m = MachineDescription::heap().unwrap();
    let p = ReorientParams::default();
    let release = std::env::var("CAIRN_RELEASE").unwrap_or_default();
    let t_gripper_tcp = Pose::translation(m.gripper.tcp.xyz[0], m.gripper.tcp.xyz[1], m.gripper.tcp.xyz[2]);
    let (mut near, mut near_free, mut total) = (0, 0, 0);
    for seed in seeds() {
        let scene = generate(&SceneParams { seed, ..SceneParams::default() }).unwrap();
        let case = case_from_scene(&scene, None).unwrap();
        let Ok(StonePlan::Reorient(r)) = plan_stone(&case, &m, &ReorientParams { seed, ..p.clone() }) else { continue };
        let Some(f) = r.flip.clone() else { continue };
        let ground = case.stone.lowest_at(&r.zone);
        let lowered = |pose: &Pose| Pose::translation(0.0, 0.0, -ground) * pose;
        let still_after = |w: &mut SimWorld| {
            let (mut still, mut last) = (0.0, w.stone_pose(0));
            for _ in 0..(20.0 / PHYSICS_DT) as usize {
                w.step();
                let now = w.stone_pose(0);
                let moved =
                    (now.translation.vector - last.translation.vector).norm() + now.rotation.angle_to(&last.rotation);
                still = if moved < 0.01 * PHYSICS_DT { still + PHYSICS_DT } else { 0.0 };
                last = now;
                if still > 0.5 {
                    break;
                }
            }
            last
        };
        let want = lowered(&r.intermediate);
        let off = |pose: &Pose| {
            (
                (pose.translation.vector - want.translation.vector).norm(),
                pose.rotation.angle_to(&want.rotation).to_degrees(),
            )
        };
        // Dropped with no jaws near it.
        let away = Pose::translation(0.0, 0.0, 50.0);
        let mut w =
            SimWorld::gripper_only(&m, &away, &[(case.stone.clone(), lowered(&r.release))], 0.8, PHYSICS_DT).unwrap();
        let free = off(&still_after(&mut w));
        // Flown by the gripper.
        let tcp0 = lowered(&r.zone) * f.t_stone_grasp;
        let mut tcp1 = lowered(&r.release) * f.t_stone_grasp;
        let gripper = |tcp: &Pose| tcp * t_gripper_tcp.inverse();
        let open = m.gripper.angle_for_aperture((f.aperture + 0.2).min(m.gripper.max_aperture.value)).unwrap();
        let mut w =
            SimWorld::gripper_only(&m, &gripper(&tcp0), &[(case.stone.clone(), lowered(&r.zone))], open, PHYSICS_DT)
                .unwrap();
        let run = |w: &mut SimWorld, secs: f64, path: &dyn Fn(f64) -> Pose| {
            let n = (secs / PHYSICS_DT).round() as usize;
            for k in 1..=n {
                let s = k as f64 / n as f64;
                w.set_gripper_pose(&gripper(&path(0.5 - 0.5 * (std::f64::consts::PI * s).cos())));
                w.step();
            }
        };
        let lerp = |a: Pose, b: Pose| move |s: f64| a.lerp_slerp(&b, s);
        let in_jaws = |w: &SimWorld, tcp: &Pose| {
            let planned = f.t_stone_grasp.inverse();
            let now = tcp.inverse() * w.stone_pose(0);
            format!(
                "{:.3} m {:.1}° (load {:.1} kN, aperture {:.2})",
                (now.translation.vector - planned.translation.vector).norm(),
                now.rotation.angle_to(&planned.rotation).to_degrees(),
                w.load() / 1e3,
                w.aperture()
            )
        };
        run(&mut w, 0.5, &|_| tcp0);
        w.drive_jaws(JawDrive::Clamp(60_000.0));
        run(&mut w, 2.5, &|_| tcp0);
        let closed = in_jaws(&w, &tcp0);
        let up = Pose::translation(0.0, 0.0, 0.3) * tcp0;
        run(&mut w, 1.5, &lerp(tcp0, up));
        let lifted = in_jaws(&w, &up);
        if release.contains("refined") {
            // The tool turned so that the stone, as it sits in the jaws now, reaches the release.
            let t_tcp_stone = up.inverse() * w.stone_pose(0);
            tcp1 = lowered(&r.release) * t_tcp_stone.inverse();
        }
        let over = Pose::translation(0.0, 0.0, 0.3) * tcp1;
        run(&mut w, 5.0, &lerp(up, over));
        let turned = in_jaws(&w, &over);
        run(&mut w, 1.5, &lerp(over, tcp1));
        eprintln!(
            "seed {seed}: flip {:.0}°, down {:.0}°, aperture {:.2}: in the jaws closed {closed}; lifted {lifted}; turned {turned}",
            f.flip.to_degrees(),
            f.approach_down.to_degrees(),
            f.aperture
        );
        let held = !w.held().is_empty();
        let there = w.stone_pose(0);
        let rel = lowered(&r.release);
        eprintln!(
            "seed {seed}: at the release the stone is {:.3} m and {:.1}° off the plan's",
            (there.translation.vector - rel.translation.vector).norm(),
            there.rotation.angle_to(&rel.rotation).to_degrees()
        );
        let at = w.aperture();
        if !release.contains("open") {
            w.drive_jaws(JawDrive::Clamp(5_000.0));
            run(&mut w, 1.0, &|_| tcp1);
        }
        let to = if release.contains("wide") {
            m.gripper.max_aperture.value
        } else {
            (at + 0.15).min(f.aperture).max(at + 0.05)
        };
        w.drive_jaws(JawDrive::Angle(
            m.gripper.angle_for_aperture(to.min(m.gripper.max_aperture.value)).unwrap_or(open),
        ));
        let pull = release.contains("pull").then(|| {
            // The lower jaw drawn out from under the stone, level: along the horizontal part
            // of its own outward direction.
            let y = tcp1.rotation * nalgebra::Vector3::y();
            let out = if y.z < 0.0 { y } else { -y };
            let level = nalgebra::Vector3::new(out.x, out.y, 0.0).try_normalize(1e-6).unwrap_or(out);
            Pose::from_parts((tcp1.translation.vector + level * 0.5).into(), tcp1.rotation)
        });
        if let Some(to) = pull {
            run(&mut w, 0.25, &|_| tcp1);
            run(&mut w, 0.8, &lerp(tcp1, to));
            tcp1 = to;
        }
        if std::env::var("CAIRN_TRACE").is_ok() {
            let z0 = w.stone_pose(0);
            for k in 0..15 {
                run(&mut w, 0.1, &|_| tcp1);
                let now = w.stone_pose(0);
                let touching: Vec<String> = w.machine_contacts().iter().map(|(p, o)| format!("{p:?}-{o:?}")).collect();
                eprintln!(
                    "  seed {seed} t={:.1}: moved {:.2} m, turned {:.0}°, aperture {:.2}, contacts {touching:?}",
                    (k + 1) as f64 * 0.1,
                    (now.translation.vector - z0.translation.vector).norm(),
                    now.rotation.angle_to(&z0.rotation).to_degrees(),
                    w.aperture()
                );
            }
        } else {
            run(&mut w, 1.5, &|_| tcp1);
        }
        let back = Pose::from_parts(
            (tcp1.translation.vector - tcp1.rotation * nalgebra::Vector3::x() * 0.6 + nalgebra::Vector3::z() * 0.3)
                .into(),
            tcp1.rotation,
        );
        let back = if release.contains("stay") { tcp1 } else { back };
        run(&mut w, 2.0, &lerp(tcp1, back));
        let flown = off(&still_after(&mut w));
        total += 1;
        near += usize::from(flown.0 < 0.1 && flown.1 < 10.0);
        near_free += usize::from(free.0 < 0.1 && free.1 < 10.0);
        eprintln!(
            "seed {seed}: held to the release {held}; flown, it landed {:.2} m and {:.0}° from the plan; dropped free, {:.2} m and {:.0}°",
            flown.0, flown.1, free.0, free.1
        );
    }
    eprintln!("of {total} flips, {near} flown and {near_free} dropped free land within 10 cm and 10° of the plan");
}
