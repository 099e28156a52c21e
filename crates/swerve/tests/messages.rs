//! Errors that help: they name the key and the file, say what is accepted, and never echo more
//! than a short excerpt of the input. The cases are those a hostile reading found unhelpful.

use swerve::Error;
use swerve::action::demonstration::Demonstration;
use swerve::io::ReadLimits;
use swerve::scene::Scene;

fn scene_error(text: &str) -> Error {
    Scene::parse_json(text, "s.json").unwrap_err()
}

fn with_rotation(rotation: &str) -> String {
    format!(
        r#"{{"start": [0,0,0], "goal": [1,0,0], "obstacles": [{{"type": "ellipsoid",
        "center": [0.5,0,0], "semi_axes": [0.1,0.1,0.1], "rotation": {rotation}}}]}}"#
    )
}

#[test]
fn a_rotation_of_neither_form_says_which_forms_are_accepted() {
    for (rotation, what) in [
        (r#"{"x": 0, "y": 0, "z": 0}"#, "quaternion without `w`"),
        (r#"{"w": 1, "x": 0}"#, "quaternion without `y`, `z`"),
        (
            r#"{"w": 1, "x": 0, "y": 0, "z": 0, "s": 1}"#,
            "unknown key `s`",
        ),
        ("[[1,0,0],[0,1,0]]", "2 rows"),
        ("[[1,0,0],[0,1,0],[0,0,1],[0,0,0]]", "more than 3 rows"),
        ("[[1,0],[0,1,0],[0,0,1]]", "row 0 has 2 entries"),
        ("[1,0,0]", "a row of 3 numbers"),
        (r#""identity""#, "3x3 matrix"),
    ] {
        let e = scene_error(&with_rotation(rotation));
        assert!(matches!(e, Error::Format { .. }), "{e:?}");
        let text = e.to_string();
        // The tagged obstacle hides the path below `obstacles[0]`; the message names the key.
        assert!(
            text.contains("obstacles[0]") && text.contains("`rotation`"),
            "{rotation}: {text}"
        );
        assert!(text.contains(what), "{rotation}: {text}");
        assert!(
            text.contains("3x3 matrix") && text.contains("quaternion"),
            "{rotation}: {text}"
        );
        assert!(!text.contains("untagged"), "{text}");
    }
    // The forms still read.
    Scene::parse_json(&with_rotation(r#"{"w": 1, "x": 0, "y": 0, "z": 0}"#), "q").unwrap();
    Scene::parse_json(&with_rotation("[[1,0,0],[0,1,0],[0,0,1]]"), "m").unwrap();
    let toml = "start = [0,0,0]\ngoal = [1,0,0]\n[[obstacles]]\ntype = \"ellipsoid\"\n\
                center = [0.5,0,0]\nsemi_axes = [0.1,0.1,0.1]\nrotation = { x = 0, y = 0, z = 1 }\n";
    let e = Scene::parse_toml(toml, "t.toml").unwrap_err().to_string();
    assert!(e.contains("without `w`") && e.contains("`rotation`"), "{e}");
}

#[test]
fn text_after_a_json_scene_is_refused() {
    let e = scene_error(r#"{"start": [0,0,0], "goal": [1,0,0]} {"start": [5,5,5]}"#);
    assert!(matches!(e, Error::Format { .. }), "{e:?}");
    assert!(e.to_string().contains("text after the scene"), "{e}");
    Scene::parse_json("{\"start\": [0,0,0], \"goal\": [1,0,0]}\n\n  ", "s").unwrap();
}

#[test]
fn a_huge_clearance_is_an_error_naming_requested_clearance() {
    // The older key `clearance` is read as `requested_clearance`, and named so.
    match scene_error(r#"{"start": [0,0,0], "goal": [1,0,0], "clearance": 1e300}"#) {
        Error::InvalidInput { what, why } => {
            assert_eq!(what, "requested_clearance");
            assert!(why.contains("1e300") && why.contains("[0, 100] m"), "{why}");
        }
        other => panic!("{other:?}"),
    }
}

/// A 200 kB line, a 300 kB key and a 300 kB path are cut to a short excerpt of both ends.
#[test]
fn messages_echo_only_an_excerpt() {
    let line = format!("0,1{},0,0\n", "x".repeat(200_000));
    let csv = format!("t,x,y,z\n{line}{line}{line}");
    let e = Demonstration::<3>::from_csv_str(&csv, "long.csv").unwrap_err();
    let text = e.to_string();
    assert!(text.len() < 1000, "{} bytes", text.len());
    assert!(
        text.contains("long.csv") && text.contains("bytes left out"),
        "{text}"
    );

    let key = "k".repeat(300_000);
    let e = scene_error(&format!(
        r#"{{"start": [0,0,0], "goal": [1,0,0], "{key}": 1}}"#
    ));
    assert!(e.to_string().len() < 1000);

    let path = format!("/{}", "d".repeat(300_000));
    let text = format!(r#"{{"start": [0,0,0], "goal": [1,0,0], "demonstration": "{path}"}}"#);
    let scene = Scene::parse_json(&text, "s.json").unwrap();
    let e = scene.check_files(&ReadLimits::default()).unwrap_err();
    assert!(e.to_string().len() < 1000, "{}", e.to_string().len());
}
