//! `swerve plan`'s exit status is the plan's outcome: 0 safe and arrived, 3 made but failing
//! (collision, table, workspace, clearance, arrival), 1 a request refused before planning;
//! `--allow-unsafe` writes the trajectory anyway; a closed standard output ends quietly.
//! The scenes are those the issue found reported as fine.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use common::swerve;
use serde_json::{Value, json};

/// A fresh scratch folder for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("swerve-verdict-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Writes `scene` into `dir` as `name` and plans it with `--json` and `flags`: the exit
/// status, the report (if any) and standard error.
fn plan(dir: &Path, name: &str, scene: &Value, flags: &[&str]) -> (i32, Value, String, PathBuf) {
    let path = dir.join(name);
    std::fs::write(&path, scene.to_string()).unwrap();
    let out = dir.join(format!("{name}.csv"));
    let mut args = vec![
        "plan".to_string(),
        path.display().to_string(),
        "--json".into(),
        "--out".into(),
        out.display().to_string(),
    ];
    args.extend(flags.iter().map(|f| f.to_string()));
    let o = swerve(&args);
    let report = serde_json::from_slice(&o.stdout).unwrap_or(Value::Null);
    (
        o.status.code().unwrap(),
        report,
        String::from_utf8_lossy(&o.stderr).into_owned(),
        out,
    )
}

fn kinds(report: &Value) -> Vec<String> {
    report["verdict"]["failures"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["kind"].as_str().unwrap().to_string())
        .collect()
}

fn ball(x: f64, y: f64) -> Value {
    json!({"type": "ellipsoid", "center": [x, y, 0.0], "semi_axes": [0.1, 0.1, 0.1]})
}

