//! A wall build, end to end: a scenario (generated, or read from a file), the simulation
//! driver started in-process on a loopback zenoh session (the real protocol) or a driver
//! elsewhere, the tree loaded with the skill nodes and ticked on the machine's clock, progress
//! reported as it goes, and the report written at the end.

use super::model::{Outcome, PerceptionParams, SceneModel, Whereabouts};
use super::planner::{ReleaseErrors, WallParams};
use super::report::{FALLEN, Report, StoneResult, picture, tables};
use super::scenario::{BuildParams, generate};
use super::site::{Activity, Site, SiteConfig};
use super::tally::AttemptOutcome;
use super::truth::TruthWatch;
use crate::excavator::Excavator;
use crate::kinematics::ArmIk;
use cairn_bt::{ManualClock, Registry, Status, TreeFile};
use cairn_drivers::client::{MachineClient, Pacing};
use cairn_drivers::format::scenario::{Scenario, Source};
use cairn_drivers::geometry::Pose;
use cairn_drivers::link::{LinkConfig, free_loopback_endpoint};
use cairn_drivers::machine::MachineDescription;
use cairn_drivers::sim::world::Surroundings;
use cairn_drivers::sim::{SimDriver, SimOptions, world_stones};
use cairn_drivers::stone::catalog::Catalog;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// What to run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// The tree file.
    pub tree: PathBuf,
    /// A scenario file (else one is generated from `build`).
    pub scenario: Option<PathBuf>,
    /// The generated scenario's settings.
    pub build: BuildParams,
    /// A driver elsewhere (else the simulator runs in-process).
    pub connect: Option<String>,
    /// Pace the in-process simulator to wall time.
    pub realtime: bool,
    /// The machine's name in the keys.
    pub machine_name: String,
    /// The skills' settings.
    pub site: SiteConfig,
    /// Give up after this much machine time, s.
    pub max_machine_time: f64,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            tree: PathBuf::from("trees/build_wall.yaml"),
            scenario: None,
            build: BuildParams::default(),
            connect: None,
            realtime: false,
            machine_name: "heap".into(),
            site: SiteConfig::default(),
            max_machine_time: 4.0 * 3600.0,
        }
    }
}

/// What the progress display is told, about twice a second.
#[derive(Debug, Clone)]
pub struct Progress {
    /// Stones placed, failed, in the plan.
    pub placed: usize,
    /// Stones given up.
    pub failed: usize,
    /// Plan stones.
    pub planned: usize,
    /// Machine time, s.
    pub machine_time: f64,
    /// What runs now.
    pub activity: Activity,
}

/// The registry a build's trees load with: the engine's nodes and the skills'.
pub fn registry() -> Registry {
    let mut r = Registry::new();
    crate::nodes::register(&mut r);
    r
}

