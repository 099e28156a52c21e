//! Levenberg-Marquardt on a synthetic regression with a known solution, against plain
//! gradient descent on the same budget.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use swerve_learn::lm::{
    LmOptions, StopReason, levenberg_marquardt, mean_squared_error, normal_equations,
};
use swerve_learn::mlp::{Mlp, Regression};

/// Fit `u(x) = 0.1 + 0.8 sin(x)` on `[0, pi]` (inside the logistic output's range), input
/// mapped to `[-1, 1]`: the training's own least-squares problem ([`Regression`]).
struct Sine {
    mlp: Mlp,
    x: Vec<f64>,
    t: Vec<f64>,
}

impl Sine {
    fn new(n: usize) -> Self {
        let xs: Vec<f64> = (0..n)
            .map(|i| std::f64::consts::PI * i as f64 / (n - 1) as f64)
            .collect();
        Self {
            mlp: Mlp::new(1, &[6, 6]).unwrap(),
            x: xs
                .iter()
                .map(|x| 2.0 * x / std::f64::consts::PI - 1.0)
                .collect(),
            t: xs.iter().map(|x| 0.1 + 0.8 * x.sin()).collect(),
        }
    }

    fn problem(&self) -> Regression<'_> {
        Regression {
            mlp: &self.mlp,
            inputs: &self.x,
            targets: &self.t,
        }
    }

    fn nmse(&self, p: &[f64], samples: &[usize]) -> f64 {
        let mean = self.t.iter().sum::<f64>() / self.t.len() as f64;
        let var = self.t.iter().map(|t| (t - mean).powi(2)).sum::<f64>() / self.t.len() as f64;
        mean_squared_error(&self.problem(), p, samples) / var
    }
}

#[test]
fn lm_fits_a_sine_and_beats_gradient_descent() {
    let sine = Sine::new(200);
    let problem = sine.problem();
    let all: Vec<usize> = (0..200).collect();
    let start = sine
        .mlp
        .initial_parameters(&mut ChaCha8Rng::seed_from_u64(5));
    let budget = 200;
    let options = LmOptions {
        max_epochs: budget,
        min_gradient: 0.0,
        ..LmOptions::default()
    };
    let (p, report) = levenberg_marquardt(&problem, start.clone(), &all, &[], &options);
    let nmse_lm = sine.nmse(&p, &all);
    assert!(nmse_lm < 1e-6, "LM NMSE {nmse_lm:e} ({report:?})");
    assert!(report.epochs <= budget);

    // plain gradient descent, one full gradient per epoch, best of several step sizes
    let nmse_gd = [0.1, 0.3, 1.0, 3.0]
        .iter()
        .map(|&rate| {
            let mut q = start.clone();
            for _ in 0..budget {
                let (_, jte, _) = normal_equations(&problem, &q, &all);
                for (v, g) in q.iter_mut().zip(jte.iter()) {
                    *v -= rate * g / all.len() as f64;
                }
            }
            sine.nmse(&q, &all)
        })
        .filter(|v| v.is_finite())
        .fold(f64::INFINITY, f64::min);
    println!("sine fit, {budget} epochs: LM NMSE {nmse_lm:e}, gradient descent NMSE {nmse_gd:e}");
    assert!(
        nmse_lm * 1e3 < nmse_gd,
        "LM {nmse_lm:e} should beat gradient descent {nmse_gd:e} by far"
    );
}

#[test]
fn early_stopping_returns_the_best_validation_parameters_and_is_thread_independent() {
    let sine = Sine::new(120);
    let problem = sine.problem();
    let train: Vec<usize> = (0..120).filter(|i| i % 4 != 0).collect();
    let validation: Vec<usize> = (0..120).filter(|i| i % 4 == 0).collect();
    let start = sine
        .mlp
        .initial_parameters(&mut ChaCha8Rng::seed_from_u64(9));
    let options = LmOptions {
        max_epochs: 60,
        ..LmOptions::default()
    };
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| levenberg_marquardt(&problem, start.clone(), &train, &validation, &options))
    };
    let (p1, r1) = run(1);
    let (p2, _) = run(2);
    assert_eq!(p1, p2, "weights must not depend on the thread count");
    assert!((mean_squared_error(&problem, &p1, &validation) - r1.validation_mse).abs() < 1e-18);
    assert!(matches!(
        r1.stop,
        StopReason::MaxEpochs
            | StopReason::ValidationStop
            | StopReason::MaxMu
            | StopReason::MinGradient
    ));
    assert!(sine.nmse(&p1, &validation) < 1e-3);
}
