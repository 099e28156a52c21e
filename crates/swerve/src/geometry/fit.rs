//! Fitting an ellipsoid or a superquadric to a point cloud (Sec. IV-B, eq. 11; docs/design.md §3).
//!
//! Levenberg-Marquardt over the pose (centre, a rotation increment folded into the rotation
//! after every step) and the shape, reparametrised so that the bounds hold by construction:
//! `lambda_i = exp(s_i)`, `eps = eps_min + (eps_max - eps_min) sigmoid(t)` within
//! `FIT_EXPONENTS`. Ellipsoids start from the PCA (centroid, covariance eigenvectors,
//! extents), superquadrics from the oriented bounding box (see [`fit_superquadric`]).
//! Analytic gradients for both.
//!
//! Two residuals ([`FitCost`]):
//! - [`FitCost::SolinaBajcsy`], eq. (11) as docs/design.md reads it:
//!   `sqrt(l1 l2 l3) (F(x_i)^eps1 - 1)`. Algebraic: its magnitude is not a distance (it
//!   grows with `F` far from the surface), so a robust scale in metres does not apply to it.
//! - [`FitCost::Radial`] (default): the radial distance `|q| (1 - F(q)^(-eps1/2))`, the signed
//!   distance to the surface along the ray from the centre, a close proxy of the geometric
//!   distance that costs the same as the algebraic one.
//! - [`FitCost::Geometric`] (ellipsoids): the exact signed distance (its coarse stages use the
//!   radial one; each point's multiplier warm-starts its next distance). The most accurate on
//!   partial views of curved shapes, at about 1.4 times the time of the radial cost. Flat
//!   faces are another matter: they are followed best by an ellipsoid much bigger than the
//!   object (on PCL's milk carton, 25 cm long, it fits one 2.9 m long), which the algebraic
//!   costs' bias toward small shapes holds back (the radial one: 36 cm). A box wants the
//!   superquadric.
//!
//! Robustness to outliers (`robust`, default on): the loss is robust at the scale
//! `1.4826 MAD` of the residuals. A soft Cauchy stage (scale re-estimated after every step)
//! brings the PCA start into the right basin, then a redescending Tukey biweight stage (scale
//! fixed per stage) removes the outliers' pull, which a soft loss keeps: on a partial view
//! the Cauchy fit grows its hidden side into the outliers. Both run first on at most
//! `COARSE_POINTS` evenly strided points, then Tukey on every point. Inliers are the points
//! with `|r| <= inlier_threshold * scale` at the end.
//!
//! Unseen faces: where a partial view shows only flat faces (a box, a cylinder's end), no
//! point says where the shape ends behind them, and eq. (11)'s size penalty
//! `sqrt(l1 l2 l3)`, which scales the residuals, fades as they shrink. The floor
//! [`FitOptions::volume_floor`] keeps it: as if every point kept a residual `sqrt(mu)`, so the
//! unseen faces come in until they meet the points.
//!
//! The normal equations weigh each point by the curvature `rho''` of the loss (clamped at
//! zero), not by the re-weighting `rho' / r`, which overestimates it and shortens every
//! step (several times more iterations).
//!
//! Measured on synthetic ellipsoids (0.12 / 0.08 / 0.05 m, 5,000 points, 2 mm noise; mean
//! distance of the true surface to the fitted one, median of 20 poses; see
//! `tests/geometry_fit.rs`): radial about 0.08 mm full view, 1.27 mm partial view, 0.11 /
//! 0.86 mm with 20 % outliers (full / partial); geometric 0.08, 0.18, 0.09 and 0.98 mm;
//! eq. (11) with the robust loss 0.14, 1.02, 0.15 and 0.63 mm.

use nalgebra::{Matrix3, Rotation3, SMatrix, SVector, SymmetricEigen, Vector3};
use serde::{Deserialize, Serialize};

use super::bounding_box::OrientedBox;
use super::ellipsoid::Ellipsoid;
use super::superquadric::Superquadric;
use crate::error::{Error, Result, ensure_finite};

