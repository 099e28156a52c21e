//! Path metrics (Sec. V): the exact clearance of a path to each obstacle, its convergence
//! to the goal, its collisions and its length.

use nalgebra::Vector3;

use crate::action::dmp::Motion;
use crate::geometry::ellipsoid::Ellipsoid;
use crate::geometry::moving::MovingEllipsoid;

/// Metrics of one path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathMetrics {
    /// Minimum signed distance to any obstacle (m; +inf without obstacles).
    pub clearance: f64,
    /// Distance from the position at the nominal duration `tau T` to the goal (m; the
    /// paper's convergence).
    pub convergence: f64,
    /// Whether the motion arrived (at the goal and at rest, [`crate::action::dmp::Arrival`])
    /// before its time limit.
    pub arrived: bool,
    /// When it arrived (s), if it did.
    pub arrival_time: Option<f64>,
    /// How far (m) the path goes past the goal along the direction it comes in from where it
    /// enters [`NEAR_GOAL`] of it for the last time (0 if it never does).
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
    let reach = e.semi_axes.max();
    points.iter().fold(f64::INFINITY, |best, p| {
        if (p - e.center).norm() - reach >= best {
            best
        } else {
            best.min(e.signed_distance(p))
        }
    })
}

/// Metrics of `motion` against `obstacles` (world frame).
pub fn path_metrics(
    motion: &Motion,
    obstacles: &[Ellipsoid],
    goal: &Vector3<f64>,
    clearance: f64,
) -> (PathMetrics, Vec<f64>) {
    let positions = &motion.trajectory.positions;
    let per: Vec<f64> = obstacles
        .iter()
        .map(|e| min_signed_distance(positions, e))
        .collect();
    (metrics_with(motion, &per, goal, clearance), per)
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
    (metrics_with(motion, &per, goal, clearance), per)
}

/// The metrics of `motion` whose smallest clearance to each obstacle is `per`.
fn metrics_with(motion: &Motion, per: &[f64], goal: &Vector3<f64>, clearance: f64) -> PathMetrics {
    let positions = &motion.trajectory.positions;
    PathMetrics {
        clearance: per.iter().copied().fold(f64::INFINITY, f64::min),
        convergence: positions
            .get(motion.nominal)
            .map_or(f64::INFINITY, |p| (p - goal).norm()),
        arrived: motion.arrived,
        arrival_time: motion
            .arrived
            .then(|| motion.trajectory.t.last().copied())
            .flatten(),
        overshoot: overshoot(positions, goal),
        collisions: per.iter().filter(|&&c| c <= 0.0).count(),
        below_clearance: per.iter().filter(|&&c| c < clearance).count(),
        length: positions.windows(2).map(|w| (w[1] - w[0]).norm()).sum(),
    }
}

/// How near the goal (m) a path must come before [`PathMetrics::overshoot`] counts.
pub const NEAR_GOAL: f64 = 0.02;

/// The overshoot of `positions` past `goal` (see [`PathMetrics::overshoot`]).
fn overshoot(positions: &[Vector3<f64>], goal: &Vector3<f64>) -> f64 {
    // The final approach: from the last sample outside NEAR_GOAL (a path may pass near the
    // goal earlier, e.g. round a loop).
    let Some(near) = positions
        .iter()
        .rposition(|p| (p - goal).norm() >= NEAR_GOAL)
    else {
        return 0.0;
    };
    let Some(approach) = (goal - positions[near]).try_normalize(1e-12) else {
        return 0.0;
    };
    positions[near..]
        .iter()
        .map(|p| (p - goal).dot(&approach))
        .fold(0.0, f64::max)
}