/// Runs a build and returns its report (the caller writes it out: [`write_report`]).
pub fn run(opts: &RunOptions, progress: &mut dyn FnMut(&Progress)) -> Result<(Report, String), String> {
    let started = Instant::now();
    // The tree first: a bad file fails before anything starts.
    let mut reg = registry();
    let file = TreeFile::load(&opts.tree, &reg).map_err(|e| e.to_string())?;
    let (scenario, catalog, plan, courses, left_out) = match &opts.scenario {
        Some(path) => {
            let l = Scenario::load(path).map_err(|e| e.to_string())?;
            let n = l.plan.stones.len();
            (l.scenario, l.catalog, l.plan, vec![0; n], Vec::new())
        }
        None => {
            let b = generate(&opts.build)?;
            let plan = match &b.scenario.task.wall_plan {
                Source::Inline(p) => p.clone(),
                Source::File(_) => return Err("the generated plan is inline".into()),
            };
            let left_out = b.wall.left_out.iter().map(|(id, why)| (id.as_str().to_string(), why.clone())).collect();
            (b.scenario, b.catalog, plan, b.wall.course, left_out)
        }
    };
    if plan.stones.is_empty() {
        return Err("the wall plan has no stones".into());
    }
    let machine = MachineDescription::heap().map_err(|e| e.to_string())?;
    // The link: our own simulator on a free loopback port, or the driver we are told of.
    let (session, _driver_session, driver) = match &opts.connect {
        Some(ep) => (LinkConfig::connecting(ep).open().map_err(|e| e.to_string())?, None, None),
        None => {
            let ep = free_loopback_endpoint().map_err(|e| e.to_string())?;
            let ds = LinkConfig::listening(&ep).open().map_err(|e| e.to_string())?;
            let stones = world_stones(&scenario.world, &catalog)?;
            let world = &scenario.world;
            let so = SimOptions {
                machine_name: opts.machine_name.clone(),
                realtime: opts.realtime,
                dt: 1.0 / world.physics.step_hz,
                around: Surroundings { terrain: world.terrain.clone(), physics: world.physics.clone() },
                noise: world.sensor_noise.clone(),
                seed: world.seed,
                ..SimOptions::default()
            };
            let d = SimDriver::spawn(&ds, machine.clone(), &stones, so).map_err(|e| e.to_string())?;
            let cs = LinkConfig::connecting(&ep).open().map_err(|e| e.to_string())?;
            (cs, Some(ds), Some(d))
        }
    };
    let truth = TruthWatch::new(&session, &opts.machine_name)?;
    let pacing = if opts.realtime { Pacing::Free } else { Pacing::Acknowledged };
    let client = MachineClient::connect(&session, &opts.machine_name, pacing, Duration::from_secs(30))
        .map_err(|e| e.to_string())?;
    let ik = Arc::new(ArmIk::new(&machine).map_err(|e| e.to_string())?);
    let excavator = Excavator::new(client, machine.clone(), ik.clone())?;
    let mut config = opts.site.clone();
    config.grasp.reach = Some(ik);
    if opts.scenario.is_none() && config.replan.is_none() {
        // Re-planned seats forgive the set-down's errors on the wall as built; where none
        // does, one that forgives the planner's own.
        let replan = WallParams {
            release: ReleaseErrors::AS_BUILT,
            fallback: Some(ReleaseErrors::SET_DOWN),
            ..opts.build.wall.clone()
        };
        config.replan = Some((opts.build.footprint, replan));
    }
    let scene = SceneModel::new(catalog.clone(), plan.clone(), PerceptionParams::default());
    let site = Arc::new(Site::new(excavator, scene, config));
    reg.resources.insert(site.clone());
    let clock = Arc::new(ManualClock::at(site.excavator.now()));
    let mut tree = file.build(&reg, None, clock.clone()).map_err(|e| e.to_string())?;

    let mut watch = Disturbances::default();
    // Tick: on a node's wake-up, or every 20 ms of wall time; the tree's clock is the machine's.
    let mut last_shown = Instant::now() - Duration::from_secs(1);
    let status = loop {
        clock.set(site.excavator.now());
        let s = tree.tick_once().map_err(|e| e.to_string())?;
        if s != Status::Running {
            break s;
        }
        if last_shown.elapsed() > Duration::from_millis(500) {
            progress(&snapshot(&site));
            watch.look(&site, &truth);
            last_shown = Instant::now();
        } else if tracing::enabled!(tracing::Level::DEBUG) {
            watch.trace_placement(&site, &truth);
        }
        if site.tally().machine_time.total() > opts.max_machine_time {
            tree.halt_tree();
            break Status::Failure;
        }
        if !tree.wake_requested() {
            tree.wake_signal().wait_timeout(Duration::from_millis(20));
        }
    };
    progress(&snapshot(&site));
    tracing::info!(?status, "tree finished");

    // The standing check: a few seconds of machine time with the arm parked, placed stones
    // compared before and after (ground truth).
    let placed_ids = placed(&site);
    let before: Vec<_> = placed_ids.iter().map(|id| truth.pose(id)).collect();
    for (id, whereabouts) in &site.scene().stones {
        // Upper stones were seated on these measurements.
        if let (Whereabouts::Placed { pose }, Some((t, _))) = (whereabouts, truth.pose(id.as_str())) {
            tracing::debug!(
                stone = id.as_str(),
                off = (t.translation.vector - pose.translation.vector).norm(),
                turned = t.rotation.angle_to(&pose.rotation).to_degrees(),
                "placed stone as measured against the truth"
            );
        }
    }
    // Where each plan stone not placed lies in truth (a stone "not found in the map" is
    // somewhere: the next look at why starts here).
    if tracing::enabled!(tracing::Level::DEBUG) {
        let scene = site.scene();
        for (ps, outcome) in scene.plan.stones.iter().zip(&scene.outcomes).filter(|(_, o)| **o != Outcome::Placed) {
            if let Some((t, in_jaws)) = truth.pose(ps.id.value.as_str()) {
                tracing::debug!(
                    stone = ps.id.value.as_str(),
                    ?outcome,
                    in_jaws,
                    truth = ?cairn_drivers::geometry::xyz_rpy_degrees(&t),
                    desired = ?cairn_drivers::geometry::xyz_rpy_degrees(&ps.t_world_stone()),
                    "a plan stone not placed, where it lies at the end"
                );
            }
        }
    }
    let t_end = site.excavator.now() + 3.0;
    site.excavator.client.acknowledge(t_end + 0.2);
    let _ = site.excavator.client.wait_until(t_end, Duration::from_secs(30));
    std::thread::sleep(Duration::from_millis(100));
    let drift = placed_ids
        .iter()
        .zip(&before)
        .map(|(id, b)| match (truth.pose(id), b) {
            (Some((a, _)), Some((b, _))) => (a.translation.vector - b.translation.vector).norm(),
            _ => f64::INFINITY,
        })
        .fold(0.0, f64::max);
    // The seed the report names: the given scenario's world's, else the generated one's.
    let seeded = RunOptions {
        build: BuildParams {
            seed: if opts.scenario.is_some() { scenario.world.seed } else { opts.build.seed },
            ..opts.build.clone()
        },
        ..opts.clone()
    };
    let report =
        make_report(&seeded, &site, &truth, &catalog, &courses, &watch, drift, started.elapsed().as_secs_f64());
    let report = Report { left_out, ..report };
    let svg = {
        let scene = site.scene();
        let stones: Vec<_> = scene
            .plan
            .stones
            .iter()
            .filter_map(|ps| {
                let s = catalog.get(&ps.id.value)?;
                let (t, _) = truth.pose(ps.id.value.as_str())?;
                let placed = matches!(scene.stones.get(&ps.id.value), Some(Whereabouts::Placed { .. }));
                placed.then_some((s, t, Some(ps.t_world_stone())))
            })
            .collect();
        picture(&stones, opts.build.footprint.heading)
    };
    drop(tree);
    drop(driver);
    Ok((report, svg))
}

