//! PLY (Turk's polygon file format): a text header (`format`, `element`, `property`,
//! `end_header`) then the elements in `ascii`, `binary_little_endian` or `binary_big_endian`.
//!
//! Read: the `vertex` element's `x y z` (any scalar type), `red green blue` (integers 0-255,
//! or floats in [0, 1]) and `label` (any scalar type); other vertex properties and other
//! elements (faces, ...) are parsed and skipped, lists included. Written: `float x y z`, then
//! `uchar red green blue` and `uint label` when present.

use nalgebra::Vector3;

use super::HeaderLines;
use super::checked_size;
use crate::error::{Error, Result};
use crate::perception::cloud::PointCloud;

const FMT: &str = "PLY";

/// How the elements are stored after the header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlyEncoding {
    /// Text, one element per line.
    Ascii,
    /// Little-endian binary.
    BinaryLittleEndian,
    /// Big-endian binary.
    BinaryBigEndian,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(name: &str) -> Option<Self> {
        Some(match name {
            "char" | "int8" => Self::I8,
            "uchar" | "uint8" => Self::U8,
            "short" | "int16" => Self::I16,
            "ushort" | "uint16" => Self::U16,
            "int" | "int32" => Self::I32,
            "uint" | "uint32" => Self::U32,
            "float" | "float32" => Self::F32,
            "double" | "float64" => Self::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Self::I8 | Self::U8 => 1,
            Self::I16 | Self::U16 => 2,
            Self::I32 | Self::U32 | Self::F32 => 4,
            Self::F64 => 8,
        }
    }

    fn is_float(self) -> bool {
        matches!(self, Self::F32 | Self::F64)
    }

    /// Decodes one value from exactly `self.size()` bytes.
    fn decode(self, b: &[u8], big_endian: bool) -> f64 {
        let mut w = [0u8; 8];
        let n = self.size();
        w[..n].copy_from_slice(&b[..n]);
        if big_endian {
            w[..n].reverse();
        }
        match self {
            Self::I8 => w[0] as i8 as f64,
            Self::U8 => w[0] as f64,
            Self::I16 => i16::from_le_bytes([w[0], w[1]]) as f64,
            Self::U16 => u16::from_le_bytes([w[0], w[1]]) as f64,
            Self::I32 => i32::from_le_bytes([w[0], w[1], w[2], w[3]]) as f64,
            Self::U32 => u32::from_le_bytes([w[0], w[1], w[2], w[3]]) as f64,
            Self::F32 => f32::from_le_bytes([w[0], w[1], w[2], w[3]]) as f64,
            Self::F64 => f64::from_le_bytes(w),
        }
    }
}

#[derive(Debug, Clone)]
struct Property {
    name: String,
    /// `Some(count type)` for a list property.
    list: Option<Scalar>,
    scalar: Scalar,
}

#[derive(Debug, Clone)]
struct Element {
    name: String,
    count: usize,
    properties: Vec<Property>,
}

/// Reads values one by one from the data section.
enum Values<'a> {
    Text {
        words: std::str::SplitAsciiWhitespace<'a>,
        len: usize,
    },
    Binary {
        data: &'a [u8],
        pos: usize,
        big_endian: bool,
    },
}

impl Values<'_> {
    fn next(&mut self, s: Scalar) -> Result<f64> {
        match self {
            Values::Text { words, .. } => {
                let w = words
                    .next()
                    .ok_or_else(|| Error::format(FMT, "ascii data", "ends early"))?;
                // A float32 is parsed as one, so text and binary files read the same values.
                let parsed = if s == Scalar::F32 {
                    w.parse::<f32>().ok().map(f64::from)
                } else {
                    w.parse::<f64>().ok()
                };
                parsed
                    .filter(|v| s.is_float() || v.fract() == 0.0)
                    .ok_or_else(|| {
                        Error::format(FMT, "ascii data", format!("`{w}` is not a {s:?}"))
                    })
            }
            Values::Binary {
                data,
                pos,
                big_endian,
            } => {
                let b = data.get(*pos..*pos + s.size()).ok_or_else(|| {
                    Error::format(FMT, format!("byte {pos} of the data"), "ends early")
                })?;
                *pos += s.size();
                Ok(s.decode(b, *big_endian))
            }
        }
    }

    /// An upper bound on the values left: the bytes left (binary) or the text's length.
    fn remaining(&self) -> usize {
        match self {
            Values::Text { len, .. } => *len,
            Values::Binary { data, pos, .. } => data.len() - *pos,
        }
    }
}

