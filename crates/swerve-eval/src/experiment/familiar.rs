//! Fig. 7: the familiar scenarios (Sec. V-B).
//!
//! The 100 training ellipses x {`RC(lambda')`, `RC(lambda', Delta)` for `Delta` in 0.05 ..
//! 0.25 m} x {with, without time scaling} = 1,200 runs, each exactly the sweep's scenario
//! (Sec. V-A): start `(0, 0, 0)`, goal `(1, 0, 0)`, the ellipse `(lambda'_1, lambda'_2)`
//! (`lambda'_1` along the baseline) centred at `(0.5, 0)`, the dead-zone-free term of eq. (8)
//! at its centre with the predicted `(alpha, psi, kappa)` and its fallback turn (a heading
//! straight at the centre) set to `+y`, so the 3-D runtime rollout stays in the plane `z = 0`;
//! with time scaling the primitive is given `tau T`, `tau` from the extreme point
//! `(0.5, lambda'_2)` (Sec. IV-E, [`swerve::action::dmp::Dmp::rollout_time_scaled`]), without it `T`. The obstacle is the ellipse's cylinder along `z`: the clearance is
//! the minimum over the path of the exact signed distance to the ellipse in the plane, the
//! convergence `|y(end) - g|`.

use nalgebra::{Vector2, Vector3};
use plotters::style::{BLACK, RGBColor};
use rayon::prelude::*;
use swerve::action::time_scaling::time_scaling;
use swerve::decision::Section;
use swerve::decision::model::ModelFile;
use swerve::geometry::ellipse::Ellipse;
use swerve_learn::grid::sample_sections;
use swerve_learn::kernel::{sweep_tau, sweep_term};

use super::{Context, Experiment, Outcome, SharedPredictor, max, mean, median, min};
use crate::error::{Error, Result};
use crate::plot::chart::{BoxChart, BoxGroup};
use crate::report::{Table, metres};

/// The clearances of `RC(lambda', Delta)` in Fig. 7 (m).
pub const CLEARANCES: [f64; 5] = [0.05, 0.10, 0.15, 0.20, 0.25];

/// Red: without time scaling (as in the paper's Fig. 7).
const WITHOUT: RGBColor = RGBColor(214, 39, 40);

/// The familiar ellipses: the sweep's sections regenerated from the seed its model file
/// records ([`sample_sections`], in sweep order), checked against the sections the file lists.
/// Errors when the file records none or the regenerated ones differ.
pub fn familiar_sections(model: &ModelFile) -> Result<Vec<(f64, f64)>> {
    let recorded = &model.sweep.sections;
    if recorded.is_empty() {
        return Err(Error::Experiment(
            "the model file records no sweep sections: the familiar set is unknown".into(),
        ));
    }
    let sections = sample_sections(recorded.len(), model.sweep.seed);
    let same = sections
        .iter()
        .zip(recorded)
        .all(|(a, b)| (a.0 - b[0]).abs() <= 1e-12 && (a.1 - b[1]).abs() <= 1e-12);
    if !same {
        return Err(Error::Experiment(format!(
            "the sections regenerated from the sweep's seed {} differ from those the model file lists",
            model.sweep.seed
        )));
    }
    Ok(sections)
}

/// One model setting of Fig. 7.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Model {
    /// `RC(lambda')`.
    Section,
    /// `RC(lambda', Delta)` with this `Delta`.
    SectionClearance(f64),
}

impl Model {
    /// The six models of Fig. 7.
    pub fn all() -> Vec<Model> {
        std::iter::once(Model::Section)
            .chain(CLEARANCES.iter().map(|&d| Model::SectionClearance(d)))
            .collect()
    }

    /// `RC(lambda')` or `RC(lambda', 0.15)`.
    pub fn name(self) -> String {
        match self {
            Model::Section => "RC(lambda')".into(),
            Model::SectionClearance(d) => format!("RC(lambda', {d:.2})"),
        }
    }
}

/// One run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Run {
    /// `(lambda'_1, lambda'_2)`.
    pub section: (f64, f64),
    /// The model.
    pub model: Model,
    /// Whether `tau` was scaled.
    pub time_scaling: bool,
    /// Minimum exact signed distance to the ellipse (m).
    pub clearance: f64,
    /// `|y(end) - g|` (m).
    pub convergence: f64,
}

impl Run {
    /// Whether the path touched or entered the obstacle.
    pub fn collided(&self) -> bool {
        self.clearance <= 0.0
    }
}

/// The run of one ellipse and setting (see the module docs).
pub fn run_one(ctx: &Context, section: (f64, f64), model: Model, time_scaled: bool) -> Result<Run> {
    let (start, goal) = (Vector3::zeros(), Vector3::x());
    let predictor: SharedPredictor = match model {
        Model::Section => ctx.section,
        Model::SectionClearance(_) => ctx.section_clearance,
    };
    let delta = match model {
        Model::Section => 0.0,
        Model::SectionClearance(d) => d,
    };
    let p = predictor.predict(Section::from(section), delta)?;
    // The sweep's own term (centre (0.5, 0, 0), fallback turn +y); time scaling as the
    // planner applies it, through the detour point `(0.5, lambda'_2 + Delta)` (the path does
    // not depend on it: only the duration the movement is given does). RC(lambda') asks for
    // no clearance: its duration comes from the section's own top, as in the sweep.
    let term = sweep_term(&p)?;
    let tau = match (time_scaled, model) {
        (false, _) => 1.0,
        (true, Model::Section) => sweep_tau(section.1)?,
        (true, Model::SectionClearance(d)) => {
            time_scaling(&start, &goal, &[Vector3::new(0.5, section.1 + d, 0.0)])?
        }
    };
    let traj = ctx.dmp.rollout_time_scaled(&start, &goal, tau, &term)?;
    let ellipse = Ellipse::new(
        Vector2::new(0.5, 0.0),
        Vector2::new(section.0, section.1),
        0.0,
    )?;
    let clearance = traj
        .positions
        .iter()
        .map(|q| ellipse.signed_distance(&Vector2::new(q.x, q.y)))
        .fold(f64::INFINITY, f64::min);
    let convergence = traj
        .final_position()
        .map_or(f64::INFINITY, |q| (q - goal).norm());
    Ok(Run {
        section,
        model,
        time_scaling: time_scaled,
        clearance,
        convergence,
    })
}

