//! Table III: table-top scenes seen by the synthetic depth camera, perceived, planned, and
//! measured against the true solids (Sec. V-D, Figs 1 and 9).
//!
//! Each scene (a regular box, an irregular pile of bottles, six obstacles in clutter) stands
//! on the table of [`SyntheticScene::tabletop`] (top at `z = 0`) in front of the camera of
//! [`swerve::perception::synthetic::tabletop_view`]; the end-effector reaches from
//! `(-0.45, 0, 0.12)` to `(0.45, 0, 0.12)` (the clutter: `(-0.55, 0, 0.12)` to
//! `(0.55, 0, 0.12)`), a straight pre-planned path through the objects.
//! [`run_tabletop`] renders one noisy, occluded frame, runs the perception pipeline (table,
//! clusters, dilation by the end-effector's box, ellipsoid fits of eq. 11), plans, and measures
//! the end-effector box along both paths against the TRUE solids ([`crate::truth`]). Both the
//! paper's method and swerve's refined planner are run.

use nalgebra::{Matrix3, Rotation3, Vector3};
use swerve::perception::synthetic::{Solid, SyntheticScene, TableTop};
use swerve::planner::PlannerOptions;

use super::{Context, Experiment, Outcome};
use crate::demo::{TabletopOutcome, TabletopTask, run_tabletop};
use crate::error::{Error, Result};
use crate::plot::scene::SceneFigure;
use crate::report::{Table, metres};

/// The requested clearance (m).
pub const CLEARANCE: f64 = 0.15;
/// Half-extents of the end-effector's box (m).
pub const END_EFFECTOR: [f64; 3] = [0.03, 0.03, 0.04];
/// Paper's Table III, modulated path: clearance and convergence per scene.
pub const PAPER_TABLE3: [(f64, f64); 3] = [(0.168, 9.58e-3), (0.163, 4.17e-3), (0.172, 1.29e-2)];
/// Paper's Table III, pre-planned path: collisions and obstacles closer than `Delta`.
pub const PAPER_PREPLANNED: [(usize, usize); 3] = [(1, 1), (1, 1), (2, 5)];

fn cuboid(c: [f64; 3], h: [f64; 3]) -> Solid {
    Solid::Cuboid {
        center: Vector3::from(c),
        half_extents: Vector3::from(h),
        rotation: Matrix3::identity(),
    }
}

/// An upright cylinder standing on the table at `(x, y)`.
fn bottle(x: f64, y: f64, radius: f64, height: f64) -> Solid {
    Solid::Cylinder {
        center: Vector3::new(x, y, height / 2.0),
        radius,
        half_height: height / 2.0,
        rotation: Matrix3::identity(),
    }
}

/// A task of Table III with `objects` on the table.
fn task(name: &str, objects: Vec<Solid>, seed: u64) -> TabletopTask {
    TabletopTask {
        name: name.into(),
        scene: SyntheticScene {
            table: Some(TableTop::level()),
            objects,
        },
        start: Vector3::new(-0.45, 0.0, 0.12),
        goal: Vector3::new(0.45, 0.0, 0.12),
        end_effector: Vector3::from(END_EFFECTOR),
        clearance: CLEARANCE,
        seed,
    }
}

impl TabletopTask {
    /// The task with the end-effector reaching from `(-x, 0, 0.12)` to `(x, 0, 0.12)`.
    fn reaching(self, x: f64) -> Self {
        Self {
            start: Vector3::new(-x, 0.0, self.start.z),
            goal: Vector3::new(x, 0.0, self.goal.z),
            ..self
        }
    }
}

/// The three tasks of Table III: (name, the paper's figure, task). Every object keeps at
/// least 0.2 m from the end-effector box at the start and at the goal, so that `Delta` can be
/// kept along the whole motion: the clutter spans 0.5 m, and its motion reaches 0.1 m
/// further on each side than the other two.
pub fn tasks(seed: u64) -> Vec<(&'static str, &'static str, TabletopTask)> {
    let lying =
        Rotation3::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2).into_inner();
    vec![
        (
            "regular",
            "Fig. 1",
            task(
                "regular",
                vec![cuboid([0.1, -0.02, 0.08], [0.06, 0.09, 0.08])],
                seed,
            ),
        ),
        (
            "irregular",
            "Fig. 9c",
            task(
                "irregular",
                vec![
                    bottle(-0.03, -0.03, 0.035, 0.22),
                    bottle(0.035, -0.005, 0.035, 0.25),
                    bottle(-0.01, 0.05, 0.03, 0.18),
                    bottle(0.045, 0.065, 0.03, 0.16),
                    Solid::Cylinder {
                        center: Vector3::new(0.0, -0.1, 0.03),
                        radius: 0.03,
                        half_height: 0.1,
                        rotation: lying,
                    },
                ],
                seed.wrapping_add(1),
            ),
        ),
        (
            "multi-obs",
            "Fig. 9b",
            task(
                "multi-obs",
                vec![
                    cuboid([-0.18, 0.03, 0.06], [0.04, 0.05, 0.06]),
                    bottle(-0.1, -0.12, 0.03, 0.2),
                    cuboid([-0.02, 0.14, 0.05], [0.05, 0.04, 0.05]),
                    bottle(0.06, -0.02, 0.035, 0.24),
                    cuboid([0.16, -0.12, 0.07], [0.05, 0.06, 0.07]),
                    bottle(0.2, 0.12, 0.03, 0.14),
                ],
                seed.wrapping_add(2),
            )
            .reaching(0.55),
        ),
    ]
}

