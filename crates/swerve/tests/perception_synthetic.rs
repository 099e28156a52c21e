//! The synthetic depth camera: exact hits lie on the true surfaces, occluded objects are
//! hidden, label counts match the solids' apparent sizes, noise is seeded and depth-scaled.

use nalgebra::{Matrix3, Rotation3, Vector2, Vector3};
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve::perception::synthetic::{
    FIRST_OBJECT_LABEL, NO_HIT, Solid, SyntheticCamera, SyntheticScene, TABLE_LABEL, TableTop,
    look_at, render,
};

fn count(labels: &[u32], l: u32) -> usize {
    labels.iter().filter(|&&x| x == l).count()
}

fn exact_camera(eye: Vector3<f64>) -> SyntheticCamera {
    SyntheticCamera {
        noise: 0.0,
        ..SyntheticCamera::kinect(
            look_at(&eye, &Vector3::new(0.0, 0.0, 0.05), &Vector3::z()).unwrap(),
            0,
        )
    }
}

#[test]
fn exact_hits_lie_on_the_true_surfaces() {
    let rot = Rotation3::from_euler_angles(0.0, 0.0, 0.4).into_inner();
    let cuboid = Solid::Cuboid {
        center: Vector3::new(-0.15, 0.0, 0.05),
        half_extents: Vector3::new(0.05, 0.08, 0.05),
        rotation: rot,
    };
    let ellipsoid = Ellipsoid::new(
        Vector3::new(0.15, 0.05, 0.06),
        Vector3::new(0.08, 0.05, 0.06),
        rot,
    )
    .unwrap();
    let cylinder = Solid::Cylinder {
        center: Vector3::new(0.0, -0.2, 0.07),
        radius: 0.04,
        half_height: 0.07,
        rotation: Matrix3::identity(),
    };
    let scene = SyntheticScene {
        table: Some(TableTop::level()),
        objects: vec![cuboid, Solid::Ellipsoid(ellipsoid), cylinder],
    };
    let frame = render(&scene, &exact_camera(Vector3::new(0.0, 0.9, 0.7))).unwrap();
    let world = frame.cloud.transformed(&frame.camera_pose);
    let labels = frame.cloud.labels().unwrap();
    for (i, p) in world.points().iter().enumerate() {
        match labels[i] {
            NO_HIT => assert!(p.x.is_nan()),
            TABLE_LABEL => {
                assert!(p.z.abs() < 1e-9, "{p:?}");
                assert!(p.x.abs() <= 0.6 + 1e-9 && p.y.abs() <= 0.4 + 1e-9);
            }
            2 => {
                // On the box: the largest normalised local coordinate is 1.
                let q = rot.transpose() * (p - Vector3::new(-0.15, 0.0, 0.05));
                let f = (q.x.abs() / 0.05)
                    .max(q.y.abs() / 0.08)
                    .max(q.z.abs() / 0.05);
                assert!((f - 1.0).abs() < 1e-9, "{f}");
            }
            3 => assert!((ellipsoid.inside_outside(p) - 1.0).abs() < 1e-9),
            4 => {
                let q = p - Vector3::new(0.0, -0.2, 0.07);
                let radial = (q.x * q.x + q.y * q.y).sqrt();
                let on_side = (radial - 0.04).abs() < 1e-9 && q.z.abs() <= 0.07 + 1e-9;
                let on_cap = (q.z.abs() - 0.07).abs() < 1e-9 && radial <= 0.04 + 1e-9;
                assert!(on_side || on_cap, "{q:?}");
            }
            other => panic!("unexpected label {other}"),
        }
    }
    for l in 1..5 {
        assert!(count(labels, l) > 500, "label {l}: {}", count(labels, l));
    }
}

