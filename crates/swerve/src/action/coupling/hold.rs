//! Beyond the paper: the motion held to its pre-planned path where no obstacle term acts.
//!
//! Once an obstacle is passed and its terms fade ([`super::Reach`]), the transformation system
//! returns to the primitive's path on its own: the deviation `e` of a DMP from its unperturbed
//! rollout obeys `tau^2 e'' + alpha_z tau e' + alpha_z beta_z e = C`, critically damped at
//! `omega = sqrt(alpha_z beta_z) / tau` (5 rad/s for the defaults `alpha_z = 10`,
//! `beta_z = 2.5` at `tau = 1`). That is slow: a 10 cm detour is back within 5 mm only about
//! a second later. With the obstacles' terms confined but no hold, `swerve reproduce
//! demonstrations` measured the path a median 3.6 cm from the obstacle-free rollout after its
//! obstacles (at more than `2 Delta` from them); with the hold (`m = 5`), the median stray
//! per row is 0.22-2.5 cm.
//!
//! [`PathHold`] stiffens that return across the path, by a factor `m` in frequency:
//!
//! `C_H = K e_perp - D z_perp`, `K = (m^2 - 1) alpha_z beta_z`, `D = (m - 1) alpha_z`,
//!
//! with `e_perp` the part across the path's tangent `t` of `p - y` (`p` the pre-planned point
//! the system is abreast of) and `z_perp` that of the velocity `z`: across the path, the
//! deviation is then critically damped at `m omega`. Along the path it acts only on a motion
//! ahead of its time (the point abreast later than the pre-planned sample of the same step, as
//! after cutting a bend): `HELD_BACK K` times the distance to that sample along the tangent,
//! one-sided, so it stops once the motion is back in step. The forcing term is indexed by the
//! phase: a motion that runs ahead of its phase meets the demonstration's late shape (its
//! hook at the goal, say) where the demonstration did not make it, and overshoots the goal. A
//! motion that fell behind on its detour catches up at the primitive's own rate (no pull
//! forward: no jolt). Nothing acts where the pre-planned motion is at rest (at the goal, the
//! primitive's attractor holds it). The point abreast is found from the pre-planned sample of
//! the same step `n`, or from the last sample the hold acts at if that one is earlier, by two
//! projections on the tangent, each a move of `(y - p) . t` along the path's arc length (a
//! bisection of the samples' arc lengths: no allocation, `O(log N)`). The end of a pre-planned
//! path is the primitive settling at the goal, its samples at rest or creeping in any
//! direction by turns, for a time that depends on the motion's physical speed, not on its
//! shape: a search started there held a motion still short of the goal to the settling tail,
//! and a 0.26 m arc replayed in 0.3 s and in 1.2 s made paths 5.6 mm apart; from the last
//! sample held, 0.3 mm
//! (`planner_demonstrations::a_short_fast_replay_is_not_held_to_the_settling_tail`).
//! The step, not the phase `n / tau` of a time-scaled rollout: by the phase, the hold-back
//! acts along a time-scaled detour too, and `swerve reproduce demonstrations` measured it
//! worse (overshoot beyond the pre-planned path up to 15.2 mm, not 5.8; a scene's clearance
//! 1.3 mm at `Delta` = 0.03, not 29 mm). In a [`super::Composition`]
//! the term is weighed by `prod_i (1 - w_i)` over the obstacles' reaches: full away from every
//! obstacle, none where one's terms act fully, but a confined pair yields only while its
//! obstacle is ahead ([`super::ObstacleCoupling::ahead`]): once passed, the motion is pulled
//! back at once, the barrier keeping the clearance. It fades out where the path is within 5 %
//! of its length of its end point, along the path or straight, whichever is nearer (none
//! within 2.5 %, [`END`]): there the primitive's attractor ends the motion at the goal. By the
//! length along the path alone, a demonstration that reaches its goal, leaves it and comes
//! back (LASA's Angle: within 5 mm of it at 54 % of its samples, then out by 5 cm) held the
//! motion at its first pass at the goal; the motion skipped the demonstration's excursion
//! and settled from another direction, 5.8 mm past the goal. Released there too, the
//! overshoot beyond the pre-planned path's is 4.2 mm at most over the 1,075 scenes of
//! `swerve reproduce demonstrations` (`hold::tests::releases_where_the_path_passes_its_end`).
//!
//! Scale: `K` and `D` are in the units of eq (1) (phase time), so the stiffened return takes
//! the same share of any motion, fast or slow, long or short.

