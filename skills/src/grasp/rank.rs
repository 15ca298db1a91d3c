//! Ranking (Section III-C): three costs per grasp, each smaller-is-better —
//! c_align = acos(n_placeᵀ n_app), the angle between the placement direction and the approach
//! (the gripper comes in the way the stone goes down); c_enc = (p_com − p_tcp)ᵀ n_app, how far
//! the centre of mass lies ahead of the tool centre along the approach (negative: enclosed
//! past it); c_dist = |(p_com − p_tcp) × n_app|, the centre of mass's distance from the
//! approach axis (a balanced grasp). The best `align_keep` by c_align (at least
//! `align_min`) go on, of those the best `enc_keep` by c_enc (at least `enc_min`), and those
//! are ordered by c_dist. The rest follow, so that the whole list stays ranked for regrasps.

use super::detect::Hypothesis;
use cairn_drivers::geometry::{Point, Vector};

/// Ranking settings (the paper's).
#[derive(Debug, Clone, PartialEq)]
pub struct RankParams {
    /// Share kept by c_align (0.5).
    pub align_keep: f64,
    /// At least this many kept by c_align (40).
    pub align_min: usize,
    /// Share kept by c_enc (0.5).
    pub enc_keep: f64,
    /// At least this many kept by c_enc (20).
    pub enc_min: usize,
}

impl Default for RankParams {
    fn default() -> Self {
        RankParams { align_keep: 0.5, align_min: 40, enc_keep: 0.5, enc_min: 20 }
    }
}

/// A grasp's costs.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Costs {
    /// Angle between placement direction and approach, rad.
    pub align: f64,
    /// Centre of mass ahead of the TCP along the approach, m.
    pub enc: f64,
    /// Centre of mass from the approach axis, m.
    pub dist: f64,
}

/// Where a grasp left the ranking.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Tier {
    /// Passed both filters: ordered by c_dist.
    Best,
    /// Passed c_align, cut by c_enc.
    CutByEnc,
    /// Cut by c_align.
    CutByAlign,
}

/// The costs of `h` for placement direction `placement` and centre of mass `com`.
pub fn costs(h: &Hypothesis, placement: &Vector, com: &Point) -> Costs {
    let a = h.approach();
    let r = com - Point::from(h.pose.translation.vector);
    Costs { align: placement.dot(&a).clamp(-1.0, 1.0).acos(), enc: r.dot(&a), dist: r.cross(&a).norm() }
}

/// Ranks `grasps` (each with its costs): best first, every grasp kept, with its tier.
pub fn rank<T>(grasps: Vec<(T, Costs)>, p: &RankParams) -> Vec<(T, Costs, Tier)> {
    let keep = |n: usize, share: f64, min: usize| ((n as f64 * share).ceil() as usize).max(min).min(n);
    let mut all = grasps;
    all.sort_by(|a, b| a.1.align.total_cmp(&b.1.align));
    let k1 = keep(all.len(), p.align_keep, p.align_min);
    let cut_align = all.split_off(k1);
    let mut passed = all;
    passed.sort_by(|a, b| a.1.enc.total_cmp(&b.1.enc));
    let k2 = keep(passed.len(), p.enc_keep, p.enc_min);
    let cut_enc = passed.split_off(k2);
    let by_dist = |v: Vec<(T, Costs)>, tier: Tier| {
        let mut v: Vec<(T, Costs, Tier)> = v.into_iter().map(|(t, c)| (t, c, tier)).collect();
        v.sort_by(|a, b| a.1.dist.total_cmp(&b.1.dist));
        v
    };
    let mut out = by_dist(passed, Tier::Best);
    out.extend(by_dist(cut_enc, Tier::CutByEnc));
    out.extend(by_dist(cut_align, Tier::CutByAlign));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn filters_keep_shares_and_minimums_and_the_best_is_least_c_dist_among_the_kept() {
        // 200 grasps with costs spread independently.
        let grasps: Vec<(usize, Costs)> = (0..200)
            .map(|i| {
                let f = |k: usize| ((i * k) % 200) as f64 / 200.0;
                (i, Costs { align: f(37), enc: f(73), dist: f(11) })
            })
            .collect();
        let ranked = rank(grasps.clone(), &RankParams::default());
        assert_eq!(ranked.len(), 200);
        let best: Vec<_> = ranked.iter().filter(|r| r.2 == Tier::Best).collect();
        assert_eq!(best.len(), 50);
        assert_eq!(ranked.iter().filter(|r| r.2 == Tier::CutByEnc).count(), 50);
        // Every kept grasp beats every one cut by c_align on c_align.
        let worst_kept = ranked.iter().filter(|r| r.2 != Tier::CutByAlign).map(|r| r.1.align).fold(0.0, f64::max);
        assert!(ranked.iter().filter(|r| r.2 == Tier::CutByAlign).all(|r| r.1.align >= worst_kept));
        assert!(best.windows(2).all(|w| w[0].1.dist <= w[1].1.dist));
        // Few grasps: the minimums keep them all.
        let few = rank(grasps[..30].to_vec(), &RankParams::default());
        assert_eq!(few.iter().filter(|r| r.2 == Tier::Best).count(), 20);
        assert_eq!(few.iter().filter(|r| r.2 == Tier::CutByAlign).count(), 0);
        assert!(rank(Vec::<(usize, Costs)>::new(), &RankParams::default()).is_empty());
    }
}
