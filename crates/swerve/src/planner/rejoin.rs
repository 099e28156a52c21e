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
//! Each join is searched over where it leaves (after the modulated motion's closest approach
//! in the band, latest first), where it meets the pre-planned motion (its first samples
//! past the band, nearest first) and its duration (the distance over the mean of the two
//! speeds, times 1, 1.4 or 0.7), and is kept only if it
//! - keeps every obstacle at least `min(Delta, the rollout's own clearance)` away,
//! - keeps off the table and within the workspace,
//! - accelerates no harder than the harder of the rollout and the pre-planned motion
//!   (finite differences of their velocities): no harsher than what it replaces,
//!
//! the first candidate whose samples beyond the band lie within [`STRAY`] of the pre-planned
//! path winning, else the one that strays least. A stretch with no such join stays as rolled
//! out. Between two obstacles the stretch is replaced only where the rollout passes as many
//! separate bands as the pre-planned path (matched in order); before the first and after the
//! last, always (but for a pre-planned motion that runs past its goal: nothing within
//! `NEAR_GOAL` of the goal is replayed, the goal plane's rollout ends the plan there).
//!
//! Time: the replay's pace is warped (a cubic in time, on the same path) so that the
//! rollout's samples after a splice keep their times, and after the last obstacle so that
//! the pre-planned sample at `T` falls at the plan's `tau T`. Replayed at the plan's pace
//! alone, the rollout's later samples were delayed by its lag on the detour, and Table II's
//! mean convergences rose from 2-6 mm to up to 13 mm. The planner keeps a rejoined plan only
//! if it arrives when the rollout does and converges within [`STRAY`] of it.
//!
//! Off by default: the joins' meeting points ([`MEET`]) are counted in samples, so the same
//! demonstration at two paces is spliced differently (the pace-invariance proptest of
//! `planner_demonstrations` finds paths 14 mm apart with it on).
//!
//! Measured (`swerve reproduce demonstrations` with it on): per-scene stray median 7.9 -> 0.09 mm, 90 %
//! 48 -> 14 mm, 939 of 1,075 scenes within 5 mm (455 before); clearances, collisions,
//! arrivals and overshoots unchanged; Table II's mean convergences lower in all 12 rows.

use nalgebra::Vector3;

use super::metrics::NEAR_GOAL;
use crate::action::dmp::{Arrival, Motion};
use crate::action::trajectory::Trajectory;
use crate::decision::cost_rings::{TableConstraint, Workspace};
use crate::geometry::ellipsoid::Ellipsoid;

/// How far (m) the modulated motion may stray from the pre-planned path on a stretch away
/// from the obstacles before the stretch is replaced; also how far a join's samples beyond
/// the band may lie from it for the join to be taken at once.
pub const STRAY: f64 = 1e-3;

/// Where the joins meet the pre-planned motion: this many samples past its band (or before
/// it, for a join back into the rollout), nearest first.
const MEET: [usize; 5] = [1, 4, 10, 20, 35];

/// The durations tried for a join, as multiples of its distance over its mean speed.
const DURATIONS: [f64; 3] = [1.0, 1.4, 0.7];

/// Where the joins may leave (or rejoin) the rollout: this many points between its closest
/// approach in the band and the band's edge.
const LEAVE: usize = 10;

/// What a rejoined plan must keep.
#[derive(Debug, Clone, Copy)]
pub(super) struct Limits<'a> {
    /// The obstacles (world frame).
    pub obstacles: &'a [Ellipsoid],
    /// The requested clearance `Delta` (m).
    pub clearance: f64,
    /// The table, if any.
    pub table: Option<&'a TableConstraint>,
    /// The workspace, if any.
    pub workspace: Option<&'a Workspace>,
}

