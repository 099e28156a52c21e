//! 16-bit depth images (PNG, one grey channel, millimetres; 0 = no measurement) back-projected
//! through pinhole intrinsics into an organised cloud in the camera frame
//! ([`crate::perception::camera`]), and the reverse: an organised cloud's depths written as
//! such a PNG ([`cloud_to_depth`], [`write_png`]), e.g. the synthetic camera's frames.

use nalgebra::Vector3;

use crate::error::{Error, Result};
use std::path::Path;

use crate::io::limits::{InputKind, ReadLimits, read_bounded};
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

/// Reads the depth PNG at `path` within `limits` (its size: [`ReadLimits::depth`]; its
/// pixels: [`ReadLimits::depth_pixels`]) and back-projects it ([`read_png_limited`]); errors
/// name the file.
pub fn read_png_file(
    path: &Path,
    intrinsics: &PinholeIntrinsics,
    limits: &ReadLimits,
) -> Result<PointCloud> {
    let bytes = read_bounded(path, InputKind::Depth, limits.depth)?;
    read_png_limited(&bytes, intrinsics, limits.depth_pixels).map_err(|e| e.in_file(path))
}

/// The depths (the `z` of each point, camera frame) of a cloud in millimetres, rounded, in the
/// cloud's order (row-major for an organised cloud, `cloud.width() x cloud.height()`): 0
/// where a point is NaN or not in front of the camera. Depths beyond 65.535 m are an error.
pub fn cloud_to_depth(cloud: &PointCloud) -> Result<Vec<u16>> {
    cloud
        .points()
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let mm = (p.z * 1000.0).round();
            if !mm.is_finite() || mm <= 0.0 {
                Ok(0)
            } else if mm > u16::MAX as f64 {
                Err(Error::invalid(
                    "depth image",
                    format!("point {i} is {} m deep, beyond 65.535 m", p.z),
                ))
            } else {
                Ok(mm as u16)
            }
        })
        .collect()
}

/// Encodes a row-major `width x height` depth image in millimetres as a 16-bit greyscale PNG
/// (the format [`read_png`] reads), at the encoder's highest compression.
pub fn write_png(depth_mm: &[u16], width: usize, height: usize) -> Result<Vec<u8>> {
    let bad = |why: String| Error::invalid("depth image", why);
    if width == 0 || height == 0 || width.checked_mul(height) != Some(depth_mm.len()) {
        return Err(bad(format!(
            "{} pixels for a {width} x {height} image",
            depth_mm.len()
        )));
    }
    let (w, h) = (
        u32::try_from(width).map_err(|_| bad(format!("width {width} too large")))?,
        u32::try_from(height).map_err(|_| bad(format!("height {height} too large")))?,
    );
    let data: Vec<u8> = depth_mm.iter().flat_map(|d| d.to_be_bytes()).collect();
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, w, h);
    encoder.set_color(png::ColorType::Grayscale);
    encoder.set_depth(png::BitDepth::Sixteen);
    encoder.set_compression(png::Compression::High);
    encoder
        .write_header()
        .and_then(|mut writer| writer.write_image_data(&data))
        .map_err(|e| bad(e.to_string()))?;
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn depth_images_round_trip_through_png() {
        let intrinsics = PinholeIntrinsics {
            width: 5,
            height: 3,
            ..PinholeIntrinsics::default()
        };
        let depth: Vec<u16> = (0..15)
            .map(|i| if i == 7 { 0 } else { 500 + 37 * i })
            .collect();
        let png = write_png(&depth, 5, 3).unwrap();
        let cloud = read_png(&png, &intrinsics).unwrap();
        assert_eq!((cloud.width(), cloud.height()), (5, 3));
        assert!(cloud.points()[7].z.is_nan());
        assert_eq!(cloud_to_depth(&cloud).unwrap(), depth);
        assert!(write_png(&depth, 4, 3).is_err());
        assert!(cloud_to_depth(&PointCloud::new(vec![Vector3::new(0.0, 0.0, 70.0)])).is_err());
    }
}
