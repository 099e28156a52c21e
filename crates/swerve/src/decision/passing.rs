//! Where the pre-planned path passes each obstacle (Sec. IV-A): the place and the heading the
//! decisions are taken at.
//!
//! The paper defines the P-plane by `x_obstacle - x` and the system's heading `x_dot`, and
//! tests only straight start-to-goal lines, where the heading is the baseline's everywhere.
//! For any demonstrated motion the heading that matters is the one the system has where it
//! meets the obstacle: the pre-planned rollout (the DMP as demonstrated, generalised to this
//! start and goal) is followed to the sample closest to the obstacle's centre, and there
//!
//! - `point` is the foot of the centre on the path's tangent line (clamped to the
//!   neighbouring segments), the point the equivalent centred section stands on;
//! - `heading` is the path's unit tangent, which spans the P-plane with `o - x` and is the
//!   normal of the plane the cost ring lies in (the paper's local YZ plane on a straight line);
//! - `across` is an orthonormal basis of that plane, `across[1]` the local up made
//!   orthogonal to the heading (the ring's `omega = pi / 2`, "over"), `across[0] = across[1] x
//!   heading` (`omega = 0`); for a heading along local z, local y is the reference instead;
//! - `guide_from` is where heading guidance towards this obstacle's detour starts when it is
//!   the first one: the farthest sample back along the path whose heading is within
//!   [`GUIDANCE_TURN`] of `heading` (the start on a straight line), so that replacing the
//!   path from there by a straight heading for the detour point does not cut a bend.
//!
//! On a straight line along local x every quantity is exactly the baseline's (`point =
//! (c_x, 0, 0)`, `heading = x`, `across = (y, z)`), so the decisions are the paper's.

use nalgebra::Vector3;

/// The largest turn (rad) of the pre-planned heading between where heading guidance starts
/// and where the path passes the obstacle: 15 degrees.
pub const GUIDANCE_TURN: f64 = 15.0 * std::f64::consts::PI / 180.0;

/// Displacements shorter than this (m) give no heading: the next sample's is used, or the
/// local x axis.
const MIN_STEP: f64 = 1e-12;

/// Where and how the pre-planned path passes one obstacle (local frame of the DMP).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Passing {
    /// The foot of the obstacle's centre on the path's tangent line.
    pub point: Vector3<f64>,
    /// The path's unit tangent there.
    pub heading: Vector3<f64>,
    /// An orthonormal basis of the plane across the heading: `[omega = 0, omega = pi / 2]`.
    pub across: [Vector3<f64>; 2],
    /// The index of the path sample closest to the centre.
    pub sample: usize,
    /// The signed offset of `point` from that sample along the heading (orders obstacles
    /// that share a sample).
    pub offset: f64,
    /// Where heading guidance towards this obstacle starts, if it is the first one.
    pub guide_from: Vector3<f64>,
    /// The path's unit tangent at `guide_from`.
    pub guide_heading: Vector3<f64>,
    /// Whether `guide_from` is the path's first sample (guidance active at once).
    pub guide_from_start: bool,
}

