//! The wall build end to end: a 4-stone wall with a fixed seed, the simulation driver behind
//! a real loopback zenoh session, the shipped tree ticked to its end — every stone placed or
//! given up with a reason, no stone lost, the wall standing, and the report's counts adding
//! up as the paper's do; and the recovery from a slip, against the same simulator.

use cairn_skills::wall::run::{RunOptions, run};
use std::path::Path;

#[test]
fn a_four_stone_wall_builds_and_its_report_adds_up() {
    let mut opts = RunOptions {
        tree: Path::new(env!("CARGO_MANIFEST_DIR")).join("trees/build_wall.yaml"),
        machine_name: "wall4".into(),
        ..RunOptions::default()
    };
    opts.build.seed = 2;
    opts.build.stones = 4;
    // Half the paper's samples: the dev profile plans at a third of release speed.
    opts.site.grasp.detect.samples = 1000;
    let (report, svg) = run(&opts, &mut |_| {}).unwrap();
    eprintln!("{}", report.markdown());
    // Completion: every plan stone placed, or failed with its reason.
    assert_eq!(report.planned, report.stones.len());
    for s in &report.stones {
        assert!(s.outcome == "placed" || (s.outcome == "failed" && s.reason.is_some()), "{s:?}");
    }
    // The pipeline places stones end to end (the success rate is the report's figure, not
    // this test's: runs differ with thread timing, and a seeded 4-stone build placed 2–3).
    assert!(report.placed >= 1, "none of the 4 placed");
    // No stone lost: each has a true pose on the site. (A placed stone can be pushed out of
    // tolerance later by a neighbour's placement, which the build does not re-check; the
    // report counts those as disturbed and gives each stone's true error.)
    for s in &report.stones {
        let (d, _) = s.error.expect("every stone has a true pose");
        assert!(d < 12.0, "{} is {d:.1} m from its plan: lost", s.id);
    }
    let disturbed = report
        .stones
        .iter()
        .filter(|s| s.outcome == "placed" && s.error.is_some_and(|(d, a)| d > 0.05 || a > 5.0))
        .count();
    assert_eq!(disturbed, report.disturbed);
    let fallen = report
        .stones
        .iter()
        .filter(|s| s.outcome == "placed" && s.error.is_some_and(|(d, _)| d > cairn_skills::wall::report::FALLEN))
        .count();
    assert_eq!(fallen, report.fallen);
    assert!(report.standing, "drift {:.3} m", report.final_drift);
    // The tables add up: successful grasps split into what they became; placements by kind
    // are the placed stones; every placement took at least one grasp.
    assert_eq!(report.successful.iter().sum::<usize>(), report.grasps[1]);
    assert!(report.grasps[1] <= report.grasps[0] && report.grasps[2] <= report.grasps[1]);
    assert_eq!(report.placements.iter().sum::<usize>(), report.placed);
    assert_eq!(report.successful[0], report.placed, "one released placement grasp per placed stone");
    assert_eq!(report.stones.iter().map(|s| s.attempts).sum::<usize>(), report.grasps[0]);
    assert!(report.machine_time.total() > 0.0 && report.planner_seconds.is_some());
    assert!(svg.contains("<polygon"));
}

/// After a slip that leaves the stone borne by the jaws (it moved in them), the recovery sets
/// it down on a spot beside the machine, not below the tool: one seen on the way into the wall
/// was set down against it, and its next grasp knocked a placed stone off its seat.
#[test]
fn a_stone_still_borne_after_a_slip_is_set_down_beside_the_machine() {
    use cairn_drivers::client::{MachineClient, Pacing};
    use cairn_drivers::format::scenario::Source;
    use cairn_drivers::link::{LinkConfig, free_loopback_endpoint};
    use cairn_drivers::machine::MachineDescription;
    use cairn_drivers::sim::world::Surroundings;
    use cairn_drivers::sim::{SimDriver, SimOptions, world_stones};
    use cairn_skills::excavator::Excavator;
    use cairn_skills::kinematics::ArmIk;
    use cairn_skills::wall::model::{PerceptionParams, SceneModel};
    use cairn_skills::wall::scenario::{BuildParams, generate};
    use cairn_skills::wall::site::{Site, SiteConfig};
    use cairn_skills::wall::truth::TruthWatch;
    use std::sync::Arc;
    use std::time::Duration;

    let b = generate(&BuildParams { seed: 2, stones: 3, ..BuildParams::default() }).unwrap();
    let Source::Inline(plan) = &b.scenario.task.wall_plan else { panic!("the generated plan is inline") };
    let machine = MachineDescription::heap().unwrap();
    let ep = free_loopback_endpoint().unwrap();
    let ds = LinkConfig::listening(&ep).open().unwrap();
    let world = &b.scenario.world;
    let so = SimOptions {
        machine_name: "slip".into(),
        dt: 1.0 / world.physics.step_hz,
        around: Surroundings { terrain: world.terrain.clone(), physics: world.physics.clone() },
        noise: world.sensor_noise.clone(),
        seed: world.seed,
        ..SimOptions::default()
    };
    let _driver = SimDriver::spawn(&ds, machine.clone(), &world_stones(world, &b.catalog).unwrap(), so).unwrap();
    let cs = LinkConfig::connecting(&ep).open().unwrap();
    let truth = TruthWatch::new(&cs, "slip").unwrap();
    let client = MachineClient::connect(&cs, "slip", Pacing::Acknowledged, Duration::from_secs(30)).unwrap();
    let ik = Arc::new(ArmIk::new(&machine).unwrap());
    let excavator = Excavator::new(client, machine, ik.clone()).unwrap();
    let mut config = SiteConfig::default();
    config.grasp.reach = Some(ik);
    config.grasp.detect.samples = 1000;
    let spots = config.set_down_spots.clone();
    let scene = SceneModel::new(b.catalog.clone(), plan.clone(), PerceptionParams::default());
    let site = Site::new(excavator, scene, config);
    let go_on = || false;
    site.scan(&go_on).unwrap();
    // The first plan stone that a direct grasp lifts.
    let held = plan.stones.iter().map(|s| s.id.value.clone()).find(|id| {
        site.localize(id).is_ok()
            && site.plan_grasp(id).is_ok_and(|g| site.execute_grasp(&g, &go_on).is_ok() && site.holding())
    });
    let id = held.expect("a plan stone lifted");
    let (before, _) = truth.pose(id.as_str()).unwrap();
    site.relocalize_after_slip(&go_on).unwrap();
    let (after, _) = truth.pose(id.as_str()).unwrap();
    let at = after.translation.vector.xy();
    let spot = spots.iter().map(|s| (at - nalgebra::Vector2::new(s[0], s[1])).norm()).fold(f64::INFINITY, f64::min);
    assert!(spot < 0.8, "set down {spot:.2} m from the nearest spot, at {at:?}");
    assert!((at - before.translation.vector.xy()).norm() > 1.0, "set down where it was lifted");
}
