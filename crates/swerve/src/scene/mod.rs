//! The scene file: what a user writes to ask for a plan (TOML or JSON, one schema).
//!
//! ```json
//! {"start": [0,0,0], "goal": [1,0,0], "requested_clearance": 0.15,
//!  "obstacles": [{"type": "ellipsoid", "center": [0.5,0.05,0], "semi_axes": [0.1,0.08,0.06],
//!                 "rotation": [[1,0,0],[0,1,0],[0,0,1]]}]}
//! ```
//!
//! Keys (all lengths in metres, all coordinates in the world frame):
//! - `start`, `goal`: `[x, y, z]`; required without a demonstration, else the
//!   demonstration's own first and last positions by default.
//! - `requested_clearance`: the requested clearance `Delta` (default 0.15; the older key
//!   `clearance` is read too).
//! - `end_effector`: `{ "size": [x, y, z] }`, the edge lengths of the box approximating the
//!   end-effector (Sec. IV-B). With it, obstacles are dilated by the box (clouds before the
//!   fit; ellipsoids through dense samples of their surface, dilated and re-fitted the same way);
//!   without it, ellipsoid obstacles are taken as already dilated.
//! - `demonstration`: a CSV demonstration (`t,x,y,z[,...]`), as a path, a list of paths
//!   (several demonstrations of one motion, learned together), or
//!   `{"paths": [...], "plane": {"origin", "x_axis", "y_axis"}}` for planar CSVs (`t,u,v`, e.g.
//!   the LASA shapes) put on that plane in the world (`plane` omitted: 3-D CSVs); default a
//!   minimum-jerk straight line.
//! - `obstacles`: a list of `{"type": "ellipsoid", "center", "semi_axes", "rotation"?}` or
//!   `{"type": "cloud", "path", "format"?}`. `rotation` is a 3x3 matrix listed by rows whose
//!   columns are the ellipsoid's axes in the world, or a unit quaternion
//!   `{"w", "x", "y", "z"}`. Any obstacle may also move or appear: `appears_at` and
//!   `vanishes_at` (s), and either `velocity` (`[vx, vy, vz]` m/s, constant, from where it
//!   is at `t = 0`) or `waypoints` (`[[t, x, y, z], ...]`, its centre linear between them,
//!   times increasing; a cloud's objects move rigidly by the waypoints' displacement from
//!   the first). A scene with any of them is executed as a closed loop (`swerve plan`).
//! - `perception`: `{"rate", "latency"}`, how often (Hz, default 30) and how late (s,
//!   default one frame) perception sees obstacles that move or appear.
//! - `depth`: `{"path", "intrinsics": {"width", "height", "fx", "fy", "cx", "cy"},
//!   "camera_pose": {"position", "rotation"}}`: a 16-bit depth PNG in millimetres seen from a
//!   camera pose (camera frame: x right, y down, z forward). With `"frames": "dir/f*.png"`
//!   and `"rate"` (Hz) instead of `path`: a stream of such frames, frame `i` taken at
//!   `i / rate` s, each perceived and its obstacles tracked (an obstacle keeps its identity
//!   while it moves), executed as a closed loop.
//! - `table`: `{"normal", "offset"}`, the plane `normal . p + offset = 0` (Hessian normal
//!   form, as `swerve perceive` prints it) with the normal pointing up into free space.
//! - `workspace`: `{"type": "box", "min", "max"}` or `{"type": "sphere", "center", "radius"}`.
//! - `dt`: the control period (default 0.005 s).
//! - `robot`: `{"urdf", "srdf"?, "base"?: {"position", "rotation"?}, "tcp_link", "initial"?:
//!   "ready" | [q1, ..]}`, the arm that executes the path (read by the `swerve-arm` crate, not
//!   here): its URDF (primitive collision geometry), the SRDF with its named poses, the base's
//!   pose in the world (default the origin), the TCP link, and the initial joint values, a
//!   named pose of the SRDF (default `ready`) or one value per joint.
//!
//! Unknown keys and bad values are errors that name the key. Relative paths are resolved
//! against the scene file's folder.

pub mod stream;
mod timing;
pub mod world;

pub use timing::SensingSpec;
pub use world::{SceneWorld, dilate_ellipsoid};

use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::decision::cost_rings::Workspace;
use crate::error::{Error, Result, ensure_finite};
use crate::geometry::ensure_rotation;
use crate::io::limits::{InputKind, ReadLimits, read_bounded_string};
use crate::perception::PinholeIntrinsics;
use crate::perception::io::CloudFormat;
use crate::verdict::MAX_CLEARANCE;

fn default_clearance() -> f64 {
    0.15
}

