//! `swerve plan`: a scene file -> the modulated trajectory, the decisions, the metrics and the
//! verdict (`swerve::verdict`): the run exits 0 only when the plan is safe and arrives, 3 when
//! it was made but fails the verdict (see `crate::exit`). The trajectory of a failed plan is
//! not written unless `--allow-unsafe` is given; its figure is, to show what went wrong.
//!
//! A scene whose obstacles move, appear or vanish (time keys, or a depth stream) is executed
//! in the simulated closed loop instead (`swerve::planner::Planner::execute`): the trajectory
//! is the executed motion, the metrics and the verdict are measured against where each
//! obstacle was at each tick, `--json` lists each re-decision, and `--plot` draws each moving
//! obstacle's track and the obstacles and the robot at a few instants
//! (`swerve_eval::plot::moving`).
//!
//! With `--batch DIR`, every scene of the folder is planned in parallel ([`super::batch`]).

use std::path::{Path, PathBuf};

use serde::Serialize;
use serde_json::Value;
use swerve::decision::regressor_chain::RegressorChain;
use swerve::geometry::moving::MovingEllipsoid;
use swerve::io::ReadLimits;
use swerve::planner::{ClosedLoopOptions, Plan, Planner, Redecision};
use swerve::scene::Scene;
use swerve::scene::SceneWorld;
use swerve::verdict::{
    Verdict, VerdictOptions, check_request, judge, judge_clearances, model_clamps,
};
use swerve_eval::plot::projection::View3d;
use swerve_eval::plot::scene::{DrawFrame, FigureOptions, SceneFigure};

use crate::CliResult;
use crate::cmd::common::{ModelArgs, PlanReport, PlannerArgs, format_plan};
use crate::cmd::joints;
use crate::exit::{ExitStatus, PLAN_FAILED, emit};

/// Arguments of `swerve plan`.
#[derive(clap::Args, Debug)]
#[command(
    after_help = "Exit status: 0 when every plan is safe and arrives (or with \
    --allow-unsafe); 3 when a plan collides with an obstacle or the table, leaves the \
    workspace, passes an obstacle closer than the requested clearance by more than the \
    tolerance, or does not arrive (the reasons on standard error and in --json); 1 for \
    other errors."
)]
pub struct Args {
    /// The scene file (TOML or JSON).
    #[arg(required_unless_present = "batch")]
    pub scene: Option<PathBuf>,
    /// Plan every `.toml` and `.json` scene of this folder, in parallel; each result is
    /// printed as it finishes (with `--json`, one JSON object a line), then a summary. Scenes
    /// whose outputs already exist are skipped (see `--force`).
    #[arg(long, conflicts_with = "scene")]
    pub batch: Option<PathBuf>,
    /// Where to write the modulated trajectory (`t,x,y,z,vx,vy,vz`; default
    /// `out/<scene file name>.csv`); with `--batch`, a folder (default `out`) that gets
    /// `<scene file name>.csv` for each scene.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Draw top, side and 3-D views (PNG, or SVG for a path ending in `.svg`; with
    /// `--batch`, a folder that gets `<scene file name>.png`).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    #[command(flatten)]
    pub figure: FigureArgs,
    /// Print the decisions, metrics and verdict as JSON.
    #[arg(long)]
    pub json: bool,
    /// Execute the modulated path with the scene's `robot` and write its joint trajectory
    /// (`t,q1..qn,x,y,z`, the tracked point); prints the links' clearances; with `--plot`,
    /// also draws the arm (`<plot>_arm.png`).
    #[arg(long, conflicts_with = "batch")]
    pub joints: Option<PathBuf>,
    /// Write the trajectory of a plan that fails its verdict too, and exit 0 (the reasons are
    /// still printed).
    #[arg(long)]
    pub allow_unsafe: bool,
    /// With `--batch`: plan every scene again, even those whose outputs exist.
    #[arg(long, requires = "batch")]
    pub force: bool,
    /// How far below the requested clearance a plan may pass an obstacle, as a fraction of
    /// the clearance (default 0.25).
    #[arg(long, value_name = "FRACTION", allow_negative_numbers = true)]
    pub clearance_tolerance: Option<f64>,
    /// The largest distance from the motion's end to the goal for it to arrive (m, default
    /// 0.02).
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    pub arrival_tolerance: Option<f64>,
    /// Raise (or lower) a size limit of the input files, `KIND=SIZE` with KIND one of scene,
    /// demonstration, cloud, depth, model, depth-pixels (defaults 8M, 64M, 512M, 64M, 16M
    /// bytes and 16M pixels); may be repeated.
    #[arg(long, value_name = "KIND=SIZE")]
    pub input_limit: Vec<String>,
    #[command(flatten)]
    pub model: ModelArgs,
    #[command(flatten)]
    pub planner: PlannerArgs,
}

