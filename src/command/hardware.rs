//! `cairn hardware --config FILE [--fake]`: run the hardware bridge — our protocol on one side,
//! the machine's ROS 2 controllers through zenoh-bridge-ros2dds on the other — until killed.
//! `--fake` also starts the scripted stand-in for the controllers in this process, to try the
//! bridge without a machine.

use anyhow::{Context, Result};
use cairn_drivers::format::Document;
use cairn_drivers::format::hardware::HardwareConfig;
use cairn_drivers::hardware::HardwareBridge;
use cairn_drivers::hardware::fake::{FakeController, FakeMachine};
use cairn_drivers::machine::MachineDescription;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `cairn hardware`.
#[derive(clap::Args)]
pub struct Args {
    /// The bridge's configuration (see drivers/config/heap-hardware.yaml).
    #[arg(long)]
    config: PathBuf,
    /// Also run the scripted fake controllers here (a stand-in for the machine).
    #[arg(long)]
    fake: bool,
}

/// Runs `cairn hardware`.
pub fn run(a: Args) -> Result<ExitCode> {
    let config = HardwareConfig::read(&a.config)?;
    let machine = MachineDescription::heap()?;
    let file = a.config.display().to_string();
    let mut c = cairn_drivers::format::Checker::new(&file);
    config.check_machine(&machine, &mut c);
    c.finish(())?;
    let session = config.link.to_link().open()?;
    let _fake = if a.fake {
        let q = cairn_drivers::sim::carry_pose();
        Some(
            FakeController::spawn(&session, &config.controller, FakeMachine::new(&machine, &config, &q.0))
                .map_err(|e| anyhow::anyhow!("fake controller: {e}"))?,
        )
    } else {
        None
    };
    let _bridge = HardwareBridge::spawn(&session, machine, config.clone())
        .with_context(|| format!("starting the bridge from {}", a.config.display()))?;
    let listen: Vec<&str> = config.link.listen.iter().map(|e| e.value.as_str()).collect();
    let connect: Vec<&str> = config.link.connect.iter().map(|e| e.value.as_str()).collect();
    println!(
        "bridging `{}` to {}{}; listening on [{}], connected to [{}]",
        config.machine.value,
        config.controller.arm_action.value,
        if a.fake { " (fake controllers in this process)" } else { "" },
        listen.join(", "),
        connect.join(", ")
    );
    loop {
        std::thread::sleep(std::time::Duration::from_secs(3600));
    }
}
