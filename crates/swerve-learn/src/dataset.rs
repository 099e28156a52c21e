//! The merged sweep dataset read back for training (the columns written by
//! [`crate::sweep::merge`]).

use std::path::Path;

use swerve::{Error, Result};

use crate::npy::read_f64_column;
use crate::sweep::{COLUMNS, DatasetMetadata};

/// The collision-free rollouts of a sweep, one `Vec` per column.
#[derive(Debug, Clone)]
pub struct Dataset {
    /// `metadata.json`.
    pub metadata: DatasetMetadata,
    /// Index of the section ellipse.
    pub ellipse: Vec<u32>,
    /// `lambda'_1` (m).
    pub lambda1: Vec<f64>,
    /// `lambda'_2` (m).
    pub lambda2: Vec<f64>,
    /// `alpha`.
    pub alpha: Vec<f64>,
    /// `psi` (rad).
    pub psi: Vec<f64>,
    /// `kappa` (1/m^2).
    pub kappa: Vec<f64>,
    /// Exact clearance (m).
    pub clearance: Vec<f64>,
    /// `|y(end) - g|` (m).
    pub convergence: Vec<f64>,
    /// Path length (m).
    pub path_length: Vec<f64>,
}

impl Dataset {
    /// Reads a merged sweep directory.
    pub fn load(dir: &Path) -> Result<Self> {
        let meta_path = dir.join("metadata.json");
        let text = std::fs::read_to_string(&meta_path).map_err(|e| Error::io(&meta_path, e))?;
        let metadata: DatasetMetadata = serde_json::from_str(&text)
            .map_err(|e| Error::format("sweep", meta_path.display().to_string(), e.to_string()))?;
        let mut columns = COLUMNS
            .iter()
            .map(|(name, _)| read_f64_column(&dir.join(format!("{name}.npy"))))
            .collect::<Result<Vec<_>>>()?;
        if columns.iter().any(|c| c.len() as u64 != metadata.rows) {
            return Err(Error::format(
                "sweep",
                dir.display().to_string(),
                format!(
                    "columns do not all hold the {} rows of metadata.json",
                    metadata.rows
                ),
            ));
        }
        let mut take = || columns.remove(0);
        let ellipse = take().into_iter().map(|v| v as u32).collect();
        Ok(Self {
            ellipse,
            lambda1: take(),
            lambda2: take(),
            alpha: take(),
            psi: take(),
            kappa: take(),
            clearance: take(),
            convergence: take(),
            path_length: take(),
            metadata,
        })
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.lambda1.len()
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.lambda1.is_empty()
    }
}
