//! A scene figure: what is drawn (paths, obstacles, P-plane sections, detour points, start,
//! goal, the table, the arm at a few instants), in which frame, and the ranges of its panels.
//! The panels themselves are drawn by [`super::views`] (top and side views) and
//! [`super::view3d`] (the 3-D view).
//!
//! A plan ([`SceneFigure::from_plan`]) is drawn in the scene's world frame by default, the
//! frame its file is written in: the paths as planned, the ellipsoids as given, the detour
//! points and sections (decided in the DMP's local frame, Sec. II-A) taken back to the world
//! with the plan's [`LocalFrame`], the table where it is. [`DrawFrame::Local`] draws the DMP's
//! local frame instead (start at the origin, x along start -> goal, z up), labelled as such.
//! The top view is the frame's x-y; the side view is x-z, or y-z in the world frame when the
//! baseline runs more along y than along x, so the detour is seen across, not end-on.

use std::path::Path;
use std::str::FromStr;

use nalgebra::{Vector2, Vector3};
use plotters::prelude::RGBColor;
use swerve::action::frame::LocalFrame;
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve::planner::{Plan, ellipsoid_to_local};

use crate::error::Result;
use crate::plot::arm::ArmPose;
use crate::plot::moving::Instant;
use crate::plot::palette::{MODULATED, PREPLANNED};
use crate::plot::projection::View3d;
use crate::plot::render;

/// A path to draw.
#[derive(Debug, Clone)]
pub struct PathLayer {
    /// Legend entry.
    pub label: String,
    /// Points.
    pub points: Vec<Vector3<f64>>,
    /// Colour.
    pub color: RGBColor,
}

/// The frame a figure is drawn in; it names the axes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum DrawFrame {
    /// The scene's world frame (the coordinates of the scene file).
    #[default]
    World,
    /// The DMP's local frame: origin at the start, x along start -> goal, z up.
    Local,
}

impl DrawFrame {
    /// The name of axis `i` (0, 1, 2), with its unit.
    pub fn axis_label(self, i: usize) -> &'static str {
        match (self, i) {
            (Self::World, 0) => "world x [m]",
            (Self::World, 1) => "world y [m]",
            (Self::World, _) => "world z [m]",
            (Self::Local, 0) => "local x (start -> goal) [m]",
            (Self::Local, 1) => "local y [m]",
            (Self::Local, _) => "local z [m]",
        }
    }

    /// The short name of axis `i` (for the 3-D view's axis tips).
    pub fn axis_name(self, i: usize) -> &'static str {
        ["x", "y", "z"][i.min(2)]
    }

    /// The frame's name.
    pub fn name(self) -> &'static str {
        match self {
            Self::World => "world",
            Self::Local => "local",
        }
    }
}

impl FromStr for DrawFrame {
    type Err = String;

    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "world" => Ok(Self::World),
            "local" => Ok(Self::Local),
            _ => Err(format!("`{s}`: expected `world` or `local`")),
        }
    }
}

/// A plane surface `normal . p + offset = 0`, the normal pointing up into free space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TablePlane {
    /// Unit normal.
    pub normal: Vector3<f64>,
    /// Offset.
    pub offset: f64,
}

impl TablePlane {
    /// A level table top at height `z`.
    pub fn level(z: f64) -> Self {
        Self {
            normal: Vector3::z(),
            offset: -z,
        }
    }

    /// The surface's height at `(x, y)`, if the plane is not steeper than ~84 degrees.
    pub fn height_at(&self, x: f64, y: f64) -> Option<f64> {
        (self.normal.z.abs() > 0.1)
            .then(|| -(self.offset + self.normal.x * x + self.normal.y * y) / self.normal.z)
    }

    /// The plane in `frame`'s local coordinates.
    pub fn to_local(&self, frame: &LocalFrame) -> Self {
        Self {
            normal: frame.to_local_vector(&self.normal),
            offset: self.offset + self.normal.dot(frame.origin()),
        }
    }
}

/// How a plan is drawn.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FigureOptions {
    /// The frame (default: the world's).
    pub frame: DrawFrame,
    /// The 3-D view (default: along the baseline's normal, 30 degrees up).
    pub view: Option<View3d>,
}

