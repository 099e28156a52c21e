//! The perception figure: a segmented point cloud seen from the top, from the side and in a
//! 3-D view, points coloured by cluster, with the outlines of the fitted ellipsoids (their
//! orthographic projections, exact ellipses; in the 3-D view, wireframes of three families of
//! rings) and, dashed, of the fitted superquadrics (traced by their support points; 2-D views
//! only). PNG, or SVG for a path ending in `.svg`.

use std::ops::Range;
use std::path::Path;

use nalgebra::{Matrix2, Matrix2x3, Matrix3, Vector2, Vector3};
use plotters::prelude::*;
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve::geometry::frame_around;
use swerve::geometry::superquadric::Superquadric;
use swerve::perception::Perception;

use plotters::coord::Shift;

use super::projection::View3d;
use super::view3d::{cube_chart, draw_axes, triad};
use super::{Chart2d, Figure, drawing_error, render};

/// Errors of the figure (I/O or drawing), as the message chain of the backend.
pub type PlotResult = Result<(), Box<dyn std::error::Error + Send + Sync>>;

/// Colours of clusters `2, 3, ...` (label 1 is the table, 0 unlabelled).
const PALETTE: [RGBColor; 8] = [
    RGBColor(228, 26, 28),
    RGBColor(55, 126, 184),
    RGBColor(77, 175, 74),
    RGBColor(152, 78, 163),
    RGBColor(255, 127, 0),
    RGBColor(166, 86, 40),
    RGBColor(247, 129, 191),
    RGBColor(0, 160, 160),
];

/// The colour of a point label: light grey unlabelled, grey table, a palette colour per cluster.
pub fn label_color(label: u32) -> RGBColor {
    match label {
        0 => RGBColor(215, 215, 215),
        1 => RGBColor(150, 150, 150),
        k => PALETTE[(k as usize - 2) % PALETTE.len()],
    }
}

/// Draws `points` (NaN skipped) coloured by `labels`, the outlines of `ellipsoids` and,
/// dashed, of `superquadrics` (each coloured as cluster `2 + index`) into a PNG of
/// `width x height` pixels: on the left the top view (looking down `-up`), on the right the
/// side view (horizontal axis the top view's first axis, vertical axis `up`). `up` is e.g.
/// the world's z or the table normal.
pub fn draw_segmented_cloud(
    path: &Path,
    points: &[Vector3<f64>],
    labels: &[u32],
    ellipsoids: &[Ellipsoid],
    superquadrics: &[Superquadric],
    up: &Vector3<f64>,
    size: (u32, u32),
) -> PlotResult {
    let names = ["first axis [m]", "second axis [m]", "up [m]"];
    draw_segmented_cloud_named(
        path,
        points,
        labels,
        ellipsoids,
        superquadrics,
        up,
        names,
        size,
    )
}

/// [`draw_segmented_cloud`] with the names of the view frame's three axes (e.g.
/// `world x [m]`), written under the horizontal axes and in the captions.
#[allow(clippy::too_many_arguments)]
pub fn draw_segmented_cloud_named(
    path: &Path,
    points: &[Vector3<f64>],
    labels: &[u32],
    ellipsoids: &[Ellipsoid],
    superquadrics: &[Superquadric],
    up: &Vector3<f64>,
    names: [&str; 3],
    size: (u32, u32),
) -> PlotResult {
    if labels.len() != points.len() {
        return Err(format!("{} labels for {} points", labels.len(), points.len()).into());
    }
    let frame = frame_around(up).ok_or("the up direction must be a finite non-zero vector")?;
    let figure = CloudFigure {
        frame,
        points,
        labels,
        ellipsoids,
        superquadrics,
        names,
    };
    render(&figure, path, size)?;
    Ok(())
}

/// Most points the 3-D view draws (every k-th point beyond).
const POINTS_3D: usize = 40_000;

/// What [`draw_segmented_cloud_named`] draws.
pub struct CloudFigure<'a> {
    /// The view frame: columns the top view's two axes and `up`.
    pub frame: Matrix3<f64>,
    /// The points (NaN skipped).
    pub points: &'a [Vector3<f64>],
    /// Their labels.
    pub labels: &'a [u32],
    /// The fitted ellipsoids.
    pub ellipsoids: &'a [Ellipsoid],
    /// The fitted superquadrics.
    pub superquadrics: &'a [Superquadric],
    /// The names of the view frame's axes.
    pub names: [&'a str; 3],
}

