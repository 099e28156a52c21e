//! Table-top segmentation (Sec. V-D): the table plane and the object clusters above it, for
//! every input point.
//!
//! 1. Voxel-grid down-sampling ([`VoxelGrid`]); everything below runs on the voxel centroids.
//! 2. RANSAC plane on input points drawn uniformly ([`ransac`]), refined by least squares on
//!    the voxels ([`refine`]), its normal turned towards the viewpoint (the camera).
//! 3. Voxels higher than `table_margin` above the plane are object candidates, clustered by
//!    Euclidean distance ([`euclidean_clusters`]); clusters lower than `min_object_height`
//!    (noise of the far table, flat things) are dropped.
//! 4. Footprints: the convex hull of a cluster's projection on the plane. Clusters whose
//!    footprints overlap or are closer than the cluster tolerance are one object (a face seen
//!    at a grazing angle breaks off its object; stacked objects are one obstacle). An open container
//!    (a cup, a bowl) seen from above breaks at its rim into the outer front wall and the
//!    inner far wall, centimetres apart in space; both reach up to the rim. So clusters whose
//!    footprints are less than `footprint_gap` apart and whose tops (99th percentile of the
//!    heights) are within `rim_tolerance` are merged into one object. Two distinct objects
//!    of the same height closer than the gap are merged too: the gap must stay below the
//!    spacing of the objects in the scene.
//! 5. Footprint closing: a table voxel inside an object's footprint joins the object when it
//!    is higher than `footprint_min_height` (the object's lowest band) or when the table
//!    voxels connected to it all lie inside the footprint (the inside of a container: a
//!    bowl's bottom lies within millimetres of the table, but the walls cut it off from the
//!    table around). Table seen under an overhang stays the table's: it is low and connected
//!    to the table outside.
//!
//! Every input point then takes the label of its voxel.

use nalgebra::{Matrix3, Vector2, Vector3};

use crate::error::{Error, Result};
use crate::geometry::frame_around;
use crate::geometry::hull::convex_hull;
use crate::perception::cluster::{ClusterOptions, euclidean_clusters};
use crate::perception::plane::{RansacOptions, TablePlane, ransac, refine};
use crate::perception::rng::SplitMix64;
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
#[non_exhaustive]
pub struct SegmentationOptions {
    /// Side of the down-sampling voxels (m).
    pub voxel_size: f64,
    /// Whether to look for a table; without one, every voxel is clustered (a cloud that
    /// holds segmented objects only).
    pub detect_table: bool,
    /// RANSAC options of the table plane (threshold in m).
    pub plane: RansacOptions,
    /// Voxels at most this high above the plane are the table's (m).
    pub table_margin: f64,
    /// Euclidean clustering of the voxels above the table.
    pub clusters: ClusterOptions,
    /// Clusters whose footprints on the table are closer than this and whose tops are at the
    /// same height (within `rim_tolerance`) are the parts of one container (m).
    pub footprint_gap: f64,
    /// See `footprint_gap` (m).
    pub rim_tolerance: f64,
    /// Clusters whose top (99th percentile of the heights) is lower are dropped (m).
    pub min_object_height: f64,
    /// Table voxels inside an object's footprint and higher than this join the object (m).
    pub footprint_min_height: f64,
}

impl Default for SegmentationOptions {
    /// Tuned on Kinect table-top scenes at 0.6-1.7 m: 6 mm voxels, a 1 cm RANSAC threshold, a
    /// 6 mm table margin (about 3 sigma of the depth noise at 1.5 m), 1 cm clustering
    /// tolerance, clusters of 20 to 200,000 voxels at least 1.5 cm high, container parts
    /// within 3.5 cm and rims within 1 cm, closing above 3 mm.
    fn default() -> Self {
        Self {
            voxel_size: 0.006,
            detect_table: true,
            plane: RansacOptions {
                threshold: 0.01,
                ..RansacOptions::default()
            },
            table_margin: 0.006,
            clusters: ClusterOptions {
                tolerance: 0.01,
                min_size: 20,
                max_size: 200_000,
            },
            footprint_gap: 0.035,
            rim_tolerance: 0.01,
            min_object_height: 0.015,
            footprint_min_height: 0.003,
        }
    }
}

