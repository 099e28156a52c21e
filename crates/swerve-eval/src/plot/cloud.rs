//! The perception figure: a segmented point cloud seen from the top and from the side, points
//! coloured by cluster, with the outlines of the fitted ellipsoids (their orthographic
//! projections, exact ellipses) and, dashed, of the fitted superquadrics (traced by their
//! support points).

use std::path::Path;

use nalgebra::{Matrix2, Matrix2x3, Matrix3, Vector2, Vector3};
use plotters::prelude::*;
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve::geometry::frame_around;
use swerve::geometry::superquadric::Superquadric;
use swerve::perception::Perception;

use plotters::coord::Shift;

use super::{draw_atomically, init_fonts};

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
    init_fonts();
    draw_atomically(path, |temp| {
        let root = BitMapBackend::new(temp, size).into_drawing_area();
        draw_views(
            root,
            &frame,
            points,
            labels,
            ellipsoids,
            superquadrics,
            names,
        )
    })
}

/// The two views of [`draw_segmented_cloud`] on `root`.
fn draw_views<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    frame: &Matrix3<f64>,
    points: &[Vector3<f64>],
    labels: &[u32],
    ellipsoids: &[Ellipsoid],
    superquadrics: &[Superquadric],
    names: [&str; 3],
) -> PlotResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let panels = root.split_evenly((1, 2));
    let views = [("top view", [0usize, 1]), ("side view", [0, 2])];
    for (panel, (name, axes)) in panels.iter().zip(views) {
        let project = |p: &Vector3<f64>| {
            let q = frame.transpose() * p;
            (q[axes[0]], q[axes[1]])
        };
        let projected: Vec<(f64, f64, u32)> = points
            .iter()
            .zip(labels)
            .filter(|(p, _)| p.iter().all(|c| c.is_finite()))
            .map(|(p, &l)| {
                let (a, b) = project(p);
                (a, b, l)
            })
            .collect();
        let outlines: Vec<Vec<(f64, f64)>> =
            ellipsoids.iter().map(|e| outline(e, frame, axes)).collect();
        let dashed: Vec<Vec<(f64, f64)>> = superquadrics
            .iter()
            .map(|s| support_outline(s, frame, axes))
            .collect();
        let (lo, hi) = projected
            .iter()
            .map(|&(a, b, _)| (a, b))
            .chain(outlines.iter().chain(&dashed).flatten().copied())
            .fold(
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
        // Equal scales on both axes: pad the shorter range.
        let span = (hi.0 - lo.0).max(hi.1 - lo.1).max(1e-3) * 0.55;
        let mid = ((lo.0 + hi.0) / 2.0, (lo.1 + hi.1) / 2.0);
        let mut chart = ChartBuilder::on(panel)
            .caption(
                format!("{name}, vertical: {}", names[axes[1]]),
                ("sans-serif", 18),
            )
            .margin(10)
            .x_label_area_size(45)
            .y_label_area_size(45)
            .build_cartesian_2d(mid.0 - span..mid.0 + span, mid.1 - span..mid.1 + span)?;
        chart
            .configure_mesh()
            .light_line_style(WHITE)
            .x_desc(names[axes[0]])
            .axis_desc_style(("sans-serif", 16))
            .draw()?;
        chart.draw_series(
            projected
                .iter()
                .map(|&(a, b, l)| Pixel::new((a, b), label_color(l))),
        )?;
        for (k, line) in outlines.into_iter().enumerate() {
            let color = label_color(Perception::obstacle_label(k));
            chart.draw_series(LineSeries::new(line, color.stroke_width(2)))?;
        }
        for (k, line) in dashed.into_iter().enumerate() {
            let color = label_color(Perception::obstacle_label(k));
            chart.draw_series(DashedLineSeries::new(line, 6, 4, color.stroke_width(2)))?;
        }
    }
    root.present()?;
    Ok(())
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
