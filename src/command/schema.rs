//! `cairn schema KIND`: print the JSON Schema of a file format.

use anyhow::{Result, bail};
use cairn_drivers::format::{SCHEMA_KINDS, schema_for_kind};
use std::process::ExitCode;

/// Arguments of `cairn schema`.
#[derive(clap::Args)]
pub struct Args {
    /// `tree` (default: every registered node type and its ports, for editors), or one of
    /// the file formats: catalog, wall-plan, scenario, machine, hardware.
    #[arg(default_value = "tree")]
    kind: String,
}

/// Runs `cairn schema`.
pub fn run(args: Args) -> Result<ExitCode> {
    if args.kind == "tree" {
        print!("{}", cairn_bt::schema::tree_schema_text(&crate::command::registry()));
        return Ok(ExitCode::SUCCESS);
    }
    match schema_for_kind(&args.kind) {
        Some(s) => {
            print!("{s}");
            Ok(ExitCode::SUCCESS)
        }
        None => bail!("unknown kind `{}`; expected tree or one of {}", args.kind, SCHEMA_KINDS.join(", ")),
    }
}