impl Limits<'_> {
    /// The smallest signed distance from `x` to the obstacles, `INFINITY` beyond `bound`
    /// of every one (a bounding sphere decides most of them).
    fn distance(&self, x: &Vector3<f64>, bound: f64) -> f64 {
        self.obstacles
            .iter()
            .filter(|e| (x - e.center).norm() - e.semi_axes.max() <= bound)
            .map(|e| e.signed_distance(x))
            .fold(f64::INFINITY, f64::min)
    }

    /// Whether `x` is within the band `2 Delta` of an obstacle.
    fn in_band(&self, x: &Vector3<f64>) -> bool {
        self.distance(x, 2.0 * self.clearance) <= 2.0 * self.clearance
    }

    /// Whether `x` keeps off the table and within the workspace.
    fn allowed(&self, x: &Vector3<f64>) -> bool {
        !self.table.is_some_and(|t| t.violated_by(x))
            && self.workspace.is_none_or(|w| w.contains(x))
    }
}

/// The modulated motion's timing.
#[derive(Debug, Clone, Copy)]
pub(super) struct Timing<'a> {
    /// Its time scale `tau`: the pre-planned motion is replayed `1 / tau` times as fast.
    pub tau: f64,
    /// Its nominal duration `tau T` (s).
    pub nominal: f64,
    /// When it counts as arrived.
    pub arrival: &'a Arrival,
}

/// A state of a motion: position, velocity, acceleration.
#[derive(Debug, Clone, Copy)]
struct State {
    x: Vector3<f64>,
    v: Vector3<f64>,
    a: Vector3<f64>,
}

/// A motion sampled at a fixed step, with its accelerations (central differences of the
/// velocities).
struct Sampled<'a> {
    x: &'a [Vector3<f64>],
    v: &'a [Vector3<f64>],
    dt: f64,
}

impl<'a> Sampled<'a> {
    fn new(t: &'a Trajectory) -> Option<Self> {
        let dt = t.t.get(1)? - t.t[0];
        (t.positions.len() >= 3 && dt > 0.0).then_some(Self {
            x: &t.positions,
            v: &t.velocities,
            dt,
        })
    }

    fn len(&self) -> usize {
        self.x.len()
    }

    fn acceleration(&self, n: usize) -> Vector3<f64> {
        let (a, b) = (n.saturating_sub(1), (n + 1).min(self.len() - 1));
        (self.v[b] - self.v[a]) / ((b - a) as f64 * self.dt)
    }

    fn peak_acceleration(&self) -> f64 {
        (0..self.len())
            .map(|n| self.acceleration(n).norm())
            .fold(0.0, f64::max)
    }

    /// The state at sample `n`, replayed `rate` times as fast.
    fn state(&self, n: usize, rate: f64) -> State {
        State {
            x: self.x[n],
            v: self.v[n] * rate,
            a: self.acceleration(n) * rate * rate,
        }
    }

    /// The state at the fractional sample `u` (linear between samples), replayed `rate`
    /// times as fast.
    fn state_at(&self, u: f64, rate: f64) -> State {
        let k = (u.floor() as usize).min(self.len() - 2);
        let f = (u - k as f64).clamp(0.0, 1.0);
        let (s, e) = (self.state(k, rate), self.state(k + 1, rate));
        State {
            x: s.x + (e.x - s.x) * f,
            v: s.v + (e.v - s.v) * f,
            a: s.a + (e.a - s.a) * f,
        }
    }
}

/// The quintic from `from` to `to` over `steps` steps of `dt`: its coefficients in the
/// normalised time `s = t / (steps dt)`.
struct Quintic {
    c: [Vector3<f64>; 6],
    duration: f64,
}

impl Quintic {
    fn new(from: &State, to: &State, steps: usize, dt: f64) -> Self {
        let t = steps as f64 * dt;
        let (c0, c1, c2) = (from.x, from.v * t, from.a * (t * t / 2.0));
        let d = to.x - c0 - c1 - c2;
        let dv = to.v * t - c1 - c2 * 2.0;
        let da = to.a * (t * t) - c2 * 2.0;
        Self {
            c: [
                c0,
                c1,
                c2,
                d * 10.0 - dv * 4.0 + da * 0.5,
                d * -15.0 + dv * 7.0 - da,
                d * 6.0 - dv * 3.0 + da * 0.5,
            ],
            duration: t,
        }
    }

