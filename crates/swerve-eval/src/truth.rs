//! Ground truth for table-top experiments (Sec. V-C, Table III): the clearance between the
//! end-effector's box and the TRUE solids the synthetic camera rendered (not the ellipsoids
//! perception fitted), so a reported clearance means what it says on the real geometry.
//!
//! The box-solid distance is exact: GJK on the two convex solids given by their support maps
//! (parry3d-f64), to its convergence tolerance, so the clearances carry no sampling error.
//! GJK's tests for a degenerate simplex are absolute (squared lengths and areas of `2e-14`):
//! in metres it stops microns short on curved solids centimetres across, so the solids are
//! handed to it in millimetres ([`GJK_UNITS`]), which brings the error below 1e-9 m. Where the box overlaps a solid, EPA gives the penetration depth (the
//! shortest translation that separates them) as a negative clearance. The paper measures
//! its clearance on the real robot and does not say how; [`surface_samples`] stays for the
//! arm's capsules, whose clearance is still measured against points.

use nalgebra::{Matrix3, Vector3};
use parry3d_f64::math::{Pose, Vector};
use parry3d_f64::query::details::{
    contact_support_map_support_map, distance_support_map_support_map,
};
use parry3d_f64::shape::SupportMap;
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

/// `+1` or `-1` by the sign of `v` (`+1` at zero: any point of a face supports it).
fn sign(v: f64) -> f64 {
    if v < 0.0 { -1.0 } else { 1.0 }
}

/// A true solid as a support map, in the world frame.
struct SolidSupport<'a>(&'a Solid);

impl SolidSupport<'_> {
    /// The solid's point furthest along `d` (world frame).
    fn support(&self, d: &Vector3<f64>) -> Vector3<f64> {
        let local =
            |center: Vector3<f64>, rotation: &Matrix3<f64>, s: Vector3<f64>| center + rotation * s;
        match *self.0 {
            Solid::Cuboid {
                center,
                half_extents: h,
                rotation,
            } => {
                let q = rotation.tr_mul(d);
                local(center, &rotation, q.zip_map(&h, |v, h| sign(v) * h))
            }
            Solid::Ellipsoid(e) => {
                // argmax of q.x over x^T A^-2 x <= 1: x = A^2 q / |A q|.
                let q = e.rotation.tr_mul(d);
                let scaled = q.component_mul(&e.semi_axes);
                let length = scaled.norm();
                if length == 0.0 {
                    return e.center;
                }
                local(
                    e.center,
                    &e.rotation,
                    scaled.component_mul(&e.semi_axes) / length,
                )
            }
            Solid::Cylinder {
                center,
                radius,
                half_height,
                rotation,
            } => {
                let q = rotation.tr_mul(d);
                let across = q.x.hypot(q.y);
                let (x, y) = if across > 0.0 {
                    (radius * q.x / across, radius * q.y / across)
                } else {
                    (0.0, 0.0)
                };
                local(
                    center,
                    &rotation,
                    Vector3::new(x, y, sign(q.z) * half_height),
                )
            }
        }
    }
}

impl SupportMap for SolidSupport<'_> {
    fn local_support_point(&self, dir: Vector) -> Vector {
        to_parry(&self.support(&from_parry(dir)))
    }
}

/// The end-effector's axis-aligned box: centre and half-extents, world frame.
struct BoxSupport {
    center: Vector3<f64>,
    half_extents: Vector3<f64>,
}

impl SupportMap for BoxSupport {
    fn local_support_point(&self, dir: Vector) -> Vector {
        let d = from_parry(dir);
        to_parry(&(self.center + d.zip_map(&self.half_extents, |v, h| sign(v) * h)))
    }
}

/// The units GJK works in: millimetres (see the module documentation).
pub const GJK_UNITS: f64 = 1e3;

/// A point in GJK's units.
fn to_parry(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x, v.y, v.z) * GJK_UNITS
}

