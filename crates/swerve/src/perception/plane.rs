//! The table plane: RANSAC (Fischler and Bolles) on three-point hypotheses, then a
//! least-squares refinement of the inliers (the plane through their centroid normal to their
//! covariance's smallest eigenvector).

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::perception::rng::SplitMix64;

/// A plane in Hessian normal form, `normal . p + offset = 0`, with `|normal| = 1`; the signed
/// distance of `p` is `normal . p + offset` (positive on the normal's side).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TablePlane {
    /// Unit normal.
    pub normal: Vector3<f64>,
    /// `-normal . q` for any point `q` of the plane.
    pub offset: f64,
    /// Points within the RANSAC threshold of the refined plane.
    pub inliers: usize,
}

impl TablePlane {
    /// The signed distance of `p` to the plane.
    #[inline]
    pub fn signed_distance(&self, p: &Vector3<f64>) -> f64 {
        self.normal.dot(p) + self.offset
    }

    /// The same plane with its normal pointing to the side of `viewpoint` (e.g. the camera).
    pub fn facing(self, viewpoint: &Vector3<f64>) -> Self {
        if self.signed_distance(viewpoint) < 0.0 {
            Self {
                normal: -self.normal,
                offset: -self.offset,
                inliers: self.inliers,
            }
        } else {
            self
        }
    }

    /// The least-squares plane of `points` (minimising the sum of squared orthogonal
    /// distances), `inliers` set to their number. Fails with fewer than 3 points or when
    /// they are collinear.
    pub fn least_squares(points: &[Vector3<f64>]) -> Result<Self> {
        least_squares(points.iter())
    }
}

/// Options of [`ransac`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct RansacOptions {
    /// Inlier distance to the plane (m).
    pub threshold: f64,
    /// Upper bound on the hypotheses drawn; fewer are drawn once the best plane's inlier
    /// ratio makes a better one unlikely (confidence 99.9 %).
    pub max_iterations: usize,
    /// Hypotheses are scored on at most this many points drawn from the cloud (the final
    /// inliers and refinement use every point).
    pub max_scored_points: usize,
    /// Seed of the sampling.
    pub seed: u64,
}

impl Default for RansacOptions {
    fn default() -> Self {
        Self {
            threshold: 0.01,
            max_iterations: 1000,
            max_scored_points: 4000,
            seed: 0,
        }
    }
}

/// The dominant plane of `points` (finite points only): RANSAC with `options`, then two
/// rounds of least-squares refinement on the inliers. Fails when there are fewer than 3
/// points or no hypothesis has 3 inliers.
pub fn ransac(points: &[Vector3<f64>], options: &RansacOptions) -> Result<TablePlane> {
    if !(options.threshold > 0.0 && options.threshold.is_finite()) {
        return Err(Error::invalid(
            "plane threshold",
            format!("must be positive and finite, got {}", options.threshold),
        ));
    }
    if points.len() < 3 {
        return Err(Error::degenerate(
            "plane fit",
            format!("{} points, 3 are needed", points.len()),
        ));
    }
    let mut rng = SplitMix64::new(options.seed);
    let scored: Vec<Vector3<f64>> = if points.len() <= options.max_scored_points.max(3) {
        points.to_vec()
    } else {
        (0..options.max_scored_points.max(3))
            .map(|_| points[rng.below(points.len())])
            .collect()
    };
    let count = |normal: &Vector3<f64>, offset: f64| {
        scored
            .iter()
            .filter(|p| (normal.dot(p) + offset).abs() <= options.threshold)
            .count()
    };
    let mut best: Option<(Vector3<f64>, f64, usize)> = None;
    let mut needed = options.max_iterations;
    let mut it = 0;
    while it < needed {
        it += 1;
        let (a, b, c) = (
            scored[rng.below(scored.len())],
            scored[rng.below(scored.len())],
            scored[rng.below(scored.len())],
        );
        let cross = (b - a).cross(&(c - a));
        let norm = cross.norm();
        if norm.is_nan() || norm <= 1e-12 {
            continue;
        }
        let normal = cross / norm;
        let offset = -normal.dot(&a);
        let inliers = count(&normal, offset);
        if best.is_none_or(|(_, _, n)| inliers > n) {
            best = Some((normal, offset, inliers));
            // Adaptive stop: enough draws to pick one all-inlier triple with 99.9 % odds.
            let w = inliers as f64 / scored.len() as f64;
            let miss = 1.0 - w * w * w;
            if miss <= 0.0 {
                break;
            }
            let draws = ((1.0 - 0.999f64).ln() / miss.ln()).ceil();
            if draws.is_finite() && draws >= 0.0 {
                needed = needed.min(draws as usize);
            }
        }
    }
    let (normal, offset, _) = best
        .filter(|b| b.2 >= 3)
        .ok_or_else(|| Error::degenerate("plane fit", "no plane hypothesis has 3 inliers"))?;
    refine(
        points,
        &TablePlane {
            normal,
            offset,
            inliers: 0,
        },
        options.threshold,
    )
}