/// The table and the object clusters of a cloud.
#[derive(Debug, Clone, PartialEq)]
pub struct Segmentation {
    /// The table plane, its normal towards the viewpoint, `inliers` counted in input points
    /// (`None` when not asked for).
    pub table: Option<TablePlane>,
    /// The input points of each cluster, largest cluster first.
    pub clusters: Vec<Vec<u32>>,
    /// One label per input point: [`UNLABELLED`], [`TABLE`], or `FIRST_OBJECT + k`.
    pub labels: Vec<u32>,
    /// The voxel centroids of each cluster (the down-sampled cluster), same order.
    pub cluster_voxels: Vec<Vec<Vector3<f64>>>,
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
    if !options.detect_table {
        return without_table(&grid, &options.clusters);
    }
    let table = table_plane(points, &grid, &options.plane)?.facing(viewpoint);
    let heights: Vec<f64> = grid
        .centroids
        .iter()
        .map(|c| table.signed_distance(c))
        .collect();
    let above = Above::cluster(&grid, &heights, options)?;
    let (voxel_label, object_count) = label_voxels(&grid, &heights, &table, &above, options)?;

    let labels = point_labels(&grid, &voxel_label);
    let (labels, clusters) = by_size(labels, object_count);
    let inliers = labels.iter().filter(|&&l| l == TABLE).count();
    let cluster_voxels = voxels_of(&grid, &labels, &clusters);
    Ok(Segmentation {
        table: Some(TablePlane { inliers, ..table }),
        clusters,
        labels,
        cluster_voxels,
    })
}

/// The voxels above the table (step 3 of the module documentation) and their clusters high
/// enough to be objects.
struct Above {
    /// The voxels higher than the table margin.
    voxels: Vec<u32>,
    /// Their centroids.
    points: Vec<Vector3<f64>>,
    /// The clusters kept, as indices into `voxels`.
    clusters: Vec<Vec<u32>>,
    /// The height of each cluster's top.
    tops: Vec<f64>,
}

impl Above {
    /// The voxels of `grid` whose `heights` exceed the table margin, clustered; clusters
    /// whose top is lower than `min_object_height` dropped.
    fn cluster(grid: &VoxelGrid, heights: &[f64], options: &SegmentationOptions) -> Result<Self> {
        let voxels: Vec<u32> = (0..grid.len() as u32)
            .filter(|&v| heights[v as usize] > options.table_margin)
            .collect();
        let points: Vec<Vector3<f64>> =
            voxels.iter().map(|&v| grid.centroids[v as usize]).collect();
        let clusters = euclidean_clusters(&points, &options.clusters)?;
        // The height of each cluster's top: the 99th percentile of its voxels' heights.
        let tops: Vec<f64> = clusters
            .iter()
            .map(|members| {
                let mut h: Vec<f64> = members
                    .iter()
                    .map(|&m| heights[voxels[m as usize] as usize])
                    .collect();
                h.sort_by(f64::total_cmp);
                h[(h.len() - 1) * 99 / 100]
            })
            .collect();
        // Flat clusters are noise on the table (or sheets on it), not obstacles.
        let (clusters, tops) = clusters
            .into_iter()
            .zip(tops)
            .filter(|(_, top)| *top >= options.min_object_height)
            .unzip();
        Ok(Self {
            voxels,
            points,
            clusters,
            tops,
        })
    }

    /// The convex hull of each cluster's projection on the table plane (`frame`).
    fn footprints(&self, frame: &PlaneFrame) -> Vec<Vec<Vector2<f64>>> {
        self.clusters
            .iter()
            .map(|members| {
                let footprint: Vec<Vector2<f64>> = members
                    .iter()
                    .map(|&m| frame.project(&self.points[m as usize]))
                    .collect();
                convex_hull(&footprint)
            })
            .collect()
    }
}

