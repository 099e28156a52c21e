//! Training the regressor chains of Sec. IV-C on the sweep dataset: the samples of each
//! recipe, the three networks of a chain by Levenberg-Marquardt, and their NMSE (Table I).
//!
//! **Recipes.** The paper trains on every collision-free rollout ([`Recipe::Paper`]). That
//! inverse problem is ill-posed: many `(alpha, psi, kappa)` give the same clearance on the
//! same section, so the regression can only learn their average, which need not be a good
//! parameter set (the paper's NMSE for `kappa` and `psi` is about 0.25).
//! [`Recipe::ShortestPath`] and [`Recipe::BestConvergence`] make the targets a function of
//! the inputs: per section and clearance bin (`clearance_bin` wide) they keep one rollout,
//! the one with the shortest path or the one that converges best, among those that converge
//! (`convergence <= max_convergence`). For `RC(lambda')` (no clearance input)
//! they keep the same samples, but only those whose clearance lies in `section_band` (the
//! clearance an unconstrained request gets). The input clearance is the rollout's own.
//!
//! **Networks.** Each `Y_i` is `tanh` hidden layers and a logistic output on min-max
//! normalised targets (the paper's bounded output: a prediction never leaves the range of the
//! training targets, so the chain cannot ask for a negative or unseen parameter). Swept
//! parameters on a log grid are regressed in log space. Inputs are min-max mapped to
//! `[-1, 1]`.
//!
//! **Subsets.** The paper's recipe keeps every row, over four million for the full sweep: a
//! chain is built from a seeded random subset of at most `max_samples` of them.
//!
//! **Splits.** A seeded permutation puts 70 % of the samples in the training set and 30 % in
//! the test set; 15 % of all samples (taken from the training set) are the validation set
//! of early stopping. At most `max_fit_rows` training samples (a seeded subset, the same for
//! every epoch) feed Levenberg-Marquardt; NMSE is reported on the whole training and test
//! sets. Each `Y_i` is trained on the true values of the previous targets (the regressor
//! chain of \[17\]).

use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use swerve::decision::model::{ChainModel, Quantity, Regressor, Scale};
use swerve::{Error, Result};

use crate::dataset::Dataset;
use crate::grid::Spacing;
use crate::lm::{LmOptions, LmReport, levenberg_marquardt, mean_squared_error};
use crate::mlp::{Mlp, Regression};

/// How the training samples are chosen from the sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Recipe {
    /// Every collision-free rollout (Sec. V-A).
    Paper,
    /// One rollout per section and clearance bin: the shortest converging path.
    ShortestPath,
    /// One rollout per section and clearance bin: the best convergence (among those that
    /// converge).
    BestConvergence,
}

/// Settings of the training (as the model file records them; a missing field takes its
/// default).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default)]
pub struct TrainOptions {
    /// Hidden layer widths of every `Y_i`.
    pub hidden: Vec<usize>,
    /// Seed of the splits, subsets and initial weights.
    pub seed: u64,
    /// Most training samples fed to Levenberg-Marquardt.
    pub max_fit_rows: usize,
    /// Most samples a chain is built from (a seeded subset of the sweep's rows, for the
    /// paper's recipe, which would otherwise take all of them); the 70/30 split and the NMSE
    /// are on this subset.
    pub max_samples: usize,
    /// Levenberg-Marquardt settings.
    pub lm: LmOptions,
    /// Width of the clearance bins of [`Recipe::ShortestPath`] (m).
    pub clearance_bin: f64,
    /// Largest `|y(end) - g|` a sample of the per-bin recipes may have (m).
    pub max_convergence: f64,
    /// Clearance band `[lo, hi)` of the `RC(lambda')` samples of the per-bin recipes (m).
    pub section_band: (f64, f64),
}

impl Default for TrainOptions {
    fn default() -> Self {
        Self {
            hidden: vec![10, 10],
            seed: 1,
            max_fit_rows: 20_000,
            max_samples: 300_000,
            lm: LmOptions {
                max_epochs: 150,
                ..LmOptions::default()
            },
            clearance_bin: 0.005,
            max_convergence: 0.03,
            section_band: (0.10, 0.15),
        }
    }
}

/// The samples of one chain: descriptor `h` and the three targets.
#[derive(Debug, Clone, Default)]
pub struct Samples {
    /// Descriptor rows: `(lambda'_1, lambda'_2)` or `(lambda'_1, lambda'_2, Delta)`.
    pub h: Vec<Vec<f64>>,
    /// `kappa` targets.
    pub kappa: Vec<f64>,
    /// `psi` targets.
    pub psi: Vec<f64>,
    /// `alpha` targets.
    pub alpha: Vec<f64>,
}

