//! Scan, identify, plan and pick against the simulator over zenoh (the Scan, Localize,
//! PlanGrasp and ExecuteGrasp skills without the tree): the dump's stones are identified and
//! localized from the LiDAR scan, and the planned grasp on the perceived stone lifts it.

use cairn_drivers::client::{MachineClient, Pacing};
use cairn_drivers::format::scenario::Source;
use cairn_drivers::link::{LinkConfig, free_loopback_endpoint};
use cairn_drivers::machine::MachineDescription;
use cairn_drivers::sim::{SimDriver, SimOptions, world_stones};
use cairn_drivers::stone::catalog::Catalog;
use cairn_skills::excavator::{ActParams, Excavator};
use cairn_skills::kinematics::ArmIk;
use cairn_skills::motion::{MotionParams, MotionPlanner};
use cairn_skills::perception::accumulate::SelfFilter;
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
    let ex = Excavator {
        client,
        motion: MotionPlanner::new(&machine, ik, MotionParams::default()).unwrap(),
        filter: SelfFilter::new(&machine, 0.1).unwrap(),
        machine,
        params: ActParams::default(),
    };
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
fn perceived_stones_are_where_they_lie_and_a_planned_grasp_lifts_one() {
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
    let z0 = truth.pose(&id).unwrap().0.translation.z;
    let held = gp.grasps.iter().take(3).find_map(|g| {
        ex.pick(&case.pick, &g.t_stone_grasp, g.aperture, case.stone.mass(), &model.height_map(), &never).ok()
    });
    assert!(held.is_some(), "none of the three best grasps held");
    std::thread::sleep(Duration::from_millis(200));
    let (t, in_jaws) = truth.pose(&id).unwrap();
    assert!(in_jaws && t.translation.z > z0 + 0.1, "in jaws {in_jaws}, z {z0:.2} → {:.2}", t.translation.z);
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