impl CloudFigure<'_> {
    /// The finite points in the view frame's coordinates.
    fn in_view(&self) -> impl Iterator<Item = (Vector3<f64>, u32)> + '_ {
        self.points
            .iter()
            .zip(self.labels)
            .filter(|(p, _)| p.iter().all(|c| c.is_finite()))
            .map(|(p, &l)| (self.frame.transpose() * p, l))
    }

    /// The 3-D view's cube in the view frame: its centre and side (the largest span of the
    /// points and the ellipsoids' bounding boxes, 5 % margin).
    pub fn cube(&self) -> (Vector3<f64>, f64) {
        let mut lo = Vector3::repeat(f64::INFINITY);
        let mut hi = Vector3::repeat(f64::NEG_INFINITY);
        for (p, _) in self.in_view() {
            lo = lo.inf(&p);
            hi = hi.sup(&p);
        }
        for e in self.ellipsoids {
            let c = self.frame.transpose() * e.center;
            let m = self.frame.transpose() * e.rotation * Matrix3::from_diagonal(&e.semi_axes);
            let h = Vector3::from_fn(|i, _| m.row(i).norm());
            lo = lo.inf(&(c - h));
            hi = hi.sup(&(c + h));
        }
        if !lo.iter().all(|v| v.is_finite()) {
            return (Vector3::zeros(), 1.0);
        }
        ((lo + hi) / 2.0, ((hi - lo).max() * 1.05).max(1e-3))
    }

    /// The 3-D view: from the top view's -y side (its second axis), 30 degrees up.
    pub fn view_3d(&self) -> View3d {
        View3d::degrees(-90.0, 30.0)
    }

    /// The 3-D panel on `area`.
    fn panel_3d<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
        let view = self.view_3d();
        let (c, side) = self.cube();
        let caption = format!(
            "3-D view (az {:.0}, el {:.0} deg; orthographic)",
            view.azimuth.to_degrees(),
            view.elevation.to_degrees()
        );
        let (mut chart, _, _) = cube_chart(area, &caption, &c, side, &view)?;
        let (xs, ys) = chart.plotting_area().get_pixel_range();
        draw_axes(&mut chart)?;
        let count = self.in_view().count();
        let stride = count.div_ceil(POINTS_3D).max(1);
        chart
            .draw_series(
                self.in_view()
                    .step_by(stride)
                    .map(|(p, l)| Pixel::new((p.x, p.y, p.z), label_color(l))),
            )
            .map_err(e)?;
        for (k, el) in self.ellipsoids.iter().enumerate() {
            let color = label_color(Perception::obstacle_label(k));
            for ring in wireframe(el) {
                let ring: Vec<(f64, f64, f64)> = ring
                    .iter()
                    .map(|p| self.frame.transpose() * p)
                    .map(|q| (q.x, q.y, q.z))
                    .collect();
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        ring,
                        color.stroke_width(1),
                    )))
                    .map_err(e)?;
            }
        }
        let names = [0, 1, 2].map(|i| self.names[i].split(' ').next().unwrap_or(""));
        let short = if names.iter().all(|n| *n == "world") {
            ["x", "y", "z"]
        } else {
            ["1", "2", "up"]
        };
        triad(short, &view, area, (xs.start + 45, ys.end - 45))
    }
}

/// Rings on the surface of `e` (world frame): four meridians and three parallels of its own
/// axes.
fn wireframe(e: &Ellipsoid) -> Vec<Vec<Vector3<f64>>> {
    let point = |theta: f64, phi: f64| {
        let u = Vector3::new(
            theta.sin() * phi.cos(),
            theta.sin() * phi.sin(),
            theta.cos(),
        );
        e.center + e.rotation * u.component_mul(&e.semi_axes)
    };
    let steps = |f: &dyn Fn(f64) -> Vector3<f64>| -> Vec<Vector3<f64>> {
        (0..=48)
            .map(|i| f(std::f64::consts::TAU * f64::from(i) / 48.0))
            .collect()
    };
    let mut rings = Vec::new();
    for k in 0..4 {
        let phi = std::f64::consts::PI * f64::from(k) / 4.0;
        rings.push(steps(&|t| point(t, phi)));
    }
    for theta in [0.25, 0.5, 0.75].map(|f| std::f64::consts::PI * f) {
        rings.push(steps(&|p| point(theta, p)));
    }
    rings
}