/// The plan stones placed so far.
fn placed(site: &Site) -> Vec<String> {
    let scene = site.scene();
    let outcomes = scene.plan.stones.iter().zip(&scene.outcomes);
    outcomes.filter(|(_, o)| **o == Outcome::Placed).map(|(s, _)| s.id.value.as_str().to_string()).collect()
}

/// Placed stones that the simulator's truth shows moved since they were placed, and what the
/// machine was doing when it was first seen (evaluation only: no skill reads it).
#[derive(Default)]
struct Disturbances {
    /// Truth pose of each placed stone when first seen placed.
    at_placement: std::collections::BTreeMap<String, Pose>,
    /// Stone → the activity during which it was first seen moved more than 5 cm.
    seen: std::collections::BTreeMap<String, String>,
    /// Machine time of the last placement trace.
    traced_at: f64,
    /// The stone last held or worked on.
    current: Option<cairn_drivers::stone::StoneId>,
    /// The stone whose grasp planning was last traced.
    planned_on: Option<cairn_drivers::stone::StoneId>,
}

impl Disturbances {
    fn look(&mut self, site: &Site, truth: &TruthWatch) {
        if let Some((id, believed)) = site.held_pose()
            && let Some((t, in_jaws)) = truth.pose(id.as_str())
        {
            tracing::debug!(
                stone = id.as_str(),
                in_jaws,
                off = (t.translation.vector - believed.translation.vector).norm(),
                turned = t.rotation.angle_to(&believed.rotation).to_degrees(),
                skill = site.activity().skill.as_str(),
                "held stone against the truth"
            );
        }
        // The stone about to be grasped where it lies, as believed against the truth (a grasp
        // planned on a wrong belief closes on the stone elsewhere).
        let a = site.activity();
        if a.skill == "PlanGrasp"
            && let Some(id) = &a.stone
            && let Some(believed) = site.scene().loose_pose(id)
            && let Some((t, _)) = truth.pose(id.as_str())
            && self.planned_on.as_ref() != Some(id)
        {
            self.planned_on = Some(id.clone());
            tracing::debug!(
                stone = id.as_str(),
                off = (t.translation.vector - believed.translation.vector).norm(),
                turned = t.rotation.angle_to(&believed.rotation).to_degrees(),
                "loose stone to grasp, believed against the truth"
            );
        }
        if a.skill != "PlanGrasp" {
            self.planned_on = None;
        }
        self.trace_placement(site, truth);
        for id in placed(site) {
            let Some((now, _)) = truth.pose(&id) else { continue };
            let then = *self.at_placement.entry(id.clone()).or_insert(now);
            let moved = (now.translation.vector - then.translation.vector).norm();
            if moved > 0.05 && !self.seen.contains_key(&id) {
                let a = site.activity();
                let during = match &a.stone {
                    Some(s) => format!("{} of {}", a.skill, s.as_str()),
                    None => a.skill.clone(),
                };
                tracing::warn!(stone = id.as_str(), moved, during = during.as_str(), "a placed stone moved");
                self.seen.insert(id, during);
            }
        }
    }

