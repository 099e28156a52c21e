//! A scene file made concrete (Fig. 1's perception step for a whole scene): its DMP, every
//! obstacle as a unified system-obstacle ellipsoid (Sec. IV-B), the table, the request.

use std::path::Path;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use super::stream::perceive_stream;
use super::{DepthSpec, ObstacleSpec, Scene, SensingSpec};
use crate::action::demonstration::Demonstration;
use crate::action::dmp::{Dmp, DmpParams};
use crate::decision::cost_rings::TableConstraint;
use crate::error::{Error, Result};
use crate::geometry::ellipsoid::Ellipsoid;
use crate::geometry::fit::{FitOptions, fit_ellipsoid};
use crate::geometry::moving::MovingEllipsoid;
use crate::io::limits::ReadLimits;
use crate::perception::dilation::{EndEffectorBox, dilate};
use crate::perception::pipeline::{Perception, PerceptionOptions, perceive};
use crate::perception::{DepthStream, TablePlane};
use crate::planner::{Frame, PlanRequest};

/// A scene file made concrete: its DMP, the request with every obstacle as a unified
/// system-obstacle ellipsoid, and what perception saw on the way.
#[derive(Debug, Clone)]
pub struct SceneWorld {
    /// The movement primitive (the demonstration's, or a straight line).
    pub dmp: Dmp,
    /// The request.
    pub request: PlanRequest,
    /// One perception per cloud obstacle and per depth frame, in the scene's order.
    pub perceptions: Vec<Perception>,
    /// When any obstacle moves, appears or vanishes: every obstacle with its life span and
    /// motion (the request then holds those there at `t = 0`, where they are then).
    pub moving: Option<Vec<MovingEllipsoid>>,
    /// How often and how late perception sees them.
    pub sensing: SensingSpec,
    /// A depth stream's frames, perceived and tracked, with the scene's own obstacles in
    /// each (identities index `moving`).
    pub stream: Option<Vec<Frame>>,
}

/// The unified system-obstacle ellipsoid of an ellipsoidal obstacle (Sec. IV-B): its surface,
/// dilated by the end-effector's box, fitted again, exactly as a perceived cloud is.
pub fn dilate_ellipsoid(e: &Ellipsoid, end_effector: &EndEffectorBox) -> Result<Ellipsoid> {
    let voxel = (e.semi_axes.min() / 10.0).clamp(1e-3, 5e-3);
    let dilated = dilate(&e.surface_samples(2000), end_effector, voxel)?;
    Ok(fit_ellipsoid(&dilated, &FitOptions::default())?.ellipsoid)
}

impl SceneWorld {
    /// Loads the scene's demonstration, perceives its clouds and depth frame, dilates its
    /// ellipsoids by the end-effector's box (when it gives one) and assembles the request.
    ///
    /// The table is the scene's, else the depth frame's; the end-effector's half-height is
    /// its margin.
    pub fn from_scene(scene: &Scene) -> Result<Self> {
        Self::from_scene_limited(scene, &ReadLimits::default())
    }

