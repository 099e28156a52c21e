//! Reading and writing point clouds: PCD ([`pcd`], with LZF for `binary_compressed`,
//! [`lzf`]), PLY ([`ply`]), XYZ/CSV text ([`xyz`]) and 16-bit depth images ([`depth`]).
//!
//! Every reader takes the whole file as bytes and checks each size a header claims against the
//! bytes it actually has before allocating, so a corrupted or hostile file is an
//! [`Error::Format`], never a panic or a huge allocation. Files are read within a size limit
//! and only if regular ([`crate::io::limits`]).

pub mod depth;
pub mod lzf;
pub mod pcd;
pub mod ply;
pub mod xyz;

use std::path::Path;

use crate::error::{Error, Result};
use crate::io::limits::{InputKind, ReadLimits, read_bounded};
use crate::perception::camera::PinholeIntrinsics;
use crate::perception::cloud::PointCloud;

/// The file formats a cloud can be read from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CloudFormat {
    /// Point Cloud Library's PCD (ascii, binary, binary_compressed).
    Pcd,
    /// Stanford PLY (ascii, binary little / big endian).
    Ply,
    /// Whitespace-, comma- or semicolon-separated text, one point per line.
    Xyz,
    /// A 16-bit PNG depth image in millimetres.
    DepthPng,
}

impl CloudFormat {
    /// The format named by a file extension (`pcd`, `ply`, `xyz`/`txt`/`csv`/`pts`, `png`),
    /// case-insensitive.
    pub fn from_extension(path: &Path) -> Option<Self> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "pcd" => Some(Self::Pcd),
            "ply" => Some(Self::Ply),
            "xyz" | "txt" | "csv" | "pts" => Some(Self::Xyz),
            "png" => Some(Self::DepthPng),
            _ => None,
        }
    }

    /// The format recognised from the first bytes of a file: `ply` magic, PNG signature, a
    /// PCD header line, else text that starts like a number is XYZ.
    pub fn from_magic(bytes: &[u8]) -> Option<Self> {
        let head = &bytes[..bytes.len().min(64)];
        if head.starts_with(b"ply\n") || head.starts_with(b"ply\r\n") {
            Some(Self::Ply)
        } else if head.starts_with(b"\x89PNG\r\n\x1a\n") {
            Some(Self::DepthPng)
        } else if head.starts_with(b"# .PCD")
            || head.starts_with(b"VERSION")
            || head.starts_with(b"FIELDS")
        {
            Some(Self::Pcd)
        } else if head
            .iter()
            .find(|b| !b.is_ascii_whitespace())
            .is_some_and(|b| b.is_ascii_digit() || b"-+.#".contains(b))
        {
            Some(Self::Xyz)
        } else {
            None
        }
    }
}

/// Reads a cloud from bytes in the given format. Depth images use `intrinsics`.
pub fn read_bytes(
    bytes: &[u8],
    format: CloudFormat,
    intrinsics: &PinholeIntrinsics,
) -> Result<PointCloud> {
    match format {
        CloudFormat::Pcd => pcd::read(bytes),
        CloudFormat::Ply => ply::read(bytes),
        CloudFormat::Xyz => xyz::read(bytes),
        CloudFormat::DepthPng => depth::read_png(bytes, intrinsics),
    }
}

/// Reads a cloud file, its format taken from the first bytes (magic) or, failing that, the
/// extension. Depth images use `intrinsics` (e.g. [`PinholeIntrinsics::default`], a Kinect).
/// The file must be a regular file within the default [`ReadLimits`] (see
/// [`read_path_limited`]).
pub fn read_path(path: impl AsRef<Path>, intrinsics: &PinholeIntrinsics) -> Result<PointCloud> {
    read_path_limited(path, intrinsics, &ReadLimits::default())
}

/// [`read_path`] within `limits`: the cloud limit for the file (depth images too: the format
/// is known from the bytes only), the pixel budget for depth images.
pub fn read_path_limited(
    path: impl AsRef<Path>,
    intrinsics: &PinholeIntrinsics,
    limits: &ReadLimits,
) -> Result<PointCloud> {
    let path = path.as_ref();
    let bytes = read_bounded(path, InputKind::Cloud, limits.cloud)?;
    let format = CloudFormat::from_magic(&bytes)
        .or_else(|| CloudFormat::from_extension(path))
        .ok_or_else(|| {
            Error::format(
                "point cloud",
                path.display().to_string(),
                "neither its first bytes nor its extension name a known format \
                 (PCD, PLY, XYZ/CSV, 16-bit PNG depth)",
            )
        })?;
    let read = match format {
        CloudFormat::DepthPng => depth::read_png_limited(&bytes, intrinsics, limits.depth_pixels),
        other => read_bytes(&bytes, other, intrinsics),
    };
    read.map_err(|e| e.in_file(path))
}

/// A header value (count, size) checked against an upper bound derived from the bytes present.
pub(crate) fn checked_size(
    format: &'static str,
    what: &str,
    value: usize,
    available: usize,
) -> Result<usize> {
    if value > available {
        Err(Error::format(
            format,
            what.to_string(),
            format!("header claims {value} but the file holds at most {available}"),
        ))
    } else {
        Ok(value)
    }
}

/// The text lines of a file header (PCD, PLY), read one at a time from the start of the
/// bytes: each trimmed, numbered from 1, and the byte offset just past it known, so the
/// reader knows where the data starts.
pub(crate) struct HeaderLines<'a> {
    bytes: &'a [u8],
    /// Offset of the next line.
    pub pos: usize,
    /// Number of the last line returned.
    pub line_no: usize,
    format: &'static str,
}

impl<'a> HeaderLines<'a> {
    /// Lines of `bytes`, errors naming `format`.
    pub(crate) fn new(bytes: &'a [u8], format: &'static str) -> Self {
        Self {
            bytes,
            pos: 0,
            line_no: 0,
            format,
        }
    }

    /// `header line N`, for errors.
    pub(crate) fn origin(&self) -> String {
        format!("header line {}", self.line_no)
    }

    /// The next line, trimmed; `missing` says what the header lacks when the bytes end.
    pub(crate) fn next_line(&mut self, missing: &str) -> Result<&'a str> {
        if self.pos >= self.bytes.len() {
            return Err(Error::format(
                self.format,
                "header",
                format!("ends before {missing}"),
            ));
        }
        let rest = &self.bytes[self.pos..];
        let end = rest
            .iter()
            .position(|&b| b == b'\n')
            .map_or(rest.len(), |e| e);
        self.line_no += 1;
        let line = std::str::from_utf8(&rest[..end])
            .map_err(|_| Error::format(self.format, self.origin(), "not text"))?
            .trim();
        self.pos = (self.pos + end + 1).min(self.bytes.len());
        Ok(line)
    }
}
