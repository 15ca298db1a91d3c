//! `cairn validate FILE...`: load and check tree files; exit 0 when all are valid, else 1
//! with every error (file:line:column: tree: node path: message).

use anyhow::Result;
use cairn_bt::TreeFile;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `cairn validate`.
#[derive(clap::Args)]
pub struct Args {
    /// Tree files.
    #[arg(required = true)]
    files: Vec<PathBuf>,
}

/// Runs `cairn validate`.
pub fn run(a: Args) -> Result<ExitCode> {
    let reg = crate::command::registry();
    let mut bad = 0;
    for f in &a.files {
        match TreeFile::load(f, &reg) {
            Ok(t) => {
                let trees: Vec<&str> = t.tree_names().collect();
                println!("{}: ok ({} trees: {}; {} nodes)", f.display(), trees.len(), trees.join(", "), t.node_count());
            }
            Err(e) => {
                bad += 1;
                eprintln!("{e}");
            }
        }
    }
    Ok(if bad == 0 { ExitCode::SUCCESS } else { ExitCode::FAILURE })
}