impl Samples {
    fn push(&mut self, ds: &Dataset, row: usize, with_clearance: bool) {
        self.push_as(ds, row, with_clearance.then(|| ds.clearance[row]));
    }

    /// The targets of `row` for the descriptor of its section and `clearance` (if any).
    fn push_as(&mut self, ds: &Dataset, row: usize, clearance: Option<f64>) {
        let mut h = vec![ds.lambda1[row], ds.lambda2[row]];
        h.extend(clearance);
        self.h.push(h);
        self.kappa.push(ds.kappa[row]);
        self.psi.push(ds.psi[row]);
        self.alpha.push(ds.alpha[row]);
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.h.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.h.is_empty()
    }
}

/// The samples of `recipe` for `RC(lambda', Delta)` (`with_clearance`) or `RC(lambda')`.
pub fn samples(
    ds: &Dataset,
    recipe: Recipe,
    with_clearance: bool,
    options: &TrainOptions,
) -> Samples {
    let mut out = Samples::default();
    match recipe {
        Recipe::Paper => {
            let mut rows: Vec<usize> = (0..ds.len()).collect();
            if rows.len() > options.max_samples {
                rows.shuffle(&mut ChaCha8Rng::seed_from_u64(options.seed));
                rows.truncate(options.max_samples);
                rows.sort_unstable();
            }
            rows.into_iter()
                .for_each(|r| out.push(ds, r, with_clearance));
        }
        Recipe::ShortestPath | Recipe::BestConvergence => {
            // key: (ellipse, clearance bin) -> the chosen row
            let mut best: std::collections::BTreeMap<(u32, i64), usize> = Default::default();
            let better = |r: usize, than: usize| match recipe {
                Recipe::ShortestPath => ds.path_length[r] < ds.path_length[than],
                _ => ds.convergence[r] < ds.convergence[than],
            };
            for r in 0..ds.len() {
                // Both keep only rollouts that converge: a bin whose best rollout ends far
                // from the goal (a clearance the section's start and goal leave no room for,
                // e.g. Delta = 0.25 m with the start 0.26 m from the ellipse) gets no sample,
                // so the chain answers such a request with the parameters of the nearest
                // feasible clearance instead of a detour that never reaches the goal.
                if ds.convergence[r] > options.max_convergence {
                    continue;
                }
                let in_band =
                    (options.section_band.0..options.section_band.1).contains(&ds.clearance[r]);
                if !with_clearance && !in_band {
                    continue;
                }
                let bin = (ds.clearance[r] / options.clearance_bin).floor() as i64;
                let entry = best.entry((ds.ellipse[r], bin)).or_insert(r);
                if better(r, *entry) {
                    *entry = r;
                }
            }
            best.values().for_each(|&r| out.push(ds, r, with_clearance));
            if with_clearance {
                // Saturation: a request above the largest clearance a converging rollout of
                // the section reaches gets that rollout's parameters (one sample per bin up
                // to the sweep's largest clearance), so the chain answers it with the nearest
                // feasible clearance rather than extrapolating.
                let top_bin = (0..ds.len())
                    .map(|r| (ds.clearance[r] / options.clearance_bin).floor() as i64)
                    .max()
                    .unwrap_or(0);
                let mut highest: std::collections::BTreeMap<u32, (i64, usize)> = Default::default();
                for (&(ellipse, bin), &r) in &best {
                    highest.insert(ellipse, (bin, r));
                }
                for &(bin, r) in highest.values() {
                    for b in bin + 1..=top_bin {
                        out.push_as(ds, r, Some((b as f64 + 0.5) * options.clearance_bin));
                    }
                }
            }
        }
    }
    out
}

/// Train and test NMSE of one target.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Nmse {
    /// On the training set.
    pub train: f64,
    /// On the test set.
    pub test: f64,
}

/// A trained chain with its figures.
#[derive(Debug, Clone)]
pub struct TrainedChain {
    /// The chain, ready for a model file.
    pub model: ChainModel,
    /// NMSE of `(kappa, psi, alpha)` (Table I), on the normalised (log for log-swept
    /// parameters) targets.
    pub nmse: [Nmse; 3],
    /// The Levenberg-Marquardt run of each network.
    pub reports: [LmReport; 3],
    /// Number of samples.
    pub samples: usize,
}

fn to3<T>(v: Vec<T>) -> Result<[T; 3]> {
    v.try_into()
        .map_err(|_| Error::invalid("regressor chain", "three regressors expected"))
}

