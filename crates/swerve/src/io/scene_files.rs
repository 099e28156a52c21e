//! The files a scene names (its demonstration, clouds and depth frame), checked against the
//! read limits before the scene is resolved into a world: each must be a regular file within
//! its kind's limit, and a depth frame's header must match its intrinsics within the pixel
//! budget. Every error names the scene's key and the file.
//!
//! Not from the paper: the house rule of bounded inputs ([`crate::io::limits`]) applied to a
//! whole scene at once, so that a scene that would read `/dev/zero` or decode a 20000 x 20000
//! image fails at once, with the key to fix, before any perception runs.
//!
//! The readers of those files ([`Scene::read_demonstrations`], [`Scene::read_cloud`],
//! [`Scene::read_depth`]) read within the same limits and name the key and the file in their
//! errors too: what resolving a scene into a world calls.

use std::io::BufReader;

use nalgebra::Vector3;

use crate::action::demonstration::{Demonstration, DemonstrationPlane};
use crate::error::{Error, Result};
use crate::io::limits::{InputKind, ReadLimits, check_file, read_bounded};
use crate::perception::PointCloud;
use crate::perception::io::{self, CloudFormat, depth};
use crate::scene::{ObstacleSpec, Scene};

/// The error `e` about the file of scene key `key`, with the key in front.
fn under_key(key: &str, e: Error) -> Error {
    match e {
        Error::InvalidInput { what, why } => Error::invalid(format!("{key}: {what}"), why),
        Error::Format {
            format,
            origin,
            why,
        } => Error::format(format, format!("{key}: {origin}"), why),
        other => other,
    }
}

impl Scene {
    /// Checks every file the scene names against `limits` (see the module docs), without
    /// reading more than a depth image's header.
    pub fn check_files(&self, limits: &ReadLimits) -> Result<()> {
        if let Some(d) = &self.demonstration {
            for p in d.files().0 {
                let path = self.resolve(p);
                check_file(&path, InputKind::Demonstration, limits.demonstration)
                    .map_err(|e| under_key("demonstration", e))?;
            }
        }
        for (i, o) in self.obstacles.iter().enumerate() {
            if let ObstacleSpec::Cloud { path, .. } = o {
                let path = self.resolve(path);
                check_file(&path, InputKind::Cloud, limits.cloud)
                    .map_err(|e| under_key(&format!("obstacles[{i}].path"), e))?;
            }
        }
        if let Some(d) = &self.depth
            && let Some(path) = &d.path
        {
            let path = self.resolve(path);
            let key = "depth.path";
            let k = &d.intrinsics;
            let pixels = (k.width as u64).saturating_mul(k.height as u64);
            if pixels > limits.depth_pixels {
                return Err(Error::invalid(
                    "depth.intrinsics",
                    format!(
                        "{} x {} = {pixels} pixels, more than the budget of {} pixels (raise it \
                         with `--input-limit depth-pixels=N`)",
                        k.width, k.height, limits.depth_pixels
                    ),
                ));
            }
            check_file(&path, InputKind::Depth, limits.depth).map_err(|e| under_key(key, e))?;
            let file = std::fs::File::open(&path).map_err(|e| Error::io(&path, e))?;
            depth::header(BufReader::new(file), k, limits.depth_pixels)
                .map_err(|e| under_key(key, e.in_file(&path)))?;
        }
        Ok(())
    }
}

impl Scene {
    /// The scene's demonstrations (none: the default straight line), read within `limits`,
    /// planar ones put on their plane.
    pub fn read_demonstrations(&self, limits: &ReadLimits) -> Result<Vec<Demonstration>> {
        let Some(spec) = &self.demonstration else {
            return Ok(Vec::new());
        };
        let (paths, plane) = spec.files();
        let plane = plane
            .map(|p| {
                DemonstrationPlane::new(
                    Vector3::from(p.origin),
                    Vector3::from(p.x_axis),
                    Vector3::from(p.y_axis),
                )
            })
            .transpose()
            .map_err(|e| under_key("demonstration.plane", e))?;
        paths
            .iter()
            .map(|p| {
                let path = self.resolve(p);
                match &plane {
                    Some(plane) => {
                        Demonstration::<2>::read_csv_limited(&path, limits.demonstration)
                            .and_then(|d| Demonstration::on_plane(&d, plane))
                    }
                    None => Demonstration::read_csv_limited(&path, limits.demonstration),
                }
                .map_err(|e| under_key("demonstration", e))
            })
            .collect()
    }

    /// The cloud of obstacle `index` (a `cloud` obstacle), read within `limits`: in its
    /// `format` if it gives one, else as its first bytes or its extension say.
    pub fn read_cloud(&self, index: usize, limits: &ReadLimits) -> Result<PointCloud> {
        let key = format!("obstacles[{index}].path");
        let Some(ObstacleSpec::Cloud { path, format, .. }) = self.obstacles.get(index) else {
            return Err(Error::invalid(
                format!("obstacles[{index}]"),
                "is not a cloud obstacle",
            ));
        };
        let path = self.resolve(path);
        let intrinsics = crate::perception::PinholeIntrinsics::default();
        let read = match format {
            None => io::read_path_limited(&path, &intrinsics, limits),
            Some(f) => read_bounded(&path, InputKind::Cloud, limits.cloud).and_then(|bytes| {
                io::read_bytes(&bytes, CloudFormat::from(*f), &intrinsics)
                    .map_err(|e| e.in_file(&path))
            }),
        };
        read.map_err(|e| under_key(&key, e))
    }

    /// The scene's depth frame, if it has one, read within `limits` and back-projected into
    /// an organised cloud in the camera frame.
    pub fn read_depth(&self, limits: &ReadLimits) -> Result<Option<PointCloud>> {
        let Some((d, path)) = self
            .depth
            .as_ref()
            .and_then(|d| d.path.as_ref().map(|p| (d, p)))
        else {
            return Ok(None);
        };
        let path = self.resolve(path);
        depth::read_png_file(&path, &d.intrinsics, limits)
            .map(Some)
            .map_err(|e| under_key("depth.path", e))
    }
}
