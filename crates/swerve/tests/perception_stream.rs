//! Obstacles from a depth stream (issue 14, "from a depth stream"): the example sequence
//! `examples/moving_bottle/` (a bottle crossing the table at 0.2 m/s, 2 cm a frame, and a
//! ball standing still) read, perceived and tracked frame by frame; the tracker on exact
//! trajectories with seeded noise (crossing objects, a vanished object, the velocity of a
//! constant-velocity object); bad frames.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve::io::limits::ReadLimits;
use swerve::perception::rng::SplitMix64;
use swerve::perception::stream::frame_paths;
use swerve::perception::{
    DepthStream, PerceptionOptions, PinholeIntrinsics, StreamFrame, Tracker, TrackerOptions,
};
use swerve::scene::Pose;

const EXAMPLE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/moving_bottle");

/// The example's true motion (see its README): the bottle's centre at frame `i`, the ball's.
fn bottle_at(i: usize) -> Vector3<f64> {
    Vector3::new(-0.25 + 0.02 * i as f64, -0.05, 0.1)
}
const BALL: [f64; 3] = [0.3, 0.12, 0.05];
const BOTTLE_VELOCITY: [f64; 3] = [0.2, 0.0, 0.0];

/// The example's `depth.json`: intrinsics, the camera pose, the rate.
fn example_camera() -> (PinholeIntrinsics, Isometry3<f64>, f64) {
    let text = std::fs::read_to_string(Path::new(EXAMPLE).join("depth.json")).unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    let intrinsics: PinholeIntrinsics = serde_json::from_value(json["intrinsics"].clone()).unwrap();
    let pose: Pose = serde_json::from_value(json["camera_pose"].clone()).unwrap();
    let rotation = pose.rotation.unwrap().matrix("camera_pose").unwrap();
    let pose = Isometry3::from_parts(
        Translation3::from(Vector3::from(pose.position)),
        UnitQuaternion::from_matrix(&rotation),
    );
    (intrinsics, pose, json["rate"].as_f64().unwrap())
}

fn open(pattern: impl AsRef<Path>) -> DepthStream {
    let (intrinsics, pose, rate) = example_camera();
    let mut options = PerceptionOptions::default();
    options.camera_pose = Some(pose);
    DepthStream::open(pattern, rate, intrinsics, options, ReadLimits::default()).unwrap()
}

/// The id of the detected obstacle nearest `p` in the horizontal plane, and that distance.
fn nearest(frame: &StreamFrame, p: &Vector3<f64>) -> (u64, f64) {
    frame
        .obstacles
        .iter()
        .filter(|o| o.missed == 0)
        .map(|o| (o.id, (o.ellipsoid.center - p).xy().norm()))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap()
}

#[test]
fn the_moving_bottle_keeps_its_id_and_gets_its_velocity() {
    let frames: Vec<StreamFrame> = open(Path::new(EXAMPLE).join("frame_*.png"))
        .collect::<swerve::Result<_>>()
        .unwrap();
    assert_eq!(frames.len(), 20);
    let ball = Vector3::from(BALL);
    let (bottle_id, _) = nearest(&frames[0], &bottle_at(0));
    let (ball_id, _) = nearest(&frames[0], &ball);
    assert_ne!(bottle_id, ball_id);
    for (i, frame) in frames.iter().enumerate() {
        assert!((frame.time - i as f64 / 10.0).abs() < 1e-12);
        assert_eq!(frame.obstacles.len(), 2, "frame {i}: {:?}", frame.obstacles);
        assert!(frame.ended.is_empty(), "frame {i}");
        assert_eq!(frame.started.len(), if i == 0 { 2 } else { 0 }, "frame {i}");
        let (id, off) = nearest(frame, &bottle_at(i));
        assert_eq!(id, bottle_id, "frame {i}");
        assert!(off < 0.02, "frame {i}: bottle seen {off} m off");
        let (id, off) = nearest(frame, &ball);
        assert_eq!(id, ball_id, "frame {i}");
        assert!(off < 0.02, "frame {i}: ball seen {off} m off");
    }
    // The velocity: within 4 % of the bottle's speed from the sixth frame on (2.6 % at worst
    // when written), the ball's within 1 cm/s of rest.
    let truth = Vector3::from(BOTTLE_VELOCITY);
    for (i, frame) in frames.iter().enumerate().skip(5) {
        let o = |id| frame.obstacles.iter().find(|o| o.id == id).unwrap();
        let bottle = o(bottle_id);
        let error = (bottle.velocity - truth).norm() / truth.norm();
        assert!(bottle.velocity_known);
        assert!(error < 0.04, "frame {i}: {:?}, {error}", bottle.velocity);
        assert!(o(ball_id).velocity.norm() < 0.01, "frame {i}");
    }
}