fn quantity(name: &str, scale: Scale, values: &[f64]) -> Result<Quantity> {
    let (min, max) = values
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    if min.partial_cmp(&max) != Some(std::cmp::Ordering::Less) {
        return Err(Error::degenerate(
            format!("training data for `{name}`"),
            format!("needs at least two distinct values, got range [{min}, {max}]"),
        ));
    }
    Ok(Quantity {
        name: name.to_string(),
        scale,
        min,
        max,
    })
}

fn variance(values: impl Iterator<Item = f64> + Clone) -> f64 {
    let n = values.clone().count() as f64;
    let mean = values.clone().sum::<f64>() / n;
    values.map(|v| (v - mean).powi(2)).sum::<f64>() / n
}

/// The training and test sets of `n` samples (indices) under `seed`: a seeded permutation,
/// its first 70 % for training (the validation set of early stopping is taken from them),
/// the rest for testing. [`train_chain`] and [`chain_nmse`] split alike.
pub fn split(n: usize, seed: u64) -> (Vec<usize>, Vec<usize>) {
    let mut order: Vec<usize> = (0..n).collect();
    order.shuffle(&mut ChaCha8Rng::seed_from_u64(seed));
    let test = order.split_off((n * 7).div_ceil(10));
    (order, test)
}

/// Table I recomputed for a stored chain: the NMSE of each regressor of `model` on the
/// training and test sets ([`split`] under `seed`) of `samples`, each `Y_i` given the true
/// values of the previous targets, as in training; on the normalised targets (log scale for
/// log-swept parameters), as [`train_chain`] reports them.
///
/// Errors: fewer than 10 samples, or descriptors of a length the chain does not take.
pub fn chain_nmse(model: &ChainModel, samples: &Samples, seed: u64) -> Result<[Nmse; 3]> {
    let n = samples.len();
    if n < 10 {
        return Err(Error::degenerate(
            "samples",
            format!("{n} samples; an NMSE needs at least 10"),
        ));
    }
    let (train, test) = split(n, seed);
    let regressors = [&model.kappa, &model.psi, &model.alpha];
    let targets = [&samples.kappa, &samples.psi, &samples.alpha];
    let mut nmse = Vec::with_capacity(3);
    for (k, regressor) in regressors.into_iter().enumerate() {
        let inputs = samples.h[0].len() + k;
        if regressor.inputs.len() != inputs || samples.h.iter().any(|h| h.len() + k != inputs) {
            return Err(Error::invalid(
                "samples",
                format!(
                    "the regressor of `{}` takes {} inputs, the samples give {inputs}",
                    regressor.target.name,
                    regressor.inputs.len()
                ),
            ));
        }
        let normalisers: Vec<_> = regressor.inputs.iter().map(|q| q.normaliser()).collect();
        let out = regressor.target.normaliser();
        let mut x = vec![0.0; inputs];
        let (errors, normalised): (Vec<f64>, Vec<f64>) = (0..n)
            .map(|i| {
                let values = samples.h[i]
                    .iter()
                    .copied()
                    .chain(targets[..k].iter().map(|t| t[i]));
                for ((slot, v), q) in x.iter_mut().zip(values).zip(&normalisers) {
                    *slot = q.input(v).0;
                }
                let t = out.target(targets[k][i]);
                (regressor.network.forward(&x) - t, t)
            })
            .unzip();
        let nmse_of = |set: &[usize]| {
            let mse = set.iter().map(|&i| errors[i] * errors[i]).sum::<f64>() / set.len() as f64;
            mse / variance(set.iter().map(|&i| normalised[i]))
        };
        nmse.push(Nmse {
            train: nmse_of(&train),
            test: nmse_of(&test),
        });
    }
    to3(nmse)
}