/// The `demonstration` key: one CSV, several, or planar ones on a plane.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum DemonstrationSpec {
    /// One 3-D CSV.
    File(PathBuf),
    /// Several 3-D CSVs of one motion.
    Files(Vec<PathBuf>),
    /// CSVs with an optional plane.
    Detailed(DemonstrationFiles),
}

/// `{"paths": [...], "plane"?: {...}}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DemonstrationFiles {
    /// The CSV files.
    pub paths: Vec<PathBuf>,
    /// The plane planar CSVs (`t,u,v`) are put on; without it the CSVs are 3-D.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plane: Option<PlaneSpec>,
}

/// A plane in the world: `origin + u x_axis + v y_axis`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlaneSpec {
    /// Where `(0, 0)` goes.
    pub origin: [f64; 3],
    /// The `u` axis.
    pub x_axis: [f64; 3],
    /// The `v` axis (made orthogonal to `x_axis`).
    pub y_axis: [f64; 3],
}

impl DemonstrationSpec {
    /// The files and the plane, if any.
    pub fn files(&self) -> (&[PathBuf], Option<&PlaneSpec>) {
        match self {
            DemonstrationSpec::File(p) => (std::slice::from_ref(p), None),
            DemonstrationSpec::Files(ps) => (ps, None),
            DemonstrationSpec::Detailed(d) => (&d.paths, d.plane.as_ref()),
        }
    }
}

/// A scene: the task, the obstacles and the constraints.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Start position (default: the demonstration's first).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<[f64; 3]>,
    /// Goal position (default: the demonstration's last).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goal: Option<[f64; 3]>,
    /// Requested clearance `Delta` (key `requested_clearance`; the older key `clearance` is
    /// read too).
    #[serde(default = "default_clearance", alias = "clearance")]
    pub requested_clearance: f64,
    /// The end-effector's approximating box.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub end_effector: Option<EndEffector>,
    /// The demonstration(s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub demonstration: Option<DemonstrationSpec>,
    /// Obstacles.
    #[serde(default)]
    pub obstacles: Vec<ObstacleSpec>,
    /// A depth frame to perceive obstacles (and the table) from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub depth: Option<DepthSpec>,
    /// The table plane.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub table: Option<TableSpec>,
    /// The workspace.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub workspace: Option<Workspace>,
    /// Control period.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt: Option<f64>,
    /// The arm that executes the path.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robot: Option<RobotSpec>,
    /// How often perception sees the obstacles, and how late (for obstacles that move or
    /// appear).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub perception: Option<SensingSpec>,
    /// The folder relative paths are resolved against (not part of the file).
    #[serde(skip)]
    pub base_dir: PathBuf,
}

/// The end-effector's box.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EndEffector {
    /// Edge lengths `[x, y, z]` of the box (world-aligned).
    pub size: [f64; 3],
}

impl EndEffector {
    /// Half the edge lengths.
    pub fn half_extents(&self) -> Vector3<f64> {
        Vector3::from(self.size) / 2.0
    }
}

/// One obstacle as the user gives it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum ObstacleSpec {
    /// An ellipsoid.
    Ellipsoid {
        /// Centre.
        center: [f64; 3],
        /// Semi-axes.
        semi_axes: [f64; 3],
        /// Orientation (default: the world's axes).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        rotation: Option<RotationSpec>,
        /// When it appears (s; default 0: there from the start).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        appears_at: Option<f64>,
        /// When it vanishes (s; default never).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        vanishes_at: Option<f64>,
        /// A constant velocity (m/s) from where it is at `t = 0`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        velocity: Option<[f64; 3]>,
        /// `[[t, x, y, z], ...]`: its centre linear between them (times increasing).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        waypoints: Option<Vec<[f64; 4]>>,
    },
    /// A point cloud file (PCD, PLY, XYZ/CSV), already segmented to one or more objects;
    /// the perception pipeline clusters and fits it.
    Cloud {
        /// The file.
        path: PathBuf,
        /// Format override (`pcd`, `ply`, `xyz` or `csv`); default by the file's first bytes
        /// or its extension. Any other value is an error naming the key.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        format: Option<CloudFileFormat>,
        /// When it appears (s; default 0: there from the start).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        appears_at: Option<f64>,
        /// When it vanishes (s; default never).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        vanishes_at: Option<f64>,
        /// A constant velocity (m/s) from where it is at `t = 0`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        velocity: Option<[f64; 3]>,
        /// `[[t, x, y, z], ...]`: its centre linear between them (times increasing).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        waypoints: Option<Vec<[f64; 4]>>,
    },
}

