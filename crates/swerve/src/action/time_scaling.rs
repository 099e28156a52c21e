//! Time scaling for convergence to the goal (Sec. IV-E).
//!
//! A detour around obstacles is longer than the straight pre-planned path, so the movement
//! needs more time: `tau = length(pi_hat) / length(pi)`, with `pi` the straight line
//! start -> goal and `pi_hat` the polyline start -> extreme points -> goal (the decision level
//! computes the extreme point of each dilated obstacle's P-plane ellipse).
//!
//! **How `tau` is applied.** Not as the temporal factor of eqs (1), (2) and (5): that factor
//! is a change of time unit. The coupling terms see the phase-time velocity (see
//! [`crate::action::dmp`]), so in phase time `t / tau` a rollout with the DMP's `tau` is the
//! `tau = 1` rollout: the same path, traversed slower, and exactly as far from the goal at the
//! end of its (scaled) duration. It cannot give a longer detour the time it needs. So the
//! scaling of Sec. IV-E is applied to the *duration* the movement is given: the primitive runs
//! at its own pace (DMP `tau = 1`) for `tau T` instead of `T`
//! ([`crate::action::dmp::Dmp::rollout_time_scaled`]), and the attractor has the extra
//! `(tau - 1) T` to bring the system from the end of the detour to the goal. The learned
//! parameters do not depend on `tau` (the path does not), so
//! the training sweep and the run time agree whatever `tau` the planner computes.

use nalgebra::Vector3;

use crate::action::frame::MIN_BASELINE;
use crate::error::{Error, Result, ensure_finite};

/// The length of the polyline through `points`, in order.
pub fn polyline_length(points: impl IntoIterator<Item = Vector3<f64>>) -> f64 {
    let mut points = points.into_iter();
    let Some(mut previous) = points.next() else {
        return 0.0;
    };
    let mut length = 0.0;
    for p in points {
        length += (p - previous).norm();
        previous = p;
    }
    length
}

/// `tau = length(start -> extreme_points... -> goal) / |goal - start|` (Sec. IV-E), at least 1.
///
/// Errors: non-finite input, `start == goal` (no path to scale).
pub fn time_scaling(
    start: &Vector3<f64>,
    goal: &Vector3<f64>,
    extreme_points: &[Vector3<f64>],
) -> Result<f64> {
    ensure_finite("time-scaling start", start.as_slice())?;
    ensure_finite("time-scaling goal", goal.as_slice())?;
    for (i, p) in extreme_points.iter().enumerate() {
        ensure_finite(&format!("time-scaling extreme point {i}"), p.as_slice())?;
    }
    let straight = (goal - start).norm();
    if straight < MIN_BASELINE {
        return Err(Error::degenerate(
            "time scaling",
            format!("start and goal are {straight:e} m apart: the pre-planned path has no length"),
        ));
    }
    let detour = polyline_length(
        std::iter::once(*start)
            .chain(extreme_points.iter().copied())
            .chain(std::iter::once(*goal)),
    );
    // The triangle inequality gives detour >= straight; max() only absorbs rounding.
    Ok((detour / straight).max(1.0))
}

/// The time scaling of Sec. IV-E on any pre-planned path: the polyline `from -> detours ->
/// goal` relative to the polyline `from -> on_path -> goal` through the points where the
/// path passes each obstacle, at least 1 (each stretch of the path is taken to lengthen as
/// its chord does). On a straight line the second polyline is the baseline, and this is
/// [`time_scaling`].
///
/// Errors: non-finite input, `on_path` and `detours` of different lengths, a path of no
/// length.
pub fn relative_time_scaling(
    from: &Vector3<f64>,
    goal: &Vector3<f64>,
    on_path: &[Vector3<f64>],
    detours: &[Vector3<f64>],
) -> Result<f64> {
    if on_path.len() != detours.len() {
        return Err(Error::invalid(
            "time-scaling points",
            format!(
                "{} points on the path for {} detour points",
                on_path.len(),
                detours.len()
            ),
        ));
    }
    for (i, (p, d)) in on_path.iter().zip(detours).enumerate() {
        ensure_finite(&format!("time-scaling path point {i}"), p.as_slice())?;
        ensure_finite(&format!("time-scaling detour point {i}"), d.as_slice())?;
    }
    ensure_finite("time-scaling start", from.as_slice())?;
    ensure_finite("time-scaling goal", goal.as_slice())?;
    let through = |points: &[Vector3<f64>]| {
        polyline_length(
            std::iter::once(*from)
                .chain(points.iter().copied())
                .chain(std::iter::once(*goal)),
        )
    };
    let path = through(on_path);
    if path < MIN_BASELINE {
        return Err(Error::degenerate(
            "time scaling",
            format!("the pre-planned path is {path:e} m long: nothing to scale"),
        ));
    }
    Ok((through(detours) / path).max(1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_obstacle_means_no_scaling() {
        let tau = time_scaling(&Vector3::zeros(), &Vector3::new(1.0, 1.0, 0.0), &[]).unwrap();
        assert_eq!(tau, 1.0);
    }

    #[test]
    fn one_extreme_point_gives_the_triangle_ratio() {
        let tau = time_scaling(
            &Vector3::zeros(),
            &Vector3::new(1.0, 0.0, 0.0),
            &[Vector3::new(0.5, 0.0, 0.5)],
        )
        .unwrap();
        assert!((tau - 2.0 * 0.5f64.hypot(0.5)).abs() < 1e-15);
    }

    #[test]
    fn several_points_in_order() {
        let pts = [Vector3::new(0.0, 0.0, 1.0), Vector3::new(1.0, 0.0, 1.0)];
        let tau = time_scaling(&Vector3::zeros(), &Vector3::x(), &pts).unwrap();
        assert!((tau - 3.0).abs() < 1e-15);
        assert_eq!(polyline_length([]), 0.0);
    }

    #[test]
    fn degenerate_and_nan_inputs_are_errors() {
        assert!(time_scaling(&Vector3::x(), &Vector3::x(), &[]).is_err());
        let nan = Vector3::new(0.0, f64::NAN, 0.0);
        assert!(time_scaling(&Vector3::zeros(), &Vector3::x(), &[nan]).is_err());
    }
}
