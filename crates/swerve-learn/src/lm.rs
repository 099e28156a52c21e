//! Levenberg-Marquardt for least squares over many samples (the training of Sec. IV-C, after
//! MATLAB's `trainlm`).
//!
//! Each epoch accumulates the Gauss-Newton system `J^T J` and the gradient `J^T e` over the
//! samples in fixed chunks: a chunk's Jacobian rows come from per-sample backpropagation, its
//! contribution is a dense product, and chunks are summed in their fixed order, a bounded
//! number at a time. So memory does not grow with the number of samples, and the sums (hence
//! the trained weights) are the same bytes for any number of threads. The step solves
//! `(J^T J + mu I) delta = -J^T e` by Cholesky; `mu` shrinks by `mu_dec` after a step that
//! lowers the training error and grows by `mu_inc` until one does (trainlm's rule). Training
//! stops after `max_epochs`, when `mu` exceeds `mu_max`, when the gradient vanishes, or when
//! the validation error has not improved for `max_fail` epochs (early stopping); the
//! parameters with the best validation error are returned.

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

/// A sum-of-squares problem `sum_i r_i(p)^2` over indexed samples.
pub trait LeastSquares: Sync {
    /// Number of parameters.
    fn n_params(&self) -> usize;
    /// Per-thread work buffers.
    type Scratch;
    /// Fresh work buffers.
    fn scratch(&self) -> Self::Scratch;
    /// Residual of sample `i` at `p`.
    fn residual(&self, p: &[f64], i: usize, s: &mut Self::Scratch) -> f64;
    /// Residual of sample `i` at `p` and its gradient `d r_i / d p` (a Jacobian row).
    fn residual_gradient(&self, p: &[f64], i: usize, row: &mut [f64], s: &mut Self::Scratch)
    -> f64;
}

/// Settings of [`levenberg_marquardt`] (defaults: trainlm's).
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct LmOptions {
    /// Maximum number of epochs (Jacobian evaluations).
    pub max_epochs: usize,
    /// Initial damping.
    pub mu: f64,
    /// Damping factor after a successful step.
    pub mu_dec: f64,
    /// Damping factor after a failed step.
    pub mu_inc: f64,
    /// Give up when the damping exceeds this.
    pub mu_max: f64,
    /// Early stopping: epochs without a better validation error.
    pub max_fail: usize,
    /// Stop when the gradient's largest component is below this.
    pub min_gradient: f64,
}

impl Default for LmOptions {
    fn default() -> Self {
        Self {
            max_epochs: 1000,
            mu: 1e-3,
            mu_dec: 0.1,
            mu_inc: 10.0,
            mu_max: 1e10,
            max_fail: 6,
            min_gradient: 1e-12,
        }
    }
}

/// Why training stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// `max_epochs` reached.
    MaxEpochs,
    /// The damping exceeded `mu_max` (no step lowers the error any more).
    MaxMu,
    /// The gradient vanished.
    MinGradient,
    /// The validation error stopped improving.
    ValidationStop,
}

/// The outcome of a training run.
#[derive(Debug, Clone, serde::Serialize)]
pub struct LmReport {
    /// Epochs run.
    pub epochs: usize,
    /// Why it stopped.
    pub stop: StopReason,
    /// Training mean squared error of the returned parameters.
    pub train_mse: f64,
    /// Validation mean squared error of the returned parameters (training error if there is no
    /// validation set).
    pub validation_mse: f64,
}

/// Samples per chunk of the accumulation.
const CHUNK: usize = 256;
/// Chunks accumulated at once (bounds the memory whatever the dataset size).
const GROUP: usize = 16;