/// The format of a scene's cloud file (`"format"` of a `cloud` obstacle), in any case. Any
/// other value is an error that names the key and the accepted values (the scene's
/// obstacles are tagged by `type`, so serde's own message would name only the obstacle).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum CloudFileFormat {
    /// Point Cloud Library's PCD.
    Pcd,
    /// Stanford PLY.
    Ply,
    /// Text, one point per line (whitespace-separated).
    Xyz,
    /// Text, one point per line (comma- or semicolon-separated): read as [`Self::Xyz`].
    Csv,
}

impl<'de> Deserialize<'de> for CloudFileFormat {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let name = String::deserialize(deserializer)?;
        match name.to_ascii_lowercase().as_str() {
            "pcd" => Ok(Self::Pcd),
            "ply" => Ok(Self::Ply),
            "xyz" => Ok(Self::Xyz),
            "csv" => Ok(Self::Csv),
            _ => Err(serde::de::Error::custom(format!(
                "unknown cloud `format` `{}` (pcd, ply, xyz or csv)",
                crate::error::excerpt(&name, 40)
            ))),
        }
    }
}

impl From<CloudFileFormat> for CloudFormat {
    fn from(f: CloudFileFormat) -> Self {
        match f {
            CloudFileFormat::Pcd => CloudFormat::Pcd,
            CloudFileFormat::Ply => CloudFormat::Ply,
            CloudFileFormat::Xyz | CloudFileFormat::Csv => CloudFormat::Xyz,
        }
    }
}

/// A rotation: a 3x3 matrix by rows (columns = the body's axes in the world) or a unit
/// quaternion.
///
/// Read by hand rather than as an untagged enum, so that a rotation of neither form gets an
/// error that says which forms are accepted and what is wrong with the one given.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(untagged)]
pub enum RotationSpec {
    /// Rows of the matrix.
    Matrix([[f64; 3]; 3]),
    /// `w + x i + y j + z k`.
    Quaternion {
        /// Scalar part.
        w: f64,
        /// i.
        x: f64,
        /// j.
        y: f64,
        /// k.
        z: f64,
    },
}

impl RotationSpec {
    /// The rotation matrix; `what` names the key in errors.
    pub fn matrix(&self, what: &str) -> Result<Matrix3<f64>> {
        match *self {
            RotationSpec::Matrix(rows) => {
                let flat: Vec<f64> = rows.iter().flatten().copied().collect();
                ensure_finite(what, &flat)?;
                let m = Matrix3::from_row_slice(&flat);
                ensure_rotation(what, &m)?;
                Ok(m)
            }
            RotationSpec::Quaternion { w, x, y, z } => {
                ensure_finite(what, &[w, x, y, z])?;
                let q = Quaternion::new(w, x, y, z);
                if (q.norm() - 1.0).abs() > 1e-3 {
                    return Err(Error::invalid(
                        what,
                        format!("quaternion must have unit norm, has {}", q.norm()),
                    ));
                }
                Ok(UnitQuaternion::from_quaternion(q)
                    .to_rotation_matrix()
                    .into_inner())
            }
        }
    }
}

/// The forms of a rotation, which every rotation error lists.
macro_rules! rotation_forms {
    () => {
        "a 3x3 matrix listed by rows, [[r00, r01, r02], [r10, r11, r12], [r20, r21, r22]], \
         or a unit quaternion {w, x, y, z}"
    };
}
const FORMS: &str = rotation_forms!();

/// How a rotation error ends.
const ROTATION_FORMS: &str = concat!("a rotation is ", rotation_forms!());

/// One row of a rotation matrix (its first three entries and its length), with an error that
/// lists the accepted forms.
struct Row([f64; 3], usize);

impl<'de> Deserialize<'de> for Row {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct RowVisitor;
        impl<'de> serde::de::Visitor<'de> for RowVisitor {
            type Value = Row;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                write!(f, "a row of 3 numbers of `rotation` ({ROTATION_FORMS})")
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<Row, A::Error> {
                // Only the first three entries are kept, and the count.
                let mut row = Row([0.0; 3], 0);
                while let Some(v) = seq.next_element::<f64>()? {
                    if let Some(slot) = row.0.get_mut(row.1) {
                        *slot = v;
                    }
                    row.1 += 1;
                }
                Ok(row)
            }
        }
        deserializer.deserialize_seq(RowVisitor)
    }
}

impl<'de> Deserialize<'de> for RotationSpec {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_any(RotationVisitor)
    }
}

struct RotationVisitor;

