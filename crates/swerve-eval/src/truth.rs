//! Ground truth for table-top experiments: the clearance between the end-effector's box and
//! the TRUE solids the synthetic camera rendered (not the ellipsoids perception fitted), so a
//! reported clearance means what it says on the real geometry.

use nalgebra::Vector3;
use swerve::perception::synthetic::Solid;

/// Points on the surface of a solid, about `spacing` apart.
pub fn surface_samples(solid: &Solid, spacing: f64) -> Vec<Vector3<f64>> {
    let spacing = spacing.max(1e-3);
    let steps = |length: f64| ((length / spacing).ceil() as usize).max(1);
    let mut out = Vec::new();
    match *solid {
        Solid::Cuboid {
            center,
            half_extents: h,
            rotation,
        } => {
            // Each pair of opposite faces, as a grid.
            for axis in 0..3 {
                let (a, b) = ((axis + 1) % 3, (axis + 2) % 3);
                let (na, nb) = (steps(2.0 * h[a]), steps(2.0 * h[b]));
                for side in [-1.0, 1.0] {
                    for i in 0..=na {
                        for j in 0..=nb {
                            let mut q = Vector3::zeros();
                            q[axis] = side * h[axis];
                            q[a] = -h[a] + 2.0 * h[a] * i as f64 / na as f64;
                            q[b] = -h[b] + 2.0 * h[b] * j as f64 / nb as f64;
                            out.push(center + rotation * q);
                        }
                    }
                }
            }
        }
        Solid::Ellipsoid(e) => {
            let area = 4.0 * std::f64::consts::PI * e.semi_axes.max().powi(2);
            let n = ((area / (spacing * spacing)) as usize).clamp(200, 200_000);
            out = e.surface_samples(n);
        }
        Solid::Cylinder {
            center,
            radius,
            half_height,
            rotation,
        } => {
            let around = steps(std::f64::consts::TAU * radius).max(12);
            let along = steps(2.0 * half_height);
            let rings = steps(radius);
            for k in 0..around {
                let phi = std::f64::consts::TAU * k as f64 / around as f64;
                let (c, s) = (phi.cos(), phi.sin());
                for j in 0..=along {
                    let z = -half_height + 2.0 * half_height * j as f64 / along as f64;
                    out.push(center + rotation * Vector3::new(radius * c, radius * s, z));
                }
                for ring in 1..=rings {
                    let r = radius * ring as f64 / rings as f64;
                    for z in [-half_height, half_height] {
                        out.push(center + rotation * Vector3::new(r * c, r * s, z));
                    }
                }
            }
            out.push(center + rotation * Vector3::new(0.0, 0.0, half_height));
            out.push(center + rotation * Vector3::new(0.0, 0.0, -half_height));
        }
    }
    out
}

/// Whether `p` is inside the solid.
pub fn contains(solid: &Solid, p: &Vector3<f64>) -> bool {
    match *solid {
        Solid::Cuboid {
            center,
            half_extents,
            rotation,
        } => {
            let q = rotation.tr_mul(&(p - center));
            (0..3).all(|i| q[i].abs() <= half_extents[i])
        }
        Solid::Ellipsoid(e) => e.inside_outside(p) <= 1.0,
        Solid::Cylinder {
            center,
            radius,
            half_height,
            rotation,
        } => {
            let q = rotation.tr_mul(&(p - center));
            q.z.abs() <= half_height && q.x.hypot(q.y) <= radius
        }
    }
}

/// Signed distance from `q` to the axis-aligned box of half-extents `h` centred at `p`
/// (negative inside).
#[inline]
fn point_box_distance(q: &Vector3<f64>, p: &Vector3<f64>, h: &Vector3<f64>) -> f64 {
    let d = (q - p).abs() - h;
    let outside = d.map(|v| v.max(0.0)).norm();
    if outside > 0.0 { outside } else { d.max() }
}

/// The minimum distance between the end-effector's axis-aligned box (half-extents `h`,
/// centred on each path point) and a solid given by its surface samples; negative when the
/// box overlaps the solid (by the depth of the deepest sample, or the box centre being
/// inside the solid).
pub fn box_clearance(
    path: &[Vector3<f64>],
    solid: &Solid,
    samples: &[Vector3<f64>],
    h: &Vector3<f64>,
) -> f64 {
    let mut best = f64::INFINITY;
    for p in path {
        let d = samples
            .iter()
            .map(|q| point_box_distance(q, p, h))
            .fold(f64::INFINITY, f64::min);
        let d = if contains(solid, p) { -d.abs() } else { d };
        best = best.min(d);
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix3;

    #[test]
    fn clearance_of_a_box_past_a_cube() {
        let cube = Solid::Cuboid {
            center: Vector3::zeros(),
            half_extents: Vector3::repeat(0.1),
            rotation: Matrix3::identity(),
        };
        let samples = surface_samples(&cube, 0.005);
        let h = Vector3::repeat(0.02);
        // A path along x at y = 0.3: the box's face is 0.3 - 0.02 - 0.1 = 0.18 from the cube.
        let path: Vec<_> = (0..=40)
            .map(|i| Vector3::new(-0.5 + i as f64 * 0.025, 0.3, 0.0))
            .collect();
        assert!((box_clearance(&path, &cube, &samples, &h) - 0.18).abs() < 1e-9);
        // Through the cube: negative.
        let through: Vec<_> = (0..=40)
            .map(|i| Vector3::new(-0.5 + i as f64 * 0.025, 0.0, 0.0))
            .collect();
        assert!(box_clearance(&through, &cube, &samples, &h) < -0.05);
        let cyl = Solid::Cylinder {
            center: Vector3::zeros(),
            radius: 0.05,
            half_height: 0.1,
            rotation: Matrix3::identity(),
        };
        let s = surface_samples(&cyl, 0.003);
        let d = box_clearance(&[Vector3::new(0.2, 0.0, 0.0)], &cyl, &s, &h);
        assert!((d - 0.13).abs() < 1e-3, "{d}");
        assert!(
            contains(&cyl, &Vector3::new(0.0, 0.04, 0.09))
                && !contains(&cyl, &Vector3::new(0.0, 0.06, 0.0))
        );
    }
}
