//! Table plane and object clusters on real depth-camera scans (PCL's test data and the mOSD
//! table-top scenes with per-point ground truth).

use std::collections::BTreeMap;

use nalgebra::Vector3;
use swerve::perception::io;
use swerve::perception::plane::{RansacOptions, TablePlane, ransac};
use swerve::perception::segmentation::{FIRST_OBJECT, SegmentationOptions, segment};
use swerve::perception::{PinholeIntrinsics, PointCloud};

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/");

fn load(name: &str) -> PointCloud {
    io::read_path(format!("{DATA}{name}"), &PinholeIntrinsics::default())
        .unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// PCL's own RANSAC test (test_sample_consensus.cpp) on this file: threshold 0.03, more than
/// 2,000 inliers, coefficients divided by d about (-0.8964, -0.5868, -1.208).
#[test]
fn sac_plane_test_matches_pcl() {
    let cloud = load("pcl/sac_plane_test.pcd");
    assert_eq!(cloud.len(), 3283);
    for seed in 0..5 {
        let mut options = RansacOptions::default();
        options.threshold = 0.03;
        options.seed = seed;
        let plane = ransac(cloud.points(), &options).unwrap();
        assert!(
            plane.inliers > 2000,
            "seed {seed}: {} inliers",
            plane.inliers
        );
        let scaled = plane.normal / plane.offset;
        let expected = Vector3::new(-0.8964, -0.5868, -1.208);
        for k in 0..3 {
            assert!(
                (scaled[k] - expected[k]).abs() < 0.1,
                "seed {seed}: {scaled:?}"
            );
        }
    }
}

/// On each mOSD scene: the table plane within 1 degree and 5 mm of the least-squares plane of
/// the labelled table points (5 mm measured at their centroid), and every labelled object
/// (labels of one decade) of at least 500 points is one cluster holding >= 95 % of its points
/// with >= 95 % of the cluster's points its own.
#[test]
fn mosd_table_and_objects() {
    for scene in ["learn0", "learn13", "learn33", "learn38"] {
        let cloud = load(&format!("mosd/{scene}.pcd"));
        let truth = cloud.labels().unwrap();
        let seg = segment(
            cloud.points(),
            &Vector3::zeros(),
            &SegmentationOptions::default(),
        )
        .unwrap();

        let table: Vec<Vector3<f64>> = (0..cloud.len())
            .filter(|&i| cloud.is_valid(i) && (1..10).contains(&truth[i]))
            .map(|i| cloud.points()[i])
            .collect();
        let reference = TablePlane::least_squares(&table)
            .unwrap()
            .facing(&Vector3::zeros());
        let found = seg.table.unwrap();
        let angle = reference
            .normal
            .dot(&found.normal)
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees();
        let centroid = table.iter().sum::<Vector3<f64>>() / table.len() as f64;
        let offset = found.signed_distance(&centroid);
        assert!(angle < 1.0, "{scene}: table normal off by {angle} degrees");
        assert!(offset.abs() < 0.005, "{scene}: table off by {offset} m");
        assert!(
            found.inliers > table.len() * 9 / 10,
            "{scene}: {} table points",
            found.inliers
        );

        let mut objects: BTreeMap<u32, Vec<usize>> = BTreeMap::new();
        for (i, &l) in truth.iter().enumerate() {
            if l >= 20 && cloud.is_valid(i) {
                objects.entry(l / 10).or_default().push(i);
            }
        }
        let mut used = Vec::new();
        for (object, points) in objects.iter().filter(|(_, p)| p.len() >= 500) {
            let mut votes: BTreeMap<u32, usize> = BTreeMap::new();
            for &i in points {
                *votes.entry(seg.labels[i]).or_default() += 1;
            }
            let (&label, &shared) = votes
                .iter()
                .filter(|(l, _)| **l >= FIRST_OBJECT)
                .max_by_key(|(_, n)| **n)
                .unwrap_or_else(|| panic!("{scene}: object {object} is in no cluster"));
            let cluster = &seg.clusters[(label - FIRST_OBJECT) as usize];
            let recall = shared as f64 / points.len() as f64;
            let precision = shared as f64 / cluster.len() as f64;
            assert!(recall >= 0.95, "{scene}: object {object} recall {recall}");
            assert!(
                precision >= 0.95,
                "{scene}: object {object} precision {precision}"
            );
            assert!(
                !used.contains(&label),
                "{scene}: two objects in cluster {label}"
            );
            used.push(label);
        }
    }
}

/// Seeded: the same options give the same segmentation; a cloud without a plane is an error,
/// not a panic.
#[test]
fn segmentation_is_deterministic_and_rejects_degenerate_clouds() {
    let cloud = load("mosd/learn0.pcd");
    let options = SegmentationOptions::default();
    let a = segment(cloud.points(), &Vector3::zeros(), &options).unwrap();
    let b = segment(cloud.points(), &Vector3::zeros(), &options).unwrap();
    assert_eq!(a, b);
    let line: Vec<Vector3<f64>> = (0..100)
        .map(|i| Vector3::new(i as f64 * 0.01, 0.0, 1.0))
        .collect();
    assert!(segment(&line, &Vector3::zeros(), &options).is_err());
    assert!(segment(&[], &Vector3::zeros(), &options).is_err());
}
