//! The 3-D panel's view: an orthographic camera given by azimuth and elevation, and the
//! plotters projection matrix that draws with it.
//!
//! The camera looks at a target from the direction
//! `c = (cos el cos az, cos el sin az, sin el)` (az from the drawn frame's `+x` towards `+y`,
//! el above its `x-y` plane). On the screen, `right = (-sin az, cos az, 0)` and
//! `up = c x right`; a point `p` lands at `(right . (p - target), up . (p - target))` and lies
//! `-c . (p - target)` behind the target (larger is farther, plotters' convention for depth).
//!
//! The issue asks for a perspective view; plotters' 3-D charts project with an affine 4x4
//! matrix (no division by depth), so the view is orthographic: parallel lines stay
//! parallel, sizes do not shrink with distance, and the axes' scales stay readable.

use std::ops::Range;

use nalgebra::Vector3;

/// A viewpoint: azimuth and elevation in radians, in the drawn frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View3d {
    /// Azimuth of the camera's direction, from `+x` towards `+y` (rad).
    pub azimuth: f64,
    /// Elevation of the camera above the `x-y` plane (rad).
    pub elevation: f64,
}

impl View3d {
    /// The elevation of the default view (30 degrees).
    pub const DEFAULT_ELEVATION_DEG: f64 = 30.0;

    /// A view from degrees.
    pub fn degrees(azimuth: f64, elevation: f64) -> Self {
        Self {
            azimuth: azimuth.to_radians(),
            elevation: elevation.to_radians(),
        }
    }

    /// The default view of a motion along `baseline`: looking along the baseline's horizontal
    /// normal (from its right-hand side, so the motion runs left to right), elevated 30
    /// degrees. A vertical or zero baseline is looked at from `-y`.
    pub fn along_normal_of(baseline: &Vector3<f64>) -> Self {
        let heading = if baseline.xy().norm() > 1e-9 {
            baseline.y.atan2(baseline.x)
        } else {
            0.0
        };
        Self {
            azimuth: heading - std::f64::consts::FRAC_PI_2,
            elevation: Self::DEFAULT_ELEVATION_DEG.to_radians(),
        }
    }

    /// Parses `az,el` in degrees (the CLI's `--view`).
    pub fn parse(text: &str) -> Result<Self, String> {
        let parts: Vec<&str> = text.split(',').map(str::trim).collect();
        let values: Vec<f64> = parts
            .iter()
            .map(|p| p.parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|e| format!("`{text}`: {e}; expected az,el in degrees"))?;
        match values[..] {
            [az, el] if az.is_finite() && el.is_finite() && el.abs() <= 90.0 => {
                Ok(Self::degrees(az, el))
            }
            [_, _] => Err(format!(
                "`{text}`: expected a finite azimuth and an elevation within [-90, 90] degrees"
            )),
            _ => Err(format!(
                "`{text}`: expected two numbers az,el (degrees), got {}",
                values.len()
            )),
        }
    }

    /// The unit vector from the target towards the camera.
    pub fn toward_camera(&self) -> Vector3<f64> {
        let (se, ce) = self.elevation.sin_cos();
        let (sa, ca) = self.azimuth.sin_cos();
        Vector3::new(ce * ca, ce * sa, se)
    }

    /// The screen's right and up directions.
    pub fn screen_axes(&self) -> (Vector3<f64>, Vector3<f64>) {
        let (sa, ca) = self.azimuth.sin_cos();
        let right = Vector3::new(-sa, ca, 0.0);
        let up = self.toward_camera().cross(&right);
        (right, up)
    }
}

/// Where `p` lands: `(right, up, depth)` in metres from `target` (depth: larger is farther).
pub fn project(view: &View3d, target: &Vector3<f64>, p: &Vector3<f64>) -> Vector3<f64> {
    let d = p - target;
    let (right, up) = view.screen_axes();
    Vector3::new(right.dot(&d), up.dot(&d), -view.toward_camera().dot(&d))
}

