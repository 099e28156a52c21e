//! `swerve sweep`: the parameter-sweep dataset of Sec. V-A (see `swerve_learn::sweep`).
//!
//! `swerve sweep [--ellipses N] [--grid N] [--seed S] [--out DIR] [--shard i/n]` computes the
//! (missing) work units of the shard into `DIR/units/`; a run of all the work (no `--shard`)
//! then merges them into `DIR/*.npy` + `DIR/metadata.json`. `swerve sweep merge DIR` joins
//! the units of shards computed separately. Interrupt it at any time and run the same command
//! again to resume.

use std::path::PathBuf;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use swerve::action::dmp::{Dmp, DmpParams};
use swerve_learn::grid::{ParameterGrid, sample_sections};
use swerve_learn::kernel::{SweepScene, dmp_settings};
use swerve_learn::sweep::{self, FORMAT, FORMAT_VERSION, RunOptions, Shard, SweepConfig};

use crate::CliResult;

/// Arguments of `swerve sweep`.
#[derive(clap::Args, Debug)]
#[command(args_conflicts_with_subcommands = true)]
pub struct Args {
    #[command(subcommand)]
    command: Option<Command>,
    /// Number of section ellipses.
    #[arg(long, default_value_t = 100)]
    ellipses: usize,
    /// Values per axis of the (alpha, psi, kappa) grid.
    #[arg(long, default_value_t = 50)]
    grid: usize,
    /// Seed of the sections.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output directory.
    #[arg(long, default_value = "out/sweep")]
    out: PathBuf,
    /// Compute only part `i` of `n` (e.g. `0/4`); merge with `swerve sweep merge DIR`.
    #[arg(long, allow_hyphen_values = true, value_name = "i/n")]
    shard: Option<String>,
}

#[derive(clap::Subcommand, Debug)]
enum Command {
    /// Join the units of all shards of the sweep in DIR into the dataset.
    Merge {
        /// The sweep directory.
        dir: PathBuf,
    },
}

fn merge(dir: &std::path::Path) -> CliResult {
    let t = Instant::now();
    let meta = sweep::merge(dir)?;
    crate::outln!(
        "dataset {}: {} collision-free rows of {} rollouts ({:.1} %), merged in {:.1} s",
        dir.display(),
        meta.rows,
        meta.rollouts,
        100.0 * meta.rows as f64 / meta.rollouts as f64,
        t.elapsed().as_secs_f64()
    )?;
    Ok(())
}

/// Runs `swerve sweep`.
pub fn run(args: Args) -> CliResult {
    if let Some(Command::Merge { dir }) = &args.command {
        return merge(dir);
    }
    if args.ellipses == 0 {
        return Err("--ellipses must be at least 1".into());
    }
    let shard = match &args.shard {
        Some(s) => Shard::parse(s)?,
        None => Shard::ALL,
    };
    let dmp = Dmp::straight_line(DmpParams::default())?;
    let sections = sample_sections(args.ellipses, args.seed);
    let config = SweepConfig {
        format: FORMAT.into(),
        format_version: FORMAT_VERSION,
        seed: args.seed,
        grid: ParameterGrid::default_ranges(args.grid)?,
        sections: sections.iter().map(|&(a, b)| [a, b]).collect(),
        dmp: dmp_settings(&dmp),
    };
    let scenes = sections
        .iter()
        .map(|&s| SweepScene::new(&dmp, s))
        .collect::<Result<Vec<_>, _>>()?;
    sweep::prepare(&args.out, &config)?;
    let progress = ProgressBar::new(0).with_style(ProgressStyle::with_template(
        "{elapsed_precise} [{bar:40}] {human_pos}/{human_len} rollouts, {per_sec}, ETA {eta}",
    )?);
    let t = Instant::now();
    let summary = sweep::run(
        &args.out,
        &config,
        &scenes,
        RunOptions {
            shard,
            max_units: None,
        },
        &progress,
    )?;
    progress.finish();
    let seconds = t.elapsed().as_secs_f64();
    let rollouts = summary.computed * config.rollouts_per_unit();
    crate::outln!(
        "shard {}/{}: {} units computed ({} rollouts in {:.1} s, {:.0} rollouts/s), {} already done",
        shard.index,
        shard.count,
        summary.computed,
        rollouts,
        seconds,
        rollouts as f64 / seconds.max(1e-9),
        summary.already_done
    )?;
    if shard == Shard::ALL {
        merge(&args.out)?;
    } else {
        crate::outln!(
            "when every shard is done: swerve sweep merge {}",
            args.out.display()
        )?;
    }
    Ok(())
}
