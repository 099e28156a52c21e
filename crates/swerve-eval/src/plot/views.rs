//! The layout of a [`SceneFigure`] (title, legend strip, top, side and 3-D views) and its two
//! orthographic 2-D panels: obstacles as the silhouettes of their ellipsoids (support points
//! in the panel's directions trace the outline of the projection), the table as the region
//! under its surface (side view), each capsule of the arm as its projection (the convex hull
//! of its two end circles). Rotated text is not drawn with the bundled font (plotters#655),
//! so the vertical axis is named in the panel's caption, the horizontal one under the axis.

use nalgebra::Vector3;
use plotters::coord::Shift;
use plotters::prelude::*;
use swerve::geometry::ellipsoid::Ellipsoid;

use crate::plot::palette::{
    DETOUR, GOAL, LegendEntry, OBSTACLE, OBSTACLE_EDGE, SECTION, START, Swatch, TABLE, TRACK,
    arm_color, draw_legend, instant_color,
};
use crate::plot::scene::SceneFigure;
use crate::plot::view3d;
use crate::plot::{Chart2d, Figure, draw_filled_outline, drawing_error};

/// Height of the legend strip (px).
const LEGEND_HEIGHT: u32 = 34;
/// Pixels a 2-D panel loses round its plot: margins and label areas (x, y).
const PANEL_FRAME: (u32, u32) = (12 * 2 + 62, 12 * 2 + 26 + 50);

/// The silhouette of an ellipsoid projected on coordinates `(a, b)`.
pub fn silhouette(e: &Ellipsoid, a: usize, b: usize) -> Vec<(f64, f64)> {
    (0..=96)
        .map(|i| {
            let phi = std::f64::consts::TAU * f64::from(i) / 96.0;
            let mut n = Vector3::zeros();
            n[a] = phi.cos();
            n[b] = phi.sin();
            let s = e.support(&n);
            (s[a], s[b])
        })
        .collect()
}

/// The outline of a capsule projected on coordinates `(a, b)`: two half circles joined.
pub fn stadium(p: &Vector3<f64>, q: &Vector3<f64>, r: f64, a: usize, b: usize) -> Vec<(f64, f64)> {
    let (p, q) = ((p[a], p[b]), (q[a], q[b]));
    let theta = (q.1 - p.1).atan2(q.0 - p.0);
    let mut out = Vec::with_capacity(50);
    for (c, from) in [
        (q, theta - std::f64::consts::FRAC_PI_2),
        (p, theta + std::f64::consts::FRAC_PI_2),
    ] {
        for i in 0..=24 {
            let phi = from + std::f64::consts::PI * f64::from(i) / 24.0;
            out.push((c.0 + r * phi.cos(), c.1 + r * phi.sin()));
        }
    }
    out
}

impl SceneFigure {
    /// One legend entry per kind of thing drawn.
    pub fn legend(&self) -> Vec<LegendEntry> {
        let mut out: Vec<LegendEntry> = self
            .paths
            .iter()
            .map(|l| LegendEntry::new(Swatch::Line(l.color, 2), l.label.clone()))
            .collect();
        if !self.ellipsoids.is_empty() {
            out.push(LegendEntry::new(Swatch::Fill(OBSTACLE), "obstacles"));
        }
        if !self.sections.is_empty() {
            out.push(LegendEntry::new(
                Swatch::Line(SECTION, 1),
                "P-plane sections",
            ));
        }
        if self.table.is_some() {
            out.push(LegendEntry::new(Swatch::Fill(TABLE), "table"));
        }
        if !self.markers.is_empty() {
            out.push(LegendEntry::new(Swatch::Cross(DETOUR), "detour points"));
        }
        if self.start.is_some() {
            out.push(LegendEntry::new(Swatch::Dot(START), "start"));
        }
        if self.goal.is_some() {
            out.push(LegendEntry::new(Swatch::Triangle(GOAL), "goal"));
        }
        if !self.arm.is_empty() {
            out.push(LegendEntry::new(
                Swatch::Fill(arm_color(self.arm.len(), self.arm.len())),
                format!("arm at {} instants (light: early)", self.arm.len()),
            ));
        }
        if !self.tracks.is_empty() {
            out.push(LegendEntry::new(Swatch::Line(TRACK, 1), "obstacle tracks"));
        }
        let n = self.instants.len();
        for (k, i) in self.instants.iter().enumerate() {
            out.push(LegendEntry::new(
                Swatch::Fill(instant_color(k, n)),
                format!("t = {:.2} s", i.time),
            ));
        }
        if n > 0 {
            out.push(LegendEntry::new(
                Swatch::Dot(instant_color(n - 1, n)),
                "robot then",
            ));
        }
        out
    }