/// Which residual the least squares minimises (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum FitCost {
    /// Eq. (11) in the Solina-Bajcsy form `sqrt(l1 l2 l3) (F^eps1 - 1)`.
    SolinaBajcsy,
    /// The radial distance `|q| (1 - F^(-eps1/2))`, metres.
    Radial,
    /// The exact signed distance to the surface, metres (ellipsoids only: there is no exact
    /// superquadric distance here). The maximum-likelihood residual under isotropic noise, at
    /// about 1.4 times the cost of the radial one.
    Geometric,
}

/// Options of [`fit_ellipsoid`] and [`fit_superquadric`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FitOptions {
    /// The residual.
    pub cost: FitCost,
    /// Down-weight and then reject outliers (Cauchy IRLS, then an inlier polish).
    pub robust: bool,
    /// Levenberg-Marquardt iterations at most, per stage.
    pub max_iterations: usize,
    /// Inliers are the points with `|residual| <= inlier_threshold * scale`, the scale being
    /// `1.4826 MAD` of the residuals of the robust stage. Ignored when `robust` is off.
    pub inlier_threshold: f64,
    /// A floor `mu` on eq. (11)'s mean squared residual, [`FitCost::SolinaBajcsy`] only (0:
    /// eq. 11 as printed). Eq. (11)'s size penalty `sqrt(l1 l2 l3)` scales the residuals,
    /// so it fades as they do: on a clean partial view a face that no point sees recedes for
    /// free (the fit runs away). The floor adds the loss `0.5 n mu l1 l2 l3` (`n` points), as
    /// if every point kept a residual `sqrt(mu)`, and the unseen faces come in to meet the
    /// points.
    #[serde(default)]
    pub volume_floor: f64,
}

impl FitOptions {
    /// Checks the options: a positive inlier threshold, at least one iteration, a finite,
    /// non-negative volume floor, and that only with the Solina-Bajcsy cost.
    pub fn validate(&self) -> Result<()> {
        if self.inlier_threshold.is_nan()
            || self.inlier_threshold <= 0.0
            || self.max_iterations == 0
            || !(self.volume_floor >= 0.0 && self.volume_floor.is_finite())
            || (self.volume_floor > 0.0 && self.cost != FitCost::SolinaBajcsy)
        {
            return Err(Error::invalid(
                "fit options",
                "inlier_threshold must be positive, max_iterations at least 1, volume_floor finite, non-negative and only with the Solina-Bajcsy cost",
            ));
        }
        Ok(())
    }
}

impl Default for FitOptions {
    fn default() -> Self {
        Self {
            cost: FitCost::Radial,
            robust: true,
            max_iterations: 100,
            inlier_threshold: 3.0,
            volume_floor: 0.0,
        }
    }
}

/// A fitted ellipsoid.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EllipsoidFit {
    /// The ellipsoid.
    pub ellipsoid: Ellipsoid,
    /// RMS exact distance of the inliers to the surface, metres.
    pub residual: f64,
    /// Number of inliers.
    pub inliers: usize,
}

/// A fitted superquadric.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SuperquadricFit {
    /// The superquadric.
    pub superquadric: Superquadric,
    /// RMS radial distance (see [`Superquadric::radial_distance`]) of the inliers to the
    /// surface, metres.
    pub residual: f64,
    /// Number of inliers.
    pub inliers: usize,
}

/// The fewest points a fit accepts: the superquadric has 11 parameters, the ellipsoid 9.
pub const MIN_POINTS: usize = 9;

/// The shape part of a model, in its own frame: residual and gradients in the reparametrised
/// shape parameters.
trait LocalShape: Copy {
    /// Number of shape parameters.
    const PARAMETERS: usize;
    /// The residual of the local point `q`.
    fn residual(&self, q: &Vector3<f64>, cost: FitCost) -> f64;
    /// The residual, its gradient in `q`, and its gradient in the shape parameters written to
    /// `shape_gradient[..PARAMETERS]`. `root` is the point's slot for warm-starting an exact
    /// distance between iterations (see `Ellipsoid::closest_in_own_frame`).
    fn gradient(
        &self,
        q: &Vector3<f64>,
        cost: FitCost,
        shape_gradient: &mut [f64],
        root: &mut f64,
    ) -> (f64, Vector3<f64>);
    /// The shape moved by `delta` (length `PARAMETERS`) in the reparametrised coordinates.
    fn stepped(&self, delta: &[f64]) -> Self;
    /// The semi-axes `exp(s)`.
    fn semi_axes(&self) -> Vector3<f64>;
}

