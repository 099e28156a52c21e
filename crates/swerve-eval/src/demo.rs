//! The end-to-end demonstration (`swerve demo`, Fig. 1): a table-top scene seen by the
//! synthetic depth camera, run through perception, decision and action, and measured against
//! the true solids.
//!
//! The scene: three objects on a table across a straight 0.9 m reach 12 cm above it. The
//! first, a tall bottle standing on the path, has its centre above the path: left to itself,
//! the avoidance term turns away from the centre, i.e. down into the table; the cost rings
//! route it round. The second, a box, stands on the path too; the third, a ball, sits off it.

use std::path::Path;

use nalgebra::{Matrix3, Vector3};
use swerve::action::dmp::{Dmp, DmpParams};
use swerve::decision::cost_rings::TableConstraint;
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve::perception::dilation::EndEffectorBox;
use swerve::perception::pipeline::{PerceptionOptions, perceive};
use swerve::perception::synthetic::{
    Solid, SyntheticCamera, SyntheticFrame, SyntheticScene, TableTop, render, tabletop_view,
};
use swerve::planner::{ParameterPredictor, Plan, PlanRequest, Planner, PlannerOptions};

use crate::error::Result;
use crate::plot::scene::SceneFigure;
use crate::report::{Table, metres};
use crate::truth::box_clearance;

/// A table-top task: the world the camera sees, the reach, the end-effector.
#[derive(Debug, Clone)]
pub struct TabletopTask {
    /// Name in reports.
    pub name: String,
    /// What the camera renders.
    pub scene: SyntheticScene,
    /// Start of the reach.
    pub start: Vector3<f64>,
    /// Goal of the reach.
    pub goal: Vector3<f64>,
    /// Half-extents of the end-effector's box.
    pub end_effector: Vector3<f64>,
    /// Requested clearance.
    pub clearance: f64,
    /// Camera noise seed.
    pub seed: u64,
}

impl TabletopTask {
    /// The frame the synthetic camera sees from [`tabletop_view`].
    pub fn render(&self) -> Result<SyntheticFrame> {
        let pose = tabletop_view()?;
        Ok(render(
            &self.scene,
            &SyntheticCamera::kinect(pose, self.seed),
        )?)
    }

    /// Perception of `frame` (table and unified ellipsoids, world frame) as the request for
    /// this task's reach; the end-effector's half-height is the table margin.
    pub fn perceive(&self, frame: &SyntheticFrame) -> Result<PlanRequest> {
        let mut perception = PerceptionOptions {
            camera_pose: Some(frame.camera_pose),
            ..PerceptionOptions::default()
        };
        perception.end_effector = EndEffectorBox::axis_aligned(self.end_effector);
        let seen = perceive(&frame.cloud, &perception)?;
        let table = seen
            .table
            .map(|t| TableConstraint::new(t.normal, t.offset, self.end_effector.z))
            .transpose()?;
        Ok(PlanRequest {
            start: self.start,
            goal: self.goal,
            clearance: self.clearance,
            obstacles: seen.obstacles.iter().map(|o| o.ellipsoid).collect(),
            table,
            workspace: None,
        })
    }
}

/// The demo's task.
pub fn demo_task() -> TabletopTask {
    let up = Matrix3::identity();
    TabletopTask {
        name: "demo".into(),
        scene: SyntheticScene {
            table: Some(TableTop::level()),
            objects: vec![
                Solid::Cylinder {
                    center: Vector3::new(-0.22, 0.0, 0.13),
                    radius: 0.035,
                    half_height: 0.13,
                    rotation: up,
                },
                Solid::Cuboid {
                    center: Vector3::new(0.08, 0.02, 0.07),
                    half_extents: Vector3::new(0.05, 0.07, 0.07),
                    rotation: up,
                },
                Solid::Ellipsoid(Ellipsoid {
                    center: Vector3::new(0.3, -0.16, 0.05),
                    semi_axes: Vector3::new(0.05, 0.05, 0.05),
                    rotation: up,
                }),
            ],
        },
        start: Vector3::new(-0.45, 0.0, 0.12),
        goal: Vector3::new(0.45, 0.0, 0.12),
        end_effector: Vector3::new(0.03, 0.03, 0.04),
        clearance: 0.1,
        seed: 7,
    }
}

/// The outcome of a table-top task.
#[derive(Debug, Clone)]
pub struct TabletopOutcome {
    /// The plan, made from what the camera saw.
    pub plan: Plan,
    /// Per true solid, the end-effector box's clearance along the pre-planned path (m).
    pub preplanned_clearance: Vec<f64>,
    /// The same along the modulated path (m).
    pub modulated_clearance: Vec<f64>,
    /// Lowest height of the end-effector box's bottom above the table along the modulated
    /// path (m; negative: into the table).
    pub table_clearance: f64,
    /// Points the camera saw.
    pub points: usize,
}