/// What to draw, in the coordinates of [`SceneFigure::frame`].
#[derive(Debug, Clone, Default)]
pub struct SceneFigure {
    /// Caption of the whole figure.
    pub title: String,
    /// The frame the coordinates are in (names the axes).
    pub frame: DrawFrame,
    /// Paths, drawn in order.
    pub paths: Vec<PathLayer>,
    /// Obstacles.
    pub ellipsoids: Vec<Ellipsoid>,
    /// Closed 3-D polylines, e.g. the P-plane sections.
    pub sections: Vec<Vec<Vector3<f64>>>,
    /// Detour points.
    pub markers: Vec<Vector3<f64>>,
    /// The start, if marked.
    pub start: Option<Vector3<f64>>,
    /// The goal, if marked.
    pub goal: Option<Vector3<f64>>,
    /// The table's surface, if any.
    pub table: Option<TablePlane>,
    /// The arm at a few instants, in time order.
    pub arm: Vec<ArmPose>,
    /// The tracks of the obstacles that move (their centres over time).
    pub tracks: Vec<Vec<Vector3<f64>>>,
    /// The moving obstacles and the robot at a few instants, in time order.
    pub instants: Vec<Instant>,
    /// The 3-D view (default: along the baseline's normal, 30 degrees up).
    pub view: Option<View3d>,
}

/// Points of the ellipse `(center, semi_axes, angle)` of a P-plane section, closed.
fn section_outline(s: &swerve::geometry::section::PPlaneSection) -> Vec<Vector3<f64>> {
    let e = &s.ellipse;
    let (c, sn) = (e.angle.cos(), e.angle.sin());
    (0..=64)
        .map(|i| {
            let a = std::f64::consts::TAU * f64::from(i) / 64.0;
            let q = Vector2::new(e.semi_axes.x * a.cos(), e.semi_axes.y * a.sin());
            s.frame
                .to_space(&(e.center + Vector2::new(c * q.x - sn * q.y, sn * q.x + c * q.y)))
        })
        .collect()
}

/// The axis-aligned half-extents of an ellipsoid: `h_i = |row_i(R diag(a))|`.
pub fn ellipsoid_half_extents(e: &Ellipsoid) -> Vector3<f64> {
    let m = e.rotation * nalgebra::Matrix3::from_diagonal(&e.semi_axes);
    Vector3::from_fn(|i, _| m.row(i).norm())
}

impl SceneFigure {
    /// A plan: the pre-planned and the modulated paths, the obstacles, the P-plane sections
    /// of the engaged ones and their detour points, start and goal (the pre-planned path's
    /// end), and the table the plan kept off; in the frame `options` chooses.
    pub fn from_plan(plan: &Plan, title: &str, options: FigureOptions) -> Self {
        let frame = &plan.frame;
        let local = options.frame == DrawFrame::Local;
        // Paths and ellipsoids are world; sections and detour points are local.
        let world_point = |p: &Vector3<f64>| {
            if local { frame.to_local_point(p) } else { *p }
        };
        let local_point = |p: &Vector3<f64>| {
            if local { *p } else { frame.to_world_point(p) }
        };
        let path = |t: &swerve::action::trajectory::Trajectory| -> Vec<Vector3<f64>> {
            t.positions.iter().map(world_point).collect()
        };
        let table = plan.table.map(|t| {
            let plane = TablePlane {
                normal: t.normal,
                offset: t.offset,
            };
            if local { plane.to_local(frame) } else { plane }
        });
        Self {
            title: format!(
                "{title}: clearance {:.3} m (pre-planned {:.3}), convergence {:.1} mm, tau {:.2}",
                plan.metrics.min_clearance,
                plan.preplanned_metrics.min_clearance,
                plan.metrics.convergence * 1e3,
                plan.time_scale
            ),
            frame: options.frame,
            paths: vec![
                PathLayer {
                    label: "pre-planned".into(),
                    points: path(&plan.preplanned),
                    color: PREPLANNED,
                },
                PathLayer {
                    label: "modulated".into(),
                    points: path(&plan.modulated),
                    color: MODULATED,
                },
            ],
            ellipsoids: plan
                .obstacles
                .iter()
                .map(|o| {
                    if local {
                        ellipsoid_to_local(frame, &o.ellipsoid)
                    } else {
                        o.ellipsoid
                    }
                })
                .collect(),
            sections: plan
                .obstacles
                .iter()
                .filter_map(|o| o.section.as_ref())
                .map(|s| section_outline(s).iter().map(local_point).collect())
                .collect(),
            markers: plan
                .obstacles
                .iter()
                .filter_map(|o| o.route.as_ref().map(|r| local_point(&r.detour)))
                .collect(),
            start: Some(world_point(frame.origin())),
            goal: plan.preplanned.positions.last().map(world_point),
            table,
            arm: Vec::new(),
            tracks: Vec::new(),
            instants: Vec::new(),
            view: options.view,
        }
    }