use std::sync::Arc;

use nalgebra::Vector3;

use super::{check_vector, smoothstep};
use crate::error::{Error, Result};

/// A sample of the pre-planned path: where it is, its unit tangent (zero where the motion is
/// at rest), the hold's weight there ([`END`]) and the path's length up to it.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Sample {
    point: Vector3<f64>,
    tangent: Vector3<f64>,
    weight: f64,
    /// The path's length from its start.
    arc: f64,
}

/// The hold fades out near the end of the path, from `2 END` to `END` of its length from its
/// end point (along the path or straight, whichever is nearer): there the primitive's
/// attractor brings the motion to the goal by itself (a stiffness across a tangent that turns
/// as the motion slows would hold it off the goal).
const END: f64 = 0.025;

/// The stiffness along the path that holds back a motion ahead of its time, as a share of
/// the stiffness `K` across it (module docs). `swerve reproduce demonstrations` measured the
/// overshoot beyond the pre-planned path's: 12 of the 1,075 scenes over 5 mm (18.7 mm at
/// most) without it, 2 with it (5.8 mm at most; none, 4.2 mm at most, once the hold also
/// releases where the path passes its end point, [`END`]). Two-sided (pulling forward too),
/// 0.15-0.25 gave the same 2, 0.1 and 0.3 gave 4 (one of 19.7 mm at 0.3), 0.5 and more gave
/// more.
const HELD_BACK: f64 = 0.2;

/// The pre-planned path the motion is held to across its tangent, in the frame the DMP runs
/// in, one sample per integration step (shared, so copies of a composition are cheap).
#[derive(Clone, PartialEq)]
pub struct PathHold {
    path: Arc<[Sample]>,
    /// The last sample the hold acts at (with a weight and a tangent): where the search for
    /// the point abreast starts at the latest.
    last_held: usize,
    stiffness: f64,
    damping: f64,
}

impl std::fmt::Debug for PathHold {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PathHold")
            .field("samples", &self.path.len())
            .field("stiffness", &self.stiffness)
            .field("damping", &self.damping)
            .finish()
    }
}

impl PathHold {
    /// The hold to `positions` (the pre-planned rollout, sample `n` after `n` steps) for a
    /// DMP of damping `alpha_z` and stiffness ratio `beta_z`, its return across the path
    /// `factor >= 1` times as fast. Errors on fewer than 2 positions, non-finite values, or
    /// parameters out of range.
    pub fn new(positions: &[Vector3<f64>], alpha_z: f64, beta_z: f64, factor: f64) -> Result<Self> {
        if positions.len() < 2 {
            return Err(Error::invalid(
                "path hold",
                format!("needs at least 2 positions, got {}", positions.len()),
            ));
        }
        for p in positions {
            check_vector("path hold position", p)?;
        }
        let valid = |v: f64| v.is_finite() && v > 0.0;
        if !(valid(alpha_z) && valid(beta_z) && factor.is_finite() && factor >= 1.0) {
            return Err(Error::invalid(
                "path hold",
                format!(
                    "needs alpha_z, beta_z > 0 and a factor >= 1, got {alpha_z}, {beta_z}, {factor}"
                ),
            ));
        }
        let last = positions.len() - 1;
        let peak = positions
            .windows(2)
            .map(|w| (w[1] - w[0]).norm())
            .fold(0.0, f64::max);
        let arc = crate::geometry::arc_lengths(positions);
        let length = arc[last].max(f64::MIN_POSITIVE);
        // How near the end a sample is: along the path, or straight to the end point where
        // that is nearer (a curved last approach, or a demonstration that reaches its goal,
        // leaves it and comes back: the hold releases there, as at the end).
        let to_end = |n: usize| (length - arc[n]).min((positions[last] - positions[n]).norm());
        let path: Arc<[Sample]> = (0..=last)
            .map(|n| {
                let chord = positions[(n + 1).min(last)] - positions[n.saturating_sub(1)];
                let span = ((n + 1).min(last) - n.saturating_sub(1)) as f64;
                let step = chord.norm() / span;
                // At rest (below a thousandth of the fastest step) there is no tangent.
                let moving = step > 1e-3 * peak;
                Sample {
                    point: positions[n],
                    tangent: if moving {
                        chord / (step * span)
                    } else {
                        Vector3::zeros()
                    },
                    weight: smoothstep((to_end(n) / length - END) / END),
                    arc: arc[n],
                }
            })
            .collect();
        let last_held = path
            .iter()
            .rposition(|s| s.weight > 0.0 && s.tangent != Vector3::zeros())
            .unwrap_or(0);
        Ok(Self {
            path,
            last_held,
            stiffness: (factor * factor - 1.0) * alpha_z * beta_z,
            damping: (factor - 1.0) * alpha_z,
        })
    }

