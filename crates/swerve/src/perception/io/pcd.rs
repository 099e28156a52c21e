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
    let mut sink = Sink {
        layout: &layout,
        points: Vec::new(),
        labels: Vec::new(),
        colors: Vec::new(),
    };
    let (fields, n) = (&header.fields, header.points);
    match header.encoding {
        PcdEncoding::Ascii => read_ascii(data, fields, n, &mut sink)?,
        PcdEncoding::Binary => read_binary(data, fields, n, &mut sink)?,
        PcdEncoding::BinaryCompressed => read_compressed(data, fields, n, &mut sink)?,
    }
    sink.into_cloud(header.width, header.height)
}

/// `ascii` data: `n` points, one non-blank line each.
fn read_ascii(data: &[u8], fields: &[Field], n: usize, sink: &mut Sink) -> Result<()> {
    let text =
        std::str::from_utf8(data).map_err(|e| Error::format(FMT, "ascii data", e.to_string()))?;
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
    let mut row = AsciiRow {
        values_per_point,
        tokens: Vec::with_capacity(values_per_point),
        parsed: Vec::with_capacity(fields.len()),
    };
    for p in 0..n {
        let (line_no, line) = lines.next().ok_or_else(|| {
            Error::format(FMT, "ascii data", format!("{n} points claimed, {p} found"))
        })?;
        row.parse(fields, line, line_no + 1)?;
        let parsed = &row.parsed;
        sink.push(&|k| parsed[k].0, &|k| parsed[k].1);
    }
    Ok(())
}

/// One `ascii` data line, its buffers reused from line to line.
struct AsciiRow<'t> {
    /// The values a line holds: the fields' counts summed.
    values_per_point: usize,
    /// The line's tokens.
    tokens: Vec<&'t str>,
    /// Each field's first value and raw bits, by field index.
    parsed: Vec<(f64, u64)>,
}

impl<'t> AsciiRow<'t> {
    /// Parses data line `line_no`: one token per value the header declares.
    fn parse(&mut self, fields: &[Field], line: &'t str, line_no: usize) -> Result<()> {
        let values_per_point = self.values_per_point;
        self.tokens.clear();
        self.tokens.extend(line.split_ascii_whitespace());
        if self.tokens.len() != values_per_point {
            return Err(Error::format(
                FMT,
                format!("data line {line_no}"),
                format!(
                    "{} values, the header needs {values_per_point}",
                    self.tokens.len()
                ),
            ));
        }
        self.parsed.clear();
        let mut t = 0;
        for f in fields {
            let token = self.tokens[t];
            self.parsed.push(parse_ascii(f, token).ok_or_else(|| {
                Error::format(
                    FMT,
                    format!("data line {line_no}"),
                    format!("`{token}` is not a {:?} value of field {}", f.kind, f.name),
                )
            })?);
            t += f.count;
        }
        Ok(())
    }
}

/// `binary` data: `n` packed rows.
fn read_binary(data: &[u8], fields: &[Field], n: usize, sink: &mut Sink) -> Result<()> {
    let stride = row_bytes(fields);
    checked_size(FMT, "POINTS", n, data.len() / stride.max(1))?;
    sink.points.reserve(n);
    for row in data.chunks_exact(stride).take(n) {
        sink.push(&|k| fields[k].value(&row[fields[k].offset..]), &|k| {
            fields[k].bits(&row[fields[k].offset..])
        });
    }
    Ok(())
}

/// `binary_compressed` data: `n` points as columns.
fn read_compressed(data: &[u8], fields: &[Field], n: usize, sink: &mut Sink) -> Result<()> {
    let columns = decompress_columns(data, fields, n)?;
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
    Ok(())
}

