//! A URDF that is missing, malformed or has no path from the base to the TCP is an error
//! naming the problem; the SRDF's poses and the scene's checks likewise.

use swerve::Error;
use swerve_arm::model::Robot;

const URDF: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/panda/urdf/panda_collision.urdf"
);

fn text() -> String {
    std::fs::read_to_string(URDF).unwrap()
}

#[test]
fn a_missing_file_names_the_file() {
    let err = Robot::from_urdf_file("no/such/robot.urdf", "tcp").unwrap_err();
    assert!(matches!(err, Error::Io { .. }), "{err}");
    assert!(err.to_string().contains("no/such/robot.urdf"), "{err}");
}

#[test]
fn a_malformed_file_is_a_format_error_naming_it() {
    let broken = text().replace("</robot>", "");
    let err = Robot::from_urdf_str(&broken, "broken.urdf", None, "panda_hand_tcp").unwrap_err();
    assert!(matches!(err, Error::Format { format: "URDF", .. }), "{err}");
    assert!(
        err.to_string().contains("broken.urdf") && err.to_string().contains("malformed"),
        "{err}"
    );
    let err = Robot::from_urdf_str("not xml at all", "junk.urdf", None, "x").unwrap_err();
    assert!(matches!(err, Error::Format { .. }), "{err}");
}

#[test]
fn no_path_from_base_to_tcp_names_both_links() {
    // A TCP link above the base link.
    let err = Robot::from_urdf_str(&text(), "panda.urdf", Some("panda_link3"), "panda_link1")
        .unwrap_err();
    let s = err.to_string();
    assert!(matches!(err, Error::Format { .. }), "{s}");
    assert!(
        s.contains("no path") && s.contains("panda_link3") && s.contains("panda_link1"),
        "{s}"
    );
    // A robot cut in two: the joint between link 4 and link 5 removed.
    let start = text().find("<joint name=\"panda_joint5\"").unwrap();
    let end = start + text()[start..].find("</joint>").unwrap() + "</joint>".len();
    let cut = format!("{}{}", &text()[..start], &text()[end..]);
    let err =
        Robot::from_urdf_str(&cut, "cut.urdf", Some("panda_link0"), "panda_hand_tcp").unwrap_err();
    assert!(
        err.to_string()
            .contains("no path from the base link `panda_link0` to the TCP link `panda_hand_tcp`"),
        "{err}"
    );
    // Without naming the base, the cut leaves two roots: that is said.
    let err = Robot::from_urdf_str(&cut, "cut.urdf", None, "panda_hand_tcp").unwrap_err();
    assert!(err.to_string().contains("several root links"), "{err}");
    // An unknown TCP link.
    let err = Robot::from_urdf_str(&text(), "panda.urdf", None, "panda_nose").unwrap_err();
    assert!(
        err.to_string().contains("`panda_nose` is not in the file"),
        "{err}"
    );
}

#[test]
fn mesh_collisions_and_bad_limits_are_errors() {
    let mesh = concat!(env!("CARGO_MANIFEST_DIR"), "/panda/urdf/panda.urdf");
    let err = Robot::from_urdf_file(mesh, "panda_hand_tcp").unwrap_err();
    assert!(
        err.to_string().contains("panda_link0") && err.to_string().contains("primitive"),
        "{err}"
    );
    let bad = text().replacen(
        "lower=\"-2.8973\" upper=\"2.8973\"",
        "lower=\"1\" upper=\"-1\"",
        1,
    );
    let err = Robot::from_urdf_str(&bad, "bad.urdf", None, "panda_hand_tcp").unwrap_err();
    assert!(err.to_string().contains("panda_joint1"), "{err}");
}

#[test]
fn the_srdf_poses_are_checked() {
    let robot = Robot::from_urdf_file(URDF, "panda_hand_tcp").unwrap();
    assert!(robot.named_pose("ready").is_err());
    let srdf = r#"<robot name="panda"><group_state name="up" group="arm"><joint name="panda_joint4" value="-0.1"/></group_state></robot>"#;
    let with = robot.clone().with_srdf_str(srdf, "up.srdf").unwrap();
    let up = with.named_pose("up").unwrap();
    assert_eq!(up[3], -0.1);
    // Joints the state leaves out are at 0 clamped into their limits.
    assert_eq!(up[0], 0.0);
    let err = with.named_pose("down").unwrap_err().to_string();
    assert!(err.contains("down") && err.contains("up"), "{err}");
    let outside = srdf.replace("-0.1", "1.0");
    let err = robot
        .clone()
        .with_srdf_str(&outside, "out.srdf")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("out.srdf") && err.contains("panda_joint4"),
        "{err}"
    );
    assert!(robot.with_srdf_str("<robot", "cut.srdf").is_err());
}
