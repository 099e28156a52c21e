//! `swerve train`: trains `RC(lambda')` and `RC(lambda', Delta)` (Sec. IV-C) on a sweep
//! dataset by Levenberg-Marquardt, with the paper's recipe and with well-defined targets (see
//! `swerve_learn::train`), prints Table I for both and their rollout checks (the predictions
//! rolled out on the sweep's sections), and writes the model file of the recipe that
//! `swerve_learn::recipe::choose_recipe` picks. Measure (`swerve_learn::recipe`), then report
//! (here).

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde_json::json;
use swerve::action::dmp::{Dmp, DmpParams};
use swerve::decision::model::{ModelFile, SweepProvenance};
use swerve::decision::regressor_chain::RegressorChain;
use swerve_learn::dataset::Dataset;
use swerve_learn::kernel::{SweepScene, dmp_settings};
use swerve_learn::recipe::{
    CheckScenes, RECIPES, RecipeResult, choose_recipe, shipped_model, train_recipe,
};
use swerve_learn::train::{Recipe, TrainOptions};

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

fn recipe_name(recipe: Recipe) -> &'static str {
    match recipe {
        Recipe::Paper => "paper",
        Recipe::ShortestPath => "shortest-path",
        Recipe::BestConvergence => "best-converg.",
    }
}

/// The training options of the arguments.
fn train_options(args: &Args) -> TrainOptions {
    TrainOptions {
        hidden: args.hidden.clone(),
        seed: args.seed,
        max_fit_rows: args.max_fit_rows,
        lm: swerve_learn::lm::LmOptions {
            max_epochs: args.epochs,
            ..Default::default()
        },
        ..TrainOptions::default()
    }
}

/// The sweep's scenes, once its DMP is checked to be this build's default.
fn sweep_scenes(ds: &Dataset, data: &Path) -> CliResult<Vec<SweepScene>> {
    let config = &ds.metadata.config;
    let dmp = Dmp::straight_line(DmpParams::default())?;
    if dmp_settings(&dmp) != config.dmp {
        return Err(format!(
            "the sweep in {} used other DMP settings than this build's default DMP; run the sweep again",
            data.display()
        )
        .into());
    }
    Ok(config
        .sections
        .iter()
        .map(|s| SweepScene::new(&dmp, (s[0], s[1])))
        .collect::<Result<Vec<_>, _>>()?)
}

/// Where the model file says its sweep came from.
fn provenance(ds: &Dataset) -> SweepProvenance {
    let config = &ds.metadata.config;
    SweepProvenance {
        seed: config.seed,
        sections: config.sections.clone(),
        settings: json!({ "grid": config.grid, "dmp": config.dmp, "rows": ds.metadata.rows, "rollouts": ds.metadata.rollouts }),
    }
}

fn print_table1_header() -> CliResult {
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
    Ok(())
}

/// One recipe's Table I rows and training time.
fn print_table1_rows(r: &RecipeResult) -> CliResult {
    for (name, c) in [("RC(l')", &r.section), ("RC(l',D)", &r.section_clearance)] {
        crate::outln!(
            "{:<14} {:<11} {:>9} | {:>7.4} {:>7.4} | {:>7.4} {:>7.4} | {:>7.4} {:>7.4}",
            recipe_name(r.recipe),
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
    crate::outln!(
        "{:<14} both chains trained in {:.1} s",
        recipe_name(r.recipe),
        r.train_seconds
    )?;
    Ok(())
}

fn print_rollout_checks(results: &[RecipeResult], scenes: usize) -> CliResult {
    crate::outln!("\nRollout checks: predictions rolled out on the {scenes} sweep sections")?;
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
    let fmt = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.4}"));
    for r in results {
        for c in &r.checks {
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
    Ok(())
}

/// Writes the model file atomically, once it loads back as it will be used.
fn write_model(model: &ModelFile, out: &Path) -> CliResult {
    let text = model.to_json()?;
    RegressorChain::from_json(&text, &out.display().to_string())?;
    swerve::io::write_atomically(out, text.as_bytes())?;
    Ok(())
}

/// Runs `swerve train`.
pub fn run(args: Args) -> CliResult {
    let started = Instant::now();
    let ds = Dataset::load(&args.data)?;
    let scenes = sweep_scenes(&ds, &args.data)?;
    let options = train_options(&args);
    let grid = &ds.metadata.config.grid;
    let spacing = [grid.alpha.spacing, grid.psi.spacing, grid.kappa.spacing];
    crate::outln!(
        "dataset {}: {} rows; training with hidden layers {:?}, at most {} rows per network",
        args.data.display(),
        ds.len(),
        options.hidden,
        options.max_fit_rows
    )?;
    print_table1_header()?;
    let provenance = provenance(&ds);
    let check = CheckScenes {
        scenes: &scenes,
        sections: &ds.metadata.config.sections,
    };
    let mut results = Vec::new();
    for recipe in RECIPES {
        let result = train_recipe(&ds, recipe, spacing, &options, &provenance, check)?;
        print_table1_rows(&result)?;
        results.push(result);
    }
    print_rollout_checks(&results, scenes.len())?;
    let best = choose_recipe(&results).ok_or("no recipe trained")?;
    let model = shipped_model(best, &results, &options, started.elapsed().as_secs_f64());
    write_model(&model, &args.out)?;
    crate::outln!(
        "\nwrote {} (recipe {}), {:.1} s in all",
        args.out.display(),
        recipe_name(best.recipe),
        started.elapsed().as_secs_f64()
    )?;
    Ok(())
}
