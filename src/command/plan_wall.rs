//! `cairn plan-wall [--seed N] [--stones N] [--ignore-orientation] [--census] [--out FILE]`:
//! generates the build scenario — a seeded dump of procedural boulders settled in rapier —
//! and plans its wall course by course, each stone settled onto the ground and the stones
//! below; writes the scenario (catalog and plan inline) and prints the plan. `--census` also
//! plans grasps for every stone on the ground truth and counts those needing reorientation.

use anyhow::{Context, Result, anyhow};
use cairn_drivers::format::Document;
use cairn_drivers::machine::MachineDescription;
use cairn_skills::grasp::plan::PlanParams;
use cairn_skills::wall::scenario::{BuildParams, generate, reorientation_census};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `cairn plan-wall`.
#[derive(clap::Args)]
pub struct Args {
    /// Seed of the scenario.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Stones in the dump.
    #[arg(long, default_value_t = 10)]
    stones: usize,
    /// Lay every stone flat at a seeded yaw, ignoring how it lies now (the paper's planner).
    #[arg(long)]
    ignore_orientation: bool,
    /// Count the stones that need reorientation (grasp planning on the ground truth).
    #[arg(long)]
    census: bool,
    /// Where the scenario goes.
    #[arg(long, default_value = "out/wall/scenario.yaml")]
    out: PathBuf,
}

/// Runs `cairn plan-wall`.
pub fn run(a: Args) -> Result<ExitCode> {
    let mut p = BuildParams { seed: a.seed, stones: a.stones, ..BuildParams::default() };
    p.wall.prefer_current = !a.ignore_orientation;
    let b = generate(&p).map_err(|e| anyhow!(e))?;
    if let Some(dir) = a.out.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    std::fs::write(&a.out, b.scenario.to_yaml()).with_context(|| format!("writing {}", a.out.display()))?;
    println!(
        "wall plan, seed {} ({}): {} stones in {} courses → {}",
        a.seed,
        if a.ignore_orientation { "stones laid flat" } else { "current orientations kept" },
        b.wall.plan.stones.len(),
        b.wall.course.iter().max().map_or(0, |c| c + 1),
        a.out.display()
    );
    let census = if a.census {
        Some(reorientation_census(&b, &MachineDescription::heap()?, &PlanParams::default()).map_err(|e| anyhow!(e))?)
    } else {
        None
    };
    for (k, (ps, course)) in b.wall.plan.stones.iter().zip(&b.wall.course).enumerate() {
        let t = ps.t_world_stone().translation.vector;
        let mass = b.catalog.get(&ps.id.value).map_or(0.0, |s| s.mass());
        let reo = census
            .as_ref()
            .map_or(String::new(), |c| if c[k] { "  needs reorientation".into() } else { "  direct".into() });
        println!(
            "  {:<5} course {course}  {mass:>5.0} kg  at ({:>5.2}, {:>5.2}, {:>4.2}){reo}",
            ps.id.value, t.x, t.y, t.z
        );
    }
    for (id, why) in &b.wall.left_out {
        println!("  {:<5} left out: {why}", id);
    }
    if let Some(c) = census {
        let n = c.iter().filter(|x| **x).count();
        println!(
            "needing reorientation: {n} of {} ({:.0} %; the paper: 52 %)",
            c.len(),
            100.0 * n as f64 / c.len().max(1) as f64
        );
    }
    Ok(ExitCode::SUCCESS)
}
