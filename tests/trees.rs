//! Tree fixtures (`tests/trees/valid-*.yaml`, `invalid-*.yaml`), the shipped trees, and the
//! `cairn validate` / `cairn tick` commands. An invalid fixture lists the errors it must give
//! in `# expect: LINE:COL: TREE: NODE: message` comments, in order.

use cairn_bt::{Registry, TreeFile};
use std::path::{Path, PathBuf};
use std::process::Command;

fn fixtures(prefix: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/trees");
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.starts_with(prefix) && n.ends_with(".yaml"))
        })
        .collect();
    v.sort();
    v
}

fn shipped(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            shipped(&p, out);
        } else if p.extension().is_some_and(|x| x == "yaml") {
            out.push(p);
        }
    }
}

fn cairn(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_cairn")).args(args).output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn valid_fixtures_and_shipped_trees_validate() {
    let reg = cairn_skills::wall::run::registry();
    let mut files = fixtures("valid-");
    shipped(&Path::new(env!("CARGO_MANIFEST_DIR")).join("trees"), &mut files);
    assert!(files.len() >= 5, "{files:?}");
    for f in &files {
        if let Err(e) = TreeFile::load(f, &reg) {
            panic!("{}:\n{e}", f.display());
        }
    }
    let args: Vec<&str> = std::iter::once("validate").chain(files.iter().map(|p| p.to_str().unwrap())).collect();
    let (code, out, err) = cairn(&args);
    assert_eq!(code, 0, "{out}{err}");
}

#[test]
fn invalid_fixtures_give_exactly_the_expected_errors() {
    let reg = Registry::new();
    let files = fixtures("invalid-");
    assert!(files.len() >= 5);
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        let want: Vec<&str> = text.lines().filter_map(|l| l.strip_prefix("# expect: ")).collect();
        assert!(!want.is_empty(), "{} lists no `# expect:`", f.display());
        let err = TreeFile::load(f, &reg).expect_err(&f.display().to_string());
        let got: Vec<String> = err.0.iter().map(|d| d.to_string()).collect();
        assert_eq!(got.len(), want.len(), "{}:\n{}", f.display(), got.join("\n"));
        for (g, w) in got.iter().zip(&want) {
            let prefix = format!("{}:{w}", f.display());
            assert!(g.starts_with(&prefix), "\n got: {g}\nwant: {prefix}");
        }
        let (code, _, stderr) = cairn(&["validate", f.to_str().unwrap()]);
        assert_eq!(code, 1);
        assert_eq!(stderr.lines().count(), want.len(), "{stderr}");
    }
}

#[test]
fn tick_writes_the_documented_trace() {
    let f = fixtures("valid-retry").remove(0);
    let (code, out, err) = cairn(&["tick", f.to_str().unwrap(), "--trace", "-", "--counts"]);
    assert_eq!(code, 0, "{err}");
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines[0], r#"{"tick":1,"node":"main","from":"idle","to":"running"}"#);
    assert_eq!(*lines.last().unwrap(), r#"{"tick":5,"result":"success"}"#);
    let ends: Vec<serde_json::Value> = lines
        .iter()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .filter(|v| v.get("root").is_some())
        .collect();
    assert_eq!(ends.len(), 5);
    let last = &ends[4];
    let action = last["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|n| n["node"] == "main/RetryUntilSuccessful[1]/TestAction[0]")
        .unwrap();
    assert_eq!(action["ticks"], 3);
    assert_eq!(action["halts"], 0);
    assert_eq!(action["status"], "idle");
}

#[test]
fn tick_counts_a_requested_retick_as_the_next_tick_and_marks_halts() {
    let dir = std::env::temp_dir().join(format!("cairn-tick-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("t.yaml");
    std::fs::write(&f, "trees:\n  T:\n    root:\n      Timeout:\n        seconds: 0.05\n        child:\n          Repeat:\n            num_cycles: 2\n            child: {TestAction: {results: [success, running]}}\n").unwrap();
    let (code, out, _) = cairn(&["tick", f.to_str().unwrap(), "--trace", "-"]);
    assert_eq!(code, 1, "{out}");
    // Tick 1: the child succeeds, Repeat yields; tick 2 (the re-tick, same clock time): the
    // child runs; at 0.06 s the Timeout halts it.
    assert!(
        out.contains(r#"{"tick":2,"node":"Timeout[0]/Repeat[0]/TestAction[0]","from":"idle","to":"running"}"#),
        "{out}"
    );
    assert!(out.contains(r#""from":"running","to":"idle","halted":true"#), "{out}");
    assert!(out.trim_end().ends_with(r#""result":"failure"}"#), "{out}");
    let (code, out, _) = cairn(&["tick", f.to_str().unwrap(), "--max-ticks", "2"]);
    assert_eq!(code, 2, "{out}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn tick_substitutes_logs_and_watches() {
    let dir = std::env::temp_dir().join(format!("cairn-subst-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let tree = dir.join("t.yaml");
    std::fs::write(&tree, "trees:\n  T:\n    root:\n      Sequence:\n        name: main\n        children:\n          - AlwaysFailure: {name: plan}\n          - TestAction: {results: [running, success]}\n").unwrap();
    let sub = dir.join("sub.yaml");
    std::fs::write(&sub, "\"main/plan\": AlwaysSuccess\n").unwrap();
    let (code, _, _) = cairn(&["tick", tree.to_str().unwrap()]);
    assert_eq!(code, 1);
    let log = dir.join("log.jsonl");
    let (code, out, err) = cairn(&[
        "tick",
        tree.to_str().unwrap(),
        "--substitute",
        sub.to_str().unwrap(),
        "--log",
        log.to_str().unwrap(),
        "--watch",
    ]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("── tick 2"), "{out}");
    assert!(out.contains("[✓] plan (AlwaysSuccess)"), "{out}");
    let log = std::fs::read_to_string(&log).unwrap();
    let first: serde_json::Value = serde_json::from_str(log.lines().next().unwrap()).unwrap();
    assert_eq!(first["node"], "main");
    assert!(first["time"].is_number());
    let (code, out, _) = cairn(&["schema"]);
    assert_eq!(code, 0);
    assert!(out.contains("\"RetryUntilSuccessful\""));
    let _ = std::fs::remove_dir_all(&dir);
}
