//! The command line, run as a user would.

use crate::{fixture, real_stones};
use std::process::Command;

fn cairn(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_cairn")).args(args).output().unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn stones_inspect_prints_the_repair_report() {
    let files = real_stones();
    let args: Vec<&str> =
        ["stones", "inspect"].into_iter().chain(files.iter().take(3).map(|p| p.to_str().unwrap())).collect();
    let (ok, out, err) = cairn(&args);
    assert!(ok, "{err}");
    assert!(out.contains("vertices welded"), "{out}");
    assert!(out.contains("units: cm (detected)"), "{out}");
    assert!(out.contains("3 of 3 meshes usable"), "{out}");
}

#[test]
fn stones_inspect_rejects_bad_meshes_with_position() {
    let t = fixture("meshes/truncated.obj");
    let n = fixture("meshes/nan.obj");
    let (ok, out, _) = cairn(&["stones", "inspect", t.to_str().unwrap(), n.to_str().unwrap()]);
    assert!(!ok);
    assert!(out.contains("truncated.obj:8:1: face needs at least 3 vertices, found 2"), "{out}");
    assert!(out.contains("nan.obj:3:5: vertex coordinate `NaN` is not finite"), "{out}");
}

#[test]
fn check_reports_every_error_and_exits_1() {
    let good = fixture("formats/valid-scenario.yaml");
    let bad = fixture("formats/invalid-plan-quaternion.yaml");
    let (ok, out, _) = cairn(&["check", good.to_str().unwrap()]);
    assert!(ok, "{out}");
    let (ok, _, err) = cairn(&["check", bad.to_str().unwrap()]);
    assert!(!ok);
    assert!(
        err.contains("invalid-plan-quaternion.yaml:8:17: stones[1].pose.rotation: quaternion is not unit"),
        "{err}"
    );
}

