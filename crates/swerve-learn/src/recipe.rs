//! Which training recipe ships (Sec. IV-C, V-A): both chains, `RC(lambda')` and
//! `RC(lambda', Delta)`, trained by each [`Recipe`], their predictions rolled out on the
//! sweep's sections, and the rule that picks the model file.
//!
//! The paper trains one recipe (every collision-free rollout) and judges it by Table I's NMSE.
//! Here the NMSE is reported, but the choice is made on what the chain does when rolled out:
//! fewest collisions, then fewest rollouts that do not converge, then the smallest mean
//! `|clearance - Delta|` ([`choose_recipe`], [`CHOICE_RULE`]). The rule lives here so that the
//! command line only measures and reports.

use serde_json::json;
use swerve::Result;
use swerve::decision::model::{
    FORMAT, FORMAT_VERSION, ModelFile, SECTION_CLEARANCE_INPUTS, SECTION_INPUTS, SweepProvenance,
};
use swerve::decision::regressor_chain::RegressorChain;

use crate::dataset::Dataset;
use crate::evaluate::{FIG7_CLEARANCES, RolloutCheck, check_chain};
use crate::grid::Spacing;
use crate::kernel::SweepScene;
use crate::train::{Recipe, TrainOptions, TrainedChain, samples, train_chain};

/// The recipes `swerve train` compares, in the order it reports them.
pub const RECIPES: [Recipe; 3] = [Recipe::Paper, Recipe::ShortestPath, Recipe::BestConvergence];

/// The rule of [`choose_recipe`], as the model file records it.
pub const CHOICE_RULE: &str = "fewest collisions over the rollout checks, then fewest rollouts ending over 3 cm from the goal, then the smallest mean |clearance - Delta|";

/// What the rollout checks roll out on: the sweep's scenes and their sections.
#[derive(Debug, Clone, Copy)]
pub struct CheckScenes<'a> {
    /// One scene per section, the sweep's DMP.
    pub scenes: &'a [SweepScene],
    /// `(along, across)` of each scene, as the sweep lists them.
    pub sections: &'a [[f64; 2]],
}

/// Both chains of one recipe, their model file (no training metadata yet) and their
/// rollout checks.
#[derive(Debug, Clone)]
pub struct RecipeResult {
    /// The recipe.
    pub recipe: Recipe,
    /// `RC(lambda')`.
    pub section: TrainedChain,
    /// `RC(lambda', Delta)`.
    pub section_clearance: TrainedChain,
    /// Without a requested clearance, then at each of [`FIG7_CLEARANCES`].
    pub checks: Vec<RolloutCheck>,
    /// The model file of the two chains.
    pub model: ModelFile,
    /// Wall time of training both chains (s).
    pub train_seconds: f64,
}

impl RecipeResult {
    /// Collisions over all checks, then the rollouts that do not converge, then the mean
    /// clearance error of the requests: lower is better.
    pub fn score(&self) -> (usize, usize, f64) {
        let collisions = self.checks.iter().map(|c| c.collisions).sum();
        let unconverged = self.checks.iter().map(|c| c.unconverged).sum();
        let errors: Vec<f64> = self
            .checks
            .iter()
            .filter_map(|c| c.mean_abs_error)
            .collect();
        (
            collisions,
            unconverged,
            errors.iter().sum::<f64>() / errors.len().max(1) as f64,
        )
    }

    /// The recipe's training metrics as the model file records them.
    pub fn metrics(&self) -> serde_json::Value {
        let chain = |c: &TrainedChain| {
            json!({
                "samples": c.samples,
                "nmse": { "kappa": c.nmse[0], "psi": c.nmse[1], "alpha": c.nmse[2] },
                "levenberg_marquardt": { "kappa": c.reports[0], "psi": c.reports[1], "alpha": c.reports[2] },
            })
        };
        json!({
            "recipe": self.recipe,
            "train_seconds": self.train_seconds,
            "rc_section": chain(&self.section),
            "rc_section_clearance": chain(&self.section_clearance),
            "rollout_checks": self.checks,
        })
    }
}

/// Trains both chains of `recipe` on `ds` and rolls their predictions out on `check`:
/// without a requested clearance and at each of [`FIG7_CLEARANCES`].
pub fn train_recipe(
    ds: &Dataset,
    recipe: Recipe,
    spacing: [Spacing; 3],
    options: &TrainOptions,
    provenance: &SweepProvenance,
    check: CheckScenes<'_>,
) -> Result<RecipeResult> {
    let started = std::time::Instant::now();
    let train = |with_clearance, inputs: &[&str]| {
        train_chain(
            &samples(ds, recipe, with_clearance, options),
            inputs,
            spacing,
            options,
        )
    };
    let section = train(false, &SECTION_INPUTS)?;
    let section_clearance = train(true, &SECTION_CLEARANCE_INPUTS)?;
    let train_seconds = started.elapsed().as_secs_f64();
    let model = ModelFile {
        format: FORMAT.into(),
        format_version: FORMAT_VERSION,
        section: section.model.clone(),
        section_clearance: section_clearance.model.clone(),
        sweep: provenance.clone(),
        training: serde_json::Value::Null,
    };
    let chain = RegressorChain::from_model(model.clone());
    let requests = std::iter::once(None).chain(FIG7_CLEARANCES.into_iter().map(Some));
    let checks = requests
        .map(|d| check_chain(&chain, check.scenes, check.sections, d))
        .collect::<Result<Vec<_>>>()?;
    Ok(RecipeResult {
        recipe,
        section,
        section_clearance,
        checks,
        model,
        train_seconds,
    })
}

/// The result that ships: the lowest [`RecipeResult::score`] (the first of equals); `None`
/// for no results.
pub fn choose_recipe(results: &[RecipeResult]) -> Option<&RecipeResult> {
    results
        .iter()
        .min_by(|a, b| compare_scores(a.score(), b.score()))
}

/// The order of [`RecipeResult::score`]s: collisions, then unconverged rollouts, then the
/// mean clearance error.
fn compare_scores(a: (usize, usize, f64), b: (usize, usize, f64)) -> std::cmp::Ordering {
    a.0.cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.total_cmp(&b.2))
}

/// The model file of `best` with its training metadata: the choice and its rule, the
/// options, the total time and every recipe's metrics.
pub fn shipped_model(
    best: &RecipeResult,
    results: &[RecipeResult],
    options: &TrainOptions,
    seconds: f64,
) -> ModelFile {
    let mut model = best.model.clone();
    model.training = json!({
        "chosen_recipe": best.recipe,
        "choice": CHOICE_RULE,
        "options": options,
        "seconds": seconds,
        "recipes": results.iter().map(RecipeResult::metrics).collect::<Vec<_>>(),
    });
    model
}

#[cfg(test)]
mod tests {
    use std::cmp::Ordering;

    use super::compare_scores;

    #[test]
    fn collisions_outrank_convergence_which_outranks_the_clearance_error() {
        assert_eq!(compare_scores((0, 9, 0.9), (1, 0, 0.0)), Ordering::Less);
        assert_eq!(compare_scores((2, 1, 0.9), (2, 3, 0.0)), Ordering::Less);
        assert_eq!(compare_scores((2, 3, 0.01), (2, 3, 0.02)), Ordering::Less);
        assert_eq!(compare_scores((2, 3, 0.02), (2, 3, 0.02)), Ordering::Equal);
    }
}
