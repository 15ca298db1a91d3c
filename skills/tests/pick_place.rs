//! Diagnostic: the perceived grasp case against the true one.

use cairn_drivers::client::{MachineClient, Pacing};
use cairn_drivers::format::scenario::Source;
use cairn_drivers::link::{LinkConfig, free_loopback_endpoint};
use cairn_drivers::machine::MachineDescription;
use cairn_drivers::sim::{SimDriver, SimOptions, world_stones};
use cairn_skills::excavator::{ActParams, Excavator};
use cairn_skills::kinematics::ArmIk;
use cairn_skills::motion::{MotionParams, MotionPlanner};
use cairn_skills::perception::accumulate::SelfFilter;
use cairn_skills::wall::model::{PerceptionParams, SceneModel, Update};
use cairn_skills::wall::scenario::{BuildParams, generate, truth_case};
use cairn_skills::wall::site::SiteConfig;
use std::sync::Arc;
use std::time::Duration;

#[test]
fn perceived_case_matches_truth() {
    let b = generate(&BuildParams { seed: 2, stones: 4, ..Default::default() }).unwrap();
    let stones = world_stones(&b.scenario.world, &b.catalog).unwrap();
    let machine = MachineDescription::heap().unwrap();
    let ep = free_loopback_endpoint().unwrap();
    let ds = LinkConfig::listening(&ep).open().unwrap();
    let driver =
        SimDriver::spawn(&ds, machine.clone(), &stones, SimOptions { machine_name: "pp".into(), ..Default::default() })
            .unwrap();
    let cs = LinkConfig::connecting(&ep).open().unwrap();
    let truth = cairn_skills::wall::truth::TruthWatch::new(&cs, "pp").unwrap();
    let client = MachineClient::connect(&cs, "pp", Pacing::Acknowledged, Duration::from_secs(20)).unwrap();
    let ik = Arc::new(ArmIk::new(&machine).unwrap());
    let ex = Excavator {
        client,
        motion: MotionPlanner::new(&machine, ik.clone(), MotionParams::default()).unwrap(),
        filter: SelfFilter::new(&machine, 0.1).unwrap(),
        machine: machine.clone(),
        params: ActParams::default(),
    };
    let plan = match &b.scenario.task.wall_plan {
        Source::Inline(p) => p.clone(),
        _ => unreachable!(),
    };
    let mut model = SceneModel::new(b.catalog.clone(), plan, PerceptionParams::default());
    let never = || false;
    let (map, _) = ex.scan(&SiteConfig::default().views, &Default::default(), 0.03, &never).unwrap();
    model.apply(Update::Scanned(map));
    eprintln!("ground {}, map {} points", model.ground, model.map.len());
    for seg in model.segments().unwrap() {
        let near = stones
            .iter()
            .map(|(s, _)| {
                (
                    s.id().as_str().to_string(),
                    (truth.pose(s.id().as_str()).unwrap().0.translation.vector - seg.centroid.coords).norm(),
                )
            })
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        eprintln!(
            "  segment {} points at {:.2?}: nearest {} {:.2} m",
            seg.len(),
            seg.centroid.coords.as_slice(),
            near.0,
            near.1
        );
    }
    for (id, pose, fit) in model.survey().unwrap() {
        let (tp, _) = truth.pose(id.as_str()).unwrap();
        eprintln!(
            "  {} fit {fit:.2} error {:.3} m {:.1}°",
            id.as_str(),
            (tp.translation.vector - pose.translation.vector).norm(),
            tp.rotation.angle_to(&pose.rotation).to_degrees()
        );
        model.apply(Update::Localized(id, pose, fit));
    }
    let params = cairn_skills::grasp::plan::PlanParams { reach: Some(ik.clone()), ..Default::default() };
    let k: usize = std::env::var("K").ok().and_then(|v| v.parse().ok()).unwrap_or(1);
    let case = model.grasp_case(k).unwrap();
    let gp = case.plan(&machine.gripper, &params).unwrap();
    let id = case.stone.id().as_str().to_string();
    let hm = model.height_map();
    for g in gp.grasps.iter().take(3) {
        let before = truth.pose(&id).unwrap().0;
        let approach = case.pick.rotation * g.t_stone_grasp.rotation * cairn_drivers::geometry::Vector::x();
        eprintln!(
            "grasp eps {:?} aperture {:.2} approach {:.2?} costs {:?}",
            g.epsilon,
            g.aperture,
            approach.as_slice(),
            g.costs
        );
        let r = ex.pick(&case.pick, &g.t_stone_grasp, g.aperture, case.stone.mass(), &hm, &never);
        let after = truth.pose(&id).unwrap().0;
        eprintln!(
            "  -> {:?}; stone moved {:.3} m, z {:.2} -> {:.2}; grip {:?}",
            r.as_ref().map(|_| ()),
            (after.translation.vector - before.translation.vector).norm(),
            before.translation.z,
            after.translation.z,
            ex.client.gripper().map(|g| (g.opening, g.clamp_force, g.load))
        );
        if r.is_ok() {
            break;
        }
        let _ = ex.release_and_retreat(&never);
    }
    drop(ex);
    drop(driver);
}
