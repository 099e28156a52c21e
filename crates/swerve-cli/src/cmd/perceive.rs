//! `swerve perceive`: the perception pipeline (Sec. V-D) on a point-cloud file, printed as
//! JSON, optionally drawn. Per obstacle: the unified (dilated) ellipsoid every later step
//! uses (`center`, `semi_axes`, `rotation`, `residual`), the ellipsoid of the object alone
//! (`raw`) and its superquadric (`superquadric`, with `exponents` `[eps1, eps2]`).

use std::io::Write;
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Matrix3, Quaternion, Translation3, UnitQuaternion, Vector3};
use serde::Serialize;
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve::perception::dilation::EndEffectorBox;
use swerve::perception::{
    PerceivedObstacle, Perception, PerceptionOptions, PinholeIntrinsics, PointCloud, TablePlane,
    io, perceive,
};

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
/// A 3x3 matrix serialized by rows (its columns are the body's axes), as scene files take it.
struct Rows(Matrix3<f64>);

impl Serialize for Rows {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let m = &self.0;
        let rows: [[f64; 3]; 3] = std::array::from_fn(|i| [m[(i, 0)], m[(i, 1)], m[(i, 2)]]);
        rows.serialize(serializer)
    }
}

/// A posed shape as `swerve perceive` prints it.
#[derive(Serialize)]
struct Pose {
    center: Vector3<f64>,
    semi_axes: Vector3<f64>,
    rotation: Rows,
}

impl Pose {
    fn of(e: &Ellipsoid) -> Self {
        Self {
            center: e.center,
            semi_axes: e.semi_axes,
            rotation: Rows(e.rotation),
        }
    }
}

/// The fit of the object alone.
#[derive(Serialize)]
struct RawReport {
    #[serde(flatten)]
    pose: Pose,
    residual: f64,
}

/// The object's superquadric.
#[derive(Serialize)]
struct SuperquadricReport {
    center: Vector3<f64>,
    semi_axes: Vector3<f64>,
    exponents: [f64; 2],
    rotation: Rows,
    residual: f64,
}

/// One perceived obstacle: its unified ellipsoid, its fits.
#[derive(Serialize)]
struct ObstacleReport {
    #[serde(flatten)]
    pose: Pose,
    points: usize,
    residual: f64,
    completed: bool,
    raw: RawReport,
    #[serde(skip_serializing_if = "Option::is_none")]
    superquadric: Option<SuperquadricReport>,
}

impl ObstacleReport {
    fn new(o: &PerceivedObstacle) -> Self {
        Self {
            pose: Pose::of(&o.ellipsoid),
            points: o.points,
            residual: o.residual,
            completed: o.completed,
            raw: RawReport {
                pose: Pose::of(&o.raw.ellipsoid),
                residual: o.raw.residual,
            },
            superquadric: o.superquadric.as_ref().map(|fit| {
                let q = &fit.superquadric;
                SuperquadricReport {
                    center: q.center,
                    semi_axes: q.semi_axes,
                    exponents: [q.eps1, q.eps2],
                    rotation: Rows(q.rotation),
                    residual: fit.residual,
                }
            }),
        }
    }
}

/// What `swerve perceive` prints: the table (the library's [`TablePlane`]) and the obstacles.
#[derive(Serialize)]
struct PerceiveReport<'a> {
    table: Option<&'a TablePlane>,
    obstacles: Vec<ObstacleReport>,
}

/// Runs `swerve perceive`.
pub fn run(args: Args) -> CliResult {
    let options = options(&args)?;
    let cloud = io::read_path(&args.cloud, &PinholeIntrinsics::default())?;
    let perception = perceive(&cloud, &options).map_err(|e| e.in_file(&args.cloud))?;
    let report = PerceiveReport {
        table: perception.table.as_ref(),
        obstacles: perception
            .obstacles
            .iter()
            .map(ObstacleReport::new)
            .collect(),
    };
    // Written, not printed: a closed pipe is an error to report, not a panic.
    writeln!(
        std::io::stdout().lock(),
        "{}",
        serde_json::to_string_pretty(&report)?
    )?;
    if let Some(path) = &args.plot {
        plot(path, &cloud, &perception, options.camera_pose)?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

/// The perception options of `args`: the defaults with the camera pose, the end-effector's
/// box, the voxel size, the table and the seed given.
fn options(args: &Args) -> CliResult<PerceptionOptions> {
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
    Ok(options)
}

/// Draws the segmented `cloud` with `perception`'s ellipsoids and superquadrics at `path`, in
/// the world frame when `camera_pose` is given.
fn plot(
    path: &Path,
    cloud: &PointCloud,
    perception: &Perception,
    camera_pose: Option<Isometry3<f64>>,
) -> CliResult {
    let world = match camera_pose {
        Some(pose) => cloud.transformed(&pose),
        None => cloud.clone(),
    };
    let (up, names) = view_axes(perception.table.as_ref(), camera_pose.is_some());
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
    Ok(())
}

/// The figure's up direction and axis names. With a camera pose the views are the world's
/// (top view x-y, side view x-z, axes named so); without one they look along the table
/// normal when there is one, else along the camera's -y (image up), in the camera's frame.
fn view_axes(table: Option<&TablePlane>, in_world: bool) -> (Vector3<f64>, [&'static str; 3]) {
    match (table, in_world) {
        (_, true) => (Vector3::z(), ["world x [m]", "world y [m]", "world z [m]"]),
        (Some(t), false) => (
            t.normal,
            [
                "camera frame, across the table normal [m]",
                "camera frame, across the table normal [m]",
                "camera frame, along the table normal [m]",
            ],
        ),
        (None, false) => (
            -Vector3::y(),
            [
                "camera frame [m]",
                "camera frame [m]",
                "camera frame, image up [m]",
            ],
        ),
    }
}
