//! The build report: the paper's tables from the tally, the outcome of every plan stone,
//! pose errors against the simulator's ground truth, time figures, and a picture of the
//! built wall (front and top views of the true poses, the plan dashed) — as Markdown, JSON
//! and SVG.

use super::tally::{AttemptKind, AttemptOutcome, MachineTime, Tally};
use cairn_drivers::geometry::Pose;
use cairn_drivers::stone::Stone;
use serde::Serialize;
use std::fmt::Write as _;

/// One plan stone's end.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StoneResult {
    /// Catalog id.
    pub id: String,
    /// Its course.
    pub course: usize,
    /// "placed", "failed" or "pending".
    pub outcome: String,
    /// Why it failed.
    pub reason: Option<String>,
    /// Whether it was turned over in the flipping zone (a flip set it down there).
    pub reoriented: bool,
    /// Whether any of its grasps slipped.
    pub slipped: bool,
    /// Grasp attempts on it.
    pub attempts: usize,
    /// True pose error against its desired pose at the end: distance m, angle degrees.
    pub error: Option<(f64, f64)>,
    /// What the machine was doing when the placed stone was first seen (in the simulator's
    /// truth) more than 5 cm from where it was placed.
    pub moved_during: Option<String>,
    /// How far its desired pose moved from the wall plan's to rest on the wall as built, m.
    pub replanned: f64,
}

/// The figures of a build.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    /// Seed and sizes.
    pub seed: u64,
    /// Plan stones.
    pub planned: usize,
    /// Stones placed within tolerance (as the placement check localized them).
    pub placed: usize,
    /// Placed stones out of tolerance at the end by the simulator's truth (pushed by a later
    /// placement: each scan tracks where placed stones lie, but the build does not pick them
    /// out again).
    pub disturbed: usize,
    /// Table I: grasps attempted, succeeded (lifted and held), slipped.
    pub grasps: [usize; 3],
    /// Table II: successful grasps by what they became: placements, placements out of
    /// tolerance, moves to the flipping zone, reorientation grasps, out-of-wall placements,
    /// slips, halted or unfinished.
    pub successful: [usize; 7],
    /// Table III: placements [direct without slip, direct with slip, reoriented without
    /// slip, reoriented with slip].
    pub placements: [usize; 4],
    /// Table IV: mean normalized costs (align, enc, dist) of placement grasps and of slip
    /// grasps.
    pub costs: [[Option<f64>; 3]; 2],
    /// Grasp attempts per placement.
    pub attempts_per_placement: Option<f64>,
    /// Planner wall time per planning call, s (mean).
    pub planner_seconds: Option<f64>,
    /// Machine time, s, by activity.
    pub machine_time: MachineTime,
    /// Machine time per placement, s.
    pub machine_seconds_per_placement: Option<f64>,
    /// Wall face built, m² (each placed stone's extent along the wall times its height).
    pub face_area: f64,
    /// Face area per 8-hour day at the simulated machine's pace, m².
    pub area_per_day: Option<f64>,
    /// The same with the planners' wall time on this machine added to the machine time
    /// (the machine waits while they think), m².
    pub area_per_day_with_planning: Option<f64>,
    /// Placed stones knocked off the wall by the end: by the simulator's truth more than
    /// [`FALLEN`] from their desired pose.
    pub fallen: usize,
    /// Whether the wall stands: every placed stone stayed put over the final settling check,
    /// and none has fallen.
    pub standing: bool,
    /// Largest motion of a placed stone over that check, m.
    pub final_drift: f64,
    /// Every plan stone.
    pub stones: Vec<StoneResult>,
    /// Dump stones the wall planner left out of the plan, with its reason (a generated
    /// scenario's; a scenario file's plan says nothing of them).
    pub left_out: Vec<(String, String)>,
    /// Wall time of the run, s.
    pub wall_seconds: f64,
    /// The tally behind the tables.
    pub tally: Tally,
}

/// A placed stone this far from its desired pose at the end has fallen off the wall, m (five
/// times the placement tolerance: pushed aside in the wall, stones end 6–15 cm off; one
/// knocked off, 1.2 m).
pub const FALLEN: f64 = 0.25;

fn mean(v: impl Iterator<Item = f64>) -> Option<f64> {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    (n > 0).then(|| s / n as f64)
}