    /// As [`SceneWorld::from_scene`], every file the scene names read within `limits`.
    pub fn from_scene_limited(scene: &Scene, limits: &ReadLimits) -> Result<Self> {
        scene.validate()?;
        let sensing = scene.perception.unwrap_or_default();
        let demos = scene.read_demonstrations(limits)?;
        let dmp = learn_dmp(scene.dt, &demos)?;
        let (start, goal) = endpoints(scene, &demos)?;
        let end_effector = scene
            .end_effector
            .map(|e| EndEffectorBox::axis_aligned(e.half_extents()));
        let margin = end_effector.map_or(0.0, |b| b.half_extents.z);
        let resolver = Resolver {
            scene,
            limits,
            end_effector,
        };
        let mut seen = Seen::default();
        resolver.obstacles(&mut seen)?;
        let mut table = match &scene.table {
            Some(t) => Some(TableConstraint::new(
                Vector3::from(t.normal),
                t.offset,
                margin,
            )?),
            None => None,
        };
        let (depth_table, stream) = match &scene.depth {
            Some(d) => resolver.depth(d, sensing, &mut seen)?,
            None => (None, None),
        };
        if table.is_none()
            && let Some(t) = &depth_table
        {
            table = Some(TableConstraint::new(t.normal, t.offset, margin)?);
        }
        let timed = stream.is_some() || scene.obstacles.iter().any(ObstacleSpec::is_timed);
        if timed {
            seen.obstacles = seen.moving.iter().filter_map(|m| m.at(0.0)).collect();
        }
        let request = PlanRequest {
            start,
            goal,
            requested_clearance: scene.requested_clearance,
            obstacles: seen.obstacles,
            table,
            workspace: scene.workspace,
        };
        Ok(Self {
            dmp,
            request,
            perceptions: seen.perceptions,
            moving: timed.then_some(seen.moving),
            sensing,
            stream,
        })
    }
}

/// The DMP learned from the demonstrations (a straight line without any), at the scene's
/// control period if it gives one.
fn learn_dmp(dt: Option<f64>, demos: &[Demonstration]) -> Result<Dmp> {
    let mut params = DmpParams::default();
    if let Some(dt) = dt {
        params.dt = dt;
    }
    match demos.is_empty() {
        false => Dmp::learn_all(demos, params),
        true => Dmp::straight_line(params),
    }
}

/// What the scene's obstacles and depth frame resolve to, in the scene's order.
#[derive(Default)]
struct Seen {
    /// Every obstacle as a unified system-obstacle ellipsoid.
    obstacles: Vec<Ellipsoid>,
    /// Every obstacle with its life span and motion.
    moving: Vec<MovingEllipsoid>,
    /// One perception per cloud obstacle and per depth frame.
    perceptions: Vec<Perception>,
}

/// A scene being resolved, with what each of its obstacles needs.
struct Resolver<'a> {
    scene: &'a Scene,
    limits: &'a ReadLimits,
    end_effector: Option<EndEffectorBox>,
}

