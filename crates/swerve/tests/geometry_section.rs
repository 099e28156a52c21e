//! The P-plane section descriptor `lambda'` (Sec. IV-B), the orthographic projection
//! (Sec. IV-D) and the superquadric support function (eq. 10).

use nalgebra::{Matrix3, Rotation3, Vector2, Vector3};
use proptest::prelude::*;
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve::geometry::plane::PlaneFrame;
use swerve::geometry::section::{PPlaneSection, SectionPlane};
use swerve::geometry::superquadric::Superquadric;

fn rotated(axes: [f64; 3], angles: (f64, f64, f64)) -> Ellipsoid {
    Ellipsoid::new(
        Vector3::new(0.5, 0.1, -0.2),
        Vector3::from(axes),
        *Rotation3::from_euler_angles(angles.0, angles.1, angles.2).matrix(),
    )
    .unwrap()
}

#[test]
fn axis_aligned_ellipsoid_cut_by_axis_planes() {
    let (a, b, c) = (0.25, 0.15, 0.05);
    let e = Ellipsoid::axis_aligned(Vector3::new(0.5, 0.0, 0.0), Vector3::new(a, b, c)).unwrap();
    let up = Vector3::z();
    // Heading straight at the centre along x: the plane of the heading and up (xz).
    let s = PPlaneSection::new(&e, &Vector3::zeros(), &Vector3::x(), &Vector3::x(), &up).unwrap();
    assert_eq!(s.plane, SectionPlane::ReferenceUp);
    assert!((s.lambda - Vector2::new(a, c)).norm() < 1e-15);
    assert!((s.extreme_point - Vector3::new(0.5, 0.0, c)).norm() < 1e-15);
    // Offset along -y, heading +x: the plane xy, v towards the system (-y).
    let p = Vector3::new(0.0, -0.3, 0.0);
    let s = PPlaneSection::new(&e, &p, &Vector3::x(), &Vector3::x(), &up).unwrap();
    assert_eq!(s.plane, SectionPlane::Relative);
    assert!((s.lambda - Vector2::new(a, b)).norm() < 1e-15);
    assert!((s.frame.v + Vector3::y()).norm() < 1e-15);
    assert!((s.extreme_point - Vector3::new(0.5, -b, 0.0)).norm() < 1e-15);
    // Heading along y from below in z: the plane yz, lambda' = (b, c).
    let p = Vector3::new(0.5, -1.0, -0.4);
    let s = PPlaneSection::new(&e, &p, &Vector3::y(), &Vector3::x(), &up).unwrap();
    assert!((s.lambda - Vector2::new(b, c)).norm() < 1e-15);
    assert!((s.extreme_point - Vector3::new(0.5, 0.0, -c)).norm() < 1e-15);
    // At rest: the fallback heading (towards the goal) is used.
    let s = PPlaneSection::new(&e, &p, &Vector3::zeros(), &Vector3::y(), &up).unwrap();
    assert!((s.frame.u - Vector3::y()).norm() < 1e-15);
}

#[test]
fn degenerate_and_invalid_inputs() {
    let e = rotated([0.2, 0.1, 0.05], (0.1, 0.2, 0.3));
    let x = Vector3::zeros();
    let up = Vector3::z();
    let zero = Vector3::zeros();
    assert!(PPlaneSection::new(&e, &x, &zero, &zero, &up).is_err());
    let nan = Vector3::new(f64::NAN, 0.0, 0.0);
    assert!(PPlaneSection::new(&e, &nan, &Vector3::x(), &Vector3::x(), &up).is_err());
    assert!(PPlaneSection::new(&e, &x, &nan, &Vector3::x(), &up).is_err());
    // Heading at the centre and up along the heading: no plane.
    let heading = e.center - x;
    assert!(PPlaneSection::new(&e, &x, &heading, &heading, &heading).is_err());
    // The system at the centre: the reference-up plane.
    let s = PPlaneSection::new(&e, &e.center, &Vector3::x(), &Vector3::x(), &up).unwrap();
    assert_eq!(s.plane, SectionPlane::ReferenceUp);
    assert!((s.frame.v - up).norm() < 1e-15);
}

