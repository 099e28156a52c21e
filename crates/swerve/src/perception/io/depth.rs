//! 16-bit depth images (PNG, one grey channel, millimetres; 0 = no measurement) back-projected
//! through pinhole intrinsics into an organised cloud in the camera frame
//! ([`crate::perception::camera`]).

use nalgebra::Vector3;

use crate::error::{Error, Result};
use crate::perception::camera::PinholeIntrinsics;
use crate::perception::cloud::PointCloud;

const FMT: &str = "depth PNG";

/// Back-projects a row-major depth image in millimetres: pixel `(u, v)` with depth `d > 0`
/// becomes `d / 1000 * ((u - cx) / fx, (v - cy) / fy, 1)`; `d = 0` becomes a NaN point.
pub fn depth_to_cloud(depth_mm: &[u16], intrinsics: &PinholeIntrinsics) -> Result<PointCloud> {
    intrinsics.validate()?;
    let (w, h) = (intrinsics.width, intrinsics.height);
    if depth_mm.len() != w * h {
        return Err(Error::invalid(
            "depth image",
            format!("{} pixels for a {w} x {h} camera", depth_mm.len()),
        ));
    }
    let points = depth_mm
        .iter()
        .enumerate()
        .map(|(i, &d)| {
            if d == 0 {
                Vector3::repeat(f64::NAN)
            } else {
                intrinsics.ray(i % w, i / w) * (d as f64 * 1e-3)
            }
        })
        .collect();
    PointCloud::organised(points, w, h)
}

/// Decodes a 16-bit greyscale PNG and back-projects it ([`depth_to_cloud`]); its size must be
/// the intrinsics' size.
pub fn read_png(bytes: &[u8], intrinsics: &PinholeIntrinsics) -> Result<PointCloud> {
    let bad = |why: String| Error::format(FMT, "image", why);
    let mut decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    decoder.set_transformations(png::Transformations::IDENTITY);
    let mut reader = decoder.read_info().map_err(|e| bad(e.to_string()))?;
    let info = reader.info();
    let (w, h) = (info.width as usize, info.height as usize);
    if (info.color_type, info.bit_depth) != (png::ColorType::Grayscale, png::BitDepth::Sixteen) {
        return Err(bad(format!(
            "{:?} {:?}, a depth image is 16-bit greyscale",
            info.color_type, info.bit_depth
        )));
    }
    if (w, h) != (intrinsics.width, intrinsics.height) {
        return Err(bad(format!(
            "{w} x {h} pixels, the intrinsics are for {} x {}",
            intrinsics.width, intrinsics.height
        )));
    }
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| bad("image too large".into()))?;
    let mut buf = vec![0u8; size];
    let frame = reader
        .next_frame(&mut buf)
        .map_err(|e| bad(e.to_string()))?;
    let rows = &buf[..frame.buffer_size()];
    let line = frame.line_size;
    let depth: Vec<u16> = (0..h)
        .flat_map(|v| {
            rows[v * line..v * line + 2 * w]
                .chunks_exact(2)
                .map(|b| u16::from_be_bytes([b[0], b[1]]))
        })
        .collect();
    depth_to_cloud(&depth, intrinsics)
}
