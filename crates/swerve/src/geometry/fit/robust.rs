//! Robust weights of the shape fit (Sec. IV-B; eq. 11 is plain least squares, which one
//! outlier in a depth scan drags): the Cauchy and Tukey biweight losses at the scale
//! `1.4826 MAD` of the residuals. The normal equations weigh each point by the loss's
//! curvature `rho''` (clamped at zero), not by the re-weighting `rho' / r`, which
//! overestimates it and shortens every step.

use super::COARSE_POINTS;

/// How the least squares weights the points.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) enum Weighting {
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
pub(super) fn robust_scale(residuals: &[f64], buffer: &mut Vec<f64>, floor: f64) -> f64 {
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
pub(super) fn robust_loss(weighting: Weighting, r: f64, sigma: f64) -> (f64, f64, f64) {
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