    fn at(&self, s: f64) -> State {
        let c = &self.c;
        let t = self.duration;
        State {
            x: c[0] + (c[1] + (c[2] + (c[3] + (c[4] + c[5] * s) * s) * s) * s) * s,
            v: (c[1] + (c[2] * 2.0 + (c[3] * 3.0 + (c[4] * 4.0 + c[5] * (5.0 * s)) * s) * s) * s)
                / t,
            a: (c[2] * 2.0 + (c[3] * 6.0 + (c[4] * 12.0 + c[5] * (20.0 * s)) * s) * s) / (t * t),
        }
    }
}

/// The distance from `x` to the polyline `path[lo..=hi]`.
fn distance_to(x: &Vector3<f64>, path: &[Vector3<f64>], lo: usize, hi: usize) -> f64 {
    let hi = hi.min(path.len() - 1);
    if lo >= hi {
        return (x - path[lo.min(hi)]).norm();
    }
    crate::geometry::distance_to_polyline(x, &path[lo..=hi])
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

/// A join found: its samples (the end states excluded) and how far its samples beyond the
/// band stray from the pre-planned path.
struct Join {
    samples: Vec<State>,
    stray: f64,
}

/// What the search for joins needs.
struct Search<'a> {
    limits: Limits<'a>,
    pre: Sampled<'a>,
    /// The plan's time scale: the pre-planned motion is replayed `1 / tau` times as fast.
    rate: f64,
    floor: f64,
    peak: f64,
}

impl Search<'_> {
    /// The join from `from` to `to` of `steps` steps, if it keeps the limits; its stray
    /// measured against the pre-planned path around sample `near`.
    fn join(&self, from: &State, to: &State, steps: usize, near: usize) -> Option<Join> {
        let q = Quintic::new(from, to, steps, self.pre.dt);
        let band = 2.0 * self.limits.clearance;
        let mut stray: f64 = 0.0;
        let mut samples = Vec::with_capacity(steps);
        for k in 1..steps {
            let s = q.at(k as f64 / steps as f64);
            let d = self.limits.distance(&s.x, band);
            if d < self.floor || s.a.norm() > self.peak || !self.limits.allowed(&s.x) {
                return None;
            }
            if d > band {
                let (lo, hi) = (near.saturating_sub(60), near + 60);
                stray = stray.max(distance_to(&s.x, self.pre.x, lo, hi));
            }
            samples.push(s);
        }
        Some(Join { samples, stray })
    }

    /// The best join over the candidates `(from, to, near, tag)`, tried in order (each with
    /// every duration of [`DURATIONS`]): the first that strays within [`STRAY`], else the
    /// least straying; with its candidate's tag.
    fn best<T: Copy>(
        &self,
        candidates: impl Iterator<Item = (State, State, usize, T)>,
    ) -> Option<(T, Join)> {
        self.best_kept(candidates, |_, _| true)
    }

    /// [`Self::best`] over the joins that `keep` accepts.
    fn best_kept<T: Copy>(
        &self,
        candidates: impl Iterator<Item = (State, State, usize, T)>,
        keep: impl Fn(T, &Join) -> bool,
    ) -> Option<(T, Join)> {
        let mut best: Option<(T, Join)> = None;
        for (from, to, near, tag) in candidates {
            let speed = 0.5 * (from.v.norm() + to.v.norm());
            if speed <= 0.0 {
                continue;
            }
            let distance = (to.x - from.x).norm();
            for f in DURATIONS {
                let steps = ((f * distance / speed / self.pre.dt).round() as usize).clamp(3, 4000);
                let Some(j) = self.join(&from, &to, steps, near).filter(|j| keep(tag, j)) else {
                    continue;
                };
                if j.stray <= STRAY {
                    return Some((tag, j));
                }
                if best.as_ref().is_none_or(|b| j.stray < b.1.stray) {
                    best = Some((tag, j));
                }
            }
        }
        best
    }
}

/// A replay of the pre-planned motion over `samples` steps, from its sample `from` to `to`,
/// its pace (pre-planned samples per step) going from `pace.0` to `pace.1` along a cubic in
/// time (a time warp: the positions stay on the pre-planned path).
#[derive(Debug, Clone, Copy)]
struct Replay {
    from: f64,
    to: f64,
    samples: usize,
    pace: (f64, f64),
}

