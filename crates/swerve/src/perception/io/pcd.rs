//! PCD, the Point Cloud Library's format (v0.7): a text header (`FIELDS`, `SIZE`, `TYPE`,
//! `COUNT`, `WIDTH`, `HEIGHT`, `VIEWPOINT`, `POINTS`, `DATA`) then the points as `ascii`,
//! `binary` (row-major, packed) or `binary_compressed` (LZF of the column-major data, after
//! two little-endian `u32`: compressed and uncompressed sizes).
//!
//! Read: `x y z` (any numeric type), colour from `rgb` or `rgba` (4 bytes, B G R A, stored as
//! `F` or `U`), `label` (any integer type); other fields are skipped, with their `SIZE`,
//! `TYPE` and `COUNT` honoured. Organised clouds (`HEIGHT > 1`) stay organised, NaN included.
//! Written: `x y z` as `F 4`, then `rgba` (`U 4`) and `label` (`U 4`) when present.

use nalgebra::Vector3;

use super::HeaderLines;
use super::{checked_size, lzf};
use crate::error::{Error, Result};
use crate::perception::cloud::PointCloud;

const FMT: &str = "PCD";

/// How the points are stored after the header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PcdEncoding {
    /// One point per text line.
    Ascii,
    /// Packed little-endian rows.
    Binary,
    /// LZF-compressed columns.
    BinaryCompressed,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Float,
    Signed,
    Unsigned,
}

#[derive(Debug, Clone)]
struct Field {
    name: String,
    size: usize,
    kind: Kind,
    count: usize,
    /// Byte offset in a packed row.
    offset: usize,
}

impl Field {
    fn bytes(&self) -> usize {
        self.size * self.count
    }

    /// The first element of this field from its little-endian bytes.
    fn value(&self, b: &[u8]) -> f64 {
        match (self.kind, self.size) {
            (Kind::Float, 4) => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            (Kind::Float, _) => f64::from_le_bytes(b[..8].try_into().unwrap_or([0; 8])),
            (Kind::Unsigned, _) => self.bits(b) as f64,
            (Kind::Signed, _) => {
                let shift = 64 - 8 * self.size as u32;
                (((self.bits(b) << shift) as i64) >> shift) as f64
            }
        }
    }

    /// The first element's raw bits (zero-extended).
    fn bits(&self, b: &[u8]) -> u64 {
        let mut word = [0u8; 8];
        word[..self.size].copy_from_slice(&b[..self.size]);
        u64::from_le_bytes(word)
    }
}

struct Header {
    fields: Vec<Field>,
    width: usize,
    height: usize,
    points: usize,
    encoding: PcdEncoding,
    /// Byte offset of the data after the `DATA` line.
    data_start: usize,
}

/// Where the fields the cloud keeps are in a row.
struct Layout {
    xyz: [usize; 3],
    rgb: Option<usize>,
    label: Option<usize>,
}

