//! Beyond the paper: a demonstration that ends moving is re-timed to come to rest at its
//! end, so that the primitive learned from it stops at its goal instead of running through it.
//!
//! A recording cut at its target, as the LASA handwriting shapes are (each ends where the pen
//! crossed the target, `Sharpc` at 0.43 m/s, `GShape` speeding up again from 0.013 to
//! 0.054 m/s over its last 20 samples, `Worm` braking at about 1.5 m/s^2 over its last ten),
//! teaches a forcing term that, with its few wide basis functions near the end of the phase
//! (eq 4), cannot stop where the recording stops: the primitive reaches the goal moving and
//! its attractor brings it back. Learned as recorded, 29 of the 30 LASA primitives ran on
//! past their goal after `T` by more than 5 mm, `Leaf_1` by 33 cm (`swerve reproduce
//! demonstrations`, `reports/demonstrations/settling.md`).
//!
//! [`Demonstration::ending_at_rest`] keeps every position and every time stamp before the
//! *braking stretch* and re-times the stretch:
//!
//! - **The stretch** starts at the last sample `j` whose distance to the end along the path,
//!   `l`, is at least `R v_j`, `v_j` the speed of the segment leaving it and
//!   `R = BRAKE T / 2` (the distance a constant deceleration from `v_j` covers in
//!   [`BRAKE`] of the duration `T`); at most half the path.
//! - **The speed** over the stretch is `v_j w(r)`, `r` the share of `l` still ahead and
//!   `w(r) = (r (2 - r))^(3/4)`: `w = 1` with zero slope where the stretch starts (the speed
//!   is continuous there), `w ~ (2 r)^(3/4)` at its end, so the speed reaches zero in finite
//!   time with a deceleration that falls to zero too and the forcing term learned there ends
//!   near zero (its fade past the demonstration, [`super::dmp::FORCING_FADE`], then jolts
//!   nothing). The stretch takes `S(1) l / v_j` with `S(r) = int_0^r dr / w` and
//!   `S(1) = 2.622`: about `1.3 BRAKE T`.
//! - **Left unchanged** is a demonstration that ends at rest: its last speed at most
//!   [`AT_REST_SPEED`] of its mean speed and its last acceleration at most
//!   [`AT_REST_ACCELERATION`] `mean speed / T`. The minimum-jerk default ends exactly at
//!   rest (so the reference motion of the training sweep and Table II do not move); one
//!   sampled 500 times with finite-difference derivatives (as a CSV of positions gives it)
//!   ends at `8e-5` and `0.09`, 100 times at `2e-3` and `0.45`. Every LASA recording is
//!   braked: their last accelerations are 2.5 (`Multi_Models_1`) to 330 (`Sharpc`) `mean
//!   speed / T`, and even one that slows down gently has a forcing term learned from its
//!   last deceleration that, held past `T` by the fade, pushes a primitive that has arrived
//!   off its goal again (`Saeghe` by 12 mm, `Multi_Models_1` by 6 mm, learned as recorded).
//! - **Velocities and accelerations** before the stretch are kept (from the file, if it gave
//!   them); from the stretch on they are the finite differences of
//!   [`Demonstration::new`] on the new time stamps, the last velocity zero.

use nalgebra::SVector;

use super::demonstration::{Demonstration, finite_difference};
use crate::error::Result;

/// The share of a demonstration's duration its end is braked over (see the module docs).
pub const BRAKE: f64 = 0.1;

/// A last speed at most this share of the mean speed counts as at rest (with
/// [`AT_REST_ACCELERATION`]).
pub const AT_REST_SPEED: f64 = 0.01;

/// A last acceleration at most this many times `mean speed / T` counts as at rest (with
/// [`AT_REST_SPEED`]).
pub const AT_REST_ACCELERATION: f64 = 1.0;