/// Builds the tables from the tally and the stones' ends.
pub fn tables(tally: &Tally) -> ([usize; 3], [usize; 7], [[Option<f64>; 3]; 2]) {
    let slipped = tally.count(None, AttemptOutcome::Slipped);
    let grasps = [tally.attempts.len(), tally.succeeded(), slipped];
    let successful = [
        tally.count(Some(AttemptKind::Placement), AttemptOutcome::Released),
        tally.count(None, AttemptOutcome::Misplaced),
        tally.count(Some(AttemptKind::ToZone), AttemptOutcome::Moved),
        tally.count(Some(AttemptKind::Flip), AttemptOutcome::Moved),
        tally.count(None, AttemptOutcome::OutOfWall),
        slipped,
        tally.count(None, AttemptOutcome::Held) + tally.count(None, AttemptOutcome::Halted),
    ];
    let cost = |o: AttemptOutcome, k: usize| {
        mean(tally.attempts.iter().filter(|a| a.outcome == o && a.kind == AttemptKind::Placement).map(|a| a.costs[k]))
    };
    let costs =
        [[0, 1, 2].map(|k| cost(AttemptOutcome::Released, k)), [0, 1, 2].map(|k| cost(AttemptOutcome::Slipped, k))];
    (grasps, successful, costs)
}

impl Report {
    /// The report as Markdown.
    pub fn markdown(&self) -> String {
        let mut s = String::new();
        let f = |v: Option<f64>, d: usize| v.map_or("–".to_string(), |x| format!("{x:.d$}"));
        let _ = writeln!(s, "# Wall build report\n");
        let _ = writeln!(
            s,
            "Seed {}: {} of {} plan stones placed within 5 cm and 5° ({} of them pushed out of tolerance later \
             by the simulator's truth at the end, {} of those knocked off the wall); the wall is {} at the end \
             (largest drift of a placed stone over the final check: {:.1} mm). Run took {:.0} s of wall time.\n",
            self.seed,
            self.placed,
            self.planned,
            self.disturbed,
            self.fallen,
            if self.standing { "standing" } else { "NOT standing" },
            self.final_drift * 1e3,
            self.wall_seconds
        );
        if !self.left_out.is_empty() {
            let list: Vec<String> = self.left_out.iter().map(|(id, why)| format!("`{id}` ({why})")).collect();
            let _ = writeln!(s, "Left out of the plan by the wall planner: {}.\n", list.join(", "));
        }
        if self.tally.restarts > 0 {
            let _ = writeln!(
                s,
                "The driver went away and came back {} time(s); each time the running skill was halted, and the \
                 site was found out afresh before the build went on (grasps cut off so count as halted).\n",
                self.tally.restarts
            );
        }
        let _ = writeln!(s, "![the built wall](wall.svg)\n");
        let _ = writeln!(s, "## Grasps (the paper's Table I)\n");
        let _ = writeln!(s, "| | ours | paper |\n|---|---|---|");
        let pct =
            |a: usize, b: usize| if b > 0 { format!(" ({:.1} %)", 100.0 * a as f64 / b as f64) } else { String::new() };
        let _ = writeln!(s, "| attempted | {} | 443 |", self.grasps[0]);
        let _ = writeln!(s, "| succeeded | {}{} | 364 (82.2 %) |", self.grasps[1], pct(self.grasps[1], self.grasps[0]));
        let _ = writeln!(s, "| slipped | {}{} | |", self.grasps[2], pct(self.grasps[2], self.grasps[1]));
        let _ = writeln!(s, "\n## Successful grasps (Table II)\n");
        let _ = writeln!(s, "| became | count |\n|---|---|");
        for (name, v) in [
            "placements",
            "placements out of tolerance (released, then not found within 5 cm and 5°)",
            "moves to the flipping zone",
            "reorientation grasps",
            "out-of-wall placements",
            "slips",
            "halted or unfinished",
        ]
        .iter()
        .zip(self.successful)
        {
            let _ = writeln!(s, "| {name} | {v} |");
        }
        let _ = writeln!(s, "| **sum (= succeeded)** | {} |", self.successful.iter().sum::<usize>());
        let _ = writeln!(s, "\n## Placements (Table III)\n");
        let _ = writeln!(s, "| | without slip | with slip |\n|---|---|---|");
        let _ = writeln!(s, "| direct | {} | {} |", self.placements[0], self.placements[1]);
        let _ = writeln!(s, "| after reorientation | {} | {} |", self.placements[2], self.placements[3]);
        let reo = self.placements[2] + self.placements[3];
        let total: usize = self.placements.iter().sum();
        let _ = writeln!(
            s,
            "\nNeeding reorientation: {reo} of {total}{} (paper: 52.4 %). Grasp attempts per placement: {} (paper: 3.06).",
            pct(reo, total),
            f(self.attempts_per_placement, 2)
        );
        let _ = writeln!(s, "\n## Mean normalized costs (Table IV)\n");
        let _ = writeln!(s, "| grasps | c_align | c_enc | c_dist |\n|---|---|---|---|");
        for (name, c) in ["placement", "slip"].iter().zip(&self.costs) {
            let _ = writeln!(s, "| {name} | {} | {} | {} |", f(c[0], 2), f(c[1], 2), f(c[2], 2));
        }
        let _ = writeln!(s, "\n## Time\n");
        let mt = &self.machine_time;
        let _ =
            writeln!(s, "- planner time per planning call: {} s (wall time, this machine)", f(self.planner_seconds, 1));
        let _ = writeln!(
            s,
            "- machine time: {:.0} s in all (scan {:.0}, grasp {:.0}, in-hand refinement {:.0}, place {:.0}, recovery {:.0}); per placement {} s",
            mt.total(),
            mt.scan,
            mt.grasp,
            mt.refine,
            mt.place,
            mt.recover,
            f(self.machine_seconds_per_placement, 0)
        );
        let _ = writeln!(
            s,
            "- wall face built: {:.2} m²; at this pace {} m² per 8-hour day, {} m² with the planning time on this \
             2-core machine added (paper: about 3; trained masons 1–2). The simulated machine moves at 80 % of its \
             rated joint speeds and never waits for an operator, a refuel or a re-survey, so these are upper bounds.",
            self.face_area,
            f(self.area_per_day, 1),
            f(self.area_per_day_with_planning, 1)
        );
        let _ = writeln!(s, "\n## Stones\n");
        let _ = writeln!(
            s,
            "| stone | course | outcome | reoriented | slipped | attempts | re-planned (mm) | true error (mm, °) |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
        for st in &self.stones {
            let err = st.error.map_or("–".into(), |(d, a)| format!("{:.0}, {a:.1}", d * 1e3));
            let mut outcome = match &st.reason {
                Some(r) => format!("{}: {r}", st.outcome),
                None => st.outcome.clone(),
            };
            if let Some(d) = &st.moved_during {
                outcome += &format!(" (moved during {d})");
            }
            let yn = |b: bool| if b { "yes" } else { "no" };
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {:.0} | {} |",
                st.id,
                st.course,
                outcome,
                yn(st.reoriented),
                yn(st.slipped),
                st.attempts,
                st.replanned * 1e3,
                err
            );
        }
        let _ = writeln!(s, "\n## Definitions\n");
        let _ = writeln!(
            s,
            "- A **slip** is the measured load falling below half the expected between closing and release, or \
             the stone moving more than 3 cm relative to the tool centre point (seen as the jaw opening changing \
             by more than 6 cm: each jaw face follows the stone by half the change) between the in-hand \
             refinement and release (before it, the refinement measures where a stone that moved sits).\n- An **out-of-wall placement** is a successful lift whose placement is not \
             executed (no safe motion to the desired pose), so the stone is set down and replanned.\n- A \
             **normalized cost** is the cost divided by the mean of that cost over the ranked grasps of the same \
             planning call.\n- A grasp **succeeded** when the stone was held after closing and a 0.3 m check lift, \
             having given way at most 3 cm in the jaws on the lift (else it is set back down).\n\
             - **Placed** means the stone, localized after release, lies within 5 cm and 5° of its desired pose; \
             the true error above is the simulator's ground truth at the end, against the desired pose.\n\
             - Before each stone is fetched, its desired pose is **re-planned** on the wall as built: dropped \
             in rapier over its planned spot onto the stones where they were measured; a move under 2 cm and 2° \
             keeps the plan's pose, one over 25 cm or 20° gives the stone up.\n\
             - The wall is **standing** when no placed stone moved 1 cm or more over the final check (3 s of \
             machine time, the arm parked) and none is knocked off: more than {:.0} cm from its desired pose \
             by the truth at the end.",
            FALLEN * 100.0
        );
        s
    }
}

