//! One Levenberg-Marquardt stage of the shape fit (Sec. IV-B, eq. 11 minimised): Marquardt's
//! diagonal scaling, Nielsen's damping update, the normal equations accumulated point after
//! point in fixed-size matrices (at most 11 parameters), each trial pass also linearising
//! at the trial model. Departs from eq. (11)'s plain least squares by the robust weights of
//! [`super::robust`] and the optional volume floor ([`super::FitOptions::volume_floor`]).

use nalgebra::{SMatrix, SVector, Vector3};

use super::FitCost;
use super::model::{LocalShape, Model};
use super::robust::{Weighting, robust_loss, robust_scale};

/// State of one least-squares stage.
pub(super) struct Stage<'a> {
    pub(super) points: &'a [Vector3<f64>],
    pub(super) cost: FitCost,
    pub(super) weighting: Weighting,
    pub(super) scale_floor: f64,
    pub(super) residuals: Vec<f64>,
    pub(super) buffer: Vec<f64>,
    /// Per point: the last exact-distance root, to warm-start the next (geometric cost).
    pub(super) roots: Vec<f64>,
    /// The floor `mu` on the mean squared residual ([`super::FitOptions::volume_floor`]), if any.
    pub(super) floor: Option<f64>,
    /// The loss at the model the last [`Stage::run`] returned.
    pub(super) loss: f64,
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
    pub(super) fn scale(&mut self) -> f64 {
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
    pub(super) fn run<S: LocalShape, const N: usize>(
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
pub(super) enum Start {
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