/// Mean squared residual over `samples`, summed chunk by chunk in order.
pub fn mean_squared_error<P: LeastSquares>(problem: &P, p: &[f64], samples: &[usize]) -> f64 {
    if samples.is_empty() {
        return 0.0;
    }
    let partial: Vec<f64> = samples
        .par_chunks(CHUNK)
        .map(|chunk| {
            let mut s = problem.scratch();
            chunk
                .iter()
                .map(|&i| problem.residual(p, i, &mut s).powi(2))
                .sum::<f64>()
        })
        .collect();
    partial.iter().sum::<f64>() / samples.len() as f64
}

/// `(J^T J, J^T e, sum e^2)` over `samples`.
pub fn normal_equations<P: LeastSquares>(
    problem: &P,
    p: &[f64],
    samples: &[usize],
) -> (DMatrix<f64>, DVector<f64>, f64) {
    let n = problem.n_params();
    let mut jtj = DMatrix::zeros(n, n);
    let mut jte = DVector::zeros(n);
    let mut sse = 0.0;
    for group in samples.chunks(CHUNK * GROUP) {
        let parts: Vec<(DMatrix<f64>, DVector<f64>, f64)> = group
            .par_chunks(CHUNK)
            .map(|chunk| {
                let mut s = problem.scratch();
                // column k = gradient of sample k: J^T, filled column by column (contiguous)
                let mut jt = DMatrix::zeros(n, chunk.len());
                let mut e = DVector::zeros(chunk.len());
                for (k, &i) in chunk.iter().enumerate() {
                    let mut col = jt.column_mut(k);
                    let row = col.as_mut_slice();
                    e[k] = problem.residual_gradient(p, i, row, &mut s);
                }
                let jtj = &jt * jt.transpose();
                let jte = &jt * &e;
                (jtj, jte, e.norm_squared())
            })
            .collect();
        for (a, b, c) in parts {
            jtj += a;
            jte += b;
            sse += c;
        }
    }
    (jtj, jte, sse)
}

/// Minimises `sum_i r_i(p)^2` over `train` from `p`, with early stopping on `validation`
/// (may be empty). Returns the parameters with the best validation error.
pub fn levenberg_marquardt<P: LeastSquares>(
    problem: &P,
    mut p: Vec<f64>,
    train: &[usize],
    validation: &[usize],
    options: &LmOptions,
) -> (Vec<f64>, LmReport) {
    let n = problem.n_params();
    let mut mu = options.mu;
    let validate = |q: &[f64]| {
        if validation.is_empty() {
            mean_squared_error(problem, q, train)
        } else {
            mean_squared_error(problem, q, validation)
        }
    };
    let mut best = (p.clone(), validate(&p));
    let mut fails = 0;
    let mut epochs = 0;
    let stop = loop {
        if epochs == options.max_epochs {
            break StopReason::MaxEpochs;
        }
        let (jtj, jte, sse) = normal_equations(problem, &p, train);
        epochs += 1;
        if jte.amax() < options.min_gradient {
            break StopReason::MinGradient;
        }
        let mut improved = false;
        while mu <= options.mu_max {
            let mut a = jtj.clone();
            for k in 0..n {
                a[(k, k)] += mu;
            }
            if let Some(chol) = a.cholesky() {
                let delta = chol.solve(&jte);
                let q: Vec<f64> = p.iter().zip(delta.iter()).map(|(x, d)| x - d).collect();
                let sse_q = mean_squared_error(problem, &q, train) * train.len() as f64;
                if sse_q < sse {
                    p = q;
                    mu *= options.mu_dec;
                    improved = true;
                    break;
                }
            }
            mu *= options.mu_inc;
        }
        if !improved {
            break StopReason::MaxMu;
        }
        let v = validate(&p);
        if v < best.1 {
            best = (p.clone(), v);
            fails = 0;
        } else {
            fails += 1;
            if !validation.is_empty() && fails >= options.max_fail {
                break StopReason::ValidationStop;
            }
        }
    };
    let (p, validation_mse) = best;
    let train_mse = mean_squared_error(problem, &p, train);
    (
        p,
        LmReport {
            epochs,
            stop,
            train_mse,
            validation_mse,
        },
    )
}
