//! `cairn schema KIND`: print the JSON Schema of a file format.

use anyhow::{Result, bail};
use cairn_drivers::format::{SCHEMA_KINDS, schema_for_kind};
use std::process::ExitCode;

/// Arguments of `cairn schema`.
#[derive(clap::Args)]
pub struct Args {
    /// One of: catalog, wall-plan, scenario, machine.
    kind: String,
}

/// Runs `cairn schema`.
pub fn run(args: Args) -> Result<ExitCode> {
    match schema_for_kind(&args.kind) {
        Some(s) => {
            print!("{s}");
            Ok(ExitCode::SUCCESS)
        }
        None => bail!("unknown kind `{}`; expected one of {}", args.kind, SCHEMA_KINDS.join(", ")),
    }
}
