//! `cairn machine [--file FILE] [--joints q1,q2,...]`: print the machine's joints and the
//! world pose of every link, sensor and the tool centre point at a joint state.

use anyhow::{Context, Result};
use cairn_drivers::format::Document;
use cairn_drivers::machine::{JointState, MachineDescription};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `cairn machine`.
#[derive(clap::Args)]
pub struct Args {
    /// A machine description (default: HEAP).
    #[arg(long)]
    file: Option<PathBuf>,
    /// Joint positions, comma-separated, in the order printed (default: zero / nearest limit).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    joints: Option<Vec<f64>>,
}

/// Runs `cairn machine`.
pub fn run(args: Args) -> Result<ExitCode> {
    let m = match &args.file {
        Some(f) => MachineDescription::read(f)?,
        None => MachineDescription::heap()?,
    };
    let fk = m.kinematics()?;
    let q = args.joints.map(JointState).unwrap_or_else(|| fk.zero_state());
    fk.check_limits(&q).context("joint state")?;
    println!("machine `{}`: {} moving joints", m.name, q.0.len());
    for ((name, v), lim) in fk.joint_names().iter().zip(&q.0).zip(fk.limits()) {
        println!("  {name:<10} {v:>8.4}  limits {}", lim.map_or("none".into(), |[a, b]| format!("[{a}, {b}]")));
    }
    let show = |name: &str, t: &cairn_drivers::geometry::Pose| {
        let v = t.translation.vector;
        let (r, p, y) = t.rotation.euler_angles();
        println!(
            "  {name:<12} xyz ({:>7.3}, {:>7.3}, {:>7.3})  rpy ({:>6.3}, {:>6.3}, {:>6.3})",
            v.x, v.y, v.z, r, p, y
        );
    };
    println!("world poses:");
    for (name, t) in fk.link_names().iter().zip(fk.link_poses(&q)?) {
        show(name, &t);
    }
    for l in &m.lidars {
        show(&format!("lidar:{}", l.name.value), &fk.sensor_pose(&q, &l.name.value)?);
    }
    show("tcp", &fk.tcp_pose(&q)?);
    Ok(ExitCode::SUCCESS)
}
