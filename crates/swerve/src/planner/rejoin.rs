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
//! along its path past the band, [`MEET`]) and its duration (the distance over the mean of
//! the two speeds, times 0.7 to 1.4). It is kept only if it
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
//! join back, up to [`BACK_SEARCHES`] other joins are tried. Where the rollout leaves the
//! bands and comes back with no replay between (the pre-planned path stays within `2 Delta`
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

use nalgebra::Vector3;

use super::GOAL_LIMIT;
use super::metrics::{NEAR_GOAL, overshoot};
use crate::action::dmp::{Arrival, Motion};
use crate::action::trajectory::Trajectory;
use crate::decision::cost_rings::{TableConstraint, Workspace};
use crate::geometry::distance_to_segment;
use crate::geometry::ellipsoid::Ellipsoid;

/// How far (m) the modulated motion may stray from the pre-planned path on a stretch away
/// from the obstacles before the stretch is replaced; also how far a join's samples beyond
/// the band may lie from it for the gentlest such join to be taken.
pub const STRAY: f64 = 1e-3;

/// Where the joins meet the pre-planned motion: this far along its path past its band (or
/// before it, for a join back into the rollout), in multiples of `Delta`, nearest first. A
/// length, not a count of samples: the same motion at another pace is spliced alike.
const MEET: [f64; 5] = [0.0, 0.1, 0.3, 0.6, 1.0];

/// How far along the pre-planned path (in multiples of `Delta`) a join's stray is looked for
/// round the sample it meets.
const WINDOW: f64 = 1.0;

/// The durations tried for a join, as multiples of its distance over its mean speed.
const DURATIONS: [f64; 5] = [0.7, 0.85, 1.0, 1.2, 1.4];

/// How many segments either side of the last nearest one the stray test looks at first.
const CURSOR: usize = 40;

/// At how many points of its time a join's peak acceleration is taken.
const PEAK_POINTS: usize = 32;

/// How many joins leaving the rollout before a stretch between two obstacles are tried for
/// a join back after it.
const BACK_SEARCHES: usize = 6;

/// Where the joins may leave (or rejoin) the rollout: this many points between its closest
/// approach in the band and the band's edge.
const LEAVE: usize = 20;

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
    /// The rollout's own smallest clearance (m): a join keeps `min(Delta, this)`.
    pub own_clearance: f64,
}

/// Where a point lies against a join's limits: closer to an obstacle than its floor, within
/// the band `2 Delta` of one, or beyond the band of every one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Zone {
    Below,
    Within,
    Beyond,
}

