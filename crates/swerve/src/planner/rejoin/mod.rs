//! Beyond the paper: away from the obstacles the plan is the demonstrated motion itself.
//!
//! The paper measures clearance and convergence; a user who taught a motion also expects it
//! unchanged wherever nothing is in the way. The coupling terms are confined to `2 Delta` of
//! their obstacles ([`crate::action::coupling::Reach`]) and the motion is held to its
//! pre-planned path once an obstacle is passed ([`crate::action::coupling::PathHold`]), but
//! a held motion still returns at a rate: `swerve reproduce demonstrations` measured it a
//! median 7.9 mm (99 %: 12 cm) from the obstacle-free rollout where it is more than
//! `2 Delta` from every obstacle, 455 of 1,075 scenes within 5 mm, and a stiffer hold snaps
//! motions round the far side of a bend (`planner::HOLD_FACTOR`).
//!
//! [`rejoin`] makes the return exact instead. Every stretch where the pre-planned path is
//! more than `2 Delta` from every obstacle, and where the modulated motion strays from it by
//! more than [`STRAY`], is replaced by the pre-planned motion itself, replayed at the plan's
//! time scale `tau` (positions on its path, velocities divided by `tau`), and joined to the
//! modulated motion inside the `2 Delta` band by a quintic in time: position, velocity and
//! acceleration matched at both ends, the minimum-jerk join between two states. The rollout
//! keeps the stretch near each obstacle, where the learned terms and the barrier act; after
//! the last obstacle the plan ends as the pre-planned motion does (at rest on the goal).
//!
//! Each join is searched over where it leaves the rollout (21 points between its band's edge
//! and its closest approach there), where it meets the pre-planned motion (0 to `Delta`
//! along its path past the band, [`search::MEET`]) and its duration (the distance over the
//! mean of the two speeds, times 0.7 to 1.4). It is kept only if it
//! - keeps every obstacle at least `min(Delta, the rollout's own clearance)` away,
//! - keeps off the table and within the workspace,
//! - accelerates no harder than the harder of the rollout and the pre-planned motion
//!   (finite differences of their velocities): no harsher than what it replaces.
//!
//! Of those, the gentlest (smallest peak acceleration) whose samples beyond the band lie
//! within [`STRAY`] of the pre-planned path is taken, else the one that strays least. By
//! the gentlest, not the first in a fixed order: every acceleration scales with the square
//! of the pace, so the order, and the join taken, is the same at any pace; taken latest leave
//! first, a limit that one pace just met and the other just missed made the same
//! demonstration at half and twice its speed 14 mm apart (`planner_demonstrations`'
//! proptest, 5 mm allowed). A stretch with no such join stays as rolled out. Between two
//! obstacles the stretch is replaced only where the rollout passes as many separate bands as
//! the pre-planned path (matched in order; where it has more, a gap whose middle is nearest
//! the pre-planned path inside a band is a bulge out of that band, and its two bands pass as
//! one, [`passes`]); before the first and after the last, always (but
//! for a pre-planned motion that runs past its goal: nothing within `NEAR_GOAL` of the goal
//! is replayed, the goal plane's rollout ends the plan there; the stretch after the last
//! obstacle is replayed up to `NEAR_GOAL` and joined back into the rollout's own end, by
//! the first join that strays no farther than that end lies from the pre-planned path: no
//! join into it strays less).
//!
//! Between two obstacles the splice must keep the rollout's own time across the stretch:
//! the replay is tried at the plan's pace, then at the pace that crosses the stretch as fast
//! as the rollout does (and halfway), and when the gentlest join leaves too little time for a
//! join back, up to [`splice::BACK_SEARCHES`] other joins are tried. Where the rollout leaves
//! the bands and comes back with no replay between (the pre-planned path stays within `2 Delta`
//! there, or no splice keeps the limits), a bridge joins its two bands directly, in its own
//! time, if all of the bridge stays within `2 Delta` of the obstacles and keeps the limits:
//! a motion that bulges out between two close obstacles is held to them instead. A bridge
//! may run past `tau T` (a motion slower than planned): it passes it no farther from the goal
//! than the rollout does, and the plan is made without such bridges if they take it farther
//! past its goal than the rollout went or [`GOAL_LIMIT`] allows.
//!
//! Time: the replay's pace is warped (a cubic in time, on the same path) so that the
//! rollout's samples after a splice keep their times, and after the last obstacle so that
//! the pre-planned sample at `T` falls at the plan's `tau T`; a join back into the rollout
//! ends by `tau T`, and one after the last obstacle ends before it if the pre-planned sample
//! at `T` is still ahead. Replayed at the plan's pace alone, the rollout's later samples were
//! delayed by its lag on the detour, and Table II's mean convergences rose from 2-6 mm to up
//! to 13 mm. The planner keeps a rejoined plan only if it arrives when the rollout does and
//! ends within [`STRAY`] of the rollout's or the pre-planned motion's convergence, whichever
//! is larger.
//!
//! Measured (`swerve reproduce demonstrations`): per-scene stray median 7.9 -> 0.28 mm, 90 %
//! 48 -> 0.98 mm, 1,025 of 1,075 scenes within 5 mm (455 held only; 944 before the paces,
//! back searches, bridges, the replay up to the goal's `NEAR_GOAL` and the bridges past
//! `tau T`); clearances, collisions and arrivals unchanged, overshoots at most 4.4 mm.
//! `docs/design.md` has the rest.
//!
//! Here: the stretches, the bands and their passes ([`passes`]), and the plan's assembly
//! from what the rooms below make: [`limits`] (what a join keeps), [`motion`] (states,
//! quintic joins, replays), [`search`] (the search for a join and its stray), [`splice`]
//! (a stretch spliced, a bridge, the rollout with its splices in place).

