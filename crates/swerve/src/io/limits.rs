//! Bounded reads: every input file is read with a size limit for its kind, and only if it is
//! a regular file.
//!
//! Not from the paper: a runtime that never panics on user input must also not be made to
//! allocate without bound by it. A path that names `/dev/zero`, a FIFO or a multi-gigabyte
//! file is refused before any byte is read (its metadata), and a file that grows while it is
//! read is cut at the limit and refused. The limits are generous for real data (the largest
//! real scan in `data/` is a 640 x 480 organised cloud of a few MB) and can be raised
//! ([`ReadLimits`], `swerve --input-limit KIND=SIZE`). Depth images also have a pixel budget,
//! checked on the PNG header before the image is decoded (the decoded cloud takes 24 bytes a
//! pixel: a 20000 x 20000 header would ask for 9.6 GB).

use std::fmt;
use std::io::Read;
use std::path::Path;

use crate::error::{Error, Result};

/// The kinds of input files, each with its own limit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum InputKind {
    /// A scene file (TOML or JSON).
    Scene,
    /// A demonstration CSV.
    Demonstration,
    /// A point cloud (PCD, PLY, XYZ/CSV).
    Cloud,
    /// A 16-bit depth PNG.
    Depth,
    /// A model file of the regressor chain.
    Model,
}

impl InputKind {
    /// Every kind, in the order of [`InputKind::name`]'s list.
    pub const ALL: [InputKind; 5] = [
        InputKind::Scene,
        InputKind::Demonstration,
        InputKind::Cloud,
        InputKind::Depth,
        InputKind::Model,
    ];

    /// The kind's name (`scene`, `demonstration`, `cloud`, `depth`, `model`).
    pub fn name(self) -> &'static str {
        match self {
            InputKind::Scene => "scene",
            InputKind::Demonstration => "demonstration",
            InputKind::Cloud => "cloud",
            InputKind::Depth => "depth",
            InputKind::Model => "model",
        }
    }

    /// The kind named `name` (see [`InputKind::name`]).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }
}

impl fmt::Display for InputKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A mebibyte.
const MIB: u64 = 1 << 20;

/// The size limits of the input files, per kind, and the pixel budget of depth images.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub struct ReadLimits {
    /// Scene files (default 8 MiB).
    pub scene: u64,
    /// Demonstration CSVs (default 64 MiB, about a million rows of `t,x,y,z`).
    pub demonstration: u64,
    /// Point clouds (default 512 MiB: a 640 x 480 organised PCD is about 10 MB).
    pub cloud: u64,
    /// Depth PNGs (default 64 MiB).
    pub depth: u64,
    /// Model files (default 16 MiB; the shipped model is about 100 kB).
    pub model: u64,
    /// Pixels of a depth image (default 2^24, 16.8 megapixels: a 4096 x 4096 image).
    pub depth_pixels: u64,
}

impl Default for ReadLimits {
    fn default() -> Self {
        Self {
            scene: 8 * MIB,
            demonstration: 64 * MIB,
            cloud: 512 * MIB,
            depth: 64 * MIB,
            model: 16 * MIB,
            depth_pixels: 1 << 24,
        }
    }
}

impl ReadLimits {
    /// The size limit (bytes) of `kind`.
    pub fn bytes(&self, kind: InputKind) -> u64 {
        match kind {
            InputKind::Scene => self.scene,
            InputKind::Demonstration => self.demonstration,
            InputKind::Cloud => self.cloud,
            InputKind::Depth => self.depth,
            InputKind::Model => self.model,
        }
    }

    /// Sets the size limit (bytes) of `kind`.
    pub fn set_bytes(&mut self, kind: InputKind, bytes: u64) {
        match kind {
            InputKind::Scene => self.scene = bytes,
            InputKind::Demonstration => self.demonstration = bytes,
            InputKind::Cloud => self.cloud = bytes,
            InputKind::Depth => self.depth = bytes,
            InputKind::Model => self.model = bytes,
        }
    }

