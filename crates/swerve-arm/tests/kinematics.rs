//! Forward kinematics against the Panda's published (modified) DH parameters, written here
//! independently of the URDF, and the Jacobian against finite differences.

use nalgebra::{Isometry3, Matrix4, Rotation3, Translation3, UnitQuaternion, Vector3};
use proptest::prelude::*;
use swerve_arm::kinematics::{Jacobian, Kinematics, PointJacobian};
use swerve_arm::model::{JointVector, Robot};

const URDF: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/panda/urdf/panda_collision.urdf"
);
const SRDF: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/panda/srdf/panda.srdf");

fn panda() -> Robot {
    Robot::from_urdf_file(URDF, "panda_hand_tcp")
        .unwrap()
        .with_srdf_file(SRDF)
        .unwrap()
}

/// Franka's modified DH table (Craig's convention): `(a, d, alpha)` per joint, then the
/// flange (d = 0.107); `T_i = RotX(alpha) TransX(a) RotZ(theta) TransZ(d)`.
const DH: [(f64, f64, f64); 7] = [
    (0.0, 0.333, 0.0),
    (0.0, 0.0, -std::f64::consts::FRAC_PI_2),
    (0.0, 0.316, std::f64::consts::FRAC_PI_2),
    (0.0825, 0.0, std::f64::consts::FRAC_PI_2),
    (-0.0825, 0.384, -std::f64::consts::FRAC_PI_2),
    (0.0, 0.0, std::f64::consts::FRAC_PI_2),
    (0.088, 0.0, std::f64::consts::FRAC_PI_2),
];

fn dh(a: f64, d: f64, alpha: f64, theta: f64) -> Matrix4<f64> {
    let (ca, sa) = (alpha.cos(), alpha.sin());
    let (ct, st) = (theta.cos(), theta.sin());
    Matrix4::new(
        ct,
        -st,
        0.0,
        a, //
        st * ca,
        ct * ca,
        -sa,
        -d * sa, //
        st * sa,
        ct * sa,
        ca,
        d * ca, //
        0.0,
        0.0,
        0.0,
        1.0,
    )
}

/// The TCP by DH: flange d = 0.107, the hand turned by -pi/4 about z, the TCP 0.1034 along z.
fn dh_tcp(q: &[f64; 7]) -> Matrix4<f64> {
    let mut t = Matrix4::<f64>::identity();
    for (k, &(a, d, alpha)) in DH.iter().enumerate() {
        t *= dh(a, d, alpha, q[k]);
    }
    t *= dh(0.0, 0.107, 0.0, 0.0);
    t *= dh(0.0, 0.0, 0.0, -std::f64::consts::FRAC_PI_4);
    t * dh(0.0, 0.1034, 0.0, 0.0)
}

fn assert_pose(k: &Kinematics, q: &[f64; 7], tolerance: f64) {
    let expected = dh_tcp(q);
    let got = k.tcp().to_homogeneous();
    let error = (got - expected).abs().max();
    assert!(error < tolerance, "q {q:?}: got\n{got}expected\n{expected}");
}

#[test]
fn zero_pose_matches_the_dh_table_and_the_known_position() {
    let robot = panda();
    let mut k = Kinematics::new(&robot);
    k.update(&JointVector::zeros());
    // Stretched up: x = a7 = 0.088, z = 0.333 + 0.316 + 0.384 - 0.107 - 0.1034, pointing down.
    let p = k.tcp().translation.vector;
    assert!((p - Vector3::new(0.088, 0.0, 0.8226)).norm() < 1e-12, "{p}");
    let down = k.tcp().rotation * Vector3::z();
    assert!((down + Vector3::z()).norm() < 1e-12);
    assert_pose(&k, &[0.0; 7], 1e-12);
}

#[test]
fn ready_pose_matches_the_dh_table() {
    let robot = panda();
    let ready = robot.named_pose("ready").unwrap();
    let q: [f64; 7] = std::array::from_fn(|i| ready[i]);
    // The SRDF's values, written to 6 digits (so not the constants pi/4, pi/2).
    #[allow(clippy::approx_constant)]
    let srdf = [0.0, -0.785398, 0.0, -2.35619, 0.0, 1.5707, 0.785398];
    assert_eq!(q, srdf);
    let mut k = Kinematics::new(&robot);
    k.update(&ready);
    assert_pose(&k, &q, 1e-12);
    // The well-known ready pose: the TCP 0.307 m in front of the base and 0.487 m up (the
    // flange 0.590 m up, the hand 0.1034 m long), pointing down.
    let p = k.tcp().translation.vector;
    assert!(
        (p.x - 0.3069).abs() < 1e-3 && p.y.abs() < 1e-6 && (p.z - 0.4869).abs() < 1e-3,
        "{p}"
    );
    let r = k.tcp().rotation.to_rotation_matrix();
    assert!((r * Vector3::z() + Vector3::z()).norm() < 1e-4);
}

