//! `swerve demo`: the whole framework on a built-in table-top scene (Fig. 1).

use std::path::PathBuf;
use std::time::Instant;

use crate::CliResult;
use crate::cmd::common::{ModelArgs, print_plan};

/// Arguments of `swerve demo`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Where to write `demo.png`.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    #[command(flatten)]
    pub model: ModelArgs,
}

/// Runs `swerve demo`.
pub fn run(args: Args) -> CliResult {
    let started = Instant::now();
    let chain = args.model.load()?;
    let (outcome, table) = swerve_eval::demo::run_demo(&args.out, &chain)?;
    print_plan("demo", &outcome.plan)?;
    crate::outln!()?;
    crate::exit::emit(&table.to_markdown())?;
    crate::outln!(
        "\nlowest point of the end-effector above the table: {:.3} m",
        outcome.table_clearance
    )?;
    crate::outln!(
        "figure: {}  ({:.1} s)",
        args.out.join("demo.png").display(),
        started.elapsed().as_secs_f64()
    )?;
    Ok(())
}
