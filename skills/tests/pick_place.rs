//! One stone scanned, localized, picked and placed by the simulated excavator over zenoh.

use cairn_drivers::client::{MachineClient, Pacing};
use cairn_drivers::format::scenario::Source;
use cairn_drivers::geometry::Vector;
use cairn_drivers::link::{LinkConfig, free_loopback_endpoint};
use cairn_drivers::machine::{JointState, MachineDescription};
use cairn_drivers::scene::{SceneParams, generate};
use cairn_drivers::sim::{SimDriver, SimOptions, world_stones};
use cairn_skills::excavator::{ActParams, Excavator};
use cairn_skills::kinematics::ArmIk;
use cairn_skills::motion::{MotionParams, MotionPlanner};
use cairn_skills::perception::accumulate::SelfFilter;
use cairn_skills::wall::model::{PerceptionParams, SceneModel, Update};
use std::sync::Arc;
use std::time::{Duration, Instant};

#[test]
fn one_stone_from_the_dump_to_the_wall() {
    let scene =
        generate(&SceneParams { seed: 3, course_stones: 2, extra_loose: 1, prebuilt: false, ..Default::default() })
            .unwrap();
    let stones = world_stones(&scene.scenario.world, &scene.catalog).unwrap();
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
    let plan = match &scene.scenario.task.wall_plan {
        Source::Inline(p) => p.clone(),
        _ => unreachable!(),
    };
    let mut model = SceneModel::new(scene.catalog.clone(), plan, PerceptionParams::default());
    let never = || false;
    let _ = tracing_subscriber::fmt().with_env_filter("cairn_skills=debug").try_init();
    let t = Instant::now();
    // Views over the dump (right, −y) and the wall (front).
    let views: Vec<JointState> =
        [-1.1, -0.6, 0.0].iter().map(|&turn| JointState(vec![turn, -0.8, 1.2, 0.5, 0.6, 0.0, 0.0])).collect();
    let (map, mt) = ex.scan(&views, &Default::default(), 0.03, &never).unwrap();
    eprintln!("scan: {} points, machine {mt:.1} s, wall {:?}", map.len(), t.elapsed());
    model.apply(Update::Scanned(map));
    let t = Instant::now();
    let found = model.survey().unwrap();
    eprintln!(
        "survey: {:?} in {:?}",
        found.iter().map(|f| (f.0.as_str().to_string(), f.2)).collect::<Vec<_>>(),
        t.elapsed()
    );
    for (id, pose, fit) in found {
        let (tp, _) = truth.pose(id.as_str()).unwrap();
        eprintln!(
            "  {} error {:.3} m {:.1}°",
            id.as_str(),
            (tp.translation.vector - pose.translation.vector).norm(),
            tp.rotation.angle_to(&pose.rotation).to_degrees()
        );
        model.apply(Update::Localized(id, pose, fit));
    }
    let case = model.grasp_case(0).unwrap();
    let t = Instant::now();
    let params = cairn_skills::grasp::plan::PlanParams { reach: Some(ik.clone()), ..Default::default() };
    let gp = case.plan(&machine.gripper, &params).unwrap();
    eprintln!("plan: {} grasps ({:?}) in {:?}", gp.grasps.len(), gp.none, t.elapsed());
    let g = &gp.grasps[0];
    let hm = model.height_map();
    let id = case.stone.id().as_str().to_string();
    eprintln!("before: {:?}", truth.pose(&id).map(|p| p.0.translation.vector));
    let r = ex.pick(&case.pick, &g.t_stone_grasp, g.aperture, case.stone.mass(), &hm, &never);
    eprintln!("after: {:?} grip {:?}", truth.pose(&id), ex.client.gripper());
    let (held, mt) = r.unwrap();
    eprintln!("picked in machine {mt:.1} s, load {:?}", ex.client.gripper());
    let carry = held.carry(&case.stone);
    let mt = ex.place(&held, &case.place, gp.placement, &hm, carry, &never).unwrap();
    eprintln!("placed in machine {mt:.1} s");
    ex.open(1.5, &never).unwrap();
    std::thread::sleep(Duration::from_millis(500));
    let (tp, _) = truth.pose(case.stone.id().as_str()).unwrap();
    eprintln!(
        "place error {:.3} m {:.1}°",
        (tp.translation.vector - case.place.translation.vector).norm(),
        tp.rotation.angle_to(&case.place.rotation).to_degrees()
    );
    let _ = Vector::z();
    drop(ex);
    drop(driver);
}