impl Replay {
    /// The pre-planned sample and the pace at step `j` (`0..=samples`).
    fn at(&self, j: usize) -> (f64, f64) {
        let k = self.samples.max(1) as f64;
        let s = j as f64 / k;
        let (s2, s3) = (s * s, s * s * s);
        let (a, b) = (self.from, self.to);
        let (r0, r1) = (self.pace.0 * k, self.pace.1 * k);
        let u = (2.0 * s3 - 3.0 * s2 + 1.0) * a
            + (s3 - 2.0 * s2 + s) * r0
            + (-2.0 * s3 + 3.0 * s2) * b
            + (s3 - s2) * r1;
        let du = ((6.0 * s2 - 6.0 * s) * a
            + (3.0 * s2 - 4.0 * s + 1.0) * r0
            + (-6.0 * s2 + 6.0 * s) * b
            + (3.0 * s2 - 2.0 * s) * r1)
            / k;
        (u, du)
    }

    /// Its states, if its pace stays positive and its acceleration within `peak`.
    fn states(&self, pre: &Sampled, peak: f64) -> Option<Vec<State>> {
        let mut out: Vec<State> = Vec::with_capacity(self.samples + 1);
        for j in 0..=self.samples {
            let (u, du) = self.at(j);
            if du <= 0.0 {
                return None;
            }
            let mut s = pre.state_at(u, du);
            if let Some(prev) = out.last() {
                s.a = (s.v - prev.v) / pre.dt;
                if s.a.norm() > peak {
                    return None;
                }
            }
            out.push(s);
        }
        Some(out)
    }
}

/// How a stretch away from the obstacles is made: the rollout up to sample `leave` and a
/// join to the pre-planned motion (none before the first obstacle), its replay, and a join
/// back into the rollout at its sample `back` (none after the last obstacle, where the
/// replay runs on to the pre-planned motion's end at the plan's pace).
struct Splice {
    leave: Option<(usize, Join)>,
    replay: Vec<State>,
    back: Option<(usize, Join)>,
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
    let m_bands = runs(&m.x.iter().map(|x| limits.in_band(x)).collect::<Vec<_>>());
    let p_bands = runs(&pre.x.iter().map(|x| limits.in_band(x)).collect::<Vec<_>>());
    let (Some(&first), Some(&last)) = (p_bands.first(), p_bands.last()) else {
        return None;
    };
    if m_bands.is_empty() {
        return None;
    }
    let own = (0..m.len())
        .map(|n| limits.distance(&m.x[n], f64::INFINITY))
        .fold(f64::INFINITY, f64::min);
    let search = Search {
        limits,
        floor: own.min(limits.clearance),
        peak: m.peak_acceleration().max(pre.peak_acceleration()),
        rate: 1.0 / tau,
        pre,
    };
    // The closest approach of the rollout in each of its bands.
    let closest: Vec<usize> = m_bands
        .iter()
        .map(|&(s, e)| {
            (s..=e)
                .min_by(|&a, &b| {
                    let d = |n: usize| limits.distance(&m.x[n], f64::INFINITY);
                    d(a).total_cmp(&d(b))
                })
                .unwrap_or(s)
        })
        .collect();
    let p_last = search.pre.len() - 1;
    // Stretches of the pre-planned path away from the obstacles, each with the rollout's
    // bands it lies between.
    let mut stretches: Vec<(Option<usize>, Option<usize>, usize, usize)> = Vec::new();
    if first.0 > 0 {
        stretches.push((None, Some(0), 0, first.0 - 1));
    }
    if m_bands.len() == p_bands.len() {
        for k in 0..p_bands.len() - 1 {
            stretches.push((Some(k), Some(k + 1), p_bands[k].1 + 1, p_bands[k + 1].0 - 1));
        }
    }
    if tail && last.1 < p_last {
        stretches.push((Some(m_bands.len() - 1), None, last.1 + 1, p_last));
    }
    // Without the tail, no stretch replays the pre-planned motion near its goal either.
    let goal = search.pre.x[p_last];
    let near_goal = |&(_, _, lo, hi): &(Option<usize>, Option<usize>, usize, usize)| {
        (lo..=hi).any(|n| (search.pre.x[n] - goal).norm() < NEAR_GOAL)
    };
    stretches.retain(|s| tail || !near_goal(s));
    let nominal_step = (timing.nominal / m.dt).round() as usize;
    let mut splices = Vec::new();
    for (after, before, lo, hi) in stretches {
        let m_lo = after.map_or(0, |k| m_bands[k].1 + 1);
        let m_hi = before.map_or(m.len() - 1, |k| m_bands[k].0.saturating_sub(1));
        if !strays(&m, search.pre.x, (m_lo, m_hi), (lo, hi)) {
            continue;
        }
        let bands = (m_bands.as_slice(), closest.as_slice());
        let nominals = (nominal_step, preplanned.nominal);
        if let Some(s) = splice(&search, &m, bands, (after, before), (lo, hi), nominals) {
            splices.push(s);
        }
    }
    if splices.is_empty() {
        return None;
    }
    Some(assemble(
        &m,
        &splices,
        modulated,
        preplanned.arrived,
        timing,
    ))
}