/// Ellipsoid shape: `lambda_i = exp(s_i)`; analytic gradients.
#[derive(Debug, Clone, Copy)]
struct EllipsoidShape {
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
    fn new(log_axes: Vector3<f64>) -> Self {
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

/// Superquadric shape: `lambda_i = exp(s_i)`, `eps_j` a sigmoid of `t_j` into
/// the fit's exponent range; analytic gradients.
#[derive(Debug, Clone, Copy)]
struct SuperquadricShape {
    log_axes: Vector3<f64>,
    logits: [f64; 2],
    /// The superquadric at the origin, cached.
    local: Superquadric,
}

impl SuperquadricShape {
    fn new(log_axes: Vector3<f64>, logits: [f64; 2]) -> Self {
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

/// A shape with a pose.
#[derive(Debug, Clone, Copy)]
struct Model<S> {
    center: Vector3<f64>,
    rotation: Matrix3<f64>,
    shape: S,
}

impl<S: LocalShape> Model<S> {
    const PARAMETERS: usize = 6 + S::PARAMETERS;

    fn residual(&self, p: &Vector3<f64>, cost: FitCost) -> f64 {
        self.shape
            .residual(&self.rotation.tr_mul(&(p - self.center)), cost)
    }

    /// The residual and its Jacobian row `[d/dc, d/domega, d/dshape]`, where the rotation is
    /// perturbed as `R exp([omega]x)` (so `dq/domega = [q]x`).
    fn jacobian_row(
        &self,
        p: &Vector3<f64>,
        cost: FitCost,
        row: &mut [f64],
        root: &mut f64,
    ) -> f64 {
        let q = self.rotation.tr_mul(&(p - self.center));
        let (r, dq) = self.shape.gradient(&q, cost, &mut row[6..], root);
        let dc = -(self.rotation * dq);
        let domega = dq.cross(&q);
        row[..3].copy_from_slice(dc.as_slice());
        row[3..6].copy_from_slice(domega.as_slice());
        r
    }

    fn stepped(&self, delta: &[f64]) -> Self {
        let omega = Vector3::new(delta[3], delta[4], delta[5]);
        Self {
            center: self.center + Vector3::new(delta[0], delta[1], delta[2]),
            rotation: self.rotation * Rotation3::new(omega).matrix(),
            shape: self.shape.stepped(&delta[6..]),
        }
    }
}

/// How the least squares weights the points.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Weighting {
    /// All points, weight one.
    Uniform,
    /// Cauchy IRLS at the scale re-estimated from the residuals after every step (the scale
    /// shrinks as the start improves).
    Cauchy,
    /// Tukey biweight IRLS (redescending: no pull from far points) at the scale of the
    /// starting residuals, fixed for the stage.
    Tukey,
}

/// Cauchy loss constant (95 % efficiency under Gaussian noise).
const CAUCHY_C: f64 = 2.3849;

/// Tukey biweight constant (95 % efficiency under Gaussian noise).
const TUKEY_C: f64 = 4.6851;

/// The robust scale `1.4826 MAD` of the residuals (about zero), floored at `floor`; the
/// median is taken over at most `COARSE_POINTS` evenly strided residuals.
fn robust_scale(residuals: &[f64], buffer: &mut Vec<f64>, floor: f64) -> f64 {
    buffer.clear();
    let stride = residuals.len().div_ceil(COARSE_POINTS).max(1);
    buffer.extend(residuals.iter().step_by(stride).map(|r| r.abs()));
    let mid = buffer.len() / 2;
    let (_, median, _) = buffer.select_nth_unstable_by(mid, f64::total_cmp);
    (1.4826 * *median).max(floor)
}

/// The loss `rho(r)`, the gradient weight `rho'(r) / r` and the curvature weight
/// `max(rho''(r), 0)` of residual `r` at scale `sigma`. The normal equations use the
/// curvature (not the iteratively re-weighted `rho' / r`, which overestimates it and makes
/// every step short); clamping at zero keeps them positive semi-definite.
#[inline]
fn robust_loss(weighting: Weighting, r: f64, sigma: f64) -> (f64, f64, f64) {
    match weighting {
        Weighting::Uniform => (0.5 * r * r, 1.0, 1.0),
        Weighting::Cauchy => {
            let c = CAUCHY_C * sigma;
            let u = (r / c) * (r / c);
            let w = 1.0 / (1.0 + u);
            (0.5 * c * c * u.ln_1p(), w, ((1.0 - u) * w * w).max(0.0))
        }
        Weighting::Tukey => {
            let c = TUKEY_C * sigma;
            let u = (r / c) * (r / c);
            if u < 1.0 {
                let v = 1.0 - u;
                (
                    c * c / 6.0 * (1.0 - v * v * v),
                    v * v,
                    (v * (1.0 - 5.0 * u)).max(0.0),
                )
            } else {
                (c * c / 6.0, 0.0, 0.0)
            }
        }
    }
}

/// State of one least-squares stage.
struct Stage<'a> {
    points: &'a [Vector3<f64>],
    cost: FitCost,
    weighting: Weighting,
    scale_floor: f64,
    residuals: Vec<f64>,
    buffer: Vec<f64>,
    /// Per point: the last exact-distance root, to warm-start the next (geometric cost).
    roots: Vec<f64>,
    /// The floor `mu` on the mean squared residual ([`FitOptions::volume_floor`]), if any.
    floor: Option<f64>,
    /// The loss at the model the last [`Stage::run`] returned.
    loss: f64,
}

/// The weighted normal equations `J^T W J` and `J^T W r` at one model, with its residuals in
/// `Stage::residuals`.
struct Linearisation<const N: usize> {
    normal: SMatrix<f64, N, N>,
    rhs: SVector<f64, N>,
}

impl Stage<'_> {
    /// One pass over the points: the residuals (stored), the loss at scale `sigma` and the
    /// normal equations.
    fn linearise<S: LocalShape, const N: usize>(
        &mut self,
        model: &Model<S>,
        sigma: f64,
    ) -> (f64, Linearisation<N>) {
        const { assert!(N == Model::<S>::PARAMETERS) };
        let mut row = [0.0; N];
        let mut rhs = SVector::<f64, N>::zeros();
        // The lower triangle of J^T W J, accumulated point after point.
        let mut lower = [[0.0; N]; N];
        let mut loss = 0.0;
        self.residuals.clear();
        for (p, root) in self.points.iter().zip(self.roots.iter_mut()) {
            let r = model.jacobian_row(p, self.cost, &mut row, root);
            self.residuals.push(r);
            let (l, w, curvature) = robust_loss(self.weighting, r, sigma);
            loss += l;
            if w == 0.0 {
                continue;
            }
            let wr = w * r;
            for (a, &j) in row.iter().enumerate() {
                rhs[a] += wr * j;
                let weighted = curvature * j;
                for (slot, &k) in lower[a][..=a].iter_mut().zip(&row) {
                    *slot += weighted * k;
                }
            }
        }
        if let Some(r) = self.floor_residual(model) {
            // d r / d s_i = r / 2 for the log semi-axes s_i (parameters 6, 7, 8).
            loss += 0.5 * r * r;
            for a in 6..9 {
                rhs[a] += 0.5 * r * r;
                for slot in &mut lower[a][6..=a] {
                    *slot += 0.25 * r * r;
                }
            }
        }
        let normal = SMatrix::<f64, N, N>::from_fn(|a, b| lower[a.max(b)][a.min(b)]);
        (loss, Linearisation { normal, rhs })
    }

    /// The residual `sqrt(n mu l1 l2 l3)` of the floor, if there is one.
    fn floor_residual<S: LocalShape>(&self, model: &Model<S>) -> Option<f64> {
        self.floor
            .map(|mu| (self.points.len() as f64 * mu * model.shape.semi_axes().product()).sqrt())
    }

    /// The scale of the current residuals (1 for the plain least squares).
    fn scale(&mut self) -> f64 {
        match self.weighting {
            Weighting::Cauchy | Weighting::Tukey => {
                robust_scale(&self.residuals, &mut self.buffer, self.scale_floor)
            }
            Weighting::Uniform => 1.0,
        }
    }

    fn total_loss<S: LocalShape>(&self, model: &Model<S>, sigma: f64) -> f64 {
        let floor = self.floor_residual(model).map_or(0.0, |r| 0.5 * r * r);
        self.residuals
            .iter()
            .map(|&r| robust_loss(self.weighting, r, sigma).0)
            .sum::<f64>()
            + floor
    }

    /// Levenberg-Marquardt with Marquardt's diagonal scaling from `model`. Each trial step's
    /// pass also linearises at the trial model, which is the next linearisation point when
    /// the step is accepted (most steps): one pass over the points per iteration. The robust
    /// scale is `scale` if given, else estimated from the residuals at `model`; `start` says
    /// how far `model` is from the fit (see [`Start`]).
    fn run<S: LocalShape, const N: usize>(
        &mut self,
        mut model: Model<S>,
        scale: Option<f64>,
        max_iterations: usize,
        start: Start,
    ) -> Model<S> {
        let mut damping = start.damping();
        let mut sigma = match scale {
            Some(sigma) => sigma,
            None => {
                self.residuals.clear();
                self.residuals
                    .extend(self.points.iter().map(|p| model.residual(p, self.cost)));
                self.scale()
            }
        };
        let (mut loss, mut lin) = self.linearise::<S, N>(&model, sigma);
        let mut previous = Vec::with_capacity(self.points.len());
        // (Zero: no ratio before the second step.)
        let mut previous_step = 0.0;
        for _ in 0..max_iterations {
            let normal = lin.normal;
            let gradient = lin.rhs;
            let diagonal_floor = 1e-12 * normal.diagonal().max();
            let mut accepted = None;
            let mut nu = 2.0;
            while damping < 1e12 {
                let mut damped = normal;
                for a in 0..N {
                    damped[(a, a)] += damping * normal[(a, a)].max(diagonal_floor);
                }
                let Some(cholesky) = damped.cholesky() else {
                    damping *= 4.0;
                    continue;
                };

                let step = -cholesky.solve(&gradient);
                let candidate = model.stepped(step.as_slice());
                std::mem::swap(&mut previous, &mut self.residuals);
                let (candidate_loss, candidate_lin) = self.linearise::<S, N>(&candidate, sigma);
                if candidate_loss.is_finite() && candidate_loss < loss {
                    // Nielsen's update: the damping follows the gain ratio, the actual
                    // decrease over the one the quadratic model predicts.
                    let predicted = -gradient.dot(&step) - 0.5 * step.dot(&(normal * step));
                    let gain = (loss - candidate_loss) / predicted.max(f64::MIN_POSITIVE);
                    damping *= (1.0f64 / 3.0).max(1.0 - (2.0 * gain - 1.0).powi(3));
                    damping = damping.max(1e-15);
                    accepted = Some((candidate, candidate_loss, candidate_lin, step.norm()));
                    break;
                }
                std::mem::swap(&mut previous, &mut self.residuals);
                damping *= nu;
                nu *= 2.0;
            }
            let Some((candidate, candidate_loss, candidate_lin, step_norm)) = accepted else {
                break;
            };
            let decrease = (loss - candidate_loss) / loss.max(f64::MIN_POSITIVE);
            model = candidate;
            lin = candidate_lin;
            loss = candidate_loss;
            if self.weighting == Weighting::Cauchy {
                // The scale follows the residuals; the next normal equations keep the
                // weights of the previous scale (iteratively re-weighted, lagged by a step).
                sigma = self.scale();
                loss = self.total_loss(&model, sigma);
            }
            // From a previous fit: the steps still to come, were they to keep shrinking at
            // the ratio of the last two (Gauss-Newton converges linearly where residuals
            // remain). From afar a ratio says nothing: a step can be short by chance.
            let ratio = step_norm / previous_step;
            previous_step = step_norm;
            let remaining = match start {
                Start::FromFit if ratio < 1.0 => step_norm * ratio / (1.0 - ratio),
                _ => f64::INFINITY,
            };
            let short = step_norm.min(remaining) < STOP_STEP;
            if decrease < STOP_DECREASE || (short && damping < STOP_DAMPING) {
                break;
            }
        }
        self.loss = loss;
        model
    }
}

/// Where a least-squares stage starts.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Start {
    /// The PCA or box start, far from the fit: a Gauss-Newton step from it mostly
    /// overshoots, and each rejected step is a pass over the points. Initial damping (relative
    /// to the normal matrix's diagonal) `1e-1`; stops on a short step only.
    Afar,
    /// The fit of a previous stage, which is close: Gauss-Newton steps (damping `1e-6`), and
    /// a stop as soon as the steps still to come, extrapolated from the last two, are short
    /// (one pass over the points fewer on the full stage of a robust fit).
    FromFit,
}