#[test]
fn the_base_pose_moves_everything() {
    let base = Isometry3::from_parts(
        Translation3::new(0.1, -0.5, 0.02),
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_euler_angles(0.0, 0.0, 1.2)),
    );
    let robot = panda();
    let moved = robot.clone().with_base(base);
    let q = robot.named_pose("ready").unwrap();
    let (mut a, mut b) = (Kinematics::new(&robot), Kinematics::new(&moved));
    a.update(&q);
    b.update(&q);
    let expected = base * a.tcp();
    assert!(
        (expected.to_homogeneous() - b.tcp().to_homogeneous())
            .abs()
            .max()
            < 1e-12
    );
    for (ca, cb) in a.capsules().iter().zip(b.capsules()) {
        assert!((base.transform_point(&ca.a.into()).coords - cb.a).norm() < 1e-12);
    }
}

fn finite_difference_check(q: JointVector) {
    let robot = panda();
    let mut k = Kinematics::new(&robot);
    k.update(&q);
    let mut j = Jacobian::zeros();
    k.tcp_jacobian(&mut j);
    let tcp = *k.tcp();
    // A point on link 4 (frame 4), fixed in that frame.
    let local = Vector3::new(0.05, 0.1, -0.02);
    let point = k.frames()[4].transform_point(&local.into()).coords;
    let mut jp = PointJacobian::zeros();
    k.point_jacobian(&point, 4, &mut jp);
    let h = 1e-6;
    for i in 0..7 {
        let mut plus = q;
        plus[i] += h;
        let mut minus = q;
        minus[i] -= h;
        let mut kp = k.clone();
        kp.update(&plus);
        let mut km = k.clone();
        km.update(&minus);
        let dp = (kp.tcp().translation.vector - km.tcp().translation.vector) / (2.0 * h);
        let dr = (kp.tcp().rotation * km.tcp().rotation.inverse()).scaled_axis() / (2.0 * h);
        let column = j.column(i);
        assert!(
            (column.fixed_rows::<3>(0) - dp).norm() < 1e-7,
            "joint {i} linear"
        );
        assert!(
            (column.fixed_rows::<3>(3) - dr).norm() < 1e-7,
            "joint {i} angular"
        );
        let dpoint = (kp.frames()[4].transform_point(&local.into()).coords
            - km.frames()[4].transform_point(&local.into()).coords)
            / (2.0 * h);
        assert!((jp.column(i) - dpoint).norm() < 1e-7, "joint {i} point");
    }
    let _ = tcp;
}

#[test]
fn jacobian_matches_finite_differences_at_ready() {
    finite_difference_check(panda().named_pose("ready").unwrap());
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, rng_seed: proptest::test_runner::RngSeed::Fixed(15), ..ProptestConfig::default() })]

    #[test]
    fn fk_matches_dh_and_jacobian_matches_finite_differences(u in proptest::array::uniform7(0.0f64..1.0)) {
        let robot = panda();
        let mut q = JointVector::zeros();
        for (i, j) in robot.joints.iter().enumerate() {
            q[i] = j.lower + u[i] * (j.upper - j.lower);
        }
        let mut k = Kinematics::new(&robot);
        k.update(&q);
        assert_pose(&k, &std::array::from_fn(|i| q[i]), 1e-12);
        finite_difference_check(q);
    }
}

