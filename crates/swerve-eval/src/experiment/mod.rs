//! The paper's experiments (Sec. V) as functions of a [`Context`]: each runs, writes its
//! Markdown + CSV tables and PNG figures under [`Context::out`], and returns an [`Outcome`]
//! (the tables, the files, the checks of its targets) for the report of `reproduce all`.
//!
//! Every experiment is deterministic for [`Context::seed`]; the parallel ones seed each
//! scenario from its index (see [`crate::scenario`]).

pub mod arm;
pub mod deadzone;
pub mod demonstrations;
pub mod dynamic;
pub mod familiar;
pub mod novel;
pub mod perception;
pub mod readme;
pub mod routes;
pub mod table1;
pub mod tabletop;

use std::path::PathBuf;
use std::time::Instant;

use swerve::action::dmp::Dmp;
use swerve::decision::model::ModelFile;
use swerve::planner::ParameterPredictor;

use crate::error::Result;
use crate::progress::Progress;
use crate::report::Table;

/// A parameter predictor shareable between threads.
pub type SharedPredictor<'a> = &'a (dyn ParameterPredictor + Sync);

/// Everything an experiment needs.
pub struct Context<'a> {
    /// Folder of the outputs (each experiment writes into a sub-folder named after it).
    pub out: PathBuf,
    /// Master seed.
    pub seed: u64,
    /// The DMP (the default straight-line demonstration in the paper's experiments).
    pub dmp: Dmp,
    /// `RC(lambda')`.
    pub section: SharedPredictor<'a>,
    /// `RC(lambda', Delta)`.
    pub section_clearance: SharedPredictor<'a>,
    /// The model file the predictors come from, when they do (Table I, the sweep's seed).
    pub model: Option<&'a ModelFile>,
    /// The familiar ellipses `(lambda'_1, lambda'_2)` (Sec. V-B).
    pub familiar: Vec<(f64, f64)>,
    /// Scenarios per baseline of the novel-scenario experiment (the paper: 1,000).
    pub novel_scenarios: usize,
    /// Scenes per family and demonstration of the dynamic experiment (the issue: 1,000).
    pub dynamic_scenes: usize,
    /// The merged sweep the model was trained on: Table I is then also recomputed from it.
    pub dataset: Option<PathBuf>,
    /// The folder of the real scans (`mosd/`, `pcl/`): the perception experiment reads them.
    pub scans: Option<PathBuf>,
    /// Where progress goes.
    pub progress: &'a dyn Progress,
}

/// The experiments of `swerve reproduce`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Experiment {
    /// Fig. 3: the dead zone of eqs (6)-(7) and its absence in eq (8).
    Deadzone,
    /// Table I: NMSE of the regressor chains.
    Table1,
    /// Fig. 7: the 1,200 runs on familiar ellipses.
    Familiar,
    /// Table II: 4,000 novel 3-D scenarios (and the project's extensions).
    Novel,
    /// Figs 4 and 6: route selection.
    Routes,
    /// Table III: table-top scenes through the synthetic depth camera.
    Tabletop,
    /// The superquadric and ellipsoid descriptors of real scans and of synthetic views.
    Perception,
    /// Any demonstrated motion: the LASA shapes with obstacles.
    Demonstrations,
    /// Table III's scenes and random ones executed by a Panda arm (beyond the paper).
    Arm,
    /// Obstacles that appear and move while the robot moves (beyond the paper).
    Dynamic,
}

impl Experiment {
    /// All, in the order of the paper.
    pub const ALL: [Experiment; 10] = [
        Experiment::Deadzone,
        Experiment::Table1,
        Experiment::Familiar,
        Experiment::Novel,
        Experiment::Routes,
        Experiment::Tabletop,
        Experiment::Perception,
        Experiment::Demonstrations,
        Experiment::Arm,
        Experiment::Dynamic,
    ];

    /// The command-line name, also the sub-folder of its outputs.
    pub fn name(self) -> &'static str {
        match self {
            Experiment::Deadzone => "deadzone",
            Experiment::Table1 => "table1",
            Experiment::Familiar => "familiar",
            Experiment::Novel => "novel",
            Experiment::Routes => "routes",
            Experiment::Tabletop => "tabletop",
            Experiment::Perception => "perception",
            Experiment::Demonstrations => "demonstrations",
            Experiment::Arm => "arm",
            Experiment::Dynamic => "dynamic",
        }
    }

    /// What it reproduces.
    pub fn title(self) -> &'static str {
        match self {
            Experiment::Deadzone => "Dead zone of the original coupling term (Fig. 3)",
            Experiment::Table1 => "Prediction error of the regressor chains (Table I)",
            Experiment::Familiar => "Familiar scenarios (Fig. 7)",
            Experiment::Novel => "Novel scenarios (Table II, Fig. 8)",
            Experiment::Routes => "Route selection (Figs 4 and 6)",
            Experiment::Tabletop => "Table-top scenes through a depth camera (Table III)",
            Experiment::Perception => "Object descriptors of real scans (Sec. IV-A, IV-B)",
            Experiment::Demonstrations => {
                "Any demonstrated motion: LASA shapes with obstacles (Sec. IV-A, IV-E)"
            }
            Experiment::Arm => "The arm, not only the hand: a Panda executes the modulated paths",
            Experiment::Dynamic => "Obstacles that appear and move while the robot moves (Sec. I)",
        }
    }

    /// Parses a command-line name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|e| e.name() == name)
    }

    /// Runs the experiment, timing it.
    pub fn run(self, ctx: &Context) -> Result<Outcome> {
        let started = Instant::now();
        let mut outcome = match self {
            Experiment::Deadzone => deadzone::run(ctx),
            Experiment::Table1 => table1::run(ctx),
            Experiment::Familiar => familiar::run(ctx),
            Experiment::Novel => novel::run(ctx),
            Experiment::Routes => routes::run(ctx),
            Experiment::Tabletop => tabletop::run(ctx),
            Experiment::Perception => perception::run(ctx),
            Experiment::Demonstrations => demonstrations::run(ctx),
            Experiment::Arm => arm::run(ctx),
            Experiment::Dynamic => dynamic::run(ctx),
        }?;
        outcome.seconds = started.elapsed().as_secs_f64();
        Ok(outcome)
    }
}