impl Start {
    fn damping(self) -> f64 {
        match self {
            Start::Afar => 1e-1,
            Start::FromFit => 1e-6,
        }
    }
}

/// Stop when an accepted step lowers the loss by less than this fraction...
const STOP_DECREASE: f64 = 1e-8;

/// ... or moves the parameters (metres, radians, log semi-axes) by less than this while the
/// damping is below `STOP_DAMPING` (a nearly Gauss-Newton step: a short damped step says
/// nothing of the distance to the minimum).
const STOP_STEP: f64 = 5e-4;

/// See `STOP_STEP`.
const STOP_DAMPING: f64 = 1e-1;

/// Checks the cloud and returns the PCA initial pose and extents: centroid, covariance
/// eigenvectors (a proper rotation), semi-axes `sqrt(3 sigma_i^2)` (exact for points spread
/// uniformly over an ellipsoid's surface) floored at 1 % of the largest.
fn pca_initialisation(
    points: &[Vector3<f64>],
) -> Result<(Vector3<f64>, Matrix3<f64>, Vector3<f64>)> {
    if points.len() < MIN_POINTS {
        return Err(Error::degenerate(
            "point cloud",
            format!(
                "{} points, a shape fit needs at least {MIN_POINTS}",
                points.len()
            ),
        ));
    }
    if let Some(i) = points.iter().position(|p| !p.iter().all(|v| v.is_finite())) {
        ensure_finite(&format!("point {i}"), points[i].as_slice())?;
    }
    let n = points.len() as f64;
    let centroid = points.iter().sum::<Vector3<f64>>() / n;
    let covariance = points
        .iter()
        .map(|p| (p - centroid) * (p - centroid).transpose())
        .sum::<Matrix3<f64>>()
        / n;
    let eigen = SymmetricEigen::new(covariance);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eigen.eigenvalues[b].total_cmp(&eigen.eigenvalues[a]));
    let values = order.map(|i| eigen.eigenvalues[i].max(0.0));
    let size = centroid.abs().max() + values[0].sqrt();
    if values[0].sqrt() <= 1e-12 * size {
        return Err(Error::degenerate(
            "point cloud",
            "all points coincide: no shape to fit",
        ));
    }
    if values[1].sqrt() <= 1e-9 * values[0].sqrt() {
        return Err(Error::degenerate(
            "point cloud",
            "the points are collinear: no shape to fit",
        ));
    }
    let mut rotation =
        Matrix3::from_columns(&order.map(|i| eigen.eigenvectors.column(i).into_owned()));
    if rotation.determinant() < 0.0 {
        rotation.set_column(2, &-rotation.column(2));
    }
    let largest = (3.0 * values[0]).sqrt();
    let axes = Vector3::from(values.map(|v| (3.0 * v).sqrt().max(0.01 * largest)));
    Ok((centroid, rotation, axes))
}

