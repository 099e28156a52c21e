//! Path metrics (Sec. V): the exact clearance of a path to each obstacle, its convergence
//! to the goal, its collisions and its length.
//!
//! Beyond the paper, for scenes of many obstacles: the path's samples are bounded by a
//! two-level hierarchy of axis-aligned boxes ([`PathBounds`]: the whole path, then runs of
//! [`RUN`] consecutive samples), and an obstacle's bounding sphere is tested against it before
//! any exact distance. The exact clearance is the same minimum over the samples as a plain
//! scan's (the boxes only skip samples that cannot lower it); an obstacle farther than a cap
//! from every box can be given its bound instead ([`PathBounds::clearance`]), which is how the
//! planner's rollouts pass the obstacles far from them at the cost of a few box tests each.

use nalgebra::Vector3;
use serde::Serialize;

use crate::action::dmp::Motion;
use crate::geometry::ellipsoid::Ellipsoid;
use crate::geometry::moving::MovingEllipsoid;

/// Metrics of one path.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[non_exhaustive]
pub struct PathMetrics {
    /// Minimum signed distance to any obstacle (m; +inf without obstacles).
    pub min_clearance: f64,
    /// Distance from the position at the nominal duration `tau T` to the goal (m; the
    /// paper's convergence).
    pub convergence: f64,
    /// Whether the motion arrived (at the goal and at rest, [`crate::action::dmp::Arrival`])
    /// before its time limit.
    pub arrived: bool,
    /// When it arrived (s), if it did.
    pub arrival_time: Option<f64>,
    /// How far (m) the path goes past the goal, along the direction it comes in from where it
    /// enters [`NEAR_GOAL`] of it on the approach that brings it there by the nominal
    /// duration `tau T` (the first one after it if it is late), at any time after that entry:
    /// a motion that runs through its goal and comes back counts (0 if it never comes near).
    /// One that has run through and come back within `NEAR_GOAL` already by `tau T` is read
    /// as approaching from the far side.
    pub overshoot: f64,
    /// Number of obstacles the path enters (clearance <= 0).
    pub collisions: usize,
    /// Number of obstacles passed closer than the requested clearance.
    pub below_clearance: usize,
    /// Path length (m).
    pub length: f64,
}

/// The minimum exact signed distance from `points` to `e`. The exact distance is skipped
/// where the lower bound `|p - c| - lambda_max` cannot beat the minimum found so far.
pub fn min_signed_distance(points: &[Vector3<f64>], e: &Ellipsoid) -> f64 {
    min_signed_distance_from(points, e, f64::INFINITY)
}

/// [`min_signed_distance`], given that the minimum is at most `best` (or `best` itself if no
/// sample beats it).
pub(super) fn min_signed_distance_from(points: &[Vector3<f64>], e: &Ellipsoid, best: f64) -> f64 {
    let reach = e.semi_axes.max();
    points.iter().fold(best, |best, p| {
        if (p - e.center).norm() - reach >= best {
            best
        } else {
            best.min(e.signed_distance(p))
        }
    })
}

/// Samples per box of [`PathBounds`].
pub const RUN: usize = 16;

/// An axis-aligned box `(lo, hi)`.
type Aabb = (Vector3<f64>, Vector3<f64>);

/// The distance from `p` to the box (0 inside).
fn box_distance(b: &Aabb, p: &Vector3<f64>) -> f64 {
    (p.sup(&b.0).inf(&b.1) - p).norm()
}

/// The box of `points` (at least one).
fn bounding_box(points: &[Vector3<f64>]) -> Aabb {
    let first = points[0];
    points
        .iter()
        .fold((first, first), |(lo, hi), p| (lo.inf(p), hi.sup(p)))
}

/// A path's samples bounded by boxes: the whole path's, and one per run of `RUN` (16)
/// consecutive samples.
pub struct PathBounds<'a> {
    points: &'a [Vector3<f64>],
    whole: Option<Aabb>,
    runs: Vec<Aabb>,
}