impl<const D: usize> Demonstration<D> {
    /// The demonstration re-timed to come to rest at its end (module docs), or a copy if it
    /// ends at rest.
    ///
    /// Errors only as [`Demonstration::new`] does on the re-timed samples (never for a valid
    /// demonstration).
    pub fn ending_at_rest(&self) -> Result<Self> {
        let (t, p) = (self.t(), self.positions());
        let n = p.len();
        let steps: Vec<f64> = p.windows(2).map(|w| (w[1] - w[0]).norm()).collect();
        let length: f64 = steps.iter().sum();
        let duration = t[n - 1] - t[0];
        let mean_speed = length / duration;
        let at_rest = self.velocities()[n - 1].norm() <= AT_REST_SPEED * mean_speed
            && self.accelerations()[n - 1].norm() <= AT_REST_ACCELERATION * mean_speed / duration;
        if at_rest || length <= 0.0 {
            return Ok(self.clone());
        }
        let speed = |i: usize| steps[i] / (t[i + 1] - t[i]);
        let reach = 0.5 * BRAKE * duration;
        // Walking back from the end: the stretch's first sample (one that moves) and its
        // distance to the end.
        let (mut start, mut stretch) = (n - 1, 0.0);
        while start > 0 {
            start -= 1;
            stretch += steps[start];
            let moving = steps[start] > 0.0;
            if (moving && stretch >= reach * speed(start)) || stretch >= 0.5 * length {
                break;
            }
        }
        let entry = speed(start);
        if entry <= 0.0 {
            return Ok(self.clone());
        }
        let mut times = t[..=start].to_vec();
        let mut ahead = stretch;
        for (i, step) in steps.iter().enumerate().skip(start) {
            let after = (ahead - step).max(0.0);
            let dt = match *step > 0.0 {
                true => stretch / entry * (slowness(ahead / stretch) - slowness(after / stretch)),
                // A repeated sample (the pen at a standstill) keeps its pause.
                false => t[i + 1] - t[i],
            };
            times.push(times[times.len() - 1] + dt);
            ahead = after;
        }
        // Derivatives of the new samples from the stretch on (the finite differences there
        // reach one sample back).
        let mut velocities = self.velocities().to_vec();
        let fresh = finite_difference(&times, p);
        velocities[start..].copy_from_slice(&fresh[start..]);
        velocities[n - 1] = SVector::zeros();
        let mut accelerations = self.accelerations().to_vec();
        let from = start.saturating_sub(1);
        accelerations[from..].copy_from_slice(&finite_difference(&times, &velocities)[from..]);
        Demonstration::new(times, p.to_vec(), Some(velocities), Some(accelerations))
    }
}

/// `S(r) = int_0^r dr / w(r)` for the profile `w(r) = (r (2 - r))^(3/4)` (module docs): with
/// `r = u^4` the integrand `4 / (2 - u^4)^(3/4)` is smooth on `[0, 1]`, and Simpson's rule
/// on [`SIMPSON`] intervals is exact to about 1e-7 (its slope to 5e-5).
fn slowness(r: f64) -> f64 {
    let u = r.clamp(0.0, 1.0).powf(0.25);
    let f = |u: f64| 4.0 / (2.0 - u.powi(4)).powf(0.75);
    let h = u / SIMPSON as f64;
    let inner: f64 = (1..SIMPSON)
        .map(|k| f(k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 })
        .sum();
    (f(0.0) + inner + f(u)) * h / 3.0
}

/// Intervals of [`slowness`]'s Simpson rule (even).
const SIMPSON: usize = 32;

#[cfg(test)]
mod tests {
    use nalgebra::Vector3;

    use super::*;

    /// A line at constant speed, cut at its end.
    fn cut_line(n: usize, dt: f64, speed: f64) -> (Vec<f64>, Vec<Vector3<f64>>) {
        let t: Vec<f64> = (0..n).map(|i| i as f64 * dt).collect();
        let p = t
            .iter()
            .map(|&t| Vector3::new(speed * t, 0.0, 0.0))
            .collect();
        (t, p)
    }