/// The ellipsoid circumscribing the principal-axes bounding box of `points`: centred on the
/// box, along the covariance's eigenvectors, with semi-axes `sqrt(3)` times the box's
/// half-extents (so it contains the box's corners, hence every point), each at least a
/// quarter of the largest (a partial view shows little of an object's depth).
///
/// A safe, if loose, stand-in for a fit that a partial view left ill-conditioned (two
/// perpendicular faces of a box are fitted as well by an ellipsoid far bigger than the box).
/// Errors as the fits do for too few, non-finite, coincident or collinear points.
pub fn bounding_ellipsoid(points: &[Vector3<f64>]) -> Result<Ellipsoid> {
    let (centroid, rotation, _) = pca_initialisation(points)?;
    let (lo, hi) = points.iter().fold(
        (
            Vector3::repeat(f64::INFINITY),
            Vector3::repeat(f64::NEG_INFINITY),
        ),
        |(lo, hi), p| {
            let q = rotation.tr_mul(&(p - centroid));
            (lo.inf(&q), hi.sup(&q))
        },
    );
    let half = (hi - lo) / 2.0;
    let floor = 0.25 * half.max();
    let center = centroid + rotation * ((hi + lo) / 2.0);
    Ellipsoid::new(center, half.map(|h| 3f64.sqrt() * h.max(floor)), rotation)
}

