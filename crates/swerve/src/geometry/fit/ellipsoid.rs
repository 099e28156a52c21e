//! The ellipsoid of the shape fit (Sec. IV-B: eq. 10 with unit exponents, fitted by eq. 11):
//! its three log semi-axes `s_i = ln lambda_i` (positive by construction), the residuals of
//! the three [`FitCost`]s with analytic gradients, and [`fit_ellipsoid`] from the PCA start.
//! The geometric cost (the exact distance, which the paper does not use) exists for this
//! shape only.

use nalgebra::{Matrix3, Vector3};

use super::model::{LocalShape, Model};
use super::start::pca_initialisation;
use super::{EllipsoidFit, FitCost, FitOptions, Fitted, fit_model};
use crate::error::Result;
use crate::geometry::ellipsoid::Ellipsoid;

/// Ellipsoid shape: `lambda_i = exp(s_i)`; analytic gradients.
#[derive(Debug, Clone, Copy)]
pub(super) struct EllipsoidShape {
    log_axes: Vector3<f64>,
    /// `exp(log_axes)`, cached.
    axes: Vector3<f64>,
    /// `1 / axes^2`, cached.
    inv_sq: Vector3<f64>,
    /// `sqrt(l1 l2 l3)`, cached.
    volume_factor: f64,
    /// The ellipsoid at the origin, cached for the geometric residual.
    local: Ellipsoid,
}

impl EllipsoidShape {
    pub(super) fn new(log_axes: Vector3<f64>) -> Self {
        let axes = log_axes.map(f64::exp);
        Self {
            log_axes,
            axes,
            inv_sq: axes.map(|x| (x * x).recip()),
            volume_factor: (axes.x * axes.y * axes.z).sqrt(),
            local: Ellipsoid {
                center: Vector3::zeros(),
                semi_axes: axes,
                rotation: Matrix3::identity(),
            },
        }
    }
}

impl LocalShape for EllipsoidShape {
    const PARAMETERS: usize = 3;

    #[inline]
    fn residual(&self, q: &Vector3<f64>, cost: FitCost) -> f64 {
        let f = q.component_mul(q).dot(&self.inv_sq);
        match cost {
            FitCost::SolinaBajcsy => self.volume_factor * (f - 1.0),
            FitCost::Radial => {
                if f > 0.0 {
                    q.norm() * (1.0 - f.sqrt().recip())
                } else {
                    0.0
                }
            }
            FitCost::Geometric => self.local.signed_distance(q),
        }
    }

    #[inline]
    fn gradient(
        &self,
        q: &Vector3<f64>,
        cost: FitCost,
        shape_gradient: &mut [f64],
        root: &mut f64,
    ) -> (f64, Vector3<f64>) {
        let scaled = q.component_mul(&self.inv_sq); // grad F / 2
        let f = q.dot(&scaled);
        match cost {
            FitCost::SolinaBajcsy => {
                let k = self.volume_factor;
                let r = k * (f - 1.0);
                for i in 0..3 {
                    shape_gradient[i] = 0.5 * r - 2.0 * k * q[i] * scaled[i];
                }
                (r, 2.0 * k * scaled)
            }
            FitCost::Radial => {
                let n = q.norm();
                if f <= 0.0 || n == 0.0 {
                    shape_gradient[..3].fill(0.0);
                    return (0.0, Vector3::zeros());
                }
                let g = f.sqrt();
                let r = n * (1.0 - 1.0 / g);
                let c = n / (g * g * g); // n / g^2 * (1 / g) from grad g = grad(F) / (2 g)
                for i in 0..3 {
                    shape_gradient[i] = -c * q[i] * scaled[i];
                }
                (r, q * ((1.0 - 1.0 / g) / n) + scaled * c)
            }
            FitCost::Geometric => {
                // d moves with the surface's normal speed at the closest point x:
                // dd/dq = n(x), dd/ds_i = (dF/ds_i)(x) / |grad F(x)| = -(x_i / a_i)^2 / |x / a^2|.
                let (x, d) = self.local.closest_in_own_frame(q, root);
                let gradient_half = x.component_mul(&self.inv_sq);
                let length = gradient_half.norm();
                for i in 0..3 {
                    shape_gradient[i] = -x[i] * gradient_half[i] / length;
                }
                (d, gradient_half / length)
            }
        }
    }

