//! The arm at a few instants over the scene: top view (x-y), side view (x-z) and a 3-D
//! perspective view, with the end-effector path, the obstacles (their ellipsoids'
//! silhouettes, wireframes in 3-D) and the table. Each capsule of the arm is drawn as its
//! projection, the convex hull of its two end circles; the instants go from light to dark.

use std::path::Path;

use nalgebra::Vector3;
use plotters::coord::Shift;
use plotters::prelude::*;
use swerve::geometry::ellipsoid::Ellipsoid;

use crate::error::Result;
use crate::plot::{Figure, render};

/// The arm at one instant, in the world.
#[derive(Debug, Clone, Default)]
pub struct ArmPose {
    /// The capsules: axis ends and radius.
    pub capsules: Vec<(Vector3<f64>, Vector3<f64>, f64)>,
    /// The chain frames' origins, base first, then the TCP.
    pub skeleton: Vec<Vector3<f64>>,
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

const OBSTACLE: RGBColor = RGBColor(240, 170, 190);
const PATH: RGBColor = RGBColor(214, 39, 40);
const TABLE: RGBColor = RGBColor(160, 120, 80);

/// The colour of instant `k` of `n`: grey-blue, light to dark.
fn pose_color(k: usize, n: usize) -> RGBColor {
    let t = if n > 1 {
        k as f64 / (n - 1) as f64
    } else {
        1.0
    };
    let mix = |a: f64, b: f64| (a + (b - a) * t) as u8;
    RGBColor(mix(170.0, 20.0), mix(190.0, 60.0), mix(220.0, 140.0))
}

/// The outline of a capsule projected on coordinates `(a, b)`: two half circles joined.
fn stadium(p: &Vector3<f64>, q: &Vector3<f64>, r: f64, a: usize, b: usize) -> Vec<(f64, f64)> {
    let (p, q) = ((p[a], p[b]), (q[a], q[b]));
    let (dx, dy) = (q.0 - p.0, q.1 - p.1);
    let theta = dy.atan2(dx);
    let mut out = Vec::with_capacity(50);
    for (c, from) in [
        (q, theta - std::f64::consts::FRAC_PI_2),
        (p, theta + std::f64::consts::FRAC_PI_2),
    ] {
        for i in 0..=24 {
            let phi = from + std::f64::consts::PI * i as f64 / 24.0;
            out.push((c.0 + r * phi.cos(), c.1 + r * phi.sin()));
        }
    }
    out
}

/// The silhouette of an ellipsoid on coordinates `(a, b)` (support points).
fn silhouette(e: &Ellipsoid, a: usize, b: usize) -> Vec<(f64, f64)> {
    (0..=96)
        .map(|i| {
            let phi = std::f64::consts::TAU * i as f64 / 96.0;
            let mut n = Vector3::zeros();
            n[a] = phi.cos();
            n[b] = phi.sin();
            let s = e.support(&n);
            (s[a], s[b])
        })
        .collect()
}

impl ArmFigure {
    /// The bounding box of everything drawn.
    fn bounds(&self) -> (Vector3<f64>, Vector3<f64>) {
        let mut lo = Vector3::repeat(f64::INFINITY);
        let mut hi = Vector3::repeat(f64::NEG_INFINITY);
        let mut add = |p: &Vector3<f64>, r: f64| {
            lo = lo.inf(&p.add_scalar(-r));
            hi = hi.sup(&p.add_scalar(r));
        };
        for pose in &self.poses {
            for (p, q, r) in &pose.capsules {
                add(p, *r);
                add(q, *r);
            }
        }
        for p in &self.path {
            add(p, 0.0);
        }
        for e in &self.ellipsoids {
            add(&e.center, e.semi_axes.max());
        }
        if let Some(z) = self.table_z {
            lo.z = lo.z.min(z - 0.02);
        }
        if !lo.iter().all(|v| v.is_finite()) {
            return (Vector3::repeat(-1.0), Vector3::repeat(1.0));
        }
        (lo, hi)
    }

    /// Draws the figure as PNG (or SVG by extension), 1950 x 650 px.
    pub fn draw(&self, path: &Path) -> Result<()> {
        render(self, path, (1950, 650))
    }