impl<'de> serde::de::Visitor<'de> for RotationVisitor {
    type Value = RotationSpec;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(f, "`rotation` as {FORMS}")
    }

    fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
        use serde::de::Error as _;
        let mut rows = [[0.0; 3]; 3];
        for (i, row) in rows.iter_mut().enumerate() {
            let Row(got, len) = seq.next_element()?.ok_or_else(|| {
                A::Error::custom(format!("`rotation` has {i} rows; {ROTATION_FORMS}"))
            })?;
            if len != 3 {
                return Err(A::Error::custom(format!(
                    "`rotation` row {i} has {len} entries; {ROTATION_FORMS}"
                )));
            }
            *row = got;
        }
        if seq.next_element::<serde::de::IgnoredAny>()?.is_some() {
            return Err(A::Error::custom(format!(
                "`rotation` has more than 3 rows; {ROTATION_FORMS}"
            )));
        }
        Ok(RotationSpec::Matrix(rows))
    }

    fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
        use serde::de::Error as _;
        let mut q: [Option<f64>; 4] = [None; 4];
        const KEYS: [&str; 4] = ["w", "x", "y", "z"];
        while let Some(key) = map.next_key::<String>()? {
            let Some(slot) = KEYS.iter().position(|k| *k == key) else {
                return Err(A::Error::custom(format!(
                    "`rotation` has an unknown key `{}`; {ROTATION_FORMS}",
                    crate::error::excerpt(&key, 40)
                )));
            };
            if q[slot].is_some() {
                return Err(A::Error::custom(format!("`rotation` gives `{key}` twice")));
            }
            q[slot] = Some(map.next_value()?);
        }
        match q {
            [Some(w), Some(x), Some(y), Some(z)] => Ok(RotationSpec::Quaternion { w, x, y, z }),
            _ => {
                let missing: Vec<&str> = (0..4)
                    .filter(|&i| q[i].is_none())
                    .map(|i| KEYS[i])
                    .collect();
                Err(A::Error::custom(format!(
                    "`rotation` is a quaternion without `{}`; {ROTATION_FORMS}",
                    missing.join("`, `")
                )))
            }
        }
    }
}

/// A depth frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DepthSpec {
    /// A 16-bit PNG (one frame, perceived once).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path: Option<PathBuf>,
    /// A stream of 16-bit PNGs, `dir/prefix*.png` (sorted by name), perceived and tracked
    /// frame by frame while the motion runs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frames: Option<PathBuf>,
    /// The stream's frame rate (Hz; default the scene's `perception.rate`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rate: Option<f64>,
    /// Image size and pinhole intrinsics.
    pub intrinsics: PinholeIntrinsics,
    /// The camera's pose in the world.
    pub camera_pose: Pose,
}

/// A rigid pose.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pose {
    /// Position.
    pub position: [f64; 3],
    /// Orientation (default identity).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotation: Option<RotationSpec>,
}

/// The arm that executes the path, as plain data (the `swerve-arm` crate makes it a robot).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// The URDF file.
    pub urdf: PathBuf,
    /// The SRDF file with the named poses.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub srdf: Option<PathBuf>,
    /// The base's pose in the world (default the origin, the world's axes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base: Option<Pose>,
    /// The link whose frame is the TCP.
    pub tcp_link: String,
    /// The initial joint values (default the SRDF's `ready`).
    #[serde(default = "default_initial")]
    pub initial: InitialJoints,
}

fn default_initial() -> InitialJoints {
    InitialJoints::Named("ready".into())
}

/// The arm's initial joint values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum InitialJoints {
    /// A named pose of the SRDF.
    Named(String),
    /// One value per joint (rad or m).
    Values(Vec<f64>),
}

impl RobotSpec {
    /// Checks the values that need no file; the error names the key.
    pub fn validate(&self) -> Result<()> {
        if self.urdf.as_os_str().is_empty() {
            return Err(Error::invalid("robot.urdf", "is empty"));
        }
        if self.tcp_link.is_empty() {
            return Err(Error::invalid("robot.tcp_link", "is empty"));
        }
        if let Some(b) = &self.base {
            ensure_finite("robot.base.position", &b.position)?;
            if let Some(r) = &b.rotation {
                r.matrix("robot.base.rotation")?;
            }
        }
        match &self.initial {
            InitialJoints::Named(n) if n.is_empty() => {
                Err(Error::invalid("robot.initial", "names no pose"))
            }
            InitialJoints::Named(_) if self.srdf.is_none() => Err(Error::invalid(
                "robot.initial",
                "a named pose needs `robot.srdf`",
            )),
            InitialJoints::Values(q) => ensure_finite("robot.initial", q),
            InitialJoints::Named(_) => Ok(()),
        }
    }
}

