//! The 3-D panel of a [`SceneFigure`], on plotters' 3-D chart with the view of
//! [`super::projection`]: the ellipsoids as shaded surfaces (facets lit from the camera's
//! upper left, the ones facing away left out), the table as a plane patch under the scene,
//! the paths, the arm's capsules as thick segments, start, goal and detour points. Everything
//! but the table is drawn far to near (painter's algorithm on each facet's and segment's
//! mean depth), so a path behind an obstacle is hidden by it and one in front is not.

use nalgebra::Vector3;
use plotters::coord::Shift;
use plotters::coord::ranged3d::Cartesian3d;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use swerve::geometry::ellipsoid::Ellipsoid;

use crate::plot::palette::{
    DETOUR, GOAL, OBSTACLE, SECTION, START, TABLE, TRACK, arm_color, instant_color,
};
use crate::plot::projection::{View3d, matrix, project};
use crate::plot::scene::SceneFigure;

/// Facets of an ellipsoid's surface: around and from pole to pole.
const AROUND: usize = 28;
const POLE_TO_POLE: usize = 14;
/// Most segments a path is drawn with.
const PATH_SEGMENTS: usize = 400;
/// The share of the panel the cube's projection fills.
const FILL: f64 = 0.8;

type P3 = (f64, f64, f64);

/// One thing to draw, with its depth.
enum Item {
    Facet([P3; 4], RGBColor),
    Segment([P3; 2], RGBColor, u32),
    Cross(P3),
    Dot(P3, RGBColor),
    Start(P3),
    Goal(P3),
}

fn tuple(p: &Vector3<f64>) -> P3 {
    (p.x, p.y, p.z)
}

/// The facets of `e` facing the camera, shaded from `color`, with their depths.
fn facets(
    e: &Ellipsoid,
    color: RGBColor,
    view: &View3d,
    target: &Vector3<f64>,
    out: &mut Vec<(f64, Item)>,
) {
    let toward = view.toward_camera();
    let (right, up) = view.screen_axes();
    let light = (toward * 0.8 + up * 0.5 - right * 0.3).normalize();
    let unit = |i: usize, j: usize| {
        let phi = std::f64::consts::TAU * i as f64 / AROUND as f64;
        let theta = std::f64::consts::PI * j as f64 / POLE_TO_POLE as f64;
        Vector3::new(
            theta.sin() * phi.cos(),
            theta.sin() * phi.sin(),
            theta.cos(),
        )
    };
    let surface = |u: Vector3<f64>| e.center + e.rotation * u.component_mul(&e.semi_axes);
    for i in 0..AROUND {
        for j in 0..POLE_TO_POLE {
            let corners = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)].map(|(a, b)| unit(a, b));
            let mid = corners.iter().sum::<Vector3<f64>>().normalize();
            // The outward normal at `R diag(a) u` is `R diag(a)^-1 u`.
            let normal = (e.rotation * mid.component_div(&e.semi_axes)).normalize();
            if normal.dot(&toward) < -0.05 {
                continue;
            }
            let shade = 0.55 + 0.45 * normal.dot(&light).max(0.0);
            let c = |v: u8| (f64::from(v) * shade).round().min(255.0) as u8;
            let points = corners.map(surface);
            let depth = points
                .iter()
                .map(|p| project(view, target, p).z)
                .sum::<f64>()
                / 4.0;
            out.push((
                depth,
                Item::Facet(
                    points.map(|p| tuple(&p)),
                    RGBColor(c(color.0), c(color.1), c(color.2)),
                ),
            ));
        }
    }
}

/// The segments of a polyline (at most [`PATH_SEGMENTS`]) with their depths.
fn segments(
    points: &[Vector3<f64>],
    color: RGBColor,
    width: u32,
    view: &View3d,
    target: &Vector3<f64>,
    out: &mut Vec<(f64, Item)>,
) {
    let stride = points.len().div_ceil(PATH_SEGMENTS).max(1);
    let mut kept: Vec<&Vector3<f64>> = points.iter().step_by(stride).collect();
    if let Some(last) = points.last()
        && points.len() % stride != 1
    {
        kept.push(last);
    }
    for w in kept.windows(2) {
        let depth = project(view, target, &((w[0] + w[1]) / 2.0)).z;
        out.push((
            depth,
            Item::Segment([tuple(w[0]), tuple(w[1])], color, width),
        ));
    }
}

