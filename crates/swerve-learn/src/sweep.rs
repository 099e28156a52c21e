//! The parameter sweep of Sec. V-A: for every section ellipse and every `(alpha, psi, kappa)`
//! of the grid, a 2-D P-plane rollout ([`crate::kernel`]); the collision-free ones are kept
//! with their exact clearance, convergence and path length.
//!
//! **Work units.** Unit `u` is one ellipse and one `alpha` value (`u = ellipse * n_alpha +
//! i_alpha`), all `(psi, kappa)` of the grid in row-major order. A unit's rows are written to
//! `units/unit-NNNNNN.bin` through a temporary file and a rename, so the file exists only
//! complete; it ends with a checksum, and a missing, partial or corrupt unit file is simply
//! computed again. A run killed at any moment (even `kill -9`) therefore resumes where it
//! stopped, and the result does not depend on the order units were computed in, nor on the
//! number of threads.
//!
//! **Shards.** `Shard { index, count }` computes the units `u` with `u % count == index`;
//! shards may run one after the other or at once (other machines: copy the `units/` folders
//! together), then [`merge`] joins them.
//!
//! **Output** ([`merge`]): one NumPy `.npy` per column ([`COLUMNS`]) and `metadata.json`
//! (format version, grid, seed, sections, DMP settings, counts), streamed unit by unit so the
//! memory stays small whatever the grid.

use std::fs;
use std::path::{Path, PathBuf};

use indicatif::ProgressBar;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use swerve::decision::regressor_chain::CouplingParameters;
use swerve::io::write_atomically;
use swerve::{Error, Result};

use crate::grid::{Axis, ParameterGrid};
use crate::kernel::{Outcome, SweepScene, Workspace};
use crate::npy::{Dtype, NpyWriter};

/// Format name of `sweep.json` and `metadata.json`.
pub const FORMAT: &str = "swerve-sweep";
/// Version of the sweep's on-disk format.
pub const FORMAT_VERSION: u32 = 1;
/// The dataset's columns, in file order, with their types.
pub const COLUMNS: [(&str, Dtype); 9] = [
    ("ellipse", Dtype::U32),
    ("lambda1", Dtype::F64),
    ("lambda2", Dtype::F64),
    ("alpha", Dtype::F64),
    ("psi", Dtype::F64),
    ("kappa", Dtype::F64),
    ("clearance", Dtype::F64),
    ("convergence", Dtype::F64),
    ("path_length", Dtype::F64),
];

const UNIT_MAGIC: &[u8; 8] = b"SWUNIT01";
/// Bytes per kept row in a unit file: `i_psi` u16, `i_kappa` u16, three f64.
const ROW_BYTES: usize = 2 + 2 + 3 * 8;
/// Header: magic, unit id u32, rollouts u32, kept u32.
const HEADER_BYTES: usize = 8 + 4 + 4 + 4;

/// What defines a sweep (recorded in `sweep.json`; a resumed run must match it exactly).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepConfig {
    /// Always [`FORMAT`].
    pub format: String,
    /// Always [`FORMAT_VERSION`].
    pub format_version: u32,
    /// Master seed (draws the sections).
    pub seed: u64,
    /// The parameter grid.
    pub grid: ParameterGrid,
    /// The section ellipses `(lambda'_1, lambda'_2)`.
    pub sections: Vec<[f64; 2]>,
    /// The DMP and kernel settings the rollouts used.
    pub dmp: serde_json::Value,
}

impl SweepConfig {
    /// Number of work units.
    pub fn units(&self) -> usize {
        self.sections.len() * self.grid.alpha.count
    }

    /// Rollouts per unit.
    pub fn rollouts_per_unit(&self) -> usize {
        self.grid.psi.count * self.grid.kappa.count
    }

