//! A driver fault mid-build: the simulator runs as its own process (`cairn sim`, writing
//! snapshots), the build connects to it over zenoh, and while the arm works on a stone the
//! simulator is killed (SIGKILL) and restarted from its latest snapshot. The tree halts the
//! running skill, waits for the driver, finds the site out afresh and carries on: the wall
//! completes with no stone lost or counted twice.

use cairn_drivers::format::Document;
use cairn_drivers::link::free_loopback_endpoint;
use cairn_skills::wall::run::{RunOptions, run};
use cairn_skills::wall::scenario::{BuildParams, generate};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// The simulator process, killed when dropped (also when the test fails).
struct Sim(Child);

impl Sim {
    fn start(args: &[&str]) -> Sim {
        let child = Command::new(env!("CARGO_BIN_EXE_cairn"))
            .arg("sim")
            .args(args)
            .stdout(Stdio::null())
            .spawn()
            .expect("cairn sim starts");
        Sim(child)
    }
}

impl Drop for Sim {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

#[test]
fn a_build_survives_its_driver_killed_and_resumed_from_a_snapshot() {
    let dir = std::env::temp_dir().join(format!("cairn-fault-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (scenario, snapshot) = (dir.join("scenario.yaml"), dir.join("sim.snapshot"));
    let build = generate(&BuildParams { seed: 3, stones: 2, ..BuildParams::default() }).unwrap();
    std::fs::write(&scenario, build.scenario.to_yaml()).unwrap();
    let ep = free_loopback_endpoint().unwrap();
    let (sc, sn) = (scenario.to_str().unwrap().to_owned(), snapshot.to_str().unwrap().to_owned());
    let common = ["--listen", &ep, "--machine", "fault", "--snapshot", &sn, "--every", "0.3"];
    let sim = Arc::new(Mutex::new(Some(Sim::start(&[&["--scenario", &sc][..], &common[..]].concat()))));

    let mut opts = RunOptions {
        tree: Path::new(env!("CARGO_MANIFEST_DIR")).join("trees/build_wall.yaml"),
        scenario: Some(scenario.clone()),
        connect: Some(ep.clone()),
        machine_name: "fault".into(),
        ..RunOptions::default()
    };
    opts.site.grasp.detect.samples = 1000;
    // The fault: a second into the arm's work on a stone (grasping, or carrying it), once a
    // snapshot exists — progress comes twice a second, so at its third report there.
    let (mut killed, mut reports) = (false, 0);
    let (s2, sn2, ep2) = (sim.clone(), sn.clone(), ep.clone());
    let mut progress = move |p: &cairn_skills::wall::run::Progress| {
        let at_a_stone = ["ExecuteGrasp", "InHandRefine", "Carry", "Place"].contains(&p.activity.skill.as_str());
        if killed || !at_a_stone || !Path::new(&sn2).exists() {
            return;
        }
        reports += 1;
        if reports < 3 {
            return;
        }
        killed = true;
        eprintln!("killing the driver at machine time {:.1} s", p.machine_time);
        // SIGKILL: no goodbye on the wire; then a new process from the latest snapshot.
        let resume_from = format!("{sn2}.resume");
        let mut guard = s2.lock().unwrap();
        drop(guard.take());
        std::fs::copy(&sn2, &resume_from).unwrap();
        std::thread::sleep(Duration::from_millis(500));
        let args =
            ["--resume", &resume_from, "--listen", &ep2, "--machine", "fault", "--snapshot", &sn2, "--every", "0.3"];
        *guard = Some(Sim::start(&args));
    };
    let (report, _) = run(&opts, &mut progress).unwrap();
    eprintln!("{}", report.markdown());
    drop(sim.lock().unwrap().take());
    let _ = std::fs::remove_dir_all(&dir);

    assert_eq!(report.tally.restarts, 1, "the driver was killed once");
    // The wall completes: every plan stone placed or given up with its reason.
    assert_eq!(report.planned, report.stones.len());
    for s in &report.stones {
        assert!(s.outcome == "placed" || (s.outcome == "failed" && s.reason.is_some()), "{s:?}");
        let (d, _) = s.error.expect("every stone has a true pose");
        assert!(d < 12.0, "{} is {d:.1} m from its plan: lost", s.id);
    }
    // Nothing counted twice: one released placement grasp per placed stone.
    assert_eq!(report.successful[0], report.placed);
    assert_eq!(report.placements.iter().sum::<usize>(), report.placed);
    assert_eq!(report.successful.iter().sum::<usize>(), report.grasps[1]);
    assert!(report.standing, "drift {:.3} m", report.final_drift);
}
