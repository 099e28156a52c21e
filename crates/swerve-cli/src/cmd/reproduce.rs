//! `swerve reproduce`: the paper's experiments (Sec. V) with the shipped model.

use std::path::PathBuf;
use std::sync::Mutex;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use swerve::action::dmp::{Dmp, DmpParams};
use swerve::decision::regressor_chain::RegressorChain;
use swerve::planner::SectionOnly;
use swerve_eval::experiment::familiar::familiar_sections;
use swerve_eval::experiment::readme::run_all;
use swerve_eval::experiment::{Context, Experiment, Outcome};
use swerve_eval::progress::Progress;

use crate::CliResult;

/// Arguments of `swerve reproduce`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// deadzone, table1, familiar, novel, routes, tabletop, perception, demonstrations, arm, dynamic or all.
    pub experiment: String,
    /// Output folder.
    #[arg(long, default_value = "reports")]
    pub out: PathBuf,
    /// Master seed of the scenario generators and the synthetic camera.
    #[arg(long, default_value_t = 2019)]
    pub seed: u64,
    /// A model file instead of the shipped one.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Scenarios per baseline of `novel` (the paper: 1,000).
    #[arg(long, default_value_t = 1000)]
    pub scenarios: usize,
    /// Scenes per family and demonstration of `dynamic` (the issue: 1,000).
    #[arg(long, default_value_t = swerve_eval::experiment::dynamic::DEFAULT_SCENES)]
    pub scenes: usize,
    /// The merged sweep the model was trained on (`swerve sweep --out`): Table I is then
    /// also recomputed from it.
    #[arg(long)]
    pub dataset: Option<PathBuf>,
    /// The folder of the real scans (`mosd/learn*.pcd`, `pcl/milk.pcd`) that `perception`
    /// measures [default: the repository's `data/`, when run from its root; without it,
    /// `perception` runs its synthetic views only].
    #[arg(long)]
    pub scans: Option<PathBuf>,
}

/// Progress bars on the terminal.
struct Bars {
    bar: Mutex<Option<ProgressBar>>,
}

impl Progress for Bars {
    fn stage(&self, name: &str, total: u64) {
        let bar = ProgressBar::new(total).with_message(name.to_string());
        if let Ok(style) =
            ProgressStyle::with_template("{msg:>18} [{bar:40}] {pos}/{len} {elapsed}")
        {
            bar.set_style(style.progress_chars("=> "));
        }
        if let Ok(mut b) = self.bar.lock() {
            *b = Some(bar);
        }
    }

    fn advance(&self, n: u64) {
        if let Ok(b) = self.bar.lock()
            && let Some(b) = b.as_ref()
        {
            b.inc(n);
        }
    }

    fn finish(&self) {
        if let Ok(mut b) = self.bar.lock()
            && let Some(b) = b.take()
        {
            b.finish();
        }
    }
}

fn print(outcome: &Outcome) -> CliResult {
    crate::outln!(
        "{} ({:.1} s): {}",
        outcome.experiment.name(),
        outcome.seconds,
        outcome.written().join(", ")
    )?;
    for c in &outcome.checks {
        let mark = if c.passed { "met" } else { "MISSED" };
        crate::outln!("  {mark:>6}  {}: {}", c.target, c.measured)?;
    }
    Ok(())
}

/// The repository's `data/` folder, when `swerve reproduce` runs from the repository's root.
fn default_scans() -> Option<PathBuf> {
    let data = PathBuf::from("data");
    data.join("mosd").is_dir().then_some(data)
}

/// Runs `swerve reproduce`.
pub fn run(args: Args) -> CliResult {
    let experiment = match args.experiment.as_str() {
        "all" => None,
        name => Some(Experiment::from_name(name).ok_or_else(|| {
            format!(
                "unknown experiment `{name}`: expected deadzone, table1, familiar, novel, routes, tabletop, perception, demonstrations, arm, dynamic or all"
            )
        })?),
    };
    let chain = match &args.model {
        Some(path) => RegressorChain::load(path)?,
        None => RegressorChain::embedded_default()?,
    };
    let section = SectionOnly(&chain);
    let bars = Bars {
        bar: Mutex::new(None),
    };
    let ctx = Context {
        out: args.out.clone(),
        seed: args.seed,
        dmp: Dmp::straight_line(DmpParams::default())?,
        section: &section,
        section_clearance: &chain,
        model: Some(chain.model()),
        familiar: familiar_sections(chain.model())?,
        novel_scenarios: args.scenarios,
        dynamic_scenes: args.scenes,
        dataset: args.dataset.clone(),
        scans: args.scans.clone().or_else(default_scans),
        progress: &bars,
    };
    let started = Instant::now();
    match experiment {
        Some(e) => print(&e.run(&ctx)?)?,
        None => {
            for o in run_all(&ctx)? {
                print(&o)?;
            }
            crate::outln!("wrote {}", args.out.join("README.md").display())?;
        }
    }
    crate::outln!("{:.1} s in all", started.elapsed().as_secs_f64())?;
    Ok(())
}
