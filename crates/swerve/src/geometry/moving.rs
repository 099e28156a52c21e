//! Obstacles that appear, move and vanish (Sec. I's motivating example: "the sudden
//! appearance of an obstacle in the middle of a pre-planned trajectory"), and the ellipsoid
//! that bounds one swept along a segment.
//!
//! Beyond the paper, which perceives a static scene once. A [`MovingEllipsoid`] is a unified
//! ellipsoid (Sec. IV-B) with a life span and a rigid translation over time: fixed, at a
//! constant velocity, or linear between waypoints. [`swept`] bounds the volume an ellipsoid
//! covers while its centre runs along a segment by one ellipsoid (the outer approximation of
//! the Minkowski sum of two ellipsoids with the smallest trace, the segment taken as a
//! degenerate ellipsoid), so that the decision level, which describes every obstacle by one
//! ellipsoid, can keep clear of where a moving obstacle will be over a window of time.

use nalgebra::{Matrix3, SymmetricEigen, Vector3};

use super::ellipsoid::Ellipsoid;
use crate::error::{Error, Result, ensure_finite};

/// How an obstacle's centre moves (its shape and orientation stay as they are).
#[derive(Debug, Clone, PartialEq)]
pub enum ObstacleMotion {
    /// It stays where it is.
    Fixed,
    /// Its centre moves at a constant velocity (m/s) from where it is at `t = 0`.
    Velocity(Vector3<f64>),
    /// Its centre runs linearly between `(t, position)` waypoints (times increasing), and
    /// stays at the first before it and at the last after it.
    Waypoints(Vec<(f64, Vector3<f64>)>),
}

/// An obstacle with a life span and a motion (world frame).
#[derive(Debug, Clone, PartialEq)]
pub struct MovingEllipsoid {
    /// The unified ellipsoid at `t = 0` (with waypoints: its shape; the centre is the
    /// waypoints').
    pub ellipsoid: Ellipsoid,
    /// When it appears (s).
    pub appears_at: f64,
    /// When it vanishes (s; `f64::INFINITY`: never).
    pub vanishes_at: f64,
    /// How its centre moves.
    pub motion: ObstacleMotion,
}

impl MovingEllipsoid {
    /// An obstacle that is always there and never moves.
    pub fn fixed(ellipsoid: Ellipsoid) -> Self {
        Self {
            ellipsoid,
            appears_at: 0.0,
            vanishes_at: f64::INFINITY,
            motion: ObstacleMotion::Fixed,
        }
    }

    /// Checks the times and the motion; `what` names the obstacle in the errors (e.g.
    /// `obstacles[2]`), each error names the key.
    pub fn validate(&self, what: &str) -> Result<()> {
        if !(self.appears_at.is_finite() && self.appears_at >= 0.0) {
            return Err(Error::invalid(
                format!("{what}.appears_at"),
                format!("must be a finite time >= 0 s, got {}", self.appears_at),
            ));
        }
        if self.vanishes_at.is_nan() || self.vanishes_at <= self.appears_at {
            return Err(Error::invalid(
                format!("{what}.vanishes_at"),
                format!(
                    "must be later than appears_at ({} s), got {}",
                    self.appears_at, self.vanishes_at
                ),
            ));
        }
        match &self.motion {
            ObstacleMotion::Fixed => Ok(()),
            ObstacleMotion::Velocity(v) => ensure_finite(&format!("{what}.velocity"), v.as_slice()),
            ObstacleMotion::Waypoints(points) => {
                let key = format!("{what}.waypoints");
                if points.is_empty() {
                    return Err(Error::invalid(key, "needs at least one [t, x, y, z]"));
                }
                for (k, (t, p)) in points.iter().enumerate() {
                    if !(t.is_finite() && *t >= 0.0) {
                        return Err(Error::invalid(
                            format!("{key}[{k}]"),
                            format!("time must be finite and >= 0 s, got {t}"),
                        ));
                    }
                    ensure_finite(&format!("{key}[{k}]"), p.as_slice())?;
                    if k > 0 && *t <= points[k - 1].0 {
                        return Err(Error::invalid(
                            format!("{key}[{k}]"),
                            format!("times must increase, got {t} s after {} s", points[k - 1].0),
                        ));
                    }
                }
                Ok(())
            }
        }
    }