/// The label of every voxel (steps 4 and 5 of the module documentation): the table's within
/// the margin, each object's (`above`'s clusters merged into objects), the footprints
/// closed; and the number of objects.
fn label_voxels(
    grid: &VoxelGrid,
    heights: &[f64],
    table: &TablePlane,
    above: &Above,
    options: &SegmentationOptions,
) -> Result<(Vec<u32>, usize)> {
    let mut voxel_label = vec![UNLABELLED; grid.len()];
    for (v, h) in heights.iter().enumerate() {
        if h.abs() <= options.table_margin {
            voxel_label[v] = TABLE;
        }
    }
    let frame = PlaneFrame::new(table);
    let merged = merge_container_parts(&above.footprints(&frame), &above.tops, options);
    for (k, members) in above.clusters.iter().enumerate() {
        for &m in members {
            voxel_label[above.voxels[m as usize] as usize] = FIRST_OBJECT + merged.of[k] as u32;
        }
    }
    // The table voxels projected once, for the footprint closing of every object.
    let table_voxels: Vec<(usize, Vector2<f64>)> = (0..grid.len())
        .filter(|&v| voxel_label[v] == TABLE)
        .map(|v| (v, frame.project(&grid.centroids[v])))
        .collect();
    for (k, hull) in merged.hulls.iter().enumerate() {
        close_footprint(
            &grid.centroids,
            heights,
            &table_voxels,
            hull,
            options,
            FIRST_OBJECT + k as u32,
            &mut voxel_label,
        )?;
    }
    Ok((voxel_label, merged.hulls.len()))
}

/// The table: RANSAC on input points drawn uniformly (the table is the surface that fills
/// most of the image, while on voxels a larger but farther surface, a floor, would win),
/// then a least-squares refinement on the voxel centroids.
fn table_plane(
    points: &[Vector3<f64>],
    grid: &VoxelGrid,
    options: &RansacOptions,
) -> Result<TablePlane> {
    let valid = grid.point_voxel.iter().filter(|&&v| v != NO_VOXEL).count();
    let wanted = options.max_scored_points.clamp(3, valid.max(3));
    let mut rng = SplitMix64::new(options.seed ^ 0x5EED_7AB1E);
    let mut sample = Vec::with_capacity(wanted);
    // Rejection of invalid points: at most 64 draws per sample on average, even for a cloud
    // that is 98 % NaN, and a deterministic fallback (the valid points in order) otherwise.
    for _ in 0..wanted.saturating_mul(64) {
        if sample.len() == wanted {
            break;
        }
        let i = rng.below(points.len());
        if grid.point_voxel[i] != NO_VOXEL {
            sample.push(points[i]);
        }
    }
    if sample.len() < wanted {
        sample = points
            .iter()
            .zip(&grid.point_voxel)
            .filter(|(_, v)| **v != NO_VOXEL)
            .map(|(p, _)| *p)
            .take(wanted)
            .collect();
    }
    let coarse = ransac(&sample, options)?;
    refine(&grid.centroids, &coarse, options.threshold)
}

/// Segmentation without a table: the clusters of all voxels.
fn without_table(grid: &VoxelGrid, options: &ClusterOptions) -> Result<Segmentation> {
    let voxel_clusters = euclidean_clusters(&grid.centroids, options)?;
    let mut voxel_label = vec![UNLABELLED; grid.len()];
    for (k, members) in voxel_clusters.iter().enumerate() {
        for &m in members {
            voxel_label[m as usize] = FIRST_OBJECT + k as u32;
        }
    }
    let labels = point_labels(grid, &voxel_label);
    let (labels, clusters) = by_size(labels, voxel_clusters.len());
    let cluster_voxels = voxels_of(grid, &labels, &clusters);
    Ok(Segmentation {
        table: None,
        clusters,
        labels,
        cluster_voxels,
    })
}

/// The voxel centroids of each cluster, from the (renumbered) labels of their points.
fn voxels_of(grid: &VoxelGrid, labels: &[u32], clusters: &[Vec<u32>]) -> Vec<Vec<Vector3<f64>>> {
    let mut seen = vec![false; grid.len()];
    clusters
        .iter()
        .map(|members| {
            let mut centroids = Vec::new();
            for &i in members {
                let v = grid.point_voxel[i as usize] as usize;
                if !seen[v] && labels[i as usize] >= FIRST_OBJECT {
                    seen[v] = true;
                    centroids.push(grid.centroids[v]);
                }
            }
            centroids
        })
        .collect()
}

/// Every input point takes the label of its voxel.
fn point_labels(grid: &VoxelGrid, voxel_label: &[u32]) -> Vec<u32> {
    grid.point_voxel
        .iter()
        .map(|&v| {
            if v == NO_VOXEL {
                UNLABELLED
            } else {
                voxel_label[v as usize]
            }
        })
        .collect()
}

