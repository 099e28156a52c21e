//! `swerve perceive`: the perception pipeline (Sec. V-D) on a point-cloud file, printed as
//! JSON, optionally drawn. Per obstacle: the unified (dilated) ellipsoid every later step
//! uses (`center`, `semi_axes`, `rotation`, `residual`), the ellipsoid of the object alone
//! (`raw`) and its superquadric (`superquadric`, with `exponents` `[eps1, eps2]`).

use std::io::Write;
use std::path::PathBuf;

use nalgebra::{Isometry3, Matrix3, Quaternion, Translation3, UnitQuaternion, Vector3};
use serde_json::json;
use swerve::perception::dilation::EndEffectorBox;
use swerve::perception::{PerceptionOptions, PinholeIntrinsics, io, perceive};

use crate::CliResult;

/// Arguments of `swerve perceive`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The cloud: PCD, PLY, XYZ/CSV, or a 16-bit PNG depth image in millimetres (read with
    /// Kinect intrinsics: 640 x 480, f = 525 px).
    pub cloud: PathBuf,
    /// Camera pose in the world, `x,y,z,qw,qx,qy,qz` (camera frame -> world frame): results
    /// are printed in the world frame.
    #[arg(long, value_name = "x,y,z,qw,qx,qy,qz")]
    pub camera_pose: Option<String>,
    /// Half-extents of the end-effector's box `hx,hy,hz` (m), axes of the output frame.
    #[arg(long, value_name = "hx,hy,hz")]
    pub ee_box: Option<String>,
    /// Voxel size of the down-sampling (m).
    #[arg(long, value_name = "m")]
    pub voxel: Option<f64>,
    /// The cloud holds objects only: cluster every point, look for no table.
    #[arg(long)]
    pub no_table: bool,
    /// Seed of the RANSAC sampling.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Draw the segmented cloud, the unified ellipsoids and (dashed) the superquadrics (top,
    /// side and 3-D views; in the world frame with `--camera-pose`, axes named so) into this
    /// PNG, or SVG for a path ending in `.svg`.
    #[arg(long, value_name = "out.png|.svg")]
    pub plot: Option<PathBuf>,
}

/// Parses `n` comma-separated finite numbers.
fn numbers(what: &str, text: &str, n: usize) -> CliResult<Vec<f64>> {
    let values: Vec<f64> = text
        .split(',')
        .map(|w| w.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("--{what} `{text}`: {e}"))?;
    if values.len() != n || values.iter().any(|v| !v.is_finite()) {
        return Err(
            format!("--{what} `{text}`: expected {n} finite comma-separated numbers").into(),
        );
    }
    Ok(values)
}

/// A 3x3 matrix as its rows.
fn rows(m: &Matrix3<f64>) -> Vec<[f64; 3]> {
    (0..3).map(|i| [m[(i, 0)], m[(i, 1)], m[(i, 2)]]).collect()
}

/// Runs `swerve perceive`.
pub fn run(args: Args) -> CliResult {
    let mut options = PerceptionOptions::default();
    if let Some(text) = &args.camera_pose {
        let v = numbers("camera-pose", text, 7)?;
        let q = Quaternion::new(v[3], v[4], v[5], v[6]);
        if q.norm() < 1e-9 {
            return Err("--camera-pose: the quaternion is zero".into());
        }
        options.camera_pose = Some(Isometry3::from_parts(
            Translation3::new(v[0], v[1], v[2]),
            UnitQuaternion::from_quaternion(q),
        ));
    }
    if let Some(text) = &args.ee_box {
        let v = numbers("ee-box", text, 3)?;
        options.end_effector = EndEffectorBox::axis_aligned(Vector3::new(v[0], v[1], v[2]));
    }
    if let Some(voxel) = args.voxel {
        options.segmentation.voxel_size = voxel;
    }
    options.segmentation.detect_table = !args.no_table;
    options.segmentation.plane.seed = args.seed;

    let cloud = io::read_path(&args.cloud, &PinholeIntrinsics::default())?;
    let perception = perceive(&cloud, &options).map_err(|e| e.in_file(&args.cloud))?;
    let obstacles: Vec<_> = perception
        .obstacles
        .iter()
        .map(|o| {
            let e = &o.raw.ellipsoid;
            let mut obstacle = json!({
                "center": o.ellipsoid.center.as_slice(),
                "semi_axes": o.ellipsoid.semi_axes.as_slice(),
                "rotation": rows(&o.ellipsoid.rotation),
                "points": o.points,
                "residual": o.residual,
                "completed": o.completed,
                "raw": {
                    "center": e.center.as_slice(),
                    "semi_axes": e.semi_axes.as_slice(),
                    "rotation": rows(&e.rotation),
                    "residual": o.raw.residual,
                },
            });
            if let Some(fit) = &o.superquadric {
                let s = &fit.superquadric;
                obstacle["superquadric"] = json!({
                    "center": s.center.as_slice(),
                    "semi_axes": s.semi_axes.as_slice(),
                    "exponents": [s.eps1, s.eps2],
                    "rotation": rows(&s.rotation),
                    "residual": fit.residual,
                });
            }
            obstacle
        })
        .collect();
    let table = perception
        .table
        .map(|t| json!({"normal": t.normal.as_slice(), "offset": t.offset, "inliers": t.inliers}));
    let report = json!({"table": table, "obstacles": obstacles});
    // Written, not printed: a closed pipe is an error to report, not a panic.
    writeln!(
        std::io::stdout().lock(),
        "{}",
        serde_json::to_string_pretty(&report)?
    )?;

    if let Some(path) = &args.plot {
        let world = match options.camera_pose {
            Some(pose) => cloud.transformed(&pose),
            None => cloud.clone(),
        };
        // With a camera pose the views are the world's (top view x-y, side view x-z, axes
        // named so); without one they look along the table normal when there is one, else
        // along the camera's -y (image up), in the camera's frame.
        let (up, names) = match (&perception.table, options.camera_pose) {
            (_, Some(_)) => (Vector3::z(), ["world x [m]", "world y [m]", "world z [m]"]),
            (Some(t), None) => (
                t.normal,
                [
                    "camera frame, across the table normal [m]",
                    "camera frame, across the table normal [m]",
                    "camera frame, along the table normal [m]",
                ],
            ),
            (None, None) => (
                -Vector3::y(),
                [
                    "camera frame [m]",
                    "camera frame [m]",
                    "camera frame, image up [m]",
                ],
            ),
        };
        let ellipsoids: Vec<_> = perception.obstacles.iter().map(|o| o.ellipsoid).collect();
        // Drawn only when every obstacle has one (the colours follow the obstacles' order).
        let superquadrics: Option<Vec<_>> = perception
            .obstacles
            .iter()
            .map(|o| o.superquadric.map(|fit| fit.superquadric))
            .collect();
        swerve_eval::plot::cloud::draw_segmented_cloud_named(
            path,
            world.points(),
            &perception.labels,
            &ellipsoids,
            superquadrics.as_deref().unwrap_or(&[]),
            &up,
            names,
            (2100, 700),
        )?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}
