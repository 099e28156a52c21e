//! Path metrics (Sec. V): the exact clearance of a path to each obstacle, its convergence
//! to the goal, its collisions and its length.

use nalgebra::Vector3;

use crate::action::trajectory::Trajectory;
use crate::geometry::ellipsoid::Ellipsoid;

/// Metrics of one path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathMetrics {
    /// Minimum signed distance to any obstacle (m; +inf without obstacles).
    pub clearance: f64,
    /// Distance from the final position to the goal (m).
    pub convergence: f64,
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

/// Metrics of `traj` against `obstacles` (world frame).
pub fn path_metrics(
    traj: &Trajectory,
    obstacles: &[Ellipsoid],
    goal: &Vector3<f64>,
    clearance: f64,
) -> (PathMetrics, Vec<f64>) {
    let per: Vec<f64> = obstacles
        .iter()
        .map(|e| min_signed_distance(&traj.positions, e))
        .collect();
    let length = traj
        .positions
        .windows(2)
        .map(|w| (w[1] - w[0]).norm())
        .sum();
    let metrics = PathMetrics {
        clearance: per.iter().copied().fold(f64::INFINITY, f64::min),
        convergence: traj
            .final_position()
            .map_or(f64::INFINITY, |p| (p - goal).norm()),
        collisions: per.iter().filter(|&&c| c <= 0.0).count(),
        below_clearance: per.iter().filter(|&&c| c < clearance).count(),
        length,
    };
    (metrics, per)
}