/// Parses a PCD file.
pub fn read(bytes: &[u8]) -> Result<PointCloud> {
    let header = parse_header(bytes)?;
    let layout = layout(&header.fields)?;
    let data = &bytes[header.data_start..];
    let n = header.points;
    let mut sink = Sink {
        layout: &layout,
        points: Vec::new(),
        labels: Vec::new(),
        colors: Vec::new(),
    };
    let fields = &header.fields;
    match header.encoding {
        PcdEncoding::Ascii => {
            let text = std::str::from_utf8(data)
                .map_err(|e| Error::format(FMT, "ascii data", e.to_string()))?;
            // Each point needs at least two bytes per value (a digit and a separator).
            let values_per_point: usize = fields.iter().map(|f| f.count).sum();
            checked_size(
                FMT,
                "POINTS",
                n,
                text.len() / (2 * values_per_point).max(1) + 1,
            )?;
            sink.points.reserve(n);
            let mut lines = text
                .lines()
                .enumerate()
                .filter(|(_, l)| !l.trim().is_empty());
            let mut tokens: Vec<&str> = Vec::with_capacity(values_per_point);
            let mut parsed: Vec<(f64, u64)> = Vec::with_capacity(fields.len());
            for p in 0..n {
                let (line_no, line) = lines.next().ok_or_else(|| {
                    Error::format(FMT, "ascii data", format!("{n} points claimed, {p} found"))
                })?;
                tokens.clear();
                tokens.extend(line.split_ascii_whitespace());
                if tokens.len() != values_per_point {
                    return Err(Error::format(
                        FMT,
                        format!("data line {}", line_no + 1),
                        format!(
                            "{} values, the header needs {values_per_point}",
                            tokens.len()
                        ),
                    ));
                }
                parsed.clear();
                let mut t = 0;
                for f in fields {
                    parsed.push(parse_ascii(f, tokens[t]).ok_or_else(|| {
                        Error::format(
                            FMT,
                            format!("data line {}", line_no + 1),
                            format!(
                                "`{}` is not a {:?} value of field {}",
                                tokens[t], f.kind, f.name
                            ),
                        )
                    })?);
                    t += f.count;
                }
                sink.push(&|k| parsed[k].0, &|k| parsed[k].1);
            }
        }
        PcdEncoding::Binary => {
            let stride = row_bytes(fields);
            checked_size(FMT, "POINTS", n, data.len() / stride.max(1))?;
            sink.points.reserve(n);
            for row in data.chunks_exact(stride).take(n) {
                sink.push(&|k| fields[k].value(&row[fields[k].offset..]), &|k| {
                    fields[k].bits(&row[fields[k].offset..])
                });
            }
        }
        PcdEncoding::BinaryCompressed => {
            let sizes = data.get(..8).ok_or_else(|| {
                Error::format(FMT, "binary_compressed data", "missing the two size words")
            })?;
            let compressed = u32::from_le_bytes(sizes[..4].try_into().unwrap_or([0; 4])) as usize;
            let raw = u32::from_le_bytes(sizes[4..].try_into().unwrap_or([0; 4])) as usize;
            checked_size(FMT, "compressed size", compressed, data.len() - 8)?;
            let stride = row_bytes(fields);
            let needed = n.checked_mul(stride).ok_or_else(|| {
                Error::format(
                    FMT,
                    "POINTS",
                    format!("{n} points of {stride} bytes overflow"),
                )
            })?;
            if raw != needed {
                return Err(Error::format(
                    FMT,
                    "binary_compressed data",
                    format!(
                        "uncompressed size {raw}, but {n} points of {stride} bytes need {needed}"
                    ),
                ));
            }
            let columns = lzf::decompress(&data[8..8 + compressed], raw)?;
            sink.points.reserve(n);
            // Column-major: field k's values for all points start at n * offset_k.
            for i in 0..n {
                let at = |k: usize| {
                    let f = &fields[k];
                    n * f.offset + i * f.bytes()
                };
                sink.push(&|k| fields[k].value(&columns[at(k)..]), &|k| {
                    fields[k].bits(&columns[at(k)..])
                });
            }
        }
    }
    let Sink {
        points,
        labels,
        colors,
        ..
    } = sink;
    let cloud = if header.height > 1 {
        PointCloud::organised(points, header.width, header.height)?
    } else {
        PointCloud::new(points)
    };
    let cloud = if layout.label.is_some() {
        cloud.with_labels(labels)?
    } else {
        cloud
    };
    if layout.rgb.is_some() {
        cloud.with_colors(colors)
    } else {
        Ok(cloud)
    }
}

/// Collects the kept fields of each point.
struct Sink<'a> {
    layout: &'a Layout,
    points: Vec<Vector3<f64>>,
    labels: Vec<u32>,
    colors: Vec<[u8; 3]>,
}

impl Sink<'_> {
    /// Appends one point given its fields' values and raw bits by field index.
    fn push(&mut self, value: &dyn Fn(usize) -> f64, bits: &dyn Fn(usize) -> u64) {
        let [x, y, z] = self.layout.xyz;
        self.points.push(Vector3::new(value(x), value(y), value(z)));
        if let Some(k) = self.layout.rgb {
            let [b, g, r, _] = (bits(k) as u32).to_le_bytes();
            self.colors.push([r, g, b]);
        }
        if let Some(k) = self.layout.label {
            self.labels.push(bits(k) as u32);
        }
    }
}

/// A token as (value, raw bits of the 4-byte colour or the integer label).
fn parse_ascii(f: &Field, token: &str) -> Option<(f64, u64)> {
    match f.kind {
        Kind::Float => {
            if f.size == 4 {
                let v: f32 = token.parse().ok()?;
                Some((v as f64, v.to_bits() as u64))
            } else {
                let v: f64 = token.parse().ok()?;
                Some((v, v.to_bits()))
            }
        }
        Kind::Unsigned => {
            let v: u64 = token.parse().ok()?;
            Some((v as f64, v))
        }
        Kind::Signed => {
            let v: i64 = token.parse().ok()?;
            Some((v as f64, v as u64))
        }
    }
}

