//! `swerve bench`: the speed figures of the issues, measured in this process and printed one
//! per line as `name value unit`.
//!
//! Each figure is the median over several batches of the per-call time, so a noisy neighbour
//! on the machine moves a figure less than it would move a mean.

mod action;
mod arm;
mod geometry;
mod learn;
mod online;
mod perception;
mod planner;

use std::hint::black_box;
use std::time::Instant;

/// Arguments of `swerve bench`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Only run the figures whose name contains this string.
    #[arg(long)]
    pub filter: Option<String>,
}

/// Collects and prints figures.
pub struct Report {
    filter: Option<String>,
}

impl Report {
    /// Whether the figure `name` is selected by the filter.
    pub fn wants(&self, name: &str) -> bool {
        self.filter.as_deref().is_none_or(|f| name.contains(f))
    }

    /// Prints one figure; stops quietly when standard output is closed (`swerve bench |
    /// head -1`), as there is nobody left to report to.
    pub fn figure(&mut self, name: &str, value: f64, unit: &str) {
        use std::io::Write;
        if writeln!(std::io::stdout(), "{name} {value:.4} {unit}").is_err() {
            std::process::exit(0);
        }
    }

    /// Measures `f` and prints its median time per call in nanoseconds (`unit = "ns"`) or
    /// microseconds/milliseconds as asked. `calls_per_batch` calls are timed together, over
    /// `batches` batches.
    pub fn time<R>(
        &mut self,
        name: &str,
        unit: &str,
        calls_per_batch: usize,
        batches: usize,
        mut f: impl FnMut() -> R,
    ) {
        if !self.wants(name) {
            return;
        }
        let ns = median_ns_per_call(calls_per_batch, batches, &mut f);
        let value = match unit {
            "ns" => ns,
            "us" => ns / 1e3,
            "ms" => ns / 1e6,
            "s" => ns / 1e9,
            _ => ns,
        };
        self.figure(name, value, unit);
    }
}

/// The median over `batches` of the mean time per call of `f` (ns), after one warm-up batch.
pub fn median_ns_per_call<R>(
    calls_per_batch: usize,
    batches: usize,
    f: &mut impl FnMut() -> R,
) -> f64 {
    let calls = calls_per_batch.max(1);
    for _ in 0..calls {
        black_box(f());
    }
    let mut samples: Vec<f64> = (0..batches.max(1))
        .map(|_| {
            let t = Instant::now();
            for _ in 0..calls {
                black_box(f());
            }
            t.elapsed().as_nanos() as f64 / calls as f64
        })
        .collect();
    samples.sort_by(f64::total_cmp);
    samples[samples.len() / 2]
}

/// Runs `swerve bench`.
pub fn run(args: Args) -> crate::CliResult {
    let mut report = Report {
        filter: args.filter,
    };
    action::run(&mut report)?;
    geometry::run(&mut report)?;
    perception::run(&mut report)?;
    learn::run(&mut report)?;
    planner::run(&mut report)?;
    online::run(&mut report)?;
    arm::run(&mut report)?;
    Ok(())
}
