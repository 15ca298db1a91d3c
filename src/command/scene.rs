//! `cairn scene [--seed N] [--stones N] [--out DIR]`: generate a seeded scene, write the
//! scenario (catalog and plan inline) and every stone's mesh, and print a summary. Until the
//! wall build lands, this is the main job.

use anyhow::{Context, Result};
use cairn_drivers::format::Document;
use cairn_drivers::format::scenario::{Scenario, Source};
use cairn_drivers::machine::MachineDescription;
use cairn_drivers::mesh;
use cairn_drivers::scene::{SceneParams, generate};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `cairn scene`.
#[derive(clap::Args)]
pub struct Args {
    /// Seed of the scene.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Stones in the wall course.
    #[arg(long, default_value_t = 3)]
    course: usize,
    /// Extra loose stones in the dump.
    #[arg(long, default_value_t = 3)]
    loose: usize,
    /// Leave the wall empty (every plan stone in the dump).
    #[arg(long)]
    empty_wall: bool,
    /// Output folder.
    #[arg(long, default_value = "out/scene")]
    out: PathBuf,
}

/// Runs `cairn scene`.
pub fn run(a: Args) -> Result<ExitCode> {
    let params = SceneParams {
        seed: a.seed,
        course_stones: a.course,
        extra_loose: a.loose,
        prebuilt: !a.empty_wall,
        ..SceneParams::default()
    };
    let scene = generate(&params)?;
    std::fs::create_dir_all(a.out.join("stones")).with_context(|| format!("creating {}", a.out.display()))?;
    let path = a.out.join("scenario.yaml");
    std::fs::write(&path, scene.scenario.to_yaml()).with_context(|| format!("writing {}", path.display()))?;
    for s in scene.catalog.iter() {
        mesh::write(&a.out.join("stones").join(format!("{}.ply", s.id())), s.mesh())?;
    }
    // Read back what we wrote, as a user's tool would.
    let loaded = Scenario::load(&path)?;
    let heap = MachineDescription::heap()?;
    let fk = heap.kinematics()?;
    let reach = fk.tcp_pose(&fk.zero_state())?.translation.vector;
    println!("scene seed {} → {}", a.seed, path.display());
    println!("machine `{}`: TCP at zero state ({:.2}, {:.2}, {:.2}) m", heap.name, reach.x, reach.y, reach.z);
    let built = &loaded.scenario.task.built;
    let mut total = 0.0;
    for ws in &loaded.scenario.world.stones {
        let s = loaded.catalog.get(&ws.id).context("stone not in catalog")?;
        total += s.mass();
        let p = ws.pose.to_pose().translation.vector;
        let e = s.extents();
        let role = if built.iter().any(|b| b.value == ws.id.value) { "built" } else { "loose" };
        println!(
            "  {:<5} {role:<5} {:>6.0} kg  {:.2}×{:.2}×{:.2} m  at ({:>5.2}, {:>5.2}, {:>4.2})",
            ws.id.value,
            s.mass(),
            e.x,
            e.y,
            e.z,
            p.x,
            p.y,
            p.z
        );
    }
    if let Source::Inline(plan) = &loaded.scenario.task.wall_plan
        && let Some(t) = plan.stones.last()
    {
        let p = t.t_world_stone().translation.vector;
        println!("to place: {} at ({:.2}, {:.2}, {:.2}) between its neighbours", t.id.value, p.x, p.y, p.z);
    }
    println!(
        "{} stones, {:.0} kg in all, mean {:.0} kg",
        loaded.scenario.world.stones.len(),
        total,
        total / loaded.scenario.world.stones.len().max(1) as f64
    );
    Ok(ExitCode::SUCCESS)
}