/// The column-major bytes of `binary_compressed` data: two little-endian size words
/// (compressed, uncompressed) then the LZF stream, the uncompressed size that of `n` rows.
fn decompress_columns(data: &[u8], fields: &[Field], n: usize) -> Result<Vec<u8>> {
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
            format!("uncompressed size {raw}, but {n} points of {stride} bytes need {needed}"),
        ));
    }
    lzf::decompress(&data[8..8 + compressed], raw)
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

    /// The cloud of the collected points (organised when `height > 1`), with the labels and
    /// colours the layout keeps.
    fn into_cloud(self, width: usize, height: usize) -> Result<PointCloud> {
        let cloud = if height > 1 {
            PointCloud::organised(self.points, width, height)?
        } else {
            PointCloud::new(self.points)
        };
        let cloud = if self.layout.label.is_some() {
            cloud.with_labels(self.labels)?
        } else {
            cloud
        };
        if self.layout.rgb.is_some() {
            cloud.with_colors(self.colors)
        } else {
            Ok(cloud)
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
    let mut keys = HeaderKeys::default();
    let mut lines = HeaderLines::new(bytes, FMT);
    loop {
        let line = lines.next_line("its DATA line")?;
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let origin = lines.origin();
        let mut words = line.split_ascii_whitespace();
        let key = words.next().unwrap_or_default().to_ascii_uppercase();
        let rest: Vec<&str> = words.collect();
        if key == "DATA" {
            let encoding = data_encoding(&rest, &origin)?;
            return keys.finish(encoding, lines.pos);
        }
        keys.read(&key, &rest, &origin)?;
    }
}

/// The header's keys read so far, up to its `DATA` line.
#[derive(Default)]
struct HeaderKeys {
    names: Vec<String>,
    sizes: Vec<usize>,
    kinds: Vec<Kind>,
    counts: Option<Vec<usize>>,
    width: Option<usize>,
    height: Option<usize>,
    points: Option<usize>,
}

impl HeaderKeys {
    /// Reads one key other than `DATA`, `rest` the words after it, `origin` its line.
    fn read(&mut self, key: &str, rest: &[&str], origin: &str) -> Result<()> {
        match key {
            "VERSION" | "VIEWPOINT" => {}
            "FIELDS" | "COLUMNS" => self.names = rest.iter().map(|s| s.to_string()).collect(),
            "SIZE" => self.sizes = header_counts(rest, "SIZE", origin)?,
            "TYPE" => {
                self.kinds = rest
                    .iter()
                    .map(|t| match *t {
                        "F" => Ok(Kind::Float),
                        "I" => Ok(Kind::Signed),
                        "U" => Ok(Kind::Unsigned),
                        other => Err(Error::format(FMT, origin, format!("TYPE `{other}`"))),
                    })
                    .collect::<Result<_>>()?
            }
            "COUNT" => self.counts = Some(header_counts(rest, "COUNT", origin)?),
            "WIDTH" => self.width = Some(header_count(rest, "WIDTH", origin)?),
            "HEIGHT" => self.height = Some(header_count(rest, "HEIGHT", origin)?),
            "POINTS" => self.points = Some(header_count(rest, "POINTS", origin)?),
            other => {
                return Err(Error::format(FMT, origin, format!("unknown key `{other}`")));
            }
        }
        Ok(())
    }

    /// The header at its `DATA` line (the data from byte `data_start`): the fields, a WIDTH,
    /// HEIGHT 1 by default, and POINTS (if given) equal to WIDTH x HEIGHT.
    fn finish(self, encoding: PcdEncoding, data_start: usize) -> Result<Header> {
        let counts = self.counts.unwrap_or_else(|| vec![1; self.names.len()]);
        let fields = build_fields(self.names, self.sizes, self.kinds, counts)?;
        let width = self
            .width
            .ok_or_else(|| Error::format(FMT, "header", "no WIDTH line"))?;
        let height = self.height.unwrap_or(1);
        let from_size = width
            .checked_mul(height)
            .ok_or_else(|| Error::format(FMT, "header", format!("{width} x {height} overflows")))?;
        let points = self.points.unwrap_or(from_size);
        if points != from_size {
            return Err(Error::format(
                FMT,
                "header",
                format!("POINTS {points} differs from WIDTH x HEIGHT = {from_size}"),
            ));
        }
        Ok(Header {
            fields,
            width,
            height,
            points,
            encoding,
            data_start,
        })
    }
}

/// The words of key `what` as counts.
fn header_counts(words: &[&str], what: &str, origin: &str) -> Result<Vec<usize>> {
    words
        .iter()
        .map(|w| {
            w.parse::<usize>()
                .map_err(|_| Error::format(FMT, origin, format!("{what} `{w}` is not a count")))
        })
        .collect()
}

/// The one word of key `what` as a count.
fn header_count(words: &[&str], what: &str, origin: &str) -> Result<usize> {
    match header_counts(words, what, origin)?.as_slice() {
        [v] => Ok(*v),
        _ => Err(Error::format(
            FMT,
            origin,
            format!("{what} needs one value"),
        )),
    }
}

/// The encoding the `DATA` line names.
fn data_encoding(words: &[&str], origin: &str) -> Result<PcdEncoding> {
    match words.first().copied() {
        Some("ascii") => Ok(PcdEncoding::Ascii),
        Some("binary") => Ok(PcdEncoding::Binary),
        Some("binary_compressed") => Ok(PcdEncoding::BinaryCompressed),
        other => Err(Error::format(
            FMT,
            origin,
            format!("DATA `{}`", other.unwrap_or("")),
        )),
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