/// How figures are drawn (`--frame`, `--view`).
#[derive(clap::Args, Debug, Clone, Copy)]
pub struct FigureArgs {
    /// The frame of the figures: `world` (the scene file's coordinates) or `local` (the
    /// DMP's: origin at the start, x towards the goal, z up).
    #[arg(long, default_value = "world", value_parser = parse_frame)]
    pub frame: DrawFrame,
    /// The 3-D view's viewpoint `az,el` in degrees, in the figure's frame (default: along the
    /// baseline's normal, 30 degrees up).
    #[arg(long, value_name = "az,el", allow_hyphen_values = true, value_parser = parse_view)]
    pub view: Option<View3d>,
}

impl FigureArgs {
    /// The figure options the flags set.
    pub fn options(&self) -> FigureOptions {
        FigureOptions {
            frame: self.frame,
            view: self.view,
        }
    }
}

fn parse_frame(text: &str) -> Result<DrawFrame, String> {
    text.parse()
}

fn parse_view(text: &str) -> Result<View3d, String> {
    View3d::parse(text)
}

impl Args {
    /// The input limits the flags set.
    pub fn limits(&self) -> CliResult<ReadLimits> {
        let mut limits = ReadLimits::default();
        for setting in &self.input_limit {
            limits
                .apply(setting)
                .map_err(|e| format!("--input-limit: {e}"))?;
        }
        Ok(limits)
    }

    /// The verdict's tolerances the flags set.
    pub fn verdict_options(&self) -> CliResult<VerdictOptions> {
        let mut o = VerdictOptions::default();
        if let Some(t) = self.clearance_tolerance {
            o.clearance_tolerance = t;
        }
        if let Some(t) = self.arrival_tolerance {
            o.arrival_tolerance = t;
        }
        o.validate()
            .map_err(|e| format!("--clearance-tolerance or --arrival-tolerance: {e}"))?;
        Ok(o)
    }
}

/// A scene planned and judged.
pub struct Outcome {
    /// The plan (for obstacles that move or appear: the executed motion of the closed loop).
    pub plan: Plan,
    /// Its verdict.
    pub verdict: Verdict,
    /// The closed loop's re-decisions and frames, when obstacles move or appear.
    pub closed_loop: Option<(Vec<Redecision>, usize)>,
    /// The obstacles as they move, appear and vanish (indexed as the plan's), when they do.
    pub moving: Option<Vec<MovingEllipsoid>>,
}

/// Everything one scene's planning needs.
pub struct Context<'a> {
    /// The regressor chain.
    pub chain: &'a RegressorChain,
    /// The command's arguments.
    pub args: &'a Args,
    /// The input limits.
    pub limits: ReadLimits,
    /// The verdict's tolerances.
    pub verdict: VerdictOptions,
}