    /// The number of samples of the path.
    pub fn len(&self) -> usize {
        self.path.len()
    }

    /// Whether the path is empty (never: it has at least 2 samples).
    pub fn is_empty(&self) -> bool {
        self.path.is_empty()
    }

    /// The gains `(K, D)` of the module docs.
    pub fn gains(&self) -> (f64, f64) {
        (self.stiffness, self.damping)
    }

    /// The index of the pre-planned sample abreast of `y` at step `n`: found from the sample
    /// of the same step, or from the last one the hold acts at if that one is earlier (a
    /// motion that fell behind its pre-planned one, which has arrived and settles: module
    /// docs).
    #[inline]
    pub fn abreast(&self, n: usize, y: &Vector3<f64>) -> usize {
        let last = self.path.len() - 1;
        let mut m = n.min(self.last_held);
        for _ in 0..2 {
            let s = &self.path[m];
            if s.tangent == Vector3::zeros() {
                break;
            }
            // The sample whose arc length is nearest to this one's plus the projection.
            let arc = s.arc + (y - s.point).dot(&s.tangent);
            let after = self.path.partition_point(|p| p.arc < arc).min(last);
            m = if after > 0 && arc - self.path[after - 1].arc < self.path[after].arc - arc {
                after - 1
            } else {
                after
            };
        }
        m
    }