/// A ball of radius `r` at `c` seen with a centre noise of `sigma` (m) per axis.
fn seen(c: Vector3<f64>, r: f64, sigma: f64, rng: &mut SplitMix64) -> Ellipsoid {
    let noise = Vector3::new(rng.gaussian(), rng.gaussian(), rng.gaussian()) * sigma;
    Ellipsoid::sphere(c + noise, r).unwrap()
}

#[test]
fn the_velocity_of_a_constant_velocity_object_is_estimated_within_a_few_percent() {
    // 0.3 m/s at 30 Hz (1 cm a frame), centres seen with 2 mm of noise: a finite difference
    // would be off by 0.085 m/s per axis (28 %) at one sigma; the filter stays within 4.7 %
    // over the last two seconds (when written).
    let v = Vector3::new(0.24, -0.18, 0.0);
    let mut rng = SplitMix64::new(3);
    let mut t = Tracker::new(TrackerOptions::default()).unwrap();
    let mut worst: f64 = 0.0;
    for i in 0..90 {
        let time = i as f64 / 30.0;
        let c = Vector3::new(-0.3, 0.2, 0.1) + v * time;
        t.update(time, &[seen(c, 0.05, 0.002, &mut rng)]).unwrap();
        if i >= 30 {
            worst = worst.max((t.tracks()[0].velocity - v).norm() / v.norm());
        }
    }
    assert_eq!(t.tracks().len(), 1);
    assert!(worst < 0.06, "worst relative velocity error {worst}");
    // Exact centres: the filter has no steady-state error.
    let mut t = Tracker::new(TrackerOptions::default()).unwrap();
    for i in 0..30 {
        let time = i as f64 / 30.0;
        let c = Vector3::new(-0.3, 0.2, 0.1) + v * time;
        t.update(time, &[Ellipsoid::sphere(c, 0.05).unwrap()])
            .unwrap();
    }
    assert!((t.tracks()[0].velocity - v).norm() < 1e-9);
}

#[test]
fn crossing_objects_keep_their_ids_when_the_gate_allows() {
    // Two balls crossing 6 cm apart at 0.6 m/s each (2 cm a frame at 30 Hz), so at the
    // crossing each is nearer the other's last position than its own predicted one is far
    // from the truth: the velocity keeps them apart. The detections come in either order.
    let mut rng = SplitMix64::new(11);
    let mut t = Tracker::new(TrackerOptions::default()).unwrap();
    let a = |time: f64| Vector3::new(-0.3 + 0.6 * time, 0.0, 0.1);
    let b = |time: f64| Vector3::new(0.3 - 0.6 * time, 0.06, 0.1);
    for i in 0..31 {
        let time = i as f64 / 30.0;
        let (da, db) = (
            seen(a(time), 0.05, 0.002, &mut rng),
            seen(b(time), 0.05, 0.002, &mut rng),
        );
        let u = if i % 2 == 0 {
            t.update(time, &[da, db]).unwrap().assigned
        } else {
            let mut u = t.update(time, &[db, da]).unwrap().assigned;
            u.swap(0, 1);
            u
        };
        assert_eq!(u, vec![Some(0), Some(1)], "frame {i}");
    }
    assert_eq!(t.tracks().len(), 2);
    assert!(t.tracks().iter().all(|tr| tr.missed == 0 && tr.seen == 31));
}

