//! Table I: the NMSE of every target of `RC(lambda')` and `RC(lambda', Delta)` on the training
//! and test sets, as the model file records them (`training` of the model file, written by
//! `swerve train`), beside the paper's.
//!
//! The model file keeps, per training recipe, `rc_section` and `rc_section_clearance`, each
//! with `nmse.{kappa, psi, alpha}.{train, test}`; the recipe named by `chosen_recipe` is the
//! one shipped. (`Y1` predicts `kappa`, `Y2` `psi`, `Y3` `alpha`.) With the sweep the model
//! was trained on (`--dataset`), the table is also recomputed: the shipped recipe's samples
//! rebuilt from the sweep with the recorded options, the same seeded split, and the stored
//! networks evaluated on it ([`chain_nmse`]).

use std::path::Path;

use serde_json::Value;
use swerve::decision::model::ModelFile;
use swerve_learn::dataset::Dataset;
use swerve_learn::train::{Recipe, TrainOptions, chain_nmse, samples};

use super::{Context, Experiment, Outcome};
use crate::error::{Error, Result};
use crate::report::Table;

/// The paper's Table I: per chain (`RC(lambda')`, `RC(lambda', Delta)`), `(train, test)` of
/// `Y1`, `Y2`, `Y3`.
pub const PAPER_TABLE1: [[(f64, f64); 3]; 2] = [
    [(0.539, 0.543), (0.802, 0.802), (0.893, 0.897)],
    [(0.251, 0.253), (0.244, 0.243), (1.6e-4, 1.7e-4)],
];

/// The targets in chain order.
const TARGETS: [&str; 3] = ["kappa", "psi", "alpha"];

/// Per chain (`RC(lambda')`, `RC(lambda', Delta)`), `(train, test)` NMSE of `Y1..Y3`, read
/// from the model file's training record.
pub fn recorded_nmse(model: &ModelFile) -> Result<[[(f64, f64); 3]; 2]> {
    let training = &model.training;
    let chosen = training.get("chosen_recipe");
    let record = match (training.get("recipes").and_then(Value::as_array), chosen) {
        (Some(recipes), Some(c)) => recipes
            .iter()
            .find(|r| r.get("recipe") == Some(c))
            .ok_or_else(|| missing(&format!("training.recipes[recipe = {c}]")))?,
        _ => training,
    };
    let mut out = [[(0.0, 0.0); 3]; 2];
    for (k, chain) in ["rc_section", "rc_section_clearance"]
        .into_iter()
        .enumerate()
    {
        for (i, target) in TARGETS.into_iter().enumerate() {
            let get = |set: &str| {
                record
                    .get(chain)
                    .and_then(|c| c.get("nmse"))
                    .and_then(|n| n.get(target))
                    .and_then(|t| t.get(set))
                    .and_then(Value::as_f64)
                    .ok_or_else(|| missing(&format!("{chain}.nmse.{target}.{set}")))
            };
            out[k][i] = (get("train")?, get("test")?);
        }
    }
    Ok(out)
}

/// [`recorded_nmse`] recomputed from the merged sweep in `dir` (see the module docs).
pub fn recomputed_nmse(model: &ModelFile, dir: &Path) -> Result<[[(f64, f64); 3]; 2]> {
    let training = &model.training;
    let field = |key: &str| training.get(key).cloned().ok_or_else(|| missing(key));
    let recipe: Recipe = serde_json::from_value(field("chosen_recipe")?)
        .map_err(|e| Error::Experiment(format!("the model file's `chosen_recipe`: {e}")))?;
    let options: TrainOptions = serde_json::from_value(field("options")?)
        .map_err(|e| Error::Experiment(format!("the model file's training `options`: {e}")))?;
    let ds = Dataset::load(dir)?;
    let mut out = [[(0.0, 0.0); 3]; 2];
    for (k, (chain, with_clearance)) in [(&model.section, false), (&model.section_clearance, true)]
        .into_iter()
        .enumerate()
    {
        let nmse = chain_nmse(
            chain,
            &samples(&ds, recipe, with_clearance, &options),
            options.seed,
        )?;
        for (slot, n) in out[k].iter_mut().zip(nmse) {
            *slot = (n.train, n.test);
        }
    }
    Ok(out)
}