    fn check(&self, origin: &str) -> Result<()> {
        let bad = |why: String| Error::format("sweep", origin.to_string(), why);
        if self.format != FORMAT || self.format_version != FORMAT_VERSION {
            return Err(bad(format!(
                "format {} version {}; this build reads {FORMAT} version {FORMAT_VERSION}",
                self.format, self.format_version
            )));
        }
        for (name, axis) in [
            ("alpha", &self.grid.alpha),
            ("psi", &self.grid.psi),
            ("kappa", &self.grid.kappa),
        ] {
            Axis::new(axis.min, axis.max, axis.count, axis.spacing)
                .map_err(|e| bad(format!("grid axis {name}: {e}")))?;
        }
        if self
            .sections
            .iter()
            .flatten()
            .any(|&l| !(l.is_finite() && l > 0.0))
        {
            return Err(bad("section semi-axes must be finite and positive".into()));
        }
        if self.sections.is_empty() || self.units() > u32::MAX as usize {
            return Err(bad("needs 1 to 2^32 units".into()));
        }
        if self.grid.psi.count > u16::MAX as usize || self.grid.kappa.count > u16::MAX as usize {
            return Err(bad("at most 65535 values per axis".into()));
        }
        Ok(())
    }
}

/// A disjoint part of the work: units `u` with `u % count == index`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// Which part, `< count`.
    pub index: usize,
    /// Number of parts, `>= 1`.
    pub count: usize,
}

impl Shard {
    /// All the work.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Parses `i/n`.
    pub fn parse(text: &str) -> Result<Self> {
        let bad = || {
            Error::invalid(
                "shard",
                format!(
                    "expected i/n with 0 <= i < n (e.g. 0/4), got {:?}",
                    swerve::error::excerpt(text, 40)
                ),
            )
        };
        let (i, n) = text.split_once('/').ok_or_else(bad)?;
        let index: usize = i.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Self { index, count })
    }
}

/// One kept rollout of a unit.
#[derive(Debug, Clone, Copy, PartialEq)]
struct UnitRow {
    i_psi: u16,
    i_kappa: u16,
    outcome: Outcome,
}

fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

fn unit_path(dir: &Path, unit: usize) -> PathBuf {
    dir.join("units").join(format!("unit-{unit:06}.bin"))
}

/// Runs the rollouts of `unit` and returns the kept rows, in grid order.
fn compute_unit(config: &SweepConfig, scenes: &[SweepScene], unit: usize) -> Result<Vec<UnitRow>> {
    let grid = &config.grid;
    let scene = &scenes[unit / grid.alpha.count];
    let alpha = grid.alpha.value(unit % grid.alpha.count);
    let params: Vec<CouplingParameters> = (0..grid.psi.count)
        .flat_map(|i_psi| {
            (0..grid.kappa.count).map(move |i_kappa| CouplingParameters {
                alpha,
                psi: grid.psi.value(i_psi),
                kappa: grid.kappa.value(i_kappa),
            })
        })
        .collect();
    let mut outcomes = vec![Outcome::UNSET; params.len()];
    scene.rollouts(&params, &mut Workspace::default(), &mut outcomes)?;
    let rows = outcomes
        .into_iter()
        .enumerate()
        .filter(|(_, outcome)| !outcome.collided)
        .map(|(i, outcome)| UnitRow {
            i_psi: (i / grid.kappa.count) as u16,
            i_kappa: (i % grid.kappa.count) as u16,
            outcome,
        })
        .collect();
    Ok(rows)
}

