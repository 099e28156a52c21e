//! Voxel-grid down-sampling: the points falling in one cube of side `size` are replaced by
//! their centroid, and each input point remembers its voxel (so results on the voxels can be
//! mapped back to every input point).

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use nalgebra::Vector3;

use crate::error::{Error, Result};

/// Marks an input point that belongs to no voxel (a non-finite point).
pub const NO_VOXEL: u32 = u32::MAX;

/// Voxel indices per axis must fit in 21 signed bits (packed into one `u64` key).
const AXIS_LIMIT: i64 = 1 << 20;

/// The occupied voxels of a cloud.
#[derive(Debug, Clone, PartialEq)]
pub struct VoxelGrid {
    /// Side of a voxel (m).
    pub size: f64,
    /// Centroid of the points of each occupied voxel, in order of first occurrence.
    pub centroids: Vec<Vector3<f64>>,
    /// Number of input points in each voxel.
    pub counts: Vec<u32>,
    /// For each input point, the index of its voxel, or [`NO_VOXEL`] for non-finite points.
    pub point_voxel: Vec<u32>,
}

impl VoxelGrid {
    /// Down-samples `points` (non-finite ones are skipped) on a grid of side `size` aligned
    /// with the origin. Fails for a non-positive size, or a cloud spanning more than 2^20
    /// voxels from the origin along an axis.
    pub fn new(points: &[Vector3<f64>], size: f64) -> Result<Self> {
        if !(size > 0.0 && size.is_finite()) {
            return Err(Error::invalid(
                "voxel size",
                format!("must be positive and finite, got {size}"),
            ));
        }
        let inv = 1.0 / size;
        let mut index: HashMap<u64, u32, BuildHasherDefault<KeyHasher>> =
            HashMap::with_capacity_and_hasher(points.len() / 8, BuildHasherDefault::default());
        // Neighbouring points (pixels of a row) often share a voxel: skip the lookup then.
        let mut last: Option<(u64, u32)> = None;
        let mut sums: Vec<Vector3<f64>> = Vec::new();
        let mut counts: Vec<u32> = Vec::new();
        let mut point_voxel = Vec::with_capacity(points.len());
        for p in points {
            if !p.iter().all(|c| c.is_finite()) {
                point_voxel.push(NO_VOXEL);
                continue;
            }
            let cell = p.map(|c| (c * inv).floor());
            if cell.iter().any(|c| c.abs() >= AXIS_LIMIT as f64) {
                return Err(Error::invalid(
                    "voxel grid",
                    format!("point {p:?} is more than 2^20 voxels of {size} m from the origin"),
                ));
            }
            let key = cell
                .iter()
                .fold(0u64, |k, &c| (k << 21) | ((c as i64 + AXIS_LIMIT) as u64));
            let v = match last {
                Some((k, v)) if k == key => v,
                _ => {
                    let next = sums.len() as u32;
                    let v = *index.entry(key).or_insert(next);
                    if v == next {
                        sums.push(Vector3::zeros());
                        counts.push(0);
                    }
                    last = Some((key, v));
                    v
                }
            };
            sums[v as usize] += p;
            counts[v as usize] += 1;
            point_voxel.push(v);
        }
        let centroids = sums
            .iter()
            .zip(&counts)
            .map(|(s, &c)| s / c as f64)
            .collect();
        Ok(Self {
            size,
            centroids,
            counts,
            point_voxel,
        })
    }

    /// The number of occupied voxels.
    pub fn len(&self) -> usize {
        self.centroids.len()
    }

    /// Whether no voxel is occupied.
    pub fn is_empty(&self) -> bool {
        self.centroids.is_empty()
    }
}

/// A multiplicative hash of the packed voxel key (the keys are already well spread, so one
/// multiply by an odd constant and a fold of the high bits suffice; SipHash would cost more
/// than the rest of the down-sampling).
#[derive(Default)]
struct KeyHasher(u64);

impl Hasher for KeyHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(b as u64);
        }
    }

    fn write_u64(&mut self, k: u64) {
        let h = (self.0 ^ k).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        self.0 = h ^ (h >> 29);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centroids_counts_and_back_mapping() {
        let pts = vec![
            Vector3::new(0.01, 0.01, 0.01),
            Vector3::new(0.03, 0.05, 0.07),
            Vector3::new(-0.01, 0.0, 0.0),
            Vector3::repeat(f64::NAN),
            Vector3::new(0.09, 0.09, 0.09),
        ];
        let g = VoxelGrid::new(&pts, 0.1).unwrap();
        assert_eq!(g.len(), 2);
        assert_eq!(g.counts, vec![3, 1]);
        assert_eq!(g.point_voxel, vec![0, 0, 1, NO_VOXEL, 0]);
        assert!((g.centroids[0] - Vector3::new(0.13, 0.15, 0.17) / 3.0).norm() < 1e-15);
        assert!(VoxelGrid::new(&pts, 0.0).is_err());
        assert!(VoxelGrid::new(&pts, f64::NAN).is_err());
        assert!(VoxelGrid::new(&[Vector3::new(1e9, 0.0, 0.0)], 0.01).is_err());
    }
}
