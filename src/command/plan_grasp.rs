//! `cairn plan-grasp [--stone MESH [--size METRES] | --seed N] [--direct] [--samples N] [--json]
//! [--picture FILE]`: plan grasps for one stone in a generated scene — to be placed in the wall
//! course between built neighbours, lying in the dump — and print the time and count of each
//! stage and the best grasps. Exit 1 when no grasp survives (with the reason).

use anyhow::{Context, Result, bail};
use cairn_drivers::geometry::{Point, Pose, Vector};
use cairn_drivers::machine::MachineDescription;
use cairn_drivers::mesh::{self, repair};
use cairn_drivers::scene::{SceneParams, generate};
use cairn_drivers::stone::{GRANITE_DENSITY, Stone};
use cairn_skills::grasp::case::{GraspCase, case_from_scene};
use cairn_skills::grasp::closure::{force_closure, ray_mesh};
use cairn_skills::grasp::detect::DetectParams;
use cairn_skills::grasp::gripper::GripperModel;
use cairn_skills::grasp::learned::GraspNet;
use cairn_skills::grasp::plan::{Classifier, GraspPlan, PlanParams, PlannedGrasp, Removed};
use cairn_skills::grasp::rank::Tier;
use cairn_skills::kinematics::ArmIk;
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::time::Instant;

/// Arguments of `cairn plan-grasp`.
#[derive(clap::Args)]
pub struct Args {
    /// A stone mesh (OBJ or PLY, any unit) to plan for instead of the scene's procedural one.
    #[arg(long)]
    stone: Option<PathBuf>,
    /// With --stone: scale it so that its longest side is this long, m.
    #[arg(long, default_value_t = 1.0, requires = "stone")]
    size: f64,
    /// Seed of the generated scene (and of its procedural stone).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Let the stone lie at the pick site as it will in the wall (a direct case; by default it
    /// lies as the scene left it, which mostly needs reorientation).
    #[arg(long)]
    direct: bool,
    /// Surface samples (the paper's 2000).
    #[arg(long, default_value_t = 2000)]
    samples: usize,
    /// The force-closure test: the analytic one on the mesh, or the learned classifier (needs
    /// ONNX Runtime: scripts/setup).
    #[arg(long, value_enum, default_value_t = ClassifierArg::Analytic)]
    classifier: ClassifierArg,
    /// With --classifier learned or cascade: an ONNX model instead of the shipped one.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Keep grasps the arm cannot reach (by default they are dropped: inverse kinematics at
    /// the pick and at the desired pose).
    #[arg(long)]
    ignore_reach: bool,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
    /// Write an SVG picture: the stone, the hypotheses coloured by the stage that removed them,
    /// the chosen grasp.
    #[arg(long)]
    picture: Option<PathBuf>,
}

/// The force-closure tests.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ClassifierArg {
    /// Contacts on the mesh, friction cones, Ferrari–Canny epsilon.
    Analytic,
    /// The learned classifier (the shipped network, or `--model`), through ONNX Runtime.
    Learned,
    /// The learned classifier as a sieve (probability ≥ 0.1), then the analytic test on what
    /// passes.
    Cascade,
}

/// Runs `cairn plan-grasp`.
pub fn run(a: Args) -> Result<ExitCode> {
    if !(a.size.is_finite() && a.size > 0.0) {
        bail!("--size must be a positive length in metres");
    }
    if a.samples == 0 {
        bail!("--samples must be at least 1");
    }
    let scene = generate(&SceneParams { seed: a.seed, ..SceneParams::default() }).context("generating the scene")?;
    let replacement = match &a.stone {
        None => None,
        Some(path) => Some(load_stone(path, a.size)?),
    };
    let mut case = case_from_scene(&scene, replacement).map_err(anyhow::Error::msg)?;
    if a.direct {
        let lying = Pose::from_parts(case.pick.translation, case.place.rotation);
        case.pick = cairn_skills::grasp::case::resting(&case.stone, &lying, case.place_ground());
    }
    let machine = MachineDescription::heap()?;
    let classifier = match (a.classifier, &a.model) {
        (ClassifierArg::Analytic, None) => Classifier::Analytic,
        (ClassifierArg::Analytic, Some(_)) => bail!("--model needs --classifier learned or cascade"),
        (ClassifierArg::Learned | ClassifierArg::Cascade, model) => {
            let net = Arc::new(match model {
                None => GraspNet::shipped()?,
                Some(f) => GraspNet::from_file(f)?,
            });
            if a.classifier == ClassifierArg::Learned {
                Classifier::Learned(net)
            } else {
                Classifier::Cascade { net, sieve: 0.1 }
            }
        }
    };
    let params = PlanParams {
        detect: DetectParams { samples: a.samples, ..DetectParams::default() },
        classifier,
        reach: if a.ignore_reach { None } else { Some(Arc::new(ArmIk::new(&machine)?)) },
        ..PlanParams::default()
    };
    let t0 = Instant::now();
    let plan = case.plan(&machine.gripper, &params)?;
    let total = t0.elapsed();
    if let Some(f) = &a.picture {
        std::fs::write(f, picture(&case, &plan)).with_context(|| format!("writing {}", f.display()))?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&as_json(&case, &plan, &machine, &params, total))?);
    } else {
        print_text(&case, &plan, total);
    }
    Ok(if plan.grasps.is_empty() { ExitCode::FAILURE } else { ExitCode::SUCCESS })
}

