//! The superquadric of the shape fit (Sec. IV-B: eq. 10, fitted by eq. 11): log semi-axes and
//! the exponents `eps = eps_min + (eps_max - eps_min) sigmoid(t)` within [`FIT_EXPONENTS`]
//! (narrower than eq. 10's range, see there), analytic gradients, and the fits from an
//! oriented box, each of its axes tried as the superquadric's `z` axis (the paper starts from
//! a single pose). The geometric cost is refused: a superquadric has no exact distance here.

use nalgebra::{Matrix3, Vector3};

use super::model::{LocalShape, Model};
use super::start::pca_initialisation;
use super::{FitCost, FitOptions, Fitted, SuperquadricFit, fit_model};
use crate::error::{Error, Result, ensure_finite};
use crate::geometry::bounding_box::OrientedBox;
use crate::geometry::superquadric::Superquadric;

/// The exponents the superquadric fit explores: from the box to a little beyond the
/// ellipsoid. The pinched shapes further towards the octahedron (up to the
/// [`EXPONENT_RANGE`](crate::geometry::superquadric::EXPONENT_RANGE) limit 1.9) are no table-top
/// object, and on partial views they are where the fit ran to.
const FIT_EXPONENTS: [f64; 2] = [0.1, 1.2];

/// Points on which the superquadric fit's starts compete, at most.
const START_POINTS: usize = 60;

/// Iterations of each start at most: enough to show the basin it falls into (on the
/// synthetic and mOSD objects of `swerve reproduce perception` the same winners as with no
/// limit).
const START_ITERATIONS: usize = 20;

/// Superquadric shape: `lambda_i = exp(s_i)`, `eps_j` a sigmoid of `t_j` into
/// the fit's exponent range; analytic gradients.
#[derive(Debug, Clone, Copy)]
pub(super) struct SuperquadricShape {
    log_axes: Vector3<f64>,
    logits: [f64; 2],
    /// The superquadric at the origin, cached.
    local: Superquadric,
}

impl SuperquadricShape {
    pub(super) fn new(log_axes: Vector3<f64>, logits: [f64; 2]) -> Self {
        let [lo, hi] = FIT_EXPONENTS;
        let [eps1, eps2] = logits.map(|t| lo + (hi - lo) / (1.0 + (-t).exp()));
        Self {
            log_axes,
            logits,
            local: Superquadric {
                center: Vector3::zeros(),
                semi_axes: log_axes.map(f64::exp),
                eps1,
                eps2,
                rotation: Matrix3::identity(),
            },
        }
    }

    fn superquadric(&self, center: Vector3<f64>, rotation: Matrix3<f64>) -> Superquadric {
        Superquadric {
            center,
            rotation,
            ..self.local
        }
    }
}

impl LocalShape for SuperquadricShape {
    const PARAMETERS: usize = 5;

    fn residual(&self, q: &Vector3<f64>, cost: FitCost) -> f64 {
        let s = &self.local;
        let f = s.inside_outside_local(q);
        match cost {
            FitCost::SolinaBajcsy => {
                (s.semi_axes.x * s.semi_axes.y * s.semi_axes.z).sqrt() * (f.powf(s.eps1) - 1.0)
            }
            FitCost::Radial | FitCost::Geometric => {
                if f > 0.0 {
                    q.norm() * (1.0 - f.powf(-0.5 * s.eps1))
                } else {
                    0.0
                }
            }
        }
    }

