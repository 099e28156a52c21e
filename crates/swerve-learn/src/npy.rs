//! NumPy `.npy` columns (format version 1.0): the sweep dataset's on-disk form.
//!
//! One file per column, one-dimensional, little-endian: `np.load`, `polars` (via NumPy) and
//! DuckDB's NumPy reader open them directly. Writing streams values (the length is known up
//! front, it goes in the header); reading checks that the file really holds what its header
//! claims before allocating.

use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Write};
use std::path::{Path, PathBuf};

use swerve::io::TempPath;
use swerve::{Error, Result};

const MAGIC: &[u8; 6] = b"\x93NUMPY";
/// Header alignment required by the format (magic + version + length + dict).
const ALIGN: usize = 64;

/// The element type of a column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dtype {
    /// `<f8`, IEEE double.
    F64,
    /// `<u4`, unsigned 32-bit integer.
    U32,
}

impl Dtype {
    fn descr(self) -> &'static str {
        match self {
            Dtype::F64 => "<f8",
            Dtype::U32 => "<u4",
        }
    }

    fn size(self) -> usize {
        match self {
            Dtype::F64 => 8,
            Dtype::U32 => 4,
        }
    }
}

fn header(dtype: Dtype, len: u64) -> Vec<u8> {
    let dict = format!(
        "{{'descr': '{}', 'fortran_order': False, 'shape': ({len},), }}",
        dtype.descr()
    );
    // magic (6) + version (2) + header length (2) + dict + padding + '\n'
    let unpadded = 10 + dict.len() + 1;
    let padding = (ALIGN - unpadded % ALIGN) % ALIGN;
    let mut out = Vec::with_capacity(unpadded + padding);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&[1, 0]);
    let dict_len = (dict.len() + padding + 1) as u16;
    out.extend_from_slice(&dict_len.to_le_bytes());
    out.extend_from_slice(dict.as_bytes());
    out.extend(std::iter::repeat_n(b' ', padding));
    out.push(b'\n');
    out
}

/// A column being written: exactly `len` values must be pushed before [`NpyWriter::finish`],
/// which renames the complete file into place (until then it is a hidden temporary, removed
/// if the writer is dropped: see `swerve::io::atomic`).
pub struct NpyWriter {
    path: PathBuf,
    out: BufWriter<File>,
    temp: TempPath,
    dtype: Dtype,
    remaining: u64,
}

impl NpyWriter {
    /// Creates `path` for a column of `len` values of `dtype`.
    pub fn create(path: &Path, dtype: Dtype, len: u64) -> Result<Self> {
        let temp = TempPath::new(path)?;
        let file = File::create(temp.path()).map_err(|e| Error::io(path, e))?;
        let mut out = BufWriter::new(file);
        out.write_all(&header(dtype, len))
            .map_err(|e| Error::io(path, e))?;
        Ok(Self {
            path: path.to_path_buf(),
            out,
            temp,
            dtype,
            remaining: len,
        })
    }

    fn take_one(&mut self, dtype: Dtype) -> Result<()> {
        if dtype != self.dtype {
            return Err(Error::invalid(
                "npy column",
                format!(
                    "{} holds {:?}, not {dtype:?}",
                    self.path.display(),
                    self.dtype
                ),
            ));
        }
        if self.remaining == 0 {
            return Err(Error::invalid(
                "npy column",
                format!(
                    "{}: more values than its header declares",
                    self.path.display()
                ),
            ));
        }
        self.remaining -= 1;
        Ok(())
    }

    /// Appends one `f64`.
    pub fn push_f64(&mut self, v: f64) -> Result<()> {
        self.take_one(Dtype::F64)?;
        self.out
            .write_all(&v.to_le_bytes())
            .map_err(|e| Error::io(&self.path, e))
    }

    /// Appends one `u32`.
    pub fn push_u32(&mut self, v: u32) -> Result<()> {
        self.take_one(Dtype::U32)?;
        self.out
            .write_all(&v.to_le_bytes())
            .map_err(|e| Error::io(&self.path, e))
    }

    /// Flushes the column; fails if fewer values than declared were pushed.
    pub fn finish(mut self) -> Result<()> {
        if self.remaining != 0 {
            return Err(Error::invalid(
                "npy column",
                format!(
                    "{}: {} values missing at the end",
                    self.path.display(),
                    self.remaining
                ),
            ));
        }
        self.out.flush().map_err(|e| Error::io(&self.path, e))?;
        drop(self.out);
        self.temp.commit()
    }
}