    /// Logs (debug) the stone of the running skill against its plan, through the placement and
    /// the check after it (where stones were seen rocking off their seats), every 0.25 s of
    /// machine time.
    fn trace_placement(&mut self, site: &Site, truth: &TruthWatch) {
        let now = site.excavator.now();
        if now < self.traced_at + 0.25 {
            return;
        }
        self.traced_at = now;
        let a = site.activity();
        // The Place skill names no stone: the one last held or worked on.
        if let Some(id) = a.stone.clone().or_else(|| site.held_pose().map(|h| h.0)) {
            self.current = Some(id);
        }
        if let Some(id) = &self.current
            && matches!(a.skill.as_str(), "Place" | "IsPlaced")
            && let Some((t, in_jaws)) = truth.pose(id.as_str())
            && let Some(want) = site.scene().plan.stones.iter().find(|s| s.id.value == *id).map(|s| s.t_world_stone())
        {
            let g = site.excavator.client.gripper();
            // The error in the tool's frame (x the approach, y the closing axis), to tell a
            // slide along the jaws' closing from one across it.
            let in_tool = site
                .excavator
                .joints()
                .ok()
                .and_then(|q| site.excavator.motion.tcp(&q).ok())
                .map(|tcp| tcp.rotation.inverse() * (t.translation.vector - want.translation.vector))
                .map(|v| [v.x, v.y, v.z].map(|c| (c * 1e3).round()));
            tracing::debug!(
                ?in_tool,
                stone = id.as_str(),
                in_jaws,
                off = (t.translation.vector - want.translation.vector).norm(),
                above = t.translation.z - want.translation.z,
                turned = t.rotation.angle_to(&want.rotation).to_degrees(),
                load = g.as_ref().map_or(-1.0, |g| g.load),
                opening = g.as_ref().map_or(-1.0, |g| g.opening),
                skill = a.skill.as_str(),
                machine_time = now,
                "stone being placed against its plan"
            );
        }
    }
}

fn snapshot(site: &Site) -> Progress {
    let scene = site.scene();
    Progress {
        placed: scene.outcomes.iter().filter(|o| **o == Outcome::Placed).count(),
        failed: scene.outcomes.iter().filter(|o| matches!(o, Outcome::Failed(_))).count(),
        planned: scene.outcomes.len(),
        machine_time: site.excavator.now(),
        activity: site.activity(),
    }
}