    /// `C_H` at step `n` for the position `y` and phase-time velocity `z` (module docs).
    #[inline]
    pub fn acceleration_at(&self, n: usize, y: &Vector3<f64>, z: &Vector3<f64>) -> Vector3<f64> {
        let m = self.abreast(n, y);
        let s = &self.path[m];
        if s.weight == 0.0 {
            return Vector3::zeros();
        }
        let t = &s.tangent;
        let e = s.point - y;
        let across = e - t * e.dot(t);
        let drift = z - t * z.dot(t);
        let mut c = across * self.stiffness - drift * self.damping;
        let now = &self.path[n.min(self.path.len() - 1)];
        if m > n && now.tangent != Vector3::zeros() {
            // Ahead of its time: held back along the path towards the sample of this step.
            let behind = (now.point - y).dot(t).min(0.0);
            c += t * (behind * self.stiffness * HELD_BACK);
        }
        c * s.weight
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(n: usize) -> Vec<Vector3<f64>> {
        (0..n)
            .map(|k| Vector3::new(k as f64 * 1e-3, 0.0, 0.0))
            .collect()
    }

    #[test]
    fn pulls_back_across_the_path_and_never_along_it() {
        let hold = PathHold::new(&line(1000), 10.0, 2.5, 3.0).unwrap();
        let (k, d) = hold.gains();
        assert!((k - 8.0 * 25.0).abs() < 1e-12 && (d - 20.0).abs() < 1e-12);
        // 2 cm to the side, behind its time by 100 samples, moving along the path.
        let y = Vector3::new(0.4, 0.02, 0.0);
        assert_eq!(hold.abreast(500, &y), 400);
        let c = hold.acceleration_at(500, &y, &Vector3::new(0.5, 0.0, 0.0));
        assert!(
            (c - Vector3::new(0.0, -0.02 * k, 0.0)).norm() < 1e-12,
            "{c:?}"
        );
        // Ahead of its time by 100 samples: held back along the path too.
        let y = Vector3::new(0.6, 0.02, 0.0);
        assert_eq!(hold.abreast(500, &y), 600);
        let c = hold.acceleration_at(500, &y, &Vector3::new(0.5, 0.0, 0.0));
        let back = Vector3::new(-0.1 * k * HELD_BACK, -0.02 * k, 0.0);
        assert!((c - back).norm() < 1e-9, "{c:?}");
        // A drift across the path is damped.
        let c = hold.acceleration_at(
            400,
            &Vector3::new(0.4, 0.0, 0.0),
            &Vector3::new(0.5, 0.0, 0.1),
        );
        assert!(
            (c - Vector3::new(0.0, 0.0, -0.1 * d)).norm() < 1e-12,
            "{c:?}"
        );
        // Past the end (at rest there: no tangent), nothing.
        let mut rest = line(1000);
        rest.extend(std::iter::repeat_n(Vector3::new(0.999, 0.0, 0.0), 50));
        let hold = PathHold::new(&rest, 10.0, 2.5, 3.0).unwrap();
        let c = hold.acceleration_at(1049, &Vector3::new(0.999, 0.01, 0.0), &Vector3::zeros());
        assert_eq!(c, Vector3::zeros());
    }

    /// A motion that fell behind a pre-planned path which has arrived and settles (creeping
    /// back and forth at the goal) is held to the point abreast, not to the goal.
    #[test]
    fn searches_from_before_the_settling() {
        let z = Vector3::new(0.5, 0.0, 0.0);
        // The path settles after sample 999: 300 samples at the goal, creeping by turns.
        let mut settling = line(1000);
        let end = settling[999];
        settling.extend((0..300).map(|i| end + Vector3::new(0.0, 1e-7 * (i % 3) as f64, 0.0)));
        let hold = PathHold::new(&settling, 10.0, 2.5, 3.0).unwrap();
        let y = Vector3::new(0.6, 0.02, 0.0);
        for n in [1000, 1100, 1200, 1299, 5000] {
            assert_eq!(hold.abreast(n, &y), 600, "from step {n}");
            let c = hold.acceleration_at(n, &y, &z);
            let (k, _) = hold.gains();
            assert!((c.y + 0.02 * k).abs() < 1e-9, "{c:?}");
        }
    }

    /// A path that reaches its end point, leaves it by 5 cm and comes back: the hold releases
    /// at the first pass as at the end, and holds on the way out, away from the end point.
    #[test]
    fn releases_where_the_path_passes_its_end() {
        let mut path = line(1000);
        let end = path[999];
        path.extend((1..=200).map(|i| end + Vector3::new(0.0, 0.05 * (i as f64 / 200.0), 0.0)));
        path.extend(
            (0..200)
                .rev()
                .map(|i| end + Vector3::new(0.0, 0.05 * (i as f64 / 200.0), 0.0)),
        );
        let hold = PathHold::new(&path, 10.0, 2.5, 3.0).unwrap();
        let z = Vector3::new(0.5, 0.0, 0.0);
        // At the first pass (sample 999) the hold is released.
        let y = end + Vector3::new(0.0, 0.0, 0.002);
        assert_eq!(hold.acceleration_at(999, &y, &z), Vector3::zeros());
        // Halfway along the line it holds, and on the excursion 5 cm out too.
        let y = path[500] + Vector3::new(0.0, 0.0, 0.002);
        assert!(hold.acceleration_at(500, &y, &z).z < 0.0);
        let y = path[1199] + Vector3::new(0.0, 0.0, 0.002);
        assert!(hold.acceleration_at(1199, &y, &z).z < 0.0);
    }

    /// On a circle the point abreast is the one at the same angle, found from a sample far
    /// behind or ahead.
    #[test]
    fn finds_the_point_abreast_on_a_curve() {
        let r = 0.3;
        let circle: Vec<Vector3<f64>> = (0..2000)
            .map(|k| {
                let a = k as f64 * 1e-3;
                Vector3::new(r * a.cos(), r * a.sin(), 0.0)
            })
            .collect();
        let hold = PathHold::new(&circle, 10.0, 2.5, 2.0).unwrap();
        let at = 1.2f64;
        let y = Vector3::new(0.32 * at.cos(), 0.32 * at.sin(), 0.0);
        for n in [1000, 1100, 1300, 1400] {
            let m = hold.abreast(n, &y) as i64;
            assert!((m - 1200).abs() <= 2, "from {n}: {m}");
        }
    }

    #[test]
    fn bad_paths_and_gains_are_errors() {
        assert!(PathHold::new(&line(1), 10.0, 2.5, 2.0).is_err());
        assert!(PathHold::new(&line(10), 10.0, 2.5, 0.5).is_err());
        assert!(PathHold::new(&line(10), -1.0, 2.5, 2.0).is_err());
        let mut bad = line(10);
        bad[3].y = f64::NAN;
        let e = PathHold::new(&bad, 10.0, 2.5, 2.0).unwrap_err();
        assert!(e.to_string().contains("path hold"), "{e}");
    }
}
