//! Speed figures of the learn code: the sweep kernel's throughput and the regressor chain's
//! inference time.

use std::hint::black_box;
use std::time::Instant;

use rayon::prelude::*;
use swerve::action::dmp::{Dmp, DmpParams};
use swerve::decision::Section;
use swerve::decision::regressor_chain::{CouplingParameters, RegressorChain};
use swerve_learn::grid::{ParameterGrid, sample_sections};
use swerve_learn::kernel::{Outcome, SweepScene, Workspace};

use super::Report;

/// Measures and prints this area's figures.
pub fn run(report: &mut Report) -> crate::CliResult {
    if report.wants("sweep_rollouts_per_s") {
        // the paper's grid ranges at 10 values per axis on 8 sections: 8000 rollouts, all
        // threads, as `swerve sweep` runs them
        let dmp = Dmp::straight_line(DmpParams::default())?;
        let grid = ParameterGrid::default_ranges(10)?;
        let scenes = sample_sections(8, 1)
            .into_iter()
            .map(|s| SweepScene::new(&dmp, s))
            .collect::<Result<Vec<_>, _>>()?;
        let jobs: Vec<(usize, usize)> = (0..scenes.len())
            .flat_map(|s| (0..grid.alpha.count).map(move |a| (s, a)))
            .collect();
        let sweep = || {
            jobs.par_iter()
                .map(|&(s, a)| {
                    let params: Vec<CouplingParameters> = (0..grid.psi.count)
                        .flat_map(|p| {
                            (0..grid.kappa.count).map(move |k| CouplingParameters {
                                alpha: grid.alpha.value(a),
                                psi: grid.psi.value(p),
                                kappa: grid.kappa.value(k),
                            })
                        })
                        .collect();
                    let mut out = vec![Outcome::UNSET; params.len()];
                    scenes[s].rollouts(&params, &mut Workspace::default(), &mut out)?;
                    Ok(out.iter().filter(|o| !o.collided).count())
                })
                .sum::<swerve::Result<usize>>()
        };
        black_box(sweep()?);
        let rollouts = jobs.len() * grid.psi.count * grid.kappa.count;
        let mut rates: Vec<f64> = (0..5)
            .map(|_| {
                let t = Instant::now();
                black_box(sweep()?);
                Ok(rollouts as f64 / t.elapsed().as_secs_f64())
            })
            .collect::<swerve::Result<_>>()?;
        rates.sort_by(f64::total_cmp);
        let rate = rates[rates.len() / 2];
        report.figure("sweep_rollouts_per_s", rate, "rollouts/s");
        report.figure("sweep_full_paper_grid_estimate", 12.5e6 / rate, "s");
    }
    let chain = RegressorChain::embedded_default()?;
    let mut k = 0usize;
    report.time("rc_inference", "ns", 10_000, 21, || {
        k = (k + 1) % 97;
        let s = (0.03 + 0.002 * k as f64, 0.22 - 0.002 * k as f64);
        chain.predict(Section::from(s), Some(0.15))
    });
    report.time("rc_inference_no_clearance", "ns", 10_000, 21, || {
        k = (k + 1) % 97;
        chain.predict(Section::new(0.03 + 0.002 * k as f64, 0.1), None)
    });
    Ok(())
}