mod limits;
mod motion;
mod search;
mod splice;
#[cfg(test)]
mod tests;

use nalgebra::Vector3;

pub(super) use limits::Limits;
use motion::Sampled;
use search::{Search, distance_to};
use splice::{Splice, assemble, bridge, splice_paced};

use super::GOAL_LIMIT;
use super::metrics::{NEAR_GOAL, overshoot};
use crate::action::dmp::{Arrival, Motion};
use crate::geometry::ellipsoid::Ellipsoid;

/// How far (m) the modulated motion may stray from the pre-planned path on a stretch away
/// from the obstacles before the stretch is replaced; also how far a join's samples beyond
/// the band may lie from it for the gentlest such join to be taken.
pub const STRAY: f64 = 1e-3;

/// How many segments either side of the last nearest one the stray test looks at first.
const CURSOR: usize = 40;

/// The modulated motion's timing.
#[derive(Debug, Clone, Copy)]
pub(super) struct Timing<'a> {
    /// Its time scale `tau`: the pre-planned motion is replayed `1 / tau` times as fast.
    pub tau: f64,
    /// Its nominal duration `tau T` (s).
    pub nominal: f64,
    /// When it counts as arrived.
    pub arrival: &'a Arrival,
    /// The goal, where its convergence at `tau T` is measured.
    pub goal: &'a Vector3<f64>,
}

