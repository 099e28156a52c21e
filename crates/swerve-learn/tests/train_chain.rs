//! From a small sweep to a model file the runtime loads: the recipes' samples and the chains.

use std::collections::BTreeMap;

use indicatif::ProgressBar;
use serde_json::json;
use swerve::action::dmp::{Dmp, DmpParams};
use swerve::decision::Section;
use swerve::decision::model::{
    FORMAT as MODEL_FORMAT, FORMAT_VERSION as MODEL_VERSION, ModelFile, SECTION_CLEARANCE_INPUTS,
    SECTION_INPUTS, SweepProvenance,
};
use swerve::decision::regressor_chain::RegressorChain;
use swerve_learn::dataset::Dataset;
use swerve_learn::grid::{ParameterGrid, Spacing, sample_sections};
use swerve_learn::kernel::{SweepScene, dmp_settings};
use swerve_learn::lm::LmOptions;
use swerve_learn::sweep::{self, FORMAT, FORMAT_VERSION, RunOptions, Shard, SweepConfig};
use swerve_learn::train::{Recipe, TrainOptions, chain_nmse, samples, train_chain};

fn small_dataset(name: &str) -> Dataset {
    let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
    let sections = sample_sections(6, 21);
    let config = SweepConfig {
        format: FORMAT.into(),
        format_version: FORMAT_VERSION,
        seed: 21,
        grid: ParameterGrid::default_ranges(10).unwrap(),
        sections: sections.iter().map(|&(a, b)| [a, b]).collect(),
        dmp: dmp_settings(&dmp),
    };
    let scenes: Vec<_> = sections
        .iter()
        .map(|&s| SweepScene::new(&dmp, s).unwrap())
        .collect();
    let dir = std::env::temp_dir().join(format!("swerve-train-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    sweep::prepare(&dir, &config).unwrap();
    let options = RunOptions {
        shard: Shard::ALL,
        max_units: None,
    };
    sweep::run(&dir, &config, &scenes, options, &ProgressBar::hidden()).unwrap();
    sweep::merge(&dir).unwrap();
    let ds = Dataset::load(&dir).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    ds
}

#[test]
fn best_convergence_keeps_the_best_converging_row_of_each_bin_and_saturates() {
    let ds = small_dataset("recipes");
    let options = TrainOptions::default();
    let s = samples(&ds, Recipe::BestConvergence, true, &options);
    let bin_of = |c: f64| (c / options.clearance_bin).floor() as i64;
    // The best convergence per (ellipse, bin) among converging rows, computed independently.
    let mut best: BTreeMap<(u32, i64), f64> = BTreeMap::new();
    for r in (0..ds.len()).filter(|&r| ds.convergence[r] <= options.max_convergence) {
        let e = best
            .entry((ds.ellipse[r], bin_of(ds.clearance[r])))
            .or_insert(f64::INFINITY);
        *e = e.min(ds.convergence[r]);
    }
    assert!(!best.is_empty() && best.len() < s.len());
    let row_of = |i: usize, clearance: Option<f64>| {
        let h = &s.h[i];
        (0..ds.len())
            .find(|&r| {
                ds.lambda1[r] == h[0]
                    && ds.lambda2[r] == h[1]
                    && clearance.is_none_or(|c| ds.clearance[r] == c)
                    && ds.kappa[r] == s.kappa[i]
                    && ds.psi[r] == s.psi[i]
                    && ds.alpha[r] == s.alpha[i]
            })
            .expect("every sample's targets are a sweep row's")
    };
    for i in 0..best.len() {
        let r = row_of(i, Some(s.h[i][2]));
        assert_eq!(
            ds.convergence[r],
            best[&(ds.ellipse[r], bin_of(ds.clearance[r]))]
        );
    }
    // Saturation samples: above the highest converging bin of their ellipse, up to the sweep's
    // largest clearance, with that bin's parameters.
    let top = (0..ds.len())
        .map(|r| bin_of(ds.clearance[r]))
        .max()
        .unwrap();
    let mut highest: BTreeMap<u32, i64> = BTreeMap::new();
    for &(e, b) in best.keys() {
        highest.insert(e, b);
    }
    let expected: i64 = highest.values().map(|&b| top - b).sum();
    assert_eq!(s.len() - best.len(), expected as usize);
    for i in best.len()..s.len() {
        let r = row_of(i, None);
        let (e, b) = (ds.ellipse[r], bin_of(ds.clearance[r]));
        assert_eq!(highest[&e], b, "sample {i}: not the highest converging bin");
        assert!(s.h[i][2] > ds.clearance[r] && bin_of(s.h[i][2]) <= top);
    }
    let all = samples(&ds, Recipe::Paper, true, &options);
    assert_eq!(all.len(), ds.len());
    let band = samples(&ds, Recipe::BestConvergence, false, &options);
    assert!(band.len() < s.len() && !band.is_empty());
    assert!(band.h.iter().all(|h| h.len() == 2));
}

#[test]
fn trained_chains_make_a_model_file_the_runtime_loads() {
    let ds = small_dataset("chains");
    let options = TrainOptions {
        hidden: vec![6, 6],
        lm: LmOptions {
            max_epochs: 40,
            ..LmOptions::default()
        },
        ..TrainOptions::default()
    };
    let spacing = [Spacing::Log; 3];
    let section = train_chain(
        &samples(&ds, Recipe::BestConvergence, false, &options),
        &SECTION_INPUTS,
        spacing,
        &options,
    )
    .unwrap();
    let clearance_samples = samples(&ds, Recipe::BestConvergence, true, &options);
    let section_clearance = train_chain(
        &clearance_samples,
        &SECTION_CLEARANCE_INPUTS,
        spacing,
        &options,
    )
    .unwrap();
    // Table I recomputed from the stored chain and the samples: the NMSE training reported.
    let recomputed =
        chain_nmse(&section_clearance.model, &clearance_samples, options.seed).unwrap();
    for (a, b) in recomputed.iter().zip(&section_clearance.nmse) {
        for (x, y) in [(a.train, b.train), (a.test, b.test)] {
            assert!(
                (x - y).abs() <= 1e-9 * y.abs().max(1e-12),
                "{recomputed:?} vs {:?}",
                section_clearance.nmse
            );
        }
    }
    // A chain of the other descriptor does not fit these samples.
    assert!(chain_nmse(&section.model, &clearance_samples, options.seed).is_err());
    // alpha given (h, kappa, psi) is nearly a function: it is learned well
    assert!(
        section_clearance.nmse[2].test < 0.1,
        "{:?}",
        section_clearance.nmse
    );
    let model = ModelFile {
        format: MODEL_FORMAT.into(),
        format_version: MODEL_VERSION,
        section: section.model,
        section_clearance: section_clearance.model,
        sweep: SweepProvenance {
            seed: ds.metadata.config.seed,
            sections: ds.metadata.config.sections.clone(),
            settings: json!({}),
        },
        training: json!({}),
    };
    let chain = RegressorChain::from_json(&model.to_json().unwrap(), "test").unwrap();
    let grid = &ds.metadata.config.grid;
    for &[l1, l2] in &ds.metadata.config.sections {
        for delta in [None, Some(0.05), Some(0.1)] {
            let p = chain.predict(Section::new(l1, l2), delta).unwrap();
            assert!(p.alpha >= grid.alpha.min && p.alpha <= grid.alpha.max);
            assert!(p.psi >= grid.psi.min && p.psi <= grid.psi.max);
            assert!(p.kappa >= grid.kappa.min && p.kappa <= grid.kappa.max);
        }
    }
    // deterministic: the same options give the same networks
    let again = train_chain(
        &samples(&ds, Recipe::BestConvergence, true, &options),
        &SECTION_CLEARANCE_INPUTS,
        spacing,
        &options,
    )
    .unwrap();
    assert_eq!(again.model, model.section_clearance);
}