#[test]
fn the_chain_and_capsules_of_the_panda() {
    let robot = panda();
    assert_eq!(robot.dof(), 7);
    assert_eq!(robot.base_link, "panda_link0");
    let names: Vec<&str> = robot.links.iter().map(|l| l.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "panda_link0",
            "panda_link1",
            "panda_link2",
            "panda_link3",
            "panda_link4",
            "panda_link5",
            "panda_link6",
            "panda_link7",
            "panda_hand",
            "panda_leftfinger",
            "panda_rightfinger"
        ]
    );
    // Each cylinder capped by two spheres is one capsule; link5 and link7 have two.
    let counts: Vec<usize> = robot.links.iter().map(|l| l.capsules.len()).collect();
    assert_eq!(counts, [1, 1, 1, 1, 1, 2, 1, 2, 1, 1, 1]);
    let j = &robot.joints[3];
    assert_eq!(
        (j.name.as_str(), j.lower, j.upper, j.velocity),
        ("panda_joint4", -3.0718, -0.0698, 2.175)
    );
    assert_eq!(robot.joints[6].velocity, 2.61);
    // link1's capsule: radius 9 cm, axis from z = -0.333 to -0.05 in its frame.
    let c = robot.links[1].capsules[0];
    assert_eq!(c.radius, 0.09);
    assert!((c.a - Vector3::new(0.0, 0.0, -0.333)).norm() < 1e-12);
    assert!((c.b - Vector3::new(0.0, 0.0, -0.05)).norm() < 1e-12);
}

#[test]
fn the_hand_box_bounds_the_hand_and_fingers() {
    use swerve_arm::hand::HandBox;
    let robot = panda();
    let names: Vec<&str> = robot
        .hand
        .iter()
        .map(|&l| robot.links[l].name.as_str())
        .collect();
    assert_eq!(
        names,
        ["panda_hand", "panda_leftfinger", "panda_rightfinger"]
    );
    let b = HandBox::of(&robot).unwrap();
    // The hand's capsule: radius 5 cm round a 15 cm segment across its y axis, 3 cm above the
    // hand's frame, i.e. 7.34 cm behind the TCP; the closed fingertips 1.5 cm beyond the TCP.
    // (The TCP frame is the hand frame moved 0.1034 m along its z axis.)
    let lo = b.center - b.half_extents;
    let hi = b.center + b.half_extents;
    assert!(
        (lo - Vector3::new(-0.05, -0.125, -0.1234)).norm() < 1e-3,
        "{lo}"
    );
    assert!(
        (hi - Vector3::new(0.05, 0.125, 0.015)).norm() < 1e-3,
        "{hi}"
    );
    // Every capsule end of the hand, in the TCP frame at some pose, lies in the box.
    let mut k = Kinematics::new(&robot);
    k.update(&robot.named_pose("ready").unwrap());
    let to_tcp = k.tcp().inverse();
    for c in 0..k.capsules().len() {
        if robot.hand.contains(&k.capsule_link(c)) {
            let cap = k.capsules()[c];
            for end in [cap.a, cap.b] {
                let local = to_tcp.transform_point(&end.into()).coords - b.center;
                assert!((local.abs() + Vector3::repeat(cap.radius) - b.half_extents).max() < 1e-9);
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, rng_seed: proptest::test_runner::RngSeed::Fixed(15), ..ProptestConfig::default() })]

    /// Pushes summed per frame as forces and moments give the joint velocities of the point
    /// Jacobians' transposes, push by push.
    #[test]
    fn wrenches_match_the_point_jacobians(
        u in proptest::array::uniform7(0.0f64..1.0),
        pushes in proptest::collection::vec(
            (0usize..8, proptest::array::uniform3(-1.0f64..1.0), proptest::array::uniform3(-1.0f64..1.0), 0.0f64..100.0),
            1..12,
        ),
    ) {
        let robot = panda();
        let mut q = JointVector::zeros();
        for (i, j) in robot.joints.iter().enumerate() {
            q[i] = j.lower + u[i] * (j.upper - j.lower);
        }
        let mut k = Kinematics::new(&robot);
        k.update(&q);
        let mut force = [Vector3::zeros(); 8];
        let mut moment = [Vector3::zeros(); 8];
        let (mut by_matrix, mut by_push, mut by_wrench) =
            (JointVector::zeros(), JointVector::zeros(), JointVector::zeros());
        let mut jp = PointJacobian::zeros();
        for (frame, p, n, w) in pushes {
            let (p, n) = (Vector3::from(p), Vector3::from(n));
            k.point_jacobian(&p, frame, &mut jp);
            by_matrix += jp.transpose() * n * w;
            k.add_point_jacobian_transpose(&p, frame, &n, w, &mut by_push);
            force[frame] += n * w;
            moment[frame] += p.cross(&(n * w));
        }
        k.add_wrenches_jacobian_transpose(&force, &moment, &mut by_wrench);
        let scale = 1.0 + by_matrix.norm();
        prop_assert!((by_push - by_matrix).norm() <= 1e-12 * scale);
        prop_assert!((by_wrench - by_matrix).norm() <= 1e-12 * scale, "{by_wrench} vs {by_matrix}");
    }
}