/// Parses a PLY file; the cloud is the `vertex` element.
pub fn read(bytes: &[u8]) -> Result<PointCloud> {
    let (encoding, elements, data_start) = parse_header(bytes)?;
    let data = &bytes[data_start..];
    let mut values = match encoding {
        PlyEncoding::Ascii => Values::Text {
            words: std::str::from_utf8(data)
                .map_err(|e| Error::format(FMT, "ascii data", e.to_string()))?
                .split_ascii_whitespace(),
            len: data.len(),
        },
        _ => Values::Binary {
            data,
            pos: 0,
            big_endian: encoding == PlyEncoding::BinaryBigEndian,
        },
    };
    for element in &elements {
        // Every element takes at least one byte (binary) or two characters (text) per property.
        let per_item = element.properties.len().max(1);
        let bound = match values {
            Values::Text { len, .. } => len / (2 * per_item) + 1,
            Values::Binary { .. } => values.remaining() / per_item,
        };
        checked_size(
            FMT,
            &format!("element {} count", element.name),
            element.count,
            bound,
        )?;
        if element.name == "vertex" {
            return read_vertices(element, &mut values);
        }
        for _ in 0..element.count {
            for p in &element.properties {
                skip_property(p, &mut values)?;
            }
        }
    }
    Err(Error::format(FMT, "header", "no `vertex` element"))
}

fn skip_property(p: &Property, values: &mut Values) -> Result<()> {
    match p.list {
        None => values.next(p.scalar).map(|_| ()),
        Some(count_type) => {
            let n = list_len(values.next(count_type)?, values.remaining())?;
            for _ in 0..n {
                values.next(p.scalar)?;
            }
            Ok(())
        }
    }
}

fn list_len(value: f64, remaining: usize) -> Result<usize> {
    if value < 0.0 || value > remaining as f64 {
        Err(Error::format(
            FMT,
            "list",
            format!("length {value} exceeds the data"),
        ))
    } else {
        Ok(value as usize)
    }
}

fn read_vertices(element: &Element, values: &mut Values) -> Result<PointCloud> {
    let find = |names: &[&str]| {
        element
            .properties
            .iter()
            .position(|p| p.list.is_none() && names.contains(&p.name.as_str()))
    };
    let mut xyz = [0; 3];
    for (slot, name) in xyz.iter_mut().zip(["x", "y", "z"]) {
        *slot = find(&[name])
            .ok_or_else(|| Error::format(FMT, "vertex element", format!("no `{name}` property")))?;
    }
    let rgb = match (
        find(&["red", "r", "diffuse_red"]),
        find(&["green", "g", "diffuse_green"]),
        find(&["blue", "b", "diffuse_blue"]),
    ) {
        (Some(r), Some(g), Some(b)) => Some([r, g, b]),
        _ => None,
    };
    let label = find(&["label"]);
    let n = element.count;
    let mut points = Vec::with_capacity(n);
    let mut colors = Vec::with_capacity(if rgb.is_some() { n } else { 0 });
    let mut labels = Vec::with_capacity(if label.is_some() { n } else { 0 });
    let mut row = vec![0.0; element.properties.len()];
    for _ in 0..n {
        for (slot, p) in row.iter_mut().zip(&element.properties) {
            if p.list.is_some() {
                skip_property(p, values)?;
            } else {
                *slot = values.next(p.scalar)?;
            }
        }
        points.push(Vector3::new(row[xyz[0]], row[xyz[1]], row[xyz[2]]));
        if let Some(channels) = rgb {
            colors.push(channels.map(|k| {
                let v = if element.properties[k].scalar.is_float() {
                    row[k] * 255.0
                } else {
                    row[k]
                };
                v.round().clamp(0.0, 255.0) as u8
            }));
        }
        if let Some(k) = label {
            labels.push(row[k].clamp(0.0, u32::MAX as f64) as u32);
        }
    }
    let mut cloud = PointCloud::new(points);
    if rgb.is_some() {
        cloud = cloud.with_colors(colors)?;
    }
    if label.is_some() {
        cloud = cloud.with_labels(labels)?;
    }
    Ok(cloud)
}

