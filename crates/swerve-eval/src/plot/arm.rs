//! The arm at a few instants over the scene (issue 15): drawn as a [`SceneFigure`] in the
//! world frame (top, side and 3-D views, the common palette and legend), with the
//! end-effector path, the obstacles and the table. Each capsule of the arm is drawn as its
//! projection, the convex hull of its two end circles (a thick segment in 3-D); the instants
//! go from light to dark. [`SceneFigure::with_arm`] draws the arm over a plan's figure
//! instead, in the frame the plan's figure is drawn in.

use std::path::Path;

use nalgebra::Vector3;
use plotters::coord::Shift;
use plotters::prelude::{DrawingArea, DrawingBackend};
use swerve::geometry::ellipsoid::Ellipsoid;

use crate::error::Result;
use crate::plot::palette::MODULATED;
use crate::plot::scene::{DrawFrame, PathLayer, SceneFigure, TablePlane};
use crate::plot::{Figure, render};

/// The arm at one instant, in the world.
#[derive(Debug, Clone, Default)]
pub struct ArmPose {
    /// The capsules: axis ends and radius.
    pub capsules: Vec<(Vector3<f64>, Vector3<f64>, f64)>,
    /// The chain frames' origins, base first, then the TCP.
    pub skeleton: Vec<Vector3<f64>>,
}

impl ArmPose {
    /// The pose in `frame`'s local coordinates.
    pub fn to_local(&self, frame: &swerve::action::frame::LocalFrame) -> Self {
        let at = |p: &Vector3<f64>| frame.to_local_point(p);
        Self {
            capsules: self
                .capsules
                .iter()
                .map(|(p, q, r)| (at(p), at(q), *r))
                .collect(),
            skeleton: self.skeleton.iter().map(at).collect(),
        }
    }
}

impl SceneFigure {
    /// Adds the arm at a few instants (`poses`, world frame) to the figure of `plan`, in the
    /// figure's frame.
    pub fn with_arm(mut self, plan: &swerve::planner::Plan, poses: &[ArmPose]) -> Self {
        self.arm = match self.frame {
            DrawFrame::World => poses.to_vec(),
            DrawFrame::Local => poses.iter().map(|p| p.to_local(&plan.frame)).collect(),
        };
        self
    }
}

/// What to draw.
#[derive(Debug, Clone, Default)]
pub struct ArmFigure {
    /// Caption.
    pub title: String,
    /// The arm at a few instants, in time order.
    pub poses: Vec<ArmPose>,
    /// The end-effector path.
    pub path: Vec<Vector3<f64>>,
    /// Obstacles.
    pub ellipsoids: Vec<Ellipsoid>,
    /// The table top's height, if any.
    pub table_z: Option<f64>,
}

impl ArmFigure {
    /// Draws the figure as PNG (or SVG by extension), 1950 x 700 px.
    pub fn draw(&self, path: &Path) -> Result<()> {
        render(self, path, (1950, 700))
    }

    /// The scene figure it is: the world frame, the end-effector path with its start and
    /// end, the obstacles, the table and the arm.
    pub fn scene(&self) -> SceneFigure {
        SceneFigure {
            title: self.title.clone(),
            frame: DrawFrame::World,
            paths: vec![PathLayer {
                label: "end-effector path".into(),
                points: self.path.clone(),
                color: MODULATED,
            }],
            ellipsoids: self.ellipsoids.clone(),
            start: self.path.first().copied(),
            goal: self.path.last().copied(),
            table: self.table_z.map(TablePlane::level),
            arm: self.poses.clone(),
            ..SceneFigure::default()
        }
    }
}

impl Figure for ArmFigure {
    fn draw_on<DB: DrawingBackend>(
        &self,
        root: DrawingArea<DB, Shift>,
    ) -> std::result::Result<(), String> {
        self.scene().draw_on(root)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_an_arm_with_content() {
        let dir = std::env::temp_dir().join(format!("swerve-arm-plot-{}", std::process::id()));
        let pose = |x: f64| ArmPose {
            capsules: vec![
                (
                    Vector3::new(0.0, 0.0, 0.0),
                    Vector3::new(0.0, 0.0, 0.33),
                    0.09,
                ),
                (
                    Vector3::new(0.0, 0.0, 0.33),
                    Vector3::new(x, 0.0, 0.6),
                    0.08,
                ),
                (Vector3::new(x, 0.0, 0.6), Vector3::new(x, 0.1, 0.2), 0.05),
            ],
            skeleton: vec![
                Vector3::zeros(),
                Vector3::new(0.0, 0.0, 0.33),
                Vector3::new(x, 0.0, 0.6),
                Vector3::new(x, 0.1, 0.2),
            ],
        };
        let fig = ArmFigure {
            title: "test".into(),
            poses: vec![pose(0.2), pose(0.4)],
            path: (0..=20)
                .map(|i| Vector3::new(0.2 + 0.01 * i as f64, 0.1, 0.2))
                .collect(),
            ellipsoids: vec![
                Ellipsoid::axis_aligned(Vector3::new(0.3, 0.2, 0.1), Vector3::new(0.05, 0.05, 0.1))
                    .unwrap(),
            ],
            table_z: Some(0.0),
        };
        let path = dir.join("arm.png");
        fig.draw(&path).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        assert!(bytes.len() > 20_000, "{} bytes", bytes.len());
        std::fs::remove_dir_all(&dir).ok();
    }
}