/// The modulated motion `modulated` with its stretches away from the obstacles replaced by the
/// pre-planned motion `preplanned` (module docs); without `tail`, neither the one after the
/// last obstacle nor one that comes within [`NEAR_GOAL`] of the goal. `None` if none is
/// replaced. Both are in the world frame and sampled at the same
/// step.
pub(super) fn rejoin(
    modulated: &Motion,
    preplanned: &Motion,
    tail: bool,
    timing: Timing<'_>,
    limits: Limits<'_>,
) -> Option<Motion> {
    let tau = timing.tau;
    let m = Sampled::new(&modulated.trajectory)?;
    let pre = Sampled::new(&preplanned.trajectory)?;
    if (m.dt - pre.dt).abs() > 1e-9 * m.dt || !(tau.is_finite() && tau > 0.0) {
        return None;
    }
    // Only the obstacles near the two motions' box matter (a join stays between them).
    let (lo, hi) = bounds(m.x.iter().chain(pre.x));
    let margin = 4.0 * limits.clearance;
    let near: Vec<Ellipsoid> = limits
        .obstacles
        .iter()
        .filter(|e| {
            let r = e.semi_axes.max() + margin;
            (0..3).all(|i| e.center[i] >= lo[i] - r && e.center[i] <= hi[i] + r)
        })
        .copied()
        .collect();
    let limits = Limits {
        obstacles: &near,
        ..limits
    };
    // The rollout's distances to the obstacles, exact within the band.
    let band = 2.0 * limits.clearance;
    let m_distance: Vec<f64> = m.x.iter().map(|x| limits.distance(x, band)).collect();
    let m_bands = runs(&m_distance.iter().map(|&d| d <= band).collect::<Vec<_>>());
    let p_bands = runs(&pre.x.iter().map(|x| limits.in_band(x)).collect::<Vec<_>>());
    let (Some(&first), Some(&last)) = (p_bands.first(), p_bands.last()) else {
        return None;
    };
    if m_bands.is_empty() {
        return None;
    }
    let search = Search {
        limits,
        arc: crate::geometry::arc_lengths(pre.x),
        floor: limits.own_clearance.min(limits.clearance),
        peak: m.peak_acceleration().max(pre.peak_acceleration()),
        rate: 1.0 / tau,
        pre,
    };
    // The closest approach of the rollout in each of its bands.
    let closest: Vec<usize> = m_bands
        .iter()
        .map(|&(s, e)| {
            (s..=e)
                .min_by(|&a, &b| m_distance[a].total_cmp(&m_distance[b]))
                .unwrap_or(s)
        })
        .collect();
    let p_last = search.pre.len() - 1;
    // The rollout's bands as they pass the pre-planned path's (module docs): edges, and the
    // closest approaches a join back into and out of each one starts from.
    let groups = passes(&m_bands, &p_bands, m.x, search.pre.x);
    let mut ends: Vec<(usize, usize)> = groups
        .iter()
        .map(|&(a, b)| (m_bands[a].0, m_bands[b].1))
        .collect();
    let mut nearest: Vec<(usize, usize)> = groups
        .iter()
        .map(|&(a, b)| (closest[a], closest[b]))
        .collect();
    // Stretches of the pre-planned path away from the obstacles, each with the rollout's
    // bands it lies between.
    let mut stretches: Vec<(Option<usize>, Option<usize>, usize, usize)> = Vec::new();
    if first.0 > 0 {
        stretches.push((None, Some(0), 0, first.0 - 1));
    }
    if ends.len() == p_bands.len() {
        for k in 0..p_bands.len() - 1 {
            stretches.push((Some(k), Some(k + 1), p_bands[k].1 + 1, p_bands[k + 1].0 - 1));
        }
    }
    if tail && last.1 < p_last {
        stretches.push((Some(ends.len() - 1), None, last.1 + 1, p_last));
    }
    // Without the tail, no stretch replays the pre-planned motion near its goal either.
    let goal = search.pre.x[p_last];
    let near_goal = |&(_, _, lo, hi): &(Option<usize>, Option<usize>, usize, usize)| {
        (lo..=hi).any(|n| (search.pre.x[n] - goal).norm() < NEAR_GOAL)
    };
    stretches.retain(|s| tail || !near_goal(s));
    let nominal_step = (timing.nominal / m.dt).round() as usize;
    if !tail && last.1 < p_last {
        let after_bands = (m_bands[m_bands.len() - 1].1 + 1, last.1 + 1);
        if let Some((band, end, p_near)) = goal_end(&m, search.pre.x, after_bands, nominal_step) {
            ends.push(band);
            nearest.push((end, end));
            stretches.push((
                Some(groups.len() - 1),
                Some(groups.len()),
                last.1 + 1,
                p_near - 1,
            ));
        }
    }
    let mut splices = Vec::new();
    // Which of the rollout's gaps between two bands a splice replaced.
    let mut replayed = vec![false; m_bands.len()];
    for (after, before, lo, hi) in stretches {
        let m_lo = after.map_or(0, |k| ends[k].1 + 1);
        let m_hi = before.map_or(m.len() - 1, |k| ends[k].0.saturating_sub(1));
        if !strays(&m, search.pre.x, (m_lo, m_hi), (lo, hi)) {
            continue;
        }
        let bands = (ends.as_slice(), nearest.as_slice());
        let nominals = (nominal_step, preplanned.nominal);
        let got = splice_paced(&search, &m, bands, (after, before), (lo, hi), nominals);
        if let Some(s) = got {
            if let (Some(k), Some(_)) = (after, before) {
                replayed[groups[k].1] = true;
            }
            splices.push(s);
        }
    }
    // Between two of the rollout's bands that no replay joins, a bridge within the bands.
    let mut bridges = Vec::new();
    for k in 0..m_bands.len().saturating_sub(1) {
        let gap = (m_bands[k].1 + 1, m_bands[k + 1].0 - 1);
        if replayed[k] || !strays(&m, search.pre.x, gap, (0, p_last)) {
            continue;
        }
        bridges.extend(bridge(
            &search,
            &m,
            (m_bands[k].1, closest[k]),
            (m_bands[k + 1].0, closest[k + 1]),
            (nominal_step, timing.goal),
        ));
    }
    let late = |s: &Splice| s.back.as_ref().is_some_and(|b| b.0 > nominal_step);
    let plan = |with_late: bool| {
        let mut all: Vec<&Splice> = splices
            .iter()
            .chain(bridges.iter().filter(|&b| with_late || !late(b)))
            .collect();
        all.sort_by_key(|s| s.leave.as_ref().map_or(0, |l| l.0));
        (!all.is_empty()).then(|| assemble(&m, &all, modulated, preplanned.arrived, timing))
    };
    let motion = plan(true)?;
    // A bridge past `tau T` must not take the plan farther past its goal than the rollout
    // went, or than the goal plane allows: else the plan is made without such bridges.
    let past = |t: &Motion| overshoot(&t.trajectory.positions, timing.goal, t.nominal);
    if bridges.iter().any(late) && past(&motion) > past(modulated).max(GOAL_LIMIT) {
        return plan(false);
    }
    Some(motion)
}

