//! The `swerve` command-line tool: a thin layer over the `swerve`, `swerve-learn` and
//! `swerve-eval` crates.

mod bench;
mod cmd;
mod exit;

use clap::{Parser, Subcommand};

/// Errors at the command line are reported as their message chain.
pub type CliResult<T = ()> = Result<T, Box<dyn std::error::Error + Send + Sync>>;

/// Reactive obstacle avoidance for Dynamic Movement Primitives (Pairet et al., RA-L 2019).
#[derive(Parser, Debug)]
#[command(
    name = "swerve",
    version,
    about,
    after_help = "Exit status: 0 success; 1 error; 2 usage error; 3 `swerve plan`: a plan that \
                  collides, goes below the table, leaves the workspace, falls below the \
                  requested clearance or does not arrive."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// The whole framework on a built-in table-top scene: camera, perception, decision, action.
    Demo(cmd::demo::Args),
    /// Roll out a DMP (from a demonstration CSV or a straight line) past point obstacles.
    Rollout(cmd::rollout::Args),
    /// Segment a point cloud: table plane and fitted obstacle ellipsoids, as JSON.
    Perceive(cmd::perceive::Args),
    /// Plan a scene file: perception, decisions, the modulated trajectory and its metrics.
    Plan(cmd::plan::Args),
    /// Generate the parameter-sweep dataset of Sec. V-A.
    Sweep(cmd::sweep::Args),
    /// Train the regressor chain by Levenberg-Marquardt and print Table I.
    Train(cmd::train::Args),
    /// Reproduce the paper's experiments (Sec. V) into Markdown/CSV tables and PNG figures.
    Reproduce(cmd::reproduce::Args),
    /// Print the speed figures, one `name value unit` line each.
    Bench(bench::Args),
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Demo(a) => cmd::demo::run(a),
        Command::Rollout(a) => cmd::rollout::run(a),
        Command::Perceive(a) => cmd::perceive::run(a),
        Command::Plan(a) => cmd::plan::run(a),
        Command::Sweep(a) => cmd::sweep::run(a),
        Command::Train(a) => cmd::train::run(a),
        Command::Reproduce(a) => cmd::reproduce::run(a),
        Command::Bench(a) => bench::run(a),
    };
    if let Err(e) = result {
        if exit::is_broken_pipe(&*e) {
            std::process::exit(0);
        }
        eprintln!("error: {e}");
        let mut source = e.source();
        while let Some(s) = source {
            eprintln!("  caused by: {s}");
            source = s.source();
        }
        std::process::exit(exit::status_of(&*e));
    }
}
