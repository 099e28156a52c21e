//! The DMP forcing term (eqs 3-4): normalised Gaussian radial basis functions (RBFs) in the
//! phase `k`, weighted per DoF and learned by locally weighted regression.
//!
//! - **Centres**: `c_i = exp(-alpha_k t_i)`, `t_i = i T / (N - 1)` equally spaced over the
//!   demonstration's duration `T`, i.e. where the canonical system (eq 5, `tau = 1`) is at
//!   those times.
//! - **Widths**: from the spacing of the centres, `h_i = 8 / (c_i - c_{i+1})^2` (the last RBF
//!   takes the previous spacing): half-way between two centres each RBF is at `exp(-2)` of its
//!   peak. (Wider RBFs bias the locally weighted regression: with `4 / spacing^2` the default
//!   demonstration is reproduced with an 18 % larger RMS error.)
//! - **Weights**: locally weighted regression of `f_target` on the regressor `k`, one
//!   independent regression per RBF and DoF:
//!   `w_i = sum_j Psi_i(k_j) k_j f_j / sum_j Psi_i(k_j) k_j^2`.
//!
//! **Evaluation** computes eq (3) exactly up to floating-point rounding, in a form that is
//! robust and fast. For a given `k`, the exponents `L_i = -h_i (k - c_i)^2` are unimodal in
//! `i`: with `q = c_{i+1} / c_i`, `L_i = -8 (k / c_i - 1)^2 / (1 - q)^2` falls off on both
//! sides of `c_i = k`, and the last one, `-8 (k / c_{N-2} - q)^2 / (1 - q)^2`, continues the
//! sequence on either side. So the largest is found by starting at the centre nearest to `k`
//! on a log scale (`c_i = q^i`) and climbing. Every activation is divided by the largest
//! one, `Psi_i / Psi_max = exp(L_i - L_max)`: the common factor cancels between the numerator
//! and the normaliser of eq (3), so the value is unchanged, and the normaliser never
//! underflows when the phase decays far past the last centre. Activations
//! below `exp(-41)` of the largest are left out: together they are below `2^-54` of the
//! normaliser (which is at least 1), under half a unit in the last place. With these widths
//! about five RBFs remain.

use nalgebra::SVector;

use crate::error::{Error, Result};

/// Most RBFs a forcing term may have.
pub const MAX_BASIS: usize = 10_000;

/// Activations below `exp(-ACTIVATION_CUTOFF)` of the largest are left out of eq (3).
const ACTIVATION_CUTOFF: f64 = 41.0;

/// The forcing term `f(k)` of eq (3) for `D` DoF (three by default), sharing one phase.
#[derive(Debug, Clone, PartialEq)]
pub struct ForcingTerm<const D: usize = 3> {
    centres: Vec<f64>,
    widths: Vec<f64>,
    weights: Vec<SVector<f64, D>>,
    /// `1 / ln(c_{i+1} / c_i)`, to find the centre nearest to a phase.
    inv_log_spacing: f64,
}

impl<const D: usize> ForcingTerm<D> {
    /// Learns the weights of `n_basis` RBFs by locally weighted regression of `targets`
    /// sampled at `times` (seconds from the start of the demonstration, increasing, starting at
    /// 0), where the phase is `k_j = exp(-alpha_k times[j])`.
    pub fn learn(
        times: &[f64],
        targets: &[SVector<f64, D>],
        n_basis: usize,
        alpha_k: f64,
    ) -> Result<Self> {
        let duration = times.last().copied().unwrap_or(0.0);
        Self::learn_over(times, targets, duration, n_basis, alpha_k)
    }