/// The input points of each of `count` objects, largest first, and the labels renumbered
/// in that order.
fn by_size(mut labels: Vec<u32>, count: usize) -> (Vec<u32>, Vec<Vec<u32>>) {
    let mut clusters = vec![Vec::new(); count];
    for (i, &l) in labels.iter().enumerate() {
        if l >= FIRST_OBJECT {
            clusters[(l - FIRST_OBJECT) as usize].push(i as u32);
        }
    }
    let mut order: Vec<usize> = (0..count).collect();
    order.sort_by(|&a, &b| clusters[b].len().cmp(&clusters[a].len()).then(a.cmp(&b)));
    let mut rank = vec![0u32; count];
    for (r, &k) in order.iter().enumerate() {
        rank[k] = r as u32;
    }
    for l in labels.iter_mut().filter(|l| **l >= FIRST_OBJECT) {
        *l = FIRST_OBJECT + rank[(*l - FIRST_OBJECT) as usize];
    }
    let clusters = order
        .into_iter()
        .map(|k| std::mem::take(&mut clusters[k]))
        .collect();
    (labels, clusters)
}

/// Clusters grouped into objects: `of[k]` is cluster `k`'s object, `hulls[g]` the hull of
/// object `g`'s footprint.
struct Merged {
    of: Vec<usize>,
    hulls: Vec<Vec<Vector2<f64>>>,
}

/// Groups the clusters whose footprints are closer than the cluster tolerance, or less than
/// `footprint_gap` apart with tops within `rim_tolerance` (step 4 of the module
/// documentation).
fn merge_container_parts(
    hulls: &[Vec<Vector2<f64>>],
    tops: &[f64],
    options: &SegmentationOptions,
) -> Merged {
    fn root(parent: &mut [usize], mut k: usize) -> usize {
        while parent[k] != k {
            parent[k] = parent[parent[k]];
            k = parent[k];
        }
        k
    }
    let mut parent: Vec<usize> = (0..hulls.len()).collect();
    for a in 0..hulls.len() {
        for b in a + 1..hulls.len() {
            let touching = !convex_separated(&hulls[a], &hulls[b], options.clusters.tolerance);
            let container = (tops[a] - tops[b]).abs() < options.rim_tolerance
                && !convex_separated(&hulls[a], &hulls[b], options.footprint_gap);
            if touching || container {
                let (ra, rb) = (root(&mut parent, a), root(&mut parent, b));
                parent[ra.max(rb)] = ra.min(rb);
            }
        }
    }
    let mut group_of_root = vec![usize::MAX; hulls.len()];
    let mut of = Vec::with_capacity(hulls.len());
    let mut members: Vec<Vec<Vector2<f64>>> = Vec::new();
    for (k, hull) in hulls.iter().enumerate() {
        let r = root(&mut parent, k);
        if group_of_root[r] == usize::MAX {
            group_of_root[r] = members.len();
            members.push(Vec::new());
        }
        of.push(group_of_root[r]);
        members[group_of_root[r]].extend_from_slice(hull);
    }
    Merged {
        of,
        hulls: members.iter().map(|m| convex_hull(m)).collect(),
    }
}

/// Footprint closing of one object (see the module documentation): a table voxel inside
/// `hull` takes `label` if it is higher than `options.footprint_min_height` or if its
/// connected component (within the cluster tolerance) of table voxels lies inside the hull.
/// `table_voxels` are the table's voxels with their projections on the plane.
fn close_footprint(
    centroids: &[Vector3<f64>],
    heights: &[f64],
    table_voxels: &[(usize, Vector2<f64>)],
    hull: &[Vector2<f64>],
    options: &SegmentationOptions,
    label: u32,
    voxel_label: &mut [u32],
) -> Result<()> {
    if hull.len() < 3 {
        return Ok(());
    }
    let tolerance = options.clusters.tolerance;
    // A table voxel connected to the inside is within the tolerance of the footprint.
    let margin = tolerance;
    let (lo, hi) = hull.iter().fold(
        (
            Vector2::repeat(f64::INFINITY),
            Vector2::repeat(f64::NEG_INFINITY),
        ),
        |(lo, hi), p| (lo.inf(p), hi.sup(p)),
    );
    let (lo, hi) = (lo.add_scalar(-margin), hi.add_scalar(margin));
    let mut nearby = Vec::new();
    let mut inside = Vec::new();
    for &(v, q) in table_voxels {
        if voxel_label[v] == TABLE && q.x >= lo.x && q.y >= lo.y && q.x <= hi.x && q.y <= hi.y {
            let d = outside_distance(hull, &q);
            if d <= margin {
                nearby.push(v);
                inside.push(d <= 0.0);
            }
        }
    }
    // Inside the footprint, high voxels join; low ones join if they are cut off from the
    // table outside: the connectivity graph is the low inside voxels and the outside ones.
    let mut graph = Vec::new();
    let mut graph_inside = Vec::new();
    for (&v, &i) in nearby.iter().zip(&inside) {
        if i && heights[v] > options.footprint_min_height {
            voxel_label[v] = label;
        } else {
            graph.push(v);
            graph_inside.push(i);
        }
    }
    if !graph_inside.iter().any(|&i| i) {
        return Ok(());
    }
    let points: Vec<Vector3<f64>> = graph.iter().map(|&v| centroids[v]).collect();
    let components = euclidean_clusters(
        &points,
        &ClusterOptions {
            tolerance,
            min_size: 1,
            max_size: usize::MAX,
        },
    )?;
    for component in components {
        if component.iter().all(|&m| graph_inside[m as usize]) {
            for m in component {
                voxel_label[graph[m as usize]] = label;
            }
        }
    }
    Ok(())
}