/// What [`fit_model`] found.
struct Fitted<S> {
    model: Model<S>,
    /// Per point: an inlier?
    inliers: Vec<bool>,
    /// Per point: the residual at `model`.
    residuals: Vec<f64>,
    /// The last stage's loss at `model`.
    loss: f64,
}

/// Runs the stages of the fit (see the module documentation) from `initial`.
fn fit_model<S: LocalShape, const N: usize>(
    points: &[Vector3<f64>],
    initial: Model<S>,
    options: &FitOptions,
) -> Result<Fitted<S>> {
    options.validate()?;
    let extent = initial.shape_extent();
    let scale_floor = 1e-9 * extent;
    let mut stage = Stage {
        points,
        cost: options.cost,
        weighting: Weighting::Uniform,
        scale_floor,
        residuals: Vec::with_capacity(points.len()),
        buffer: Vec::new(),
        roots: vec![f64::NAN; points.len()],
        floor: (options.volume_floor > 0.0).then_some(options.volume_floor),
        loss: f64::INFINITY,
    };
    if !options.robust {
        let model = stage.run::<S, N>(initial, None, options.max_iterations, Start::Afar);
        return bounded_model(model, extent).map(|model| Fitted {
            model,
            inliers: vec![true; points.len()],
            residuals: stage.residuals,
            loss: stage.loss,
        });
    }
    // The soft Cauchy stage brings the PCA start into the basin, the redescending Tukey stage
    // drops the outliers' pull; both first on a strided subset, then Tukey on every point.
    let stride = points.len().div_ceil(COARSE_POINTS);
    let coarse: Vec<Vector3<f64>> = points.iter().step_by(stride).copied().collect();
    let mut coarse_stage = Stage {
        points: &coarse,
        // The geometric cost's basin is narrower: its coarse stages use the radial distance.
        cost: if options.cost == FitCost::Geometric {
            FitCost::Radial
        } else {
            options.cost
        },
        weighting: Weighting::Cauchy,
        residuals: Vec::with_capacity(coarse.len()),
        buffer: Vec::new(),
        roots: vec![f64::NAN; coarse.len()],
        ..stage
    };
    let model = coarse_stage.run::<S, N>(initial, None, options.max_iterations, Start::Afar);
    coarse_stage.weighting = Weighting::Tukey;
    let model = coarse_stage.run::<S, N>(model, None, options.max_iterations, Start::FromFit);
    // The scale of the converged coarse fit serves the full stage (no extra pass; the radial
    // and the geometric residuals have nearly the same scale at a good fit).
    let sigma = coarse_stage.scale();
    stage.weighting = Weighting::Tukey;
    let model = bounded_model(
        stage.run::<S, N>(model, Some(sigma), options.max_iterations, Start::FromFit),
        extent,
    )?;
    let sigma = robust_scale(&stage.residuals, &mut stage.buffer, scale_floor);
    let threshold = options.inlier_threshold * sigma;
    let inliers = stage
        .residuals
        .iter()
        .map(|r| r.abs() <= threshold)
        .collect();
    Ok(Fitted {
        model,
        inliers,
        residuals: stage.residuals,
        loss: stage.loss,
    })
}