    /// As [`ForcingTerm::learn`], with the centres spread over `duration` seconds and
    /// `times` in any order: the samples of several demonstrations of one motion, each on
    /// the same normalised time axis, are regressed together (their weighted average).
    pub fn learn_over(
        times: &[f64],
        targets: &[SVector<f64, D>],
        duration: f64,
        n_basis: usize,
        alpha_k: f64,
    ) -> Result<Self> {
        if times.len() != targets.len() || times.len() < 2 {
            return Err(Error::invalid(
                "forcing-term targets",
                format!(
                    "need at least 2 samples with one target each, got {} times and {} targets",
                    times.len(),
                    targets.len()
                ),
            ));
        }
        if !(2..=MAX_BASIS).contains(&n_basis) {
            return Err(Error::invalid(
                "number of basis functions",
                format!("got {n_basis}, must be in [2, {MAX_BASIS}]"),
            ));
        }
        if !(alpha_k.is_finite() && alpha_k > 0.0) {
            return Err(Error::invalid(
                "canonical-system alpha_k",
                format!("must be finite and > 0, got {alpha_k}"),
            ));
        }
        if !(duration.is_finite() && duration > 0.0) {
            return Err(Error::invalid(
                "forcing-term duration",
                format!("must be finite and > 0, got {duration}"),
            ));
        }
        let centres: Vec<f64> = (0..n_basis)
            .map(|i| (-alpha_k * duration * i as f64 / (n_basis - 1) as f64).exp())
            .collect();
        let widths: Vec<f64> = (0..n_basis)
            .map(|i| {
                let spacing = if i + 1 < n_basis {
                    centres[i] - centres[i + 1]
                } else {
                    centres[i - 1] - centres[i]
                };
                8.0 / (spacing * spacing)
            })
            .collect();
        if widths.iter().any(|h| !h.is_finite()) {
            return Err(Error::degenerate(
                "forcing-term basis",
                format!(
                    "{n_basis} centres over a {duration} s demonstration with alpha_k = \
                     {alpha_k} are too close to give finite widths"
                ),
            ));
        }
        let phases: Vec<f64> = times.iter().map(|&t| (-alpha_k * t).exp()).collect();
        let weights = centres
            .iter()
            .zip(&widths)
            .map(|(&c, &h)| {
                // Each regression is scaled by its largest activation, which cancels in the
                // ratio and keeps the denominator away from underflow for coarse samplings.
                let exponent = |k: f64| -h * (k - c) * (k - c);
                let peak = phases
                    .iter()
                    .map(|&k| exponent(k))
                    .fold(f64::NEG_INFINITY, f64::max);
                let (mut num, mut den) = (SVector::<f64, D>::zeros(), 0.0);
                for (&k, f) in phases.iter().zip(targets) {
                    let psi = (exponent(k) - peak).exp();
                    num += f * (psi * k);
                    den += psi * k * k;
                }
                num / den
            })
            .collect();
        Ok(Self {
            inv_log_spacing: (n_basis - 1) as f64 / (-alpha_k * duration),
            centres,
            widths,
            weights,
        })
    }

    /// Number of basis functions `N`.
    pub fn len(&self) -> usize {
        self.centres.len()
    }

    /// Always false: a forcing term has at least two basis functions.
    pub fn is_empty(&self) -> bool {
        self.centres.is_empty()
    }

    /// The centres `c_i` (phase values).
    pub fn centres(&self) -> &[f64] {
        &self.centres
    }

    /// The widths `h_i`.
    pub fn widths(&self) -> &[f64] {
        &self.widths
    }

    /// The weights `w_i`, one vector (one entry per DoF) per basis function.
    pub fn weights(&self) -> &[SVector<f64, D>] {
        &self.weights
    }

    /// `f(k) = k sum_i w_i Psi_i(k) / sum_i Psi_i(k)` (eqs 3-4), evaluated as described in the
    /// module docs. Does not allocate.
    #[inline]
    pub fn evaluate(&self, k: f64) -> SVector<f64, D> {
        // The centre nearest to k on a log scale (`as` saturates: NaN and negative give 0).
        let guess = (k.ln() * self.inv_log_spacing + 0.5) as usize;
        self.evaluate_near(k, guess).0
    }