#[test]
fn occluded_objects_are_hidden_and_counts_are_plausible() {
    // From straight above, a 10 cm cube hides a 4 cm cube right below it.
    let cube = |z: f64, h: f64| Solid::Cuboid {
        center: Vector3::new(0.0, 0.0, z),
        half_extents: Vector3::repeat(h),
        rotation: Matrix3::identity(),
    };
    let scene = SyntheticScene {
        table: Some(TableTop::level()),
        objects: vec![cube(0.3, 0.05), cube(0.1, 0.02)],
    };
    let eye = Vector3::new(0.0, 0.0, 1.0);
    let camera = SyntheticCamera {
        noise: 0.0,
        ..SyntheticCamera::kinect(look_at(&eye, &Vector3::zeros(), &Vector3::y()).unwrap(), 0)
    };
    let frame = render(&scene, &camera).unwrap();
    let labels = frame.cloud.labels().unwrap();
    assert_eq!(count(labels, FIRST_OBJECT_LABEL + 1), 0);
    // The top face (10 cm at 0.65 m, f = 525 px) covers (0.1 / 0.65 * 525)^2 ~ 6,524 pixels.
    let top = count(labels, FIRST_OBJECT_LABEL) as f64;
    assert!((top - 6524.0).abs() / 6524.0 < 0.03, "{top}");
    // The table (1.2 x 0.8 m at 1 m) spans 630 x 420 px, minus the cube's shadow.
    let table_px = count(labels, TABLE_LABEL) as f64;
    assert!(
        (table_px - (630.0 * 420.0 - top)).abs() / table_px < 0.02,
        "{table_px}"
    );
    // Depths: the cube's top is at 0.65 m.
    for (p, &l) in frame.cloud.points().iter().zip(labels) {
        if l == FIRST_OBJECT_LABEL {
            assert!((p.z - 0.65).abs() < 1e-9);
        }
    }
}

#[test]
fn noise_is_seeded_and_grows_with_depth_squared() {
    let scene = SyntheticScene {
        table: Some(TableTop {
            half_extents: Vector2::new(5.0, 5.0),
            ..TableTop::level()
        }),
        objects: vec![],
    };
    let run = |seed, height: f64| {
        let pose = look_at(
            &Vector3::new(0.0, 0.0, height),
            &Vector3::zeros(),
            &Vector3::y(),
        )
        .unwrap();
        render(&scene, &SyntheticCamera::kinect(pose, seed)).unwrap()
    };
    assert_eq!(run(3, 1.0), run(3, 1.0));
    assert_ne!(run(3, 1.0), run(4, 1.0));
    // Looking straight down, the depth error is z_noisy - height, with std 1.5e-3 z^2.
    for height in [1.0, 2.0] {
        let frame = run(5, height);
        let errors: Vec<f64> = frame.cloud.points().iter().map(|p| p.z - height).collect();
        let std = (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt();
        let expected = 1.5e-3 * height * height;
        assert!(
            (std / expected - 1.0).abs() < 0.02,
            "height {height}: {std} vs {expected}"
        );
    }
}

#[test]
fn bad_scenes_are_errors() {
    let pose = look_at(
        &Vector3::new(0.0, 0.0, 1.0),
        &Vector3::zeros(),
        &Vector3::y(),
    )
    .unwrap();
    let camera = SyntheticCamera::kinect(pose, 0);
    let flat = SyntheticScene {
        table: None,
        objects: vec![Solid::Cylinder {
            center: Vector3::zeros(),
            radius: 0.0,
            half_height: 0.1,
            rotation: Matrix3::identity(),
        }],
    };
    assert!(render(&flat, &camera).is_err());
    assert!(
        render(
            &SyntheticScene::default(),
            &SyntheticCamera {
                noise: -1.0,
                ..camera
            }
        )
        .is_err()
    );
    assert!(look_at(&Vector3::zeros(), &Vector3::zeros(), &Vector3::z()).is_err());
    assert!(
        look_at(
            &Vector3::new(0.0, 0.0, 1.0),
            &Vector3::zeros(),
            &Vector3::z()
        )
        .is_err()
    );
}
