//! Speed figures of the perception code: the whole perception of one organised 640 x 480
//! frame (voxel grid, table plane, clusters, dilation, ellipsoid fits), on a real mOSD Kinect
//! frame and on a synthetic frame, and the segmentation alone.

use nalgebra::Vector3;
use swerve::perception::segmentation::segment;
use swerve::perception::synthetic::{SyntheticCamera, SyntheticScene, render, tabletop_view};
use swerve::perception::{PerceptionOptions, PinholeIntrinsics, io, perceive};

use super::Report;

/// The real frame, from the repository's `data/` (see `data/README.md`).
const MOSD_FRAME: &str = "data/mosd/learn33.pcd";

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
    Ok(())
}
