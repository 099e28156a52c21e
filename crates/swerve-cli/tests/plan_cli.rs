//! `swerve plan` end to end: a scene file in, the JSON report out, and the planner options the
//! flags select.

mod common;

use std::ffi::OsString;

use common::{swerve, swerve_json};
use serde_json::Value;

/// Four obstacles crowding a 1 m baseline (the library's test scene of route retries).
const CROWDED: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../swerve/tests/data/crowded_baseline.json"
);

fn plan(dir: &std::path::Path, flags: &[&str]) -> Value {
    let out = dir.join("trajectory.csv");
    let mut args: Vec<OsString> = ["plan", CROWDED, "--json", "--allow-unsafe", "--out"]
        .map(OsString::from)
        .into();
    args.push(out.clone().into());
    args.extend(flags.iter().map(OsString::from));
    let report = swerve_json(args);
    assert!(std::fs::metadata(&out).unwrap().len() > 0);
    report
}

/// Without the clearance barrier, the default plan retries the route that collides and is
/// collision-free, `--route-retries 0` (one route per obstacle) and `--paper` collide, and
/// their verdicts say so; with the barrier one route per obstacle is collision-free too; a bad
/// value is a clear error.
#[test]
fn route_retries_are_on_by_default_and_set_by_the_flag() {
    let dir = std::env::temp_dir().join(format!("swerve-plan-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let retried = plan(&dir, &["--no-barrier"]);
    let default = plan(&dir, &[]);
    assert_eq!(default["modulated"]["collisions"], 0, "{default}");
    let once = plan(&dir, &["--route-retries", "0", "--no-barrier"]);
    let paper = plan(&dir, &["--paper"]);
    let guarded = plan(&dir, &["--route-retries", "0"]);
    assert_eq!(guarded["modulated"]["collisions"], 0, "{guarded}");
    assert_eq!(retried["modulated"]["collisions"], 0, "{retried}");
    assert!(retried["modulated"]["min_clearance"].as_f64().unwrap() > 0.02);
    assert!(
        once["modulated"]["collisions"].as_u64().unwrap() > 0,
        "{once}"
    );
    assert!(
        paper["modulated"]["collisions"].as_u64().unwrap() > 0,
        "{paper}"
    );
    assert!(retried["rollouts"].as_u64() > once["rollouts"].as_u64());
    let kinds = |report: &Value| -> Vec<String> {
        report["verdict"]["failures"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| f["kind"].as_str().unwrap().to_string())
            .collect()
    };
    assert!(
        !kinds(&retried).contains(&"collision".to_string()),
        "{retried}"
    );
    assert_eq!(kinds(&once)[0], "collision", "{once}");
    assert_eq!(kinds(&paper)[0], "collision", "{paper}");
    assert_eq!(once["verdict"]["safe"], false);
    let bad = swerve(["plan", CROWDED, "--route-retries", "two"]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--route-retries"));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `--json` is the library's serialized decisions and metrics: per obstacle its ellipsoid as
/// the scene gave it, its route with the whole cost ring, its parameters; the modulated
/// path's clearance is the least of the obstacles' own.
#[test]
fn the_json_report_is_the_serialized_plan() {
    let dir = std::env::temp_dir().join(format!("swerve-plan-json-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let report = plan(&dir, &[]);
    let scene: Value = serde_json::from_str(&std::fs::read_to_string(CROWDED).unwrap()).unwrap();
    let obstacles = report["obstacles"].as_array().unwrap();
    assert_eq!(
        obstacles.len(),
        scene["obstacles"].as_array().unwrap().len()
    );
    for (o, s) in obstacles.iter().zip(scene["obstacles"].as_array().unwrap()) {
        assert_eq!(o["ellipsoid"]["center"], s["center"], "{o}");
        assert_eq!(o["ellipsoid"]["rotation"].as_array().unwrap().len(), 9);
        if o["engaged"] == true {
            // The route without its 72-direction ring (left out of the report).
            assert!(o["route"]["ring"].is_null(), "{o}");
            let omega = o["route"]["omega"].as_f64().unwrap();
            assert!((0.0..std::f64::consts::TAU).contains(&omega), "{o}");
            assert_eq!(o["route"]["detour"].as_array().unwrap().len(), 3);
            assert!(o["parameters"]["alpha"].as_f64().unwrap() > 0.0, "{o}");
        } else {
            assert!(o["route"].is_null() && o["parameters"].is_null(), "{o}");
        }
    }
    let least = obstacles
        .iter()
        .map(|o| o["min_clearance"].as_f64().unwrap())
        .fold(f64::INFINITY, f64::min);
    assert_eq!(report["modulated"]["min_clearance"].as_f64(), Some(least));
    for key in ["arrived", "overshoot", "length", "below_clearance"] {
        assert!(!report["preplanned"][key].is_null(), "{key}");
    }
    std::fs::remove_dir_all(&dir).ok();
}
