//! `cairn grasp-data --cases A-B --out DIR [--stones DIR]`: the learned force-closure
//! classifier's training data — the planner's hypotheses on generated scenes (seeds A to B),
//! each with its grasp image and the analytic test's label, written as `.npy` arrays.
//! `scripts/train-grasp-classifier` runs it and trains the model.

use super::plan_grasp::load_stone;
use anyhow::{Context, Result, bail};
use cairn_drivers::machine::MachineDescription;
use cairn_drivers::scene::{SceneParams, generate};
use cairn_skills::grasp::case::case_from_scene;
use cairn_skills::grasp::dataset::Dataset;
use cairn_skills::grasp::detect::DetectParams;
use cairn_skills::grasp::plan::PlanParams;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

/// Arguments of `cairn grasp-data`.
#[derive(clap::Args)]
pub struct Args {
    /// Scene seeds, `A-B` (inclusive) or one number.
    #[arg(long)]
    cases: String,
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
    /// Replace each scene's stone by these meshes (OBJ/PLY), in turn, scaled to 0.8–1.4 m.
    #[arg(long)]
    stones: Option<PathBuf>,
    /// Surface samples per case.
    #[arg(long, default_value_t = 400)]
    samples: usize,
    /// Most hypotheses kept per case.
    #[arg(long, default_value_t = 300)]
    per_case: usize,
}

fn parse_range(s: &str) -> Result<(u64, u64)> {
    let (a, b) = s.split_once('-').unwrap_or((s, s));
    let (a, b): (u64, u64) = (a.trim().parse()?, b.trim().parse()?);
    if a > b {
        bail!("--cases {s}: the first seed is after the last");
    }
    Ok((a, b))
}

/// Runs `cairn grasp-data`.
pub fn run(a: Args) -> Result<ExitCode> {
    let (first, last) = parse_range(&a.cases).with_context(|| format!("--cases {}", a.cases))?;
    let meshes: Vec<PathBuf> = match &a.stones {
        None => Vec::new(),
        Some(dir) => {
            let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
                .with_context(|| format!("reading {}", dir.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "obj" || x == "ply"))
                .collect();
            v.sort();
            if v.is_empty() {
                bail!("{}: no OBJ or PLY meshes", dir.display());
            }
            v
        }
    };
    let g = MachineDescription::heap()?.gripper;
    let mut data = Dataset::default();
    let t0 = Instant::now();
    for (k, seed) in (first..=last).enumerate() {
        let scene = generate(&SceneParams { seed, ..SceneParams::default() }).context("generating the scene")?;
        let replacement = match meshes.get(k % meshes.len().max(1)) {
            Some(path) if !meshes.is_empty() => {
                let size = 0.8 + 0.6 * ((seed * 7919) % 101) as f64 / 100.0;
                Some(load_stone(path, size)?)
            }
            _ => None,
        };
        let case = case_from_scene(&scene, replacement).map_err(anyhow::Error::msg)?;
        let p = PlanParams {
            detect: DetectParams { samples: a.samples, seed, ..DetectParams::default() },
            ..PlanParams::default()
        };
        let n = data.add_case(seed as u32, &case, &g, &p, a.per_case)?;
        let closed = data.label[data.len() - n..].iter().filter(|&&l| l == 1).count();
        eprintln!("case {seed}: {n} hypotheses, {closed} force-closed ({:.0} s)", t0.elapsed().as_secs_f64());
    }
    data.write(&a.out).with_context(|| format!("writing {}", a.out.display()))?;
    let closed = data.label.iter().filter(|&&l| l == 1).count();
    println!(
        "{} hypotheses ({} force-closed) from {} cases in {}",
        data.len(),
        closed,
        last - first + 1,
        a.out.display()
    );
    Ok(ExitCode::SUCCESS)
}