/// Whether two convex polygons (counter-clockwise) are more than `gap` apart along the normal
/// of one of their edges (the separating axis theorem, with a margin).
fn convex_separated(a: &[Vector2<f64>], b: &[Vector2<f64>], gap: f64) -> bool {
    let separated_by_edge_of = |p: &[Vector2<f64>], q: &[Vector2<f64>]| {
        if p.len() < 2 {
            return false;
        }
        (0..p.len()).any(|i| {
            let (s, e) = (p[i], p[(i + 1) % p.len()]);
            // Outward normal of a counter-clockwise edge.
            let normal = Vector2::new(e.y - s.y, s.x - e.x);
            let length = normal.norm();
            length > 0.0 && q.iter().all(|x| normal.dot(&(x - s)) > gap * length)
        })
    };
    separated_by_edge_of(a, b) || separated_by_edge_of(b, a)
}

/// Orthonormal in-plane axes, to project points onto the plane.
struct PlaneFrame {
    u: Vector3<f64>,
    v: Vector3<f64>,
}

impl PlaneFrame {
    fn new(plane: &TablePlane) -> Self {
        // A fitted plane's normal is a finite unit vector.
        let frame = frame_around(&plane.normal).unwrap_or_else(Matrix3::identity);
        Self {
            u: frame.column(0).into_owned(),
            v: frame.column(1).into_owned(),
        }
    }

    fn project(&self, p: &Vector3<f64>) -> Vector2<f64> {
        Vector2::new(self.u.dot(p), self.v.dot(p))
    }
}

/// The largest signed distance of `q` to the edge lines of the counter-clockwise convex
/// polygon `hull`, positive outwards: `<= 0` inside (or on) it, and outside a lower bound of
/// the distance to it (exact off the corners).
fn outside_distance(hull: &[Vector2<f64>], q: &Vector2<f64>) -> f64 {
    (0..hull.len())
        .map(|i| {
            let a = hull[i];
            let b = hull[(i + 1) % hull.len()];
            let edge = b - a;
            // The outward normal of a counter-clockwise edge is (e.y, -e.x).
            (edge.y * (q.x - a.x) - edge.x * (q.y - a.y)) / edge.norm()
        })
        .fold(f64::NEG_INFINITY, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outside_distance_of_a_square() {
        let mut pts = vec![
            Vector2::new(0.0, 0.0),
            Vector2::new(1.0, 0.0),
            Vector2::new(1.0, 1.0),
            Vector2::new(0.0, 1.0),
            Vector2::new(0.5, 0.5),
            Vector2::new(0.5, 0.0),
        ];
        pts.push(pts[0]);
        let hull = convex_hull(&pts);
        assert_eq!(hull.len(), 4);
        assert!((outside_distance(&hull, &Vector2::new(0.3, 0.9)) + 0.1).abs() < 1e-12);
        assert!(outside_distance(&hull, &Vector2::new(1.0, 0.5)).abs() < 1e-12);
        assert!((outside_distance(&hull, &Vector2::new(1.01, 0.5)) - 0.01).abs() < 1e-12);
        assert!((outside_distance(&hull, &Vector2::new(-0.2, -0.2)) - 0.2).abs() < 1e-12);
    }
}