    /// Applies a setting `KIND=SIZE` (`cloud=2G`, `scene=64M`, `depth-pixels=50M`, ...; sizes
    /// in bytes with an optional `K`, `M` or `G` suffix, powers of 1024).
    pub fn apply(&mut self, setting: &str) -> Result<()> {
        let kinds = || {
            let mut names: Vec<&str> = InputKind::ALL.iter().map(|k| k.name()).collect();
            names.push("depth-pixels");
            names.join(", ")
        };
        let (kind, size) = setting.split_once('=').ok_or_else(|| {
            Error::invalid(
                "input limit",
                format!(
                    "expected KIND=SIZE (e.g. cloud=2G) with KIND one of {}",
                    kinds()
                ),
            )
        })?;
        let value =
            parse_size(size).map_err(|why| Error::invalid(format!("input limit {kind}"), why))?;
        match (kind, InputKind::from_name(kind)) {
            ("depth-pixels", _) => self.depth_pixels = value,
            (_, Some(k)) => self.set_bytes(k, value),
            (other, None) => {
                return Err(Error::invalid(
                    "input limit",
                    format!(
                        "unknown kind `{}` (one of {})",
                        crate::error::excerpt(other, 40),
                        kinds()
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// Parses `123`, `64K`, `16M`, `2G` (powers of 1024; `KiB`, `MB`, ... spellings accepted).
fn parse_size(text: &str) -> std::result::Result<u64, String> {
    let t = text.trim();
    let digits = t.find(|c: char| !c.is_ascii_digit()).unwrap_or(t.len());
    let (number, unit) = t.split_at(digits);
    let shift = match unit.trim().to_ascii_lowercase().as_str() {
        "" | "b" => 0,
        "k" | "kb" | "kib" => 10,
        "m" | "mb" | "mib" => 20,
        "g" | "gb" | "gib" => 30,
        "t" | "tb" | "tib" => 40,
        _ => {
            return Err(format!(
                "`{}` is not a size (e.g. 512M or 2G)",
                crate::error::excerpt(t, 40)
            ));
        }
    };
    number
        .parse::<u64>()
        .ok()
        .and_then(|n| n.checked_mul(1 << shift))
        .ok_or_else(|| {
            format!(
                "`{}` is not a size (e.g. 512M or 2G)",
                crate::error::excerpt(t, 40)
            )
        })
}

/// A byte count for messages: `16 MiB`, `3.2 GiB`, `512 bytes`.
pub fn human_size(bytes: u64) -> String {
    let units = [
        (1u64 << 40, "TiB"),
        (1 << 30, "GiB"),
        (1 << 20, "MiB"),
        (1 << 10, "KiB"),
    ];
    for (size, name) in units {
        if bytes >= size {
            let v = bytes as f64 / size as f64;
            return if bytes.is_multiple_of(size) {
                format!("{} {name}", bytes / size)
            } else {
                format!("{v:.1} {name}")
            };
        }
    }
    format!("{bytes} bytes")
}

/// The error for a file over its kind's limit.
fn too_large(path: &Path, kind: InputKind, size: Option<u64>, limit: u64) -> Error {
    let size = size.map_or_else(
        || "larger".to_string(),
        |s| format!("{}, more", human_size(s)),
    );
    Error::invalid(
        format!("{kind} file {}", path.display()),
        format!(
            "is {size} than the limit of {} for {kind} files (raise it with `--input-limit \
             {kind}=SIZE`, or `ReadLimits` in the library)",
            human_size(limit)
        ),
    )
}

/// Checks that `path` is a regular file no larger than `limit`, before anything is read:
/// devices (`/dev/zero`), FIFOs, sockets and folders are refused.
pub fn check_file(path: &Path, kind: InputKind, limit: u64) -> Result<u64> {
    let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
    let ft = meta.file_type();
    if !ft.is_file() {
        let what = if ft.is_dir() {
            "a folder".to_string()
        } else {
            special_file_kind(&meta)
        };
        return Err(Error::invalid(
            format!("{kind} file {}", path.display()),
            format!("is {what}, not a regular file"),
        ));
    }
    if meta.len() > limit {
        return Err(too_large(path, kind, Some(meta.len()), limit));
    }
    Ok(meta.len())
}

#[cfg(unix)]
fn special_file_kind(meta: &std::fs::Metadata) -> String {
    use std::os::unix::fs::FileTypeExt;
    let ft = meta.file_type();
    if ft.is_char_device() {
        "a character device".into()
    } else if ft.is_block_device() {
        "a block device".into()
    } else if ft.is_fifo() {
        "a FIFO (named pipe)".into()
    } else if ft.is_socket() {
        "a socket".into()
    } else {
        "a special file".into()
    }
}

#[cfg(not(unix))]
fn special_file_kind(_meta: &std::fs::Metadata) -> String {
    "a special file".into()
}

/// Reads a whole input file of `kind`, refusing non-regular files and files over `limit`
/// bytes (also when the file grows while it is read).
pub fn read_bounded(path: impl AsRef<Path>, kind: InputKind, limit: u64) -> Result<Vec<u8>> {
    let path = path.as_ref();
    let size = check_file(path, kind, limit)?;
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    // Checked again on the open file: the path may have been replaced in between.
    let meta = file.metadata().map_err(|e| Error::io(path, e))?;
    if !meta.is_file() {
        return Err(Error::invalid(
            format!("{kind} file {}", path.display()),
            "is not a regular file",
        ));
    }
    let mut bytes = Vec::with_capacity(size.min(limit) as usize);
    file.take(limit.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(|e| Error::io(path, e))?;
    if bytes.len() as u64 > limit {
        return Err(too_large(path, kind, None, limit));
    }
    Ok(bytes)
}

/// [`read_bounded`] for text files: the bytes must be UTF-8.
pub fn read_bounded_string(path: impl AsRef<Path>, kind: InputKind, limit: u64) -> Result<String> {
    let path = path.as_ref();
    let bytes = read_bounded(path, kind, limit)?;
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        Error::format(
            "text",
            format!("{kind} file {}", path.display()),
            format!("is not UTF-8 text (byte {at})"),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_and_print() {
        assert_eq!(parse_size("123"), Ok(123));
        assert_eq!(parse_size("64K"), Ok(64 << 10));
        assert_eq!(parse_size("16MiB"), Ok(16 << 20));
        assert_eq!(parse_size("2g"), Ok(2 << 30));
        assert!(parse_size("-1").is_err());
        assert!(parse_size("1.5G").is_err());
        assert!(parse_size("99999999999999T").is_err());
        assert_eq!(human_size(16 << 20), "16 MiB");
        assert_eq!(human_size(3 << 29), "1.5 GiB");
        assert_eq!(human_size(512), "512 bytes");
    }

    #[test]
    fn settings_name_the_kind() {
        let mut l = ReadLimits::default();
        l.apply("cloud=2G").unwrap();
        l.apply("depth-pixels=100M").unwrap();
        assert_eq!(l.bytes(InputKind::Cloud), 2 << 30);
        assert_eq!(l.depth_pixels, 100 << 20);
        let e = l.apply("clouds=1G").unwrap_err().to_string();
        assert!(e.contains("clouds") && e.contains("cloud, depth"), "{e}");
        let e = l.apply("scene").unwrap_err().to_string();
        assert!(e.contains("KIND=SIZE"), "{e}");
        let e = l.apply("scene=lots").unwrap_err().to_string();
        assert!(e.contains("input limit scene") && e.contains("lots"), "{e}");
    }

    #[test]
    fn a_file_over_its_limit_is_refused_with_the_limit_in_the_error() {
        let dir = std::env::temp_dir().join(format!("swerve-limits-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("scene.json");
        std::fs::write(&path, vec![b' '; 3000]).unwrap();
        assert_eq!(
            read_bounded(&path, InputKind::Scene, 3000).unwrap().len(),
            3000
        );
        let e = read_bounded(&path, InputKind::Scene, 2048).unwrap_err();
        assert!(matches!(e, Error::InvalidInput { .. }), "{e}");
        let text = e.to_string();
        assert!(
            text.contains("2 KiB") && text.contains("scene=SIZE"),
            "{text}"
        );
        let e = read_bounded(&dir, InputKind::Cloud, 1 << 20).unwrap_err();
        assert!(e.to_string().contains("a folder"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[cfg(unix)]
    #[test]
    fn devices_are_refused_before_any_read() {
        for kind in InputKind::ALL {
            let e = read_bounded("/dev/zero", kind, u64::MAX).unwrap_err();
            assert!(matches!(e, Error::InvalidInput { .. }), "{e}");
            let text = e.to_string();
            assert!(
                text.contains("/dev/zero") && text.contains("character device"),
                "{text}"
            );
        }
    }
}