/// Two rounds of least-squares refinement of `plane` on the `points` within `threshold` of
/// it; `inliers` counts the points within `threshold` of the result.
pub fn refine(points: &[Vector3<f64>], plane: &TablePlane, threshold: f64) -> Result<TablePlane> {
    let mut plane = *plane;
    for _ in 0..2 {
        let inliers = points
            .iter()
            .filter(|p| plane.signed_distance(p).abs() <= threshold);
        plane = least_squares(inliers)?;
    }
    let inliers = points
        .iter()
        .filter(|p| plane.signed_distance(p).abs() <= threshold)
        .count();
    Ok(TablePlane { inliers, ..plane })
}

fn least_squares<'a>(points: impl Iterator<Item = &'a Vector3<f64>> + Clone) -> Result<TablePlane> {
    let (sum, n) = points
        .clone()
        .fold((Vector3::zeros(), 0usize), |(s, n), p| (s + p, n + 1));
    if n < 3 {
        return Err(Error::degenerate(
            "plane fit",
            format!("{n} points, 3 are needed"),
        ));
    }
    let centroid = sum / n as f64;
    let cov = points.fold(Matrix3::zeros(), |m, p| {
        let d = p - centroid;
        m + d * d.transpose()
    });
    let eig = cov.symmetric_eigen();
    let (k, _) = eig.eigenvalues.argmin();
    let mut sorted: Vec<f64> = eig.eigenvalues.iter().copied().collect();
    sorted.sort_by(f64::total_cmp);
    if sorted[1].is_nan() || sorted[1] <= 1e-12 * sorted[2].max(f64::MIN_POSITIVE) {
        return Err(Error::degenerate("plane fit", "the points are collinear"));
    }
    let normal = eig.eigenvectors.column(k).normalize();
    if !normal.iter().all(|c| c.is_finite()) {
        return Err(Error::degenerate("plane fit", "non-finite points"));
    }
    Ok(TablePlane {
        normal,
        offset: -normal.dot(&centroid),
        inliers: n,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_noisy_plane_among_outliers() {
        let mut rng = SplitMix64::new(1);
        let normal = Vector3::new(0.2, -0.3, 1.0).normalize();
        let u = normal.cross(&Vector3::x()).normalize();
        let v = normal.cross(&u);
        let mut pts: Vec<Vector3<f64>> = (0..3000)
            .map(|_| {
                u * (rng.uniform() - 0.5)
                    + v * (rng.uniform() - 0.5)
                    + normal * (0.7 + 0.002 * rng.gaussian())
            })
            .collect();
        pts.extend((0..2000).map(|_| Vector3::new(rng.uniform(), rng.uniform(), rng.uniform())));
        let plane = ransac(&pts, &RansacOptions::default())
            .unwrap()
            .facing(&Vector3::zeros());
        // The origin lies on the side opposite to `normal`: the plane faces it with -normal.
        assert!((plane.normal + normal).norm() < 1e-3, "{plane:?}");
        assert!((plane.offset - 0.7).abs() < 1e-3, "{plane:?}");
        assert!(
            plane.inliers >= 3000 && plane.inliers < 3100,
            "{}",
            plane.inliers
        );
    }

    #[test]
    fn degenerate_inputs_are_errors() {
        let line: Vec<_> = (0..10).map(|i| Vector3::new(i as f64, 0.0, 0.0)).collect();
        assert!(ransac(&line, &RansacOptions::default()).is_err());
        assert!(ransac(&line[..2], &RansacOptions::default()).is_err());
        assert!(TablePlane::least_squares(&line).is_err());
        let bad = RansacOptions {
            threshold: -1.0,
            ..Default::default()
        };
        assert!(ransac(&line, &bad).is_err());
    }
}
