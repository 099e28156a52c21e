//! The point cloud: positions with optional per-point labels and colours, organised (an image
//! of `width x height` points, invalid pixels kept as NaN) or not (`height == 1`).
//!
//! Positions are `Vector3<f64>`: every consumer (the plane, the ellipsoid fit of eq. 11, the
//! world-frame transform of a camera pose) works in `f64`, and converting once on reading
//! costs 24 bytes per point (7 MB for a 640 x 480 frame), which the speed budget affords.
//! Files store `f32`; writing rounds to it.

use nalgebra::{Isometry3, Vector3};

use crate::error::{Error, Result};

/// A point cloud. Invariants (checked by the constructors): `width * height == len()`, and
/// `labels` / `colors`, when present, have one entry per point.
#[derive(Debug, Clone, PartialEq)]
pub struct PointCloud {
    points: Vec<Vector3<f64>>,
    labels: Option<Vec<u32>>,
    colors: Option<Vec<[u8; 3]>>,
    width: usize,
    height: usize,
}

impl PointCloud {
    /// An unorganised cloud (`width = len`, `height = 1`).
    pub fn new(points: Vec<Vector3<f64>>) -> Self {
        let width = points.len();
        Self {
            points,
            labels: None,
            colors: None,
            width,
            height: 1,
        }
    }

    /// An organised cloud: row-major, `width * height` points, invalid pixels as NaN points.
    pub fn organised(points: Vec<Vector3<f64>>, width: usize, height: usize) -> Result<Self> {
        if width.checked_mul(height) != Some(points.len()) {
            return Err(Error::invalid(
                "organised cloud",
                format!(
                    "{width} x {height} does not match its {} points",
                    points.len()
                ),
            ));
        }
        Ok(Self {
            points,
            labels: None,
            colors: None,
            width,
            height,
        })
    }

    /// Attaches one label per point (e.g. ground-truth object ids).
    pub fn with_labels(mut self, labels: Vec<u32>) -> Result<Self> {
        check_len("labels", labels.len(), self.points.len())?;
        self.labels = Some(labels);
        Ok(self)
    }

    /// Attaches one RGB colour per point.
    pub fn with_colors(mut self, colors: Vec<[u8; 3]>) -> Result<Self> {
        check_len("colours", colors.len(), self.points.len())?;
        self.colors = Some(colors);
        Ok(self)
    }

    /// The positions (NaN for the invalid pixels of an organised cloud).
    pub fn points(&self) -> &[Vector3<f64>] {
        &self.points
    }

    /// The per-point labels, if any.
    pub fn labels(&self) -> Option<&[u32]> {
        self.labels.as_deref()
    }

    /// The per-point colours, if any.
    pub fn colors(&self) -> Option<&[[u8; 3]]> {
        self.colors.as_deref()
    }

    /// Columns (the number of points of an unorganised cloud).
    pub fn width(&self) -> usize {
        self.width
    }

    /// Rows (1 for an unorganised cloud).
    pub fn height(&self) -> usize {
        self.height
    }

    /// Whether the cloud is an image of points (`height > 1`).
    pub fn is_organised(&self) -> bool {
        self.height > 1
    }

    /// The number of points, invalid ones included.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether the cloud has no points at all.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Whether point `i` has three finite coordinates.
    #[inline]
    pub fn is_valid(&self, i: usize) -> bool {
        self.points[i].iter().all(|c| c.is_finite())
    }

    /// The unorganised cloud of the valid points only, with their labels and colours: the
    /// explicit way to drop the NaN pixels of an organised cloud.
    pub fn without_invalid(&self) -> Self {
        let keep: Vec<usize> = (0..self.len()).filter(|&i| self.is_valid(i)).collect();
        let points: Vec<_> = keep.iter().map(|&i| self.points[i]).collect();
        let width = points.len();
        Self {
            points,
            labels: self
                .labels
                .as_ref()
                .map(|l| keep.iter().map(|&i| l[i]).collect()),
            colors: self
                .colors
                .as_ref()
                .map(|c| keep.iter().map(|&i| c[i]).collect()),
            width,
            height: 1,
        }
    }

    /// The same cloud with every point mapped by `pose` (e.g. camera frame -> world frame);
    /// NaN points stay NaN.
    pub fn transformed(&self, pose: &Isometry3<f64>) -> Self {
        let mut out = self.clone();
        for p in &mut out.points {
            *p = pose.transform_point(&(*p).into()).coords;
        }
        out
    }
}

fn check_len(what: &str, got: usize, points: usize) -> Result<()> {
    if got == points {
        Ok(())
    } else {
        Err(Error::invalid(
            what,
            format!("{got} entries for {points} points"),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn organised_size_and_invalid_points() {
        let pts = vec![
            Vector3::new(1.0, 2.0, 3.0),
            Vector3::repeat(f64::NAN),
            Vector3::new(4.0, 5.0, 6.0),
            Vector3::new(f64::INFINITY, 0.0, 0.0),
        ];
        assert!(PointCloud::organised(pts.clone(), 3, 2).is_err());
        let c = PointCloud::organised(pts, 2, 2)
            .unwrap()
            .with_labels(vec![1, 2, 3, 4])
            .unwrap();
        assert!(c.is_organised());
        assert!(c.clone().with_colors(vec![[0; 3]; 3]).is_err());
        let v = c.without_invalid();
        assert_eq!(v.len(), 2);
        assert_eq!(v.labels(), Some(&[1, 3][..]));
        assert_eq!((v.width(), v.height()), (2, 1));
        let t = v.transformed(&Isometry3::translation(1.0, 0.0, 0.0));
        assert_eq!(t.points()[1], Vector3::new(5.0, 5.0, 6.0));
    }
}
