//! Criterion benchmarks of the perception code: the whole perception of one organised
//! 640 x 480 frame (voxel grid, table plane, clusters, dilation, ellipsoid fits) on a real
//! mOSD Kinect frame and on a synthetic frame, and its stages on the real frame.

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector3;
use std::hint::black_box;
use swerve::perception::plane::ransac;
use swerve::perception::segmentation::segment;
use swerve::perception::synthetic::{SyntheticCamera, SyntheticScene, render, tabletop_view};
use swerve::perception::voxel::VoxelGrid;
use swerve::perception::{PerceptionOptions, PinholeIntrinsics, io, perceive};

const MOSD_FRAME: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/mosd/learn33.pcd");

fn frames(c: &mut Criterion) {
    let options = PerceptionOptions::default();
    let real = io::read_path(MOSD_FRAME, &PinholeIntrinsics::default()).expect("the mOSD frame");
    let camera = SyntheticCamera::kinect(tabletop_view().expect("a valid view"), 1);
    let synthetic = render(&SyntheticScene::tabletop(), &camera)
        .expect("a rendered frame")
        .cloud;
    c.bench_function("perceive_frame_640x480 (mOSD learn33)", |b| {
        b.iter(|| perceive(black_box(&real), &options).expect("perception"))
    });
    c.bench_function("perceive_frame_640x480 (synthetic)", |b| {
        b.iter(|| perceive(black_box(&synthetic), &options).expect("perception"))
    });
    let seg = &options.segmentation;
    c.bench_function("segment (mOSD learn33)", |b| {
        b.iter(|| segment(black_box(real.points()), &Vector3::zeros(), seg).expect("segmentation"))
    });
    c.bench_function("voxel grid, default size (mOSD learn33)", |b| {
        b.iter(|| VoxelGrid::new(black_box(real.points()), seg.voxel_size).expect("voxels"))
    });
    let grid = VoxelGrid::new(real.points(), seg.voxel_size).expect("voxels");
    c.bench_function("ransac plane (mOSD learn33 voxels)", |b| {
        b.iter(|| ransac(black_box(&grid.centroids), &seg.plane).expect("plane"))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = frames
}
criterion_main!(benches);