#[test]
fn a_safe_plan_exits_0_and_writes_its_trajectory() {
    let dir = scratch("safe");
    let scene = json!({"start": [0, 0, 0], "goal": [1, 0, 0], "clearance": 0.1,
                       "obstacles": [ball(0.5, 0.05)]});
    let (code, report, stderr, out) = plan(&dir, "safe.json", &scene, &[]);
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(report["verdict"]["safe"], true, "{report}");
    assert_eq!(report["verdict"]["arrived"], true);
    assert!(kinds(&report).is_empty());
    assert_eq!(report["trajectory"], out.display().to_string());
    assert!(out.is_file());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A ball of 9 cm 1 cm in front of the start: without the clearance barrier the motion,
/// still at rest, has no room to turn and grazes it (the plan's clearance is -9 mm): exit 3,
/// not "fine". (`"dt": 1e-9` no longer collides: the coupling acts in the DMP's phase time,
/// whatever the control period.) With the barrier (the default) it slides round, 9 mm clear
/// (0.9 times the room at the start), still below the requested clearance: exit 3 too.
#[test]
fn a_plan_that_collides_exits_3_and_writes_nothing_unless_allowed() {
    let dir = scratch("collides");
    let scene = json!({"start": [0, 0, 0], "goal": [1, 0, 0],
                       "obstacles": [{"type": "ellipsoid", "center": [0.1, 0, 0],
                                      "semi_axes": [0.09, 0.09, 0.09]}]});
    let (code, report, stderr, _) = plan(&dir, "guarded.json", &scene, &[]);
    assert_eq!(code, 3, "{stderr}");
    assert!(
        !kinds(&report).contains(&"collision".to_string()),
        "{report}"
    );
    assert!(stderr.contains("below the requested clearance"), "{stderr}");
    let (code, report, stderr, out) = plan(&dir, "dt.json", &scene, &["--no-barrier"]);
    assert_eq!(code, 3, "{stderr}");
    assert_eq!(kinds(&report)[0], "collision", "{report}");
    assert_eq!(report["verdict"]["failures"][0]["obstacles"], json!([0]));
    assert!(
        report["verdict"]["failures"][0]["min_clearance"]
            .as_f64()
            .unwrap()
            < 0.0
    );
    assert_eq!(report["verdict"]["safe"], false);
    assert!(
        stderr.contains("unsafe: the plan collides with obstacle 0"),
        "{stderr}"
    );
    assert!(stderr.contains("--allow-unsafe"), "{stderr}");
    assert_eq!(report["trajectory"], Value::Null);
    assert!(!out.exists());
    let (code, report, stderr, out) =
        plan(&dir, "dt.json", &scene, &["--allow-unsafe", "--no-barrier"]);
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(kinds(&report)[0], "collision");
    assert!(stderr.contains("unsafe:"), "{stderr}");
    assert!(out.is_file());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// 100 balls 0.1 mm apart (exact copies are coupled once; these are not copies): a term
/// each, collision-free, but with the terms' whole range the motion ends centimetres short.
#[test]
fn a_plan_that_does_not_arrive_exits_3() {
    let dir = scratch("copies");
    let balls: Vec<Value> = (0..100)
        .map(|k| ball(0.5 + 1e-4 * k as f64, 0.02))
        .collect();
    let scene = json!({"start": [0, 0, 0], "goal": [1, 0, 0], "obstacles": balls});
    let (code, report, stderr, _) = plan(&dir, "copies.json", &scene, &["--unconfined"]);
    assert_eq!(code, 3, "{stderr}");
    assert_eq!(report["verdict"]["arrived"], false, "{report}");
    let failures = report["verdict"]["failures"].as_array().unwrap();
    let not_arrived = failures
        .iter()
        .find(|f| f["kind"] == "not_arrived")
        .unwrap();
    let convergence = not_arrived["convergence"].as_f64().unwrap();
    assert!(convergence > 0.02, "{convergence}");
    assert_eq!(
        convergence,
        report["modulated"]["convergence"].as_f64().unwrap()
    );
    assert!(stderr.contains("does not arrive"), "{stderr}");
    // A tolerance wide enough accepts it.
    let wide = format!("{}", convergence + 0.01);
    let (code, report, _, _) = plan(
        &dir,
        "copies.json",
        &scene,
        &["--arrival-tolerance", &wide, "--clearance-tolerance", "1"],
    );
    assert_eq!(code, 0, "{report}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Clearance 10 m: the model clamps it to its trained range (said), and the plan passes far
/// closer than asked (exit 3).
#[test]
fn a_clearance_the_model_cannot_keep_is_said_and_fails() {
    let dir = scratch("ten");
    let scene = json!({"start": [0, 0, 0], "goal": [1, 0, 0], "clearance": 10,
                       "obstacles": [ball(0.5, 0.02)]});
    let (code, report, stderr, _) = plan(&dir, "ten.json", &scene, &[]);
    assert_eq!(code, 3, "{stderr}");
    assert_eq!(kinds(&report), ["below_clearance"], "{report}");
    let lowered = &report["verdict"]["lowered"][0];
    assert_eq!(lowered["by"], "model_range", "{report}");
    assert_eq!(lowered["requested"], 10.0);
    assert!(lowered["used"].as_f64().unwrap() < 1.0);
    assert!(stderr.contains("trained on clearances up to"), "{stderr}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Start or goal below the table or outside the workspace, and a clearance of 1e300: errors
/// (status 1) naming the key, before any planning.
#[test]
fn requests_that_break_the_table_or_the_workspace_are_refused() {
    let dir = scratch("refused");
    let table = json!({"normal": [0, 0, 1], "offset": 0});
    let workspace = json!({"type": "box", "min": [-0.5, -1, -1], "max": [1.5, 1, 1]});
    for (scene, key, why) in [
        (
            json!({"start": [0, 0, 0.3], "goal": [1, 0, -0.2], "table": table}),
            "invalid goal",
            "0.200 m below the table",
        ),
        (
            json!({"start": [0, 0, -0.01], "goal": [1, 0, 0.3], "table": table}),
            "invalid start",
            "below the table",
        ),
        (
            json!({"start": [-0.6, 0, 0], "goal": [1, 0, 0], "workspace": workspace}),
            "invalid start",
            "outside the workspace",
        ),
        (
            json!({"start": [0, 0, 0], "goal": [1.6, 0, 0], "workspace": workspace}),
            "invalid goal",
            "outside the workspace",
        ),
        (
            json!({"start": [0, 0, 0], "goal": [1, 0, 0], "clearance": 1e300}),
            "invalid requested_clearance",
            "got 1e300",
        ),
    ] {
        let (code, report, stderr, out) = plan(&dir, "bad.json", &scene, &[]);
        assert_eq!(code, 1, "{scene}: {stderr}");
        assert_eq!(report, Value::Null);
        assert!(
            stderr.contains(key) && stderr.contains(why),
            "{scene}: {stderr}"
        );
        assert!(!out.exists());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `swerve plan --json | head -c 10`: the reader has gone before the report is written; the
/// run ends quietly with status 0.
#[test]
fn a_closed_standard_output_ends_quietly() {
    let dir = scratch("pipe");
    let scene = dir.join("s.json");
    std::fs::write(
        &scene,
        json!({"start": [0, 0, 0], "goal": [1, 0, 0], "obstacles": [ball(0.5, 0.05)]}).to_string(),
    )
    .unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_swerve"))
        .args(["plan", "--json", "--out"])
        .arg(dir.join("s.csv"))
        .arg(&scene)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_tolerance_out_of_range_is_a_clear_error() {
    let dir = scratch("tolerance");
    let scene = json!({"start": [0, 0, 0], "goal": [1, 0, 0]});
    let (code, _, stderr, _) = plan(&dir, "s.json", &scene, &["--clearance-tolerance", "2"]);
    assert_eq!(code, 1);
    assert!(
        stderr.contains("clearance tolerance") && stderr.contains("[0, 1]"),
        "{stderr}"
    );
    let (code, _, stderr, _) = plan(&dir, "s.json", &scene, &["--arrival-tolerance", "-1"]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("arrival tolerance"), "{stderr}");
    std::fs::remove_dir_all(&dir).unwrap();
}