/// A direction from GJK (its length does not matter).
fn from_parry(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

/// The exact distance between the axis-aligned box of half-extents `h` centred at `p` and
/// the solid; minus the penetration depth where they overlap (0 if EPA finds no depth).
pub fn box_distance(p: &Vector3<f64>, solid: &Solid, h: &Vector3<f64>) -> f64 {
    let solid = SolidSupport(solid);
    let boxed = BoxSupport {
        center: *p,
        half_extents: *h,
    };
    let d = distance_support_map_support_map(&Pose::IDENTITY, &solid, &boxed);
    if d > 0.0 {
        return d / GJK_UNITS;
    }
    contact_support_map_support_map(&Pose::IDENTITY, &solid, &boxed, 0.0)
        .map_or(0.0, |c| c.dist.min(0.0) / GJK_UNITS)
}

/// The minimum over the path of [`box_distance`]: the clearance of the end-effector's
/// axis-aligned box (half-extents `h`, centred on each path point) to the solid, negative
/// when the box overlaps it (by the deepest penetration along the path).
pub fn box_clearance(path: &[Vector3<f64>], solid: &Solid, h: &Vector3<f64>) -> f64 {
    path.iter()
        .map(|p| box_distance(p, solid, h))
        .fold(f64::INFINITY, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;
    use swerve::geometry::ellipsoid::Ellipsoid;

    fn cube() -> Solid {
        Solid::Cuboid {
            center: Vector3::zeros(),
            half_extents: Vector3::repeat(0.1),
            rotation: Matrix3::identity(),
        }
    }

    #[test]
    fn clearance_of_a_box_past_a_cube_and_through_it() {
        let h = Vector3::repeat(0.02);
        // A path along x at y = 0.3: the box's face is 0.3 - 0.02 - 0.1 = 0.18 from the cube.
        let path: Vec<_> = (0..=40)
            .map(|i| Vector3::new(-0.5 + i as f64 * 0.025, 0.3, 0.0))
            .collect();
        assert!((box_clearance(&path, &cube(), &h) - 0.18).abs() < 1e-9);
        // Edge to edge: the box's corner (0.18, 0.18, 0) - the cube's edge (0.1, 0.1, z).
        let d = box_distance(&Vector3::new(0.2, 0.2, 0.0), &cube(), &h);
        assert!((d - 0.08 * 2f64.sqrt()).abs() < 1e-9, "{d}");
        // The box reaches 0.03 into the cube's +x face: the shortest separation is 0.03.
        let d = box_distance(&Vector3::new(0.09, 0.0, 0.0), &cube(), &h);
        assert!((d + 0.03).abs() < 1e-6, "{d}");
        let through: Vec<_> = (0..=40)
            .map(|i| Vector3::new(-0.5 + i as f64 * 0.025, 0.0, 0.0))
            .collect();
        // At the centre the box must move 0.1 + 0.02 to leave.
        assert!((box_clearance(&through, &cube(), &h) + 0.12).abs() < 1e-6);
    }

    #[test]
    fn clearance_to_a_tilted_cylinder_and_a_sphere() {
        let h = Vector3::repeat(0.02);
        let cylinder = Solid::Cylinder {
            center: Vector3::zeros(),
            radius: 0.05,
            half_height: 0.1,
            rotation: Matrix3::identity(),
        };
        let d = box_distance(&Vector3::new(0.2, 0.0, 0.0), &cylinder, &h);
        assert!((d - 0.13).abs() < 1e-9, "{d}");
        // Lying along x: from above, the box bottom is 0.2 - 0.02 - 0.05 away.
        let lying = Solid::Cylinder {
            center: Vector3::zeros(),
            radius: 0.05,
            half_height: 0.1,
            rotation: *Rotation3::from_axis_angle(&Vector3::y_axis(), 0.5 * std::f64::consts::PI)
                .matrix(),
        };
        let d = box_distance(&Vector3::new(0.07, 0.0, 0.2), &lying, &h);
        assert!((d - 0.13).abs() < 1e-9, "{d}");
        assert!(
            contains(&cylinder, &Vector3::new(0.0, 0.04, 0.09))
                && !contains(&cylinder, &Vector3::new(0.0, 0.06, 0.0))
        );
        // A ball: the distance from its centre to the box, less the radius.
        let ball = Solid::Ellipsoid(
            Ellipsoid::new(Vector3::zeros(), Vector3::repeat(0.1), Matrix3::identity()).unwrap(),
        );
        let p = Vector3::new(0.15, 0.12, 0.05);
        // Every coordinate beyond the half-extent: the box's nearest point is its corner.
        let d = box_distance(&p, &ball, &h);
        let expected = (p - h).norm();
        assert!(
            (d - (expected - 0.1)).abs() < 1e-8,
            "{d} vs {}",
            expected - 0.1
        );
    }

    /// On a tilted ellipsoid the exact clearance is never above the one to dense surface
    /// samples, and within their spacing of it.
    #[test]
    fn exact_clearance_agrees_with_dense_samples_on_an_ellipsoid() {
        let e = Ellipsoid::new(
            Vector3::new(0.1, -0.05, 0.12),
            Vector3::new(0.12, 0.07, 0.05),
            *Rotation3::from_euler_angles(0.4, -0.3, 1.1).matrix(),
        )
        .unwrap();
        let solid = Solid::Ellipsoid(e);
        let samples = surface_samples(&solid, 0.002);
        let h = Vector3::new(0.04, 0.03, 0.02);
        for k in 0..24 {
            let p = e.center + 0.3 * swerve::geometry::fibonacci_direction(k, 24);
            let exact = box_distance(&p, &solid, &h);
            let sampled = samples
                .iter()
                .map(|q| {
                    let d = (q - p).abs() - h;
                    d.map(|v| v.max(0.0)).norm()
                })
                .fold(f64::INFINITY, f64::min);
            assert!(
                exact > 0.0 && exact <= sampled + 1e-9,
                "{k}: {exact} {sampled}"
            );
            assert!(sampled - exact < 0.002, "{k}: {exact} {sampled}");
        }
    }
}
