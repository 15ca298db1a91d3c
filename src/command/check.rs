//! `cairn check FILE...`: validate catalog manifests, wall plans, scenarios and machine
//! descriptions (the kind is read from the file's top-level keys), every error with its
//! file, line, column and field.

use anyhow::Result;
use cairn_drivers::format::Document;
use cairn_drivers::format::plan::WallPlan;
use cairn_drivers::format::scenario::Scenario;
use cairn_drivers::format::{FormatError, read_text};
use cairn_drivers::machine::MachineDescription;
use cairn_drivers::stone::catalog::Catalog;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Arguments of `cairn check`.
#[derive(clap::Args)]
pub struct Args {
    /// Files to check.
    #[arg(required = true)]
    files: Vec<PathBuf>,
}

/// Which format a file is, from its top-level keys.
fn kind_of(text: &str) -> &'static str {
    let top: Vec<&str> = text
        .lines()
        .filter(|l| !l.starts_with([' ', '\t', '#', '-']) && l.contains(':'))
        .filter_map(|l| l.split(':').next())
        .collect();
    if top.contains(&"world") || top.contains(&"task") {
        "scenario"
    } else if top.contains(&"joints") {
        "machine"
    } else if top.contains(&"density") || text.contains("mesh:") || text.contains("procedural:") {
        "catalog"
    } else {
        "wall-plan"
    }
}

fn check(path: &Path) -> Result<&'static str, FormatError> {
    let text = read_text(path)?;
    let file = path.display().to_string();
    let kind = kind_of(&text);
    match kind {
        "scenario" => Scenario::load(path).map(drop),
        "machine" => MachineDescription::from_yaml(&text, &file).map(drop),
        "catalog" => Catalog::load(path).map(drop),
        _ => WallPlan::from_yaml(&text, &file).map(drop),
    }?;
    Ok(kind)
}

/// Runs `cairn check`.
pub fn run(args: Args) -> Result<ExitCode> {
    let mut bad = 0;
    for f in &args.files {
        match check(f) {
            Ok(kind) => println!("{}: ok ({kind})", f.display()),
            Err(e) => {
                bad += 1;
                eprintln!("{e}");
            }
        }
    }
    Ok(if bad == 0 { ExitCode::SUCCESS } else { ExitCode::FAILURE })
}