impl Figure for CloudFigure<'_> {
    fn draw_on<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String> {
        let panels = root.split_evenly((1, 3));
        root.fill(&WHITE).map_err(drawing_error)?;
        self.panel_2d(&panels[0], "top view", [0, 1])?;
        self.panel_2d(&panels[1], "side view", [0, 2])?;
        self.panel_3d(&panels[2])?;
        root.present().map_err(|e| e.to_string())
    }
}

impl CloudFigure<'_> {
    /// The 2-D view `name` of the view frame's axes `axes` on `panel`: the points coloured by
    /// label, the ellipsoids' outlines and, dashed, the superquadrics'.
    fn panel_2d<DB: DrawingBackend>(
        &self,
        panel: &DrawingArea<DB, Shift>,
        name: &str,
        axes: [usize; 2],
    ) -> Result<(), String> {
        let projected: Vec<(f64, f64, u32)> = self
            .in_view()
            .map(|(q, l)| (q[axes[0]], q[axes[1]], l))
            .collect();
        let outlines: Vec<Vec<(f64, f64)>> = self
            .ellipsoids
            .iter()
            .map(|e| outline(e, &self.frame, axes))
            .collect();
        let dashed: Vec<Vec<(f64, f64)>> = self
            .superquadrics
            .iter()
            .map(|s| support_outline(s, &self.frame, axes))
            .collect();
        let ranges = square_ranges(
            projected
                .iter()
                .map(|&(a, b, _)| (a, b))
                .chain(outlines.iter().chain(&dashed).flatten().copied()),
        );
        let mut chart = self.view_chart(panel, name, axes, ranges)?;
        chart
            .draw_series(
                projected
                    .iter()
                    .map(|&(a, b, l)| Pixel::new((a, b), label_color(l))),
            )
            .map_err(drawing_error)?;
        for (k, line) in outlines.into_iter().enumerate() {
            let color = label_color(Perception::obstacle_label(k));
            chart
                .draw_series(LineSeries::new(line, color.stroke_width(2)))
                .map_err(drawing_error)?;
        }
        for (k, line) in dashed.into_iter().enumerate() {
            let color = label_color(Perception::obstacle_label(k));
            chart
                .draw_series(DashedLineSeries::new(line, 6, 4, color.stroke_width(2)))
                .map_err(drawing_error)?;
        }
        Ok(())
    }

    /// The chart of the 2-D view `name` of axes `axes` over `(x, y)`, with caption and mesh.
    fn view_chart<'a, DB: DrawingBackend>(
        &self,
        panel: &'a DrawingArea<DB, Shift>,
        name: &str,
        axes: [usize; 2],
        (x, y): (Range<f64>, Range<f64>),
    ) -> Result<Chart2d<'a, DB>, String> {
        let mut chart = ChartBuilder::on(panel)
            .caption(
                format!("{name}, vertical: {}", self.names[axes[1]]),
                ("sans-serif", 18),
            )
            .margin(10)
            .x_label_area_size(45)
            .y_label_area_size(45)
            .build_cartesian_2d(x, y)
            .map_err(drawing_error)?;
        chart
            .configure_mesh()
            .light_line_style(WHITE)
            .x_desc(self.names[axes[0]])
            .axis_desc_style(("sans-serif", 16))
            .draw()
            .map_err(drawing_error)?;
        Ok(chart)
    }
}

/// Ranges of equal length on both axes round `points` (the shorter range padded), 10 %
/// margin; `-1..1` twice for no point.
fn square_ranges(points: impl Iterator<Item = (f64, f64)>) -> (Range<f64>, Range<f64>) {
    let (lo, hi) = points.fold(
        (
            (f64::INFINITY, f64::INFINITY),
            (f64::NEG_INFINITY, f64::NEG_INFINITY),
        ),
        |(lo, hi), (a, b)| ((lo.0.min(a), lo.1.min(b)), (hi.0.max(a), hi.1.max(b))),
    );
    let (lo, hi) = if lo.0.is_finite() {
        (lo, hi)
    } else {
        ((-1.0, -1.0), (1.0, 1.0))
    };
    let span = (hi.0 - lo.0).max(hi.1 - lo.1).max(1e-3) * 0.55;
    let mid = ((lo.0 + hi.0) / 2.0, (lo.1 + hi.1) / 2.0);
    (mid.0 - span..mid.0 + span, mid.1 - span..mid.1 + span)
}