    /// Draws the figure as PNG (or SVG if the path ends in `.svg`), 1950 x 700 px: top,
    /// side and 3-D views.
    pub fn draw(&self, path: &Path) -> Result<()> {
        render(self, path, (1950, 700))
    }

    /// The start and the goal of the motion: the marked ones, else the first path's ends.
    pub fn ends(&self) -> Option<(Vector3<f64>, Vector3<f64>)> {
        let first = self.paths.first()?;
        let start = self.start.or_else(|| first.points.first().copied())?;
        let goal = self.goal.or_else(|| first.points.last().copied())?;
        Some((start, goal))
    }

    /// The side view's horizontal axis: x, or y when the (world-frame) baseline runs more
    /// along y than along x.
    pub fn side_axis(&self) -> usize {
        match self.ends() {
            Some((s, g)) if (g.y - s.y).abs() > (g.x - s.x).abs() => 1,
            _ => 0,
        }
    }

    /// The 3-D view: the chosen one, else along the baseline's normal, 30 degrees up.
    pub fn view_3d(&self) -> View3d {
        self.view.unwrap_or_else(|| {
            View3d::along_normal_of(&self.ends().map_or(Vector3::x(), |(s, g)| g - s))
        })
    }

    /// The bounding box of everything drawn (the table's surface under it included), or
    /// `None` for an empty figure.
    pub fn extent(&self) -> Option<(Vector3<f64>, Vector3<f64>)> {
        let mut lo = Vector3::repeat(f64::INFINITY);
        let mut hi = Vector3::repeat(f64::NEG_INFINITY);
        let mut add = |p: &Vector3<f64>, r: &Vector3<f64>| {
            if p.iter().all(|v| v.is_finite()) {
                lo = lo.inf(&(p - r));
                hi = hi.sup(&(p + r));
            }
        };
        let zero = Vector3::zeros();
        let points = self
            .paths
            .iter()
            .flat_map(|l| l.points.iter())
            .chain(self.sections.iter().flatten())
            .chain(&self.markers)
            .chain(self.start.iter())
            .chain(self.goal.iter())
            .chain(self.arm.iter().flat_map(|a| a.skeleton.iter()))
            .chain(self.tracks.iter().flatten())
            .chain(self.instants.iter().map(|i| &i.robot));
        for p in points {
            add(p, &zero);
        }
        let moments = self.instants.iter().flat_map(|i| i.obstacles.iter());
        for e in self.ellipsoids.iter().chain(moments) {
            add(&e.center, &ellipsoid_half_extents(e));
        }
        for (p, q, r) in self.arm.iter().flat_map(|a| a.capsules.iter()) {
            add(p, &Vector3::repeat(*r));
            add(q, &Vector3::repeat(*r));
        }
        if !lo.iter().all(|v| v.is_finite()) {
            return None;
        }
        if let Some(z) = self
            .table
            .and_then(|t| t.height_at((lo.x + hi.x) / 2.0, (lo.y + hi.y) / 2.0))
        {
            lo.z = lo.z.min(z - 0.02);
            hi.z = hi.z.max(z);
        }
        Some((lo, hi))
    }

    /// The ranges of the 2-D panel of axes `(a, b)` whose plot is `aspect` times wider than
    /// high: everything drawn, with equal scales on both axes (the shorter span padded) and a
    /// 5 % margin.
    pub fn panel_ranges(&self, a: usize, b: usize, aspect: f64) -> ((f64, f64), (f64, f64)) {
        let Some((lo, hi)) = self.extent() else {
            return ((-0.1, 1.1), (-0.5, 0.5));
        };
        let (w, h) = (hi[a] - lo[a], hi[b] - lo[b]);
        let width = w.max(h * aspect).max(0.1) * 1.1;
        let height = width / aspect;
        let (ca, cb) = ((lo[a] + hi[a]) / 2.0, (lo[b] + hi[b]) / 2.0);
        (
            (ca - width / 2.0, ca + width / 2.0),
            (cb - height / 2.0, cb + height / 2.0),
        )
    }

    /// The 3-D view's cube: its centre and side (the largest span, 5 % margin).
    pub fn cube(&self) -> (Vector3<f64>, f64) {
        match self.extent() {
            Some((lo, hi)) => ((lo + hi) / 2.0, ((hi - lo).max() * 1.05).max(0.1)),
            None => (Vector3::zeros(), 1.0),
        }
    }
}

#[cfg(test)]
mod tests;