/// Whether the rollout's samples `m_range` stray farther than [`STRAY`] from the pre-planned
/// path's samples `p_range` (every fifth sample, each against the path from where the last
/// one was nearest).
fn strays(
    m: &Sampled,
    path: &[Vector3<f64>],
    (m_lo, m_hi): (usize, usize),
    (lo, hi): (usize, usize),
) -> bool {
    (m_lo..=m_hi.min(m.len() - 1))
        .step_by(5)
        .any(|n| distance_to(&m.x[n], path, lo.saturating_sub(1), hi + 1) > STRAY)
}

/// The splice of the stretch `lo..=hi` of the pre-planned path, between the rollout's bands
/// `after` and `before` (module docs), if its joins are found. The rollout's samples after
/// it keep their times: the replay's pace is warped to fit between the joins (and, after
/// the last obstacle, to bring the pre-planned motion's sample at `T` to the plan's `tau T`).
fn splice(
    search: &Search,
    m: &Sampled,
    bands: (&[(usize, usize)], &[usize]),
    (after, before): (Option<usize>, Option<usize>),
    (lo, hi): (usize, usize),
    (nominal_step, pre_nominal): (usize, usize),
) -> Option<Splice> {
    let (m_bands, closest) = bands;
    let pace = search.rate;
    // `LEAVE + 1` samples from `a` to `b` (either way round).
    let between = |a: usize, b: usize| {
        let n = a.abs_diff(b);
        let step = (n / LEAVE).max(1);
        (0..=n)
            .step_by(step)
            .map(move |k| if b >= a { a + k } else { a - k })
    };
    // Leave the rollout between its band's edge and its closest approach there (latest
    // first) for the pre-planned motion just past its band (nearest first); between two
    // obstacles, in the first half of the stretch.
    let leave = match after {
        None => None,
        Some(k) => {
            let limit = if before.is_some() { (lo + hi) / 2 } else { hi };
            let candidates = MEET
                .iter()
                .map(|&d| lo + d - 1)
                .filter(|&sg| sg <= limit)
                .flat_map(|sg| between(m_bands[k].1, closest[k]).map(move |n| (n, sg)))
                .map(|(n, sg)| (m.state(n, 1.0), search.pre.state(sg, pace), sg, (n, sg)));
            Some(search.best(candidates)?)
        }
    };
    // Where the replay starts: its pre-planned sample and its step in the plan.
    let (from, start_step) = leave
        .as_ref()
        .map_or((0, 0), |((n, sg), j)| (*sg, n + j.samples.len() + 1));
    let (replay, back) = match before {
        // Back from the pre-planned motion just before its next band (nearest first) into
        // the rollout between its band's edge and its closest approach (earliest first).
        Some(k) => {
            let candidates = MEET
                .iter()
                .filter_map(|&d| (hi + 1).checked_sub(d))
                .filter(|&sg| sg > from)
                .flat_map(|sg| between(m_bands[k].0, closest[k]).map(move |n| (n, sg)))
                .map(|(n, sg)| (search.pre.state(sg, pace), m.state(n, 1.0), sg, (n, sg)));
            let replay = |(n, sg): (usize, usize), join: &Join| {
                let end_step = n.checked_sub(join.samples.len() + 1)?;
                Replay {
                    from: from as f64,
                    to: sg as f64,
                    samples: end_step.checked_sub(start_step).filter(|&k| k > 0)?,
                    pace: (pace, pace),
                }
                .states(&search.pre, search.peak)
            };
            let ((n, sg), join) =
                search.best_kept(candidates, |tag, j| replay(tag, j).is_some())?;
            (replay((n, sg), &join)?, Some((n, join)))
        }
        // After the last obstacle: the pre-planned sample at `T` at the plan's `tau T`, if
        // it is still ahead; the rest at the plan's pace.
        None => {
            let last = search.pre.len() - 1;
            let mut states = Vec::new();
            let mut u = from as f64;
            if pre_nominal > from && nominal_step > start_step {
                let warp = Replay {
                    from: from as f64,
                    to: pre_nominal as f64,
                    samples: nominal_step - start_step,
                    pace: (pace, pace),
                };
                states = warp.states(&search.pre, search.peak)?;
                states.pop();
                u = pre_nominal as f64;
            }
            while u < last as f64 {
                states.push(search.pre.state_at(u, pace));
                u += pace;
            }
            states.push(search.pre.state(last, pace));
            (states, None)
        }
    };
    if !(lo..=hi).all(|n| search.limits.allowed(&search.pre.x[n])) {
        return None;
    }
    Some(Splice {
        leave: leave.map(|((n, _), j)| (n, j)),
        replay,
        back,
    })
}