/// Without the tail, the stretch after the last obstacle is replayed up to where the
/// pre-planned path first comes within [`NEAR_GOAL`] of its goal, and joined back into the
/// rollout's own end there: the goal plane's rollout still ends the plan. That end as a band
/// of the rollout (from where it comes within [`NEAR_GOAL`], by `tau T`, to its last sample),
/// its sample nearest the goal by `tau T`, and the pre-planned path's first sample within
/// [`NEAR_GOAL`]; searched after the rollout's and the pre-planned path's last bands
/// (`after`).
fn goal_end(
    m: &Sampled,
    pre: &[Vector3<f64>],
    (m_after, p_after): (usize, usize),
    nominal_step: usize,
) -> Option<((usize, usize), usize, usize)> {
    let goal = pre[pre.len() - 1];
    let within = |x: &Vector3<f64>| (x - goal).norm() < NEAR_GOAL;
    let p_near = (p_after..pre.len()).find(|&n| within(&pre[n]))?;
    let m_near = (m_after..m.len()).find(|&n| within(&m.x[n]))?;
    let to = nominal_step.min(m.len() - 1);
    if p_near <= p_after || m_near > to {
        return None;
    }
    let end = (m_near..=to)
        .min_by(|&a, &b| (m.x[a] - goal).norm().total_cmp(&(m.x[b] - goal).norm()))
        .unwrap_or(m_near);
    Some(((m_near, m.len() - 1), end, p_near))
}