/// Trains one chain on `samples`; `h_names` names the descriptor, `scales` gives the scale
/// of `(kappa, psi, alpha)` (from the grid's spacing).
pub fn train_chain(
    samples: &Samples,
    h_names: &[&str],
    spacing: [Spacing; 3],
    options: &TrainOptions,
) -> Result<TrainedChain> {
    let n = samples.len();
    if n < 10 {
        return Err(Error::degenerate(
            "training samples",
            format!("{n} samples; a chain needs at least 10"),
        ));
    }
    let scale = |s: Spacing| match s {
        Spacing::Log => Scale::Log,
        Spacing::Linear => Scale::Linear,
    };
    let mut inputs = h_names
        .iter()
        .enumerate()
        .map(|(k, name)| {
            let column: Vec<f64> = samples.h.iter().map(|h| h[k]).collect();
            quantity(name, Scale::Linear, &column)
        })
        .collect::<Result<Vec<_>>>()?;
    let mut columns: Vec<Vec<f64>> = (0..h_names.len())
        .map(|k| samples.h.iter().map(|h| h[k]).collect())
        .collect();
    let targets = [
        ("kappa", &samples.kappa, scale(spacing[2])),
        ("psi", &samples.psi, scale(spacing[1])),
        ("alpha", &samples.alpha, scale(spacing[0])),
    ];
    let rows = Rows::new(n, options);
    let mut regressors = Vec::with_capacity(3);
    let mut nmse = Vec::with_capacity(3);
    let mut reports = Vec::with_capacity(3);
    for (k, (name, values, sc)) in targets.into_iter().enumerate() {
        let target = quantity(name, sc, values)?;
        let link = Link {
            index: k,
            inputs: &inputs,
            columns: &columns,
            target: &target,
            values,
        };
        let (regressor, error, report) = link.train(&rows, options)?;
        regressors.push(regressor);
        nmse.push(error);
        reports.push(report);
        inputs.push(target);
        columns.push(values.clone());
    }
    let [kappa, psi, alpha] = to3(regressors)?;
    Ok(TrainedChain {
        model: ChainModel { kappa, psi, alpha },
        nmse: to3(nmse)?,
        reports: to3(reports)?,
        samples: n,
    })
}

/// The rows of a chain's samples (see the module documentation's splits): the training and
/// test sets, and the training set's rows that feed Levenberg-Marquardt and that validate.
struct Rows {
    /// The training set.
    train: Vec<usize>,
    /// The test set.
    test: Vec<usize>,
    /// The validation rows of early stopping.
    validation: Vec<usize>,
    /// The rows Levenberg-Marquardt fits.
    fit: Vec<usize>,
}

impl Rows {
    /// The seeded split of `n` samples, capped by `options.max_fit_rows`.
    fn new(n: usize, options: &TrainOptions) -> Self {
        let (train, test) = split(n, options.seed);
        let n_val = (n * 15) / 100;
        let (validation, fit) = train.split_at(n_val.min(train.len() / 2));
        let fit = fit[..fit.len().min(options.max_fit_rows)].to_vec();
        let validation = validation[..validation.len().min(options.max_fit_rows / 4)].to_vec();
        Self {
            train,
            test,
            validation,
            fit,
        }
    }
}

/// One network of a chain: target `index` (0 `kappa`, 1 `psi`, 2 `alpha`) from `inputs`
/// (the descriptor then the earlier targets), their values by sample in `columns`.
struct Link<'a> {
    /// Which target.
    index: usize,
    /// The inputs' quantities.
    inputs: &'a [Quantity],
    /// The inputs' values, one column per input.
    columns: &'a [Vec<f64>],
    /// The target's quantity.
    target: &'a Quantity,
    /// The target's values.
    values: &'a [f64],
}

impl Link<'_> {
    /// Trains the network on `rows` (seeded by `options.seed` and the target's index): the
    /// regressor, its NMSE on the training and test sets, the Levenberg-Marquardt run.
    fn train(&self, rows: &Rows, options: &TrainOptions) -> Result<(Regressor, Nmse, LmReport)> {
        let n = self.values.len();
        let d = self.inputs.len();
        let normalisers: Vec<_> = self.inputs.iter().map(|q| q.normaliser()).collect();
        let mut x = Vec::with_capacity(n * d);
        for i in 0..n {
            for (q, column) in normalisers.iter().zip(self.columns) {
                x.push(q.input(column[i]).0);
            }
        }
        let out = self.target.normaliser();
        let t: Vec<f64> = self.values.iter().map(|&v| out.target(v)).collect();
        let mlp = Mlp::new(d, &options.hidden)?;
        let mut rng = ChaCha8Rng::seed_from_u64(options.seed.wrapping_add(1 + self.index as u64));
        let problem = Regression {
            mlp: &mlp,
            inputs: &x,
            targets: &t,
        };
        let (p, report) = levenberg_marquardt(
            &problem,
            mlp.initial_parameters(&mut rng),
            &rows.fit,
            &rows.validation,
            &options.lm,
        );
        let nmse_of = |set: &[usize]| {
            mean_squared_error(&problem, &p, set) / variance(set.iter().map(|&i| t[i]))
        };
        let nmse = Nmse {
            train: nmse_of(&rows.train),
            test: nmse_of(&rows.test),
        };
        let regressor = Regressor {
            inputs: self.inputs.to_vec(),
            target: self.target.clone(),
            network: mlp.to_network(&p),
        };
        Ok((regressor, nmse, report))
    }
}
