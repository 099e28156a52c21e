//! `swerve plan`: a scene file -> the modulated trajectory, the decisions and the metrics.

use std::path::{Path, PathBuf};

use rayon::prelude::*;
use swerve::planner::Plan;
use swerve::scene::Scene;
use swerve_eval::plot::scene::SceneFigure;

use crate::CliResult;
use crate::cmd::common::{ModelArgs, PlannerArgs, plan_json, plan_scene, print_plan};
use crate::cmd::joints;

/// Arguments of `swerve plan`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The scene file (TOML or JSON).
    #[arg(required_unless_present = "batch")]
    pub scene: Option<PathBuf>,
    /// Plan every `.toml` and `.json` scene of this folder, in parallel.
    #[arg(long, conflicts_with = "scene")]
    pub batch: Option<PathBuf>,
    /// Where to write the modulated trajectory (`t,x,y,z,vx,vy,vz`); with `--batch`, a
    /// folder (default `out/<scene>.csv`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Draw top and side views (PNG or SVG; with `--batch`, a folder).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Print the decisions and metrics as JSON.
    #[arg(long)]
    pub json: bool,
    /// Execute the modulated path with the scene's `robot` and write its joint trajectory
    /// (`t,q1..qn,x,y,z`, the tracked point); prints the links' clearances; with `--plot`,
    /// also draws the arm (`<plot>_arm.png`).
    #[arg(long, conflicts_with = "batch")]
    pub joints: Option<PathBuf>,
    #[command(flatten)]
    pub model: ModelArgs,
    #[command(flatten)]
    pub planner: PlannerArgs,
}

/// Runs `swerve plan`.
pub fn run(args: Args) -> CliResult {
    let chain = args.model.load()?;
    match (&args.scene, &args.batch) {
        (Some(path), _) => {
            let mut scene = Scene::from_path(path)?;
            let arm = match &args.joints {
                Some(_) => Some(joints::prepare(&mut scene)?),
                None => None,
            };
            let plan = plan_scene(&scene, &chain, &args.planner)?;
            let stem = stem(path);
            let out = args
                .out
                .clone()
                .unwrap_or_else(|| PathBuf::from("out").join(format!("{stem}.csv")));
            write_outputs(&plan, &out, args.plot.as_deref(), &stem)?;
            let motion = match (&arm, &args.joints) {
                (Some(arm), Some(csv)) => Some(joints::execute(arm, &plan, &scene, csv)?),
                _ => None,
            };
            if let (Some(arm), Some(m), Some(png)) = (&arm, &motion, &args.plot) {
                joints::draw(arm, m, &plan, &scene, &joints::figure_path(png))?;
            }
            if args.json {
                println!("{}", serde_json::to_string_pretty(&plan_json(&plan))?);
            } else {
                print_plan(&stem, &plan);
                println!("trajectory: {}", out.display());
                if let (Some(arm), Some(m), Some(csv)) = (&arm, &motion, &args.joints) {
                    joints::print(arm, m, csv);
                }
            }
            Ok(())
        }
        (None, Some(dir)) => {
            let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)
                .map_err(|e| format!("{}: {e}", dir.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|e| e == "toml" || e == "json"))
                .collect();
            paths.sort();
            if paths.is_empty() {
                return Err(format!("{}: no .toml or .json scene", dir.display()).into());
            }
            let out_dir = args.out.clone().unwrap_or_else(|| PathBuf::from("out"));
            let results: Vec<(PathBuf, Result<Plan, String>)> = paths
                .par_iter()
                .map(|p| {
                    let r = Scene::from_path(p)
                        .map_err(|e| e.to_string())
                        .and_then(|s| {
                            plan_scene(&s, &chain, &args.planner).map_err(|e| e.to_string())
                        })
                        .and_then(|plan| {
                            let stem = stem(p);
                            let plot = args.plot.as_ref().map(|d| d.join(format!("{stem}.png")));
                            write_outputs(
                                &plan,
                                &out_dir.join(format!("{stem}.csv")),
                                plot.as_deref(),
                                &stem,
                            )
                            .map_err(|e| e.to_string())?;
                            Ok(plan)
                        });
                    (p.clone(), r)
                })
                .collect();
            let mut failed = 0;
            let mut json = Vec::new();
            for (p, r) in &results {
                match r {
                    Ok(plan) if args.json => {
                        json.push(serde_json::json!({"scene": p, "plan": plan_json(plan)}))
                    }
                    Ok(plan) => print_plan(&stem(p), plan),
                    Err(e) => {
                        failed += 1;
                        eprintln!("{}: error: {e}", p.display());
                    }
                }
            }
            if args.json {
                println!("{}", serde_json::to_string_pretty(&json)?);
            }
            if failed > 0 {
                return Err(format!("{failed} of {} scenes failed", results.len()).into());
            }
            Ok(())
        }
        (None, None) => Err("give a scene file or --batch DIR".into()),
    }
}

fn stem(p: &Path) -> String {
    p.file_stem()
        .map_or_else(|| "scene".into(), |s| s.to_string_lossy().into_owned())
}

fn write_outputs(plan: &Plan, csv: &Path, plot: Option<&Path>, title: &str) -> CliResult {
    if let Some(parent) = csv.parent() {
        std::fs::create_dir_all(parent)?;
    }
    plan.modulated.write_csv(csv)?;
    if let Some(png) = plot {
        SceneFigure::from_plan(plan, title).draw(png)?;
    }
    Ok(())
}