    fn gradient(
        &self,
        q: &Vector3<f64>,
        cost: FitCost,
        shape_gradient: &mut [f64],
        _root: &mut f64,
    ) -> (f64, Vector3<f64>) {
        let s = &self.local;
        let (e1, e2) = (s.eps1, s.eps2);
        // Eq. (10) as F = G^(e2/e1) + C, G = A + B, with A = (|x|/l1)^(2/e2),
        // B = (|y|/l2)^(2/e2), C = (|z|/l3)^(2/e1); logarithms kept for the exponents'
        // derivatives (`x ln x -> 0` at zero).
        let power = |v: f64, axis: f64, exponent: f64| {
            let ratio = v.abs() / axis;
            if ratio > 0.0 {
                let log = exponent * ratio.ln();
                let value = log.exp();
                (value, value * log)
            } else {
                (0.0, 0.0)
            }
        };
        let (a, a_log_a) = power(q.x, s.semi_axes.x, 2.0 / e2);
        let (b, b_log_b) = power(q.y, s.semi_axes.y, 2.0 / e2);
        let (c, c_log_c) = power(q.z, s.semi_axes.z, 2.0 / e1);
        let g = a + b;
        let (h, h_over_g, log_g) = if g > 0.0 {
            let log_g = g.ln();
            let h = (e2 / e1 * log_g).exp();
            (h, h / g, log_g)
        } else {
            (0.0, 0.0, 0.0)
        };
        let f = h + c;
        let inverse = |v: f64| if v != 0.0 { v.recip() } else { 0.0 };
        // dF/dq, dF/ds_i (s_i = ln l_i) and dF/d(e1, e2).
        let df_dq = Vector3::new(
            2.0 / e1 * h_over_g * a * inverse(q.x),
            2.0 / e1 * h_over_g * b * inverse(q.y),
            2.0 / e1 * c * inverse(q.z),
        );
        let df_ds = [
            -2.0 / e1 * h_over_g * a,
            -2.0 / e1 * h_over_g * b,
            -2.0 / e1 * c,
        ];
        let df_de2 = if g > 0.0 {
            h / e1 * (log_g - (a_log_a + b_log_b) / g)
        } else {
            0.0
        };
        let df_de1 = -h * e2 / (e1 * e1) * log_g - c_log_c / e1;
        // d eps / d logit of the sigmoid into the fit's range.
        let [lo, hi] = FIT_EXPONENTS;
        let de_dt = [e1, e2].map(|e| (e - lo) * (hi - e) / (hi - lo));
        if f <= 0.0 {
            shape_gradient[..5].fill(0.0);
            return (self.residual(q, cost), Vector3::zeros());
        }
        match cost {
            FitCost::SolinaBajcsy => {
                let k = s.semi_axes.product().sqrt();
                let qf = (e1 * f.ln()).exp(); // F^e1
                let r = k * (qf - 1.0);
                let scale = k * e1 * qf / f; // dr/dF
                for i in 0..3 {
                    shape_gradient[i] = 0.5 * r + scale * df_ds[i];
                }
                shape_gradient[3] = k * qf * (f.ln() + e1 * df_de1 / f) * de_dt[0];
                shape_gradient[4] = scale * df_de2 * de_dt[1];
                (r, df_dq * scale)
            }
            FitCost::Radial | FitCost::Geometric => {
                let n = q.norm();
                if n == 0.0 {
                    shape_gradient[..5].fill(0.0);
                    return (0.0, Vector3::zeros());
                }
                let p = (-0.5 * e1 * f.ln()).exp(); // F^(-e1/2)
                let r = n * (1.0 - p);
                let scale = n * p * 0.5 * e1 / f; // dr/dF
                for i in 0..3 {
                    shape_gradient[i] = scale * df_ds[i];
                }
                shape_gradient[3] = n * p * (0.5 * f.ln() + 0.5 * e1 * df_de1 / f) * de_dt[0];
                shape_gradient[4] = scale * df_de2 * de_dt[1];
                (r, q * ((1.0 - p) / n) + df_dq * scale)
            }
        }
    }

    fn stepped(&self, delta: &[f64]) -> Self {
        Self::new(
            self.log_axes + Vector3::new(delta[0], delta[1], delta[2]),
            [self.logits[0] + delta[3], self.logits[1] + delta[4]],
        )
    }

    fn semi_axes(&self) -> Vector3<f64> {
        self.local.semi_axes
    }
}

/// Fits a superquadric (eq. 10) to `points` by Levenberg-Marquardt on its 11 parameters, from
/// the points' oriented bounding box ([`OrientedBox::of_points`]) with unit exponents. Each of
/// the box's three axes is tried as the superquadric's `z` axis (the one `eps1` shapes apart
/// from the `xy` section: a cylinder needs its axis there); the lowest loss wins.
///
/// Measured through the perception (150 voxels per object, [`FitCost::SolinaBajcsy`],
/// `volume_floor` `3e-3`, the upright box as the start; `swerve reproduce perception`) on
/// synthetic partial views with Kinect-like noise: the extents of 12 boxes (half-extents
/// 3-12 cm) within 4.7 mm of the truth (median; 5.7 mm at worst), of 12 cylinders within
/// 3.9 / 8.2 mm; without the floor the boxes' unseen faces recede (9.1 / 235 mm); the
/// ellipsoid fit of the same points misses by 12 cm (median). The floor's price is on curved
/// shapes, whose unseen half it pulls in: about 2 cm on partial views of ellipsoids (2 mm
/// without it). Started from the ellipsoid fit instead of a box, a fifth of the boxes end in
/// a wrong basin (up to 21 cm off).
///
/// Same errors as [`fit_ellipsoid`](super::fit_ellipsoid), and the geometric cost is refused (a superquadric has
/// no exact distance here).
pub fn fit_superquadric(points: &[Vector3<f64>], options: &FitOptions) -> Result<SuperquadricFit> {
    let (_, pca, _) = pca_initialisation(points)?;
    fit_superquadric_checked(points, &OrientedBox::of_points(points, &pca)?, options)
}