/// The rollout with its splices in place, as a motion.
fn assemble(
    m: &Sampled,
    splices: &[Splice],
    modulated: &Motion,
    preplanned_arrived: bool,
    timing: Timing,
) -> Motion {
    let mut out = Trajectory::with_capacity(m.len());
    let push = |out: &mut Trajectory, s: &State| {
        out.t.push(out.t.len() as f64 * m.dt);
        out.positions.push(s.x);
        out.velocities.push(s.v);
    };
    let mut next = 0usize; // the rollout's next sample to take
    for s in splices {
        if let Some((n, join)) = &s.leave {
            for k in next..=*n {
                push(&mut out, &m.state(k, 1.0));
            }
            join.samples.iter().for_each(|j| push(&mut out, j));
        }
        s.replay.iter().for_each(|j| push(&mut out, j));
        next = match &s.back {
            Some((n, join)) => {
                join.samples.iter().for_each(|j| push(&mut out, j));
                *n
            }
            None => m.len(),
        };
    }
    for k in next..m.len() {
        push(&mut out, &m.state(k, 1.0));
    }
    let in_time = out
        .t
        .last()
        .is_some_and(|&t| t <= timing.arrival.limit * timing.nominal);
    let ends_replayed = splices.last().is_some_and(|s| s.back.is_none());
    let arrived = in_time
        && if ends_replayed {
            preplanned_arrived
        } else {
            modulated.arrived
        };
    let nominal = ((timing.nominal / m.dt).round() as usize).min(out.positions.len() - 1);
    Motion {
        trajectory: out,
        nominal,
        arrived,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state(x: [f64; 3], v: [f64; 3], a: [f64; 3]) -> State {
        State {
            x: Vector3::from(x),
            v: Vector3::from(v),
            a: Vector3::from(a),
        }
    }

    #[test]
    fn a_join_matches_both_states() {
        let (from, to) = (
            state([0.0, 0.1, 0.0], [0.3, -0.2, 0.0], [1.0, 0.0, -2.0]),
            state([0.2, 0.0, 0.05], [0.3, 0.0, 0.1], [0.0, 0.5, 0.0]),
        );
        let q = Quintic::new(&from, &to, 80, 0.005);
        for (s, want) in [(0.0, from), (1.0, to)] {
            let got = q.at(s);
            assert!((got.x - want.x).norm() < 1e-12);
            assert!((got.v - want.v).norm() < 1e-10);
            assert!((got.a - want.a).norm() < 1e-8);
        }
    }

    #[test]
    fn a_replay_at_its_own_pace_is_uniform() {
        let r = Replay {
            from: 10.0,
            to: 60.0,
            samples: 100,
            pace: (0.5, 0.5),
        };
        for j in 0..=100 {
            let (u, du) = r.at(j);
            assert!((u - (10.0 + 0.5 * j as f64)).abs() < 1e-9, "{j}: {u}");
            assert!((du - 0.5).abs() < 1e-9);
        }
    }

    #[test]
    fn runs_are_the_set_stretches() {
        let f = [true, true, false, false, true, false, true];
        assert_eq!(runs(&f), vec![(0, 1), (4, 4), (6, 6)]);
        assert!(runs(&[false; 4]).is_empty());
    }

    /// A motion along x at 0.3 m/s, its rollout pushed 6 cm sideways round a ball and left
    /// 3 cm off after it: rejoined, beyond `2 Delta` of the ball it is on the pre-planned
    /// line, it keeps its clearance and ends where the pre-planned motion does.
    #[test]
    fn a_detour_left_off_the_path_rejoins_it() {
        let dt = 0.005;
        let line = |n: usize, lateral: &dyn Fn(f64) -> f64| {
            let mut tr = Trajectory::with_capacity(n);
            for k in 0..n {
                let t = k as f64 * dt;
                let x = 0.3 * t;
                let y = lateral(x);
                let dy = (lateral(x + 1e-6) - lateral(x - 1e-6)) / 2e-6 * 0.3;
                tr.t.push(t);
                tr.positions.push(Vector3::new(x, y, 0.0));
                tr.velocities.push(Vector3::new(0.3, dy, 0.0));
            }
            tr
        };
        let bump = |x: f64| {
            let up = 0.06 * (-((x - 0.5) / 0.03).powi(2)).exp();
            let rest = 0.03 / (1.0 + (-(x - 0.5) / 0.02).exp());
            up + rest
        };
        let n = 400; // 0.6 m
        let pre = Motion {
            trajectory: line(n, &|_| 0.0),
            nominal: n - 1,
            arrived: true,
        };
        let modulated = Motion {
            trajectory: line(n, &bump),
            nominal: n - 1,
            arrived: true,
        };
        let ball = [Ellipsoid::sphere(Vector3::new(0.5, 0.0, 0.0), 0.02).unwrap()];
        let delta = 0.03;
        let limits = Limits {
            obstacles: &ball,
            clearance: delta,
            table: None,
            workspace: None,
        };
        let arrival = Arrival::default();
        let timing = Timing {
            tau: 1.0,
            nominal: (n - 1) as f64 * dt,
            arrival: &arrival,
        };
        let before = modulated
            .trajectory
            .positions
            .iter()
            .map(|p| p.y)
            .fold(0.0, f64::max);
        assert!(before > 0.06);
        let out = rejoin(&modulated, &pre, true, timing, limits).expect("rejoined");
        let p = &out.trajectory.positions;
        let own = modulated
            .trajectory
            .positions
            .iter()
            .map(|x| ball[0].signed_distance(x))
            .fold(f64::INFINITY, f64::min);
        let mut away = 0;
        for x in p {
            let d = ball[0].signed_distance(x);
            assert!(d >= own.min(delta) - 1e-9, "{d}");
            if d > 2.0 * delta {
                away += 1;
                assert!(x.y.abs() <= STRAY, "{x:?}");
            }
        }
        assert!(away > 100);
        assert!((p[p.len() - 1] - pre.trajectory.positions[n - 1]).norm() < 1e-9);
        // No step jumps: the speed stays that of the two motions' range.
        for w in p.windows(2) {
            assert!((w[1] - w[0]).norm() / dt < 1.0);
        }
    }
}