/// Everything but the table, far to near.
fn items(fig: &SceneFigure, view: &View3d, target: &Vector3<f64>, px_per_m: f64) -> Vec<Item> {
    let mut out = Vec::new();
    for e in &fig.ellipsoids {
        facets(e, OBSTACLE, view, target, &mut out);
    }
    let moments = fig.instants.len();
    for (k, instant) in fig.instants.iter().enumerate() {
        let color = instant_color(k, moments);
        for e in &instant.obstacles {
            facets(e, color, view, target, &mut out);
        }
    }
    for t in &fig.tracks {
        segments(t, TRACK, 1, view, target, &mut out);
    }
    for s in &fig.sections {
        segments(s, SECTION, 1, view, target, &mut out);
    }
    for l in &fig.paths {
        segments(&l.points, l.color, 2, view, target, &mut out);
    }
    let n = fig.arm.len();
    for (k, pose) in fig.arm.iter().enumerate() {
        let color = arm_color(k, n);
        for (p, q, r) in &pose.capsules {
            let width = (2.0 * r * px_per_m).round().max(2.0) as u32;
            segments(&[*p, *q], color, width, view, target, &mut out);
        }
    }
    let depth = |p: &Vector3<f64>| project(view, target, p).z;
    for p in &fig.markers {
        out.push((depth(p), Item::Cross(tuple(p))));
    }
    for (k, instant) in fig.instants.iter().enumerate() {
        let p = &instant.robot;
        out.push((depth(p), Item::Dot(tuple(p), instant_color(k, moments))));
    }
    if let Some(p) = &fig.start {
        out.push((depth(p), Item::Start(tuple(p))));
    }
    if let Some(p) = &fig.goal {
        out.push((depth(p), Item::Goal(tuple(p))));
    }
    out.sort_by(|a, b| b.0.total_cmp(&a.0));
    out.into_iter().map(|(_, item)| item).collect()
}

/// The 3-D chart of the panel.
pub type Chart3d<'a, DB> =
    ChartContext<'a, DB, Cartesian3d<RangedCoordf64, RangedCoordf64, RangedCoordf64>>;

/// A plotters projection matrix, as rows.
pub type Matrix = [[f64; 4]; 4];

/// The panel's chart on `area`: the cube of `fig` seen from its view, with the projection
/// matrix of [`matrix`] installed (returned too, with the cube's side in pixels).
fn chart<'a, DB: DrawingBackend>(
    fig: &SceneFigure,
    area: &'a DrawingArea<DB, Shift>,
) -> Result<(Chart3d<'a, DB>, Matrix, f64), String> {
    let view = fig.view_3d();
    let (c, side) = fig.cube();
    let caption = format!(
        "3-D view, {} frame (az {:.0}, el {:.0} deg; orthographic)",
        fig.frame.name(),
        view.azimuth.to_degrees(),
        view.elevation.to_degrees()
    );
    cube_chart(area, &caption, &c, side, &view)
}

/// A 3-D chart on `area` of the cube of centre `c` and side `side`, seen from `view`, with
/// the projection matrix of [`matrix`] installed (returned too, with the cube's side in
/// pixels).
pub fn cube_chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    caption: &str,
    c: &Vector3<f64>,
    side: f64,
    view: &View3d,
) -> Result<(Chart3d<'a, DB>, Matrix, f64), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    let range = |i: usize| c[i] - side / 2.0..c[i] + side / 2.0;
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 19))
        .margin(12)
        .build_cartesian_3d(range(0), range(1), range(2))
        .map_err(e)?;
    let (xs, ys) = chart.plotting_area().get_pixel_range();
    let lo = chart
        .as_coord_spec()
        .map_3d(&range(0).start, &range(1).start, &range(2).start);
    let hi = chart
        .as_coord_spec()
        .map_3d(&range(0).end, &range(1).end, &range(2).end);
    let cube = f64::from(hi.0 - lo.0);
    let m = matrix(view, cube, &xs, &ys, FILL);
    chart.with_projection(|_| m.into());
    Ok((chart, m, cube))
}

/// Draws the 3-D panel of `fig` on `area`.
pub fn draw<DB: DrawingBackend>(
    fig: &SceneFigure,
    area: &DrawingArea<DB, Shift>,
) -> Result<(), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    let view = fig.view_3d();
    let (c, side) = fig.cube();
    let range = |i: usize| c[i] - side / 2.0..c[i] + side / 2.0;
    let (mut chart, m, cube) = self::chart(fig, area)?;
    let (xs, ys) = chart.plotting_area().get_pixel_range();
    draw_axes(&mut chart)?;
    let (right, _) = view.screen_axes();
    let px_per_m = (m[0][0] * right.x + m[0][1] * right.y + m[0][2] * right.z).abs() * cube / side;
    if let Some(t) = fig.table {
        let (x0, x1, y0, y1) = (range(0).start, range(0).end, range(1).start, range(1).end);
        let corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)];
        let patch: Option<Vec<P3>> = corners
            .iter()
            .map(|&(x, y)| t.height_at(x, y).map(|z| (x, y, z)))
            .collect();
        if let Some(patch) = patch {
            chart
                .draw_series(std::iter::once(Polygon::new(
                    patch,
                    TABLE.mix(0.3).filled(),
                )))
                .map_err(e)?;
        }
    }
    for item in items(fig, &view, &c, px_per_m) {
        match item {
            Item::Facet(p, color) => chart
                .draw_series([
                    Polygon::new(p.to_vec(), color.filled()).into_dyn(),
                    PathElement::new(p.to_vec(), color.mix(0.9).stroke_width(1)).into_dyn(),
                ])
                .map(|_| ()),
            Item::Segment(p, color, width) => chart
                .draw_series(std::iter::once(PathElement::new(
                    p.to_vec(),
                    color.stroke_width(width),
                )))
                .map(|_| ()),
            Item::Cross(p) => chart
                .draw_series(std::iter::once(Cross::new(p, 6, DETOUR.stroke_width(2))))
                .map(|_| ()),
            Item::Dot(p, color) => chart
                .draw_series([
                    Circle::new(p, 6, color.filled()),
                    Circle::new(p, 6, BLACK.stroke_width(1)),
                ])
                .map(|_| ()),
            Item::Start(p) => chart
                .draw_series(std::iter::once(Circle::new(p, 6, START.filled())))
                .map(|_| ()),
            Item::Goal(p) => chart
                .draw_series(std::iter::once(TriangleMarker::new(p, 8, GOAL.filled())))
                .map(|_| ()),
        }
        .map_err(e)?;
    }
    let names = [0, 1, 2].map(|i| fig.frame.axis_name(i));
    triad(names, &view, area, (xs.start + 45, ys.end - 45))
}

