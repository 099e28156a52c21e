//! Voxel-grid down-sampling: the points falling in one cube of side `size` are replaced by
//! their centroid, and each input point remembers its voxel (so results on the voxels can be
//! mapped back to every input point).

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
        let mut index = KeyTable::with_capacity(points.len() / 16);
        // Neighbouring points (pixels of a row) often share a voxel: skip the lookup then.
        let mut last: Option<(u64, u32)> = None;
        let mut sums: Vec<Vector3<f64>> = Vec::new();
        let mut counts: Vec<u32> = Vec::new();
        let mut point_voxel = Vec::with_capacity(points.len());
        let offset = AXIS_LIMIT as f64;
        for p in points {
            if !p.iter().all(|c| c.is_finite()) {
                point_voxel.push(NO_VOXEL);
                continue;
            }
            // Shifted to positive cell coordinates, where truncation is the floor.
            let cell = p.map(|c| c * inv + offset);
            if cell.iter().any(|&c| !(0.0..2.0 * offset).contains(&c)) {
                return Err(Error::invalid(
                    "voxel grid",
                    format!("point {p:?} is more than 2^20 voxels of {size} m from the origin"),
                ));
            }
            let key = ((cell.x as u64) << 42) | ((cell.y as u64) << 21) | cell.z as u64;
            let v = match last {
                Some((k, v)) if k == key => v,
                _ => {
                    let v = index.get_or_insert(key, sums.len() as u32);
                    if v as usize == sums.len() {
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

/// An open-addressing hash table from packed voxel keys (< 2^63) to voxel indices, with
/// linear probing and a multiplicative hash: the keys of neighbouring voxels differ in their
/// low bits, which the multiplication spreads over the high bits the slot is taken from.
struct KeyTable {
    keys: Vec<u64>,
    values: Vec<u32>,
    len: usize,
    shift: u32,
}

/// The key of an empty slot (packed keys use 63 bits).
const EMPTY: u64 = u64::MAX;

impl KeyTable {
    fn with_capacity(expected: usize) -> Self {
        let slots = (2 * expected).next_power_of_two().max(1024);
        Self {
            keys: vec![EMPTY; slots],
            values: vec![0; slots],
            len: 0,
            shift: 64 - slots.trailing_zeros(),
        }
    }

    /// The value of `key`, inserting `value` if the key is new.
    fn get_or_insert(&mut self, key: u64, value: u32) -> u32 {
        if 2 * (self.len + 1) > self.keys.len() {
            self.grow();
        }
        let mask = self.keys.len() - 1;
        let mut slot = (key.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> self.shift) as usize;
        loop {
            match self.keys[slot] {
                EMPTY => {
                    self.keys[slot] = key;
                    self.values[slot] = value;
                    self.len += 1;
                    return value;
                }
                k if k == key => return self.values[slot],
                _ => slot = (slot + 1) & mask,
            }
        }
    }

    fn grow(&mut self) {
        let old = std::mem::replace(self, Self::with_capacity(self.keys.len()));
        for (k, v) in old.keys.into_iter().zip(old.values) {
            if k != EMPTY {
                self.get_or_insert(k, v);
            }
        }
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

    #[test]
    fn many_voxels_grow_the_table() {
        // 20 x 20 x 20 cells of side 1 around the origin, two points in each, in two passes.
        let cell = |k: usize| {
            Vector3::new(
                (k % 20) as f64 - 10.0,
                ((k / 20) % 20) as f64 - 10.0,
                (k / 400) as f64 - 10.0,
            )
        };
        let mut pts: Vec<Vector3<f64>> = (0..8000).map(|k| cell(k).add_scalar(0.25)).collect();
        pts.extend((0..8000).map(|k| cell(k).add_scalar(0.75)));
        let g = VoxelGrid::new(&pts, 1.0).unwrap();
        assert_eq!(g.len(), 8000);
        assert!(g.counts.iter().all(|&c| c == 2));
        for k in 0..8000 {
            assert_eq!(g.point_voxel[k], k as u32);
            assert_eq!(g.point_voxel[8000 + k], k as u32);
            assert!((g.centroids[k] - cell(k).add_scalar(0.5)).norm() < 1e-12);
        }
    }
}
