//! The pinhole camera model shared by depth images ([`super::io::depth`]) and the synthetic
//! depth camera ([`super::synthetic`]).
//!
//! Camera frame (the optical convention of PCL, OpenCV and ROS): x right, y down, z forward
//! along the optical axis. Pixel `(u, v)` (column, row) at depth `z` is the point
//! `z ((u - cx) / fx, (v - cy) / fy, 1)`.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result, ensure_finite};

/// Image size and pinhole intrinsics in pixels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PinholeIntrinsics {
    /// Image width (columns).
    pub width: usize,
    /// Image height (rows).
    pub height: usize,
    /// Focal length along x (pixels).
    pub fx: f64,
    /// Focal length along y (pixels).
    pub fy: f64,
    /// Principal point, column.
    pub cx: f64,
    /// Principal point, row.
    pub cy: f64,
}

impl Default for PinholeIntrinsics {
    /// The Kinect v1 depth camera: 640 x 480, f = 525 px, principal point at the image centre.
    fn default() -> Self {
        Self {
            width: 640,
            height: 480,
            fx: 525.0,
            fy: 525.0,
            cx: 319.5,
            cy: 239.5,
        }
    }
}

impl PinholeIntrinsics {
    /// Checks sizes and finite, positive focal lengths.
    pub fn validate(&self) -> Result<()> {
        ensure_finite("camera intrinsics", &[self.fx, self.fy, self.cx, self.cy])?;
        if self.fx <= 0.0 || self.fy <= 0.0 {
            return Err(Error::invalid(
                "camera intrinsics",
                format!(
                    "focal lengths must be positive, got fx {} fy {}",
                    self.fx, self.fy
                ),
            ));
        }
        if self.width == 0 || self.height == 0 || self.width.checked_mul(self.height).is_none() {
            return Err(Error::invalid(
                "camera intrinsics",
                format!(
                    "image size {} x {} is empty or too large",
                    self.width, self.height
                ),
            ));
        }
        Ok(())
    }

    /// The ray through pixel `(u, v)` scaled to unit depth: `((u - cx) / fx, (v - cy) / fy, 1)`.
    #[inline]
    pub fn ray(&self, u: usize, v: usize) -> Vector3<f64> {
        Vector3::new(
            (u as f64 - self.cx) / self.fx,
            (v as f64 - self.cy) / self.fy,
            1.0,
        )
    }
}