/// A table plane `normal . p + offset = 0`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableSpec {
    /// Normal pointing up into free space.
    pub normal: [f64; 3],
    /// Offset.
    pub offset: f64,
}

impl Scene {
    /// Reads a scene file (`.toml` or `.json`, by extension; otherwise by content), a regular
    /// file of at most the default [`ReadLimits::scene`] bytes.
    pub fn from_path(path: impl AsRef<Path>) -> Result<Self> {
        Self::from_path_limited(path, &ReadLimits::default())
    }

    /// [`Scene::from_path`] within `limits` (their scene limit; see
    /// [`Scene::check_files`] for the files the scene names).
    pub fn from_path_limited(path: impl AsRef<Path>, limits: &ReadLimits) -> Result<Self> {
        let path = path.as_ref();
        let text = read_bounded_string(path, InputKind::Scene, limits.scene)?;
        let origin = path.display().to_string();
        let is_toml = match path.extension().and_then(|e| e.to_str()) {
            Some(e) if e.eq_ignore_ascii_case("toml") => true,
            Some(e) if e.eq_ignore_ascii_case("json") => false,
            _ => !text.trim_start().starts_with('{'),
        };
        let mut scene = if is_toml {
            Self::parse_toml(&text, &origin)?
        } else {
            Self::parse_json(&text, &origin)?
        };
        scene.base_dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Ok(scene)
    }

    /// Parses JSON text; `origin` names it in errors.
    pub fn parse_json(text: &str, origin: &str) -> Result<Self> {
        let mut de = serde_json::Deserializer::from_str(text);
        let scene: Scene = serde_path_to_error::deserialize(&mut de).map_err(|e| {
            Error::format("scene", origin, format!("at `{}`: {}", e.path(), e.inner()))
        })?;
        de.end().map_err(|e| {
            Error::format(
                "scene",
                origin,
                format!("text after the scene's closing brace ({e})"),
            )
        })?;
        scene.validate()?;
        Ok(scene)
    }

    /// Parses TOML text; `origin` names it in errors.
    pub fn parse_toml(text: &str, origin: &str) -> Result<Self> {
        let de = toml::Deserializer::parse(text)
            .map_err(|e| Error::format("scene", origin, e.to_string()))?;
        let scene: Scene = serde_path_to_error::deserialize(de).map_err(|e| {
            Error::format("scene", origin, format!("at `{}`: {}", e.path(), e.inner()))
        })?;
        scene.validate()?;
        Ok(scene)
    }

    /// Resolves a path of the scene against its folder.
    pub fn resolve(&self, p: &Path) -> PathBuf {
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            self.base_dir.join(p)
        }
    }

    /// Checks every value; the error names the key.
    pub fn validate(&self) -> Result<()> {
        self.validate_endpoints()?;
        if let Some(d) = &self.demonstration {
            d.validate()?;
        }
        validate_requested_clearance(self.requested_clearance)?;
        if let Some(ee) = &self.end_effector {
            ee.validate()?;
        }
        if let Some(p) = &self.perception {
            p.validate()?;
        }
        self.validate_obstacles()?;
        if let Some(d) = &self.depth {
            d.validate()?;
        }
        if let Some(t) = &self.table {
            t.validate()?;
        }
        if let Some(w) = &self.workspace {
            w.validate()?;
        }
        if let Some(r) = &self.robot {
            r.validate()?;
        }
        validate_dt(self.dt)
    }

    /// `start` and `goal`: both given and apart, or taken from the demonstration.
    fn validate_endpoints(&self) -> Result<()> {
        match (&self.start, &self.goal) {
            (Some(start), Some(goal)) => {
                ensure_finite("start", start)?;
                ensure_finite("goal", goal)?;
                let baseline = (Vector3::from(*goal) - Vector3::from(*start)).norm();
                if baseline < 1e-9 {
                    return Err(Error::degenerate_baseline(
                        "start and goal",
                        "they coincide: there is no motion to modulate",
                    ));
                }
            }
            (start, _) if self.demonstration.is_none() => {
                let missing = if start.is_none() { "start" } else { "goal" };
                return Err(Error::invalid(
                    missing,
                    "required when the scene gives no demonstration to take it from",
                ));
            }
            (start, goal) => {
                for (what, p) in [("start", start), ("goal", goal)] {
                    if let Some(p) = p {
                        ensure_finite(what, p)?;
                    }
                }
            }
        }
        Ok(())
    }

    /// Every obstacle: its motion keys, and an ellipsoid's shape or a cloud's path.
    fn validate_obstacles(&self) -> Result<()> {
        let unit = crate::geometry::ellipsoid::Ellipsoid::sphere(Vector3::zeros(), 1.0)?;
        for (i, o) in self.obstacles.iter().enumerate() {
            o.moving(&format!("obstacles[{i}]"), &unit)?;
            o.validate_shape(i)?;
        }
        Ok(())
    }
}

