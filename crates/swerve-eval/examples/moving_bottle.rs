//! Writes the example depth sequence `examples/moving_bottle/` (issue 14, "from a depth
//! stream"): [`swerve_eval::depth_sequence::moving_bottle`] rendered by the synthetic camera,
//! 20 frames of 640 x 480 16-bit depth PNGs, and `depth.json`, the `depth` key of a scene that
//! streams them (frames, rate, intrinsics, camera pose).
//!
//! `cargo run --release -p swerve-eval --example moving_bottle [-- OUT_DIR]` (default
//! `examples/moving_bottle`, relative to the working directory: run it from the checkout's
//! root).

use std::path::PathBuf;

use swerve_eval::depth_sequence::{camera_pose_json, moving_bottle, write_sequence};

/// Frames in the example.
const FRAMES: usize = 20;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args_os()
        .nth(1)
        .map_or_else(|| PathBuf::from("examples/moving_bottle"), PathBuf::from);
    let moving = moving_bottle()?;
    let paths = write_sequence(&moving, FRAMES, &dir, "frame_")?;
    let depth = serde_json::json!({
        "frames": "frame_*.png",
        "rate": moving.rate,
        "intrinsics": moving.camera.intrinsics,
        "camera_pose": camera_pose_json(&moving.camera),
    });
    let text = serde_json::to_string_pretty(&depth)? + "\n";
    swerve::io::write_atomically(dir.join("depth.json"), text.as_bytes())?;
    let bytes: u64 = paths
        .iter()
        .map(|p| std::fs::metadata(p).map(|m| m.len()))
        .sum::<Result<u64, _>>()?;
    println!(
        "{} frames, {:.2} MB, in {}",
        paths.len(),
        bytes as f64 / 1e6,
        dir.display()
    );
    Ok(())
}