/// The plotters projection matrix of `view` for a chart whose three axes span the same length
/// and are mapped onto a cube of `cube` pixels a side, drawn in the pixel ranges `(xs, ys)`:
/// the cube's centre at the ranges' centre, scaled so that the whole cube fits with a margin
/// of `1 - fill`. Rows: screen x, screen y (down), depth, homogeneous.
pub fn matrix(
    view: &View3d,
    cube: f64,
    xs: &Range<i32>,
    ys: &Range<i32>,
    fill: f64,
) -> [[f64; 4]; 4] {
    let (right, up) = view.screen_axes();
    let back = -view.toward_camera();
    let half = cube / 2.0;
    let (w, h) = (f64::from(xs.end - xs.start), f64::from(ys.end - ys.start));
    let half_width = half * right.abs().sum();
    let half_height = half * up.abs().sum();
    let k = fill * (w / 2.0 / half_width.max(1e-9)).min(h / 2.0 / half_height.max(1e-9));
    let (cx, cy) = (
        f64::from(xs.start + xs.end) / 2.0,
        f64::from(ys.start + ys.end) / 2.0,
    );
    let row = |v: Vector3<f64>, sign: f64, offset: f64| {
        let v = v * (k * sign);
        [v.x, v.y, v.z, offset - v.sum() * half]
    };
    [
        row(right, 1.0, cx),
        row(up, -1.0, cy),
        row(back, 1.0, 0.0),
        [0.0, 0.0, 0.0, 1.0],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn a_point_above_the_target_rises_by_the_cosine_of_the_elevation() {
        // Looking from -y (az -90 deg), 30 degrees up: x runs to the right, z up shortened by
        // cos 30, y (away from the camera) up by sin 30 and farther.
        let v = View3d::degrees(-90.0, 30.0);
        let t = Vector3::new(0.5, -0.2, 0.1);
        let up = project(&v, &t, &(t + Vector3::z()));
        assert!(
            close(up.x, 0.0) && close(up.y, 30f64.to_radians().cos()),
            "{up:?}"
        );
        assert!(close(up.z, -0.5), "{up:?}");
        let x = project(&v, &t, &(t + Vector3::x() * 2.0));
        assert!(
            close(x.x, 2.0) && close(x.y, 0.0) && close(x.z, 0.0),
            "{x:?}"
        );
        let y = project(&v, &t, &(t + Vector3::y()));
        assert!(close(y.x, 0.0) && close(y.y, 0.5), "{y:?}");
        assert!(close(y.z, 30f64.to_radians().cos()), "{y:?}");
        // The camera's own direction is a point on the screen's centre, in front.
        let c = project(&v, &t, &(t + v.toward_camera()));
        assert!(
            close(c.x, 0.0) && close(c.y, 0.0) && close(c.z, -1.0),
            "{c:?}"
        );
    }

    #[test]
    fn looking_straight_down_is_the_top_view() {
        let v = View3d::degrees(-90.0, 90.0);
        let p = project(&v, &Vector3::zeros(), &Vector3::new(0.3, 0.4, 0.7));
        assert!((p - Vector3::new(0.3, 0.4, -0.7)).norm() < 1e-12, "{p:?}");
    }

    #[test]
    fn the_default_view_looks_along_the_baseline_normal() {
        // A baseline along world +y: the camera sits at +x (its right-hand side), so the
        // motion runs left to right.
        let v = View3d::along_normal_of(&Vector3::new(0.0, 0.4, 0.05));
        let c = v.toward_camera();
        assert!((c - Vector3::new(30f64.to_radians().cos(), 0.0, 0.5)).norm() < 1e-12);
        let along = project(&v, &Vector3::zeros(), &Vector3::y());
        assert!(close(along.x, 1.0) && close(along.y, 0.0), "{along:?}");
    }

    #[test]
    fn the_matrix_puts_the_cube_centre_at_the_panel_centre_and_keeps_directions() {
        let v = View3d::degrees(-60.0, 25.0);
        let m = matrix(&v, 400.0, &(100..700), &(50..550), 0.9);
        let apply = |p: [f64; 3]| {
            (
                m[0][0] * p[0] + m[0][1] * p[1] + m[0][2] * p[2] + m[0][3],
                m[1][0] * p[0] + m[1][1] * p[1] + m[1][2] * p[2] + m[1][3],
            )
        };
        let (x, y) = apply([200.0, 200.0, 200.0]);
        assert!(close(x, 400.0) && close(y, 300.0), "{x} {y}");
        // One cube pixel up (z) moves the point up the screen (smaller y) by k cos(el).
        let (_, y_up) = apply([200.0, 200.0, 201.0]);
        assert!(y_up < y);
        // Every corner of the cube lies inside the panel.
        for corner in 0..8 {
            let p = [0, 1, 2].map(|i| if corner >> i & 1 == 1 { 400.0 } else { 0.0 });
            let (x, y) = apply(p);
            assert!(
                (100.0..=700.0).contains(&x) && (50.0..=550.0).contains(&y),
                "{p:?}"
            );
        }
    }

    #[test]
    fn views_parse_from_degrees() {
        let v = View3d::parse("45, 10").unwrap();
        assert!(close(v.azimuth, 45f64.to_radians()) && close(v.elevation, 10f64.to_radians()));
        assert!(View3d::parse("45").is_err());
        assert!(View3d::parse("a,b").is_err());
        assert!(View3d::parse("0,100").is_err());
        assert!(View3d::parse("nan,0").is_err());
    }
}