impl Resolver<'_> {
    /// Perception's options for a cloud seen from `camera_pose` (`None`: already in the
    /// world), dilating by the end-effector's box (none: a point).
    fn options(
        &self,
        camera_pose: Option<Isometry3<f64>>,
        detect_table: bool,
    ) -> PerceptionOptions {
        let mut o = PerceptionOptions {
            camera_pose,
            ..PerceptionOptions::default()
        };
        o.end_effector = self
            .end_effector
            .unwrap_or_else(|| EndEffectorBox::axis_aligned(Vector3::zeros()));
        o.segmentation.detect_table = detect_table;
        o
    }

    /// The scene's `obstacles`: each one's ellipsoids and their motion.
    fn obstacles(&self, seen: &mut Seen) -> Result<()> {
        for (i, spec) in self.scene.obstacles.iter().enumerate() {
            let what = format!("obstacles[{i}]");
            let first = seen.obstacles.len();
            match spec {
                ObstacleSpec::Ellipsoid {
                    center,
                    semi_axes,
                    rotation,
                    ..
                } => {
                    let r = match rotation {
                        Some(r) => r.matrix(&format!("obstacles[{i}].rotation"))?,
                        None => nalgebra::Matrix3::identity(),
                    };
                    let e = Ellipsoid::new(Vector3::from(*center), Vector3::from(*semi_axes), r)?;
                    seen.obstacles.push(match &self.end_effector {
                        Some(b) => dilate_ellipsoid(&e, b)?,
                        None => e,
                    });
                }
                ObstacleSpec::Cloud { path, .. } => self.cloud(i, path, seen)?,
            }
            for e in &seen.obstacles[first..] {
                seen.moving.push(spec.moving(&what, e)?);
            }
        }
        Ok(())
    }

    /// Cloud obstacle `i` (file `path`), perceived: at least one object.
    fn cloud(&self, i: usize, path: &Path, seen: &mut Seen) -> Result<()> {
        let path = self.scene.resolve(path);
        let cloud = self.scene.read_cloud(i, self.limits)?;
        let perceived =
            perceive(&cloud, &self.options(None, false)).map_err(|e| e.in_file(&path))?;
        if perceived.obstacles.is_empty() {
            return Err(Error::no_object(
                format!("obstacles[{i}]"),
                format!("no object found in the cloud {}", path.display()),
            ));
        }
        seen.obstacles
            .extend(perceived.obstacles.iter().map(|o| o.ellipsoid));
        seen.perceptions.push(perceived);
        Ok(())
    }

    /// The scene's `depth`: one frame perceived once, or a stream perceived and tracked (its
    /// frames returned, `seen.moving` then where perception saw every obstacle); with the
    /// table the (first) frame saw.
    fn depth(
        &self,
        d: &DepthSpec,
        sensing: SensingSpec,
        seen: &mut Seen,
    ) -> Result<(Option<TablePlane>, Option<Vec<Frame>>)> {
        let pose = camera_pose(d)?;
        match (&d.path, &d.frames) {
            (Some(path), _) => {
                let path = self.scene.resolve(path);
                let cloud = self
                    .scene
                    .read_depth(self.limits)?
                    .ok_or_else(|| Error::invalid("depth", "names no frame"))?;
                let perceived = perceive(&cloud, &self.options(Some(pose), true))
                    .map_err(|e| e.in_file(&path))?;
                seen.obstacles
                    .extend(perceived.obstacles.iter().map(|o| o.ellipsoid));
                seen.moving.extend(
                    perceived
                        .obstacles
                        .iter()
                        .map(|o| MovingEllipsoid::fixed(o.ellipsoid)),
                );
                let table = perceived.table;
                seen.perceptions.push(perceived);
                Ok((table, None))
            }
            (None, Some(pattern)) => {
                let rate = d.rate.unwrap_or(sensing.rate());
                let frames = DepthStream::open(
                    self.scene.resolve(pattern),
                    rate,
                    d.intrinsics,
                    self.options(Some(pose), true),
                    *self.limits,
                )?;
                let world = perceive_stream(frames, &seen.moving)?;
                seen.moving = world.truth;
                Ok((world.table, Some(world.frames)))
            }
            (None, None) => Ok((None, None)),
        }
    }
}

/// The camera's pose in the world of a depth key.
fn camera_pose(d: &DepthSpec) -> Result<Isometry3<f64>> {
    let rotation = match &d.camera_pose.rotation {
        Some(r) => r.matrix("depth.camera_pose.rotation")?,
        None => nalgebra::Matrix3::identity(),
    };
    Ok(Isometry3::from_parts(
        Translation3::from(Vector3::from(d.camera_pose.position)),
        UnitQuaternion::from_matrix(&rotation),
    ))
}