#[test]
fn scene_writes_files_that_load_back() {
    let dir = std::env::temp_dir().join(format!("cairn-scene-{}", std::process::id()));
    let (ok, out, err) = cairn(&["scene", "--seed", "4", "--out", dir.to_str().unwrap()]);
    assert!(ok, "{err}");
    assert!(out.contains("to place:"), "{out}");
    let loaded = cairn_drivers::format::scenario::Scenario::load(&dir.join("scenario.yaml")).unwrap();
    assert_eq!(loaded.scenario.world.stones.len(), 6);
    let (ok, _, err) = cairn(&["check", dir.join("scenario.yaml").to_str().unwrap()]);
    assert!(ok, "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn schema_and_machine_commands_work() {
    let (ok, out, _) = cairn(&["schema", "scenario"]);
    assert!(ok && out.contains("\"$schema\""));
    let (ok, _, err) = cairn(&["schema", "nope"]);
    assert!(!ok && err.contains("unknown kind"));
    let (ok, out, err) = cairn(&["machine", "--joints", "0,-0.5,1.2,0.5,1.0,0,0"]);
    assert!(ok, "{err}");
    assert!(out.contains("tcp"), "{out}");
    let (ok, _, err) = cairn(&["machine", "--joints", "0,1.0,1.2,0.5,1.0,0,0"]);
    assert!(!ok && err.contains("outside its limits"), "{err}");
}

#[test]
fn plan_grasp_prints_stages_and_grasps_as_json_and_refuses_bad_input() {
    let dir = std::env::temp_dir().join(format!("cairn-plan-grasp-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let svg = dir.join("g.svg");
    let real = real_stones();
    let (_, out, err) = cairn(&[
        "plan-grasp",
        "--stone",
        real[0].to_str().unwrap(),
        "--size",
        "1.0",
        "--samples",
        "150",
        "--json",
        "--picture",
        svg.to_str().unwrap(),
    ]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out} {err}"));
    let stages: Vec<&str> = v["stages"].as_array().unwrap().iter().map(|s| s["name"].as_str().unwrap()).collect();
    assert_eq!(stages[..2], ["planning cloud", "hypotheses"]);
    assert!(
        (v["stone"]["extents"].as_array().unwrap().iter().map(|e| e.as_f64().unwrap()).fold(0.0, f64::max) - 1.0).abs()
            < 1e-6
    );
    assert!(v["grasps_total"].as_u64().unwrap() > 0 || v["none"].is_string());
    if let Some(g) = v["grasps"].as_array().unwrap().first() {
        assert!(g["analytic"]["force_closed"].as_bool().unwrap());
    }
    assert!(std::fs::read_to_string(&svg).unwrap().starts_with("<svg"));
    let _ = std::fs::remove_dir_all(&dir);
    // A direct case (lying as it will in the wall) gets grasps; exit 0.
    let (ok, out, err) = cairn(&["plan-grasp", "--seed", "6", "--direct", "--samples", "300", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {err}"));
    assert!(ok && v["grasps_total"].as_u64().unwrap() > 0, "{v}");
    // The learned classifier plans the same case (scripts/test provides ONNX Runtime) ...
    let learned = ["plan-grasp", "--seed", "6", "--direct", "--samples", "300", "--classifier", "learned", "--json"];
    let (ok, out, err) = cairn(&learned);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {err}"));
    assert!(ok && v["grasps_total"].as_u64().unwrap() > 0, "{v}");
    let p = v["grasps"][0]["probability"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&p) && v["grasps"][0]["epsilon"].is_null(), "{v}");
    // ... so does the CNN over grasp images shipped beside it ...
    let cnn = concat!(env!("CARGO_MANIFEST_DIR"), "/skills/models/grasp_closure_cnn.onnx");
    let (ok, out, err) = cairn(&[&learned[..], &["--model", cnn]].concat());
    let v: serde_json::Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {err}"));
    assert!(ok && v["grasps"][0]["probability"].as_f64().is_some(), "{v}");
    // ... and without it says how to install it, in one message.
    let out = Command::new(env!("CARGO_BIN_EXE_cairn")).args(learned).env_remove("ORT_DYLIB_PATH").output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("ONNX Runtime") && err.contains("scripts/setup"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    // Bad input: a missing mesh is named; a negative size is refused.
    let (ok, _, err) = cairn(&["plan-grasp", "--stone", "no/such/stone.obj"]);
    assert!(!ok && err.contains("no/such/stone.obj"), "{err}");
    let (ok, _, err) = cairn(&["plan-grasp", "--stone", real[0].to_str().unwrap(), "--size=-1"]);
    assert!(!ok && err.contains("--size"), "{err}");
}

#[test]
fn run_and_plan_wall_refuse_bad_input_before_anything_starts() {
    let dir = std::env::temp_dir().join(format!("cairn-run-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // A broken tree: the error names the file, line and column.
    let tree = dir.join("broken.yaml");
    std::fs::write(&tree, "trees:\n  T:\n    root:\n      Sequence:\n        - NoSuchSkill\n").unwrap();
    let (ok, _, err) = cairn(&["run", tree.to_str().unwrap()]);
    assert!(!ok && err.contains("broken.yaml:5:") && err.contains("NoSuchSkill"), "{err}");
    let (ok, _, err) = cairn(&["run", "no/such/tree.yaml"]);
    assert!(!ok && err.contains("no/such/tree.yaml"), "{err}");
    let (ok, _, err) = cairn(&["run", "--stones", "0"]);
    assert!(!ok && err.contains("at least one stone"), "{err}");
    let (ok, _, err) = cairn(&["plan-wall", "--stones", "40", "--out", dir.join("s.yaml").to_str().unwrap()]);
    assert!(!ok && err.contains("the dump holds"), "{err}");
    // A plan for a few stones: the scenario it writes checks.
    let s = dir.join("plan.yaml");
    let (ok, out, err) = cairn(&["plan-wall", "--stones", "3", "--seed", "4", "--out", s.to_str().unwrap()]);
    assert!(ok && out.contains("course 0"), "{out}{err}");
    let (ok, out, err) = cairn(&["check", s.to_str().unwrap()]);
    assert!(ok, "{out}{err}");
    std::fs::remove_dir_all(&dir).ok();
}
