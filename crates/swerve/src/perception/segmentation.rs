//! Table-top segmentation (Sec. V-D): the table plane and the object clusters above it, for
//! every input point.
//!
//! 1. Voxel-grid down-sampling ([`VoxelGrid`]); everything below runs on the voxel centroids.
//! 2. RANSAC plane with least-squares refinement ([`ransac`]), its normal turned towards the
//!    viewpoint (the camera).
//! 3. Voxels higher than `table_margin` above the plane are object candidates, clustered by
//!    Euclidean distance ([`euclidean_clusters`]).
//! 4. Footprint closing: a voxel near the plane whose projection on it falls inside the convex
//!    hull of a cluster's projection joins that cluster. A depth camera cannot see the table
//!    under an object, so such voxels are the object's lowest band or the inside of an open
//!    container (a bowl's bottom lies within millimetres of the table).
//!
//! Every input point then takes the label of its voxel.

use nalgebra::{Vector2, Vector3};

use crate::error::{Error, Result};
use crate::perception::cluster::{ClusterOptions, euclidean_clusters};
use crate::perception::plane::{RansacOptions, TablePlane, ransac};
use crate::perception::voxel::{NO_VOXEL, VoxelGrid};

/// Label of a point in no cluster and not on the table (invalid, below the table, or in a
/// dropped cluster).
pub const UNLABELLED: u32 = 0;
/// Label of a table point.
pub const TABLE: u32 = 1;
/// Label of the points of cluster `k` (largest first): `FIRST_OBJECT + k`.
pub const FIRST_OBJECT: u32 = 2;

/// Options of [`segment`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentationOptions {
    /// Side of the down-sampling voxels (m).
    pub voxel_size: f64,
    /// RANSAC options of the table plane (threshold in m).
    pub plane: RansacOptions,
    /// Voxels at most this high above the plane are the table's (m).
    pub table_margin: f64,
    /// Euclidean clustering of the voxels above the table.
    pub clusters: ClusterOptions,
}

/// The table and the object clusters of a cloud.
#[derive(Debug, Clone, PartialEq)]
pub struct Segmentation {
    /// The table plane, its normal towards the viewpoint, `inliers` counted in input points.
    pub table: TablePlane,
    /// The input points of each cluster, largest cluster first.
    pub clusters: Vec<Vec<u32>>,
    /// One label per input point: [`UNLABELLED`], [`TABLE`], or `FIRST_OBJECT + k`.
    pub labels: Vec<u32>,
}

