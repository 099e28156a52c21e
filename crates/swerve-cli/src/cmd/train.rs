//! `swerve train`: trains `RC(lambda')` and `RC(lambda', Delta)` (Sec. IV-C) on a sweep
//! dataset by Levenberg-Marquardt, with the paper's recipe and with well-defined targets (see
//! `swerve_learn::train`), prints Table I for both and their rollout checks (the predictions
//! rolled out on the sweep's sections), and writes the better one as the model file.

use std::path::PathBuf;
use std::time::Instant;

use serde_json::json;
use swerve::action::dmp::{Dmp, DmpParams};
use swerve::decision::model::{
    FORMAT, FORMAT_VERSION, ModelFile, SECTION_CLEARANCE_INPUTS, SECTION_INPUTS, SweepProvenance,
};
use swerve::decision::regressor_chain::RegressorChain;
use swerve_learn::dataset::Dataset;
use swerve_learn::evaluate::{FIG7_CLEARANCES, RolloutCheck, check_chain};
use swerve_learn::kernel::{SweepScene, dmp_settings};
use swerve_learn::train::{Recipe, TrainOptions, TrainedChain, samples, train_chain};

use crate::CliResult;

/// Arguments of `swerve train`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The merged sweep directory (`swerve sweep --out`).
    #[arg(long, default_value = "out/sweep")]
    data: PathBuf,
    /// Where to write the model file.
    #[arg(long, default_value = "out/regressor_chain.json")]
    out: PathBuf,
    /// Seed of the splits and initial weights.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Hidden layer widths, comma-separated.
    #[arg(long, default_value = "10,10", value_delimiter = ',')]
    hidden: Vec<usize>,
    /// Most training rows fed to Levenberg-Marquardt per network (a seeded subset).
    #[arg(long, default_value_t = 20_000)]
    max_fit_rows: usize,
    /// Most Levenberg-Marquardt epochs per network.
    #[arg(long, default_value_t = 150)]
    epochs: usize,
}

/// Both chains of one recipe, their model file and their rollout checks.
struct RecipeResult {
    recipe: Recipe,
    section: TrainedChain,
    section_clearance: TrainedChain,
    checks: Vec<RolloutCheck>,
    model: ModelFile,
    /// Wall time of training both chains (s).
    train_seconds: f64,
}

