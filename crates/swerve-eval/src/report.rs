//! Tables that a reader compares side by side with the paper's: written as Markdown (for the
//! README and `reports/`) and CSV (for pandas and friends).

use std::fmt::Write as _;
use std::path::Path;

use crate::error::Result;

/// A table: a title, a header and rows of cells (already formatted).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Table {
    /// Shown above the Markdown table.
    pub title: String,
    /// Column names.
    pub header: Vec<String>,
    /// Rows, each as long as the header.
    pub rows: Vec<Vec<String>>,
}

impl Table {
    /// An empty table with a header.
    pub fn new(title: impl Into<String>, header: &[&str]) -> Self {
        Self {
            title: title.into(),
            header: header.iter().map(|s| s.to_string()).collect(),
            rows: Vec::new(),
        }
    }

    /// Appends a row (padded or cut to the header's width).
    pub fn push(&mut self, row: Vec<String>) {
        let mut row = row;
        row.resize(self.header.len(), String::new());
        self.rows.push(row);
    }

    /// The table as GitHub-flavoured Markdown.
    pub fn to_markdown(&self) -> String {
        let mut s = String::new();
        if !self.title.is_empty() {
            let _ = writeln!(s, "**{}**\n", self.title);
        }
        let esc = |c: &str| c.replace('|', "\\|");
        let _ = writeln!(
            s,
            "| {} |",
            self.header
                .iter()
                .map(|h| esc(h))
                .collect::<Vec<_>>()
                .join(" | ")
        );
        let _ = writeln!(s, "|{}", "---|".repeat(self.header.len()));
        for r in &self.rows {
            let _ = writeln!(
                s,
                "| {} |",
                r.iter().map(|c| esc(c)).collect::<Vec<_>>().join(" | ")
            );
        }
        s
    }

    /// The table as CSV (RFC 4180 quoting).
    pub fn to_csv(&self) -> String {
        let quote = |c: &str| {
            if c.contains([',', '"', '\n']) {
                format!("\"{}\"", c.replace('"', "\"\""))
            } else {
                c.to_string()
            }
        };
        let line = |cells: &[String]| cells.iter().map(|c| quote(c)).collect::<Vec<_>>().join(",");
        let mut s = line(&self.header);
        s.push('\n');
        for r in &self.rows {
            s.push_str(&line(r));
            s.push('\n');
        }
        s
    }

    /// Writes `<stem>.md` and `<stem>.csv` in `dir`.
    pub fn write(&self, dir: &Path, stem: &str) -> Result<()> {
        write_file(&dir.join(format!("{stem}.md")), &self.to_markdown())?;
        write_file(&dir.join(format!("{stem}.csv")), &self.to_csv())
    }
}

/// Writes a text file atomically (see `swerve::io::atomic`), creating its folder.
pub fn write_file(path: &Path, text: &str) -> Result<()> {
    Ok(swerve::io::write_atomically(path, text.as_bytes())?)
}

/// Formats a length in metres with 3 significant decimals, or in scientific notation when
/// small, as the paper's tables do.
pub fn metres(v: f64) -> String {
    if !v.is_finite() {
        "n/a".into()
    } else if v != 0.0 && v.abs() < 0.01 {
        format!("{v:.2e}")
    } else {
        format!("{v:.3}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn markdown_and_csv() {
        let mut t = Table::new("T", &["a", "b"]);
        t.push(vec!["1".into(), "x,y".into()]);
        t.push(vec!["2|3".into()]);
        assert_eq!(
            t.to_markdown(),
            "**T**\n\n| a | b |\n|---|---|\n| 1 | x,y |\n| 2\\|3 |  |\n"
        );
        assert_eq!(t.to_csv(), "a,b\n1,\"x,y\"\n2|3,\n");
        assert_eq!(metres(0.1444), "0.144");
        assert_eq!(metres(5.01e-4), "5.01e-4");
        assert_eq!(metres(f64::NAN), "n/a");
    }
}
