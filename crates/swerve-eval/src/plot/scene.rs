//! Top and side views of a scene: paths (pre-planned and modulated), obstacles (the
//! silhouettes of their ellipsoids), their P-plane sections, detour points and the table.
//!
//! Coordinates are whatever frame the caller chooses (usually the DMP's local frame: x along
//! the baseline, z up, so the top view is x-y and the side view x-z).

use std::path::Path;

use nalgebra::Vector3;
use plotters::coord::Shift;
use plotters::prelude::*;
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve::planner::{Plan, ellipsoid_to_local};

use crate::error::Result;
use crate::plot::{Figure, render};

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

/// What to draw.
#[derive(Debug, Clone, Default)]
pub struct SceneFigure {
    /// Caption of the whole figure.
    pub title: String,
    /// Paths, drawn in order.
    pub paths: Vec<PathLayer>,
    /// Obstacles (filled silhouettes).
    pub ellipsoids: Vec<Ellipsoid>,
    /// Closed 3-D polylines, e.g. the P-plane sections (drawn in red).
    pub sections: Vec<Vec<Vector3<f64>>>,
    /// Marked points, e.g. detour points.
    pub markers: Vec<Vector3<f64>>,
    /// Height of the table top (side view), if any.
    pub table_z: Option<f64>,
}

/// The pre-planned path's colour (blue, as in the paper's figures).
pub const PREPLANNED: RGBColor = RGBColor(31, 119, 180);
/// The modulated path's colour (red).
pub const MODULATED: RGBColor = RGBColor(214, 39, 40);
/// Obstacles' fill.
const OBSTACLE: RGBColor = RGBColor(240, 170, 190);

/// One view: which two coordinates are drawn.
#[derive(Clone, Copy)]
struct View {
    name: &'static str,
    a: usize,
    b: usize,
}

impl SceneFigure {
    /// A plan in its local frame (x along the baseline, z up): the pre-planned and the
    /// modulated paths, the obstacles, the P-plane sections of the engaged ones and their
    /// detour points, and the table's height under the start.
    pub fn from_plan(plan: &Plan, title: &str) -> Self {
        let frame = &plan.frame;
        let local = |t: &swerve::action::trajectory::Trajectory| -> Vec<Vector3<f64>> {
            t.positions
                .iter()
                .map(|p| frame.to_local_point(p))
                .collect()
        };
        let sections = plan
            .obstacles
            .iter()
            .filter_map(|o| o.section.as_ref())
            .map(|s| {
                (0..=64)
                    .map(|i| {
                        let a = std::f64::consts::TAU * i as f64 / 64.0;
                        let e = &s.ellipse;
                        let q = nalgebra::Vector2::new(
                            e.semi_axes.x * a.cos(),
                            e.semi_axes.y * a.sin(),
                        );
                        let (c, sn) = (e.angle.cos(), e.angle.sin());
                        let p = e.center
                            + nalgebra::Vector2::new(c * q.x - sn * q.y, sn * q.x + c * q.y);
                        s.frame.to_space(&p)
                    })
                    .collect()
            })
            .collect();
        let table_z = plan.table_height_under_start();
        Self {
            title: format!(
                "{title}: clearance {:.3} m (pre-planned {:.3}), convergence {:.1} mm, tau {:.2}",
                plan.metrics.clearance,
                plan.preplanned_metrics.clearance,
                plan.metrics.convergence * 1e3,
                plan.tau
            ),
            paths: vec![
                PathLayer {
                    label: "pre-planned".into(),
                    points: local(&plan.preplanned),
                    color: PREPLANNED,
                },
                PathLayer {
                    label: "modulated".into(),
                    points: local(&plan.modulated),
                    color: MODULATED,
                },
            ],
            ellipsoids: plan
                .obstacles
                .iter()
                .map(|o| ellipsoid_to_local(frame, &o.ellipsoid))
                .collect(),
            sections,
            markers: plan
                .obstacles
                .iter()
                .filter_map(|o| o.route.as_ref().map(|r| r.detour))
                .collect(),
            table_z,
        }
    }

    /// Draws the figure as PNG (or SVG if the path ends in `.svg`), 1400 x 650 px.
    pub fn draw(&self, path: &Path) -> Result<()> {
        render(self, path, (1400, 650))
    }

    /// The silhouette of an ellipsoid projected on the view's plane: the support points in
    /// the plane's directions trace the outline of the orthographic projection.
    fn silhouette(e: &Ellipsoid, v: View) -> Vec<(f64, f64)> {
        (0..=96)
            .map(|i| {
                let phi = std::f64::consts::TAU * i as f64 / 96.0;
                let mut n = Vector3::zeros();
                n[v.a] = phi.cos();
                n[v.b] = phi.sin();
                let s = e.support(&n);
                (s[v.a], s[v.b])
            })
            .collect()
    }