/// The outline of the orthographic projection of `e` on the view axes `axes` of `frame`: the
/// image of the unit ball under `A = P R diag(lambda)` is bounded by `c' + (A A^T)^(1/2) w`,
/// `|w| = 1`.
fn outline(e: &Ellipsoid, frame: &Matrix3<f64>, axes: [usize; 2]) -> Vec<(f64, f64)> {
    let p = Matrix2x3::from_rows(&[
        frame.column(axes[0]).transpose(),
        frame.column(axes[1]).transpose(),
    ]);
    let a = p * e.rotation * Matrix3::from_diagonal(&e.semi_axes);
    let m: Matrix2<f64> = a * a.transpose();
    let eig = m.symmetric_eigen();
    let root = eig.eigenvectors
        * Matrix2::from_diagonal(&eig.eigenvalues.map(|v| v.max(0.0).sqrt()))
        * eig.eigenvectors.transpose();
    let c = p * e.center;
    (0..=96)
        .map(|k| {
            let t = k as f64 / 96.0 * std::f64::consts::TAU;
            let q = c + root * Vector2::new(t.cos(), t.sin());
            (q.x, q.y)
        })
        .collect()
}

/// The outline of the orthographic projection of the (convex) superquadric `s` on the view
/// axes `axes` of `frame`: its support point in each direction of the view plane, projected.
fn support_outline(s: &Superquadric, frame: &Matrix3<f64>, axes: [usize; 2]) -> Vec<(f64, f64)> {
    let (u, v) = (frame.column(axes[0]), frame.column(axes[1]));
    (0..=192)
        .map(|k| {
            let t = k as f64 / 192.0 * std::f64::consts::TAU;
            let p = s.support(&(u * t.cos() + v * t.sin()));
            (u.dot(&p), v.dot(&p))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outline_of_a_rotated_ellipsoid_is_its_shadow() {
        // Semi-axes 0.3, 0.2, 0.1, turned 90 degrees about z: the top view spans 0.2 along x
        // and 0.3 along y; the side view spans 0.2 along x and 0.1 along z.
        let r = Matrix3::new(0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0);
        let e =
            Ellipsoid::new(Vector3::new(1.0, 2.0, 3.0), Vector3::new(0.3, 0.2, 0.1), r).unwrap();
        let frame = Matrix3::identity();
        let extent = |line: &[(f64, f64)], k: usize| {
            let v: Vec<f64> = line
                .iter()
                .map(|q| if k == 0 { q.0 } else { q.1 })
                .collect();
            (
                v.iter().cloned().fold(f64::INFINITY, f64::min),
                v.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
            )
        };
        let top = outline(&e, &frame, [0, 1]);
        let (x0, x1) = extent(&top, 0);
        let (y0, y1) = extent(&top, 1);
        assert!((x0 - 0.8).abs() < 1e-9 && (x1 - 1.2).abs() < 1e-9);
        assert!((y0 - 1.7).abs() < 1e-9 && (y1 - 2.3).abs() < 1e-9);
        let side = outline(&e, &frame, [0, 2]);
        let (z0, z1) = extent(&side, 1);
        assert!((z0 - 2.9).abs() < 1e-9 && (z1 - 3.1).abs() < 1e-9);
    }

    #[test]
    fn outline_of_a_box_like_superquadric_spans_the_box() {
        // Semi-axes 0.3, 0.2, 0.1, turned 90 degrees about z, nearly a box: the top view spans
        // 0.2 along x and 0.3 along y, and reaches the corner's diagonal.
        let r = Matrix3::new(0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0);
        let c = Vector3::new(1.0, 2.0, 3.0);
        let s = Superquadric::new(c, Vector3::new(0.3, 0.2, 0.1), 0.1, 0.1, r).unwrap();
        let top = support_outline(&s, &Matrix3::identity(), [0, 1]);
        let max =
            |f: &dyn Fn(&(f64, f64)) -> f64| top.iter().map(f).fold(f64::NEG_INFINITY, f64::max);
        assert!((max(&|q| q.0) - 1.2).abs() < 1e-6 && (max(&|q| -q.0) + 0.8).abs() < 1e-6);
        assert!((max(&|q| q.1) - 2.3).abs() < 1e-6);
        // Near the corner (0.2, 0.3) from the centre: well beyond the inscribed ellipse.
        let corner = max(&|q| (q.0 - 1.0) / 0.2 + (q.1 - 2.0) / 0.3);
        assert!(corner > 1.9, "{corner}");
    }

    fn cloud() -> (Vec<Vector3<f64>>, Vec<u32>, Vec<Ellipsoid>) {
        let points: Vec<Vector3<f64>> = (0..500)
            .map(|i| {
                let a = f64::from(i) * 0.37;
                Vector3::new(
                    0.4 + 0.2 * a.cos(),
                    -0.3 + 0.1 * a.sin(),
                    0.7 + 2e-4 * f64::from(i),
                )
            })
            .chain(std::iter::once(Vector3::repeat(f64::NAN)))
            .collect();
        let labels = (0..points.len()).map(|i| (i % 3) as u32).collect();
        let e = Ellipsoid::sphere(Vector3::new(0.45, -0.3, 0.8), 0.05).unwrap();
        (points, labels, vec![e])
    }

    /// The 3-D view's cube contains every finite point and the ellipsoid's box, in the view
    /// frame (the world's for `up = z`), and is centred on them.
    #[test]
    fn the_cube_contains_the_cloud() {
        let (points, labels, ellipsoids) = cloud();
        let fig = CloudFigure {
            frame: frame_around(&Vector3::z()).unwrap(),
            points: &points,
            labels: &labels,
            ellipsoids: &ellipsoids,
            superquadrics: &[],
            names: ["world x [m]", "world y [m]", "world z [m]"],
        };
        let (c, side) = fig.cube();
        let inside = |p: Vector3<f64>| (p - c).amax() <= side / 2.0;
        assert!(
            points
                .iter()
                .filter(|p| p.x.is_finite())
                .all(|p| inside(*p))
        );
        assert!(inside(Vector3::new(0.45, -0.3, 0.85)));
        // The span along x is the cloud's 0.4 m, with 5 % margin.
        assert!((side - 0.4 * 1.05).abs() < 1e-3, "{side}");
        assert!((c.z - (0.7 + 0.85) / 2.0).abs() < 1e-3, "{c}");
    }

    /// The figure has three panels: their captions are in the SVG.
    #[test]
    fn the_figure_has_three_panels() {
        let (points, labels, ellipsoids) = cloud();
        let fig = CloudFigure {
            frame: Matrix3::identity(),
            points: &points,
            labels: &labels,
            ellipsoids: &ellipsoids,
            superquadrics: &[],
            names: ["world x [m]", "world y [m]", "world z [m]"],
        };
        super::super::init_fonts();
        let mut svg = String::new();
        fig.draw_on(SVGBackend::with_string(&mut svg, (1200, 400)).into_drawing_area())
            .unwrap();
        for caption in ["top view", "side view", "3-D view"] {
            assert!(svg.contains(caption), "{caption}");
        }
    }

    #[test]
    fn draws_a_png() {
        let dir = std::env::temp_dir().join(format!("swerve-cloud-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("cloud.png");
        let points = vec![
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(0.1, 0.0, 0.05),
            Vector3::repeat(f64::NAN),
        ];
        let e = Ellipsoid::sphere(Vector3::new(0.1, 0.0, 0.05), 0.02).unwrap();
        let s = Superquadric::new(e.center, e.semi_axes, 0.3, 0.5, e.rotation).unwrap();
        draw_segmented_cloud(
            &path,
            &points,
            &[1, 2, 0],
            &[e],
            &[s],
            &Vector3::z(),
            (400, 200),
        )
        .unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert!(bytes.starts_with(b"\x89PNG"));
        assert!(
            draw_segmented_cloud(&path, &points, &[1], &[], &[], &Vector3::z(), (400, 200))
                .is_err()
        );
        assert!(
            draw_segmented_cloud(
                &path,
                &points,
                &[1, 2, 0],
                &[],
                &[],
                &Vector3::zeros(),
                (400, 200)
            )
            .is_err()
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
