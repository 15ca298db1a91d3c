//! `cairn tick FILE [--tree ID] [--max-ticks N] [--trace FILE|-] [--counts]`: run a tree with
//! the built-in and test nodes only (no machine) until its root returns or N ticks pass.
//!
//! Time: by default a simulated clock that advances `--period` seconds per tick (or less, to
//! the next deadline a node asked for), and not at all before a tick a node requested — so a
//! requested re-tick is the next tick, and runs are exactly reproducible. `--realtime` uses
//! the wall clock and really waits. Exit status: 0 when the root succeeded, 1 when it failed
//! (or was skipped), 2 when the tick limit was reached, 1 on a load or run-time error.

use anyhow::{Context, Result};
use cairn_bt::trace::JsonTrace;
use cairn_bt::{Clock, ManualClock, Status, TreeFile, WallClock};
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;

/// Arguments of `cairn tick`.
#[derive(clap::Args)]
pub struct Args {
    /// The tree file.
    file: PathBuf,
    /// The tree to run (default: the file's `main`).
    #[arg(long)]
    tree: Option<String>,
    /// Stop after this many ticks.
    #[arg(long, default_value_t = 10_000)]
    max_ticks: u64,
    /// Write the JSON-lines trace here (`-`: standard output).
    #[arg(long)]
    trace: Option<String>,
    /// Add every node's status and tick/halt counts to each tick's last line.
    #[arg(long)]
    counts: bool,
    /// Seconds between ticks.
    #[arg(long, default_value_t = 0.02)]
    period: f64,
    /// Use the wall clock and wait between ticks.
    #[arg(long)]
    realtime: bool,
    /// Set a main-tree input: `key=value` (value read as YAML: 3, 2.5, true, text).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Replace nodes by path before running: a YAML mapping of pattern (`*`, `**`) → node.
    #[arg(long)]
    substitute: Option<PathBuf>,
    /// Write the transition log (JSON lines with clock time) to FILE.
    #[arg(long)]
    log: Option<PathBuf>,
    /// Print the tree with every node's status after each tick.
    #[arg(long)]
    watch: bool,
}

/// Runs `cairn tick`.
pub fn run(a: Args) -> Result<ExitCode> {
    let reg = crate::command::registry();
    let file = match TreeFile::load(&a.file, &reg) {
        Ok(f) => f,
        Err(e) => {
            eprintln!("{e}");
            return Ok(ExitCode::FAILURE);
        }
    };
    let manual = ManualClock::at(0.0);
    let clock: Arc<dyn Clock> = if a.realtime { Arc::new(WallClock::default()) } else { Arc::new(manual.clone()) };
    let subst = match &a.substitute {
        Some(p) => match cairn_bt::Substitutions::load(p, &reg) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("{e}");
                return Ok(ExitCode::FAILURE);
            }
        },
        None => cairn_bt::Substitutions::default(),
    };
    let mut tree = match file.build_with(&reg, a.tree.as_deref(), clock.clone(), &subst) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("{e}");
            return Ok(ExitCode::FAILURE);
        }
    };
    for kv in &a.set {
        let (k, v) = kv.split_once('=').with_context(|| format!("--set {kv}: expected KEY=VALUE"))?;
        let value = crate::command::parse_scalar(v);
        anyhow::ensure!(tree.set(k, value), "--set {k}: the main tree has no key `{k}`");
    }
    let mut out: Option<Box<dyn Write + Send>> = match a.trace.as_deref() {
        None => None,
        Some("-") => Some(Box::new(std::io::stdout())),
        Some(p) => {
            Some(Box::new(std::io::BufWriter::new(std::fs::File::create(p).with_context(|| format!("creating {p}"))?)))
        }
    };
    if let Some(w) = out.take() {
        tree.add_observer(Box::new(JsonTrace::new(w, a.counts, false)));
    }
    if let Some(p) = &a.log {
        let f = std::fs::File::create(p).with_context(|| format!("creating {}", p.display()))?;
        tree.add_observer(Box::new(JsonTrace::new(std::io::BufWriter::new(f), false, true)));
    }
    if a.watch {
        tree.add_observer(Box::new(cairn_bt::trace::WatchView::new(std::io::stdout())));
    }
    let mut result = None;
    for i in 0..a.max_ticks {
        if i > 0 && !tree.wake_requested() {
            let now = clock.now();
            let next = tree.next_deadline().map_or(now + a.period, |d| d.min(now + a.period).max(now));
            if a.realtime {
                clock.wait_until(next, tree.wake_signal());
            } else {
                manual.set(next);
            }
        }
        match tree.tick_once() {
            Ok(Status::Running) => {}
            Ok(s) => {
                result = Some(s);
                break;
            }
            Err(e) => {
                tree.clear_observers();
                eprintln!("run-time error at tick {}: {e}", tree.tick_count());
                return Ok(ExitCode::FAILURE);
            }
        }
    }
    tree.clear_observers(); // flush the trace before the result line
    let ticks = tree.tick_count();
    let (word, code) = match result {
        Some(Status::Success) => ("success", 0),
        Some(s) => (s.as_str(), 1),
        None => {
            tree.halt_tree();
            ("running", 2)
        }
    };
    match a.trace.as_deref() {
        Some("-") => println!("{}", serde_json::json!({"tick": ticks, "result": word})),
        Some(p) => {
            let mut f = std::fs::OpenOptions::new().append(true).open(p)?;
            writeln!(f, "{}", serde_json::json!({"tick": ticks, "result": word}))?;
        }
        None => println!("{word} after {ticks} ticks ({:.3} s of tree time)", clock.now()),
    }
    Ok(ExitCode::from(code))
}
