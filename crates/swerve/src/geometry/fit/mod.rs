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
//!
//! One file per concern, so that a new shape is a new file implementing
//! `model::LocalShape`: `ellipsoid` and `superquadric` (the shapes and their public
//! fits), `model` (a shape with a pose), `robust` (the weights), `lm` (one Levenberg-Marquardt
//! stage), `start` (the PCA start and the cloud's checks); the stages' sequence is here.

mod ellipsoid;
mod lm;
mod model;
mod robust;
mod start;
mod superquadric;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

pub use ellipsoid::fit_ellipsoid;
pub use start::bounding_ellipsoid;
pub use superquadric::{fit_superquadric, fit_superquadric_from};

use self::lm::{Stage, Start};
use self::model::{LocalShape, Model};
use self::robust::{Weighting, robust_scale};
use crate::error::{Error, Result};
use crate::geometry::ellipsoid::Ellipsoid;
use crate::geometry::superquadric::Superquadric;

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
#[non_exhaustive]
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
#[non_exhaustive]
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
#[non_exhaustive]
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