/// The exponents the superquadric fit explores: from the box to a little beyond the
/// ellipsoid. The pinched shapes further towards the octahedron (up to the
/// [`EXPONENT_RANGE`](super::superquadric::EXPONENT_RANGE) limit 1.9) are no table-top
/// object, and on partial views they are where the fit ran to.
const FIT_EXPONENTS: [f64; 2] = [0.1, 1.2];

/// Points on which the superquadric fit's starts compete, at most.
const START_POINTS: usize = 60;

/// Iterations of each start at most: enough to show the basin it falls into (on the
/// synthetic and mOSD objects of `swerve reproduce perception` the same winners as with no
/// limit).
const START_ITERATIONS: usize = 20;

/// Points of the coarse (Cauchy) stage at most.
const COARSE_POINTS: usize = 500;

/// A fitted semi-axis longer than this many times the cloud's PCA extent means the points do
/// not bound the shape (e.g. a few points on a cylinder-like patch).
const DIVERGED_AXIS: f64 = 1e3;

/// The model, or an error if the iteration diverged or a semi-axis ran away (`extent`: the
/// largest PCA semi-axis of the cloud).
fn bounded_model<S: LocalShape>(model: Model<S>, extent: f64) -> Result<Model<S>> {
    let longest = model.shape_extent();
    if longest > DIVERGED_AXIS * extent {
        return Err(Error::degenerate(
            "point cloud",
            format!(
                "the points do not bound a shape: a semi-axis grew to {longest:e} m for a cloud of extent {extent:e} m"
            ),
        ));
    }
    let finite = model.center.iter().all(|v| v.is_finite())
        && model.rotation.iter().all(|v| v.is_finite())
        && model.shape_extent().is_finite();
    if !finite {
        return Err(Error::NoConvergence {
            what: "shape fit".into(),
            why: "the parameters became non-finite".into(),
        });
    }
    Ok(model)
}

