//! Scan, identify, plan and pick against the simulator over zenoh (the Scan, Localize,
//! PlanGrasp and ExecuteGrasp skills without the tree): the dump's stones are identified and
//! localized from the LiDAR scan, and the planned grasp on the perceived stone lifts it and
//! sets it back down.

use cairn_drivers::client::{MachineClient, Pacing};
use cairn_drivers::format::scenario::Source;
use cairn_drivers::link::{LinkConfig, free_loopback_endpoint};
use cairn_drivers::machine::MachineDescription;
use cairn_drivers::sim::{SimDriver, SimOptions, world_stones};
use cairn_drivers::stone::catalog::Catalog;
use cairn_skills::excavator::Excavator;
use cairn_skills::kinematics::ArmIk;
use cairn_skills::wall::model::{PerceptionParams, SceneModel, Update};
use cairn_skills::wall::scenario::{BuildParams, generate};
use cairn_skills::wall::site::SiteConfig;
use std::sync::Arc;
use std::time::Duration;

/// A build's world in the simulator on a loopback zenoh session, the excavator connected to it
/// and a watch on the ground truth (the driver stops when this drops).
struct Rig {
    ex: Excavator,
    truth: cairn_skills::wall::truth::TruthWatch,
    _driver: SimDriver,
    _sessions: [cairn_drivers::link::Session; 2],
}

/// The scene model of build `b` (with `catalog`) on one scan of the site.
fn scanned(
    ex: &Excavator,
    b: &cairn_skills::wall::scenario::Build,
    catalog: Catalog,
    p: PerceptionParams,
) -> SceneModel {
    let Source::Inline(plan) = &b.scenario.task.wall_plan else { unreachable!() };
    let mut model = SceneModel::new(catalog, plan.clone(), p);
    let (map, _) = ex.scan(&SiteConfig::default().views, &Default::default(), 0.03, &|| false).unwrap();
    model.apply(Update::Scanned(map));
    model
}

fn rig(b: &cairn_skills::wall::scenario::Build, name: &str) -> Rig {
    let stones = world_stones(&b.scenario.world, &b.catalog).unwrap();
    let machine = MachineDescription::heap().unwrap();
    let ep = free_loopback_endpoint().unwrap();
    let ds = LinkConfig::listening(&ep).open().unwrap();
    let opts = SimOptions { machine_name: name.into(), ..Default::default() };
    let driver = SimDriver::spawn(&ds, machine.clone(), &stones, opts).unwrap();
    let cs = LinkConfig::connecting(&ep).open().unwrap();
    let truth = cairn_skills::wall::truth::TruthWatch::new(&cs, name).unwrap();
    let client = MachineClient::connect(&cs, name, Pacing::Acknowledged, Duration::from_secs(20)).unwrap();
    let ik = Arc::new(ArmIk::new(&machine).unwrap());
    let ex = Excavator::new(client, machine, ik).unwrap();
    Rig { ex, truth, _driver: driver, _sessions: [ds, cs] }
}

/// Scans a whole generated dump and identifies its stones: (named right within 5 cm, named
/// wrong — more than 20 cm from the stone's true place, stones in the dump).
fn identify_dump(seed: u64, params: PerceptionParams, with_survey: bool) -> (usize, usize, usize) {
    let b = generate(&BuildParams { seed, ..Default::default() }).unwrap();
    let Rig { ex, truth, _driver: driver, _sessions } = rig(&b, "dump");
    let n = b.scenario.world.stones.len();
    let catalog = if with_survey { b.catalog.clone() } else { Catalog::from_stones(b.catalog.iter().cloned()) };
    let model = scanned(&ex, &b, catalog, params);
    let (mut right, mut wrong) = (0, 0);
    for (id, pose, fit) in model.survey().unwrap() {
        let (t, _) = truth.pose(id.as_str()).unwrap();
        let d = (t.translation.vector - pose.translation.vector).norm();
        let prior = b.catalog.surveyed(&id).map(|p| (p.translation.vector - t.translation.vector).norm());
        eprintln!("seed {seed} {}: {:.0} mm (score {fit:.2}; survey pose off by {prior:?})", id.as_str(), d * 1e3);
        right += usize::from(d < 0.05);
        wrong += usize::from(d > 0.2);
    }
    // The scan leaves the dump as it was (low views once swept the gripper through it and
    // knocked stones metres away; a few centimetres are a dropped boulder still rocking).
    for w in &b.scenario.world.stones {
        let (t, _) = truth.pose(w.id.value.as_str()).unwrap();
        let moved = (w.pose.to_pose().translation.vector - t.translation.vector).norm();
        assert!(moved < 0.15, "the scan moved {} by {moved:.2} m", w.id.value.as_str());
    }
    drop(ex);
    drop(driver);
    (right, wrong, n)
}

