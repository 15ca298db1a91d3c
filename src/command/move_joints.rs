//! `cairn move --connect ENDPOINT --to JOINT=VALUE,... --seconds S [--machine NAME]`: a
//! minimal commander — connect to a driver, send one joint trajectory, follow it to its end.

use anyhow::{Context, Result, anyhow, bail};
use cairn_drivers::client::{MachineClient, Pacing};
use cairn_drivers::link::LinkConfig;
use cairn_drivers::wire::messages::Action;
use cairn_drivers::wire::ros::JointTrajectory;
use std::process::ExitCode;
use std::time::Duration;

/// Arguments of `cairn move`.
#[derive(clap::Args)]
pub struct Args {
    /// The driver's endpoint.
    #[arg(long, default_value = "tcp/127.0.0.1:7447")]
    connect: String,
    /// `peer` (default: talk directly) or `client` (of a zenohd router, for several hosts).
    #[arg(long, default_value = "peer")]
    mode: String,
    /// The machine's name in the keys.
    #[arg(long, default_value = "heap")]
    machine: String,
    /// Joint targets, e.g. `turn=0.5,boom=-0.6`.
    #[arg(long, value_delimiter = ',', required = true)]
    to: Vec<String>,
    /// Duration of the move, s.
    #[arg(long)]
    seconds: f64,
}

/// Runs `cairn move`.
pub fn run(a: Args) -> Result<ExitCode> {
    let mut names = Vec::new();
    let mut values = Vec::new();
    for t in &a.to {
        let (n, v) = t.split_once('=').ok_or_else(|| anyhow!("`{t}`: want JOINT=VALUE"))?;
        names.push(n.trim());
        values.push(v.trim().parse::<f64>().with_context(|| format!("`{t}`: the value is not a number"))?);
    }
    if !(a.seconds > 0.0 && a.seconds.is_finite()) {
        bail!("--seconds must be positive");
    }
    let link = LinkConfig { mode: a.mode.parse()?, ..LinkConfig::connecting(&a.connect) };
    let session = link.open()?;
    let client = MachineClient::connect(&session, &a.machine, Pacing::Free, Duration::from_secs(10))?;
    let move_ = client.send(Action::Trajectory(JointTrajectory::to(&names, &values, a.seconds)))?;
    println!("sent command {}", move_.id);
    move_.wait(Duration::from_secs_f64(a.seconds * 4.0 + 30.0))?;
    println!("done at machine time {:.3} s", client.clock().unwrap_or(0.0));
    Ok(ExitCode::SUCCESS)
}
