//! `swerve plan --batch`: scenes of one stem write distinct outputs, each result is printed as
//! it finishes, a finished batch resumes to nothing, and a batch killed with `kill -9` leaves
//! complete files only (and resumes to the bytes an uninterrupted batch writes).

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::swerve;
use serde_json::{Value, json};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("swerve-batch-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A one-obstacle scene whose ball sits `offset` off the baseline.
fn scene(offset: f64) -> Value {
    json!({"start": [0, 0, 0], "goal": [1, 0, 0], "clearance": 0.1,
           "obstacles": [{"type": "ellipsoid", "center": [0.5, offset, 0.0],
                          "semi_axes": [0.08, 0.08, 0.08]}]})
}

/// Output files of a folder (hidden temporaries left aside), sorted.
fn outputs(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .map(|r| {
            r.map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .filter(|n| !n.starts_with('.'))
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    names
}

fn batch(scenes: &Path, out: &Path, flags: &[&str]) -> (i32, String) {
    let mut args = vec![
        "plan".to_string(),
        "--batch".into(),
        scenes.display().to_string(),
        "--out".into(),
        out.display().to_string(),
    ];
    args.extend(flags.iter().map(|f| f.to_string()));
    let o = swerve(&args);
    (
        o.status.code().unwrap(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
    )
}

/// `x.json` and `x.toml` (different scenes) write `x.json.csv` and `x.toml.csv`, each the
/// bytes its scene planned alone writes; the second run skips both, `--force` plans again.
#[test]
fn scenes_of_one_stem_write_their_own_outputs_and_a_batch_resumes() {
    let dir = scratch("stem");
    let scenes = dir.join("scenes");
    std::fs::create_dir_all(&scenes).unwrap();
    std::fs::write(scenes.join("x.json"), scene(0.03).to_string()).unwrap();
    std::fs::write(
        scenes.join("x.toml"),
        "start = [0, 0, 0]\ngoal = [1, 0, 0]\nclearance = 0.1\n[[obstacles]]\n\
         type = \"ellipsoid\"\ncenter = [0.5, -0.04, 0.0]\nsemi_axes = [0.08, 0.08, 0.08]\n",
    )
    .unwrap();
    let out = dir.join("out");
    let (code, stdout) = batch(&scenes, &out, &["--json"]);
    assert_eq!(code, 0, "{stdout}");
    assert_eq!(outputs(&out), ["x.json.csv", "x.toml.csv"]);
    let lines: Vec<Value> = stdout
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 3, "{stdout}");
    assert!(
        lines[..2].iter().all(|l| l["status"] == "passed"),
        "{stdout}"
    );
    assert_eq!(lines[2]["summary"]["passed"], 2);
    for name in ["x.json", "x.toml"] {
        let alone = dir.join(format!("{name}.alone.csv"));
        let o = swerve([
            "plan".to_string(),
            scenes.join(name).display().to_string(),
            "--out".into(),
            alone.display().to_string(),
        ]);
        assert!(o.status.success());
        assert_eq!(
            std::fs::read(out.join(format!("{name}.csv"))).unwrap(),
            std::fs::read(&alone).unwrap(),
            "{name}"
        );
    }
    let (code, stdout) = batch(&scenes, &out, &[]);
    assert_eq!(code, 0);
    assert_eq!(stdout.matches("skipped").count(), 3, "{stdout}");
    assert!(stdout.contains("2 skipped"), "{stdout}");
    let (code, stdout) = batch(&scenes, &out, &["--force"]);
    assert_eq!(code, 0);
    assert!(
        stdout.contains("2 passed") && stdout.contains("0 skipped"),
        "{stdout}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Two scenes whose outputs would differ only in case are refused before any work.
#[test]
fn outputs_that_would_collide_are_an_error_before_any_work() {
    let dir = scratch("case");
    let scenes = dir.join("scenes");
    std::fs::create_dir_all(&scenes).unwrap();
    std::fs::write(scenes.join("a.json"), scene(0.03).to_string()).unwrap();
    std::fs::write(scenes.join("A.json"), scene(0.03).to_string()).unwrap();
    let out = dir.join("out");
    let o = swerve([
        "plan".to_string(),
        "--batch".into(),
        scenes.display().to_string(),
        "--out".into(),
        out.display().to_string(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("would write the same outputs"), "{stderr}");
    assert!(!out.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Whether `bytes` is a whole trajectory CSV: the header, rows of 7 numbers, a final newline,
/// and time stamps that increase.
fn complete_csv(bytes: &[u8]) -> bool {
    let Ok(text) = std::str::from_utf8(bytes) else {
        return false;
    };
    let mut lines = text.lines();
    let header_ok = lines.next() == Some("t,x,y,z,vx,vy,vz");
    let mut last = f64::NEG_INFINITY;
    let rows_ok = lines.all(|l| {
        let v: Vec<f64> = l.split(',').filter_map(|w| w.parse().ok()).collect();
        let ok = v.len() == 7 && v[0] > last;
        last = v.first().copied().unwrap_or(last);
        ok
    });
    header_ok && rows_ok && text.ends_with('\n')
}

/// A batch killed with `kill -9` once its first outputs exist: every output there is whole
/// (the bytes an uninterrupted batch writes), every result it printed names a whole file, and
/// running it again completes the rest.
#[test]
fn a_batch_killed_mid_run_leaves_no_partial_file() {
    let dir = scratch("kill");
    let scenes = dir.join("scenes");
    std::fs::create_dir_all(&scenes).unwrap();
    let n = 40;
    for i in 0..n {
        let offset = -0.06 + 0.003 * i as f64;
        std::fs::write(
            scenes.join(format!("s{i:02}.json")),
            scene(offset).to_string(),
        )
        .unwrap();
    }
    let reference = dir.join("reference");
    let (code, stdout) = batch(&scenes, &reference, &["--allow-unsafe"]);
    assert_eq!(code, 0, "{stdout}");
    assert_eq!(outputs(&reference).len(), n);

    let out = dir.join("out");
    let mut child = Command::new(env!("CARGO_BIN_EXE_swerve"))
        .args(["plan", "--allow-unsafe", "--batch"])
        .arg(&scenes)
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let started = Instant::now();
    while outputs(&out).len() < 3 && started.elapsed() < Duration::from_secs(120) {
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap(); // SIGKILL: no destructor, no flush runs
    let printed = child.wait_with_output().unwrap();
    let done = outputs(&out);
    eprintln!("{} of {n} outputs when killed", done.len());
    assert!(!done.is_empty() && done.len() < n, "{} of {n}", done.len());
    for name in &done {
        let bytes = std::fs::read(out.join(name)).unwrap();
        assert!(complete_csv(&bytes), "{name} is cut short");
        assert_eq!(
            bytes,
            std::fs::read(reference.join(name)).unwrap(),
            "{name}"
        );
    }
    let stdout = String::from_utf8_lossy(&printed.stdout);
    for line in stdout
        .lines()
        .filter_map(|l| l.strip_prefix("trajectory: "))
    {
        let bytes = std::fs::read(line).unwrap();
        assert!(complete_csv(&bytes), "{line}");
    }
    // Only hidden temporaries may be left beside the outputs.
    for e in std::fs::read_dir(&out).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(
            done.contains(&name) || (name.starts_with('.') && name.contains(".tmp")),
            "{name}"
        );
    }
    let (code, stdout) = batch(&scenes, &out, &["--allow-unsafe"]);
    assert_eq!(code, 0, "{stdout}");
    assert!(
        stdout.contains(&format!("{} skipped", done.len())),
        "{stdout}"
    );
    assert_eq!(outputs(&out), outputs(&reference));
    for name in outputs(&reference) {
        assert_eq!(
            std::fs::read(out.join(&name)).unwrap(),
            std::fs::read(reference.join(&name)).unwrap(),
            "{name}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
