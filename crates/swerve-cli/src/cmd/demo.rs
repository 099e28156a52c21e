//! `swerve demo`: the whole framework on a built-in table-top scene (Fig. 1), executed by a
//! Franka Emika Panda (issue 15): the plan is made for its hand's box, the arm follows the
//! modulated path and the summary gives the whole arm's clearance next to the hand box's.

use std::path::PathBuf;
use std::time::Instant;

use swerve_eval::demo::{DemoArm, DemoOptions};

use crate::CliResult;
use crate::cmd::common::{ModelArgs, print_plan};
use crate::cmd::plan::FigureArgs;

/// Arguments of `swerve demo`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Where to write `demo.png`.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// Leave the arm out: plan for a small end-effector box set by hand, as the paper's
    /// Table III does.
    #[arg(long)]
    pub no_arm: bool,
    #[command(flatten)]
    pub figure: FigureArgs,
    #[command(flatten)]
    pub model: ModelArgs,
}

/// The arm's lines of the summary.
fn arm_summary(arm: &DemoArm, box_clearance: f64) -> String {
    let (on, off) = (&arm.summary, &arm.without_avoidance);
    format!(
        "\n`{}` on the table at ({:.2}, {:.2}, {:.2}) m, planned for its hand's box {:.3} x {:.3} x {:.3} m:\n\
         \x20 clearance to the true solids: end-effector box {:.3} m, whole arm {:.3} m (closest link {}; {:.3} m without the null-space avoidance)\n\
         \x20 above the table: links {:.3} m\n\
         \x20 tracking error {:.3} mm, {:.3} degrees; joint-limit margin {:.3} rad; joint speed {:.2} of its limit (path slowed x{:.1}); {} unreachable tick(s)\n",
        arm.robot,
        arm.base.x,
        arm.base.y,
        arm.base.z,
        arm.hand.x * 2.0,
        arm.hand.y * 2.0,
        arm.hand.z * 2.0,
        box_clearance,
        on.link_clearance,
        arm.closest_link,
        off.link_clearance,
        on.table_clearance,
        on.position_error * 1e3,
        on.orientation_error.to_degrees(),
        on.limit_margin,
        on.velocity_ratio,
        on.time_scale,
        on.unreachable
    )
}

/// Runs `swerve demo`.
pub fn run(args: Args) -> CliResult {
    let started = Instant::now();
    let chain = args.model.load()?;
    let options = DemoOptions {
        figure: args.figure.options(),
        arm: !args.no_arm,
    };
    let demo = swerve_eval::demo::run_demo(&args.out, &chain, options)?;
    let outcome = &demo.outcome;
    print_plan("demo", &outcome.plan)?;
    crate::outln!()?;
    crate::exit::emit(&demo.table.to_markdown())?;
    crate::outln!(
        "\nlowest point of the end-effector above the table: {:.3} m",
        outcome.table_clearance
    )?;
    if let Some(arm) = &demo.arm {
        let box_clearance = outcome
            .modulated_clearance
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        crate::exit::emit(&arm_summary(arm, box_clearance))?;
    }
    crate::outln!(
        "figure: {}  ({:.1} s)",
        demo.figure.display(),
        started.elapsed().as_secs_f64()
    )?;
    Ok(())
}