/// All runs: every familiar ellipse x [`Model::all`] x {with, without time scaling}, in
/// parallel, in a fixed order.
pub fn runs(ctx: &Context) -> Result<Vec<Run>> {
    let settings: Vec<(Model, bool)> = Model::all()
        .into_iter()
        .flat_map(|m| [(m, true), (m, false)])
        .collect();
    let jobs: Vec<((f64, f64), Model, bool)> = settings
        .iter()
        .flat_map(|&(m, ts)| ctx.familiar.iter().map(move |&s| (s, m, ts)))
        .collect();
    ctx.progress.stage("familiar", jobs.len() as u64);
    let runs = jobs
        .par_iter()
        .map(|&(s, m, ts)| {
            let r = run_one(ctx, s, m, ts);
            ctx.progress.advance(1);
            r
        })
        .collect::<Result<Vec<_>>>();
    ctx.progress.finish();
    runs
}

/// Runs Fig. 7: [`runs`], then [`report`].
pub fn run(ctx: &Context) -> Result<Outcome> {
    report(ctx, &runs(ctx)?)
}

/// The table of every setting of `all`, its clearance and convergence box groups.
fn settings(ctx: &Context, all: &[Run]) -> (Table, Vec<BoxGroup>, Vec<BoxGroup>) {
    let mut t = Table::new(
        format!(
            "Fig. 7: {} familiar ellipses per setting (paper: 0 collisions in 1,200; convergence <= 3 cm with time scaling at Delta = 0.25)",
            ctx.familiar.len()
        ),
        &[
            "model",
            "time scaling",
            "runs",
            "collisions",
            "clearance mean [m]",
            "clearance median [m]",
            "clearance min [m]",
            "clearance max [m]",
            "convergence mean [m]",
            "convergence max [m]",
        ],
    );
    let mut clearance_groups = Vec::new();
    let mut convergence_groups = Vec::new();
    for model in Model::all() {
        let mut cg = BoxGroup {
            name: model.name(),
            boxes: vec![],
        };
        let mut vg = cg.clone();
        for ts in [true, false] {
            let sel: Vec<&Run> = all
                .iter()
                .filter(|r| r.model == model && r.time_scaling == ts)
                .collect();
            let c: Vec<f64> = sel.iter().map(|r| r.clearance).collect();
            let v: Vec<f64> = sel.iter().map(|r| r.convergence).collect();
            t.push(vec![
                model.name(),
                if ts { "with" } else { "without" }.into(),
                sel.len().to_string(),
                sel.iter().filter(|r| r.collided()).count().to_string(),
                metres(mean(&c)),
                metres(median(&c)),
                metres(min(&c)),
                metres(max(&c)),
                metres(mean(&v)),
                metres(max(&v)),
            ]);
            let color = if ts { BLACK } else { WITHOUT };
            cg.boxes.push((color, c));
            vg.boxes.push((color, v));
        }
        clearance_groups.push(cg);
        convergence_groups.push(vg);
    }
    (t, clearance_groups, convergence_groups)
}

/// Fig. 7 of `all` (the runs of [`runs`]): the table of every setting, the two box-plot
/// figures and the targets.
pub fn report(ctx: &Context, all: &[Run]) -> Result<Outcome> {
    let mut out = Outcome::new(Experiment::Familiar);
    let (t, clearance_groups, convergence_groups) = settings(ctx, all);
    out.table(ctx, "fig7", t)?;
    let legend = vec![
        (BLACK, "with time scaling".to_string()),
        (WITHOUT, "without time scaling".to_string()),
    ];
    BoxChart {
        title: "Fig. 7a clearance to the obstacle: vertical [m], per model".into(),
        groups: clearance_groups,
        legend: legend.clone(),
        reference: Some(0.0),
    }
    .draw(&out.figure(ctx, "fig7a_clearance.png"), 1200, 600)?;
    BoxChart {
        title: "Fig. 7b convergence to the goal: vertical [m], per model".into(),
        groups: convergence_groups,
        legend,
        reference: Some(0.03),
    }
    .draw(&out.figure(ctx, "fig7b_convergence.png"), 1200, 600)?;

    let collisions = all.iter().filter(|r| r.collided()).count();
    out.check(
        format!("0 collisions in {} runs (paper: 0 in 1,200)", all.len()),
        format!("{collisions} collisions"),
        collisions == 0,
    );
    let worst: Vec<f64> = all
        .iter()
        .filter(|r| r.time_scaling && r.model == Model::SectionClearance(0.25))
        .map(|r| r.convergence)
        .collect();
    out.check(
        "with time scaling, convergence <= 3 cm at Delta = 0.25 (paper: at most 3 cm)",
        format!("max {}", metres(max(&worst))),
        max(&worst) <= 0.03,
    );
    out.notes.push(
        "Each run is the sweep's scenario as a 3-D runtime rollout in the plane z = 0; the obstacle is the ellipse's cylinder along z (distance = exact signed distance to the ellipse in the plane); the dead-zone-free fallback turn is +y.".into(),
    );
    Ok(out)
}