/// Brute force: rays from the centre in 200,000 plane directions to the surface; the
/// half-extents are the largest coordinates reached.
#[test]
fn rotated_section_matches_a_sampled_plane() {
    for (axes, angles, x, xdot) in [
        (
            [0.25, 0.1, 0.04],
            (0.3, -0.6, 1.2),
            Vector3::new(-0.4, 0.3, 0.2),
            Vector3::new(1.0, 0.2, -0.1),
        ),
        (
            [0.05, 0.2, 0.12],
            (1.3, 0.4, -0.2),
            Vector3::new(0.9, -0.4, 0.3),
            Vector3::new(-0.5, 0.7, 0.1),
        ),
    ] {
        let e = rotated(axes, angles);
        let s = PPlaneSection::new(&e, &x, &xdot, &xdot, &Vector3::z()).unwrap();
        // The plane contains the system and the heading.
        assert!((x - e.center).dot(&s.frame.normal()).abs() < 1e-12);
        assert!(xdot.normalize().dot(&s.frame.u) > 1.0 - 1e-12);
        assert!(s.frame.to_plane(&x).y > 0.0);
        let (mut max_u, mut max_v) = (0.0f64, 0.0f64);
        let n = 200_000;
        for k in 0..n {
            let phi = std::f64::consts::TAU * k as f64 / n as f64;
            let dir = s.frame.u * phi.cos() + s.frame.v * phi.sin();
            let t = 1.0 / e.inside_outside(&(e.center + dir)).sqrt();
            max_u = max_u.max((t * phi.cos()).abs());
            max_v = max_v.max((t * phi.sin()).abs());
        }
        assert!(
            (s.lambda.x - max_u).abs() < 1e-6,
            "{} vs {max_u}",
            s.lambda.x
        );
        assert!(
            (s.lambda.y - max_v).abs() < 1e-6,
            "{} vs {max_v}",
            s.lambda.y
        );
        // The extreme point is on the surface, in the plane, at v = lambda'_2.
        assert!((e.inside_outside(&s.extreme_point) - 1.0).abs() < 1e-12);
        assert!((s.frame.to_plane(&s.extreme_point).y - s.lambda.y).abs() < 1e-12);
        assert!((s.extreme_point - e.center).dot(&s.frame.normal()).abs() < 1e-12);
    }
}

#[test]
fn orthographic_projection_of_axis_aligned_ellipsoid() {
    let e =
        Ellipsoid::axis_aligned(Vector3::new(1.0, 0.2, 0.3), Vector3::new(0.3, 0.2, 0.1)).unwrap();
    let yz = PlaneFrame::new(Vector3::zeros(), Vector3::y(), Vector3::z()).unwrap();
    let image = e.orthographic_projection(&yz).unwrap();
    assert!((image.center - Vector2::new(0.2, 0.3)).norm() < 1e-15);
    assert!((image.semi_axes - Vector2::new(0.2, 0.1)).norm() < 1e-15);
    assert!(image.angle.abs() < 1e-15);
}