#[test]
fn a_vanished_object_coasts_then_its_track_ends() {
    let mut options = TrackerOptions::default();
    options.max_missed = 3;
    let mut t = Tracker::new(options).unwrap();
    let v = Vector3::new(0.3, 0.0, 0.0);
    let moving = |time: f64| Ellipsoid::sphere(Vector3::new(0.0, 0.0, 0.1) + v * time, 0.04);
    let still = Ellipsoid::sphere(Vector3::new(0.0, 0.3, 0.1), 0.05).unwrap();
    for i in 0..10 {
        let time = i as f64 / 30.0;
        t.update(time, &[moving(time).unwrap(), still]).unwrap();
    }
    // The moving one vanishes: three frames it is predicted on its velocity, then it ends.
    for i in 10..13 {
        let time = i as f64 / 30.0;
        let u = t.update(time, &[still]).unwrap();
        assert!(u.ended.is_empty(), "frame {i}");
        let gone = t.track(0).unwrap();
        assert_eq!(gone.missed, i - 9);
        let predicted = gone.center_at(time);
        let truth = moving(time).unwrap().center;
        assert!((predicted - truth).norm() < 1e-6, "frame {i}");
    }
    let u = t.update(13.0 / 30.0, &[still]).unwrap();
    assert_eq!(u.ended, vec![0]);
    assert!(t.track(0).is_none());
    assert_eq!(t.tracks().len(), 1);
    // It comes back: a new id, never a reused one.
    let u = t
        .update(14.0 / 30.0, &[still, moving(0.0).unwrap()])
        .unwrap();
    assert_eq!(u.assigned, vec![Some(1), Some(2)]);
    assert_eq!(u.started, vec![2]);
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("swerve-stream-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn bad_frames_are_errors_naming_the_file() {
    let dir = temp_dir("bad");
    let example = |i: usize| Path::new(EXAMPLE).join(format!("frame_{i:03}.png"));
    std::fs::copy(example(0), dir.join("f_000.png")).unwrap();
    std::fs::copy(example(1), dir.join("f_001.png")).unwrap();
    // Corrupt: the PNG signature, then garbage.
    let mut corrupt = b"\x89PNG\r\n\x1a\n".to_vec();
    corrupt.extend((0..200u8).map(|b| b.wrapping_mul(37)));
    std::fs::write(dir.join("f_002.png"), corrupt).unwrap();
    // Wrong size: a valid 4 x 3 depth image.
    let small = swerve::perception::io::depth::write_png(&[700; 12], 4, 3).unwrap();
    std::fs::write(dir.join("f_003.png"), small).unwrap();
    std::fs::copy(example(2), dir.join("f_004.png")).unwrap();
    std::fs::copy(example(3), dir.join("f_005.png")).unwrap();
    // Not a frame: neither the other extension nor a hidden temporary matches.
    std::fs::write(dir.join("f_notes.txt"), "x").unwrap();
    std::fs::write(dir.join(".f_009.png"), "x").unwrap();

    let stream = open(dir.join("f_*.png"));
    let names: Vec<_> = stream
        .frames()
        .iter()
        .map(|p| p.file_name().unwrap().to_str().unwrap().to_string())
        .collect();
    assert_eq!(
        names,
        [
            "f_000.png",
            "f_001.png",
            "f_002.png",
            "f_003.png",
            "f_004.png",
            "f_005.png"
        ]
    );
    // A frame that disappears between the listing and its reading.
    std::fs::remove_file(dir.join("f_005.png")).unwrap();
    let results: Vec<_> = stream.collect();
    assert_eq!(results.len(), 6);
    let ids = |r: &swerve::Result<StreamFrame>| {
        let mut ids: Vec<u64> = r.as_ref().unwrap().obstacles.iter().map(|o| o.id).collect();
        ids.sort();
        ids
    };
    assert_eq!(ids(&results[0]), vec![0, 1]);
    assert_eq!(ids(&results[1]), vec![0, 1]);
    for (k, name, what) in [
        (2, "f_002.png", "depth PNG"),
        (3, "f_003.png", "4 x 3"),
        (5, "f_005.png", "f_005.png"),
    ] {
        let e = results[k].as_ref().unwrap_err().to_string();
        assert!(e.contains(name) && e.contains(what), "frame {k}: {e}");
    }
    // The frames after the bad ones are tracked on: the same two ids.
    assert_eq!(ids(&results[4]), vec![0, 1]);
    assert!((results[4].as_ref().unwrap().time - 0.4).abs() < 1e-12);

    // Patterns: no match, a wildcard in the folder, a bad rate.
    let limits = ReadLimits::default();
    let e = frame_paths(&dir.join("g_*.png"), &limits).unwrap_err();
    assert!(
        e.to_string().contains("g_*.png") && e.to_string().contains("no file"),
        "{e}"
    );
    let e = frame_paths(&dir.join("*").join("f_000.png"), &limits).unwrap_err();
    assert!(e.to_string().contains("folder"), "{e}");
    let (intrinsics, _, _) = example_camera();
    let e = DepthStream::open(
        dir.join("f_*.png"),
        0.0,
        intrinsics,
        PerceptionOptions::default(),
        limits,
    )
    .unwrap_err();
    assert!(e.to_string().contains("rate"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}