impl Context<'_> {
    /// Reads, checks, plans and judges one scene file.
    pub fn plan(&self, path: &Path) -> swerve::Result<Outcome> {
        self.plan_scene(&self.load(path)?)
    }

    /// Reads the scene file at `path` within the limits, and checks the files it names.
    pub fn load(&self, path: &Path) -> swerve::Result<Scene> {
        let scene = Scene::from_path_limited(path, &self.limits)?;
        scene.check_files(&self.limits)?;
        Ok(scene)
    }

    /// Plans a loaded scene and judges the plan.
    pub fn plan_scene(&self, scene: &Scene) -> swerve::Result<Outcome> {
        let world = SceneWorld::from_scene_limited(scene, &self.limits)?;
        check_request(&world.request)?;
        let planner = Planner {
            dmp: &world.dmp,
            predictor: self.chain,
            options: self.args.planner.options(),
        };
        if let Some(moving) = &world.moving {
            let mut options = ClosedLoopOptions::default();
            options.latency = world.sensing.latency();
            let run = match &world.stream {
                Some(frames) => planner.execute_sensed(
                    &world.request,
                    &mut frames.clone().into_iter(),
                    moving,
                    &options,
                )?,
                None => planner.execute(&world.request, moving, world.sensing.rate(), &options)?,
            };
            let per: Vec<f64> = run.plan.obstacles.iter().map(|o| o.min_clearance).collect();
            let verdict = judge_clearances(&run.plan, &world.request, &per, &self.verdict);
            return Ok(Outcome {
                plan: run.plan,
                verdict,
                closed_loop: Some((run.redecisions, run.frames)),
                moving: Some(moving.clone()),
            });
        }
        let plan = planner.plan(&world.request)?;
        let mut verdict = judge(&plan, &world.request, &self.verdict);
        verdict.lowered.extend(model_clamps(&plan, self.chain));
        Ok(Outcome {
            plan,
            verdict,
            closed_loop: None,
            moving: None,
        })
    }

    /// Writes the trajectory (if the plan passed its verdict, or with `--allow-unsafe`) and
    /// the figure; returns the trajectory's path if it was written.
    pub fn write_outputs(
        &self,
        outcome: &Outcome,
        csv: &Path,
        plot: Option<&Path>,
        title: &str,
    ) -> swerve::Result<Option<PathBuf>> {
        if let Some(png) = plot {
            let figure = SceneFigure::from_plan(&outcome.plan, title, self.args.figure.options());
            match &outcome.moving {
                Some(moving) => figure.with_motion(&outcome.plan, moving),
                None => figure,
            }
            .draw(png)
            .map_err(|e| swerve::Error::invalid("figure", e.to_string()))?;
        }
        if outcome.verdict.passed() || self.args.allow_unsafe {
            outcome.plan.modulated.write_csv(csv)?;
            Ok(Some(csv.to_path_buf()))
        } else {
            Ok(None)
        }
    }
}

/// The verdict's lines for standard error: each failure, each lowered request.
pub fn verdict_lines(name: &str, verdict: &Verdict) -> String {
    let mut s = String::new();
    for f in &verdict.failures {
        let what = if f.is_safety() { "unsafe" } else { "failed" };
        s.push_str(&format!("{name}: {what}: the plan {f}\n"));
    }
    for l in &verdict.lowered {
        s.push_str(&format!("{name}: note: {l}\n"));
    }
    s
}

/// The JSON report of one scene: the plan's ([`PlanReport`]), its verdict, the closed loop's
/// re-decisions when obstacles move or appear, and where its trajectory went.
#[derive(Serialize)]
struct OutcomeReport<'a> {
    #[serde(flatten)]
    plan: PlanReport<'a>,
    verdict: &'a Verdict,
    #[serde(skip_serializing_if = "Option::is_none")]
    frames: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    redecisions: Option<&'a [Redecision]>,
    trajectory: Option<String>,
}

/// The JSON report of one plan: the plan's, with its verdict and where its trajectory went.
pub fn outcome_json(outcome: &Outcome, trajectory: Option<&Path>) -> serde_json::Result<Value> {
    serde_json::to_value(OutcomeReport {
        plan: PlanReport::new(&outcome.plan),
        verdict: &outcome.verdict,
        frames: outcome.closed_loop.as_ref().map(|(_, frames)| *frames),
        redecisions: outcome.closed_loop.as_ref().map(|(r, _)| r.as_slice()),
        trajectory: trajectory.map(|p| p.display().to_string()),
    })
}

