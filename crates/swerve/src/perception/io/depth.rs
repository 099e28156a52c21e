//! 16-bit depth images (PNG, one grey channel, millimetres; 0 = no measurement) back-projected
//! through pinhole intrinsics into an organised cloud in the camera frame
//! ([`crate::perception::camera`]).

use nalgebra::Vector3;

use crate::error::{Error, Result};
use crate::io::limits::ReadLimits;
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
/// the intrinsics' size and within the default pixel budget ([`ReadLimits::depth_pixels`]).
pub fn read_png(bytes: &[u8], intrinsics: &PinholeIntrinsics) -> Result<PointCloud> {
    read_png_limited(bytes, intrinsics, ReadLimits::default().depth_pixels)
}

/// [`read_png`] with a budget of `max_pixels`, checked on the header before any pixel is
/// decoded or allocated.
pub fn read_png_limited(
    bytes: &[u8],
    intrinsics: &PinholeIntrinsics,
    max_pixels: u64,
) -> Result<PointCloud> {
    let bad = |why: String| Error::format(FMT, "image", why);
    let mut reader = header(std::io::Cursor::new(bytes), intrinsics, max_pixels)?;
    let (w, h) = (intrinsics.width, intrinsics.height);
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

/// Reads a depth PNG's header from `source` and checks it: 16-bit greyscale, at most
/// `max_pixels` pixels, the intrinsics' size. Reads no pixel: a file's header can be checked
/// before the file is read whole.
pub fn header<R: std::io::BufRead + std::io::Seek>(
    source: R,
    intrinsics: &PinholeIntrinsics,
    max_pixels: u64,
) -> Result<png::Reader<R>> {
    let bad = |why: String| Error::format(FMT, "image", why);
    let mut decoder = png::Decoder::new(source);
    decoder.set_transformations(png::Transformations::IDENTITY);
    let reader = decoder.read_info().map_err(|e| bad(e.to_string()))?;
    let info = reader.info();
    let (w, h) = (info.width as usize, info.height as usize);
    if (info.color_type, info.bit_depth) != (png::ColorType::Grayscale, png::BitDepth::Sixteen) {
        return Err(bad(format!(
            "{:?} {:?}, a depth image is 16-bit greyscale",
            info.color_type, info.bit_depth
        )));
    }
    let pixels = w as u64 * h as u64;
    if pixels > max_pixels {
        return Err(bad(format!(
            "{w} x {h} = {pixels} pixels, more than the budget of {max_pixels} pixels (raise it \
             with `--input-limit depth-pixels=N`, or `ReadLimits::depth_pixels` in the library)"
        )));
    }
    if (w, h) != (intrinsics.width, intrinsics.height) {
        return Err(bad(format!(
            "{w} x {h} pixels, the intrinsics are for {} x {}",
            intrinsics.width, intrinsics.height
        )));
    }
    Ok(reader)
}