fn encode_unit(unit: usize, rollouts: usize, rows: &[UnitRow]) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER_BYTES + rows.len() * ROW_BYTES + 8);
    out.extend_from_slice(UNIT_MAGIC);
    out.extend_from_slice(&(unit as u32).to_le_bytes());
    out.extend_from_slice(&(rollouts as u32).to_le_bytes());
    out.extend_from_slice(&(rows.len() as u32).to_le_bytes());
    for r in rows {
        out.extend_from_slice(&r.i_psi.to_le_bytes());
        out.extend_from_slice(&r.i_kappa.to_le_bytes());
        for v in [
            r.outcome.clearance,
            r.outcome.convergence,
            r.outcome.path_length,
        ] {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    let sum = fnv1a(&out);
    out.extend_from_slice(&sum.to_le_bytes());
    out
}

/// Reads a unit file, checking everything; `Ok(None)` if it is missing.
fn read_unit(config: &SweepConfig, dir: &Path, unit: usize) -> Result<Option<Vec<UnitRow>>> {
    let path = unit_path(dir, unit);
    let bytes = match fs::read(&path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(Error::io(&path, e)),
    };
    decode_unit(config, unit, &bytes)
        .map(Some)
        .map_err(|why| Error::format("sweep unit", path.display().to_string(), why))
}

fn decode_unit(
    config: &SweepConfig,
    unit: usize,
    bytes: &[u8],
) -> std::result::Result<Vec<UnitRow>, String> {
    if bytes.len() < HEADER_BYTES + 8 || &bytes[..8] != UNIT_MAGIC {
        return Err("not a unit file (bad magic or too short)".into());
    }
    let u32_at =
        |o: usize| u32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
    let (id, rollouts, kept) = (u32_at(8) as usize, u32_at(12) as usize, u32_at(16) as usize);
    if id != unit || rollouts != config.rollouts_per_unit() || kept > rollouts {
        return Err(format!(
            "header says unit {id} with {kept} of {rollouts} rollouts, expected unit {unit} of {}",
            config.rollouts_per_unit()
        ));
    }
    let body = HEADER_BYTES + kept * ROW_BYTES;
    if bytes.len() != body + 8 {
        return Err(format!(
            "{} bytes, expected {} for {kept} rows (truncated?)",
            bytes.len(),
            body + 8
        ));
    }
    let sum = u64::from_le_bytes(bytes[body..].try_into().map_err(|_| "checksum")?);
    if sum != fnv1a(&bytes[..body]) {
        return Err("checksum mismatch (corrupt)".into());
    }
    let f64_at = |o: usize| f64::from_le_bytes(bytes[o..o + 8].try_into().unwrap_or([0; 8]));
    let rows = (0..kept)
        .map(|k| {
            let o = HEADER_BYTES + k * ROW_BYTES;
            UnitRow {
                i_psi: u16::from_le_bytes([bytes[o], bytes[o + 1]]),
                i_kappa: u16::from_le_bytes([bytes[o + 2], bytes[o + 3]]),
                outcome: Outcome {
                    clearance: f64_at(o + 4),
                    collided: false,
                    convergence: f64_at(o + 12),
                    path_length: f64_at(o + 20),
                },
            }
        })
        .collect::<Vec<_>>();
    if rows.iter().any(|r| {
        r.i_psi as usize >= config.grid.psi.count || r.i_kappa as usize >= config.grid.kappa.count
    }) {
        return Err("a row's grid index is outside the grid".into());
    }
    Ok(rows)
}

/// Creates `dir` for `config` (writing `sweep.json`), or checks that the sweep already there
/// is the same one.
pub fn prepare(dir: &Path, config: &SweepConfig) -> Result<()> {
    config.check("configuration")?;
    fs::create_dir_all(dir.join("units")).map_err(|e| Error::io(dir, e))?;
    let path = dir.join("sweep.json");
    match fs::read_to_string(&path) {
        Ok(text) => {
            let existing = load_config(&path, &text)?;
            if existing != *config {
                return Err(Error::invalid(
                    "sweep directory",
                    format!(
                        "{} holds a sweep with another configuration (seed, grid, sections or \
                         DMP settings differ); use another --out",
                        dir.display()
                    ),
                ));
            }
            Ok(())
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            let text = serde_json::to_string_pretty(config)
                .map_err(|e| Error::format("sweep", "sweep.json", e.to_string()))?;
            write_atomically(&path, text.as_bytes())
        }
        Err(e) => Err(Error::io(&path, e)),
    }
}

fn load_config(path: &Path, text: &str) -> Result<SweepConfig> {
    let config: SweepConfig = serde_json::from_str(text)
        .map_err(|e| Error::format("sweep", path.display().to_string(), e.to_string()))?;
    config.check(&path.display().to_string())?;
    Ok(config)
}

/// Reads the `sweep.json` of a sweep directory.
pub fn read_config(dir: &Path) -> Result<SweepConfig> {
    let path = dir.join("sweep.json");
    let text = fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
    load_config(&path, &text)
}

/// How much of a shard to compute.
#[derive(Debug, Clone, Copy)]
pub struct RunOptions {
    /// The part of the work.
    pub shard: Shard,
    /// Compute at most this many of the pending units (in unit order), then return: for
    /// tests of interrupted runs.
    pub max_units: Option<usize>,
}

/// What a [`run`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunSummary {
    /// Units of the shard already complete on disk.
    pub already_done: usize,
    /// Units computed now.
    pub computed: usize,
    /// Units of the shard still missing.
    pub remaining: usize,
}