/// Segments `points` (NaN allowed, e.g. an organised cloud) seen from `viewpoint`.
pub fn segment(
    points: &[Vector3<f64>],
    viewpoint: &Vector3<f64>,
    options: &SegmentationOptions,
) -> Result<Segmentation> {
    if !(options.table_margin >= 0.0 && options.table_margin.is_finite()) {
        return Err(Error::invalid(
            "table margin",
            format!("must be finite and >= 0, got {}", options.table_margin),
        ));
    }
    let grid = VoxelGrid::new(points, options.voxel_size)?;
    if grid.len() < 3 {
        return Err(Error::degenerate(
            "point cloud",
            format!("{} occupied voxels, a table needs at least 3", grid.len()),
        ));
    }
    let table = ransac(&grid.centroids, &options.plane)?.facing(viewpoint);
    let heights: Vec<f64> = grid
        .centroids
        .iter()
        .map(|c| table.signed_distance(c))
        .collect();
    let above: Vec<u32> = (0..grid.len() as u32)
        .filter(|&v| heights[v as usize] > options.table_margin)
        .collect();
    let above_points: Vec<Vector3<f64>> =
        above.iter().map(|&v| grid.centroids[v as usize]).collect();
    let voxel_clusters = euclidean_clusters(&above_points, &options.clusters)?;

    let mut voxel_label = vec![UNLABELLED; grid.len()];
    for (v, h) in heights.iter().enumerate() {
        if h.abs() <= options.table_margin {
            voxel_label[v] = TABLE;
        }
    }
    let frame = PlaneFrame::new(&table);
    for (k, members) in voxel_clusters.iter().enumerate() {
        let label = FIRST_OBJECT + k as u32;
        let footprint: Vec<Vector2<f64>> = members
            .iter()
            .map(|&m| frame.project(&above_points[m as usize]))
            .collect();
        for &m in members {
            voxel_label[above[m as usize] as usize] = label;
        }
        let hull = convex_hull(footprint);
        if hull.len() < 3 {
            continue;
        }
        let (lo, hi) = hull.iter().fold(
            (
                Vector2::repeat(f64::INFINITY),
                Vector2::repeat(f64::NEG_INFINITY),
            ),
            |(lo, hi), p| (lo.inf(p), hi.sup(p)),
        );
        for (v, c) in grid.centroids.iter().enumerate() {
            if voxel_label[v] == TABLE {
                let q = frame.project(c);
                if q.x >= lo.x
                    && q.y >= lo.y
                    && q.x <= hi.x
                    && q.y <= hi.y
                    && inside_convex(&hull, &q)
                {
                    voxel_label[v] = label;
                }
            }
        }
    }

    let labels: Vec<u32> = grid
        .point_voxel
        .iter()
        .map(|&v| {
            if v == NO_VOXEL {
                UNLABELLED
            } else {
                voxel_label[v as usize]
            }
        })
        .collect();
    let mut clusters = vec![Vec::new(); voxel_clusters.len()];
    let mut inliers = 0;
    for (i, &l) in labels.iter().enumerate() {
        if l == TABLE {
            inliers += 1;
        } else if l >= FIRST_OBJECT {
            clusters[(l - FIRST_OBJECT) as usize].push(i as u32);
        }
    }
    Ok(Segmentation {
        table: TablePlane { inliers, ..table },
        clusters,
        labels,
    })
}

/// Orthonormal in-plane axes, to project points onto the plane.
struct PlaneFrame {
    u: Vector3<f64>,
    v: Vector3<f64>,
}

impl PlaneFrame {
    fn new(plane: &TablePlane) -> Self {
        let n = plane.normal;
        let helper = if n.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        let u = n.cross(&helper).normalize();
        Self { u, v: n.cross(&u) }
    }

    fn project(&self, p: &Vector3<f64>) -> Vector2<f64> {
        Vector2::new(self.u.dot(p), self.v.dot(p))
    }
}

/// The convex hull (Andrew's monotone chain), counter-clockwise, without collinear points.
fn convex_hull(mut pts: Vec<Vector2<f64>>) -> Vec<Vector2<f64>> {
    pts.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let cross = |o: &Vector2<f64>, a: &Vector2<f64>, b: &Vector2<f64>| {
        (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x)
    };
    let mut hull: Vec<Vector2<f64>> = Vec::with_capacity(pts.len() + 1);
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &Vector2<f64>>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for p in iter {
            while hull.len() >= start + 2
                && cross(&hull[hull.len() - 2], &hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(*p);
        }
        hull.pop();
    }
    hull
}

/// Whether `q` is inside (or on) the counter-clockwise convex polygon `hull`.
fn inside_convex(hull: &[Vector2<f64>], q: &Vector2<f64>) -> bool {
    (0..hull.len()).all(|i| {
        let a = hull[i];
        let b = hull[(i + 1) % hull.len()];
        (b.x - a.x) * (q.y - a.y) - (b.y - a.y) * (q.x - a.x) >= 0.0
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hull_of_a_square_with_inner_points() {
        let mut pts = vec![
            Vector2::new(0.0, 0.0),
            Vector2::new(1.0, 0.0),
            Vector2::new(1.0, 1.0),
            Vector2::new(0.0, 1.0),
            Vector2::new(0.5, 0.5),
            Vector2::new(0.5, 0.0),
        ];
        pts.push(pts[0]);
        let hull = convex_hull(pts);
        assert_eq!(hull.len(), 4);
        assert!(inside_convex(&hull, &Vector2::new(0.3, 0.9)));
        assert!(inside_convex(&hull, &Vector2::new(1.0, 0.5)));
        assert!(!inside_convex(&hull, &Vector2::new(1.01, 0.5)));
        assert!(!inside_convex(&hull, &Vector2::new(-0.2, -0.2)));
    }
}
