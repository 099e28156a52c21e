//! Speed figures of the perception code: the whole perception of one organised 640 x 480
//! frame (voxel grid, table plane, clusters, dilation, ellipsoid fits), on a real mOSD Kinect
//! frame and on a synthetic frame, and the segmentation alone; one frame of a depth stream
//! (PNG decoding, perception and matching to the previous frame's obstacles, issue 14's
//! <= 20 ms so that 30 Hz keeps up) on the example `examples/moving_bottle/`, with its ratio to
//! the real frame's perception (`perceive_frame_640x480`) measured in the same run.

use nalgebra::Vector3;
use swerve::perception::segmentation::segment;
use swerve::perception::stream::track_perception;
use swerve::perception::synthetic::{SyntheticCamera, SyntheticScene, render, tabletop_view};
use swerve::perception::{
    PerceptionOptions, PinholeIntrinsics, Tracker, TrackerOptions, io, perceive,
};

use super::{Report, median_ns_per_call};

/// The real frame, from the repository's `data/` (see `data/README.md`).
const MOSD_FRAME: &str = "data/mosd/learn33.pcd";

/// The example depth stream (see its README).
const STREAM_DIR: &str = "examples/moving_bottle";

/// Measures and prints this area's figures.
pub fn run(report: &mut Report) -> crate::CliResult {
    let options = PerceptionOptions::default();
    let real = io::read_path(MOSD_FRAME, &PinholeIntrinsics::default())
        .map_err(|e| format!("{e} (run `swerve bench` from the checkout's root)"))?;
    let camera = SyntheticCamera::kinect(tabletop_view()?, 1);
    let synthetic = render(&SyntheticScene::tabletop(), &camera)?.cloud;
    report.time("perceive_frame_640x480", "ms", 1, 21, || {
        perceive(&real, &options)
    });
    report.time("perceive_frame_640x480_synthetic", "ms", 1, 21, || {
        perceive(&synthetic, &options)
    });
    report.time("segment_frame_640x480", "ms", 1, 21, || {
        segment(real.points(), &Vector3::zeros(), &options.segmentation)
    });
    stream_frame(report, &real, &options)
}

/// `stream_frame_640x480`: the median time of one frame of the example stream, decoded from
/// its PNG bytes, perceived and matched; and `stream_frame_ratio_to_perceive_frame`, that time
/// over the real frame's perception measured just before it (a load on the machine slows
/// both alike).
fn stream_frame(
    report: &mut Report,
    real: &swerve::perception::PointCloud,
    options: &PerceptionOptions,
) -> crate::CliResult {
    let name = "stream_frame_640x480";
    if !report.wants(name) {
        return Ok(());
    }
    let frames: Vec<Vec<u8>> = (0..20)
        .map(|i| std::fs::read(format!("{STREAM_DIR}/frame_{i:03}.png")))
        .collect::<Result<_, _>>()
        .map_err(|e| format!("{STREAM_DIR}: {e} (run `swerve bench` from the checkout's root)"))?;
    let intrinsics = PinholeIntrinsics::default();
    let mut posed = options.clone();
    posed.camera_pose = Some(tabletop_view()?);
    let mut tracker = Tracker::new(TrackerOptions::default())?;
    let mut k = 0usize;
    let mut step = || -> swerve::Result<usize> {
        let cloud = io::depth::read_png(&frames[k % frames.len()], &intrinsics)?;
        let seen = perceive(&cloud, &posed)?;
        let (obstacles, _) = track_perception(&mut tracker, k as f64 / 30.0, &seen)?;
        k += 1;
        Ok(obstacles.len())
    };
    step()?;
    let base = median_ns_per_call(1, 21, &mut || perceive(real, options));
    let ns = median_ns_per_call(1, 21, &mut step);
    report.figure(name, ns / 1e6, "ms");
    report.figure("stream_frame_ratio_to_perceive_frame", ns / base, "x");
    Ok(())
}