/// Computes the shard's missing units into `dir` (prepared by [`prepare`]) with the scenes
/// of `config.sections` (`scenes[i]` for section `i`), in parallel, reporting rollouts to
/// `progress`.
pub fn run(
    dir: &Path,
    config: &SweepConfig,
    scenes: &[SweepScene],
    options: RunOptions,
    progress: &ProgressBar,
) -> Result<RunSummary> {
    if scenes.len() != config.sections.len() {
        return Err(Error::invalid(
            "sweep scenes",
            format!(
                "{} scenes for {} sections",
                scenes.len(),
                config.sections.len()
            ),
        ));
    }
    let shard = options.shard;
    let mine: Vec<usize> = (shard.index..config.units()).step_by(shard.count).collect();
    // a unit is done if its file is complete and valid; anything else is recomputed
    let pending: Vec<usize> = mine
        .iter()
        .copied()
        .filter(|&u| !matches!(read_unit(config, dir, u), Ok(Some(_))))
        .collect();
    let todo = &pending[..options.max_units.unwrap_or(usize::MAX).min(pending.len())];
    let per_unit = config.rollouts_per_unit();
    progress.set_length((todo.len() * per_unit) as u64);
    todo.par_iter().try_for_each(|&unit| {
        let rows = compute_unit(config, scenes, unit)?;
        write_atomically(unit_path(dir, unit), &encode_unit(unit, per_unit, &rows))?;
        progress.inc(per_unit as u64);
        Ok::<(), Error>(())
    })?;
    Ok(RunSummary {
        already_done: mine.len() - pending.len(),
        computed: todo.len(),
        remaining: pending.len() - todo.len(),
    })
}

/// Counts of a merged dataset (in `metadata.json`).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct DatasetMetadata {
    /// The sweep's configuration.
    pub config: SweepConfig,
    /// Column names and dtypes, in order.
    pub columns: Vec<(String, String)>,
    /// Rows kept (collision-free rollouts).
    pub rows: u64,
    /// Rollouts run.
    pub rollouts: u64,
}

/// Joins all units of the sweep in `dir` into the columns and `metadata.json`. Fails, naming
/// them, if units are missing or invalid.
pub fn merge(dir: &Path) -> Result<DatasetMetadata> {
    let config = read_config(dir)?;
    let mut missing = Vec::new();
    let mut total = 0u64;
    for unit in 0..config.units() {
        match read_unit(&config, dir, unit)? {
            Some(rows) => total += rows.len() as u64,
            None => missing.push(unit),
        }
    }
    if !missing.is_empty() {
        return Err(Error::invalid(
            "sweep merge",
            format!(
                "{} of {} units are missing (first: {:?}); run the missing shards first",
                missing.len(),
                config.units(),
                &missing[..missing.len().min(5)]
            ),
        ));
    }
    let mut writers = COLUMNS
        .iter()
        .map(|(name, dtype)| NpyWriter::create(&dir.join(format!("{name}.npy")), *dtype, total))
        .collect::<Result<Vec<_>>>()?;
    let grid = &config.grid;
    for unit in 0..config.units() {
        let rows = read_unit(&config, dir, unit)?.unwrap_or_default();
        let ellipse = unit / grid.alpha.count;
        let [l1, l2] = config.sections[ellipse];
        let alpha = grid.alpha.value(unit % grid.alpha.count);
        for r in rows {
            writers[0].push_u32(ellipse as u32)?;
            for (w, v) in writers[1..].iter_mut().zip([
                l1,
                l2,
                alpha,
                grid.psi.value(r.i_psi as usize),
                grid.kappa.value(r.i_kappa as usize),
                r.outcome.clearance,
                r.outcome.convergence,
                r.outcome.path_length,
            ]) {
                w.push_f64(v)?;
            }
        }
    }
    for w in writers {
        w.finish()?;
    }
    let metadata = DatasetMetadata {
        columns: COLUMNS
            .iter()
            .map(|(n, d)| (n.to_string(), format!("{d:?}")))
            .collect(),
        rows: total,
        rollouts: (config.units() * config.rollouts_per_unit()) as u64,
        config,
    };
    let text = serde_json::to_string_pretty(&metadata)
        .map_err(|e| Error::format("sweep", "metadata.json", e.to_string()))?;
    write_atomically(dir.join("metadata.json"), text.as_bytes())?;
    Ok(metadata)
}
