//! The files a scene names (its demonstration, clouds and depth frame), checked against the
//! read limits before the scene is resolved into a world: each must be a regular file within
//! its kind's limit, and a depth frame's header must match its intrinsics within the pixel
//! budget. Every error names the scene's key and the file.
//!
//! Not from the paper: the house rule of bounded inputs ([`crate::io::limits`]) applied to a
//! whole scene at once, so that a scene that would read `/dev/zero` or decode a 20000 x 20000
//! image fails at once, with the key to fix, before any perception runs.

use std::io::BufReader;

use crate::error::{Error, Result};
use crate::io::limits::{InputKind, ReadLimits, check_file};
use crate::perception::io::depth;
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
            let path = self.resolve(d);
            check_file(&path, InputKind::Demonstration, limits.demonstration)
                .map_err(|e| under_key("demonstration", e))?;
        }
        for (i, o) in self.obstacles.iter().enumerate() {
            if let ObstacleSpec::Cloud { path, .. } = o {
                let path = self.resolve(path);
                check_file(&path, InputKind::Cloud, limits.cloud)
                    .map_err(|e| under_key(&format!("obstacles[{i}].path"), e))?;
            }
        }
        if let Some(d) = &self.depth {
            let path = self.resolve(&d.path);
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
