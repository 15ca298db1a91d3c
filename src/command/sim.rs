//! `cairn sim [--scenario FILE | --seed N | --resume SNAPSHOT] [--snapshot FILE [--every S]]
//! [--listen ENDPOINT] [--mode peer|client --connect ROUTER] [--machine NAME] [--realtime]`: run the simulation driver as its own
//! process, listening for a commander (until killed); optionally writing snapshots of its world
//! that a restarted driver resumes from.

use anyhow::{Context, Result, anyhow};
use cairn_drivers::link::LinkConfig;
use cairn_drivers::machine::MachineDescription;
use cairn_drivers::scene::{SceneParams, generate};
use cairn_drivers::sim::{SimDriver, SimOptions, world_stones};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `cairn sim`.
#[derive(clap::Args)]
pub struct Args {
    /// A scenario file (its world: stones, sensor noise, seed). Default: a generated scene.
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Seed of the generated scene (without --scenario).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Where to listen for the commander.
    #[arg(long, default_value = "tcp/127.0.0.1:7447")]
    listen: String,
    /// `peer` (default: talk directly) or `client` (of a zenohd router, for several hosts).
    #[arg(long, default_value = "peer")]
    mode: String,
    /// Also connect to this endpoint (a zenohd router; required with `--mode client`).
    #[arg(long)]
    connect: Option<String>,
    /// The machine's name in the keys.
    #[arg(long, default_value = "heap")]
    machine: String,
    /// Pace simulated time to wall time.
    #[arg(long)]
    realtime: bool,
    /// Resume from a snapshot (the same world; the clock goes on from it).
    #[arg(long, conflicts_with = "scenario")]
    resume: Option<PathBuf>,
    /// Write snapshots to this file (replaced atomically each time).
    #[arg(long)]
    snapshot: Option<PathBuf>,
    /// Seconds of wall time between snapshots.
    #[arg(long, default_value_t = 10.0, requires = "snapshot")]
    every: f64,
}

/// Runs `cairn sim`.
pub fn run(a: Args) -> Result<ExitCode> {
    let (world, catalog) = match &a.scenario {
        Some(f) => {
            let s = cairn_drivers::format::scenario::Scenario::load(f)?;
            (s.scenario.world, s.catalog)
        }
        None => {
            let s =
                generate(&SceneParams { seed: a.seed, ..SceneParams::default() }).context("generating the scene")?;
            (s.scenario.world, s.catalog)
        }
    };
    let stones = world_stones(&world, &catalog).map_err(|e| anyhow!(e))?;
    let mode: cairn_drivers::link::LinkMode = a.mode.parse()?;
    let client = mode == cairn_drivers::link::LinkMode::Client;
    if client && a.connect.is_none() {
        anyhow::bail!("--mode client needs --connect ROUTER (tcp/HOST:PORT of a zenohd)");
    }
    let link = LinkConfig {
        mode,
        // A client does not listen: it reaches everyone through the router.
        listen: if client { Vec::new() } else { vec![a.listen.clone()] },
        connect: a.connect.iter().cloned().collect(),
        ..LinkConfig::default()
    };
    let session = link.open()?;
    let opts = SimOptions {
        machine_name: a.machine.clone(),
        realtime: a.realtime,
        dt: 1.0 / world.physics.step_hz,
        around: cairn_drivers::sim::world::Surroundings {
            terrain: world.terrain.clone(),
            physics: world.physics.clone(),
        },
        noise: world.sensor_noise.clone(),
        seed: world.seed,
        ..SimOptions::default()
    };
    let driver = match &a.resume {
        Some(f) => {
            let bytes = std::fs::read(f).with_context(|| format!("reading {}", f.display()))?;
            let d = SimDriver::resume(&session, MachineDescription::heap()?, &bytes, opts)
                .with_context(|| format!("resuming from {}", f.display()))?;
            println!("resumed `{}` from {}; {}", a.machine, f.display(), where_(&link));
            d
        }
        None => {
            let d = SimDriver::spawn(&session, MachineDescription::heap()?, &stones, opts)?;
            println!("simulating `{}` with {} stones; {}", a.machine, stones.len(), where_(&link));
            d
        }
    };
    let every = std::time::Duration::from_secs_f64(if a.every > 0.1 { a.every } else { 0.1 });
    loop {
        std::thread::sleep(if a.snapshot.is_some() { every } else { std::time::Duration::from_secs(3600) });
        if let Some(f) = &a.snapshot {
            let bytes = driver.snapshot(std::time::Duration::from_secs(10))?;
            let part = f.with_extension("part");
            std::fs::write(&part, bytes).with_context(|| format!("writing {}", part.display()))?;
            std::fs::rename(&part, f).with_context(|| format!("writing {}", f.display()))?;
        }
    }
}

/// Where the driver can be reached, for the start-up line.
fn where_(link: &LinkConfig) -> String {
    match (link.listen.first(), link.connect.first()) {
        (Some(l), Some(c)) => format!("listening on {l}, connected to {c}"),
        (Some(l), None) => format!("listening on {l}"),
        (None, Some(c)) => format!("through the router at {c}"),
        (None, None) => "not reachable (no endpoint)".into(),
    }
}
