//! Hostile inputs at the command line: devices, files over their limit (and the flag that
//! raises it), arguments that look like flags, and errors that name the file they come from.

mod common;

use std::path::PathBuf;

use common::swerve;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("swerve-inputs-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs swerve, expects status 1, returns standard error.
fn fails(args: &[&str]) -> String {
    let o = swerve(args);
    let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(1), "{args:?}: {stderr}");
    stderr
}

#[cfg(unix)]
#[test]
fn dev_zero_as_scene_cloud_or_model_is_a_clear_error() {
    let dir = scratch("zero");
    let scene = dir.join("s.json");
    std::fs::write(&scene, r#"{"start": [0,0,0], "goal": [1,0,0]}"#).unwrap();
    let scene = scene.display().to_string();
    for args in [
        vec!["plan", "/dev/zero"],
        vec!["perceive", "/dev/zero"],
        vec!["plan", scene.as_str(), "--model", "/dev/zero"],
        vec!["plan", "--batch", "/dev/zero"],
    ] {
        let e = fails(&args);
        assert!(e.contains("/dev/zero"), "{args:?}: {e}");
    }
    let e = fails(&["plan", "/dev/zero"]);
    assert!(e.contains("character device, not a regular file"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_scene_over_its_limit_names_the_flag_that_raises_it() {
    let dir = scratch("limit");
    let scene = dir.join("s.json");
    std::fs::write(&scene, r#"{"start": [0,0,0], "goal": [1,0,0]}"#).unwrap();
    let scene = scene.display().to_string();
    let out = dir.join("s.csv").display().to_string();
    let e = fails(&["plan", &scene, "--input-limit", "scene=16"]);
    assert!(
        e.contains("16 bytes") && e.contains("--input-limit scene=SIZE"),
        "{e}"
    );
    let o = swerve(["plan", &scene, "--out", &out, "--input-limit", "scene=1K"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let e = fails(&["plan", &scene, "--input-limit", "scenes=1K"]);
    assert!(e.contains("--input-limit") && e.contains("scenes"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `--shard -1/2` reaches the shard's parser, whose error says what a shard is.
#[test]
fn a_negative_shard_is_a_shard_error_not_an_unknown_flag() {
    let dir = scratch("shard");
    let out = dir.join("sweep").display().to_string();
    let e = fails(&["sweep", "--shard", "-1/2", "--out", &out]);
    assert!(
        e.contains("invalid shard") && e.contains("0 <= i < n"),
        "{e}"
    );
    assert!(!e.contains("unexpected argument"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A cloud with a point 100 km away: the voxel grid's error names the file.
#[test]
fn a_perception_error_names_the_cloud_file() {
    let dir = scratch("voxel");
    let cloud = dir.join("far.xyz");
    std::fs::write(
        &cloud,
        "0 0 0\n0.01 0 0\n0 0.01 0\n0.01 0.01 0.01\n100000 0 0\n",
    )
    .unwrap();
    let e = fails(&["perceive", &cloud.display().to_string(), "--no-table"]);
    assert!(e.contains("far.xyz") && e.contains("voxel grid"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A scene's depth file whose size is not its intrinsics': the error names the key and the
/// file.
#[test]
fn a_depth_file_in_a_scene_is_named_in_its_error() {
    let dir = scratch("depth");
    let png = dir.join("frame.png");
    let file = std::fs::File::create(&png).unwrap();
    let mut encoder = png::Encoder::new(file, 4, 3);
    encoder.set_color(png::ColorType::Grayscale);
    encoder.set_depth(png::BitDepth::Sixteen);
    encoder
        .write_header()
        .unwrap()
        .write_image_data(&[0u8; 24])
        .unwrap();
    let scene = dir.join("s.json");
    std::fs::write(
        &scene,
        r#"{"start": [0,0,0.5], "goal": [1,0,0.5], "depth": {"path": "frame.png",
            "intrinsics": {"width": 640, "height": 480, "fx": 525, "fy": 525, "cx": 319.5, "cy": 239.5},
            "camera_pose": {"position": [0, 0, 1]}}}"#,
    )
    .unwrap();
    let e = fails(&["plan", &scene.display().to_string()]);
    assert!(e.contains("depth.path") && e.contains("frame.png"), "{e}");
    assert!(e.contains("4 x 3 pixels") && e.contains("640 x 480"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}