impl<'a> PathBounds<'a> {
    /// The boxes of `points`.
    pub fn new(points: &'a [Vector3<f64>]) -> Self {
        let runs: Vec<Aabb> = points.chunks(RUN).map(bounding_box).collect();
        let whole = runs
            .iter()
            .copied()
            .reduce(|a, b| (a.0.inf(&b.0), a.1.sup(&b.1)));
        Self {
            points,
            whole,
            runs,
        }
    }

    /// A lower bound of the signed distance from any sample to `e`: the distance from the
    /// box of the whole path to the obstacle's bounding sphere (`+inf` without samples).
    pub fn coarse_bound(&self, e: &Ellipsoid) -> f64 {
        self.whole.as_ref().map_or(f64::INFINITY, |b| {
            box_distance(b, &e.center) - e.semi_axes.max()
        })
    }

    /// The exact minimum signed distance from the samples to `e` (the value of
    /// [`min_signed_distance`]), the runs visited nearest first and skipped where their box
    /// cannot beat the minimum found so far.
    pub fn min_signed_distance(&self, e: &Ellipsoid) -> f64 {
        self.clearance(e, f64::INFINITY)
    }

    /// The exact minimum signed distance from the samples to `e` where it is at most `cap`;
    /// otherwise a lower bound of it that is above `cap` (the distance from the boxes to the
    /// obstacle's bounding sphere), with no exact distance computed.
    pub fn clearance(&self, e: &Ellipsoid, cap: f64) -> f64 {
        let reach = e.semi_axes.max();
        let coarse = self.coarse_bound(e);
        if coarse > cap || self.runs.is_empty() {
            return coarse;
        }
        let mut order: Vec<(f64, usize)> = self
            .runs
            .iter()
            .enumerate()
            .map(|(k, b)| (box_distance(b, &e.center) - reach, k))
            .collect();
        let run = |k: usize| &self.points[k * RUN..((k + 1) * RUN).min(self.points.len())];
        // The nearest run first (a linear scan), then only the runs that can beat it, nearest
        // first: a far obstacle sorts nothing.
        let Some(first) = order
            .iter()
            .copied()
            .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
        else {
            return coarse;
        };
        if first.0 > cap {
            return first.0;
        }
        let mut best = min_signed_distance_from(run(first.1), e, f64::INFINITY);
        order.retain(|&(bound, k)| k != first.1 && bound < best);
        order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for (bound, k) in order {
            if bound >= best {
                break;
            }
            best = min_signed_distance_from(run(k), e, best);
        }
        best
    }
}

/// Metrics of `motion` against `obstacles` (world frame).
pub fn path_metrics(
    motion: &Motion,
    obstacles: &[Ellipsoid],
    goal: &Vector3<f64>,
    clearance: f64,
) -> (PathMetrics, Vec<f64>) {
    let bounds = PathBounds::new(&motion.trajectory.positions);
    let per: Vec<f64> = obstacles
        .iter()
        .map(|e| bounds.min_signed_distance(e))
        .collect();
    let metrics = metrics_of(motion, &per, goal, clearance);
    (metrics, per)
}