impl Limits<'_> {
    /// The obstacles that may lie within `bound` of `x` (their bounding spheres), with the
    /// cheap bounds of their signed distances ([`Ellipsoid::distance_bounds`]).
    fn near<'s>(
        &'s self,
        x: &'s Vector3<f64>,
        bound: f64,
    ) -> impl Iterator<Item = (&'s Ellipsoid, (f64, f64))> + 's {
        self.obstacles
            .iter()
            .filter(move |e| (x - e.center).norm() - e.semi_axes.max() <= bound)
            .map(move |e| (e, e.distance_bounds(x)))
    }

    /// The smallest signed distance from `x` to the obstacles where it is at most `bound`,
    /// else a value above `bound` (`INFINITY` when a bounding sphere or the cheap bounds
    /// decide it): exact where it matters, the root finding only where the bounds leave it
    /// open.
    fn distance(&self, x: &Vector3<f64>, bound: f64) -> f64 {
        self.near(x, bound)
            .fold(f64::INFINITY, |best, (e, (lo, _))| {
                if lo > bound || lo >= best {
                    best
                } else {
                    best.min(e.signed_distance(x))
                }
            })
    }

    /// Whether `x` is within the band `2 Delta` of an obstacle.
    fn in_band(&self, x: &Vector3<f64>) -> bool {
        let band = 2.0 * self.clearance;
        self.near(x, band)
            .any(|(e, (lo, hi))| hi <= band || (lo <= band && e.signed_distance(x) <= band))
    }

    /// Where `x` lies against `floor` and the band: the exact distance only to the obstacles
    /// whose cheap bounds leave it open.
    fn zone(&self, x: &Vector3<f64>, floor: f64) -> Zone {
        let band = 2.0 * self.clearance;
        let mut zone = Zone::Beyond;
        for (e, (lo, hi)) in self.near(x, band) {
            if lo > band || (zone == Zone::Within && lo >= floor) {
                continue;
            }
            let d = if hi < floor || (lo >= floor && hi <= band) {
                hi
            } else {
                e.signed_distance(x)
            };
            if d < floor {
                return Zone::Below;
            }
            if d <= band {
                zone = Zone::Within;
            }
        }
        zone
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
    /// The goal, where its convergence at `tau T` is measured.
    pub goal: &'a Vector3<f64>,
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

    /// The largest acceleration at [`PEAK_POINTS`] points evenly spread in its time (the
    /// same points at any step: a join's rank does not depend on the control rate).
    fn peak(&self) -> f64 {
        self.peak_at(0..=PEAK_POINTS)
    }

    /// A lower bound of [`Self::peak`], a tenth of its cost: the largest acceleration at its
    /// ends and its middle (three of the same points).
    fn peak_bound(&self) -> f64 {
        self.peak_at([0, PEAK_POINTS / 2, PEAK_POINTS])
    }

    /// The largest acceleration at the points `k / PEAK_POINTS` of its time.
    fn peak_at(&self, points: impl IntoIterator<Item = usize>) -> f64 {
        let c = &self.c;
        let (a0, a1, a2, a3) = (c[2] * 2.0, c[3] * 6.0, c[4] * 12.0, c[5] * 20.0);
        let peak = points
            .into_iter()
            .map(|k| {
                let s = k as f64 / PEAK_POINTS as f64;
                (a0 + (a1 + (a2 + a3 * s) * s) * s).norm_squared()
            })
            .fold(0.0, f64::max);
        peak.sqrt() / (self.duration * self.duration)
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

/// The indices of `quintics` whose peak acceleration is within `limit`, gentlest first (equal
/// peaks in their order): a peak is taken in full only when its cheap lower bound
/// ([`Quintic::peak_bound`]) comes first, so a search that takes one of the first few
/// candidates ranks only those.
fn gentlest_first(quintics: &[Quintic], limit: f64) -> impl Iterator<Item = usize> + '_ {
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;
    /// A rank: the peak (or its bound, `exact` false), then the index.
    #[derive(PartialEq)]
    struct Rank(f64, usize, bool);
    impl Eq for Rank {}
    impl PartialOrd for Rank {
        fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
            Some(self.cmp(other))
        }
    }
    impl Ord for Rank {
        fn cmp(&self, other: &Self) -> std::cmp::Ordering {
            self.0.total_cmp(&other.0).then(self.1.cmp(&other.1))
        }
    }
    let mut heap: BinaryHeap<Reverse<Rank>> = quintics
        .iter()
        .enumerate()
        .map(|(i, q)| Reverse(Rank(q.peak_bound(), i, false)))
        .collect();
    std::iter::from_fn(move || {
        while let Some(Reverse(Rank(peak, i, exact))) = heap.pop() {
            if peak > limit {
                return None;
            }
            if exact {
                return Some(i);
            }
            heap.push(Reverse(Rank(quintics[i].peak(), i, true)));
        }
        None
    })
}

/// The distance from `x` to the polyline `path[lo..=hi]`.
fn distance_to(x: &Vector3<f64>, path: &[Vector3<f64>], lo: usize, hi: usize) -> f64 {
    let hi = hi.min(path.len() - 1);
    if lo >= hi {
        return (x - path[lo.min(hi)]).norm();
    }
    crate::geometry::distance_to_polyline(x, &path[lo..=hi])
}

/// The distance from `x` to the polyline `path[lo..=hi]` where it is more than `floor`, else
/// some distance at most `floor`; with the segment it was found at. The segments are tried
/// outward from `start` (the last sample's nearest): the first within `floor` ends the
/// search, which is all a running maximum needs. `arc` is the path's length up to each
/// point: a point `D` from `x` puts every point within `s` along the path from it at least
/// `D - s` from `x`, so the segments that cannot come nearer than the nearest so far are
/// stepped over (a slow motion's crowded end, in one step).
fn beyond(
    x: &Vector3<f64>,
    (path, arc): (&[Vector3<f64>], &[f64]),
    (lo, hi): (usize, usize),
    start: usize,
    floor: f64,
) -> (f64, usize) {
    if lo >= hi {
        return ((x - path[lo.min(hi)]).norm(), lo);
    }
    // Rounding of the summed lengths: a step over stops this short.
    const SLACK: f64 = 1e-12;
    let segment = |k: usize| distance_to_segment(x, &path[k], &path[k + 1]);
    let start = start.clamp(lo, hi - 1);
    let mut best = (segment(start), start);
    // The next segment up (`< hi`) and one past the next one down (`> lo`).
    let (mut up, mut down) = (start + 1, start);
    while best.0 > floor && (up < hi || down > lo) {
        if up < hi {
            let d = segment(up);
            if d < best.0 {
                best = (d, up);
            }
            // Every point of segment `j > up` is within `arc[j + 1] - arc[up + 1]` of its end.
            let reach = (x - path[up + 1]).norm() - best.0 - SLACK;
            let target = arc[up + 1] + reach;
            let next = up + 1;
            up = next + leading(hi.saturating_sub(next), |i| arc[next + 1 + i] < target);
        }
        if best.0 > floor && down > lo {
            let k = down - 1;
            let d = segment(k);
            if d < best.0 {
                best = (d, k);
            }
            // Every point of segment `j < k` is within `arc[k] - arc[j]` of its start.
            let reach = (x - path[k]).norm() - best.0 - SLACK;
            let target = arc[k] - reach;
            down = k - leading(k - lo, |i| arc[k - 1 - i] > target);
        }
    }
    best
}

/// How many of `0..n` lead with `holds` true (`holds` true, then false): an exponential
/// search from 0, cheap where the answer is small.
fn leading(n: usize, holds: impl Fn(usize) -> bool) -> usize {
    let (mut lo, mut step) = (0, 1);
    while lo + step <= n && holds(lo + step - 1) {
        lo += step;
        step *= 2;
    }
    // `holds(lo - 1)`, and the answer is at most `lo + step - 1` (or `n`).
    let mut hi = (lo + step - 1).min(n);
    while lo < hi {
        let mid = lo + (hi - lo) / 2;
        if holds(mid) {
            lo = mid + 1;
        } else {
            hi = mid;
        }
    }
    lo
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

/// `LEAVE + 1` samples from `a` to `b` (either way round).
fn spread(a: usize, b: usize) -> impl Iterator<Item = usize> {
    let n = a.abs_diff(b);
    let step = (n / LEAVE).max(1);
    (0..=n)
        .step_by(step)
        .map(move |k| if b >= a { a + k } else { a - k })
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
    /// The pre-planned path's length up to each sample.
    arc: Vec<f64>,
    /// The plan's time scale: the pre-planned motion is replayed `1 / tau` times as fast.
    rate: f64,
    /// The smallest clearance a join may keep (m).
    floor: f64,
    /// The hardest acceleration a join or a replay may make (m/s^2).
    peak: f64,
}

impl Search<'_> {
    /// The join from `from` to `to` of `steps` steps, if it keeps the limits and strays no
    /// farther than `give_up`; its stray measured against the pre-planned path around sample
    /// `near`.
    fn join(
        &self,
        (from, to): (&State, &State),
        steps: usize,
        near: usize,
        give_up: f64,
    ) -> Option<Join> {
        let q = Quintic::new(from, to, steps, self.pre.dt);
        // A coarse pass first: most joins that cut into the clearance do it at one of these.
        let mut coarse = (1..PEAK_POINTS).map(|k| q.at(k as f64 / PEAK_POINTS as f64).x);
        if coarse.any(|x| self.limits.zone(&x, self.floor) == Zone::Below) {
            return None;
        }
        let window = self.window(near);
        let mut cursor = near.clamp(window.0, window.1);
        let mut stray: f64 = 0.0;
        let mut samples = Vec::with_capacity(steps);
        for k in 1..steps {
            let s = q.at(k as f64 / steps as f64);
            let zone = self.limits.zone(&s.x, self.floor);
            if zone == Zone::Below || !self.limits.allowed(&s.x) {
                return None;
            }
            if zone == Zone::Beyond {
                let (d, nearest) = beyond(&s.x, (self.pre.x, &self.arc), window, cursor, stray);
                cursor = nearest;
                stray = stray.max(d);
                if stray > give_up {
                    return None;
                }
            }
            samples.push(s);
        }
        Some(Join { samples, stray })
    }

    /// The pre-planned samples within [`WINDOW`] `Delta` along the path of sample `near`.
    fn window(&self, near: usize) -> (usize, usize) {
        let reach = WINDOW * self.limits.clearance;
        let lo = self.arc.partition_point(|&a| a < self.arc[near] - reach);
        let hi = self.arc.partition_point(|&a| a <= self.arc[near] + reach);
        (lo.saturating_sub(1), hi.min(self.pre.len() - 1))
    }

    /// How far a join to `to` may stray and still be taken at once: [`STRAY`], or where `to`
    /// itself lies beyond the band (a join back into the rollout's own end near the goal),
    /// as far as `to` lies from the pre-planned path round sample `near`: no join to it
    /// strays less.
    fn enough(&self, to: &State, near: usize) -> f64 {
        if self.limits.zone(&to.x, self.floor) != Zone::Beyond {
            return STRAY;
        }
        let d = beyond(&to.x, (self.pre.x, &self.arc), self.window(near), near, 0.0).0;
        STRAY.max(d)
    }

    /// The first sample at least `MEET[k] Delta` along the path after sample `from`, or the
    /// last one at least that far before it (`after` false).
    fn meeting(&self, from: usize, k: usize, after: bool) -> usize {
        let d = MEET[k] * self.limits.clearance;
        if after {
            self.arc
                .partition_point(|&a| a < self.arc[from] + d)
                .clamp(from, self.arc.len() - 1)
        } else {
            self.arc
                .partition_point(|&a| a <= self.arc[from] - d)
                .saturating_sub(1)
                .min(from)
        }
    }

    /// The join over the candidates `(from, to, near, tag)` (each with every duration of
    /// [`DURATIONS`]) that `keep` accepts: of those within the peak acceleration, the
    /// gentlest whose samples beyond the band stray within [`STRAY`], else the least
    /// straying; with its candidate's tag.
    fn best_kept<T: Copy>(
        &self,
        candidates: impl Iterator<Item = (State, State, usize, T)>,
        keep: impl Fn(T, &Join) -> bool,
    ) -> Option<(T, Join)> {
        // Every candidate with every duration, gentlest first: accelerations scale with the
        // square of the pace, so the order (and the join taken) does not depend on it.
        let mut tried: Vec<(State, State, usize, usize, T)> = Vec::new();
        let mut quintics = Vec::new();
        for (from, to, near, tag) in candidates {
            let speed = 0.5 * (from.v.norm() + to.v.norm());
            if speed <= 0.0 {
                continue;
            }
            let distance = (to.x - from.x).norm();
            for f in DURATIONS {
                let steps = ((f * distance / speed / self.pre.dt).round() as usize).clamp(3, 4000);
                quintics.push(Quintic::new(&from, &to, steps, self.pre.dt));
                tried.push((from, to, steps, near, tag));
            }
        }
        let mut best: Option<(T, Join)> = None;
        for i in gentlest_first(&quintics, self.peak) {
            let (from, to, steps, near, tag) = tried[i];
            let give_up = best.as_ref().map_or(f64::INFINITY, |b| b.1.stray);
            let Some(j) = self
                .join((&from, &to), steps, near, give_up)
                .filter(|j| keep(tag, j))
            else {
                continue;
            };
            if j.stray <= self.enough(&to, near) {
                return Some((tag, j));
            }
            if best.as_ref().is_none_or(|b| j.stray < b.1.stray) {
                best = Some((tag, j));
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
        self.walk(pre, peak, |s| out.push(s)).then_some(out)
    }

    /// Whether its pace stays positive and its acceleration within `peak` (no allocation).
    fn fits(&self, pre: &Sampled, peak: f64) -> bool {
        self.walk(pre, peak, |_| {})
    }

    /// Its states in order, each given to `each`, while they keep the limits of
    /// [`Self::states`]; whether all did.
    fn walk(&self, pre: &Sampled, peak: f64, mut each: impl FnMut(State)) -> bool {
        let mut last: Option<Vector3<f64>> = None;
        for j in 0..=self.samples {
            let (u, du) = self.at(j);
            if du <= 0.0 {
                return false;
            }
            let mut s = pre.state_at(u, du);
            if let Some(v) = last {
                s.a = (s.v - v) / pre.dt;
                if s.a.norm() > peak {
                    return false;
                }
            }
            last = Some(s.v);
            each(s);
        }
        true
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
    let mut arc = Vec::with_capacity(pre.len());
    let mut length = 0.0;
    for n in 0..pre.len() {
        if n > 0 {
            length += (pre.x[n] - pre.x[n - 1]).norm();
        }
        arc.push(length);
    }
    let search = Search {
        limits,
        arc,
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
    // Without the tail, the stretch after the last obstacle is replayed up to where the
    // pre-planned path first comes within `NEAR_GOAL` of the goal, and joined back into the
    // rollout's own end there (where it comes within `NEAR_GOAL`, by `tau T`): the goal
    // plane's rollout still ends the plan.
    if !tail && last.1 < p_last {
        let within = |x: &Vector3<f64>| (x - goal).norm() < NEAR_GOAL;
        let pre_near = (last.1 + 1..=p_last).find(|&n| within(&search.pre.x[n]));
        let m_after = m_bands[m_bands.len() - 1].1 + 1;
        let m_near = (m_after..m.len()).find(|&n| within(&m.x[n]));
        if let (Some(p_near), Some(m_near)) = (pre_near, m_near) {
            let to = nominal_step.min(m.len() - 1);
            if p_near > last.1 + 1 && m_near <= to {
                let end = (m_near..=to)
                    .min_by(|&a, &b| (m.x[a] - goal).norm().total_cmp(&(m.x[b] - goal).norm()))
                    .unwrap_or(m_near);
                ends.push((m_near, m.len() - 1));
                nearest.push((end, end));
                stretches.push((
                    Some(groups.len() - 1),
                    Some(groups.len()),
                    last.1 + 1,
                    p_near - 1,
                ));
            }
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
        // Between two obstacles the replay keeps the rollout's own time across the stretch
        // (its later samples keep theirs): at the plan's pace, else at the pace that crosses
        // the stretch as fast as the rollout does, else halfway.
        let paces = match (after, before) {
            (Some(a), Some(b)) => {
                let own = (ends[b].0 - ends[a].1) as f64;
                let f = ((hi - lo) as f64 / search.rate / own).clamp(0.5, 2.0);
                [1.0, f, 0.5 * (1.0 + f)]
            }
            _ => [1.0; 3],
        };
        let mut got = None;
        for (i, f) in paces.iter().enumerate() {
            if i > 0 && (f - paces[i - 1]).abs() < 0.05 {
                continue;
            }
            got = splice(
                &search,
                &m,
                bands,
                (after, before),
                (lo, hi),
                nominals,
                search.rate * f,
            );
            if got.is_some() {
                break;
            }
        }
        if let Some(s) = got {
            if let (Some(k), Some(_)) = (after, before) {
                replayed[groups[k].1] = true;
            }
            splices.push(s);
        }
    }
    // Between two of the rollout's bands that no replay joins, a bridge within the bands.
    let mut late = false;
    for k in 0..m_bands.len().saturating_sub(1) {
        let gap = (m_bands[k].1 + 1, m_bands[k + 1].0 - 1);
        if replayed[k] || !strays(&m, search.pre.x, gap, (0, p_last)) {
            continue;
        }
        let got = bridge(
            &search,
            &m,
            (m_bands[k].1, closest[k]),
            (m_bands[k + 1].0, closest[k + 1]),
            (nominal_step, timing.goal),
        );
        if let Some(s) = got {
            late |= s.back.as_ref().is_some_and(|b| b.0 > nominal_step);
            splices.push(s);
        }
    }
    splices.sort_by_key(|s| s.leave.as_ref().map_or(0, |l| l.0));
    if splices.is_empty() {
        return None;
    }
    let motion = assemble(&m, &splices, modulated, preplanned.arrived, timing);
    // A bridge past `tau T` must not take the plan farther past its goal than the rollout
    // went, or than the goal plane allows: else the plan is made without such bridges.
    let past = |t: &Motion| overshoot(&t.trajectory.positions, timing.goal, t.nominal);
    if late && past(&motion) > past(modulated).max(GOAL_LIMIT) {
        splices.retain(|s| {
            !(s.replay.is_empty() && s.back.as_ref().is_some_and(|b| b.0 > nominal_step))
        });
        if splices.is_empty() {
            return None;
        }
        return Some(assemble(
            &m,
            &splices,
            modulated,
            preplanned.arrived,
            timing,
        ));
    }
    Some(motion)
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

/// Two of the rollout's steps: a band's first and last, or the closest approaches in it that
/// a join back into it and a join out of it start from.
type Steps = (usize, usize);

/// The splice of the stretch `lo..=hi` of the pre-planned path, between the rollout's bands
/// `after` and `before` (module docs), if its joins are found. The rollout's samples after
/// it keep their times: the replay's pace is warped to fit between the joins (and, after
/// the last obstacle, to bring the pre-planned motion's sample at `T` to the plan's `tau T`).
fn splice(
    search: &Search,
    m: &Sampled,
    bands: (&[Steps], &[Steps]),
    (after, before): (Option<usize>, Option<usize>),
    (lo, hi): (usize, usize),
    (nominal_step, pre_nominal): (usize, usize),
    pace: f64,
) -> Option<Splice> {
    let (m_bands, closest) = bands;
    // Leave the rollout between its band's edge and its closest approach there (latest
    // first) for the pre-planned motion just past its band (nearest first); between two
    // obstacles, in the first half of the stretch.
    // After the last obstacle, the replay from the pre-planned sample `from` at the plan's
    // step `start`: the pre-planned sample at `T` at the plan's `tau T` if it is still ahead
    // (none if that step is already past), the rest at the plan's pace.
    let warp = |from: usize, start: usize| -> Option<Option<Replay>> {
        if pre_nominal <= from {
            return Some(None);
        }
        // A join that ends after `tau T` leaves the pre-planned motion late there.
        Some(Some(Replay {
            from: from as f64,
            to: pre_nominal as f64,
            samples: nominal_step.checked_sub(start).filter(|&k| k > 0)?,
            pace: (pace, pace),
        }))
    };
    let tail = |from: usize, start: usize| -> Option<Vec<State>> {
        let last = search.pre.len() - 1;
        let mut u = from as f64;
        let mut states = Vec::new();
        if let Some(w) = warp(from, start)? {
            states = w.states(&search.pre, search.peak)?;
            states.pop();
            u = pre_nominal as f64;
        }
        while u < last as f64 {
            states.push(search.pre.state_at(u, pace));
            u += pace;
        }
        states.push(search.pre.state(last, pace));
        Some(states)
    };
    // Back from the pre-planned motion just before its next band `k` (nearest first) into
    // the rollout between its band's edge and its closest approach (earliest first), the
    // replay starting at the pre-planned sample `from` at the plan's step `start_step`.
    let back_from = |k: usize, from: usize, start_step: usize| {
        let candidates = (0..MEET.len())
            .map(|i| search.meeting(hi, i, false))
            .filter(|&sg| sg > from)
            .flat_map(|sg| spread(m_bands[k].0, closest[k].0).map(move |n| (n, sg)))
            // Back by `tau T`: a splice that runs past it would leave the plan on the
            // pre-planned path's middle there, where the rollout is near its goal.
            .filter(|&(n, _)| n <= nominal_step)
            .map(|(n, sg)| (search.pre.state(sg, pace), m.state(n, 1.0), sg, (n, sg)));
        let replay = |(n, sg): (usize, usize), join: &Join| {
            let end_step = n.checked_sub(join.samples.len() + 1)?;
            Some(Replay {
                from: from as f64,
                to: sg as f64,
                samples: end_step.checked_sub(start_step).filter(|&k| k > 0)?,
                pace: (pace, pace),
            })
        };
        let fits = |tag, j: &Join| replay(tag, j).is_some_and(|r| r.fits(&search.pre, search.peak));
        let ((n, sg), join) = search.best_kept(candidates, fits)?;
        let states = replay((n, sg), &join)?.states(&search.pre, search.peak)?;
        Some((states, Some((n, join))))
    };
    let leave = match after {
        None => None,
        Some(k) => {
            let limit = if before.is_some() { (lo + hi) / 2 } else { hi };
            let candidates = || {
                (0..MEET.len())
                    .map(|i| search.meeting(lo, i, true))
                    .filter(|&sg| sg <= limit)
                    .flat_map(|sg| spread(m_bands[k].1, closest[k].1).map(move |n| (n, sg)))
                    .map(|(n, sg)| (m.state(n, 1.0), search.pre.state(sg, pace), sg, (n, sg)))
            };
            let start = |(n, _): (usize, usize), j: &Join| n + j.samples.len() + 1;
            match before {
                // Between two obstacles the join must leave time for a join back: the
                // gentlest leave first, else up to `BACK_SEARCHES` leaves that may.
                Some(b) => {
                    let gentlest = search.best_kept(candidates(), |_, _| true)?;
                    let (tag, j) = &gentlest;
                    if back_from(b, tag.1, start(*tag, j)).is_some() {
                        Some(gentlest)
                    } else {
                        let searches = std::cell::Cell::new(0);
                        let fits = |tag: (usize, usize), j: &Join| {
                            searches.set(searches.get() + 1);
                            searches.get() <= BACK_SEARCHES
                                && back_from(b, tag.1, start(tag, j)).is_some()
                        };
                        Some(search.best_kept(candidates(), fits)?)
                    }
                }
                // After the last obstacle the join must leave room for the tail's warp.
                None => {
                    let fits = |tag: (usize, usize), j: &Join| {
                        warp(tag.1, start(tag, j))
                            .is_some_and(|w| w.is_none_or(|w| w.fits(&search.pre, search.peak)))
                    };
                    Some(search.best_kept(candidates(), fits)?)
                }
            }
        }
    };
    // Where the replay starts: its pre-planned sample and its step in the plan.
    let (from, start_step) = leave
        .as_ref()
        .map_or((0, 0), |((n, sg), j)| (*sg, n + j.samples.len() + 1));
    let (replay, back) = match before {
        Some(k) => back_from(k, from, start_step)?,
        None => (tail(from, start_step)?, None),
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

/// The bridge between two of the rollout's bands: a join from between the closest approach
/// and the edge of the first (`(edge, closest)`) to between the edge and the closest approach
/// of the second, in the rollout's own time (its later samples keep their times), all of it
/// within `2 Delta` of the obstacles and keeping the limits; the gentlest such. One that is
/// not over by `tau T` (`nominal_step`, where the plan's convergence is measured) passes it
/// no farther from `goal` than the rollout does.
fn bridge(
    search: &Search,
    m: &Sampled,
    (first_edge, first_closest): (usize, usize),
    (second_edge, second_closest): (usize, usize),
    (nominal_step, goal): (usize, &Vector3<f64>),
) -> Option<Splice> {
    let tried: Vec<(usize, usize)> = spread(first_edge, first_closest)
        .flat_map(|n| spread(second_edge, second_closest).map(move |e| (n, e)))
        // Over by `tau T`, where the plan's convergence is measured.
        .filter(|&(n, e)| e > n + 2)
        .collect();
    let quintics: Vec<Quintic> = tried
        .iter()
        .map(|&(n, e)| Quintic::new(&m.state(n, 1.0), &m.state(e, 1.0), e - n, m.dt))
        .collect();
    gentlest_first(&quintics, search.peak).find_map(|i| {
        let (n, e) = tried[i];
        // Nothing beyond the band: a join there would stray from the pre-planned path.
        let join = search.join((&m.state(n, 1.0), &m.state(e, 1.0)), e - n, 0, 0.0)?;
        // One over after `tau T` passes it no farther from the goal than the rollout does.
        if n < nominal_step && nominal_step < e {
            let at = |x: &Vector3<f64>| (x - goal).norm();
            if at(&join.samples[nominal_step - n - 1].x) > at(&m.x[nominal_step]) {
                return None;
            }
        }
        let back = Join {
            samples: Vec::new(),
            stray: 0.0,
        };
        Some(Splice {
            leave: Some((n, join)),
            replay: Vec::new(),
            back: Some((e, back)),
        })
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
    use proptest::prelude::*;

    proptest! {
        /// The stray search steps over segments by the path's length, and must still find
        /// the nearest of them (or one within `floor`): on a spiral that slows into a crowded
        /// end, from any sample, against every segment of the window.
        #[test]
        fn the_stray_search_finds_the_nearest_segment(
            x in prop::array::uniform3(-0.3..0.3f64),
            slow in 0.5..8.0f64,
            window in (0usize..400, 0usize..400),
            start in 0usize..400,
            floor in 0.0..0.05f64,
        ) {
            let path: Vec<Vector3<f64>> = (0..400)
                .map(|k| {
                    let s = 1.0 - (-slow * k as f64 / 400.0).exp();
                    let r = 0.2 * (1.0 - 0.8 * s);
                    Vector3::new(r * (9.0 * s).cos(), r * (9.0 * s).sin(), 0.02 * s)
                })
                .collect();
            let mut arc = vec![0.0];
            for w in path.windows(2) {
                arc.push(arc.last().unwrap() + (w[1] - w[0]).norm());
            }
            let x = Vector3::from(x);
            let (lo, hi) = (window.0.min(window.1), window.0.max(window.1));
            let (d, k) = beyond(&x, (&path, &arc), (lo, hi), start, floor);
            let exact = distance_to(&x, &path, lo, hi);
            if exact > floor || d > floor {
                prop_assert!((d - exact).abs() <= 1e-12, "{d} against {exact}");
            }
            if lo < hi {
                prop_assert!(k >= lo && k < hi);
                prop_assert_eq!(d, distance_to_segment(&x, &path[k], &path[k + 1]));
            }
        }

        /// The exponential search counts what a scan counts.
        #[test]
        fn leading_counts_the_leading_trues(n in 0usize..300, t in 0usize..320) {
            prop_assert_eq!(leading(n, |i| i < t), t.min(n));
        }
    }

    fn state(x: [f64; 3], v: [f64; 3], a: [f64; 3]) -> State {
        State {
            x: Vector3::from(x),
            v: Vector3::from(v),
            a: Vector3::from(a),
        }
    }

    /// The step of the test motions (s).
    const DT: f64 = 0.005;

    /// A motion along x at 0.3 m/s for `n` steps of [`DT`], `lateral(x)` off it in y.
    fn along_x(n: usize, lateral: &dyn Fn(f64) -> f64) -> Motion {
        let mut tr = Trajectory::with_capacity(n);
        for k in 0..n {
            let (t, x) = (k as f64 * DT, 0.3 * k as f64 * DT);
            let dy = (lateral(x + 1e-6) - lateral(x - 1e-6)) / 2e-6 * 0.3;
            tr.t.push(t);
            tr.positions.push(Vector3::new(x, lateral(x), 0.0));
            tr.velocities.push(Vector3::new(0.3, dy, 0.0));
        }
        Motion {
            trajectory: tr,
            nominal: n - 1,
            arrived: true,
        }
    }

    fn sigmoid(x: f64) -> f64 {
        1.0 / (1.0 + (-x).exp())
    }

    /// The smallest signed distance from `x` to `obstacles`.
    fn distance(obstacles: &[Ellipsoid], x: &Vector3<f64>) -> f64 {
        obstacles
            .iter()
            .map(|e| e.signed_distance(x))
            .fold(f64::INFINITY, f64::min)
    }

    /// `modulated` rejoined to `pre` round `obstacles` at `Delta` = 3 cm, at `tau` = 1 with
    /// its last sample at `tau T`; and the rollout's own clearance.
    fn rejoined(
        modulated: &Motion,
        pre: &Motion,
        obstacles: &[Ellipsoid],
        tail: bool,
    ) -> (Option<Motion>, f64) {
        let last = modulated.trajectory.positions.len() - 1;
        rejoined_by(modulated, pre, obstacles, tail, last)
    }

    /// [`rejoined`], `tau T` at the rollout's step `nominal`.
    fn rejoined_by(
        modulated: &Motion,
        pre: &Motion,
        obstacles: &[Ellipsoid],
        tail: bool,
        nominal: usize,
    ) -> (Option<Motion>, f64) {
        let m = &modulated.trajectory.positions;
        let own = m
            .iter()
            .map(|x| distance(obstacles, x))
            .fold(f64::INFINITY, f64::min);
        let arrival = Arrival::default();
        let timing = Timing {
            tau: 1.0,
            nominal: nominal as f64 * DT,
            arrival: &arrival,
            goal: pre.trajectory.positions.last().unwrap(),
        };
        let limits = Limits {
            obstacles,
            clearance: 0.03,
            table: None,
            workspace: None,
            own_clearance: own,
        };
        (rejoin(modulated, pre, tail, timing, limits), own)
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

    /// Two balls 10 cm apart on a line, the rollout 5 cm off it past both and bulging to
    /// 9 cm between them, out of both bands: the pre-planned line is within `2 Delta` of one
    /// or the other throughout, so nothing is replayed there, and the bulge is bridged
    /// within the bands in the rollout's own time.
    #[test]
    fn a_bulge_between_two_obstacles_is_bridged_within_their_bands() {
        let lateral = |x: f64| {
            0.05 * (sigmoid((x - 0.40) / 0.01) - sigmoid((x - 0.56) / 0.01))
                + 0.04 * (-((x - 0.48) / 0.02).powi(2)).exp()
        };
        let (pre, modulated) = (along_x(400, &|_| 0.0), along_x(400, &lateral));
        let balls = [
            Ellipsoid::sphere(Vector3::new(0.43, 0.0, 0.0), 0.015).unwrap(),
            Ellipsoid::sphere(Vector3::new(0.53, 0.0, 0.0), 0.015).unwrap(),
        ];
        let (delta, m) = (0.03, &modulated.trajectory.positions);
        assert!(
            m.iter()
                .any(|x| distance(&balls, x) > 2.0 * delta && x.y > 0.08)
        );
        let (out, own) = rejoined(&modulated, &pre, &balls, true);
        let out = out.expect("bridged");
        let p = &out.trajectory.positions;
        assert_eq!(p.len(), m.len(), "the rollout's own time");
        // The bulge is gone (the stretches before and after the balls are replayed).
        let between = p.iter().filter(|x| (0.45..0.51).contains(&x.x));
        assert!(between.clone().count() > 30);
        assert!(
            between.clone().all(|x| x.y < 0.07),
            "{:?}",
            between.collect::<Vec<_>>()
        );
        for x in p {
            let d = distance(&balls, x);
            assert!(d >= own.min(delta) - 1e-9, "{d}");
            assert!(d <= 2.0 * delta || x.y.abs() <= STRAY, "{x:?} {d}");
        }
    }

    /// A rollout that bulges out of the band of an obstacle the pre-planned path stays near
    /// has a band more than the pre-planned path: its two bands there pass one, and the
    /// stretch between the obstacles is still replayed.
    #[test]
    fn a_band_left_and_entered_again_passes_one_band() {
        let gauss = |x: f64, c: f64, w: f64| (-((x - c) / w).powi(2)).exp();
        let lateral = |x: f64| {
            0.04 * gauss(x, 0.15, 0.04)
                + 0.02 * (sigmoid((x - 0.24) / 0.01) - sigmoid((x - 0.36) / 0.01))
                + 0.04 * gauss(x, 0.45, 0.04)
                + 0.06 * gauss(x, 0.45, 0.012)
        };
        let (pre, modulated) = (along_x(400, &|_| 0.0), along_x(400, &lateral));
        let balls = [
            Ellipsoid::sphere(Vector3::new(0.15, 0.0, 0.0), 0.015).unwrap(),
            Ellipsoid::sphere(Vector3::new(0.45, 0.0, 0.0), 0.015).unwrap(),
        ];
        let m = &modulated.trajectory.positions;
        let flags: Vec<bool> = m.iter().map(|x| distance(&balls, x) <= 0.06).collect();
        assert_eq!(
            runs(&flags).len(),
            3,
            "the rollout leaves the second band once"
        );
        let (out, _) = rejoined(&modulated, &pre, &balls, true);
        let p = out.expect("rejoined").trajectory.positions;
        let between = p.iter().filter(|x| (0.27..0.33).contains(&x.x));
        assert!(between.clone().count() > 30);
        assert!(
            between.clone().all(|x| x.y.abs() <= STRAY),
            "{:?}",
            between.collect::<Vec<_>>()
        );
    }

    /// A motion slower than planned is still in the bulge at `tau T`: the bridge runs past it,
    /// passing it nearer the goal than the bulge does.
    #[test]
    fn a_bulge_at_tau_t_is_bridged_past_it() {
        let lateral = |x: f64| {
            0.05 * (sigmoid((x - 0.40) / 0.01) - sigmoid((x - 0.56) / 0.01))
                + 0.04 * (-((x - 0.48) / 0.02).powi(2)).exp()
        };
        let (pre, modulated) = (along_x(400, &|_| 0.0), along_x(400, &lateral));
        let balls = [
            Ellipsoid::sphere(Vector3::new(0.43, 0.0, 0.0), 0.015).unwrap(),
            Ellipsoid::sphere(Vector3::new(0.53, 0.0, 0.0), 0.015).unwrap(),
        ];
        // `tau T` at x = 0.48, the bulge's top, before the second ball's band.
        let nominal = 320;
        let m = &modulated.trajectory.positions;
        let second = (0..m.len())
            .find(|&k| m[k].x > 0.5 && distance(&balls, &m[k]) <= 0.06)
            .unwrap();
        assert!(second > nominal, "{second}");
        let (out, _) = rejoined_by(&modulated, &pre, &balls, true, nominal);
        let p = out.expect("bridged").trajectory.positions;
        let goal = pre.trajectory.positions.last().unwrap();
        assert!((p[nominal] - goal).norm() <= (m[nominal] - goal).norm());
        assert!(
            p[nominal].y < 0.07 && m[nominal].y > 0.08,
            "{:?}",
            p[nominal]
        );
    }

    /// Without the tail (a pre-planned motion that runs past its goal), the stretch after the
    /// last obstacle is still replayed, up to `NEAR_GOAL` of the goal, and joined back into
    /// the rollout's own end, which is kept.
    #[test]
    fn without_the_tail_the_rollout_keeps_its_own_end() {
        // Round a ball at x = 0.3, left 3 cm off, back on the line near the goal (0.5985).
        let lateral = |x: f64| {
            0.06 * (-((x - 0.3) / 0.03).powi(2)).exp()
                + 0.03 * sigmoid((x - 0.3) / 0.02) * (1.0 - sigmoid((x - 0.55) / 0.01))
        };
        let (pre, modulated) = (along_x(400, &|_| 0.0), along_x(400, &lateral));
        let ball = [Ellipsoid::sphere(Vector3::new(0.3, 0.0, 0.0), 0.02).unwrap()];
        let (delta, m) = (0.03, &modulated.trajectory.positions);
        assert!(m.iter().any(|x| x.x > 0.45 && x.x < 0.5 && x.y > 0.025));
        let (out, own) = rejoined(&modulated, &pre, &ball, false);
        let out = out.expect("rejoined");
        let p = &out.trajectory.positions;
        assert_eq!(p.len(), m.len());
        assert_eq!(p[p.len() - 1], m[m.len() - 1], "the rollout's own end");
        for x in p {
            assert!(ball[0].signed_distance(x) >= own.min(delta) - 1e-9);
            if ball[0].signed_distance(x) > 2.0 * delta && x.x < 0.57 {
                assert!(x.y.abs() <= STRAY, "{x:?}");
            }
        }
    }

    /// A motion along x at 0.3 m/s, its rollout pushed 6 cm sideways round a ball and left
    /// 3 cm off after it: rejoined, beyond `2 Delta` of the ball it is on the pre-planned
    /// line, it keeps its clearance and ends where the pre-planned motion does.
    #[test]
    fn a_detour_left_off_the_path_rejoins_it() {
        let dt = DT;
        let bump = |x: f64| {
            let up = 0.06 * (-((x - 0.5) / 0.03).powi(2)).exp();
            let rest = 0.03 / (1.0 + (-(x - 0.5) / 0.02).exp());
            up + rest
        };
        let n = 400; // 0.6 m
        let (pre, modulated) = (along_x(n, &|_| 0.0), along_x(n, &bump));
        let ball = [Ellipsoid::sphere(Vector3::new(0.5, 0.0, 0.0), 0.02).unwrap()];
        let delta = 0.03;
        let before = modulated
            .trajectory
            .positions
            .iter()
            .map(|p| p.y)
            .fold(0.0, f64::max);
        assert!(before > 0.06);
        let (out, own) = rejoined(&modulated, &pre, &ball, true);
        let out = out.expect("rejoined");
        let p = &out.trajectory.positions;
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