proptest! {
    #![proptest_config(ProptestConfig {
        rng_seed: proptest::test_runner::RngSeed::Fixed(2019),
        ..ProptestConfig::default()
    })]
    /// Every point of the section ellipse, mapped to 3-D, is on the ellipsoid (F = 1), and
    /// its bounding half-extents are lambda'.
    #[test]
    fn section_points_are_on_the_ellipsoid(
        a in 0.025..0.25f64, b in 0.025..0.25f64, c in 0.025..0.25f64,
        rx in -3.0..3.0f64, ry in -3.0..3.0f64, rz in -3.0..3.0f64,
        px in -1.0..1.0f64, py in -1.0..1.0f64, pz in -1.0..1.0f64,
        vx in -1.0..1.0f64, vy in -1.0..1.0f64, vz in -1.0..1.0f64,
        theta in 0.0..6.3f64,
    ) {
        let e = rotated([a, b, c], (rx, ry, rz));
        let velocity = Vector3::new(vx, vy, vz);
        let s = PPlaneSection::new(&e, &Vector3::new(px, py, pz), &velocity, &Vector3::x(), &Vector3::z()).unwrap();
        let ell = s.ellipse;
        let local = Vector2::new(ell.semi_axes.x * theta.cos(), ell.semi_axes.y * theta.sin());
        let p = s.frame.to_space(&ell.from_local(&local));
        prop_assert!((e.inside_outside(&p) - 1.0).abs() < 1e-10);
        prop_assert!((ell.half_width(&Vector2::x()) - s.lambda.x).abs() < 1e-12);
        prop_assert!((ell.half_width(&Vector2::y()) - s.lambda.y).abs() < 1e-12);
        prop_assert!((s.frame.to_plane(&s.extreme_point) - ell.support(&Vector2::y())).norm() < 1e-12);
    }

    /// The support of the projected ellipse is the projection of the 3-D support.
    #[test]
    fn projection_support_is_projected_support(
        a in 0.01..0.5f64, b in 0.01..0.5f64, c in 0.01..0.5f64,
        rx in -3.0..3.0f64, ry in -3.0..3.0f64, rz in -3.0..3.0f64,
        qx in -3.0..3.0f64, qy in -3.0..3.0f64, qz in -3.0..3.0f64,
        mx in -1.0..1.0f64, my in -1.0..1.0f64,
    ) {
        prop_assume!(mx.hypot(my) > 1e-3);
        let e = rotated([a, b, c], (rx, ry, rz));
        let q = Rotation3::from_euler_angles(qx, qy, qz);
        let plane = PlaneFrame::new(Vector3::new(0.1, -0.2, 0.3), q * Vector3::x(), q * Vector3::y()).unwrap();
        let image = e.orthographic_projection(&plane).unwrap();
        let m = Vector2::new(mx, my).normalize();
        let direction = plane.to_space(&m) - plane.origin;
        prop_assert!((image.half_width(&m) - e.half_width(&direction)).abs() < 1e-12);
        let projected = plane.to_plane(&e.support(&direction));
        prop_assert!((image.support(&m) - projected).norm() < 1e-10);
    }

    /// The closed-form superquadric support is the maximum of `n . p` over the surface: the
    /// support point is on the surface at `n . x = h`, and no sampled surface point goes
    /// further.
    #[test]
    fn superquadric_support_is_the_maximum(
        eps1 in 0.1..1.9f64, eps2 in 0.1..1.9f64,
        nx in -1.0..1.0f64, ny in -1.0..1.0f64, nz in -1.0..1.0f64,
    ) {
        prop_assume!(Vector3::new(nx, ny, nz).norm() > 1e-3);
        let s = Superquadric::new(
            Vector3::new(0.1, 0.2, 0.3),
            Vector3::new(0.3, 0.2, 0.1),
            eps1,
            eps2,
            *Rotation3::from_euler_angles(0.3, 0.5, -0.7).matrix(),
        ).unwrap();
        let n = Vector3::new(nx, ny, nz).normalize();
        let h = s.half_width(&n);
        let x = s.support(&n);
        prop_assert!((s.inside_outside(&x) - 1.0).abs() < 1e-8);
        prop_assert!(((x - s.center).dot(&n) - h).abs() < 1e-12);
        // Rays from the centre onto F = 1: none beyond h along n.
        let mut best = f64::NEG_INFINITY;
        for i in 0..60 {
            for j in 0..120 {
                let theta = std::f64::consts::PI * (i as f64 + 0.5) / 60.0;
                let phi = std::f64::consts::TAU * j as f64 / 120.0;
                let dir = Vector3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos());
                let t = s.inside_outside_local(&dir).powf(-0.5 * s.eps1);
                best = best.max((s.rotation * dir * t).dot(&n));
            }
        }
        // (Tightness: the support point itself is on the surface at n . x = h, checked above.)
        prop_assert!(best <= h + 1e-12);
    }
}

#[test]
fn superquadric_support_of_a_box_limit_is_the_corner() {
    let s = Superquadric::new(
        Vector3::zeros(),
        Vector3::new(0.3, 0.2, 0.1),
        0.1,
        0.1,
        Matrix3::identity(),
    )
    .unwrap();
    let n = Vector3::new(1.0, 1.0, 1.0).normalize();
    // The box corner's support would be 0.6 / sqrt(3); eps = 0.1 rounds it a little.
    let h = s.half_width(&n);
    assert!(h < 0.6 / 3f64.sqrt() && h > 0.9 * 0.6 / 3f64.sqrt(), "{h}");
}

proptest! {
    #![proptest_config(ProptestConfig {
        rng_seed: proptest::test_runner::RngSeed::Fixed(2019),
        ..ProptestConfig::default()
    })]
    /// `v` is the side the avoidance term turns to: eq. (8) accelerates along `R xdot`, the
    /// heading rotated by pi/2 about `r = (o - x) x xdot`, i.e. `r_hat x xdot`; its component
    /// along `v` is positive, and the system itself lies on that side (`v >= 0`).
    #[test]
    fn v_is_the_side_the_avoidance_turns_to(
        rx in -3.0..3.0f64, ry in -3.0..3.0f64, rz in -3.0..3.0f64,
        px in -1.0..1.0f64, py in -1.0..1.0f64, pz in -1.0..1.0f64,
        vx in -1.0..1.0f64, vy in -1.0..1.0f64, vz in -1.0..1.0f64,
    ) {
        let e = rotated([0.2, 0.1, 0.05], (rx, ry, rz));
        let x = Vector3::new(px, py, pz);
        let xdot = Vector3::new(vx, vy, vz);
        let r = (e.center - x).cross(&xdot);
        prop_assume!(r.norm() > 1e-3 && xdot.norm() > 1e-3);
        let s = PPlaneSection::new(&e, &x, &xdot, &Vector3::x(), &Vector3::z()).unwrap();
        prop_assert_eq!(s.plane, SectionPlane::Relative);
        let turn = r.normalize().cross(&xdot);
        prop_assert!(turn.dot(&s.frame.v) > 0.0);
        prop_assert!(s.frame.to_plane(&x).y > 0.0);
    }
}