fn missing(key: &str) -> Error {
    Error::Experiment(format!(
        "the model file's training record has no `{key}`: was it written by `swerve train`?"
    ))
}

/// Runs Table I.
pub fn run(ctx: &Context) -> Result<Outcome> {
    let mut out = Outcome::new(Experiment::Table1);
    let model = ctx.model.ok_or_else(|| {
        Error::Experiment("Table I needs the model file of the regressor chains".into())
    })?;
    let ours = recorded_nmse(model)?;
    let recomputed = ctx
        .dataset
        .as_deref()
        .map(|dir| recomputed_nmse(model, dir))
        .transpose()?;
    let t = nmse_table(&ours, recomputed.as_ref());
    out.table(ctx, "table1", t)?;
    // The paper's two findings: the clearance input lowers the error of every target, and
    // the test error is no worse than the training error.
    let lower = (0..3).all(|i| ours[1][i].1 < ours[0][i].1);
    out.check(
        "RC(lambda', Delta) predicts every target better than RC(lambda') (test NMSE)",
        (0..3)
            .map(|i| {
                format!(
                    "{}: {} vs {}",
                    TARGETS[i],
                    fmt_nmse(ours[1][i].1),
                    fmt_nmse(ours[0][i].1)
                )
            })
            .collect::<Vec<_>>()
            .join("; "),
        lower,
    );
    let generalises = ours
        .iter()
        .flatten()
        .all(|&(train, test)| test <= 1.1 * train + 1e-6);
    out.check(
        "test NMSE within 10 % of training NMSE (paper: no deterioration)",
        if generalises { "yes" } else { "no" },
        generalises,
    );
    out.notes.push(
        "NMSE as recorded in the model file by `swerve train` (normalised targets, log scale for log-swept parameters); `swerve reproduce table1 --dataset DIR` also recomputes it from the sweep the model was trained on (`swerve sweep --out DIR`).".into(),
    );
    if let Some(r) = &recomputed {
        let same = r.iter().flatten().zip(ours.iter().flatten()).all(|(a, b)| {
            (a.0 - b.0).abs() <= 1e-6 * b.0.abs().max(1e-9)
                && (a.1 - b.1).abs() <= 1e-6 * b.1.abs().max(1e-9)
        });
        out.check(
            "NMSE recomputed from the sweep equals the recorded one",
            if same { "yes" } else { "no" },
            same,
        );
    }
    Ok(out)
}

/// An NMSE as Table I prints it.
fn fmt_nmse(v: f64) -> String {
    if v != 0.0 && v.abs() < 0.01 {
        format!("{v:.2e}")
    } else {
        format!("{v:.3}")
    }
}

/// Table I: `ours` (as recorded), `recomputed` from the sweep (if given) and the paper's.
fn nmse_table(ours: &Nmse, recomputed: Option<&Nmse>) -> Table {
    let mut t = Table::new(
        "Table I: NMSE of every target (Y1: kappa, Y2: psi, Y3: alpha), training and test sets",
        &[
            "model",
            "source",
            "NMSE(Y1) train",
            "NMSE(Y1) test",
            "NMSE(Y2) train",
            "NMSE(Y2) test",
            "NMSE(Y3) train",
            "NMSE(Y3) test",
        ],
    );
    for (k, name) in ["RC(lambda')", "RC(lambda', Delta)"]
        .into_iter()
        .enumerate()
    {
        let sources = std::iter::once(("swerve", ours[k]))
            .chain(recomputed.map(|r: &Nmse| ("swerve, recomputed from the sweep", r[k])))
            .chain(std::iter::once(("paper", PAPER_TABLE1[k])));
        for (source, values) in sources {
            let mut row = vec![name.to_string(), source.to_string()];
            for (train, test) in values {
                row.push(fmt_nmse(train));
                row.push(fmt_nmse(test));
            }
            t.push(row);
        }
    }
    t
}

/// `(train, test)` NMSE of each target (kappa, psi, alpha) of `RC(lambda')` and
/// `RC(lambda', Delta)`.
type Nmse = [[(f64, f64); 3]; 2];
