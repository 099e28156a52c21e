//! `swerve X | head`: every command that reports on standard output ends quietly, with status
//! 0, when its reader has gone before the report is written (a `println!` would panic on the
//! closed pipe and end with status 101 and a backtrace hint).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// A fresh scratch folder for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "swerve-cli-closed-stdout-{name}-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs `swerve args` in `dir` with its standard output closed before it writes anything;
/// returns the status and what it wrote on standard error.
fn run_closed(dir: &Path, args: &[&str]) -> (Option<i32>, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_swerve"))
        .args(args)
        .current_dir(dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The run ended as a closed pipe should end it: status 0, nothing on standard error.
fn assert_quiet(what: &str, (code, stderr): (Option<i32>, String)) {
    assert_eq!(code, Some(0), "{what}: {stderr}");
    assert!(!stderr.contains("panicked"), "{what}: {stderr}");
}

#[test]
fn rollout_ends_quietly() {
    let dir = scratch("rollout");
    assert_quiet(
        "rollout",
        run_closed(&dir, &["rollout", "--example", "--out", "r.csv"]),
    );
    // The trajectory was written before the summary was printed.
    assert!(dir.join("r.csv").is_file());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn sweep_merge_and_train_end_quietly() {
    let dir = scratch("sweep");
    let sweep = ["sweep", "--ellipses", "4", "--grid", "5", "--out", "sw"];
    assert_quiet("sweep", run_closed(&dir, &sweep));
    assert!(dir.join("sw").is_dir());
    assert_quiet("sweep merge", run_closed(&dir, &["sweep", "merge", "sw"]));
    let train = [
        "train",
        "--data",
        "sw",
        "--out",
        "m.json",
        "--hidden",
        "2",
        "--epochs",
        "2",
        "--max-fit-rows",
        "200",
    ];
    assert_quiet("train", run_closed(&dir, &train));
    std::fs::remove_dir_all(&dir).unwrap();
}