/// An SVG of the wall: front view (along the wall, looking from the machine) and top view,
/// true poses filled, planned poses dashed.
pub fn picture(stones: &[(&Stone, Pose, Option<Pose>)], along: f64) -> String {
    let (c, s) = (along.cos(), along.sin());
    // Front: u along the wall, v up. Top: u along the wall, w away from the machine.
    let proj = |p: &cairn_drivers::geometry::Point| (c * p.x + s * p.y, p.z, s * p.x - c * p.y);
    let mut polys = Vec::new();
    let (mut umin, mut umax, mut vmax, mut wmin, mut wmax) =
        (f64::INFINITY, f64::NEG_INFINITY, 0.5f64, f64::INFINITY, f64::NEG_INFINITY);
    for (stone, truth, plan) in stones {
        for (pose, dashed) in [(Some(*truth), false), (*plan, true)] {
            let Some(pose) = pose else { continue };
            let pts: Vec<(f64, f64, f64)> = stone.mesh().vertices().iter().map(|v| proj(&(pose * v))).collect();
            for p in &pts {
                umin = umin.min(p.0);
                umax = umax.max(p.0);
                vmax = vmax.max(p.1);
                wmin = wmin.min(p.2);
                wmax = wmax.max(p.2);
            }
            let front = hull(pts.iter().map(|p| (p.0, p.1)).collect());
            let top = hull(pts.iter().map(|p| (p.0, p.2)).collect());
            polys.push((front, top, dashed));
        }
    }
    if polys.is_empty() {
        return "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"200\" height=\"40\"><text x=\"10\" y=\"25\">no stones placed</text></svg>\n".into();
    }
    let scale = 100.0;
    let pad = 20.0;
    let width = (umax - umin) * scale + 2.0 * pad;
    let front_h = vmax * scale + pad;
    let top_h = (wmax - wmin) * scale;
    let height = front_h + top_h + 3.0 * pad;
    let mut svg = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width:.0}\" height=\"{height:.0}\" viewBox=\"0 0 {width:.0} {height:.0}\">\n\
         <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n\
         <text x=\"{pad}\" y=\"14\" font-size=\"12\">front view (true poses filled, plan dashed)</text>\n\
         <line x1=\"0\" y1=\"{:.1}\" x2=\"{width:.0}\" y2=\"{:.1}\" stroke=\"#654\"/>\n",
        pad + vmax * scale,
        pad + vmax * scale
    );
    let fx = |u: f64| pad + (u - umin) * scale;
    let fy = |v: f64| pad + (vmax - v) * scale;
    let ty = |w: f64| front_h + 2.0 * pad + (w - wmin) * scale;
    let _ = writeln!(svg, "<text x=\"{pad}\" y=\"{:.0}\" font-size=\"12\">top view</text>", front_h + pad * 1.5);
    for (front, top, dashed) in &polys {
        let style = if *dashed {
            "fill=\"none\" stroke=\"#c33\" stroke-dasharray=\"4 3\""
        } else {
            "fill=\"#bbb\" fill-opacity=\"0.8\" stroke=\"#333\""
        };
        let pf: Vec<String> = front.iter().map(|(u, v)| format!("{:.1},{:.1}", fx(*u), fy(*v))).collect();
        let pt: Vec<String> = top.iter().map(|(u, w)| format!("{:.1},{:.1}", fx(*u), ty(*w))).collect();
        let _ = writeln!(svg, "<polygon points=\"{}\" {style}/>", pf.join(" "));
        let _ = writeln!(svg, "<polygon points=\"{}\" {style}/>", pt.join(" "));
    }
    svg.push_str("</svg>\n");
    svg
}

