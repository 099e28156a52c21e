//! `swerve plan --joints`: a scene with a `robot` key, the Panda follows the modulated path
//! and its joint trajectory is written; a scene without one is a clear error.

mod common;

use common::{swerve, swerve_json};

const PANDA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../swerve-arm/panda");

fn scene(dir: &std::path::Path, robot: bool) -> std::path::PathBuf {
    let robot = if robot {
        format!(
            r#", "robot": {{"urdf": "{PANDA}/urdf/panda_collision.urdf", "srdf": "{PANDA}/srdf/panda.srdf",
                "base": {{"position": [0, 0, 0]}}, "tcp_link": "panda_hand_tcp", "initial": "ready"}}"#
        )
    } else {
        String::new()
    };
    let text = format!(
        r#"{{"start": [0.45, -0.25, 0.3], "goal": [0.45, 0.25, 0.3], "clearance": 0.1,
            "table": {{"normal": [0, 0, 1], "offset": 0}},
            "obstacles": [{{"type": "ellipsoid", "center": [0.45, 0.0, 0.22], "semi_axes": [0.05, 0.05, 0.08]}}]{robot}}}"#
    );
    let path = dir.join(if robot.is_empty() {
        "bare.json"
    } else {
        "arm.json"
    });
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn the_arm_follows_the_plan_and_writes_its_joints() {
    let dir = std::env::temp_dir().join(format!("swerve-joints-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let joints = dir.join("out/joints.csv");
    let out = swerve([
        "plan".as_ref(),
        scene(&dir, true).as_os_str(),
        "--out".as_ref(),
        dir.join("traj.csv").as_os_str(),
        "--joints".as_ref(),
        joints.as_os_str(),
        "--plot".as_ref(),
        dir.join("plan.png").as_os_str(),
        // The hand's box leaves the planner 0.044 m of the 0.1 m asked between the table and
        // the obstacle: the verdict fails the plan; the joints are what this test checks.
        "--allow-unsafe".as_ref(),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(std::fs::metadata(dir.join("plan_arm.png")).unwrap().len() > 10_000);
    assert!(
        stdout.contains("panda_link4") && stdout.contains("tracking error"),
        "{stdout}"
    );
    let text = std::fs::read_to_string(&joints).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("t,q1,q2,q3,q4,q5,q6,q7,x,y,z"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert!(rows.len() > 100);
    // The fourth joint's limits, [-3.0718, -0.0698], hold; the last row is near the goal's
    // box centre (the path is the hand box's centre).
    assert!(
        rows.iter()
            .all(|r| r.len() == 11 && r[4] >= -3.0718 && r[4] <= -0.0698)
    );
    let last = rows.last().unwrap();
    assert!(
        (last[8] - 0.45).abs() < 0.03 && (last[9] - 0.25).abs() < 0.03,
        "{last:?}"
    );
    // No temporary file is left beside it.
    let left: Vec<_> = std::fs::read_dir(dir.join("out")).unwrap().collect();
    assert_eq!(left.len(), 1);

    let bare = swerve([
        "plan".as_ref(),
        scene(&dir, false).as_os_str(),
        "--out".as_ref(),
        dir.join("traj.csv").as_os_str(),
        "--joints".as_ref(),
        joints.as_os_str(),
    ]);
    assert!(!bare.status.success());
    assert!(String::from_utf8_lossy(&bare.stderr).contains("robot"));
    // With --json, the plan's JSON alone goes to standard output, the joints still written.
    std::fs::remove_file(&joints).unwrap();
    let report = swerve_json([
        "plan".as_ref(),
        scene(&dir, true).as_os_str(),
        "--out".as_ref(),
        dir.join("traj.csv").as_os_str(),
        "--json".as_ref(),
        "--joints".as_ref(),
        joints.as_os_str(),
        "--allow-unsafe".as_ref(),
    ]);
    assert_eq!(report["modulated"]["collisions"], 0, "{report}");
    assert!(joints.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}