/// A target of the brief and whether the run met it.
#[derive(Debug, Clone, PartialEq)]
pub struct Check {
    /// The target, e.g. "0 collisions in 1,200 runs".
    pub target: String,
    /// What was measured.
    pub measured: String,
    /// Whether the target was met.
    pub passed: bool,
}

/// What an experiment produced.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// Which experiment.
    pub experiment: Experiment,
    /// Its tables, with the file stem each was written to (relative to the output folder).
    pub tables: Vec<(String, Table)>,
    /// Its figures (relative to the output folder).
    pub figures: Vec<String>,
    /// Other files it wrote (relative to the output folder).
    pub files: Vec<String>,
    /// Its targets.
    pub checks: Vec<Check>,
    /// Remarks for the report (settings, what differs from the paper).
    pub notes: Vec<String>,
    /// Wall-clock time (s).
    pub seconds: f64,
}

impl Outcome {
    fn new(experiment: Experiment) -> Self {
        Self {
            experiment,
            tables: Vec::new(),
            figures: Vec::new(),
            files: Vec::new(),
            checks: Vec::new(),
            notes: Vec::new(),
            seconds: 0.0,
        }
    }

    /// Writes `table` as `<experiment>/<stem>.md` and `.csv` and keeps it.
    fn table(&mut self, ctx: &Context, stem: &str, table: Table) -> Result<()> {
        let rel = format!("{}/{stem}", self.experiment.name());
        table.write(&ctx.out.join(self.experiment.name()), stem)?;
        self.tables.push((rel, table));
        Ok(())
    }

    /// The path of figure `<experiment>/<name>` under the output folder, recorded.
    fn figure(&mut self, ctx: &Context, name: &str) -> PathBuf {
        let rel = format!("{}/{name}", self.experiment.name());
        self.figures.push(rel.clone());
        ctx.out.join(rel)
    }

    fn check(&mut self, target: impl Into<String>, measured: impl Into<String>, passed: bool) {
        self.checks.push(Check {
            target: target.into(),
            measured: measured.into(),
            passed,
        });
    }

    /// Every file the outcome wrote, relative to the output folder.
    pub fn written(&self) -> Vec<String> {
        let mut all: Vec<String> = self
            .tables
            .iter()
            .flat_map(|(stem, _)| [format!("{stem}.md"), format!("{stem}.csv")])
            .collect();
        all.extend(self.figures.iter().cloned());
        all.extend(self.files.iter().cloned());
        all
    }
}

/// The mean of `values` (NaN when empty).
fn mean(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len() as f64
}

/// The minimum of `values` (+inf when empty).
fn min(values: &[f64]) -> f64 {
    values.iter().copied().fold(f64::INFINITY, f64::min)
}

/// The maximum of `values` (-inf when empty).
fn max(values: &[f64]) -> f64 {
    values.iter().copied().fold(f64::NEG_INFINITY, f64::max)
}

/// The `q`-quantile of `values` by the nearest rank (`q` in `[0, 1]`; NaN when empty).
fn quantile(values: &[f64], q: f64) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    let rank = (q.clamp(0.0, 1.0) * v.len() as f64).ceil() as usize;
    v[rank.clamp(1, v.len()) - 1]
}

/// The median of `values` (NaN when empty).
fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => v[n / 2],
        n => (v[n / 2 - 1] + v[n / 2]) / 2.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_by_the_nearest_rank() {
        let v: Vec<f64> = (1..=10).rev().map(f64::from).collect();
        assert_eq!(quantile(&v, 0.5), 5.0);
        assert_eq!(quantile(&v, 0.9), 9.0);
        assert_eq!(quantile(&v, 0.99), 10.0);
        assert_eq!(quantile(&v, 0.0), 1.0);
        assert_eq!(quantile(&v, 1.0), 10.0);
        assert!(quantile(&[], 0.5).is_nan());
    }
}