/// The scene's start and goal, or the first demonstration's first and last positions.
fn endpoints(scene: &Scene, demos: &[Demonstration]) -> Result<(Vector3<f64>, Vector3<f64>)> {
    let from_demo = |last: bool| {
        demos.first().map(|d| {
            let p = d.positions();
            if last { p[p.len() - 1] } else { p[0] }
        })
    };
    let start = scene.start.map(Vector3::from).or_else(|| from_demo(false));
    let goal = scene.goal.map(Vector3::from).or_else(|| from_demo(true));
    match (start, goal) {
        (Some(s), Some(g)) => Ok((s, g)),
        _ => Err(Error::invalid(
            "start and goal",
            "required when the scene gives no demonstration to take them from",
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::perception::io;

    fn sphere(c: [f64; 3], r: f64) -> Ellipsoid {
        Ellipsoid::sphere(Vector3::from(c), r).unwrap()
    }

    fn temp_dir(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("swerve-planner-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn scene_files_become_requests() {
        // An ellipsoid dilated by a 4 cm cube grows by about 2 cm on every side.
        let text = r#"{"start": [0,0,0], "goal": [1,0,0], "clearance": 0.1,
            "end_effector": {"size": [0.04, 0.04, 0.04]},
            "obstacles": [{"type": "ellipsoid", "center": [0.5,0,0], "semi_axes": [0.1,0.08,0.06]}],
            "table": {"normal": [0,0,1], "offset": 0.2}}"#;
        let scene = Scene::parse_json(text, "t").unwrap();
        let world = SceneWorld::from_scene(&scene).unwrap();
        let e = &world.request.obstacles[0];
        let mut axes: Vec<f64> = e.semi_axes.iter().copied().collect();
        axes.sort_by(f64::total_cmp);
        for (got, want) in axes.iter().zip([0.06, 0.08, 0.1]) {
            assert!(
                got - want > 0.015 && got - want < 0.035,
                "semi-axes {axes:?}"
            );
        }
        let t = world.request.table.unwrap();
        assert!(
            (t.height(&Vector3::zeros()) - 0.2).abs() < 1e-12 && (t.margin - 0.02).abs() < 1e-12
        );

        // A cloud obstacle: a sampled sphere written as PLY, perceived and fitted.
        let dir = temp_dir("cloud");
        let sphere_points = sphere([0.5, 0.0, 0.0], 0.08).surface_samples(3000);
        let ply = io::ply::write(
            &crate::perception::PointCloud::new(sphere_points),
            io::ply::PlyEncoding::BinaryLittleEndian,
        );
        std::fs::write(dir.join("ball.ply"), ply).unwrap();
        std::fs::write(dir.join("empty.xyz"), "").unwrap();
        let scene_path = dir.join("scene.toml");
        std::fs::write(&scene_path, "start = [0, 0, 0]\ngoal = [1, 0, 0]\n[[obstacles]]\ntype = \"cloud\"\npath = \"ball.ply\"\n").unwrap();
        let world = SceneWorld::from_scene(&Scene::from_path(&scene_path).unwrap()).unwrap();
        assert_eq!(world.request.obstacles.len(), 1);
        let ball = world.request.obstacles[0];
        assert!(
            (ball.center - Vector3::new(0.5, 0.0, 0.0)).norm() < 0.005,
            "{:?}",
            ball.center
        );
        assert!(
            ball.semi_axes.iter().all(|a| (a - 0.08).abs() < 0.005),
            "{:?}",
            ball.semi_axes
        );

        // A missing file and an empty cloud are errors that say which.
        std::fs::write(&scene_path, "start = [0, 0, 0]\ngoal = [1, 0, 0]\n[[obstacles]]\ntype = \"cloud\"\npath = \"nope.pcd\"\n").unwrap();
        let e = SceneWorld::from_scene(&Scene::from_path(&scene_path).unwrap())
            .unwrap_err()
            .to_string();
        assert!(e.contains("nope.pcd"), "{e}");
        std::fs::write(&scene_path, "start = [0, 0, 0]\ngoal = [1, 0, 0]\n[[obstacles]]\ntype = \"cloud\"\npath = \"empty.xyz\"\n").unwrap();
        assert!(SceneWorld::from_scene(&Scene::from_path(&scene_path).unwrap()).is_err());
        // A cloud of a few scattered points has no object in it: a kind a caller can match.
        let scattered: String = (0..6).map(|i| format!("{} 0 {}\n", i, i % 2)).collect();
        std::fs::write(dir.join("scattered.xyz"), scattered).unwrap();
        std::fs::write(&scene_path, "start = [0, 0, 0]\ngoal = [1, 0, 0]\n[[obstacles]]\ntype = \"cloud\"\npath = \"scattered.xyz\"\n").unwrap();
        let e = SceneWorld::from_scene(&Scene::from_path(&scene_path).unwrap()).unwrap_err();
        assert_eq!(e.kind(), crate::ErrorKind::NoObject, "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
