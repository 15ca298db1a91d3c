//! Integration tests of the whole, one module per topic.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic on broken fixtures

mod cli;
mod fault;
mod formats;
mod grasp_physics;
mod grasp_planning;
mod hardware;
mod kinematics;
mod never_panics;
mod place;
mod reorient;
mod schemas;
mod sim;
mod stones;
mod trees;
mod wall;
mod wire;

use std::path::{Path, PathBuf};

/// A fixture file under tests/fixtures.
pub fn fixture(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures").join(rel)
}

/// The shared real-stone meshes (read in place, never copied into the project).
pub fn real_stones() -> Vec<PathBuf> {
    let dir = std::env::var_os("CAIRN_REAL_STONES")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/stones/real-18"));
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e} (set CAIRN_REAL_STONES to the real-18 folder)", dir.display()))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "obj"))
        .collect();
    files.sort();
    files
}