/// The convex hull of 2-D points (Andrew's monotone chain), counter-clockwise.
fn hull(mut p: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    p.retain(|q| q.0.is_finite() && q.1.is_finite());
    p.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0);
    let mut h: Vec<(f64, f64)> = Vec::new();
    for pass in 0..2 {
        let start = h.len();
        let iter: Box<dyn Iterator<Item = &(f64, f64)>> =
            if pass == 0 { Box::new(p.iter()) } else { Box::new(p.iter().rev()) };
        for &q in iter {
            while h.len() >= start + 2 && cross(h[h.len() - 2], h[h.len() - 1], q) <= 0.0 {
                h.pop();
            }
            h.push(q);
        }
        h.pop();
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wall::tally::Attempt;

    #[test]
    fn the_hull_of_a_square_with_an_inner_point() {
        let h = hull(vec![(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0), (0.5, 0.5)]);
        assert_eq!(h.len(), 4);
        assert!(!h.contains(&(0.5, 0.5)));
    }

    #[test]
    fn the_tables_add_up() {
        let mut t = Tally::default();
        let a =
            |kind, outcome| Attempt { stone: "s1".parse().unwrap(), kind, rank: 0, costs: [1.0, 0.5, 2.0], outcome };
        t.open(a(AttemptKind::Placement, AttemptOutcome::NotHeld));
        t.open(a(AttemptKind::Placement, AttemptOutcome::Held));
        t.mark_slip();
        t.open(a(AttemptKind::ToZone, AttemptOutcome::Held));
        t.close(AttemptOutcome::Moved);
        t.open(a(AttemptKind::Placement, AttemptOutcome::Held));
        t.close(AttemptOutcome::Released);
        let (g, s, c) = tables(&t);
        assert_eq!(g, [4, 3, 1]);
        assert_eq!(s.iter().sum::<usize>(), g[1]);
        assert_eq!(s[0], 1);
        assert_eq!(c[0], [Some(1.0), Some(0.5), Some(2.0)]);
        assert_eq!(c[1][0], Some(1.0));
    }
}