    /// Whether it is there at time `t`: `appears_at <= t < vanishes_at`.
    pub fn present(&self, t: f64) -> bool {
        self.appears_at <= t && t < self.vanishes_at
    }

    /// Its centre at time `t` (wherever it is in its life span or not).
    pub fn center_at(&self, t: f64) -> Vector3<f64> {
        match &self.motion {
            ObstacleMotion::Fixed => self.ellipsoid.center,
            ObstacleMotion::Velocity(v) => self.ellipsoid.center + v * t,
            ObstacleMotion::Waypoints(points) => along_waypoints(points, t),
        }
    }

    /// The obstacle at time `t`, if it is there then.
    pub fn at(&self, t: f64) -> Option<Ellipsoid> {
        self.present(t).then(|| Ellipsoid {
            center: self.center_at(t),
            ..self.ellipsoid
        })
    }

    /// Whether it ever moves.
    pub fn moves(&self) -> bool {
        match &self.motion {
            ObstacleMotion::Fixed => false,
            ObstacleMotion::Velocity(v) => v.norm() > 0.0,
            ObstacleMotion::Waypoints(points) => points.windows(2).any(|w| w[0].1 != w[1].1),
        }
    }

    /// Whether it is always there and never moves (what a one-shot plan handles).
    pub fn is_static(&self) -> bool {
        self.appears_at == 0.0 && self.vanishes_at == f64::INFINITY && !self.moves()
    }
}

/// Linear interpolation between waypoints (held at the ends); `points` is non-empty with
/// increasing times.
fn along_waypoints(points: &[(f64, Vector3<f64>)], t: f64) -> Vector3<f64> {
    let next = points.partition_point(|(ti, _)| *ti <= t);
    match (next.checked_sub(1), points.get(next)) {
        (None, _) => points[0].1,
        (Some(k), None) => points[k].1,
        (Some(k), Some((t1, p1))) => {
            let (t0, p0) = points[k];
            p0 + (p1 - p0) * ((t - t0) / (t1 - t0))
        }
    }
}

