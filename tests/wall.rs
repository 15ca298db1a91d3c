//! The wall build end to end: a 4-stone wall with a fixed seed, the simulation driver behind
//! a real loopback zenoh session, the shipped tree ticked to its end — every stone placed or
//! given up with a reason, no stone lost, the wall standing, and the report's counts adding
//! up as the paper's do.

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