    /// [`ForcingTerm::evaluate`] with the search for the largest activation started at index
    /// `start` (for a sequence of phases, the previous one's); returns the index of the
    /// largest activation too.
    #[inline]
    pub fn evaluate_near(&self, k: f64, start: usize) -> (SVector<f64, D>, usize) {
        let exponent = |i: usize| {
            let d = k - self.centres[i];
            -self.widths[i] * d * d
        };
        // L_i is unimodal in i (see the module docs): climb from `start` to the peak...
        let n = self.centres.len();
        let mut lo = start.min(n - 1);
        while lo + 1 < n && exponent(lo + 1) > exponent(lo) {
            lo += 1;
        }
        while lo > 0 && exponent(lo - 1) > exponent(lo) {
            lo -= 1;
        }
        let peak = exponent(lo);
        // ...and widen the window while the activations stay above the cut-off.
        let floor = peak - ACTIVATION_CUTOFF;
        let mut first = lo;
        while first > 0 && exponent(first - 1) > floor {
            first -= 1;
        }
        let mut last = lo;
        while last + 1 < n && exponent(last + 1) > floor {
            last += 1;
        }
        let (mut num, mut den) = (SVector::<f64, D>::zeros(), 0.0);
        for i in first..=last {
            let psi = (exponent(i) - peak).exp();
            num += self.weights[i] * psi;
            den += psi;
        }
        (num * (k / den), lo)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    /// Eq (3) evaluated directly, without the scaling or the cut-off.
    fn textbook(f: &ForcingTerm, k: f64) -> Vector3<f64> {
        let (mut num, mut den) = (Vector3::zeros(), 0.0);
        for ((&c, &h), w) in f.centres().iter().zip(f.widths()).zip(f.weights()) {
            let psi = (-h * (k - c) * (k - c)).exp();
            num += w * psi;
            den += psi;
        }
        num * (k / den)
    }

    fn sample_term() -> ForcingTerm {
        let times: Vec<f64> = (0..200).map(|i| i as f64 * 0.01).collect();
        let targets: Vec<_> = times
            .iter()
            .map(|&t| Vector3::new((3.0 * t).sin() * 40.0, t * t - 2.0, -5.0 * (t - 1.0)))
            .collect();
        ForcingTerm::learn(&times, &targets, 35, 0.5).unwrap()
    }

    #[test]
    fn evaluation_agrees_with_the_textbook_formula() {
        let f = sample_term();
        // Down to just past the last centre, where the textbook normaliser still holds.
        for i in 0..=1000 {
            let k = 1.0 - 0.65 * i as f64 / 1000.0;
            let (fast, slow) = (f.evaluate(k), textbook(&f, k));
            let scale = f.weights().iter().map(|w| w.amax()).fold(0.0, f64::max) * k;
            assert!(
                (fast - slow).amax() <= 1e-14 * scale,
                "k = {k}: {fast:?} vs {slow:?}"
            );
        }
    }

    #[test]
    fn any_starting_index_finds_the_same_value() {
        let f = sample_term();
        for k in [0.99, 0.7, 0.42, 0.05] {
            let reference = f.evaluate(k);
            for start in [0, 7, 20, 34, 1000] {
                let (v, _) = f.evaluate_near(k, start);
                assert_eq!(v, reference, "k = {k}, start = {start}");
            }
        }
    }

    #[test]
    fn evaluation_stays_finite_long_after_the_last_centre() {
        let f = sample_term();
        // The textbook normaliser underflows here (0/0); eq (3) tends to k w_N.
        let k = 1e-4;
        assert!(textbook(&f, k).x.is_nan());
        let v = f.evaluate(k);
        assert!((v - f.weights()[34] * k).norm() < 1e-12 * f.weights()[34].norm());
    }

    #[test]
    fn centres_follow_the_canonical_system() {
        let f = sample_term();
        assert_eq!(f.len(), 35);
        assert_eq!(f.centres()[0], 1.0);
        assert!((f.centres()[34] - (-0.5f64 * 1.99).exp()).abs() < 1e-15);
        let spacing = f.centres()[10] - f.centres()[11];
        assert!((f.widths()[10] * spacing * spacing - 8.0).abs() < 1e-12);
    }

    #[test]
    fn learns_a_constant_target_exactly() {
        // f_target = k w: every local regression returns w.
        let times: Vec<f64> = (0..300).map(|i| i as f64 * 0.01).collect();
        let w = Vector3::new(2.0, -3.0, 0.5);
        let targets: Vec<_> = times.iter().map(|&t| w * (-0.5 * t).exp()).collect();
        let f = ForcingTerm::learn(&times, &targets, 20, 0.5).unwrap();
        for wi in f.weights() {
            assert!((wi - w).norm() < 1e-12);
        }
        assert!((f.evaluate(0.6) - w * 0.6).norm() < 1e-12);
    }

    #[test]
    fn works_for_any_number_of_dof() {
        let times: Vec<f64> = (0..100).map(|i| i as f64 * 0.02).collect();
        let targets: Vec<_> = times
            .iter()
            .map(|&t| nalgebra::Vector1::new(4.0 * (-0.5 * t).exp()))
            .collect();
        let f = ForcingTerm::learn(&times, &targets, 10, 0.5).unwrap();
        assert!((f.evaluate(0.7).x - 4.0 * 0.7).abs() < 1e-12);
    }

    #[test]
    fn rejects_bad_sizes() {
        let t = [0.0, 1.0];
        let v = [Vector3::zeros(); 2];
        assert!(ForcingTerm::learn(&t, &v[..1], 10, 0.5).is_err());
        assert!(ForcingTerm::learn(&t, &v, 1, 0.5).is_err());
        assert!(ForcingTerm::learn(&t, &v, usize::MAX, 0.5).is_err());
        assert!(ForcingTerm::learn(&t, &v, 10, 0.0).is_err());
        // 1000 centres over 1 s at a tiny decay are too close to have finite widths.
        assert!(ForcingTerm::learn(&t, &v, 1000, 1e-300).is_err());
    }
}