pub(crate) fn load_stone(path: &std::path::Path, size: f64) -> Result<Stone> {
    let raw = mesh::read(path)?;
    let (fixed, _) = repair::repair(&raw, &repair::RepairOptions::default())?;
    let longest = fixed.longest_side();
    if !(longest > 0.0) {
        bail!("{}: the mesh has no extent", path.display());
    }
    let (stone, _) = Stone::from_mesh("given".parse()?, fixed.scaled(size / longest), GRANITE_DENSITY)
        .with_context(|| format!("{}", path.display()))?;
    Ok(stone)
}

fn world_dir(case: &GraspCase, t_stone_grasp: &Pose, axis: Vector) -> Vector {
    case.place.rotation * (t_stone_grasp.rotation * axis)
}

fn print_text(case: &GraspCase, plan: &GraspPlan, total: std::time::Duration) {
    println!(
        "stone {} ({:.0} kg, {:.2} × {:.2} × {:.2} m): placed between {} neighbours, lowered along [{:.2}, {:.2}, {:.2}]",
        case.stone.id().as_str(),
        case.stone.mass(),
        case.stone.extents().x,
        case.stone.extents().y,
        case.stone.extents().z,
        case.neighbours.len(),
        plan.placement.x,
        plan.placement.y,
        plan.placement.z
    );
    println!("  {:<20} {:>7} {:>10}", "stage", "count", "time");
    for s in &plan.stages {
        println!("  {:<20} {:>7} {:>8.1} ms", s.name, s.count, s.time.as_secs_f64() * 1e3);
    }
    println!("  {:<20} {:>7} {:>8.1} ms", "total", "", total.as_secs_f64() * 1e3);
    let [a, b, c, d] = plan.dropped;
    println!(
        "  detection dropped: {a} collide where the sweep starts, {b} enclose something else, {c} enclose too little, {d} reach past the constraint plane"
    );
    if let Some(none) = plan.none {
        println!("no grasp: {none}");
        return;
    }
    println!(
        "  {:>2} {:>8} {:>22} {:>8} {:>7} {:>7} {:>8}  tier",
        "#", "aperture", "approach (world)", "c_align", "c_enc", "c_dist", "closure"
    );
    for (i, g) in plan.grasps.iter().take(5).enumerate() {
        let ap = world_dir(case, &g.t_stone_grasp, Vector::x());
        println!(
            "  {:>2} {:>6.2} m [{:>5.2} {:>5.2} {:>5.2}] {:>8.3} {:>7.3} {:>7.3} {:>8}  {}",
            i + 1,
            g.aperture,
            ap.x,
            ap.y,
            ap.z,
            g.costs.align,
            g.costs.enc,
            g.costs.dist,
            closure(g),
            tier(g.tier)
        );
    }
}

/// The deciding test's score: `ε 0.083` (analytic) or `p 0.97` (learned).
fn closure(g: &PlannedGrasp) -> String {
    match (g.epsilon, g.probability) {
        (Some(e), _) => format!("ε {e:.3}"),
        (None, Some(p)) => format!("p {p:.2}"),
        (None, None) => "-".into(),
    }
}

fn tier(t: Tier) -> &'static str {
    match t {
        Tier::Best => "best",
        Tier::CutByEnc => "cut by c_enc",
        Tier::CutByAlign => "cut by c_align",
    }
}