    fn view<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        name: &str,
        a: usize,
        b: usize,
    ) -> Result<(), String> {
        let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
        let (lo, hi) = self.bounds();
        // Equal scales: pad the shorter span (the panel is about 650 x 560 px of plot).
        let (w, h) = (hi[a] - lo[a], hi[b] - lo[b]);
        let span = w.max(h * 650.0 / 540.0).max(0.1) * 1.08;
        let (cx, cy) = ((lo[a] + hi[a]) / 2.0, (lo[b] + hi[b]) / 2.0);
        let half_h = span * 540.0 / 650.0 / 2.0;
        let axis = ["x", "y", "z"];
        let mut chart = ChartBuilder::on(area)
            .caption(
                format!("{name} [m], horizontal {}, vertical {}", axis[a], axis[b]),
                ("sans-serif", 16),
            )
            .margin(10)
            .x_label_area_size(28)
            .y_label_area_size(42)
            .build_cartesian_2d(cx - span / 2.0..cx + span / 2.0, cy - half_h..cy + half_h)
            .map_err(e)?;
        chart
            .configure_mesh()
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(e)?;
        if let (Some(z), 2) = (self.table_z, b) {
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(cx - span / 2.0, cy - half_h), (cx + span / 2.0, z)],
                    TABLE.mix(0.35).filled(),
                )))
                .map_err(e)?;
        }
        for el in &self.ellipsoids {
            let outline = silhouette(el, a, b);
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
        let n = self.poses.len();
        for (k, pose) in self.poses.iter().enumerate() {
            let color = pose_color(k, n);
            for (p, q, r) in &pose.capsules {
                let outline = stadium(p, q, *r, a, b);
                chart
                    .draw_series(std::iter::once(Polygon::new(
                        outline.clone(),
                        color.mix(0.25).filled(),
                    )))
                    .map_err(e)?;
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        outline,
                        color.stroke_width(1),
                    )))
                    .map_err(e)?;
            }
            chart
                .draw_series(std::iter::once(PathElement::new(
                    pose.skeleton
                        .iter()
                        .map(|p| (p[a], p[b]))
                        .collect::<Vec<_>>(),
                    color.stroke_width(2),
                )))
                .map_err(e)?;
        }
        chart
            .draw_series(LineSeries::new(
                self.path.iter().map(|p| (p[a], p[b])),
                PATH.stroke_width(2),
            ))
            .map_err(e)?;
        Ok(())
    }

    fn perspective<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
        let (lo, hi) = self.bounds();
        let span = (hi - lo).max() * 1.05;
        let c = (lo + hi) / 2.0;
        let range = |i: usize| c[i] - span / 2.0..c[i] + span / 2.0;
        // plotters' 3-D axes: x, y (up), z; the world's z is drawn up.
        let mut chart = ChartBuilder::on(area)
            .caption("perspective view [m]", ("sans-serif", 16))
            .margin(10)
            .build_cartesian_3d(range(0), range(2), range(1))
            .map_err(e)?;
        chart.with_projection(|mut p| {
            p.pitch = 0.45;
            p.yaw = 0.7;
            p.scale = 0.85;
            p.into_matrix()
        });
        chart
            .configure_axes()
            .light_grid_style(BLACK.mix(0.08))
            .max_light_lines(3)
            .draw()
            .map_err(e)?;
        let to = |p: &Vector3<f64>| (p.x, p.z, p.y);
        if let Some(z) = self.table_z {
            let (x0, x1, y0, y1) = (
                c.x - span / 2.0,
                c.x + span / 2.0,
                c.y - span / 2.0,
                c.y + span / 2.0,
            );
            chart
                .draw_series(std::iter::once(Polygon::new(
                    vec![(x0, z, y0), (x1, z, y0), (x1, z, y1), (x0, z, y1)],
                    TABLE.mix(0.25).filled(),
                )))
                .map_err(e)?;
        }
        for el in &self.ellipsoids {
            for (i, j) in [(0, 1), (0, 2), (1, 2)] {
                let ring: Vec<(f64, f64, f64)> = (0..=48)
                    .map(|k| {
                        let phi = std::f64::consts::TAU * k as f64 / 48.0;
                        let mut u = Vector3::zeros();
                        u[i] = phi.cos();
                        u[j] = phi.sin();
                        to(&(el.center + el.rotation * u.component_mul(&el.semi_axes)))
                    })
                    .collect();
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        ring,
                        RGBColor(200, 80, 120).stroke_width(1),
                    )))
                    .map_err(e)?;
            }
        }
        let n = self.poses.len();
        for (k, pose) in self.poses.iter().enumerate() {
            let color = pose_color(k, n);
            for (p, q, r) in &pose.capsules {
                let width = (r * 120.0).round().max(2.0) as u32;
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![to(p), to(q)],
                        color.mix(0.7).stroke_width(width),
                    )))
                    .map_err(e)?;
            }
            chart
                .draw_series(std::iter::once(PathElement::new(
                    pose.skeleton.iter().map(to).collect::<Vec<_>>(),
                    color.stroke_width(2),
                )))
                .map_err(e)?;
        }
        chart
            .draw_series(LineSeries::new(
                self.path.iter().map(to),
                PATH.stroke_width(2),
            ))
            .map_err(e)?;
        Ok(())
    }
}

impl Figure for ArmFigure {
    fn draw_on<DB: DrawingBackend>(
        &self,
        root: DrawingArea<DB, Shift>,
    ) -> std::result::Result<(), String> {
        let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
        root.fill(&WHITE).map_err(e)?;
        let root = root.titled(&self.title, ("sans-serif", 22)).map_err(e)?;
        let panels = root.split_evenly((1, 3));
        self.view(&panels[0], "top view (x-y)", 0, 1)?;
        self.view(&panels[1], "side view (x-z)", 0, 2)?;
        self.perspective(&panels[2])?;
        root.present().map_err(e)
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
