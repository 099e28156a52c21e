//! The end-to-end demonstration (`swerve demo`, Fig. 1): a table-top scene seen by the
//! synthetic depth camera, run through perception, decision and action, and measured against
//! the true solids.
//!
//! The scene: three objects on a table across a straight 0.9 m reach 12 cm above it. The
//! first, a tall bottle standing on the path, has its centre above the path: left to itself,
//! the avoidance term turns away from the centre, i.e. down into the table; the cost rings
//! route it round. The second, a box, stands on the path too; the third, a ball, sits off it.
//!
//! With the arm ([`DemoOptions::arm`], the default of `swerve demo`), a Franka Emika Panda
//! stands on the table and executes the motion, set up as `swerve reproduce arm` sets it up
//! ([`crate::experiment::arm`]): the plan is made for its hand's collision box, with the arm's
//! own base column as one more obstacle (drawn with the others), and the whole arm's clearance
//! to the true solids is measured beside the box's.

use std::path::{Path, PathBuf};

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
use crate::experiment::arm::{Arm, ArmSummary, run_scene};
use crate::plot::arm::ArmPose;
use crate::plot::scene::{DrawFrame, FigureOptions, SceneFigure};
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
        let mut perception = PerceptionOptions::default();
        perception.camera_pose = Some(frame.camera_pose);
        perception.end_effector = EndEffectorBox::axis_aligned(self.end_effector);
        let seen = perceive(&frame.cloud, &perception)?;
        let table = seen
            .table
            .map(|t| TableConstraint::new(t.normal, t.offset, self.end_effector.z))
            .transpose()?;
        Ok(PlanRequest {
            start: self.start,
            goal: self.goal,
            requested_clearance: self.clearance,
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
    let points = frame
        .cloud
        .points()
        .iter()
        .filter(|p| p.x.is_finite())
        .count();
    Ok(measure_tabletop(task, plan, points))
}

/// Both paths of `plan` measured against the task's true solids with its end-effector box.
pub fn measure_tabletop(task: &TabletopTask, plan: Plan, points: usize) -> TabletopOutcome {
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
    TabletopOutcome {
        preplanned_clearance: measure(&plan.preplanned.positions),
        modulated_clearance: measure(&plan.modulated.positions),
        table_clearance,
        points,
        plan,
    }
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

/// How the demo runs and draws.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DemoOptions {
    /// The figure's frame and 3-D view.
    pub figure: FigureOptions,
    /// Whether a Panda executes the motion (the plan is then made for its hand's box).
    pub arm: bool,
}

impl Default for DemoOptions {
    fn default() -> Self {
        Self {
            figure: FigureOptions::default(),
            arm: true,
        }
    }
}

/// The Panda's part of the demo.
#[derive(Debug, Clone)]
pub struct DemoArm {
    /// The robot's name.
    pub robot: String,
    /// Where its base stands (world, m).
    pub base: Vector3<f64>,
    /// The hand's box half-extents the plan was made for (m).
    pub hand: Vector3<f64>,
    /// The motion with the null-space avoidance of the links.
    pub summary: ArmSummary,
    /// The same without it.
    pub without_avoidance: ArmSummary,
    /// The name of the link that came closest (avoidance on).
    pub closest_link: String,
}

/// What the demo made.
#[derive(Debug, Clone)]
pub struct Demo {
    /// The plan and its measures.
    pub outcome: TabletopOutcome,
    /// Its Table III.
    pub table: Table,
    /// The arm's execution, if the demo has a robot.
    pub arm: Option<DemoArm>,
    /// The figure written.
    pub figure: PathBuf,
}

/// How many instants of the arm the figure shows.
const ARM_INSTANTS: usize = 5;

/// Runs the demo: writes `demo.png` (the plan, and the arm at a few instants if it has one)
/// in `out` and returns its Table III. With the arm, the plan is made for the Panda's hand
/// box (as `swerve reproduce arm` makes it) and the clearances are the box's and the links'.
pub fn run_demo<P: ParameterPredictor + ?Sized>(
    out: &Path,
    predictor: &P,
    options: DemoOptions,
) -> Result<Demo> {
    let task = demo_task();
    let dmp = Dmp::straight_line(DmpParams::default())?;
    let (task, outcome, arm, poses) = if options.arm {
        let arms = [Arm::new(-1.0)?, Arm::new(1.0)?];
        let run = run_scene(&dmp, predictor, &arms, "demo", &task)?;
        let arm = &arms[run.side];
        let task = TabletopTask {
            end_effector: arm.half_extents(),
            ..task
        };
        let motion = &run.runs[1].0;
        let n = motion.q.len().max(1);
        let poses: Vec<ArmPose> = (0..ARM_INSTANTS)
            .filter_map(|i| motion.q.get(i * (n - 1) / (ARM_INSTANTS - 1)))
            .map(|q| arm.pose(q))
            .collect();
        let [(_, off), (_, on)] = &run.runs;
        let demo_arm = DemoArm {
            robot: arm.robot.name.clone(),
            base: arm.robot.base.translation.vector,
            hand: task.end_effector,
            summary: *on,
            without_avoidance: *off,
            closest_link: arm
                .robot
                .links
                .get(on.closest_link)
                .map_or_else(String::new, |l| l.name.clone()),
        };
        let outcome = measure_tabletop(&task, run.plan, run.points);
        (task, outcome, Some(demo_arm), poses)
    } else {
        let outcome = run_tabletop(&task, &dmp, predictor, PlannerOptions::default())?;
        (task, outcome, None, Vec::new())
    };
    let mut table = Table::new(
        format!(
            "swerve demo: {} objects seen in {} points, clearance requested {} m (true solids, {})",
            task.scene.objects.len(),
            outcome.points,
            task.clearance,
            if arm.is_some() {
                "the Panda's hand box"
            } else {
                "end-effector box"
            }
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
    let figure = out.join("demo.png");
    demo_figure(&outcome.plan, &poses, options.figure).draw(&figure)?;
    Ok(Demo {
        outcome,
        table,
        arm,
        figure,
    })
}

/// The demo's figure: the plan, and the arm at a few instants over it.
fn demo_figure(plan: &Plan, poses: &[ArmPose], options: FigureOptions) -> SceneFigure {
    let title = if poses.is_empty() {
        "swerve demo".to_string()
    } else {
        format!("swerve demo, the Panda at {} instants", poses.len())
    };
    let mut fig = SceneFigure::from_plan(plan, &title, options);
    fig.arm = match options.frame {
        DrawFrame::World => poses.to_vec(),
        DrawFrame::Local => poses.iter().map(|p| p.to_local(&plan.frame)).collect(),
    };
    fig
}

#[cfg(test)]
mod tests {
    use super::*;
    use swerve::decision::regressor_chain::CouplingParameters;

    struct Fixed;
    impl ParameterPredictor for Fixed {
        fn predict(
            &self,
            _: swerve::decision::Section,
            _: f64,
        ) -> swerve::Result<CouplingParameters> {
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
        let options = DemoOptions {
            arm: false,
            ..DemoOptions::default()
        };
        let Demo { outcome, table, .. } = run_demo(&dir, &Fixed, options).unwrap();
        eprintln!("{}", table.to_markdown());
        eprintln!(
            "{:?} {:?} table {}",
            outcome.preplanned_clearance, outcome.modulated_clearance, outcome.table_clearance
        );
        assert_eq!(outcome.plan.obstacles.len(), 3);
        assert!(outcome.preplanned_clearance.iter().any(|&c| c < 0.0));
        assert!(dir.join("demo.png").exists());
    }

    #[test]
    fn the_demo_s_panda_follows_the_motion_and_is_drawn() {
        let dir = std::env::temp_dir().join(format!("swerve-demo-arm-{}", std::process::id()));
        let demo = run_demo(&dir, &Fixed, DemoOptions::default()).unwrap();
        let arm = demo.arm.as_ref().unwrap();
        assert_eq!(arm.robot, "panda");
        // The plan is the hand box's: the Panda's box, not the hand-set one.
        assert!(arm.hand.x > 0.1, "{:?}", arm.hand);
        assert!(arm.summary.link_clearance.is_finite());
        assert!(arm.summary.unreachable > 0 || arm.summary.position_error < 1e-3);
        assert!(demo.figure.exists());
        // The figure holds the arm at five instants; in the local frame too, moved with it.
        let poses: Vec<ArmPose> = (0..ARM_INSTANTS)
            .map(|k| ArmPose {
                capsules: vec![(
                    demo.outcome.plan.frame.origin() + Vector3::z() * k as f64,
                    Vector3::zeros(),
                    0.05,
                )],
                skeleton: vec![*demo.outcome.plan.frame.origin()],
            })
            .collect();
        let local = FigureOptions {
            frame: DrawFrame::Local,
            view: None,
        };
        let fig = demo_figure(&demo.outcome.plan, &poses, local);
        assert_eq!(fig.arm.len(), ARM_INSTANTS);
        assert!(fig.arm[0].skeleton[0].norm() < 1e-12);
        assert!((fig.arm[2].capsules[0].0 - Vector3::z() * 2.0).norm() < 1e-12);
        std::fs::remove_dir_all(&dir).ok();
    }
}