fn parse_header(path: &Path, dict: &str) -> Result<(Dtype, u64)> {
    let bad = |why: &str| Error::format("npy", path.display().to_string(), why.to_string());
    let dtype = if dict.contains("'descr': '<f8'") {
        Dtype::F64
    } else if dict.contains("'descr': '<u4'") {
        Dtype::U32
    } else {
        return Err(bad("unsupported dtype (expected '<f8' or '<u4')"));
    };
    if !dict.contains("'fortran_order': False") {
        return Err(bad("fortran_order must be False"));
    }
    let shape = dict
        .split("'shape': (")
        .nth(1)
        .and_then(|s| s.split(',').next())
        .ok_or_else(|| bad("no one-dimensional 'shape' in the header"))?;
    let len = shape
        .trim()
        .parse::<u64>()
        .map_err(|_| bad("the shape is not a one-dimensional length"))?;
    Ok((dtype, len))
}

/// Reads a whole one-dimensional column, converting `u32` to `f64`.
pub fn read_f64_column(path: &Path) -> Result<Vec<f64>> {
    let bad = |why: String| Error::format("npy", path.display().to_string(), why);
    let file = File::open(path).map_err(|e| Error::io(path, e))?;
    let file_len = file.metadata().map_err(|e| Error::io(path, e))?.len();
    let mut input = BufReader::new(file);
    let mut prefix = [0u8; 10];
    input
        .read_exact(&mut prefix)
        .map_err(|_| bad("shorter than an npy header".into()))?;
    if &prefix[..6] != MAGIC || prefix[6] != 1 {
        return Err(bad("not an npy version 1 file".into()));
    }
    let dict_len = u16::from_le_bytes([prefix[8], prefix[9]]) as usize;
    let mut dict = vec![0u8; dict_len];
    input
        .read_exact(&mut dict)
        .map_err(|_| bad("truncated header".into()))?;
    let dict = String::from_utf8(dict).map_err(|_| bad("header is not text".into()))?;
    let (dtype, len) = parse_header(path, &dict)?;
    let data_len = file_len - 10 - dict_len as u64;
    if len.checked_mul(dtype.size() as u64) != Some(data_len) {
        return Err(bad(format!(
            "header declares {len} values but the file holds {data_len} data bytes"
        )));
    }
    let mut values = Vec::with_capacity(len as usize);
    let mut buf = [0u8; 8];
    for _ in 0..len {
        let v = match dtype {
            Dtype::F64 => {
                input.read_exact(&mut buf).map_err(|e| Error::io(path, e))?;
                f64::from_le_bytes(buf)
            }
            Dtype::U32 => {
                input
                    .read_exact(&mut buf[..4])
                    .map_err(|e| Error::io(path, e))?;
                u32::from_le_bytes([buf[0], buf[1], buf[2], buf[3]]) as f64
            }
        };
        values.push(v);
    }
    Ok(values)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_is_aligned_and_round_trips() {
        for len in [0u64, 7, 123_456_789] {
            let h = header(Dtype::F64, len);
            assert_eq!(h.len() % ALIGN, 0);
            assert_eq!(*h.last().unwrap(), b'\n');
        }
        let dir = std::env::temp_dir().join(format!("swerve-npy-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("c.npy");
        let mut w = NpyWriter::create(&path, Dtype::U32, 3).unwrap();
        for v in [1, 2, 4_000_000_000] {
            w.push_u32(v).unwrap();
        }
        assert!(w.push_u32(5).is_err());
        w.finish().unwrap();
        assert_eq!(read_f64_column(&path).unwrap(), vec![1.0, 2.0, 4e9]);
        // a truncated file is rejected, not read short
        let bytes = std::fs::read(&path).unwrap();
        std::fs::write(&path, &bytes[..bytes.len() - 1]).unwrap();
        assert!(read_f64_column(&path).is_err());
        // a header claiming an absurd length is rejected before allocating
        let mut huge = header(Dtype::F64, u64::MAX / 16);
        huge.extend_from_slice(&[0; 8]);
        std::fs::write(&path, &huge).unwrap();
        assert!(read_f64_column(&path).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