impl Passing {
    /// Where the path `points` (at least one sample, local frame) passes the point `centre`.
    pub fn along(points: &[Vector3<f64>], centre: &Vector3<f64>) -> Self {
        let sample = points
            .iter()
            .enumerate()
            .map(|(i, p)| (i, (p - centre).norm_squared()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map_or(0, |(i, _)| i);
        let heading = heading_at(points, sample);
        let at = points.get(sample).copied().unwrap_or_else(Vector3::zeros);
        let back = if sample > 0 {
            (at - points[sample - 1]).norm()
        } else {
            0.0
        };
        let ahead = points.get(sample + 1).map_or(0.0, |p| (p - at).norm());
        let offset = (centre - at).dot(&heading).clamp(-back, ahead);
        let mut first = sample;
        while first > 0 && heading_at(points, first - 1).angle(&heading) <= GUIDANCE_TURN {
            first -= 1;
        }
        Self {
            point: at + heading * offset,
            heading,
            across: across(&heading),
            sample,
            offset,
            guide_from: points.get(first).copied().unwrap_or(at),
            guide_heading: heading_at(points, first),
            guide_from_start: first == 0,
        }
    }

    /// The baseline's passing of `centre` (the paper's reading: the straight line along
    /// local x, whatever the path).
    pub fn baseline(centre: &Vector3<f64>) -> Self {
        Self {
            point: Vector3::new(centre.x, 0.0, 0.0),
            heading: Vector3::x(),
            across: [Vector3::y(), Vector3::z()],
            sample: 0,
            offset: centre.x,
            guide_from: Vector3::zeros(),
            guide_heading: Vector3::x(),
            guide_from_start: true,
        }
    }

    /// The unit direction `u(omega) = cos(omega) across[0] + sin(omega) across[1]` of the
    /// ring round this passing.
    pub fn direction(&self, omega: f64) -> Vector3<f64> {
        self.across[0] * omega.cos() + self.across[1] * omega.sin()
    }

    /// The order of passings along the path (then by `index`, for ties).
    pub fn order(&self, other: &Self) -> std::cmp::Ordering {
        self.sample
            .cmp(&other.sample)
            .then(self.offset.total_cmp(&other.offset))
    }
}

/// The unit tangent of the path at sample `i`: the central difference of the positions
/// (one-sided at the ends), the first non-zero one looking ahead, else local x.
fn heading_at(points: &[Vector3<f64>], i: usize) -> Vector3<f64> {
    let n = points.len();
    for j in i..n {
        let (a, b) = (j.saturating_sub(1), (j + 1).min(n - 1));
        let d = points[b] - points[a];
        let norm = d.norm();
        if norm > MIN_STEP {
            return d / norm;
        }
    }
    Vector3::x()
}

/// The basis of the plane across `heading` (see the module docs).
fn across(heading: &Vector3<f64>) -> [Vector3<f64>; 2] {
    let up = Vector3::z() - heading * heading.z;
    if up.norm() > 1e-9 {
        let up = up.normalize();
        [up.cross(heading), up]
    } else {
        let side = (Vector3::y() - heading * heading.y).normalize();
        [side, heading.cross(&side)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_straight_line_gives_the_baseline_exactly() {
        let points: Vec<Vector3<f64>> = (0..=100)
            .map(|i| Vector3::new((i as f64 / 100.0).powi(2), 0.0, 0.0))
            .collect();
        let centre = Vector3::new(0.37, 0.1, -0.2);
        let p = Passing::along(&points, &centre);
        let b = Passing::baseline(&centre);
        assert_eq!(p.point, b.point);
        assert_eq!(p.heading, b.heading);
        assert_eq!(p.across, b.across);
        assert_eq!(p.guide_from, Vector3::zeros());
        assert!(p.guide_from_start);
        for omega in [0.0, 1.0, 2.5, 4.0] {
            assert_eq!(p.direction(omega), b.direction(omega));
        }
    }

    #[test]
    fn a_circle_gives_its_tangent_and_the_foot_of_the_centre() {
        // A quarter circle of radius 0.5 in the xy plane, from (0, 0) to (0.5, 0.5).
        let points: Vec<Vector3<f64>> = (0..=900)
            .map(|i| {
                let a = std::f64::consts::FRAC_PI_2 * i as f64 / 900.0;
                Vector3::new(0.5 * a.sin(), 0.5 - 0.5 * a.cos(), 0.0)
            })
            .collect();
        let a: f64 = 0.6;
        let on = Vector3::new(0.5 * a.sin(), 0.5 - 0.5 * a.cos(), 0.05);
        let p = Passing::along(&points, &on);
        let tangent = Vector3::new(a.cos(), a.sin(), 0.0);
        // Within the samples' spacing (1.7e-3 rad) of the true tangent, and the foot of the
        // centre on the tangent line within the circle's sagitta over half a spacing.
        assert!((p.heading - tangent).norm() < 1e-3, "{:?}", p.heading);
        assert!((p.point - Vector3::new(on.x, on.y, 0.0)).norm() < 1e-6);
        // Across: up (z) and the horizontal normal, orthonormal with the heading.
        assert!((p.across[1] - Vector3::z()).norm() < 1e-12);
        assert!(p.across[0].dot(&p.heading).abs() < 1e-12);
        assert!((p.across[0].cross(&p.across[1]) - p.heading).norm() < 1e-12);
        // Guidance starts where the heading was 15 degrees away: at angle a - 15 deg.
        let from = (p.guide_from.x / 0.5).asin();
        assert!((from - (a - GUIDANCE_TURN)).abs() < 4e-3, "{from}");
        assert!(!p.guide_from_start);
    }

    #[test]
    fn a_vertical_heading_takes_local_y_as_reference() {
        let points: Vec<Vector3<f64>> = (0..10).map(|i| Vector3::new(0.0, 0.0, i as f64)).collect();
        let p = Passing::along(&points, &Vector3::new(1.0, 0.0, 4.2));
        assert_eq!(p.heading, Vector3::z());
        assert!((p.across[0] - Vector3::y()).norm() < 1e-12);
        assert!(p.across[1].dot(&p.heading).abs() < 1e-12);
        assert!((p.point - Vector3::new(0.0, 0.0, 4.2)).norm() < 1e-12);
    }
}