fn row_bytes(fields: &[Field]) -> usize {
    fields.iter().map(Field::bytes).sum()
}

fn layout(fields: &[Field]) -> Result<Layout> {
    let find = |name: &str| fields.iter().position(|f| f.name == name);
    let mut xyz = [0; 3];
    for (slot, name) in xyz.iter_mut().zip(["x", "y", "z"]) {
        *slot =
            find(name).ok_or_else(|| Error::format(FMT, "FIELDS", format!("no `{name}` field")))?;
    }
    let rgb = find("rgb").or_else(|| find("rgba"));
    if let Some(k) = rgb
        && fields[k].size != 4
    {
        return Err(Error::format(
            FMT,
            "SIZE",
            "a colour field must have 4 bytes",
        ));
    }
    let label = find("label");
    if let Some(k) = label
        && fields[k].kind == Kind::Float
    {
        return Err(Error::format(
            FMT,
            "TYPE",
            "the label field must be an integer",
        ));
    }
    Ok(Layout { xyz, rgb, label })
}

fn parse_header(bytes: &[u8]) -> Result<Header> {
    let mut names: Vec<String> = Vec::new();
    let mut sizes: Vec<usize> = Vec::new();
    let mut kinds: Vec<Kind> = Vec::new();
    let mut counts: Option<Vec<usize>> = None;
    let (mut width, mut height, mut points) = (None, None, None);
    let mut lines = HeaderLines::new(bytes, FMT);
    loop {
        let line = lines.next_line("its DATA line")?;
        let (pos, line_no) = (lines.pos, lines.line_no);
        let origin = || format!("header line {line_no}");
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let mut words = line.split_ascii_whitespace();
        let key = words.next().unwrap_or_default().to_ascii_uppercase();
        let rest: Vec<&str> = words.collect();
        let numbers = |what: &str| -> Result<Vec<usize>> {
            rest.iter()
                .map(|w| {
                    w.parse::<usize>().map_err(|_| {
                        Error::format(FMT, origin(), format!("{what} `{w}` is not a count"))
                    })
                })
                .collect()
        };
        let single = |what: &str| -> Result<usize> {
            match numbers(what)?.as_slice() {
                [v] => Ok(*v),
                _ => Err(Error::format(
                    FMT,
                    origin(),
                    format!("{what} needs one value"),
                )),
            }
        };
        match key.as_str() {
            "VERSION" | "VIEWPOINT" => {}
            "FIELDS" | "COLUMNS" => names = rest.iter().map(|s| s.to_string()).collect(),
            "SIZE" => sizes = numbers("SIZE")?,
            "TYPE" => {
                kinds = rest
                    .iter()
                    .map(|t| match *t {
                        "F" => Ok(Kind::Float),
                        "I" => Ok(Kind::Signed),
                        "U" => Ok(Kind::Unsigned),
                        other => Err(Error::format(FMT, origin(), format!("TYPE `{other}`"))),
                    })
                    .collect::<Result<_>>()?
            }
            "COUNT" => counts = Some(numbers("COUNT")?),
            "WIDTH" => width = Some(single("WIDTH")?),
            "HEIGHT" => height = Some(single("HEIGHT")?),
            "POINTS" => points = Some(single("POINTS")?),
            "DATA" => {
                let encoding = match rest.first().copied() {
                    Some("ascii") => PcdEncoding::Ascii,
                    Some("binary") => PcdEncoding::Binary,
                    Some("binary_compressed") => PcdEncoding::BinaryCompressed,
                    other => {
                        return Err(Error::format(
                            FMT,
                            origin(),
                            format!("DATA `{}`", other.unwrap_or("")),
                        ));
                    }
                };
                let counts = counts.unwrap_or_else(|| vec![1; names.len()]);
                let fields = build_fields(names, sizes, kinds, counts)?;
                let width = width.ok_or_else(|| Error::format(FMT, "header", "no WIDTH line"))?;
                let height = height.unwrap_or(1);
                let from_size = width.checked_mul(height).ok_or_else(|| {
                    Error::format(FMT, "header", format!("{width} x {height} overflows"))
                })?;
                let points = points.unwrap_or(from_size);
                if points != from_size {
                    return Err(Error::format(
                        FMT,
                        "header",
                        format!("POINTS {points} differs from WIDTH x HEIGHT = {from_size}"),
                    ));
                }
                return Ok(Header {
                    fields,
                    width,
                    height,
                    points,
                    encoding,
                    data_start: pos,
                });
            }
            other => {
                return Err(Error::format(
                    FMT,
                    origin(),
                    format!("unknown key `{other}`"),
                ));
            }
        }
    }
}