/// Identification alone (the catalog without survey poses) on three ten-stone dumps: a
/// measurement for the notes.
#[test]
#[ignore = "a measurement: cargo test -p cairn-skills --test tests dump_identification -- --ignored --nocapture"]
fn dump_identification() {
    let (mut r, mut w, mut n) = (0, 0, 0);
    for seed in 1..=3 {
        let (a, b, c) = identify_dump(seed, PerceptionParams::default(), false);
        (r, w, n) = (r + a, w + b, n + c);
    }
    eprintln!("{r} of {n} named right, {w} wrong");
}

/// With the catalog's survey poses (a few centimetres and degrees off), every stone of a
/// ten-stone dump is found where it lies, none named wrong.
#[test]
fn a_surveyed_dump_is_found_where_it_lies() {
    let (right, wrong, n) = identify_dump(4, PerceptionParams::default(), true);
    assert_eq!(wrong, 0);
    assert!(right >= n - 1, "{right} of {n} found within 5 cm");
}

#[test]
fn perceived_stones_are_where_they_lie_and_a_planned_grasp_lifts_one_and_sets_it_back() {
    let b = generate(&BuildParams { seed: 5, stones: 4, ..Default::default() }).unwrap();
    let Rig { ex, truth, _driver: driver, _sessions } = rig(&b, "pick");
    let (machine, ik) = (ex.machine.clone(), Arc::new(ArmIk::new(&ex.machine).unwrap()));
    let mut model = scanned(&ex, &b, b.catalog.clone(), PerceptionParams::default());
    let never = || false;
    assert!(model.ground.abs() < 0.02, "ground at {}", model.ground);
    let found = model.survey().unwrap();
    // Partial views leave some ambiguity (a roundish stone seen from one side fits turned
    // too): at least three of the four named and posed right, none of them far off.
    let mut right = 0;
    for (id, pose, fit) in found {
        let (t, _) = truth.pose(id.as_str()).unwrap();
        let (d, a) = ((t.translation.vector - pose.translation.vector).norm(), t.rotation.angle_to(&pose.rotation));
        eprintln!("{}: {:.0} mm {:.1}° (score {fit:.2})", id.as_str(), d * 1e3, a.to_degrees());
        assert!(d < 0.2, "{} identified {:.2} m from where it lies", id.as_str(), d);
        right += usize::from(d < 0.03 && a < 5f64.to_radians());
        model.apply(Update::Localized(id, pose, fit));
    }
    assert!(right >= 3, "{right} of 4 stones posed within 3 cm and 5°");
    // The first plan stone, as perceived: plan and pick; the stone comes up in the jaws.
    let case = model.grasp_case(0).unwrap();
    let params = cairn_skills::grasp::plan::PlanParams { reach: Some(ik), ..Default::default() };
    let gp = case.plan(&machine.gripper, &params).unwrap();
    assert!(!gp.grasps.is_empty(), "{:?}", gp.none);
    let id = case.stone.id().as_str().to_string();
    let t0 = truth.pose(&id).unwrap().0;
    let z0 = t0.translation.z;
    let held = gp.grasps.iter().take(3).find_map(|g| {
        ex.pick(
            &case.pick,
            &g.t_stone_grasp,
            g.aperture,
            g.approach_aperture,
            case.stone.mass(),
            &model.height_map(),
            &never,
        )
        .ok()
    });
    let Some((held, _)) = held else { panic!("none of the three best grasps held") };
    std::thread::sleep(Duration::from_millis(200));
    let (t, in_jaws) = truth.pose(&id).unwrap();
    assert!(in_jaws && t.translation.z > z0 + 0.1, "in jaws {in_jaws}, z {z0:.2} → {:.2}", t.translation.z);
    // Set back down where it was perceived, so where it truly was (the perception error is
    // carried both ways; not the shift of the closing jaws, which InHandRefine measures on
    // the swing): the guarded set-down presses it onto the ground before letting go, so it
    // is left standing as it was held, at the ground's height.
    let down = -nalgebra::Vector3::z();
    let map = model.height_map();
    ex.carry_to_pre_place(&held, &case.pick, down, &map, held.carry(&case.stone), &never).unwrap();
    ex.set_in_place(&held, &case.pick, &never).unwrap();
    std::thread::sleep(Duration::from_millis(200));
    let (t1, in_jaws) = truth.pose(&id).unwrap();
    let dv = t1.translation.vector - t0.translation.vector;
    let a = t1.rotation.angle_to(&t0.rotation);
    eprintln!("set back down ({:.3} {:.3} {:.3}) m and {:.1}° from where it was", dv.x, dv.y, dv.z, a.to_degrees());
    assert!(!in_jaws, "still in the jaws");
    assert!(dv.z.abs() < 0.01 && a < 3f64.to_radians(), "{:.3} m up, {:.1}° turned", dv.z, a.to_degrees());
    assert!(dv.xy().norm() < 0.08, "{:.3} m aside", dv.xy().norm());
    drop(ex);
    drop(driver);
}

