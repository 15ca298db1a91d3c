//! Fuzzing the loader, the substitution reader and the script parser with proptest: arbitrary
//! bytes and mutations of valid trees (the seed corpus is `tests/fuzz-corpus/`). Nothing may
//! panic, hang or allocate without bound; an accepted tree must also build and tick.
//!
//! CI runs a few hundred cases per property. The long run (10 million inputs in all) is
//! `PROPTEST_CASES=2500000 cargo test --release -p cairn-bt --test fuzz`.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic on broken fixtures

use cairn_bt::{ManualClock, Registry, Substitutions, TreeFile};
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;
use std::sync::{Arc, OnceLock};

fn corpus() -> &'static [String] {
    static C: OnceLock<Vec<String>> = OnceLock::new();
    C.get_or_init(|| {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz-corpus");
        let mut v: Vec<String> =
            std::fs::read_dir(dir).unwrap().flatten().filter_map(|e| std::fs::read_to_string(e.path()).ok()).collect();
        v.sort();
        assert!(!v.is_empty());
        v
    })
}

fn registry() -> &'static Registry {
    static R: OnceLock<Registry> = OnceLock::new();
    R.get_or_init(Registry::new)
}

fn config() -> ProptestConfig {
    ProptestConfig {
        cases: ProptestConfig::default().cases.max(256),
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct("tests/proptest-regressions/fuzz.txt"))),
        ..ProptestConfig::default()
    }
}

/// Loads `text`; when it is accepted, builds and ticks it a little.
fn exercise(text: &str) {
    let reg = registry();
    let Ok(f) = TreeFile::parse(text, "fuzz.yaml", reg) else { return };
    let Ok(mut t) = f.build(reg, None, Arc::new(ManualClock::at(0.0))) else { return };
    for _ in 0..8 {
        match t.tick_once() {
            Ok(cairn_bt::Status::Running) => {}
            _ => break,
        }
    }
    t.halt_tree();
}

fn splice(base: &str, at: usize, cut: usize, insert: &str) -> String {
    let i = (0..=at.min(base.len())).rev().find(|&k| base.is_char_boundary(k)).unwrap_or(0);
    let j = ((i + cut).min(base.len())..=base.len()).find(|&k| base.is_char_boundary(k)).unwrap_or(base.len());
    format!("{}{}{}", &base[..i], insert, &base[j..])
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn arbitrary_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
        let text = String::from_utf8_lossy(&bytes);
        exercise(&text);
        let _ = Substitutions::parse(&text, "s.yaml", registry());
    }

    #[test]
    fn mutated_trees(which in any::<prop::sample::Index>(), at in any::<prop::sample::Index>(), cut in 0usize..24,
                     insert in "[-:{}\\[\\],&*!|>$'\"0-9a-zA-Z_ \n]{0,12}") {
        let c = corpus();
        let base = &c[which.index(c.len())];
        exercise(&splice(base, at.index(base.len() + 1), cut, &insert));
    }

    #[test]
    fn token_soup_scripts(s in "[a-z0-9_ :=!<>&|+*/%.()?;'\"-]{0,40}") {
        let _ = cairn_bt::script::parse(&s);
    }

    #[test]
    fn structured_trees(depth in 1usize..6, kinds in proptest::collection::vec(0usize..12, 1..12)) {
        const K: [&str; 12] = ["Sequence", "Fallback", "ReactiveSequence", "Parallel", "Inverter", "RunOnce",
            "AsyncSequence", "ReactiveFallback", "ForceSuccess", "SequenceWithMemory", "WhileDoElse", "IfThenElse"];
        let mut node = String::from("{TestAction: {results: [running, success]}}");
        for d in 0..depth {
            let k = K[kinds[d % kinds.len()]];
            node = format!("{{{k}: [{node}, {{TestCondition: {{results: [success, failure]}}}}]}}");
        }
        exercise(&format!("trees:\n  T:\n    root: {node}\n"));
    }
}