fn as_json(
    case: &GraspCase,
    plan: &GraspPlan,
    machine: &MachineDescription,
    params: &PlanParams,
    total: std::time::Duration,
) -> serde_json::Value {
    let mesh = ray_mesh(case.stone.mesh());
    let rho = case.stone.mass_properties().radius_of_gyration();
    let grasps: Vec<serde_json::Value> = plan
        .grasps
        .iter()
        .enumerate()
        .take(20)
        .map(|(i, g)| {
            let (t, q) = (g.t_stone_grasp.translation.vector, g.t_stone_grasp.rotation.quaternion());
            let mut v = json!({
                "rank": i + 1,
                "aperture": g.aperture,
                "jaw_angle": g.angle,
                "t_stone_grasp": {"position": [t.x, t.y, t.z], "rotation": {"w": q.w, "x": q.i, "y": q.j, "z": q.k}},
                "approach_world": world_dir(case, &g.t_stone_grasp, Vector::x()).as_slice(),
                "closing_world": world_dir(case, &g.t_stone_grasp, Vector::y()).as_slice(),
                "costs": {"align": g.costs.align, "enc": g.costs.enc, "dist": g.costs.dist},
                "tier": tier(g.tier),
                "epsilon": g.epsilon,
                "probability": g.probability,
            });
            // The analytic force-closure verdict of each of the top five.
            if let (true, Some(mesh), Ok(m)) =
                (i < 5, &mesh, GripperModel::with_jaws(&machine.gripper, g.aperture, params.detect.jaws))
            {
                let c = force_closure(
                    mesh,
                    &g.t_stone_grasp.inverse(),
                    &Point::origin(),
                    rho,
                    &machine.gripper,
                    &m,
                    &params.closure,
                );
                v["analytic"] = json!({
                    "force_closed": c.force_closed(),
                    "antipodal": c.antipodal,
                    "epsilon": c.epsilon,
                    "contacts": [c.contacts[0].len(), c.contacts[1].len()],
                });
            }
            v
        })
        .collect();
    json!({
        "stone": {"id": case.stone.id().as_str(), "mass": case.stone.mass(), "extents": case.stone.extents().as_slice()},
        "neighbours": case.neighbours.len(),
        "placement_direction": plan.placement.as_slice(),
        "stages": plan.stages.iter().map(|s| json!({"name": s.name, "count": s.count, "ms": s.time.as_secs_f64() * 1e3})).collect::<Vec<_>>(),
        "total_ms": total.as_secs_f64() * 1e3,
        "detection_dropped": {"start_collides": plan.dropped[0], "foreign_points": plan.dropped[1], "too_few_points": plan.dropped[2], "beyond_plane": plan.dropped[3]},
        "none": plan.none.map(|n| n.to_string()),
        "grasps_total": plan.grasps.len(),
        "grasps": grasps,
    })
}

/// An SVG: the desired pose seen from the side (x–z) and from above (x–y); the stone's and
/// the neighbours' vertices, each hypothesis as its approach line ending at its TCP, coloured
/// by the stage that removed it, the chosen grasp thick.
fn picture(case: &GraspCase, plan: &GraspPlan) -> String {
    let (w, h, scale) = (900.0, 460.0, 110.0);
    let c = case.place.translation.vector;
    let view = |p: &Point, top: bool, left: f64| -> (f64, f64) {
        let (u, v) = if top { (p.x - c.x, p.y - c.y) } else { (p.x - c.x, p.z - c.z) };
        (left + 220.0 + u * scale, 230.0 - v * scale)
    };
    let mut svg = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    );
    for (top, left, title) in [(false, 0.0, "side (x–z)"), (true, 450.0, "top (x–y)")] {
        svg += &format!("<text x=\"{}\" y=\"20\">{title}</text>\n", left + 20.0);
        let dots = |svg: &mut String, s: &Stone, pose: &Pose, colour: &str| {
            for v in s.mesh().vertices().iter().step_by(3) {
                let (x, y) = view(&(pose * v), top, left);
                *svg += &format!("<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"1\" fill=\"{colour}\"/>\n");
            }
        };
        for (s, p) in &case.neighbours {
            dots(&mut svg, s, p, "#bbbbbb");
        }
        dots(&mut svg, &case.stone, &case.place, "#7a5230");
        let line = |svg: &mut String, t: &Pose, colour: &str, width: f64| {
            let t = case.place * t;
            let tcp = Point::from(t.translation.vector);
            let from = tcp - (t.rotation * Vector::x()) * 0.5;
            let (x0, y0) = view(&from, top, left);
            let (x1, y1) = view(&tcp, top, left);
            *svg += &format!(
                "<line x1=\"{x0:.1}\" y1=\"{y0:.1}\" x2=\"{x1:.1}\" y2=\"{y1:.1}\" stroke=\"{colour}\" stroke-width=\"{width}\" stroke-opacity=\"0.6\"/>\n"
            );
        };
        for (t, why) in &plan.removed {
            line(
                &mut svg,
                t,
                match why {
                    Removed::NotForceClosed => "#d62728",
                    Removed::CollidesAtPick => "#ff7f0e",
                    Removed::Unreachable => "#9467bd",
                    Removed::BlocksWayIn => "#8c564b",
                },
                1.0,
            );
        }
        for g in plan.grasps.iter().skip(1) {
            line(&mut svg, &g.t_stone_grasp, if g.tier == Tier::Best { "#2ca02c" } else { "#888888" }, 1.0);
        }
        if let Some(best) = plan.grasps.first() {
            line(&mut svg, &best.t_stone_grasp, "#1f3fbf", 4.0);
        }
    }
    let legend = [
        ("#d62728", "not force-closed"),
        ("#ff7f0e", "collides at pick"),
        ("#8c564b", "blocked on the way in"),
        ("#9467bd", "unreachable"),
        ("#888888", "cut by ranking"),
        ("#2ca02c", "ranked"),
        ("#1f3fbf", "chosen"),
    ];
    for (i, (colour, what)) in legend.iter().enumerate() {
        let x = 20.0 + i as f64 * 145.0;
        svg += &format!(
            "<line x1=\"{x}\" y1=\"440\" x2=\"{}\" y2=\"440\" stroke=\"{colour}\" stroke-width=\"3\"/><text x=\"{}\" y=\"444\">{what}</text>\n",
            x + 20.0,
            x + 26.0
        );
    }
    svg + "</svg>\n"
}