/// [`fit_superquadric`] from the box `start` (e.g. [`OrientedBox::upright`] for an object
/// resting on a table) instead of the points' oriented bounding box. Same errors.
pub fn fit_superquadric_from(
    points: &[Vector3<f64>],
    start: &OrientedBox,
    options: &FitOptions,
) -> Result<SuperquadricFit> {
    // The checks of every fit (enough finite, non-degenerate points).
    pca_initialisation(points)?;
    crate::geometry::ensure_rotation("start box rotation", &start.rotation)?;
    ensure_finite("start box centre", start.center.as_slice())?;
    ensure_finite("start box half-extents", start.half_extents.as_slice())?;
    if start.half_extents.min() < 0.0 || start.half_extents.max() <= 0.0 {
        return Err(Error::invalid(
            "start box half-extents",
            format!(
                "must be non-negative and not all zero, got {:?}",
                start.half_extents.as_slice()
            ),
        ));
    }
    fit_superquadric_checked(points, start, options)
}

/// [`fit_superquadric_from`] on points and a start box already checked.
fn fit_superquadric_checked(
    points: &[Vector3<f64>],
    start: &OrientedBox,
    options: &FitOptions,
) -> Result<SuperquadricFit> {
    if options.cost == FitCost::Geometric {
        return Err(Error::invalid(
            "fit options",
            "the geometric cost needs an exact distance, which only ellipsoids have",
        ));
    }
    let thinnest = 0.01 * start.half_extents.max();
    let [lo, hi] = FIT_EXPONENTS;
    let unit_logit = -((hi - lo) / (1.0 - lo) - 1.0).ln();
    // The starts compete on an evenly strided subset (a few iterations each); the winner is
    // refined on every point.
    let stride = points.len().div_ceil(START_POINTS).max(1);
    let subset: Vec<Vector3<f64>> = points.iter().step_by(stride).copied().collect();
    let mut best: Option<Fitted<SuperquadricShape>> = None;
    let mut first_error = None;
    for turn in 0..3 {
        // The box's axes cycled (still a proper rotation).
        let order = [turn, (turn + 1) % 3, (turn + 2) % 3];
        let initial = Model {
            center: start.center,
            rotation: Matrix3::from_columns(&order.map(|k| start.rotation.column(k).into_owned())),
            shape: SuperquadricShape::new(
                Vector3::from(order.map(|k| start.half_extents[k].max(thinnest).ln())),
                [unit_logit; 2],
            ),
        };
        let start_options = FitOptions {
            max_iterations: options.max_iterations.min(START_ITERATIONS),
            ..*options
        };
        match fit_model::<_, 11>(&subset, initial, &start_options) {
            Ok(fitted) if best.as_ref().is_none_or(|b| fitted.loss < b.loss) => best = Some(fitted),
            Ok(_) => {}
            Err(e) => {
                first_error.get_or_insert(e);
            }
        }
    }
    let Some(winner) = best else {
        // Every start failed: the first one's error (there is one).
        return Err(first_error.unwrap_or_else(|| Error::NoConvergence {
            what: "superquadric fit".into(),
            why: "no start converged".into(),
        }));
    };
    let Fitted { model, inliers, .. } = if stride > 1 {
        fit_model::<_, 11>(points, winner.model, options)?
    } else {
        winner
    };
    let fitted = model
        .shape
        .superquadric(model.center, model.orthonormal_rotation());
    let superquadric = Superquadric::new(
        fitted.center,
        fitted.semi_axes,
        fitted.eps1.clamp(lo, hi),
        fitted.eps2.clamp(lo, hi),
        fitted.rotation,
    )?;
    let (sum, count) = points
        .iter()
        .zip(&inliers)
        .filter(|(_, inlier)| **inlier)
        .fold((0.0, 0usize), |(s, c), (p, _)| {
            (s + superquadric.radial_distance(p).powi(2), c + 1)
        });
    Ok(SuperquadricFit {
        superquadric,
        residual: (sum / count.max(1) as f64).sqrt(),
        inliers: count,
    })
}

#[cfg(test)]
mod tests {
    use nalgebra::Vector3;

    use super::super::FitCost;
    use super::super::model::{Model, check_jacobian, test_pose};
    use super::SuperquadricShape;

    #[test]
    fn superquadric_jacobian_matches_differences() {
        let (center, rotation) = test_pose();
        let model = Model {
            center,
            rotation,
            shape: SuperquadricShape::new(
                Vector3::new(0.12f64, 0.08, 0.05).map(f64::ln),
                [0.3, -0.4],
            ),
        };
        check_jacobian(model, FitCost::Radial, 1e-7);
        check_jacobian(model, FitCost::SolinaBajcsy, 1e-7);
    }
}