/// Renders the task with the synthetic camera, perceives the table and the objects, plans,
/// and measures both paths against the true solids.
pub fn run_tabletop<P: ParameterPredictor + ?Sized>(
    task: &TabletopTask,
    dmp: &Dmp,
    predictor: &P,
    options: PlannerOptions,
) -> Result<TabletopOutcome> {
    let frame = task.render()?;
    let request = task.perceive(&frame)?;
    let plan = Planner {
        dmp,
        predictor,
        options,
    }
    .plan(&request)?;
    let measure = |path: &[Vector3<f64>]| -> Vec<f64> {
        task.scene
            .objects
            .iter()
            .map(|s| box_clearance(path, s, &task.end_effector))
            .collect()
    };
    let table_top = task.scene.table.map_or(f64::NEG_INFINITY, |t| t.center.z);
    let table_clearance = plan
        .modulated
        .positions
        .iter()
        .map(|p| p.z - task.end_effector.z - table_top)
        .fold(f64::INFINITY, f64::min);
    Ok(TabletopOutcome {
        preplanned_clearance: measure(&plan.preplanned.positions),
        modulated_clearance: measure(&plan.modulated.positions),
        table_clearance,
        points: frame
            .cloud
            .points()
            .iter()
            .filter(|p| p.x.is_finite())
            .count(),
        plan,
    })
}

/// The paper's Table III layout for one task: pre-planned vs modulated.
pub fn table_iii_rows(
    name: &str,
    task: &TabletopTask,
    outcome: &TabletopOutcome,
    table: &mut Table,
) {
    for (label, per, convergence) in [
        (
            "pp.",
            &outcome.preplanned_clearance,
            outcome.plan.preplanned_metrics.convergence,
        ),
        (
            "mod.",
            &outcome.modulated_clearance,
            outcome.plan.metrics.convergence,
        ),
    ] {
        let worst = per.iter().copied().fold(f64::INFINITY, f64::min);
        let collisions = per.iter().filter(|&&c| c <= 0.0).count();
        let below = per.iter().filter(|&&c| c < task.clearance).count();
        let fail = collisions > 0;
        table.push(vec![
            name.into(),
            label.into(),
            if fail {
                format!("fail ({})", metres(worst))
            } else {
                metres(worst)
            },
            if fail {
                "fail".into()
            } else {
                metres(convergence)
            },
            format!("{collisions} & {below}"),
        ]);
    }
}

/// Runs the demo: writes `demo.png` (the plan) in `out` and returns its Table III.
pub fn run_demo<P: ParameterPredictor + ?Sized>(
    out: &Path,
    predictor: &P,
) -> Result<(TabletopOutcome, Table)> {
    let task = demo_task();
    let dmp = Dmp::straight_line(DmpParams::default())?;
    let outcome = run_tabletop(&task, &dmp, predictor, PlannerOptions::default())?;
    let mut table = Table::new(
        format!(
            "swerve demo: {} objects seen in {} points, clearance requested {} m (true solids, end-effector box)",
            task.scene.objects.len(),
            outcome.points,
            task.clearance
        ),
        &[
            "scene",
            "path",
            "clearance [m]",
            "convergence [m]",
            "collisions & below clearance",
        ],
    );
    table_iii_rows("table-top", &task, &outcome, &mut table);
    SceneFigure::from_plan(&outcome.plan, "swerve demo").draw(&out.join("demo.png"))?;
    Ok((outcome, table))
}

#[cfg(test)]
mod tests {
    use super::*;
    use swerve::decision::regressor_chain::CouplingParameters;

    struct Fixed;
    impl ParameterPredictor for Fixed {
        fn predict(&self, _: (f64, f64), _: f64) -> swerve::Result<CouplingParameters> {
            Ok(CouplingParameters {
                alpha: 1000.0,
                psi: 1.0,
                kappa: 30.0,
            })
        }
    }

    #[test]
    fn demo_runs_end_to_end() {
        let dir = std::env::temp_dir().join(format!("swerve-demo-{}", std::process::id()));
        let (outcome, table) = run_demo(&dir, &Fixed).unwrap();
        eprintln!("{}", table.to_markdown());
        eprintln!(
            "{:?} {:?} table {}",
            outcome.preplanned_clearance, outcome.modulated_clearance, outcome.table_clearance
        );
        assert_eq!(outcome.plan.obstacles.len(), 3);
        assert!(outcome.preplanned_clearance.iter().any(|&c| c < 0.0));
        assert!(dir.join("demo.png").exists());
    }
}