    fn bounds(&self, v: View) -> ((f64, f64), (f64, f64)) {
        let mut lo = (f64::INFINITY, f64::INFINITY);
        let mut hi = (f64::NEG_INFINITY, f64::NEG_INFINITY);
        let mut add = |p: (f64, f64)| {
            if p.0.is_finite() && p.1.is_finite() {
                lo = (lo.0.min(p.0), lo.1.min(p.1));
                hi = (hi.0.max(p.0), hi.1.max(p.1));
            }
        };
        for p in self.paths.iter().flat_map(|l| l.points.iter()) {
            add((p[v.a], p[v.b]));
        }
        for e in &self.ellipsoids {
            Self::silhouette(e, v).into_iter().for_each(&mut add);
        }
        if let (Some(z), 2) = (self.table_z, v.b) {
            let x = self
                .paths
                .first()
                .and_then(|l| l.points.first())
                .map_or(0.0, |p| p[v.a]);
            add((x, z - 0.02));
        }
        if !lo.0.is_finite() {
            return ((-0.1, 1.1), (-0.5, 0.5));
        }
        // Equal scales on both axes, so circles look round: pad the shorter span.
        let (w, h) = (hi.0 - lo.0, hi.1 - lo.1);
        let span = (w.max(h * 700.0 / 560.0)).max(0.1) * 1.1;
        let (cx, cy) = ((lo.0 + hi.0) / 2.0, (lo.1 + hi.1) / 2.0);
        let half_h = span * 560.0 / 700.0 / 2.0;
        (
            (cx - span / 2.0, cx + span / 2.0),
            (cy - half_h, cy + half_h),
        )
    }

    fn view<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        v: View,
    ) -> Result<(), String> {
        let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
        let ((x0, x1), (y0, y1)) = self.bounds(v);
        let axis = ["x", "y", "z"];
        let mut chart = ChartBuilder::on(area)
            .caption(
                format!(
                    "{}   [m]  horizontal {}, vertical {}",
                    v.name, axis[v.a], axis[v.b]
                ),
                ("sans-serif", 18),
            )
            .margin(12)
            .x_label_area_size(30)
            .y_label_area_size(45)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(e)?;
        chart
            .configure_mesh()
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(e)?;
        if let (Some(z), 2) = (self.table_z, v.b) {
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(x0, y0), (x1, z)],
                    RGBColor(160, 120, 80).mix(0.35).filled(),
                )))
                .map_err(e)?
                .label("table")
                .legend(|(x, y)| {
                    Rectangle::new(
                        [(x, y - 5), (x + 18, y + 5)],
                        RGBColor(160, 120, 80).mix(0.35).filled(),
                    )
                });
        }
        for el in &self.ellipsoids {
            let outline = Self::silhouette(el, v);
            chart
                .draw_series(std::iter::once(Polygon::new(
                    outline.clone(),
                    OBSTACLE.mix(0.6).filled(),
                )))
                .map_err(e)?;
            chart
                .draw_series(std::iter::once(PathElement::new(
                    outline,
                    OBSTACLE.stroke_width(1),
                )))
                .map_err(e)?;
        }
        for s in &self.sections {
            let mut pts: Vec<(f64, f64)> = s.iter().map(|p| (p[v.a], p[v.b])).collect();
            if let Some(&first) = pts.first() {
                pts.push(first);
            }
            chart
                .draw_series(std::iter::once(PathElement::new(pts, RED.stroke_width(1))))
                .map_err(e)?;
        }
        for layer in &self.paths {
            let color = layer.color;
            chart
                .draw_series(LineSeries::new(
                    layer.points.iter().map(|p| (p[v.a], p[v.b])),
                    color.stroke_width(2),
                ))
                .map_err(e)?
                .label(layer.label.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
                });
        }
        chart
            .draw_series(
                self.markers
                    .iter()
                    .map(|p| Cross::new((p[v.a], p[v.b]), 5, BLACK.stroke_width(2))),
            )
            .map_err(e)?;
        chart
            .configure_series_labels()
            .border_style(BLACK)
            .background_style(WHITE.mix(0.85))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(e)?;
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
        let (left, right) = root.split_horizontally(700);
        self.view(
            &left,
            View {
                name: "top view (x-y)",
                a: 0,
                b: 1,
            },
        )?;
        self.view(
            &right,
            View {
                name: "side view (x-z)",
                a: 0,
                b: 2,
            },
        )?;
        root.present().map_err(e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_a_png_with_content() {
        let dir = std::env::temp_dir().join(format!("swerve-plot-{}", std::process::id()));
        let path = dir.join("scene.png");
        let straight: Vec<_> = (0..=50)
            .map(|i| Vector3::new(i as f64 / 50.0, 0.0, 0.0))
            .collect();
        let arc: Vec<_> = (0..=50)
            .map(|i| {
                let t = i as f64 / 50.0;
                Vector3::new(t, 0.0, 0.3 * (std::f64::consts::PI * t).sin())
            })
            .collect();
        let fig = SceneFigure {
            title: "test".into(),
            paths: vec![
                PathLayer {
                    label: "pre-planned".into(),
                    points: straight,
                    color: PREPLANNED,
                },
                PathLayer {
                    label: "modulated".into(),
                    points: arc,
                    color: MODULATED,
                },
            ],
            ellipsoids: vec![
                Ellipsoid::axis_aligned(Vector3::new(0.5, 0.0, 0.0), Vector3::new(0.1, 0.08, 0.06))
                    .unwrap(),
            ],
            sections: vec![],
            markers: vec![Vector3::new(0.5, 0.0, 0.21)],
            table_z: Some(-0.06),
        };
        fig.draw(&path).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        assert!(
            bytes.len() > 10_000,
            "a PNG of {} bytes has no content",
            bytes.len()
        );
        fig.draw(&dir.join("scene.svg")).unwrap();
        let svg = std::fs::read_to_string(dir.join("scene.svg")).unwrap();
        assert!(svg.contains("modulated"));
        if std::env::var_os("SWERVE_KEEP_FIGURES").is_none() {
            std::fs::remove_dir_all(&dir).ok();
        }
    }
}