    /// A line at constant speed cut at its end: the re-timed one keeps the positions and the
    /// time stamps before the stretch, brakes over the distance its speed covers in
    /// `BRAKE T / 2`, and slows all the way to rest.
    #[test]
    fn a_motion_cut_at_speed_is_braked_to_rest() {
        let n = 501;
        // 1 m in 5 s: 0.2 m/s to the last sample, 2 mm a step.
        let (t, p) = cut_line(n, 0.01, 0.2);
        let demo = Demonstration::new(t.clone(), p.clone(), None, None).unwrap();
        let braked = demo.ending_at_rest().unwrap();
        assert_eq!(braked.positions(), &p[..]);
        // The stretch: 0.2 m/s x 0.25 s = 5 cm, the last 25 samples.
        assert_eq!(&braked.t()[..=475], &t[..=475]);
        assert!(braked.t()[476] > t[476]);
        assert_eq!(braked.velocities()[n - 1], Vector3::zeros());
        assert_eq!(braked.velocities()[400], demo.velocities()[400]);
        // The stretch takes S(1) x 5 cm / 0.2 m/s = 0.656 s (a constant deceleration: 0.5 s).
        let braking = braked.t()[n - 1] - braked.t()[475];
        assert!((braking - slowness(1.0) * 0.25).abs() < 1e-9, "{braking} s");
        assert!((braking - 0.6555).abs() < 1e-3, "{braking} s");
        let speed = |i: usize| (p[i + 1].x - p[i].x) / (braked.t()[i + 1] - braked.t()[i]);
        assert!(
            speed(475) > 0.199 && speed(n - 2) < 0.02,
            "{}",
            speed(n - 2)
        );
        for i in 475..n - 2 {
            assert!(speed(i + 1) < speed(i), "speeds up at {i}");
        }
    }

    /// A recording that stops with a jolt in its last samples (as `Worm` does) is braked from
    /// where the jolt would need a stretch it does not have; the new end takes about
    /// `1.31 BRAKE T` however slow the last samples were.
    #[test]
    fn a_jolt_at_the_end_is_smoothed_and_the_tail_stays_short() {
        let (t, mut p) = cut_line(401, 0.01, 0.2);
        // The last 10 samples crawl at 2 mm/s.
        for i in 391..401 {
            p[i].x = p[390].x + (i - 390) as f64 * 2e-5;
        }
        let demo = Demonstration::new(t.clone(), p, None, None).unwrap();
        let braked = demo.ending_at_rest().unwrap();
        let added = braked.duration() - demo.duration();
        assert!(added > 0.0 && added < 1.31 * BRAKE * 4.0, "{added} s");
        assert_eq!(braked.velocities()[400], Vector3::zeros());
    }

    /// A repeated sample inside the stretch (a pause) keeps its pause: the time stamps still
    /// increase, and the braking is that of the line without it.
    #[test]
    fn a_pause_in_the_stretch_is_kept() {
        let (mut t, mut p) = cut_line(401, 0.01, 0.2);
        p.insert(395, p[394]);
        t.push(4.01);
        let demo = Demonstration::new(t, p, None, None).unwrap();
        let braked = demo.ending_at_rest().unwrap();
        let stamps = braked.t();
        assert!((stamps[395] - stamps[394] - 0.01).abs() < 1e-12);
        assert!(stamps.windows(2).all(|w| w[1] > w[0]));
        assert_eq!(braked.velocities()[401], Vector3::zeros());
    }

    /// `slowness` is the integral of `1 / w`: its difference quotient matches `1 / w`.
    #[test]
    fn slowness_integrates_the_profile() {
        assert_eq!(slowness(0.0), 0.0);
        assert!((slowness(1.0) - 2.622).abs() < 1e-3, "{}", slowness(1.0));
        for r in [0.01, 0.1, 0.5, 0.9, 0.99] {
            let h = 1e-6;
            let quotient = (slowness(r + h) - slowness(r - h)) / (2.0 * h);
            let w = (r * (2.0 - r)).powf(0.75);
            assert!(
                (quotient * w - 1.0).abs() < 1e-4,
                "at {r}: {quotient} vs {}",
                1.0 / w
            );
        }
    }

    /// A demonstration that ends at rest (the minimum-jerk default, exact or by finite
    /// differences) is left as it is.
    #[test]
    fn a_motion_that_ends_at_rest_is_unchanged() {
        for samples in [100, 500] {
            let demo =
                Demonstration::minimum_jerk(&Vector3::zeros(), &Vector3::x(), 2.495, samples)
                    .unwrap();
            assert_eq!(demo.ending_at_rest().unwrap(), demo);
            let positions_only =
                Demonstration::new(demo.t().to_vec(), demo.positions().to_vec(), None, None)
                    .unwrap();
            assert_eq!(positions_only.ending_at_rest().unwrap(), positions_only);
        }
    }
}