/// The rollout's bands `m_bands` grouped by the pre-planned path's band `p_bands` each passes
/// (first and last index of each group). Where the rollout has more bands than the
/// pre-planned path, a gap whose middle sample's nearest pre-planned sample lies in a band
/// (the rollout bulged out of a band the pre-planned path stays in) joins its two bands,
/// if that leaves as many groups as the pre-planned path has bands; else each band is its
/// own.
fn passes(
    m_bands: &[(usize, usize)],
    p_bands: &[(usize, usize)],
    m: &[Vector3<f64>],
    pre: &[Vector3<f64>],
) -> Vec<(usize, usize)> {
    let own: Vec<(usize, usize)> = (0..m_bands.len()).map(|k| (k, k)).collect();
    if m_bands.len() <= p_bands.len() {
        return own;
    }
    let bulge = |k: usize| {
        let x = m[(m_bands[k].1 + m_bands[k + 1].0) / 2];
        let nearest = (0..pre.len())
            .min_by(|&a, &b| {
                (pre[a] - x)
                    .norm_squared()
                    .total_cmp(&(pre[b] - x).norm_squared())
            })
            .unwrap_or(0);
        p_bands.iter().any(|&(s, e)| (s..=e).contains(&nearest))
    };
    let mut groups: Vec<(usize, usize)> = vec![(0, 0)];
    for k in 0..m_bands.len() - 1 {
        match groups.last_mut() {
            Some(g) if bulge(k) => g.1 = k + 1,
            _ => groups.push((k + 1, k + 1)),
        }
    }
    if groups.len() == p_bands.len() {
        groups
    } else {
        own
    }
}

/// Whether the rollout's samples `m_range` stray farther than [`STRAY`] from the pre-planned
/// path's samples `p_range`: every fifth sample, each against the path near where the last
/// one was nearest, and against the whole stretch only if it seems to.
fn strays(
    m: &Sampled,
    path: &[Vector3<f64>],
    (m_lo, m_hi): (usize, usize),
    (lo, hi): (usize, usize),
) -> bool {
    let (lo, hi) = (lo.saturating_sub(1), (hi + 1).min(path.len() - 1));
    let mut cursor = lo;
    for n in (m_lo..=m_hi.min(m.len() - 1)).step_by(5) {
        let x = &m.x[n];
        let (a, b) = (
            cursor.saturating_sub(CURSOR).max(lo),
            (cursor + CURSOR).min(hi),
        );
        let (k, d) = (a..b.max(a + 1))
            .map(|k| (k, distance_to(x, path, k, k + 1)))
            .min_by(|p, q| p.1.total_cmp(&q.1))
            .unwrap_or((a, f64::INFINITY));
        cursor = k;
        if d > STRAY && distance_to(x, path, lo, hi) > STRAY {
            return true;
        }
    }
    false
}

/// The smallest box round `points`.
fn bounds<'a>(points: impl Iterator<Item = &'a Vector3<f64>>) -> (Vector3<f64>, Vector3<f64>) {
    let inf = Vector3::repeat(f64::INFINITY);
    points.fold((inf, -inf), |(lo, hi), p| (lo.inf(p), hi.sup(p)))
}

/// Index runs `(first, last)` where `flags` is set.
fn runs(flags: &[bool]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut open = None;
    for (n, &f) in flags.iter().enumerate() {
        match (f, open) {
            (true, None) => open = Some(n),
            (false, Some(s)) => {
                out.push((s, n - 1));
                open = None;
            }
            _ => {}
        }
    }
    if let Some(s) = open {
        out.push((s, flags.len() - 1));
    }
    out
}
