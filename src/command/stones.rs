//! `cairn stones inspect FILE...`: load meshes as the catalog does and report what was found.

use anyhow::Result;
use cairn_drivers::mesh::{self, Units, repair};
use cairn_drivers::stone::{GRANITE_DENSITY, Stone};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `cairn stones`.
#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    action: Action,
}

#[derive(clap::Subcommand)]
enum Action {
    /// Read meshes (OBJ, PLY), detect units, repair, and print the report and mass.
    Inspect {
        /// Mesh files.
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Units of the files (default: detected from size).
        #[arg(long, value_parser = parse_units)]
        units: Option<Units>,
        /// Scale each stone so its longest side is this many metres.
        #[arg(long)]
        size: Option<f64>,
        /// Density, kg/m³.
        #[arg(long, default_value_t = GRANITE_DENSITY)]
        density: f64,
    },
}

fn parse_units(s: &str) -> Result<Units, String> {
    match s {
        "m" => Ok(Units::M),
        "cm" => Ok(Units::Cm),
        "mm" => Ok(Units::Mm),
        _ => Err(format!("`{s}`: expected m, cm or mm")),
    }
}

/// Runs `cairn stones`.
pub fn run(args: Args) -> Result<ExitCode> {
    let Action::Inspect { files, units, size, density } = args.action;
    let mut failed = 0;
    for f in &files {
        match inspect(f, units, size, density) {
            Ok(text) => println!("{text}"),
            Err(e) => {
                failed += 1;
                println!("{}: REJECTED: {e}\n", f.display());
            }
        }
    }
    println!("{} of {} meshes usable", files.len() - failed, files.len());
    Ok(if failed == 0 { ExitCode::SUCCESS } else { ExitCode::FAILURE })
}

fn inspect(path: &std::path::Path, units: Option<Units>, size: Option<f64>, density: f64) -> Result<String> {
    let raw = mesh::read(path)?;
    let (fixed, report) = repair::repair(&raw, &repair::RepairOptions::default())?;
    let longest = fixed.longest_side();
    let (u, how) = match units {
        Some(u) => (u, "given"),
        None => (Units::detect(longest), "detected"),
    };
    let scale = size.map_or(u.to_metres(), |s| s / longest);
    let id = path.file_stem().and_then(|s| s.to_str()).unwrap_or("stone");
    let id = id
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() || "-_.".contains(c) { c } else { '_' })
        .take(64)
        .collect::<String>();
    let (stone, _) = Stone::from_mesh(id.parse()?, fixed.scaled(scale), density)?;
    let e = stone.extents();
    let m = stone.mass_properties();
    Ok(format!(
        "{}:\n{report}\n  units: {u} ({how}); longest side {longest:.4} {u} → ×{scale:.5} → {:.3} m\n  size: {:.3} × {:.3} × {:.3} m; volume {:.4} m³ (equivalent diameter {:.3} m); mass {:.0} kg at {density} kg/m³ ({:?})\n",
        path.display(),
        longest * scale,
        e.x,
        e.y,
        e.z,
        stone.volume(),
        m.equivalent_diameter(),
        stone.mass(),
        m.method,
    ))
}