/// The cube's axes, faint grids and five labels on each axis, as every 3-D view draws them.
pub fn draw_axes<'a, DB: DrawingBackend + 'a>(chart: &mut Chart3d<'a, DB>) -> Result<(), String> {
    chart
        .configure_axes()
        .light_grid_style(BLACK.mix(0.06))
        .bold_grid_style(BLACK.mix(0.12))
        .label_style(("sans-serif", 14))
        .x_labels(5)
        .y_labels(5)
        .z_labels(5)
        .max_light_lines(1)
        .draw()
        .map_err(|e| e.to_string())
}

/// A small axis triad at pixel `at` of `area`: the drawn frame's x, y and z as the view turns
/// them, each named at its tip (`names`).
pub fn triad<DB: DrawingBackend>(
    names: [&str; 3],
    view: &View3d,
    area: &DrawingArea<DB, Shift>,
    at: (i32, i32),
) -> Result<(), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    let (right, up) = view.screen_axes();
    let length = 34.0;
    let (x0, y0) = (area.get_base_pixel().0, area.get_base_pixel().1);
    let origin = (at.0 - x0, at.1 - y0);
    for i in 0..3 {
        let (dx, dy) = (right[i] * length, -up[i] * length);
        let tip = (origin.0 + dx.round() as i32, origin.1 + dy.round() as i32);
        area.draw(&PathElement::new(vec![origin, tip], BLACK.stroke_width(2)))
            .map_err(e)?;
        let label = (
            origin.0 + (dx * 1.35).round() as i32 - 5,
            origin.1 + (dy * 1.35).round() as i32 - 9,
        );
        area.draw(&Text::new(
            names[i].to_string(),
            label,
            ("sans-serif", 18).into_font(),
        ))
        .map_err(e)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::scene::PathLayer;

    /// Plotters' chart, with the matrix installed, puts known points where the view's
    /// geometry says: the cube's centre at the panel's centre, a point above it straight up
    /// by `cos(el)` of its height, a point along the baseline straight to the right.
    #[test]
    fn the_chart_projects_as_the_view_says() {
        let fig = SceneFigure {
            paths: vec![PathLayer {
                label: "p".into(),
                points: vec![Vector3::new(0.2, 0.0, 0.1), Vector3::new(1.2, 0.0, 0.1)],
                color: RGBColor(0, 0, 0),
            }],
            ..SceneFigure::default()
        };
        let view = fig.view_3d();
        assert!((view.azimuth + std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, (700, 650)).into_drawing_area();
            let (chart, _, cube) = chart(&fig, &root).unwrap();
            let (xs, ys) = chart.plotting_area().get_pixel_range();
            let (c, side) = fig.cube();
            let at = |p: Vector3<f64>| chart.as_coord_spec().translate(&(p.x, p.y, p.z));
            let centre = at(c);
            assert!(
                (centre.0 - (xs.start + xs.end) / 2).abs() <= 1,
                "{centre:?}"
            );
            assert!(
                (centre.1 - (ys.start + ys.end) / 2).abs() <= 1,
                "{centre:?}"
            );
            let up = at(c + Vector3::z() * side / 2.0);
            let right = at(c + Vector3::x() * side / 2.0);
            assert!((up.0 - centre.0).abs() <= 1 && up.1 < centre.1, "{up:?}");
            assert!(
                (right.1 - centre.1).abs() <= 1 && right.0 > centre.0,
                "{right:?}"
            );
            // The heights: up by cos(30 deg) of what right moves, to a pixel.
            let (dx, dy) = (f64::from(right.0 - centre.0), f64::from(centre.1 - up.1));
            assert!(
                (dy - dx * 30f64.to_radians().cos()).abs() <= 2.0,
                "{dx} {dy}"
            );
            assert!(cube > 100.0);
        }
    }
}
