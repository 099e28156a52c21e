//! `swerve plan --plot` with `--frame` and `--view`: the figure names its frame's axes, an SVG
//! is written for a `.svg` path, and a malformed view is an error naming the flag.

mod common;

use common::swerve;

fn scene(dir: &std::path::Path) -> std::path::PathBuf {
    let path = dir.join("scene.json");
    std::fs::write(
        &path,
        r#"{"start": [0.67, -0.19, 0.14], "goal": [0.40, 0.20, 0.17], "clearance": 0.05,
            "table": {"normal": [0, 0, 1], "offset": 0},
            "obstacles": [{"type": "ellipsoid", "center": [0.54, 0.0, 0.12], "semi_axes": [0.04, 0.05, 0.08]}]}"#,
    )
    .unwrap();
    path
}

fn plot(dir: &std::path::Path, name: &str, extra: &[&str]) -> (std::process::Output, String) {
    let svg = dir.join(name);
    let mut args = vec![
        "plan".to_string(),
        scene(dir).display().to_string(),
        "--out".into(),
        dir.join("t.csv").display().to_string(),
        "--plot".into(),
        svg.display().to_string(),
    ];
    args.extend(extra.iter().map(|s| s.to_string()));
    let out = swerve(&args);
    (out, std::fs::read_to_string(&svg).unwrap_or_default())
}

#[test]
fn figures_name_their_frame() {
    let dir = std::env::temp_dir().join(format!("swerve-figure-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (out, world) = plot(&dir, "world.svg", &[]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for text in [
        "world x [m]",
        "world y [m]",
        "world z [m]",
        "3-D view, world frame",
    ] {
        assert!(world.contains(text), "no `{text}` in the world figure");
    }
    let (out, local) = plot(&dir, "local.svg", &["--frame", "local", "--view", "-60,20"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for text in ["local x (start -&gt; goal) [m]", "az -60, el 20"] {
        assert!(local.contains(text), "no `{text}` in the local figure");
    }
    let (out, _) = plot(&dir, "bad.svg", &["--view", "10"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--view"));
    let (out, _) = plot(&dir, "bad.svg", &["--frame", "camera"]);
    assert!(!out.status.success());
    std::fs::remove_dir_all(&dir).ok();
}