/// Worst clearance, collisions and solids closer than `Delta`, over the true solids.
fn summary(per: &[f64]) -> (f64, usize, usize) {
    (
        per.iter().copied().fold(f64::INFINITY, f64::min),
        per.iter().filter(|&&c| c <= 0.0).count(),
        per.iter().filter(|&&c| c < CLEARANCE).count(),
    )
}

/// One Table III scene measured.
pub struct SceneRuns {
    /// The scene's name.
    pub name: &'static str,
    /// The paper's figure of it.
    pub figure: &'static str,
    /// Planned by [`PlannerOptions::paper`], then by [`PlannerOptions::default`].
    pub runs: [TabletopOutcome; 2],
}

/// Every scene of [`tasks`], planned by both methods.
pub fn measure(ctx: &Context) -> Result<Vec<SceneRuns>> {
    let all = tasks(ctx.seed);
    ctx.progress.stage("tabletop", all.len() as u64);
    let measured = all
        .iter()
        .map(|(name, figure, task)| {
            let run = |options| {
                run_tabletop(task, &ctx.dmp, ctx.section_clearance, options)
                    .map_err(|e| Error::Experiment(format!("table-top scene {name}: {e}")))
            };
            let runs = [
                run(PlannerOptions::paper())?,
                run(PlannerOptions::default())?,
            ];
            ctx.progress.advance(1);
            Ok(SceneRuns { name, figure, runs })
        })
        .collect();
    ctx.progress.finish();
    measured
}

/// Runs Table III: [`measure`], then [`report`].
pub fn run(ctx: &Context) -> Result<Outcome> {
    report(ctx, &measure(ctx)?)
}

/// Table III, its checks and a figure per scene.
pub fn report(ctx: &Context, scenes: &[SceneRuns]) -> Result<Outcome> {
    let mut out = Outcome::new(Experiment::Tabletop);
    let mut t = Table::new(
        format!(
            "Table III: pre-planned (pp.) and modulated (mod.) paths, the end-effector box against the true solids (Delta = {CLEARANCE} m)"
        ),
        &[
            "scene",
            "path",
            "obstacles perceived",
            "clearance [m]",
            "convergence [m]",
            "collisions & Delta < 0.15",
            "box bottom above table [m]",
            "paper: clearance, convergence, collisions & Delta < 0.15",
        ],
    );
    for (k, s) in scenes.iter().enumerate() {
        report_scene(&mut out, &mut t, k, s);
        SceneFigure::from_plan(
            &s.runs[1].plan,
            &format!("Table III {} ({}), swerve refined", s.name, s.figure),
            Default::default(),
        )
        .draw(&out.figure(ctx, &format!("{}.png", s.name)))?;
    }
    out.table(ctx, "table3", t)?;
    out.notes.push(format!(
        "One synthetic Kinect frame per scene (the camera of `tabletop_view`, depth noise 1.5e-3 z^2, occlusion), the perception pipeline with its defaults, end-effector box {:?} m (edges); the clearance is the exact distance (GJK, EPA where they overlap) between the end-effector box along the path and the true solids, not the fitted ellipsoids.",
        END_EFFECTOR.map(|h| 2.0 * h)
    ));
    Ok(out)
}

/// The rows and checks of scene `k`: its pre-planned path, then both modulated ones.
fn report_scene(out: &mut Outcome, t: &mut Table, k: usize, s: &SceneRuns) {
    let (name, fig, runs) = (s.name, s.figure, &s.runs);
    let seen = runs[0].plan.obstacles.len().to_string();
    let (pc, pb) = PAPER_PREPLANNED[k];
    let (worst, coll, below) = summary(&runs[0].preplanned_clearance);
    t.push(vec![
        format!("{name} ({fig})"),
        "pp.".into(),
        seen.clone(),
        if coll > 0 {
            format!("fail ({})", metres(worst))
        } else {
            metres(worst)
        },
        metres(runs[0].plan.preplanned_metrics.convergence),
        format!("{coll} & {below}"),
        "".into(),
        format!("fail, fail, {pc} & {pb}"),
    ]);
    out.check(
        format!("{name}: the pre-planned path collides"),
        format!("{coll} collisions"),
        coll > 0,
    );
    let (pcl, pcv) = PAPER_TABLE3[k];
    for (r, label) in runs
        .iter()
        .zip(["mod. (paper method)", "mod. (swerve refined)"])
    {
        let (worst, coll, below) = summary(&r.modulated_clearance);
        t.push(vec![
            format!("{name} ({fig})"),
            label.into(),
            seen.clone(),
            metres(worst),
            metres(r.plan.metrics.convergence),
            format!("{coll} & {below}"),
            metres(r.table_clearance),
            format!("{}, {}, 0 & 0", metres(pcl), metres(pcv)),
        ]);
        out.check(
            format!("{name}, {label}: collision-free, clearance >= 0.15 m to the true solids, above the table"),
            format!(
                "clearance {} m, {coll} collisions, box bottom {} m above the table",
                metres(worst),
                metres(r.table_clearance)
            ),
            coll == 0 && worst >= CLEARANCE && r.table_clearance >= 0.0,
        );
    }
}