/// `requested_clearance`: a length in `[0, MAX_CLEARANCE]`.
fn validate_requested_clearance(clearance: f64) -> Result<()> {
    if !(clearance.is_finite() && (0.0..=MAX_CLEARANCE).contains(&clearance)) {
        return Err(Error::invalid(
            "requested_clearance",
            format!("must be a length in [0, {MAX_CLEARANCE}] m, got {clearance:?}"),
        ));
    }
    Ok(())
}

/// `dt`, if given: in `(0, 0.1]` s.
fn validate_dt(dt: Option<f64>) -> Result<()> {
    if let Some(dt) = dt
        && !(dt.is_finite() && dt > 0.0 && dt <= 0.1)
    {
        return Err(Error::invalid(
            "dt",
            format!("must be in (0, 0.1] s, got {dt}"),
        ));
    }
    Ok(())
}

impl DemonstrationSpec {
    /// At least one file, and a finite plane if one is given.
    fn validate(&self) -> Result<()> {
        let (paths, plane) = self.files();
        if paths.is_empty() {
            return Err(Error::invalid(
                "demonstration.paths",
                "needs at least one CSV file",
            ));
        }
        if let Some(plane) = plane {
            for (what, v) in [
                ("demonstration.plane.origin", &plane.origin),
                ("demonstration.plane.x_axis", &plane.x_axis),
                ("demonstration.plane.y_axis", &plane.y_axis),
            ] {
                ensure_finite(what, v)?;
            }
        }
        Ok(())
    }
}

impl EndEffector {
    /// Finite edge lengths, none negative.
    fn validate(&self) -> Result<()> {
        ensure_finite("end_effector.size", &self.size)?;
        if self.size.iter().any(|&s| s < 0.0) {
            return Err(Error::invalid(
                "end_effector.size",
                "edge lengths must be >= 0",
            ));
        }
        Ok(())
    }
}

impl ObstacleSpec {
    /// The shape of obstacle `i`: an ellipsoid's centre, positive semi-axes and rotation, a
    /// cloud's non-empty path.
    fn validate_shape(&self, i: usize) -> Result<()> {
        match self {
            ObstacleSpec::Ellipsoid {
                center,
                semi_axes,
                rotation,
                ..
            } => {
                ensure_finite(&format!("obstacles[{i}].center"), center)?;
                ensure_finite(&format!("obstacles[{i}].semi_axes"), semi_axes)?;
                if semi_axes.iter().any(|&a| a <= 0.0) {
                    return Err(Error::invalid(
                        format!("obstacles[{i}].semi_axes"),
                        "must all be positive",
                    ));
                }
                if let Some(r) = rotation {
                    r.matrix(&format!("obstacles[{i}].rotation"))?;
                }
            }
            ObstacleSpec::Cloud { path, .. } => {
                if path.as_os_str().is_empty() {
                    return Err(Error::invalid(format!("obstacles[{i}].path"), "is empty"));
                }
            }
        }
        Ok(())
    }
}

impl DepthSpec {
    /// One frame or a stream (with a positive rate), positive focal lengths, a finite pose.
    fn validate(&self) -> Result<()> {
        match (&self.path, &self.frames) {
            (Some(_), None) if self.rate.is_some() => {
                return Err(Error::invalid(
                    "depth.rate",
                    "is the rate of a stream: give it with `frames`, not `path`",
                ));
            }
            (Some(_), None) | (None, Some(_)) => {}
            _ => {
                return Err(Error::invalid(
                    "depth",
                    "give either `path` (one frame) or `frames` (a stream), not both or neither",
                ));
            }
        }
        if let Some(rate) = self.rate
            && !(rate.is_finite() && rate > 0.0)
        {
            return Err(Error::invalid(
                "depth.rate",
                format!("must be a positive rate (Hz), got {rate}"),
            ));
        }
        let k = &self.intrinsics;
        ensure_finite("depth.intrinsics", &[k.fx, k.fy, k.cx, k.cy])?;
        if k.fx <= 0.0 || k.fy <= 0.0 {
            return Err(Error::invalid(
                "depth.intrinsics",
                "fx and fy must be positive",
            ));
        }
        ensure_finite("depth.camera_pose.position", &self.camera_pose.position)?;
        if let Some(r) = &self.camera_pose.rotation {
            r.matrix("depth.camera_pose.rotation")?;
        }
        Ok(())
    }
}