impl RecipeResult {
    /// Collisions over all checks, then the rollouts that do not converge, then the mean
    /// clearance error of the requests.
    fn score(&self) -> (usize, usize, f64) {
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

    fn metrics(&self) -> serde_json::Value {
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

fn recipe_name(recipe: Recipe) -> &'static str {
    match recipe {
        Recipe::Paper => "paper",
        Recipe::ShortestPath => "shortest-path",
        Recipe::BestConvergence => "best-converg.",
    }
}

/// Runs `swerve train`.
pub fn run(args: Args) -> CliResult {
    let started = Instant::now();
    let ds = Dataset::load(&args.data)?;
    let config = &ds.metadata.config;
    let dmp = Dmp::straight_line(DmpParams::default())?;
    if dmp_settings(&dmp) != config.dmp {
        return Err(format!(
            "the sweep in {} used other DMP settings than this build's default DMP; run the sweep again",
            args.data.display()
        )
        .into());
    }
    let scenes = config
        .sections
        .iter()
        .map(|s| SweepScene::new(&dmp, (s[0], s[1])))
        .collect::<Result<Vec<_>, _>>()?;
    let options = TrainOptions {
        hidden: args.hidden.clone(),
        seed: args.seed,
        max_fit_rows: args.max_fit_rows,
        lm: swerve_learn::lm::LmOptions {
            max_epochs: args.epochs,
            ..Default::default()
        },
        ..TrainOptions::default()
    };
    let spacing = [
        config.grid.alpha.spacing,
        config.grid.psi.spacing,
        config.grid.kappa.spacing,
    ];
    crate::outln!(
        "dataset {}: {} rows; training with hidden layers {:?}, at most {} rows per network",
        args.data.display(),
        ds.len(),
        options.hidden,
        options.max_fit_rows
    )?;
    crate::outln!(
        "\nTable I: NMSE per target (normalised targets, log scale for log-swept parameters)"
    )?;
    crate::outln!(
        "{:<14} {:<11} {:>9} | {:>7} {:>7} | {:>7} {:>7} | {:>7} {:>7}",
        "recipe",
        "model",
        "samples",
        "Y1 kappa",
        "",
        "Y2 psi",
        "",
        "Y3 alpha",
        ""
    )?;
    crate::outln!(
        "{:<14} {:<11} {:>9} | {:>7} {:>7} | {:>7} {:>7} | {:>7} {:>7}",
        "",
        "",
        "",
        "train",
        "test",
        "train",
        "test",
        "train",
        "test"
    )?;
    let provenance = SweepProvenance {
        seed: config.seed,
        sections: config.sections.clone(),
        settings: json!({ "grid": config.grid, "dmp": config.dmp, "rows": ds.metadata.rows, "rollouts": ds.metadata.rollouts }),
    };
    let mut results = Vec::new();
    for recipe in [Recipe::Paper, Recipe::ShortestPath, Recipe::BestConvergence] {
        let t = Instant::now();
        let section = train_chain(
            &samples(&ds, recipe, false, &options),
            &SECTION_INPUTS,
            spacing,
            &options,
        )?;
        let section_clearance = train_chain(
            &samples(&ds, recipe, true, &options),
            &SECTION_CLEARANCE_INPUTS,
            spacing,
            &options,
        )?;
        for (name, c) in [("RC(l')", &section), ("RC(l',D)", &section_clearance)] {
            crate::outln!(
                "{:<14} {:<11} {:>9} | {:>7.4} {:>7.4} | {:>7.4} {:>7.4} | {:>7.4} {:>7.4}",
                recipe_name(recipe),
                name,
                c.samples,
                c.nmse[0].train,
                c.nmse[0].test,
                c.nmse[1].train,
                c.nmse[1].test,
                c.nmse[2].train,
                c.nmse[2].test
            )?;
        }
        let train_seconds = t.elapsed().as_secs_f64();
        crate::outln!(
            "{:<14} both chains trained in {train_seconds:.1} s",
            recipe_name(recipe)
        )?;
        let model = ModelFile {
            format: FORMAT.into(),
            format_version: FORMAT_VERSION,
            section: section.model.clone(),
            section_clearance: section_clearance.model.clone(),
            sweep: provenance.clone(),
            training: serde_json::Value::Null,
        };
        let chain = RegressorChain::from_model(model.clone());
        let mut checks = vec![check_chain(&chain, &scenes, &config.sections, None)?];
        for d in FIG7_CLEARANCES {
            checks.push(check_chain(&chain, &scenes, &config.sections, Some(d))?);
        }
        results.push(RecipeResult {
            recipe,
            section,
            section_clearance,
            checks,
            model,
            train_seconds,
        });
    }
    crate::outln!(
        "\nRollout checks: predictions rolled out on the {} sweep sections",
        scenes.len()
    )?;
    crate::outln!(
        "{:<14} {:<9} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10}",
        "recipe",
        "Delta",
        "collisions",
        "unconv.",
        "clearance",
        "|err| mean",
        "|err| max",
        "conv. mean",
        "conv. max"
    )?;
    for r in &results {
        for c in &r.checks {
            let fmt = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.4}"));
            crate::outln!(
                "{:<14} {:<9} {:>10} {:>10} {:>10.4} {:>10} {:>10} {:>10.4} {:>10.4}",
                recipe_name(r.recipe),
                c.requested
                    .map_or("none".to_string(), |d| format!("{d:.2}")),
                c.collisions,
                c.unconverged,
                c.mean_clearance,
                fmt(c.mean_abs_error),
                fmt(c.max_abs_error),
                c.mean_convergence,
                c.max_convergence
            )?;
        }
    }
    let best = results
        .iter()
        .min_by(|a, b| {
            let (sa, sb) = (a.score(), b.score());
            sa.0.cmp(&sb.0)
                .then(sa.1.cmp(&sb.1))
                .then(sa.2.total_cmp(&sb.2))
        })
        .ok_or("no recipe trained")?;
    let mut model = best.model.clone();
    model.training = json!({
        "chosen_recipe": best.recipe,
        "choice": "fewest collisions over the rollout checks, then fewest rollouts ending over 3 cm from the goal, then the smallest mean |clearance - Delta|",
        "options": options,
        "seconds": started.elapsed().as_secs_f64(),
        "recipes": results.iter().map(|r| r.metrics()).collect::<Vec<_>>(),
    });
    let text = model.to_json()?;
    // the file must load back as it will be used
    RegressorChain::from_json(&text, &args.out.display().to_string())?;
    swerve::io::write_atomically(&args.out, text.as_bytes())?;
    crate::outln!(
        "\nwrote {} (recipe {}), {:.1} s in all",
        args.out.display(),
        recipe_name(best.recipe),
        started.elapsed().as_secs_f64()
    )?;
    Ok(())
}
