//! `cairn`: the command line. Parses and dispatches; every subcommand lives in `command/`.

mod command;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Behaviour-tree orchestration of an autonomous excavator building dry-stone walls.
#[derive(Parser)]
#[command(name = "cairn", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Inspect stone meshes: units, size, repairs, mass.
    Stones(command::stones::Args),
    /// Generate a seeded scene (dump area and wall course) and write its files.
    Scene(command::scene::Args),
    /// Check catalog, wall plan, scenario and machine files; exit 1 on any error.
    Check(command::check::Args),
    /// Print the JSON Schema of tree files (default) or of a file format.
    Schema(command::schema::Args),
    /// Show the machine description and its forward kinematics.
    Machine(command::machine::Args),
    /// Check behaviour-tree files; exit 1 with every error.
    Validate(command::validate::Args),
    /// Run a tree with the built-in and test nodes (no machine).
    Tick(command::tick::Args),
    /// Run the simulation driver as its own process.
    Sim(command::sim::Args),
    /// Plan grasps for one stone in a generated scene; print the stages and the best grasps.
    PlanGrasp(command::plan_grasp::Args),
    /// Write the learned grasp classifier's training data (hypotheses, images, analytic labels).
    GraspData(command::grasp_data::Args),
    /// Build a wall: run a tree (default trees/build_wall.yaml) against the simulated excavator.
    Run(command::run::Args),
    /// Generate the build scenario and plan its wall (stones settled course by course).
    PlanWall(command::plan_wall::Args),
    /// Run the hardware bridge to a machine's ROS 2 controllers.
    Hardware(command::hardware::Args),
    /// Send one joint trajectory to a driver and follow it (a minimal commander).
    Move(command::move_joints::Args),
}

fn main() -> ExitCode {
    // Logs and spans to stderr, filtered by RUST_LOG (e.g. `RUST_LOG=cairn_bt=trace`).
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn"));
    tracing_subscriber::fmt().with_env_filter(filter).with_writer(std::io::stderr).init();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Stones(a) => command::stones::run(a),
        Command::Scene(a) => command::scene::run(a),
        Command::Check(a) => command::check::run(a),
        Command::Schema(a) => command::schema::run(a),
        Command::Machine(a) => command::machine::run(a),
        Command::Validate(a) => command::validate::run(a),
        Command::Tick(a) => command::tick::run(a),
        Command::Sim(a) => command::sim::run(a),
        Command::Move(a) => command::move_joints::run(a),
        Command::Hardware(a) => command::hardware::run(a),
        Command::PlanGrasp(a) => command::plan_grasp::run(a),
        Command::GraspData(a) => command::grasp_data::run(a),
        Command::Run(a) => command::run::run(a),
        Command::PlanWall(a) => command::plan_wall::run(a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
