//! Invariants of the perception building blocks on random clouds: the voxel grid partitions
//! the points, Euclidean clusters are the connected components of the tolerance graph, and
//! the dilation stays within the Minkowski sum's bounds.

use nalgebra::Vector3;
use proptest::prelude::*;
use swerve::perception::cluster::{ClusterOptions, euclidean_clusters};
use swerve::perception::dilation::{EndEffectorBox, dilate};
use swerve::perception::voxel::{NO_VOXEL, VoxelGrid};

fn cloud(max: usize) -> impl Strategy<Value = Vec<Vector3<f64>>> {
    proptest::collection::vec(proptest::array::uniform3(-0.5f64..0.5), 1..max)
        .prop_map(|v| v.into_iter().map(Vector3::from).collect())
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 64,
        rng_seed: proptest::test_runner::RngSeed::Fixed(2019),
        ..ProptestConfig::default()
    })]

    #[test]
    fn voxels_partition_the_points(points in cloud(400), size in 0.01f64..0.3, nan_every in 2usize..9) {
        let mut points = points;
        for p in points.iter_mut().step_by(nan_every) {
            p.x = f64::NAN;
        }
        let grid = VoxelGrid::new(&points, size).unwrap();
        let finite = points.iter().filter(|p| p.x.is_finite()).count();
        prop_assert_eq!(grid.counts.iter().map(|&c| c as usize).sum::<usize>(), finite);
        let mut sums = vec![Vector3::zeros(); grid.len()];
        for (p, &v) in points.iter().zip(&grid.point_voxel) {
            if p.x.is_finite() {
                prop_assert!(v != NO_VOXEL);
                // Same cell as its voxel's first point: the centroid lies in that cell too.
                let cell = p.map(|c| (c / size).floor());
                let centroid_cell = grid.centroids[v as usize].map(|c| (c / size).floor());
                prop_assert!((cell - centroid_cell).abs().max() <= 1.0);
                sums[v as usize] += p;
            } else {
                prop_assert_eq!(v, NO_VOXEL);
            }
        }
        for (v, s) in sums.iter().enumerate() {
            let mean = s / grid.counts[v] as f64;
            prop_assert!((mean - grid.centroids[v]).norm() < 1e-9);
        }
    }

    #[test]
    fn clusters_are_connected_components(points in cloud(300), tolerance in 0.02f64..0.2) {
        let options = ClusterOptions::new(tolerance, 1, usize::MAX);
        let clusters = euclidean_clusters(&points, &options).unwrap();
        let mut of = vec![usize::MAX; points.len()];
        for (k, c) in clusters.iter().enumerate() {
            for &i in c {
                prop_assert_eq!(of[i as usize], usize::MAX, "point in two clusters");
                of[i as usize] = k;
            }
        }
        prop_assert!(of.iter().all(|&k| k != usize::MAX), "a point in no cluster");
        // Closer than the tolerance: same cluster. Sizes never increase along the list.
        for i in 0..points.len() {
            for j in i + 1..points.len() {
                if (points[i] - points[j]).norm() < tolerance * (1.0 - 1e-9) {
                    prop_assert_eq!(of[i], of[j]);
                }
            }
        }
        prop_assert!(clusters.windows(2).all(|w| w[0].len() >= w[1].len()));
        // Every member of a cluster of two or more has a neighbour within the tolerance in it.
        for c in clusters.iter().filter(|c| c.len() > 1) {
            for &i in c {
                let near = c.iter().any(|&j| j != i && (points[i as usize] - points[j as usize]).norm() <= tolerance * (1.0 + 1e-9));
                prop_assert!(near);
            }
        }
    }

    #[test]
    fn dilation_stays_in_the_minkowski_bounds(points in cloud(200), h in proptest::array::uniform3(0.0f64..0.1), voxel in 0.001f64..0.02) {
        let ee = EndEffectorBox::axis_aligned(Vector3::from(h));
        let dilated = dilate(&points, &ee, voxel).unwrap();
        let (lo, hi) = points.iter().fold(
            (Vector3::repeat(f64::INFINITY), Vector3::repeat(f64::NEG_INFINITY)),
            |(lo, hi), p| (lo.inf(p), hi.sup(p)),
        );
        prop_assert!(!dilated.is_empty());
        for d in &dilated {
            // Inside the sum's bounding box (voxel centroids of copies stay within it).
            prop_assert!((d - (hi + ee.half_extents)).max() <= 1e-9);
            prop_assert!(((lo - ee.half_extents) - d).max() <= 1e-9);
        }
        // The sum's extreme points along each axis are reached.
        for k in 0..3 {
            let top = dilated.iter().map(|d| d[k]).fold(f64::NEG_INFINITY, f64::max);
            prop_assert!(top >= hi[k] + h[k] - voxel * 1.75, "axis {}: {} < {}", k, top, hi[k] + h[k]);
        }
    }
}