impl TableSpec {
    /// A finite plane with a non-zero normal.
    fn validate(&self) -> Result<()> {
        ensure_finite("table.normal", &self.normal)?;
        ensure_finite("table.offset", &[self.offset])?;
        if Vector3::from(self.normal).norm() < 1e-12 {
            return Err(Error::invalid("table.normal", "must be non-zero"));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = r#"{"start": [0,0,0], "goal": [1,0,0], "clearance": 0.15, "obstacles": [{"type": "ellipsoid",
   "center": [0.5,0.05,0], "semi_axes": [0.1,0.08,0.06], "rotation": [[1,0,0],[0,1,0],[0,0,1]]}]}"#;

    #[test]
    fn the_minimal_json_scene_parses() {
        let s = Scene::parse_json(MINIMAL, "minimal").unwrap();
        assert_eq!(s.goal, Some([1.0, 0.0, 0.0]));
        assert_eq!(s.obstacles.len(), 1);
        match &s.obstacles[0] {
            ObstacleSpec::Ellipsoid {
                rotation: Some(r), ..
            } => {
                assert_eq!(r.matrix("r").unwrap(), Matrix3::identity())
            }
            other => panic!("unexpected {other:?}"),
        }
    }

    #[test]
    fn toml_and_json_are_one_schema() {
        let toml_text = r#"
start = [0, 0, 0]
goal = [1, 0, 0]
clearance = 0.15
[[obstacles]]
type = "ellipsoid"
center = [0.5, 0.05, 0]
semi_axes = [0.1, 0.08, 0.06]
rotation = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
"#;
        assert_eq!(
            Scene::parse_toml(toml_text, "t").unwrap(),
            Scene::parse_json(MINIMAL, "j").unwrap()
        );
    }

    #[test]
    fn quaternions_are_accepted() {
        let text = r#"{"start": [0,0,0], "goal": [1,0,0], "obstacles": [{"type": "ellipsoid",
            "center": [0.5,0,0], "semi_axes": [0.1,0.1,0.1], "rotation": {"w": 0.7071067811865476, "x": 0, "y": 0, "z": 0.7071067811865476}}]}"#;
        let s = Scene::parse_json(text, "q").unwrap();
        let ObstacleSpec::Ellipsoid {
            rotation: Some(r), ..
        } = &s.obstacles[0]
        else {
            panic!()
        };
        let m = r.matrix("r").unwrap();
        assert!((m * Vector3::x() - Vector3::y()).norm() < 1e-12);
        assert_eq!(s.requested_clearance, 0.15);
    }

    #[test]
    fn the_older_clearance_key_reads_as_requested_clearance() {
        let old = Scene::parse_json(
            r#"{"start": [0,0,0], "goal": [1,0,0], "clearance": 0.07}"#,
            "old",
        )
        .unwrap();
        let new = Scene::parse_json(
            r#"{"start": [0,0,0], "goal": [1,0,0], "requested_clearance": 0.07}"#,
            "new",
        )
        .unwrap();
        assert_eq!(old.requested_clearance, 0.07);
        assert_eq!(new.requested_clearance, 0.07);
        let written = serde_json::to_value(&old).unwrap();
        assert_eq!(written["requested_clearance"], 0.07);
        assert!(written.get("clearance").is_none());
    }

    fn error_of(text: &str) -> String {
        Scene::parse_json(text, "s").unwrap_err().to_string()
    }

    #[test]
    fn unknown_keys_and_bad_values_name_the_key() {
        let e = error_of(r#"{"start": [0,0,0], "goal": [1,0,0], "clearence": 0.1}"#);
        assert!(e.contains("clearence"), "{e}");
        let e = error_of(r#"{"start": [0,0,0], "goal": [1,0,0], "clearance": "big"}"#);
        assert!(e.contains("clearance"), "{e}");
        let e = error_of(
            r#"{"start": [0,0,0], "goal": [1,0,0], "obstacles": [{"type": "ellipsoid", "center": [0,0,0], "semi_axes": [0.1, 0.1], "rotation": null}]}"#,
        );
        assert!(
            e.contains("obstacles[0]") || e.contains("obstacles.0"),
            "{e}"
        );
        let e = error_of(
            r#"{"start": [0,0,0], "goal": [1,0,0], "obstacles": [{"type": "ellipsoid", "center": [0,0,0], "semi_axes": [0.1, 0.1, 0.1], "colour": "red"}]}"#,
        );
        assert!(e.contains("colour"), "{e}");
    }

    #[test]
    fn the_cloud_format_is_one_of_four_or_an_error_naming_the_key() {
        let scene = |format: &str| {
            format!(
                r#"{{"start": [0,0,0], "goal": [1,0,0],
                    "obstacles": [{{"type": "cloud", "path": "a.txt", "format": "{format}"}}]}}"#
            )
        };
        for (name, format) in [
            ("pcd", CloudFileFormat::Pcd),
            ("PLY", CloudFileFormat::Ply),
            ("xyz", CloudFileFormat::Xyz),
            ("CSV", CloudFileFormat::Csv),
        ] {
            let s = Scene::parse_json(&scene(name), "s").unwrap();
            assert!(
                matches!(s.obstacles[0], ObstacleSpec::Cloud { format: Some(f), .. } if f == format),
                "{name}"
            );
        }
        assert_eq!(CloudFormat::from(CloudFileFormat::Csv), CloudFormat::Xyz);
        // Once a silent fallback to XYZ: now an error naming the key and the accepted values.
        let e = Scene::parse_json(&scene("las"), "s").unwrap_err();
        assert_eq!(e.kind(), crate::ErrorKind::Format);
        let e = e.to_string();
        assert!(e.contains("obstacles") && e.contains("format"), "{e}");
        assert!(
            e.contains("las") && e.contains("pcd") && e.contains("csv"),
            "{e}"
        );
    }

    #[test]
    fn the_robot_key_is_plain_data_checked_by_key() {
        let text = r#"{"start": [0,0,0], "goal": [1,0,0], "robot": {"urdf": "panda.urdf", "srdf": "panda.srdf",
            "base": {"position": [0, -0.4, 0]}, "tcp_link": "panda_hand_tcp"}}"#;
        let s = Scene::parse_json(text, "r").unwrap();
        let r = s.robot.unwrap();
        assert_eq!(r.initial, InitialJoints::Named("ready".into()));
        assert_eq!(r.base.unwrap().position, [0.0, -0.4, 0.0]);
        let values = text.replace(
            r#""tcp_link""#,
            r#""initial": [0, 0.1, 0, -1, 0, 1, 0], "tcp_link""#,
        );
        let s = Scene::parse_json(&values, "r").unwrap();
        assert!(matches!(s.robot.unwrap().initial, InitialJoints::Values(v) if v.len() == 7));
        for (bad, key) in [
            (
                text.replace(r#""tcp_link""#, r#""colour": 1, "tcp_link""#),
                "colour",
            ),
            (
                text.replace(r#""urdf": "panda.urdf""#, r#""urdf": """#),
                "robot.urdf",
            ),
            (
                text.replace(r#", "srdf": "panda.srdf""#, ""),
                "robot.initial",
            ),
            (text.replace("[0, -0.4, 0]", "[0, -0.4]"), "robot"),
        ] {
            let e = error_of(&bad);
            assert!(e.contains(key), "expected `{key}` in: {e}");
        }
    }

    #[test]
    fn bad_scenes_are_errors() {
        for (text, key) in [
            (r#"{"start": [0,0,0], "goal": [0,0,0]}"#, "start and goal"),
            (
                r#"{"start": [0,0,0], "goal": [1,0,0], "clearance": -0.1}"#,
                "clearance",
            ),
            (
                r#"{"start": [0,0,0], "goal": [1,0,0], "obstacles": [{"type": "ellipsoid", "center": [0.5,0,0], "semi_axes": [0.1,0,0.1]}]}"#,
                "obstacles[0].semi_axes",
            ),
            (
                r#"{"start": [0,0,0], "goal": [1,0,0], "obstacles": [{"type": "ellipsoid", "center": [0.5,0,0], "semi_axes": [0.1,0.1,0.1], "rotation": [[1,0,0],[0,1,0],[0,0,2]]}]}"#,
                "obstacles[0].rotation",
            ),
            (r#"{"start": [0,0,0], "goal": [1,0,0], "dt": 0}"#, "dt"),
            (
                r#"{"start": [0,0,0], "goal": [1,0,0], "table": {"normal": [0,0,0], "offset": 0}}"#,
                "table.normal",
            ),
            (
                r#"{"start": [0,0,0], "goal": [1,0,0], "workspace": {"type": "sphere", "center": [0,0,0], "radius": 0}}"#,
                "workspace",
            ),
        ] {
            let e = error_of(text);
            assert!(e.contains(key), "expected `{key}` in: {e}");
        }
        let nan = "start = [0, 0, 0]\ngoal = [1, nan, 0]\n";
        let e = Scene::parse_toml(nan, "t").unwrap_err().to_string();
        assert!(e.contains("goal"), "{e}");
        assert!(Scene::parse_json("{\"start\": [0,0", "s").is_err());
        assert!(Scene::from_path("does/not/exist.json").is_err());
    }
}
