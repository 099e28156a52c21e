//! `swerve plan --batch DIR`: every `.toml` and `.json` scene of a folder, planned in parallel.
//!
//! - Outputs are named after each scene's whole file name (`x.json` -> `x.json.csv`, and
//!   `x.json.png` with `--plot`), so two scenes never write one file; names that would still
//!   collide on a case-insensitive file system are an error before any work.
//! - Every output is written atomically (`swerve::io::atomic`): a batch killed at any instant
//!   leaves complete files and, at worst, hidden temporaries, never a file cut short.
//! - Each scene's result is printed as soon as it is known (with `--json`, one JSON object a
//!   line), then a summary.
//! - A scene whose outputs all exist is skipped, so a killed batch resumes where it stopped;
//!   `--force` plans every scene again. A scene whose plan fails its verdict writes no
//!   trajectory (unless `--allow-unsafe`), so it is planned again on the next run.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use rayon::prelude::*;
use serde_json::json;

use crate::CliResult;
use crate::cmd::plan::{
    Context, failed_status, outcome_json, outcome_text, output_name, verdict_lines,
};
use crate::exit::{ExitStatus, emit};

/// One scene of the batch and where its outputs go.
struct Job {
    scene: PathBuf,
    csv: PathBuf,
    plot: Option<PathBuf>,
}

impl Job {
    /// Whether every output of the scene exists (each was written whole, or not at all).
    fn done(&self) -> bool {
        self.csv.is_file() && self.plot.as_ref().is_none_or(|p| p.is_file())
    }
}

/// How one scene ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Status {
    Passed,
    /// Failed its verdict (the trajectory written only with `--allow-unsafe`).
    Failed,
    Error,
    Skipped,
}

/// The scene files of `dir`, sorted.
fn scenes(dir: &Path) -> CliResult<Vec<PathBuf>> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| format!("{}: {e}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && p.extension().is_some_and(|e| e == "toml" || e == "json"))
        .collect();
    paths.sort();
    if paths.is_empty() {
        return Err(format!("{}: no .toml or .json scene", dir.display()).into());
    }
    Ok(paths)
}

/// The jobs of `paths`, or an error if two of them would write one file (compared without
/// case, as a case-insensitive file system would).
fn jobs(paths: Vec<PathBuf>, out: &Path, plot: Option<&Path>) -> CliResult<Vec<Job>> {
    let mut seen: HashMap<String, PathBuf> = HashMap::new();
    let mut jobs = Vec::with_capacity(paths.len());
    for scene in paths {
        let name = output_name(&scene);
        if let Some(other) = seen.insert(name.to_lowercase(), scene.clone()) {
            return Err(format!(
                "{} and {} would write the same outputs ({name}.csv): rename one",
                other.display(),
                scene.display()
            )
            .into());
        }
        jobs.push(Job {
            csv: out.join(format!("{name}.csv")),
            plot: plot.map(|d| d.join(format!("{name}.png"))),
            scene,
        });
    }
    Ok(jobs)
}

/// Plans one job and prints its result; returns how it ended.
fn run_job(context: &Context, job: &Job) -> CliResult<Status> {
    let args = context.args;
    let name = output_name(&job.scene);
    if !args.force && job.done() {
        let text = if args.json {
            format!(
                "{}\n",
                json!({"scene": job.scene, "status": "skipped", "trajectory": job.csv})
            )
        } else {
            format!(
                "{}: skipped, {} exists (--force plans it again)\n",
                job.scene.display(),
                job.csv.display()
            )
        };
        emit(&text)?;
        return Ok(Status::Skipped);
    }
    let result = context.plan(&job.scene).and_then(|outcome| {
        let written = context.write_outputs(&outcome, &job.csv, job.plot.as_deref(), &name)?;
        Ok((outcome, written))
    });
    let (status, text) = match result {
        Ok((outcome, written)) => {
            let status = if outcome.verdict.passed() {
                Status::Passed
            } else {
                Status::Failed
            };
            eprint!("{}", verdict_lines(&name, &outcome.verdict));
            let text = if args.json {
                let mut v = outcome_json(&outcome, written.as_deref()).unwrap_or_else(
                    |e| json!({"error": format!("the report does not serialize: {e}")}),
                );
                if let serde_json::Value::Object(m) = &mut v {
                    m.insert("scene".into(), json!(job.scene));
                    m.insert(
                        "status".into(),
                        json!(if status == Status::Passed {
                            "passed"
                        } else {
                            "failed"
                        }),
                    );
                }
                format!("{v}\n")
            } else {
                outcome_text(&name, &outcome, written.as_deref())
            };
            (status, text)
        }
        Err(e) => {
            eprintln!("{}: error: {e}", job.scene.display());
            let text = if args.json {
                format!(
                    "{}\n",
                    json!({"scene": job.scene, "status": "error", "error": e.to_string()})
                )
            } else {
                String::new()
            };
            (Status::Error, text)
        }
    };
    emit(&text)?;
    Ok(status)
}

/// Runs the batch of the scenes in `dir`.
pub fn run(context: &Context, dir: &Path) -> CliResult {
    let args = context.args;
    let out = args.out.clone().unwrap_or_else(|| PathBuf::from("out"));
    let jobs = jobs(scenes(dir)?, &out, args.plot.as_deref())?;
    let statuses = Mutex::new(Vec::with_capacity(jobs.len()));
    // A closed standard output stops the batch (the reader is gone); any other error of a
    // scene is that scene's.
    jobs.par_iter().try_for_each(|job| -> CliResult {
        let status = run_job(context, job)?;
        statuses
            .lock()
            .map_err(|_| "a worker panicked")?
            .push(status);
        Ok(())
    })?;
    let statuses = statuses.into_inner().map_err(|_| "a worker panicked")?;
    let count = |s: Status| statuses.iter().filter(|&&t| t == s).count();
    let (passed, failed, errors, skipped) = (
        count(Status::Passed),
        count(Status::Failed),
        count(Status::Error),
        count(Status::Skipped),
    );
    let total = jobs.len();
    if args.json {
        emit(&format!(
            "{}\n",
            json!({"summary": {"scenes": total, "passed": passed, "failed": failed,
                               "errors": errors, "skipped": skipped}})
        ))?;
    } else {
        emit(&format!(
            "batch: {total} scene(s): {passed} passed, {failed} failed the verdict, {errors} \
             error(s), {skipped} skipped\n"
        ))?;
    }
    if errors > 0 {
        return Err(Box::new(ExitStatus {
            code: 1,
            message: format!("{errors} of {total} scenes could not be planned"),
        }));
    }
    if failed > 0 && !args.allow_unsafe {
        return Err(Box::new(failed_status(failed, total)));
    }
    Ok(())
}
