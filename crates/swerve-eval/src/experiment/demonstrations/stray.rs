//! How far a modulated LASA motion strays from its obstacle-free rollout away from the
//! obstacles (beyond the paper, which measures clearance and convergence only), and where
//! along the path the largest stray lies.
//!
//! The stray of a scene is the largest distance from the obstacle-free (pre-planned) path of
//! the modulated path's samples (thinned 5:1) that are more than `2 Delta` from every
//! obstacle. Where that sample lies tells what the stray is made of: before the path first
//! comes within `2 Delta` of an obstacle (a term or the barrier acting early), between two
//! such stretches (the path did not get back between two obstacles), or after the last one
//! (the tail of the return to the demonstrated path). The table gives, per method, the
//! per-scene quantiles and how many scenes' largest stray lies in each place.

use nalgebra::Vector3;
use swerve::geometry::distance_to_polyline;
use swerve::geometry::ellipsoid::Ellipsoid;

use super::{Measured, Method, Scene};
use crate::experiment::{max, median, quantile};
use crate::report::{Table, metres};

/// Samples of the modulated path per sample measured.
const THINNING: usize = 5;

/// Where along the path a scene's largest stray lies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Place {
    /// Before the path first comes within `2 Delta` of an obstacle.
    Before,
    /// Between two stretches within `2 Delta` of the obstacles.
    Between,
    /// After the last such stretch.
    After,
    /// No sample strays (or none is more than `2 Delta` from every obstacle).
    Nowhere,
}

impl Place {
    /// Every place, in report order.
    pub const ALL: [Place; 4] = [Place::Before, Place::Between, Place::After, Place::Nowhere];
}

/// A scene's largest stray and where it lies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stray {
    /// The distance (m).
    pub distance: f64,
    /// Where along the path.
    pub place: Place,
}

/// The stray of `modulated` from `free` away from `obstacles` (more than `2 delta` from
/// every one).
pub fn measure(
    modulated: &[Vector3<f64>],
    free: &[Vector3<f64>],
    obstacles: &[Ellipsoid],
    delta: f64,
) -> Stray {
    let near = |p: &Vector3<f64>| {
        obstacles
            .iter()
            .any(|e| e.signed_distance(p) <= 2.0 * delta)
    };
    let (mut first, mut last) = (None, None);
    let mut worst: Option<(f64, usize)> = None;
    for (i, p) in modulated.iter().enumerate().step_by(THINNING) {
        if near(p) {
            first.get_or_insert(i);
            last = Some(i);
            continue;
        }
        let d = distance_to_polyline(p, free);
        if d > worst.map_or(0.0, |w| w.0) {
            worst = Some((d, i));
        }
    }
    let Some((distance, at)) = worst else {
        return Stray {
            distance: 0.0,
            place: Place::Nowhere,
        };
    };
    let place = match (first, last) {
        (Some(f), _) if at < f => Place::Before,
        (_, Some(l)) if at > l => Place::After,
        (Some(_), Some(_)) => Place::Between,
        _ => Place::Nowhere,
    };
    Stray { distance, place }
}

/// Per method: the per-scene strays' quantiles, the scenes within 5 mm, and where the
/// largest stray of each scene lies.
pub fn table(scenes: &[Scene], measured: &[[Measured; 3]]) -> Table {
    let mut t = Table::new(
        "Stray from the obstacle-free rollout away from the obstacles (> 2 Delta), per scene, \
         and where along the path each scene's largest stray lies",
        &[
            "method",
            "scenes",
            "median [m]",
            "90 % [m]",
            "99 % [m]",
            "max [m]",
            "within 5 mm",
            "largest before the first obstacle",
            "between obstacles",
            "after the last obstacle",
            "no stray",
        ],
    );
    for (m, method) in Method::ALL.into_iter().enumerate() {
        let strays: Vec<Stray> = measured.iter().map(|r| r[m].stray).collect();
        let distances: Vec<f64> = strays.iter().map(|s| s.distance).collect();
        let mut row = vec![
            method.name().to_string(),
            scenes.len().to_string(),
            metres(median(&distances)),
            metres(quantile(&distances, 0.9)),
            metres(quantile(&distances, 0.99)),
            metres(max(&distances)),
            distances.iter().filter(|&&d| d <= 5e-3).count().to_string(),
        ];
        row.extend(
            Place::ALL
                .iter()
                .map(|p| strays.iter().filter(|s| s.place == *p).count().to_string()),
        );
        t.push(row);
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(y: f64, from: f64, to: f64) -> Vec<Vector3<f64>> {
        (0..=100)
            .map(|k| Vector3::new(from + (to - from) * k as f64 / 100.0, y, 0.0))
            .collect()
    }

    /// A path 1 cm off the free one before a ball, 3 cm off after it: the largest stray is
    /// after the obstacle; samples within `2 Delta` of the ball do not count.
    #[test]
    fn finds_the_largest_stray_and_its_place() {
        let ball = Ellipsoid::sphere(Vector3::new(0.5, 0.0, 0.0), 0.05).unwrap();
        let free = line(0.0, 0.0, 1.0);
        let mut path = line(0.01, 0.0, 0.4);
        // Over the ball, 10 cm off (within 2 Delta of it: not counted).
        path.extend(line(0.1, 0.4, 0.6));
        path.extend(line(0.03, 0.6, 1.0));
        let s = measure(&path, &free, &[ball], 0.05);
        assert!((s.distance - 0.03).abs() < 1e-12, "{s:?}");
        assert_eq!(s.place, Place::After);
        // Worse before than after.
        let mut path = line(0.04, 0.0, 0.4);
        path.extend(line(0.1, 0.4, 0.6));
        path.extend(line(0.03, 0.6, 1.0));
        let s = measure(&path, &free, &[ball], 0.05);
        assert!((s.distance - 0.04).abs() < 1e-12, "{s:?}");
        assert_eq!(s.place, Place::Before);
        // On the free path everywhere: no stray.
        let s = measure(&free, &free, &[ball], 0.05);
        assert_eq!(s.place, Place::Nowhere);
        assert_eq!(s.distance, 0.0);
    }

    /// Between two balls the path did not get back.
    #[test]
    fn a_stray_between_two_obstacles_is_between() {
        let balls = [
            Ellipsoid::sphere(Vector3::new(0.3, 0.0, 0.0), 0.03).unwrap(),
            Ellipsoid::sphere(Vector3::new(0.7, 0.0, 0.0), 0.03).unwrap(),
        ];
        let free = line(0.0, 0.0, 1.0);
        // Off the path from the first ball's surface to the second's.
        let mut path = line(0.0, 0.0, 0.27);
        path.extend(line(0.08, 0.27, 0.73));
        path.extend(line(0.0, 0.73, 1.0));
        let s = measure(&path, &free, &balls, 0.03);
        assert!((s.distance - 0.08).abs() < 1e-12, "{s:?}");
        assert_eq!(s.place, Place::Between);
    }
}