/// A measurement for the notes: each plan stone of the default build (seed 1) planned from the
/// scan (what the build plans on) and from the ground truth, with the stage counts of each.
/// `cargo test --release -p cairn-skills --test tests perceived_against_truth -- --ignored --nocapture`
#[test]
#[ignore = "a measurement (minutes)"]
fn perceived_against_truth() {
    let b = generate(&BuildParams { seed: 1, ..Default::default() }).unwrap();
    let Rig { ex, _driver: driver, _sessions, .. } = rig(&b, "pt");
    let (machine, ik) = (ex.machine.clone(), Arc::new(ArmIk::new(&ex.machine).unwrap()));
    let mut model = scanned(&ex, &b, b.catalog.clone(), PerceptionParams::default());
    for (id, pose, fit) in model.survey().unwrap() {
        model.apply(Update::Localized(id, pose, fit));
    }
    let params = cairn_skills::grasp::plan::PlanParams { reach: Some(ik), ..Default::default() };
    let counts = |gp: &cairn_skills::grasp::plan::GraspPlan| {
        let c = |r| gp.removed.iter().filter(|x| x.1 == r).count();
        use cairn_skills::grasp::plan::Removed::*;
        format!(
            "{} grasps, removed {} not closed, {} collide at pick, {} unreachable ({:?})",
            gp.grasps.len(),
            c(NotForceClosed),
            c(CollidesAtPick),
            c(Unreachable),
            gp.none
        )
    };
    for k in 0..model.plan.stones.len() {
        let truth = cairn_skills::wall::scenario::truth_case(&b, k).unwrap();
        let t = truth.plan(&machine.gripper, &params).unwrap();
        eprintln!("stone {k} truth: {}", counts(&t));
        match model.grasp_case(k) {
            Ok(case) => {
                let d = (case.pick.translation.vector - truth.pick.translation.vector).norm();
                let p = case.plan(&machine.gripper, &params).unwrap();
                eprintln!(
                    "stone {k} perceived ({:.0} mm off; {} pick obstacles vs {}): {}",
                    d * 1e3,
                    case.pick_obstacles.len(),
                    truth.pick_obstacles.len(),
                    counts(&p)
                );
            }
            Err(e) => eprintln!("stone {k} perceived: {e}"),
        }
    }
    drop(ex);
    drop(driver);
}

