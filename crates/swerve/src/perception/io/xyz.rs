//! XYZ / CSV text: one point per line, values separated by whitespace, commas or semicolons.
//!
//! Columns are named by an optional header: a first line (or a first `#` comment) whose
//! words are not numbers, e.g. `x,y,z,red,green,blue,label`. Recognised names: `x y z`,
//! `red green blue` (or `r g b`, 0-255) and `label`; other columns are skipped. Without a
//! header the first three columns are `x y z` and the rest are skipped. Other `#` lines and
//! blank lines are ignored. Written: a `# x y z [red green blue] [label]` header, then
//! space-separated values (coordinates as `f32`).

use nalgebra::Vector3;

use crate::error::{Error, Result};
use crate::perception::cloud::PointCloud;

const FMT: &str = "XYZ";

fn split(line: &str) -> impl Iterator<Item = &str> {
    line.split(|c: char| c == ',' || c == ';' || c.is_ascii_whitespace())
        .filter(|w| !w.is_empty())
}

/// Parses XYZ / CSV text.
pub fn read(bytes: &[u8]) -> Result<PointCloud> {
    let text = std::str::from_utf8(bytes).map_err(|e| Error::format(FMT, "text", e.to_string()))?;
    let mut columns: Option<Vec<String>> = None;
    let mut points = Vec::new();
    let mut colors = Vec::new();
    let mut labels = Vec::new();
    let mut layout: Option<ColumnLayout> = None;
    let mut values: Vec<f64> = Vec::new();
    for (line_no, raw) in text.lines().enumerate() {
        let origin = || format!("line {}", line_no + 1);
        let commented = raw.trim_start().strip_prefix('#');
        let line = commented.unwrap_or(raw).trim();
        if line.is_empty() {
            continue;
        }
        let is_header = split(line).any(|w| w.parse::<f64>().is_err());
        if is_header || commented.is_some() {
            if is_header && points.is_empty() && columns.is_none() {
                columns = Some(split(line).map(|w| w.to_ascii_lowercase()).collect());
                continue;
            }
            if commented.is_some() {
                continue;
            }
            return Err(Error::format(
                FMT,
                origin(),
                format!("`{raw}` is not a row of numbers"),
            ));
        }
        let (xyz, rgb, label) = *layout.get_or_insert_with(|| column_layout(columns.as_deref()));
        values.clear();
        values.extend(split(line).map(|w| w.parse::<f64>().unwrap_or(f64::NAN)));
        let needed = xyz
            .iter()
            .chain(rgb.iter().flatten())
            .chain(label.iter())
            .max()
            .map_or(0, |m| m + 1);
        if values.len() < needed {
            return Err(Error::format(
                FMT,
                origin(),
                format!("{} values, at least {needed} expected", values.len()),
            ));
        }
        points.push(Vector3::new(values[xyz[0]], values[xyz[1]], values[xyz[2]]));
        if let Some(c) = rgb {
            colors.push(c.map(|k| values[k].round().clamp(0.0, 255.0) as u8));
        }
        if let Some(k) = label {
            let l = values[k];
            if !(l >= 0.0 && l <= u32::MAX as f64 && l.fract() == 0.0) {
                return Err(Error::format(
                    FMT,
                    origin(),
                    format!("label {l} is not a u32"),
                ));
            }
            labels.push(l as u32);
        }
    }
    let (_, rgb, label) = layout.unwrap_or_else(|| column_layout(columns.as_deref()));
    let mut cloud = PointCloud::new(points);
    if rgb.is_some() {
        cloud = cloud.with_colors(colors)?;
    }
    if label.is_some() {
        cloud = cloud.with_labels(labels)?;
    }
    Ok(cloud)
}

/// Column indices of `x y z`, of `red green blue` and of `label`.
type ColumnLayout = ([usize; 3], Option<[usize; 3]>, Option<usize>);

fn column_layout(columns: Option<&[String]>) -> ColumnLayout {
    let Some(names) = columns else {
        return ([0, 1, 2], None, None);
    };
    let find = |alternatives: &[&str]| {
        names
            .iter()
            .position(|n| alternatives.contains(&n.as_str()))
    };
    let xyz = match (find(&["x"]), find(&["y"]), find(&["z"])) {
        (Some(x), Some(y), Some(z)) => [x, y, z],
        _ => [0, 1, 2],
    };
    let rgb = match (
        find(&["red", "r"]),
        find(&["green", "g"]),
        find(&["blue", "b"]),
    ) {
        (Some(r), Some(g), Some(b)) => Some([r, g, b]),
        _ => None,
    };
    (xyz, rgb, find(&["label"]))
}

/// Writes a cloud as space-separated text with a `#` header naming the columns.
pub fn write(cloud: &PointCloud) -> String {
    let mut out = String::from("# x y z");
    if cloud.colors().is_some() {
        out.push_str(" red green blue");
    }
    if cloud.labels().is_some() {
        out.push_str(" label");
    }
    out.push('\n');
    for i in 0..cloud.len() {
        let p = cloud.points()[i];
        out.push_str(&format!("{} {} {}", p.x, p.y, p.z));
        if let Some([r, g, b]) = cloud.colors().map(|c| c[i]) {
            out.push_str(&format!(" {r} {g} {b}"));
        }
        if let Some(l) = cloud.labels().map(|l| l[i]) {
            out.push_str(&format!(" {l}"));
        }
        out.push('\n');
    }
    out
}