#[allow(clippy::too_many_arguments)]
fn make_report(
    opts: &RunOptions,
    site: &Site,
    truth: &TruthWatch,
    catalog: &Catalog,
    courses: &[usize],
    watch: &Disturbances,
    drift: f64,
    wall_seconds: f64,
) -> Report {
    let tally = site.tally();
    let scene = site.scene();
    let plan = &scene.plan;
    let (grasps, successful, costs) = tables(&tally);
    let mut stones = Vec::new();
    let mut placements = [0usize; 4];
    let mut face = 0.0;
    let (c, s) = (opts.build.footprint.heading.cos(), opts.build.footprint.heading.sin());
    for (k, ps) in plan.stones.iter().enumerate() {
        let id = &ps.id.value;
        let mine: Vec<_> = tally.attempts.iter().filter(|a| a.stone == *id).collect();
        let reoriented = tally.reoriented(id);
        let slipped = mine.iter().any(|a| a.outcome == AttemptOutcome::Slipped);
        let (outcome, reason) = match &scene.outcomes[k] {
            Outcome::Placed => ("placed", None),
            Outcome::Failed(r) => ("failed", Some(r.clone())),
            Outcome::Pending => ("pending", None),
        };
        if outcome == "placed" {
            placements[usize::from(reoriented) * 2 + usize::from(slipped)] += 1;
            if let Some(st) = catalog.get(id) {
                let t = ps.t_world_stone();
                let (mut lo, mut hi) = ((f64::INFINITY, f64::INFINITY), (f64::NEG_INFINITY, f64::NEG_INFINITY));
                for v in st.mesh().vertices() {
                    let p = t * v;
                    let u = c * p.x + s * p.y;
                    lo = (lo.0.min(u), lo.1.min(p.z));
                    hi = (hi.0.max(u), hi.1.max(p.z));
                }
                face += (hi.0 - lo.0) * (hi.1 - lo.1);
            }
        }
        let error = truth.pose(id.as_str()).map(|(t, _)| {
            let want = ps.t_world_stone();
            ((t.translation.vector - want.translation.vector).norm(), t.rotation.angle_to(&want.rotation).to_degrees())
        });
        stones.push(StoneResult {
            id: id.as_str().to_string(),
            course: courses.get(k).copied().unwrap_or(0),
            outcome: outcome.into(),
            reason,
            reoriented,
            slipped,
            attempts: mine.len(),
            error,
            moved_during: watch.seen.get(id.as_str()).cloned(),
            replanned: (ps.t_world_stone().translation.vector - scene.first_plan[k].translation.vector).norm(),
        });
    }
    let placed = placements.iter().sum::<usize>();
    let fallen = stones.iter().filter(|s| s.outcome == "placed" && s.error.is_none_or(|(d, _)| d > FALLEN)).count();
    let mt = tally.machine_time.clone();
    let per = (placed > 0).then(|| mt.total() / placed as f64);
    let planner = (!tally.planner_seconds.is_empty())
        .then(|| tally.planner_seconds.iter().sum::<f64>() / tally.planner_seconds.len() as f64);
    Report {
        seed: opts.build.seed,
        planned: plan.stones.len(),
        placed,
        disturbed: stones
            .iter()
            .filter(|s| s.outcome == "placed" && s.error.is_some_and(|(d, a)| d > 0.05 || a > 5.0))
            .count(),
        fallen,
        grasps,
        successful,
        placements,
        costs,
        attempts_per_placement: (placed > 0).then(|| grasps[0] as f64 / placed as f64),
        planner_seconds: planner,
        machine_seconds_per_placement: per,
        face_area: face,
        area_per_day: (mt.total() > 0.0 && placed > 0).then(|| face / mt.total() * 8.0 * 3600.0),
        area_per_day_with_planning: (placed > 0)
            .then(|| face / (mt.total() + tally.planner_seconds.iter().sum::<f64>()) * 8.0 * 3600.0),
        machine_time: mt,
        standing: drift < 0.01 && fallen == 0,
        final_drift: if drift.is_finite() { drift } else { -1.0 },
        stones,
        left_out: Vec::new(),
        wall_seconds,
        tally,
    }
}

/// Writes `report.md`, `report.json` and `wall.svg` into `dir`.
pub fn write_report(dir: &std::path::Path, report: &Report, svg: &str) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let w = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).map_err(|e| format!("{}: {e}", p.display()))
    };
    w("report.md", &report.markdown())?;
    w("report.json", &serde_json::to_string_pretty(report).map_err(|e| e.to_string())?)?;
    w("wall.svg", svg)
}