/// The text report of one plan.
pub fn outcome_text(name: &str, outcome: &Outcome, trajectory: Option<&Path>) -> String {
    let mut s = format_plan(name, &outcome.plan);
    if let Some((redecisions, frames)) = &outcome.closed_loop {
        let refined = redecisions.iter().filter(|r| r.refined).count();
        s.push_str(&format!(
            "  closed loop: {frames} perception frames, decisions taken {} times, refined {refined} times\n",
            redecisions.len() - refined
        ));
    }
    let v = &outcome.verdict;
    s.push_str(&if v.passed() {
        "  verdict: safe and arrived\n".to_string()
    } else {
        format!(
            "  verdict: {}{}\n",
            if v.safe { "safe" } else { "UNSAFE" },
            if v.arrived { "" } else { ", does not arrive" }
        )
    });
    match trajectory {
        Some(p) => s.push_str(&format!("trajectory: {}\n", p.display())),
        None => s.push_str("trajectory: not written (the plan failed; --allow-unsafe writes it)\n"),
    }
    s
}

/// The file name outputs of a scene are named after: the scene's whole file name, so that
/// `x.json` and `x.toml` never write the same file.
pub fn output_name(scene: &Path) -> String {
    scene
        .file_name()
        .map_or_else(|| "scene".into(), |s| s.to_string_lossy().into_owned())
}

/// The error that ends a run whose plans failed their verdict.
pub fn failed_status(failed: usize, of: usize) -> ExitStatus {
    ExitStatus {
        code: PLAN_FAILED,
        message: if of == 1 {
            "the plan fails its verdict (see above); --allow-unsafe accepts it".into()
        } else {
            format!("{failed} of {of} plans fail their verdict; --allow-unsafe accepts them")
        },
    }
}

/// Runs `swerve plan`.
pub fn run(args: Args) -> CliResult {
    let chain = args.model.load()?;
    let context = Context {
        chain: &chain,
        args: &args,
        limits: args.limits()?,
        verdict: args.verdict_options()?,
    };
    match (&args.scene, &args.batch) {
        (Some(path), _) => run_one(&context, path),
        (None, Some(dir)) => super::batch::run(&context, dir),
        (None, None) => Err("give a scene file or --batch DIR".into()),
    }
}

fn run_one(context: &Context, path: &Path) -> CliResult {
    let args = context.args;
    let mut scene = context.load(path)?;
    let arm = match &args.joints {
        Some(_) => Some(joints::prepare(&mut scene)?),
        None => None,
    };
    let outcome = context.plan_scene(&scene)?;
    let name = output_name(path);
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(format!("{name}.csv")));
    let written = context.write_outputs(&outcome, &out, args.plot.as_deref(), &name)?;
    let motion = match (&arm, &args.joints) {
        (Some(arm), Some(csv)) => Some(joints::execute(arm, &outcome.plan, &scene, csv)?),
        _ => None,
    };
    if let (Some(arm), Some(m), Some(png)) = (&arm, &motion, &args.plot) {
        let moving = outcome.moving.as_deref();
        let (plan, options) = (&outcome.plan, args.figure.options());
        joints::draw(arm, m, plan, moving, options, &joints::figure_path(png))?;
    }
    eprint!("{}", verdict_lines(&name, &outcome.verdict));
    if args.json {
        let text = serde_json::to_string_pretty(&outcome_json(&outcome, written.as_deref())?)?;
        emit(&format!("{text}\n"))?;
    } else {
        emit(&outcome_text(&name, &outcome, written.as_deref()))?;
        if let (Some(arm), Some(m), Some(csv)) = (&arm, &motion, &args.joints) {
            joints::print(arm, m, csv)?;
        }
    }
    if outcome.verdict.passed() || args.allow_unsafe {
        Ok(())
    } else {
        Err(Box::new(failed_status(1, 1)))
    }
}