    /// The 2-D panel of axes `(a, b)`: its chart, then the table, the obstacles, the arm, the
    /// sections and paths, and the points on top.
    fn panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        name: &str,
        a: usize,
        b: usize,
    ) -> Result<(), String> {
        let (w, h) = area.dim_in_pixel();
        let aspect = f64::from(w.saturating_sub(PANEL_FRAME.0).max(1))
            / f64::from(h.saturating_sub(PANEL_FRAME.1).max(1));
        let ranges = self.panel_ranges(a, b, aspect);
        let mut chart = self.panel_chart(area, name, a, b, ranges)?;
        if b == 2 {
            self.draw_table_region(&mut chart, a, ranges)?;
        }
        self.draw_obstacles(&mut chart, a, b)?;
        self.draw_arm(&mut chart, a, b)?;
        self.draw_lines(&mut chart, a, b)?;
        self.draw_points(&mut chart, a, b)
    }

    /// The chart of the panel of axes `(a, b)` over `ranges`, with its caption and mesh.
    fn panel_chart<'a, DB: DrawingBackend>(
        &self,
        area: &'a DrawingArea<DB, Shift>,
        name: &str,
        a: usize,
        b: usize,
        ((x0, x1), (y0, y1)): ((f64, f64), (f64, f64)),
    ) -> Result<Chart2d<'a, DB>, String> {
        let mut chart = ChartBuilder::on(area)
            .caption(
                format!("{name}, vertical: {}", self.frame.axis_label(b)),
                ("sans-serif", 19),
            )
            .margin(12)
            .x_label_area_size(50)
            .y_label_area_size(62)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(drawing_error)?;
        chart
            .configure_mesh()
            .light_line_style(WHITE.mix(0.0))
            .bold_line_style(BLACK.mix(0.12))
            .x_desc(self.frame.axis_label(a))
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 17))
            .draw()
            .map_err(drawing_error)?;
        Ok(chart)
    }

    /// In a side view (vertical axis z, horizontal `a`), the region under the table's surface
    /// across the panel's `ranges`, through the cube's centre.
    fn draw_table_region<DB: DrawingBackend>(
        &self,
        chart: &mut Chart2d<'_, DB>,
        a: usize,
        ((x0, x1), (y0, _)): ((f64, f64), (f64, f64)),
    ) -> Result<(), String> {
        let Some(t) = self.table else {
            return Ok(());
        };
        let (c, _) = self.cube();
        let at = |u: f64| {
            let mut p = c;
            p[a] = u;
            t.height_at(p.x, p.y)
        };
        if let (Some(z0), Some(z1)) = (at(x0), at(x1)) {
            chart
                .draw_series(std::iter::once(Polygon::new(
                    vec![(x0, y0.min(z0)), (x1, y0.min(z1)), (x1, z1), (x0, z0)],
                    TABLE.mix(0.35).filled(),
                )))
                .map_err(drawing_error)?;
        }
        Ok(())
    }

    /// The static obstacles' silhouettes, the obstacle tracks, and the moving obstacles'
    /// silhouettes at each instant (shaded by instant).
    fn draw_obstacles<DB: DrawingBackend>(
        &self,
        chart: &mut Chart2d<'_, DB>,
        a: usize,
        b: usize,
    ) -> Result<(), String> {
        for el in &self.ellipsoids {
            draw_filled_outline(
                chart,
                silhouette(el, a, b),
                OBSTACLE.mix(0.6).filled(),
                OBSTACLE_EDGE.stroke_width(1),
            )?;
        }
        for t in &self.tracks {
            chart
                .draw_series(LineSeries::new(
                    t.iter().map(|p| (p[a], p[b])),
                    TRACK.stroke_width(1),
                ))
                .map_err(drawing_error)?;
        }
        let moments = self.instants.len();
        for (k, instant) in self.instants.iter().enumerate() {
            let color = instant_color(k, moments);
            for el in &instant.obstacles {
                draw_filled_outline(
                    chart,
                    silhouette(el, a, b),
                    color.mix(0.45).filled(),
                    color.stroke_width(2),
                )?;
            }
        }
        Ok(())
    }

    /// The arm at each of its instants: its capsules' outlines and its skeleton.
    fn draw_arm<DB: DrawingBackend>(
        &self,
        chart: &mut Chart2d<'_, DB>,
        a: usize,
        b: usize,
    ) -> Result<(), String> {
        let n = self.arm.len();
        for (k, pose) in self.arm.iter().enumerate() {
            let color = arm_color(k, n);
            for (p, q, r) in &pose.capsules {
                draw_filled_outline(
                    chart,
                    stadium(p, q, *r, a, b),
                    color.mix(0.25).filled(),
                    color.stroke_width(1),
                )?;
            }
            let bones: Vec<(f64, f64)> = pose.skeleton.iter().map(|p| (p[a], p[b])).collect();
            chart
                .draw_series(std::iter::once(PathElement::new(
                    bones,
                    color.stroke_width(2),
                )))
                .map_err(drawing_error)?;
        }
        Ok(())
    }

    /// The P-plane sections, then the paths.
    fn draw_lines<DB: DrawingBackend>(
        &self,
        chart: &mut Chart2d<'_, DB>,
        a: usize,
        b: usize,
    ) -> Result<(), String> {
        for s in &self.sections {
            let pts: Vec<(f64, f64)> = s.iter().map(|p| (p[a], p[b])).collect();
            chart
                .draw_series(std::iter::once(PathElement::new(
                    pts,
                    SECTION.stroke_width(1),
                )))
                .map_err(drawing_error)?;
        }
        for layer in &self.paths {
            chart
                .draw_series(LineSeries::new(
                    layer.points.iter().map(|p| (p[a], p[b])),
                    layer.color.stroke_width(2),
                ))
                .map_err(drawing_error)?;
        }
        Ok(())
    }

    /// The robot at each instant, the detour points, the start and the goal.
    fn draw_points<DB: DrawingBackend>(
        &self,
        chart: &mut Chart2d<'_, DB>,
        a: usize,
        b: usize,
    ) -> Result<(), String> {
        let at = |p: &Vector3<f64>| (p[a], p[b]);
        let moments = self.instants.len();
        for (k, instant) in self.instants.iter().enumerate() {
            let color = instant_color(k, moments);
            chart
                .draw_series([
                    Circle::new(at(&instant.robot), 6, color.filled()),
                    Circle::new(at(&instant.robot), 6, BLACK.stroke_width(1)),
                ])
                .map_err(drawing_error)?;
        }
        chart
            .draw_series(
                self.markers
                    .iter()
                    .map(|p| Cross::new(at(p), 6, DETOUR.stroke_width(2))),
            )
            .map_err(drawing_error)?;
        chart
            .draw_series(
                self.start
                    .iter()
                    .map(|p| Circle::new(at(p), 6, START.filled())),
            )
            .map_err(drawing_error)?;
        chart
            .draw_series(
                self.goal
                    .iter()
                    .map(|p| TriangleMarker::new(at(p), 8, GOAL.filled())),
            )
            .map_err(drawing_error)?;
        Ok(())
    }
}

impl Figure for SceneFigure {
    fn draw_on<DB: DrawingBackend>(
        &self,
        root: DrawingArea<DB, Shift>,
    ) -> std::result::Result<(), String> {
        let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
        root.fill(&WHITE).map_err(e)?;
        let root = root.titled(&self.title, ("sans-serif", 24)).map_err(e)?;
        let (legend, panels) = root.split_vertically(LEGEND_HEIGHT);
        draw_legend(&legend, &self.legend())?;
        let panels = panels.split_evenly((1, 3));
        self.panel(&panels[0], "top view", 0, 1)?;
        self.panel(&panels[1], "side view", self.side_axis(), 2)?;
        view3d::draw(self, &panels[2])?;
        panels[2].present().map_err(e)
    }
}