/// A measurement for the notes: the best planned grasp on each plan stone of a fresh dump,
/// each in its own simulator, step by step — how far the stone was from where it was
/// perceived, whether the approach moved it, the opening the jaws closed to against the one
/// planned, and the load after the check lift.
/// `cargo test --release -p cairn-skills --test tests first_grasps -- --ignored --nocapture`
#[test]
#[ignore = "a measurement (minutes)"]
fn first_grasps() {
    let seeds: Vec<u64> =
        std::env::var("CAIRN_SEEDS").ok().map_or(vec![1, 2], |s| s.split(',').filter_map(|x| x.parse().ok()).collect());
    let never = || false;
    let (mut tried, mut held_n) = (0, 0);
    for seed in seeds {
        let b = generate(&BuildParams { seed, ..Default::default() }).unwrap();
        let only: Option<usize> = std::env::var("CAIRN_STONE").ok().and_then(|s| s.parse().ok());
        for k in (0..b.catalog.len().min(10)).filter(|k| only.is_none_or(|o| o == *k)) {
            let Rig { ex, truth, _driver: driver, _sessions } = rig(&b, &format!("fg{seed}{k}"));
            let ik = Arc::new(ArmIk::new(&ex.machine).unwrap());
            let mut model = scanned(&ex, &b, b.catalog.clone(), PerceptionParams::default());
            for (id, pose, fit) in model.survey().unwrap() {
                model.apply(Update::Localized(id, pose, fit));
            }
            let Ok(case) = model.grasp_case(k) else { continue };
            let params = cairn_skills::grasp::plan::PlanParams { reach: Some(ik), ..Default::default() };
            let gp = case.plan(&ex.machine.gripper, &params).unwrap();
            let Some(g) = gp.grasps.first() else { continue };
            let id = case.stone.id().as_str().to_string();
            let (t0, _) = truth.pose(&id).unwrap();
            let off = (t0.translation.vector - case.pick.translation.vector).norm();
            let off_deg = t0.rotation.angle_to(&case.pick.rotation).to_degrees();
            let target = case.pick * g.t_stone_grasp;
            // The lowest corner of each part (palm, jaws) at the grasp, world z.
            let model_g =
                cairn_skills::grasp::gripper::GripperModel::new(&ex.machine.gripper, g.approach_aperture).unwrap();
            let lows: Vec<f64> = model_g
                .parts
                .iter()
                .map(|b| b.corners().iter().map(|c| (target * c).z).fold(f64::INFINITY, f64::min))
                .collect();
            eprintln!(
                "{id}: lowest corners of the parts at the grasp (opened with the margin) {lows:.3?}; ground {:.3}",
                model.ground
            );
            let map = model.height_map();
            let Ok(traj) =
                ex.motion.via(&ex.joints().unwrap(), &target, None, &map, cairn_skills::motion::Load::EMPTY, true)
            else {
                eprintln!("seed {seed} {id}: no motion");
                continue;
            };
            ex.open(g.approach_aperture, &never).unwrap();
            ex.follow(&traj, &never).unwrap();
            std::thread::sleep(Duration::from_millis(100));
            let (t1, _) = truth.pose(&id).unwrap();
            let pushed = (t1.translation.vector - t0.translation.vector).norm();
            let tc = ex.close(&never).unwrap();
            let g1 = ex.client.gripper().unwrap();
            let now = ex.now();
            ex.client.acknowledge(now + 1.0);
            ex.client.wait_until(now + 0.5, Duration::from_secs(5)).unwrap();
            let g1b = ex.client.gripper().unwrap();
            eprintln!("close took {tc:.2} s; state then {g1:?}; 0.5 s later {g1b:?}");
            let (t2, _) = truth.pose(&id).unwrap();
            let squeezed = (t2.translation.vector - t1.translation.vector).norm();
            let tcp = ex.motion.tcp(&ex.joints().unwrap()).unwrap();
            let up = cairn_drivers::geometry::Pose::translation(0.0, 0.0, 0.3) * tcp;
            let lift = ex.motion.straight(&ex.joints().unwrap(), &up, "lift").unwrap();
            ex.follow(&lift, &never).unwrap();
            std::thread::sleep(Duration::from_millis(100));
            let g2 = ex.client.gripper().unwrap();
            let (t3, in_jaws) = truth.pose(&id).unwrap();
            let ok = g2.load > 0.5 * case.stone.mass() * 9.81;
            tried += 1;
            held_n += usize::from(ok);
            // Where the stone sits in the jaws' frame: across the closing axis (y), along the
            // approach (x), sideways (z).
            let rel = tcp.inverse() * t2;
            eprintln!(
                "seed {seed} {id} {}: perceived {:.0} mm {off_deg:.1}° off; approach pushed {:.0} mm, closing {:.0} mm; \
                 opening planned {:.2} closed {:.2} force {:.0} kN; lifted {:.0} mm in jaws {in_jaws} load {:.1}/{:.1} kN; \
                 stone in tcp frame {:.2?}; costs {:.2?}",
                if ok { "HELD" } else { "DROPPED" },
                off * 1e3,
                pushed * 1e3,
                squeezed * 1e3,
                g.aperture,
                g1.opening,
                g1.clamp_force / 1e3,
                (t3.translation.z - t0.translation.z) * 1e3,
                g2.load / 1e3,
                case.stone.mass() * 9.81e-3,
                rel.translation.vector.as_slice(),
                g.costs,
            );
            drop(ex);
            drop(truth);
            drop(driver);
        }
    }
    eprintln!("{held_n} of {tried} held");
}
