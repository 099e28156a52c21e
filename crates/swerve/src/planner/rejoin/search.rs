//! Beyond the paper (the rejoin, [`super`]): the search for a join between the rollout and
//! the pre-planned motion. Candidates over where it leaves, where it meets and how long it
//! takes; the gentlest that keeps the limits and strays least from the pre-planned path; the
//! stray search along that path.

use nalgebra::Vector3;

use super::STRAY;
use super::limits::{Limits, Zone};
use super::motion::{PEAK_POINTS, Quintic, Sampled, State, gentlest_first};
use crate::geometry::distance_to_segment;

/// Where the joins meet the pre-planned motion: this far along its path past its band (or
/// before it, for a join back into the rollout), in multiples of `Delta`, nearest first. A
/// length, not a count of samples: the same motion at another pace is spliced alike.
pub(super) const MEET: [f64; 5] = [0.0, 0.1, 0.3, 0.6, 1.0];

/// How far along the pre-planned path (in multiples of `Delta`) a join's stray is looked for
/// round the sample it meets.
pub(super) const WINDOW: f64 = 1.0;

/// The durations tried for a join, as multiples of its distance over its mean speed.
pub(super) const DURATIONS: [f64; 5] = [0.7, 0.85, 1.0, 1.2, 1.4];

/// Where the joins may leave (or rejoin) the rollout: this many points between its closest
/// approach in the band and the band's edge.
pub(super) const LEAVE: usize = 20;

/// `LEAVE + 1` samples from `a` to `b` (either way round).
pub(super) fn spread(a: usize, b: usize) -> impl Iterator<Item = usize> {
    let n = a.abs_diff(b);
    let step = (n / LEAVE).max(1);
    (0..=n)
        .step_by(step)
        .map(move |k| if b >= a { a + k } else { a - k })
}

/// A join found: its samples (the end states excluded) and how far its samples beyond the
/// band stray from the pre-planned path.
pub(super) struct Join {
    pub(super) samples: Vec<State>,
    pub(super) stray: f64,
}

/// What the search for joins needs.
pub(super) struct Search<'a> {
    pub(super) limits: Limits<'a>,
    pub(super) pre: Sampled<'a>,
    /// The pre-planned path's length up to each sample.
    pub(super) arc: Vec<f64>,
    /// The plan's time scale: the pre-planned motion is replayed `1 / tau` times as fast.
    pub(super) rate: f64,
    /// The smallest clearance a join may keep (m).
    pub(super) floor: f64,
    /// The hardest acceleration a join or a replay may make (m/s^2).
    pub(super) peak: f64,
}

impl Search<'_> {
    /// The join `q` of `steps` steps, if it keeps the limits and strays no farther than
    /// `give_up`; its stray measured against the pre-planned path around sample `near`.
    pub(super) fn join(
        &self,
        q: &Quintic,
        steps: usize,
        near: usize,
        give_up: f64,
    ) -> Option<Join> {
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
    pub(super) fn window(&self, near: usize) -> (usize, usize) {
        let reach = WINDOW * self.limits.clearance;
        let lo = self.arc.partition_point(|&a| a < self.arc[near] - reach);
        let hi = self.arc.partition_point(|&a| a <= self.arc[near] + reach);
        (lo.saturating_sub(1), hi.min(self.pre.len() - 1))
    }

    /// How far a join to `to` may stray and still be taken at once: [`STRAY`], or where `to`
    /// itself lies beyond the band (a join back into the rollout's own end near the goal),
    /// as far as `to` lies from the pre-planned path round sample `near`: no join to it
    /// strays less.
    pub(super) fn enough(&self, to: &State, near: usize) -> f64 {
        if self.limits.zone(&to.x, self.floor) != Zone::Beyond {
            return STRAY;
        }
        let d = beyond(&to.x, (self.pre.x, &self.arc), self.window(near), near, 0.0).0;
        STRAY.max(d)
    }

    /// The first sample at least `MEET[k] Delta` along the path after sample `from`, or the
    /// last one at least that far before it (`after` false).
    pub(super) fn meeting(&self, from: usize, k: usize, after: bool) -> usize {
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
    /// gentlest whose samples beyond the band stray within [`Self::enough`], else the least
    /// straying; with its candidate's tag.
    pub(super) fn best_kept<T: Copy>(
        &self,
        candidates: impl Iterator<Item = (State, State, usize, T)>,
        keep: impl Fn(T, &Join) -> bool,
    ) -> Option<(T, Join)> {
        // Every candidate with every duration, gentlest first: accelerations scale with the
        // square of the pace, so the order (and the join taken) does not depend on it.
        let mut tried: Vec<(State, usize, usize, T)> = Vec::new();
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
                tried.push((to, steps, near, tag));
            }
        }
        let mut best: Option<(T, Join)> = None;
        for i in gentlest_first(&quintics, self.peak) {
            let (to, steps, near, tag) = tried[i];
            let give_up = best.as_ref().map_or(f64::INFINITY, |b| b.1.stray);
            let Some(j) = self
                .join(&quintics[i], steps, near, give_up)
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

/// The distance from `x` to the polyline `path[lo..=hi]`.
pub(super) fn distance_to(x: &Vector3<f64>, path: &[Vector3<f64>], lo: usize, hi: usize) -> f64 {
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
pub(super) fn beyond(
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
pub(super) fn leading(n: usize, holds: impl Fn(usize) -> bool) -> usize {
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