/// An ellipsoid containing every translate of `e` whose centre lies on the segment from
/// `e.center` to `e.center + displacement`: centred at the segment's middle, with shape
/// `S = (1 + 1/p) S_e + (1 + p) d d^T` (`S = R diag(lambda^2) R^T`, `d` half the displacement,
/// `p = sqrt(tr S_e / |d|^2)`), the trace-minimal member of the family of outer
/// approximations of the Minkowski sum of two ellipsoids. For a zero displacement it is `e`.
pub fn swept(e: &Ellipsoid, displacement: &Vector3<f64>) -> Ellipsoid {
    let half = displacement / 2.0;
    let d2 = half.norm_squared();
    if !(d2 > 1e-18 && d2.is_finite()) {
        return *e;
    }
    let own =
        e.rotation * Matrix3::from_diagonal(&e.semi_axes.map(|a| a * a)) * e.rotation.transpose();
    let p = (own.trace() / d2).sqrt();
    let shape = own * (1.0 + 1.0 / p) + half * half.transpose() * (1.0 + p);
    let eigen = SymmetricEigen::new(shape);
    let mut rotation = eigen.eigenvectors;
    if rotation.determinant() < 0.0 {
        rotation.column_mut(2).neg_mut();
    }
    Ellipsoid {
        center: e.center + half,
        semi_axes: eigen.eigenvalues.map(|l| l.max(0.0).sqrt()),
        rotation,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn ball() -> Ellipsoid {
        Ellipsoid::new(
            Vector3::new(0.3, -0.1, 0.2),
            Vector3::new(0.08, 0.05, 0.03),
            nalgebra::Rotation3::from_euler_angles(0.3, -0.7, 1.1).into_inner(),
        )
        .unwrap()
    }

    #[test]
    fn positions_follow_the_motion_and_the_life_span() {
        let mut m = MovingEllipsoid::fixed(ball());
        m.motion = ObstacleMotion::Velocity(Vector3::new(0.2, 0.0, -0.1));
        m.appears_at = 0.5;
        m.vanishes_at = 2.0;
        assert!(m.at(0.49).is_none() && m.at(2.0).is_none());
        let c = m.at(1.0).unwrap().center;
        assert!((c - Vector3::new(0.5, -0.1, 0.1)).norm() < 1e-12, "{c:?}");
        m.motion = ObstacleMotion::Waypoints(vec![
            (1.0, Vector3::new(0.0, 0.0, 0.0)),
            (2.0, Vector3::new(1.0, 0.0, 0.0)),
            (4.0, Vector3::new(1.0, 2.0, 0.0)),
        ]);
        assert_eq!(m.center_at(0.0), Vector3::zeros());
        assert!((m.center_at(1.25) - Vector3::new(0.25, 0.0, 0.0)).norm() < 1e-12);
        assert!((m.center_at(3.0) - Vector3::new(1.0, 1.0, 0.0)).norm() < 1e-12);
        assert_eq!(m.center_at(9.0), Vector3::new(1.0, 2.0, 0.0));
        assert!(m.moves() && !m.is_static());
        assert!(MovingEllipsoid::fixed(ball()).is_static());
    }

    #[test]
    fn bad_times_name_the_key() {
        let mut m = MovingEllipsoid::fixed(ball());
        m.appears_at = -1.0;
        let e = m.validate("obstacles[1]").unwrap_err().to_string();
        assert!(e.contains("obstacles[1].appears_at"), "{e}");
        m.appears_at = 1.0;
        m.vanishes_at = 0.5;
        let e = m.validate("obstacles[1]").unwrap_err().to_string();
        assert!(e.contains("obstacles[1].vanishes_at"), "{e}");
        m.vanishes_at = f64::INFINITY;
        m.motion = ObstacleMotion::Velocity(Vector3::new(f64::NAN, 0.0, 0.0));
        let e = m.validate("obstacles[1]").unwrap_err().to_string();
        assert!(e.contains("obstacles[1].velocity"), "{e}");
        m.motion = ObstacleMotion::Waypoints(vec![(1.0, Vector3::zeros()), (1.0, Vector3::x())]);
        let e = m.validate("obstacles[1]").unwrap_err().to_string();
        assert!(
            e.contains("obstacles[1].waypoints[1]") && e.contains("increase"),
            "{e}"
        );
        m.motion = ObstacleMotion::Waypoints(vec![]);
        assert!(m.validate("o").is_err());
    }

    #[test]
    fn a_sphere_swept_along_an_axis() {
        // Radius r swept by 2L along x: the trace-minimal bound has semi-axes
        // sqrt((1 + 1/p) r^2 + (1 + p) L^2) along x and sqrt(1 + 1/p) r across, p = sqrt(3) r / L.
        let (r, l) = (0.05, 0.1);
        let s = Ellipsoid::sphere(Vector3::zeros(), r).unwrap();
        let e = swept(&s, &Vector3::new(2.0 * l, 0.0, 0.0));
        let p = 3f64.sqrt() * r / l;
        let mut axes: Vec<f64> = e.semi_axes.iter().copied().collect();
        axes.sort_by(f64::total_cmp);
        let across = ((1.0 + 1.0 / p) * r * r).sqrt();
        let along = ((1.0 + 1.0 / p) * r * r + (1.0 + p) * l * l).sqrt();
        assert!((axes[0] - across).abs() < 1e-12 && (axes[1] - across).abs() < 1e-12);
        assert!((axes[2] - along).abs() < 1e-12, "{axes:?} vs {along}");
        assert!((e.center - Vector3::new(l, 0.0, 0.0)).norm() < 1e-12);
        assert_eq!(swept(&s, &Vector3::zeros()), s);
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 64, rng_seed: proptest::test_runner::RngSeed::Fixed(7), ..ProptestConfig::default() })]
        #[test]
        fn the_swept_bound_contains_every_translate(
            dx in -0.4f64..0.4, dy in -0.4f64..0.4, dz in -0.4f64..0.4, s in 0.0f64..=1.0,
        ) {
            let e = ball();
            let d = Vector3::new(dx, dy, dz);
            let bound = swept(&e, &d);
            prop_assert!(crate::geometry::ensure_rotation("r", &bound.rotation).is_ok());
            let moved = Ellipsoid { center: e.center + d * s, ..e };
            for p in moved.surface_samples(200) {
                prop_assert!(bound.inside_outside(&p) <= 1.0 + 1e-9, "{p:?} outside");
            }
        }
    }
}
