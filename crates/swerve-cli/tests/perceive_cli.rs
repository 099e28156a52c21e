//! `swerve perceive` end to end: the JSON it prints for PCL's milk carton, and a clear error
//! for a file that is not a cloud.

mod common;

use common::{swerve, swerve_json};
use serde_json::Value;

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/");

fn matrix(v: &Value) -> nalgebra::Matrix3<f64> {
    let rows: Vec<Vec<f64>> = serde_json::from_value(v.clone()).unwrap();
    nalgebra::Matrix3::from_fn(|i, j| rows[i][j])
}

fn vector(v: &Value) -> nalgebra::Vector3<f64> {
    let values: Vec<f64> = serde_json::from_value(v.clone()).unwrap();
    nalgebra::Vector3::from_column_slice(&values)
}

#[test]
fn prints_the_unified_ellipsoid_the_raw_ellipsoid_and_the_superquadric() {
    let report = swerve_json(["perceive", &format!("{DATA}pcl/milk.pcd"), "--no-table"]);
    assert!(report["table"].is_null());
    let obstacles = report["obstacles"].as_array().unwrap();
    assert_eq!(obstacles.len(), 1);
    let o = &obstacles[0];
    assert_eq!(o["points"], 13_704);
    // One carton, which its superquadric fits within millimetres: it stands for the far side.
    assert_eq!(o["completed"], true);
    for shape in [o, &o["raw"], &o["superquadric"]] {
        let r = matrix(&shape["rotation"]);
        assert!(
            (r.transpose() * r - nalgebra::Matrix3::identity())
                .abs()
                .max()
                < 1e-9
        );
        assert!((r.determinant() - 1.0).abs() < 1e-9);
        assert!(shape["residual"].as_f64().unwrap() < 0.02);
    }
    // The unified ellipsoid holds the raw one's centre; the dilation makes it bigger.
    let unified = vector(&o["semi_axes"]);
    let raw = vector(&o["raw"]["semi_axes"]);
    assert!(unified.max() > raw.max());
    // The carton's superquadric: box-like exponents, its length about the carton's 0.245 m.
    let s = &o["superquadric"];
    let exponents: Vec<f64> = serde_json::from_value(s["exponents"].clone()).unwrap();
    assert!(
        exponents.iter().all(|e| (0.1..=0.6).contains(e)),
        "{exponents:?}"
    );
    let length = 2.0 * vector(&s["semi_axes"]).max();
    assert!((length - 0.245).abs() < 0.03, "{length}");
}

#[test]
fn a_file_that_is_no_cloud_is_a_clear_error() {
    let output = swerve([
        "perceive",
        concat!(env!("CARGO_MANIFEST_DIR"), "/Cargo.toml"),
    ]);
    assert!(!output.status.success());
    let message = String::from_utf8_lossy(&output.stderr);
    assert!(
        message.contains("Cargo.toml") && message.contains("known format"),
        "{message}"
    );
    assert!(output.stdout.is_empty());
}