/// Metrics of `motion` against obstacles that move: `obstacles[i]` at each sample's time, if
/// it is there then (world frame). The clearance to an obstacle is the smallest signed
/// distance of a sample to where the obstacle was at that sample's time (+inf if never
/// there).
pub fn moving_path_metrics(
    motion: &Motion,
    obstacles: &[MovingEllipsoid],
    goal: &Vector3<f64>,
    clearance: f64,
) -> (PathMetrics, Vec<f64>) {
    let samples = motion.trajectory.t.iter().zip(&motion.trajectory.positions);
    let per: Vec<f64> = obstacles
        .iter()
        .map(|o| {
            samples
                .clone()
                .filter_map(|(&t, p)| o.at(t).map(|e| e.signed_distance(p)))
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    (metrics_of(motion, &per, goal, clearance), per)
}

/// The metrics of `motion` given its clearance `per` obstacle (exact, or bounds above
/// `clearance` where they do not matter).
pub(crate) fn metrics_of(
    motion: &Motion,
    per: &[f64],
    goal: &Vector3<f64>,
    clearance: f64,
) -> PathMetrics {
    let positions = &motion.trajectory.positions;
    let length = crate::geometry::polyline_length(positions);
    PathMetrics {
        min_clearance: per.iter().copied().fold(f64::INFINITY, f64::min),
        convergence: positions
            .get(motion.nominal)
            .map_or(f64::INFINITY, |p| (p - goal).norm()),
        arrived: motion.arrived,
        arrival_time: motion
            .arrived
            .then(|| motion.trajectory.t.last().copied())
            .flatten(),
        overshoot: overshoot(positions, goal, motion.nominal),
        collisions: per.iter().filter(|&&c| c <= 0.0).count(),
        below_clearance: per.iter().filter(|&&c| c < clearance).count(),
        length,
    }
}

/// How near the goal (m) a path must come before [`PathMetrics::overshoot`] counts.
pub const NEAR_GOAL: f64 = 0.02;

/// The overshoot of `positions` past `goal` (see [`PathMetrics::overshoot`]), the approach
/// being the one that brings the path within [`NEAR_GOAL`] by its sample `nominal` (the
/// nominal duration `tau T`), or the first one after it if the path is not there yet.
pub(super) fn overshoot(positions: &[Vector3<f64>], goal: &Vector3<f64>, nominal: usize) -> f64 {
    let near = |p: &Vector3<f64>| (p - goal).norm() < NEAR_GOAL;
    let nominal = nominal.min(positions.len().saturating_sub(1));
    // Where the approach enters NEAR_GOAL: back from `nominal` while near, else forward.
    let entry = if positions.get(nominal).is_some_and(near) {
        positions[..nominal]
            .iter()
            .rposition(|p| !near(p))
            .map_or(0, |k| k + 1)
    } else {
        match positions[nominal..].iter().position(near) {
            Some(k) => nominal + k,
            None => return 0.0,
        }
    };
    let Some(approach) = entry
        .checked_sub(1)
        .and_then(|k| (goal - positions[k]).try_normalize(1e-12))
    else {
        return 0.0;
    };
    positions[entry..]
        .iter()
        .map(|p| (p - goal).dot(&approach))
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Samples every millimetre along `x` from `from` to `to`.
    fn along_x(from: f64, to: f64) -> Vec<Vector3<f64>> {
        let n = ((to - from).abs() * 1e3).round() as usize;
        (0..=n)
            .map(|k| Vector3::new(from + (to - from) * k as f64 / n as f64, 0.0, 0.0))
            .collect()
    }

    /// A path that runs 3 cm through its goal and comes back overshoots by 3 cm, whether its
    /// nominal end is on the way through or before it arrives. (Back at the goal by then, the
    /// return counts as the approach: the limit the docs of [`PathMetrics::overshoot`] name.)
    #[test]
    fn a_run_through_and_back_counts() {
        let goal = Vector3::x();
        let mut path = along_x(0.0, 1.03);
        path.extend(along_x(1.03, 1.0));
        assert_eq!(overshoot(&path, &goal, path.len() - 1), 0.0);
        let through = 1015;
        assert!((overshoot(&path, &goal, through) - 0.03).abs() < 1e-9);
        // Nominal end before it arrives: the first approach after it.
        assert!((overshoot(&path, &goal, 500) - 0.03).abs() < 1e-9);
        // Straight in and stopped: nothing.
        assert_eq!(overshoot(&along_x(0.0, 1.0), &goal, 1000), 0.0);
    }

    /// A path that passes its goal early (a loop the demonstration made) and comes back to it
    /// from the other side by its nominal end: only the last approach counts.
    #[test]
    fn an_earlier_pass_by_the_goal_does_not_count() {
        let goal = Vector3::x();
        let mut path = along_x(0.0, 1.10);
        path.extend(along_x(1.10, 0.998));
        path.extend(along_x(0.998, 1.0));
        let end = path.len() - 1;
        // Coming in along -x from 1.10, it stops 2 mm past the goal on that approach.
        assert!((overshoot(&path, &goal, end) - 0.002).abs() < 1e-9);
        // A path that never comes near: nothing.
        assert_eq!(overshoot(&along_x(0.0, 0.5), &goal, 500), 0.0);
    }
}
