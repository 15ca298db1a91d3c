//! `cairn run TREE [--scenario FILE | --seed N --stones N] [--connect ENDPOINT] [--realtime]
//! [--out DIR]`: the wall build — a seeded scenario (or the given one), the simulation driver
//! in-process on a loopback zenoh session (or a driver elsewhere), the tree ticked to its
//! end with progress on the terminal, and the report written.

use anyhow::{Result, anyhow};
use cairn_skills::wall::run::{Progress, RunOptions, run as run_build, write_report};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `cairn run`.
#[derive(clap::Args)]
pub struct Args {
    /// The tree file.
    #[arg(default_value = "trees/build_wall.yaml")]
    tree: PathBuf,
    /// A scenario file (default: a generated one).
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Seed of the generated scenario.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Stones of the generated scenario.
    #[arg(long, default_value_t = 10)]
    stones: usize,
    /// Plan the wall ignoring the stones' current orientations (as the paper's planner did).
    #[arg(long)]
    ignore_orientation: bool,
    /// Grasp samples per planning call (the paper's 2000).
    #[arg(long, default_value_t = 2000)]
    samples: usize,
    /// A driver elsewhere (e.g. `cairn sim` in another process), instead of the in-process one.
    #[arg(long)]
    connect: Option<String>,
    /// Pace the simulation to wall time.
    #[arg(long)]
    realtime: bool,
    /// The machine's name in the keys.
    #[arg(long, default_value = "heap")]
    machine: String,
    /// Where the report goes.
    #[arg(long, default_value = "out/build")]
    out: PathBuf,
}

/// Runs `cairn run`.
pub fn run(a: Args) -> Result<ExitCode> {
    let mut opts = RunOptions {
        tree: a.tree.clone(),
        scenario: a.scenario.clone(),
        connect: a.connect.clone(),
        realtime: a.realtime,
        machine_name: a.machine.clone(),
        ..RunOptions::default()
    };
    opts.build.seed = a.seed;
    opts.build.stones = a.stones;
    opts.build.wall.prefer_current = !a.ignore_orientation;
    opts.site.grasp.detect.samples = a.samples;
    let live = std::io::stderr().is_terminal();
    let mut last = String::new();
    let mut show = |p: &Progress| {
        let what = match &p.activity.stone {
            Some(s) => format!("{} {}", p.activity.skill, s.as_str()),
            None => p.activity.skill.clone(),
        };
        let line = format!(
            "placed {}/{} · failed {} · machine {:>5.0} s · {}",
            p.placed, p.planned, p.failed, p.machine_time, what
        );
        if live {
            eprint!("\r\x1b[2K{line}");
        } else if what != last {
            eprintln!("{line}");
        }
        last = what;
    };
    let (report, svg) = run_build(&opts, &mut show).map_err(|e| anyhow!(e))?;
    if live {
        eprintln!();
    }
    write_report(&a.out, &report, &svg).map_err(|e| anyhow!(e))?;
    println!(
        "{} of {} stones placed, {} grasp attempts, wall {}; report in {}/report.md",
        report.placed,
        report.planned,
        report.grasps[0],
        if report.standing { "standing" } else { "not standing" },
        a.out.display()
    );
    Ok(ExitCode::SUCCESS)
}