fn build_fields(
    names: Vec<String>,
    sizes: Vec<usize>,
    kinds: Vec<Kind>,
    counts: Vec<usize>,
) -> Result<Vec<Field>> {
    let n = names.len();
    if n == 0 || sizes.len() != n || kinds.len() != n || counts.len() != n {
        return Err(Error::format(
            FMT,
            "header",
            format!(
                "FIELDS ({n}), SIZE ({}), TYPE ({}) and COUNT ({}) must list the same number of fields",
                sizes.len(),
                kinds.len(),
                counts.len()
            ),
        ));
    }
    let mut offset = 0usize;
    let mut fields = Vec::with_capacity(n);
    for (((name, size), kind), count) in names.into_iter().zip(sizes).zip(kinds).zip(counts) {
        let valid = match kind {
            Kind::Float => size == 4 || size == 8,
            _ => matches!(size, 1 | 2 | 4 | 8),
        };
        if !valid || count == 0 || count > 1 << 16 {
            return Err(Error::format(
                FMT,
                "header",
                format!("field {name}: SIZE {size}, TYPE {kind:?}, COUNT {count} is not supported"),
            ));
        }
        fields.push(Field {
            name,
            size,
            kind,
            count,
            offset,
        });
        offset += size * count;
    }
    Ok(fields)
}

/// Writes a cloud as PCD v0.7 in the given encoding (coordinates rounded to `f32`).
pub fn write(cloud: &PointCloud, encoding: PcdEncoding) -> Vec<u8> {
    let mut names = vec!["x", "y", "z"];
    if cloud.colors().is_some() {
        names.push("rgba");
    }
    if cloud.labels().is_some() {
        names.push("label");
    }
    let k = names.len();
    let types: Vec<&str> = (0..k).map(|i| if i < 3 { "F" } else { "U" }).collect();
    let encoding_name = match encoding {
        PcdEncoding::Ascii => "ascii",
        PcdEncoding::Binary => "binary",
        PcdEncoding::BinaryCompressed => "binary_compressed",
    };
    let mut out = format!(
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS {}\nSIZE {}\nTYPE {}\n\
         COUNT {}\nWIDTH {}\nHEIGHT {}\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {}\nDATA {encoding_name}\n",
        names.join(" "),
        vec!["4"; k].join(" "),
        types.join(" "),
        vec!["1"; k].join(" "),
        cloud.width(),
        cloud.height(),
        cloud.len(),
    )
    .into_bytes();
    // The 4-byte words of point i, in field order.
    let word = |i: usize, f: usize| -> u32 {
        match f {
            0..=2 => (cloud.points()[i][f] as f32).to_bits(),
            3 if cloud.colors().is_some() => {
                let [r, g, b] = cloud.colors().map_or([0; 3], |c| c[i]);
                u32::from_le_bytes([b, g, r, 255])
            }
            _ => cloud.labels().map_or(0, |l| l[i]),
        }
    };
    let n = cloud.len();
    match encoding {
        PcdEncoding::Ascii => {
            let mut text = String::new();
            for i in 0..n {
                let p = cloud.points()[i];
                text.push_str(&format!("{} {} {}", p.x as f32, p.y as f32, p.z as f32));
                for f in 3..k {
                    text.push_str(&format!(" {}", word(i, f)));
                }
                text.push('\n');
            }
            out.extend_from_slice(text.as_bytes());
        }
        PcdEncoding::Binary => {
            out.reserve(n * 4 * k);
            for i in 0..n {
                for f in 0..k {
                    out.extend_from_slice(&word(i, f).to_le_bytes());
                }
            }
        }
        PcdEncoding::BinaryCompressed => {
            let mut columns = Vec::with_capacity(n * 4 * k);
            for f in 0..k {
                for i in 0..n {
                    columns.extend_from_slice(&word(i, f).to_le_bytes());
                }
            }
            let packed = lzf::compress(&columns);
            out.extend_from_slice(&(packed.len() as u32).to_le_bytes());
            out.extend_from_slice(&(columns.len() as u32).to_le_bytes());
            out.extend_from_slice(&packed);
        }
    }
    out
}