/// Fits an ellipsoid (eq. 10 with unit exponents) to `points` by minimising the residual of
/// `options.cost` (eq. 11 or the radial distance) with Levenberg-Marquardt from a PCA
/// initialisation; robust to noise, partial views and outliers when `options.robust`.
///
/// Errors: fewer than [`MIN_POINTS`] points, a non-finite coordinate, coincident or collinear
/// points, invalid options, a diverged fit.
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
/// Same errors as [`fit_ellipsoid`], and the geometric cost is refused (a superquadric has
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

impl<S: LocalShape> Model<S> {
    /// Rotation re-orthonormalised by Gram-Schmidt (products of many small rotations drift
    /// by ulps), right-handed by construction.
    fn orthonormal_rotation(&self) -> Matrix3<f64> {
        let first = self.rotation.column(0).normalize();
        let second = self.rotation.column(1);
        let second = (second - first * first.dot(&second)).normalize();
        Matrix3::from_columns(&[first, second, first.cross(&second)])
    }

    /// The largest semi-axis.
    fn shape_extent(&self) -> f64 {
        self.shape.semi_axes().max()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The analytic (ellipsoid) and the difference (superquadric) Jacobian rows agree with
    /// central differences of the residual through `stepped`.
    fn check_jacobian<S: LocalShape>(model: Model<S>, cost: FitCost, tolerance: f64) {
        let n = Model::<S>::PARAMETERS;
        for p in [
            Vector3::new(0.31, -0.12, 0.45),
            Vector3::new(0.05, 0.2, 0.1),
            Vector3::new(0.2, 0.02, 0.33),
        ] {
            let mut row = [0.0; 11];
            let mut root = f64::NAN;
            let r = model.jacobian_row(&p, cost, &mut row[..n], &mut root);
            assert!((r - model.residual(&p, cost)).abs() < 1e-15);
            for k in 0..n {
                let h = 1e-6;
                let mut delta = [0.0; 11];
                delta[k] = h;
                let plus = model.stepped(&delta[..n]).residual(&p, cost);
                delta[k] = -h;
                let minus = model.stepped(&delta[..n]).residual(&p, cost);
                let numeric = (plus - minus) / (2.0 * h);
                assert!(
                    (numeric - row[k]).abs() <= tolerance * (1.0 + numeric.abs()),
                    "{cost:?} parameter {k}: analytic {} numeric {numeric}",
                    row[k]
                );
            }
        }
    }

    fn pose() -> (Vector3<f64>, Matrix3<f64>) {
        (
            Vector3::new(0.2, 0.05, 0.3),
            *Rotation3::from_euler_angles(0.3, -0.5, 0.9).matrix(),
        )
    }

    #[test]
    fn ellipsoid_jacobian_matches_differences() {
        let (center, rotation) = pose();
        let model = Model {
            center,
            rotation,
            shape: EllipsoidShape::new(Vector3::new(0.12f64, 0.08, 0.05).map(f64::ln)),
        };
        check_jacobian(model, FitCost::Radial, 1e-6);
        check_jacobian(model, FitCost::SolinaBajcsy, 1e-6);
        check_jacobian(model, FitCost::Geometric, 1e-6);
    }

    #[test]
    fn superquadric_jacobian_matches_differences() {
        let (center, rotation) = pose();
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