fn parse_header(bytes: &[u8]) -> Result<(PlyEncoding, Vec<Element>, usize)> {
    let mut lines = HeaderLines::new(bytes, FMT);
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    loop {
        let line = lines.next_line("`end_header`")?;
        let (pos, line_no) = (lines.pos, lines.line_no);
        let origin = || format!("header line {line_no}");
        let words: Vec<&str> = line.split_ascii_whitespace().collect();
        match words.as_slice() {
            ["ply"] if line_no == 1 => {}
            _ if line_no == 1 => return Err(Error::format(FMT, origin(), "no `ply` magic")),
            [] | ["comment", ..] | ["obj_info", ..] => {}
            ["format", kind, _version] => {
                encoding = Some(match *kind {
                    "ascii" => PlyEncoding::Ascii,
                    "binary_little_endian" => PlyEncoding::BinaryLittleEndian,
                    "binary_big_endian" => PlyEncoding::BinaryBigEndian,
                    other => {
                        return Err(Error::format(FMT, origin(), format!("format `{other}`")));
                    }
                })
            }
            ["element", name, count] => elements.push(Element {
                name: name.to_string(),
                count: count.parse().map_err(|_| {
                    Error::format(FMT, origin(), format!("element count `{count}`"))
                })?,
                properties: Vec::new(),
            }),
            ["property", rest @ ..] => {
                let element = elements
                    .last_mut()
                    .ok_or_else(|| Error::format(FMT, origin(), "property before any element"))?;
                let scalar = |t: &str| {
                    Scalar::parse(t)
                        .ok_or_else(|| Error::format(FMT, origin(), format!("type `{t}`")))
                };
                let property = match rest {
                    ["list", count_type, item_type, name] => {
                        let count_type = scalar(count_type)?;
                        if count_type.is_float() {
                            return Err(Error::format(
                                FMT,
                                origin(),
                                "a list count must be an integer",
                            ));
                        }
                        Property {
                            name: name.to_string(),
                            list: Some(count_type),
                            scalar: scalar(item_type)?,
                        }
                    }
                    [t, name] => Property {
                        name: name.to_string(),
                        list: None,
                        scalar: scalar(t)?,
                    },
                    _ => return Err(Error::format(FMT, origin(), format!("`{line}`"))),
                };
                element.properties.push(property);
            }
            ["end_header"] => {
                let encoding =
                    encoding.ok_or_else(|| Error::format(FMT, "header", "no `format` line"))?;
                return Ok((encoding, elements, pos));
            }
            _ => return Err(Error::format(FMT, origin(), format!("unexpected `{line}`"))),
        }
    }
}

/// Writes a cloud as PLY in the given encoding (coordinates rounded to `f32`).
pub fn write(cloud: &PointCloud, encoding: PlyEncoding) -> Vec<u8> {
    let name = match encoding {
        PlyEncoding::Ascii => "ascii",
        PlyEncoding::BinaryLittleEndian => "binary_little_endian",
        PlyEncoding::BinaryBigEndian => "binary_big_endian",
    };
    let mut header = format!(
        "ply\nformat {name} 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\n",
        cloud.len()
    );
    if cloud.colors().is_some() {
        header.push_str("property uchar red\nproperty uchar green\nproperty uchar blue\n");
    }
    if cloud.labels().is_some() {
        header.push_str("property uint label\n");
    }
    header.push_str("end_header\n");
    let mut out = header.into_bytes();
    let big = encoding == PlyEncoding::BinaryBigEndian;
    let f32_bytes = |v: f32| {
        if big {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        }
    };
    let u32_bytes = |v: u32| {
        if big {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        }
    };
    for i in 0..cloud.len() {
        let p = cloud.points()[i].map(|c| c as f32);
        let color = cloud.colors().map(|c| c[i]);
        let label = cloud.labels().map(|l| l[i]);
        if encoding == PlyEncoding::Ascii {
            let mut line = format!("{} {} {}", p.x, p.y, p.z);
            if let Some([r, g, b]) = color {
                line.push_str(&format!(" {r} {g} {b}"));
            }
            if let Some(l) = label {
                line.push_str(&format!(" {l}"));
            }
            line.push('\n');
            out.extend_from_slice(line.as_bytes());
        } else {
            for c in p.iter() {
                out.extend_from_slice(&f32_bytes(*c));
            }
            if let Some(rgb) = color {
                out.extend_from_slice(&rgb);
            }
            if let Some(l) = label {
                out.extend_from_slice(&u32_bytes(l));
            }
        }
    }
    out
}