    fn stepped(&self, delta: &[f64]) -> Self {
        Self::new(self.log_axes + Vector3::new(delta[0], delta[1], delta[2]))
    }

    fn semi_axes(&self) -> Vector3<f64> {
        self.axes
    }
}

/// Fits an ellipsoid (eq. 10 with unit exponents) to `points` by minimising the residual of
/// `options.cost` (eq. 11 or the radial distance) with Levenberg-Marquardt from a PCA
/// initialisation; robust to noise, partial views and outliers when `options.robust`.
///
/// Errors: fewer than [`MIN_POINTS`](super::MIN_POINTS) points, a non-finite coordinate, coincident or collinear
/// points, invalid options, a diverged fit.
///
/// ```
/// use nalgebra::{Matrix3, Vector3};
/// use swerve::geometry::ellipsoid::Ellipsoid;
/// use swerve::geometry::fit::{FitOptions, fit_ellipsoid};
///
/// let truth = Ellipsoid::new(
///     Vector3::new(0.1, 0.2, 0.3),
///     Vector3::new(0.12, 0.08, 0.05),
///     Matrix3::identity(),
/// )?;
/// let fit = fit_ellipsoid(&truth.surface_samples(500), &FitOptions::default())?;
/// assert!((fit.ellipsoid.center - truth.center).norm() < 1e-4);
/// assert!((fit.ellipsoid.semi_axes - truth.semi_axes).abs().max() < 1e-4);
/// assert!(fit.residual < 1e-4);
/// # Ok::<(), swerve::Error>(())
/// ```
pub fn fit_ellipsoid(points: &[Vector3<f64>], options: &FitOptions) -> Result<EllipsoidFit> {
    let (center, rotation, axes) = pca_initialisation(points)?;
    let initial = Model {
        center,
        rotation,
        shape: EllipsoidShape::new(axes.map(f64::ln)),
    };
    let Fitted {
        model,
        inliers,
        residuals,
        ..
    } = fit_model::<_, 9>(points, initial, options)?;
    let ellipsoid = Ellipsoid::new(
        model.center,
        model.shape.semi_axes(),
        model.orthonormal_rotation(),
    )?;
    // The geometric residuals are already the exact distances; otherwise each point's root
    // finding is warm-started by the previous point's multiplier (a scan's consecutive points
    // are neighbours).
    let mut root = f64::NAN;
    let mut distance = |i: usize, p: &Vector3<f64>| match options.cost {
        FitCost::Geometric => residuals[i],
        _ => {
            ellipsoid
                .closest_in_own_frame(&ellipsoid.to_local(p), &mut root)
                .1
        }
    };
    let (sum, count) = points
        .iter()
        .enumerate()
        .filter(|(i, _)| inliers[*i])
        .fold((0.0, 0usize), |(s, c), (i, p)| {
            (s + distance(i, p).powi(2), c + 1)
        });
    Ok(EllipsoidFit {
        ellipsoid,
        residual: (sum / count.max(1) as f64).sqrt(),
        inliers: count,
    })
}

#[cfg(test)]
mod tests {
    use nalgebra::Vector3;

    use super::super::FitCost;
    use super::super::model::{Model, check_jacobian, test_pose};
    use super::EllipsoidShape;

    #[test]
    fn ellipsoid_jacobian_matches_differences() {
        let (center, rotation) = test_pose();
        let model = Model {
            center,
            rotation,
            shape: EllipsoidShape::new(Vector3::new(0.12f64, 0.08, 0.05).map(f64::ln)),
        };
        check_jacobian(model, FitCost::Radial, 1e-6);
        check_jacobian(model, FitCost::SolinaBajcsy, 1e-6);
        check_jacobian(model, FitCost::Geometric, 1e-6);
    }
}
