//! Depth sequences of moving objects (issue 14, "from a depth stream"): the synthetic depth
//! camera ([`swerve::perception::synthetic`]) renders a table-top scene whose objects move at
//! constant velocities, frame by frame at a fixed rate, and the frames are written as the
//! 16-bit depth PNGs a [`swerve::perception::DepthStream`] reads.
//!
//! Not from the paper, whose experiments perceive static scenes. Each frame draws its own
//! depth noise (the camera's seed plus the frame's index), as a real camera's frames do. The
//! example under `examples/moving_bottle/` is [`moving_bottle`] written by
//! `cargo run --release -p swerve-eval --example moving_bottle`.

use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Translation3, Vector3};
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve::perception::io::depth::{cloud_to_depth, write_png};
use swerve::perception::synthetic::{
    Solid, SyntheticCamera, SyntheticFrame, SyntheticScene, TableTop, render, tabletop_view,
};

use crate::error::{Error, Result};

/// A synthetic scene whose objects move at constant velocities, seen by a fixed camera.
#[derive(Debug, Clone)]
pub struct MovingScene {
    /// The scene at time 0.
    pub scene: SyntheticScene,
    /// Per object of `scene`, its velocity (m/s, world frame).
    pub velocities: Vec<Vector3<f64>>,
    /// The camera; frame `i` uses the noise seed `seed + i`.
    pub camera: SyntheticCamera,
    /// Frames per second.
    pub rate: f64,
}

impl MovingScene {
    /// The scene at time `t` (s): every object moved by its velocity times `t`.
    pub fn at(&self, t: f64) -> Result<SyntheticScene> {
        if self.velocities.len() != self.scene.objects.len() {
            return Err(Error::Experiment(format!(
                "moving scene: {} velocities for {} objects",
                self.velocities.len(),
                self.scene.objects.len()
            )));
        }
        let objects = self
            .scene
            .objects
            .iter()
            .zip(&self.velocities)
            .map(|(s, v)| translated(s, &(v * t)))
            .collect();
        Ok(SyntheticScene {
            table: self.scene.table,
            objects,
        })
    }

    /// The time (s) of frame `index`.
    pub fn frame_time(&self, index: usize) -> f64 {
        index as f64 / self.rate
    }

    /// Frame `index` as the camera sees it.
    pub fn render_frame(&self, index: usize) -> Result<SyntheticFrame> {
        let camera = SyntheticCamera {
            seed: self.camera.seed.wrapping_add(index as u64),
            ..self.camera
        };
        Ok(render(&self.at(self.frame_time(index))?, &camera)?)
    }

    /// The true centre of object `k` at time `t`.
    pub fn center_at(&self, k: usize, t: f64) -> Option<Vector3<f64>> {
        let v = self.velocities.get(k)?;
        self.scene.objects.get(k).map(|s| center(s) + v * t)
    }
}

/// A solid moved by `offset`.
fn translated(solid: &Solid, offset: &Vector3<f64>) -> Solid {
    let mut s = *solid;
    match &mut s {
        Solid::Cuboid { center, .. } | Solid::Cylinder { center, .. } => *center += offset,
        Solid::Ellipsoid(e) => e.center += offset,
    }
    s
}

/// A solid's centre.
fn center(solid: &Solid) -> Vector3<f64> {
    match solid {
        Solid::Cuboid { center, .. } | Solid::Cylinder { center, .. } => *center,
        Solid::Ellipsoid(e) => e.center,
    }
}

/// The example sequence: a bottle (a cylinder of radius 3.5 cm, 20 cm tall) crossing the
/// table along x at 0.2 m/s, 2 cm a frame at 10 Hz, and a ball that stands still, seen by
/// the Kinect-like camera of [`tabletop_view`].
pub fn moving_bottle() -> Result<MovingScene> {
    Ok(MovingScene {
        scene: SyntheticScene {
            table: Some(TableTop::level()),
            objects: vec![
                Solid::Cylinder {
                    center: Vector3::new(-0.25, -0.05, 0.1),
                    radius: 0.035,
                    half_height: 0.1,
                    rotation: Matrix3::identity(),
                },
                Solid::Ellipsoid(Ellipsoid::sphere(Vector3::new(0.3, 0.12, 0.05), 0.05)?),
            ],
        },
        velocities: vec![Vector3::new(0.2, 0.0, 0.0), Vector3::zeros()],
        camera: SyntheticCamera::kinect(tabletop_view()?, 14),
        rate: 10.0,
    })
}

/// Renders frames `0..count` of `moving` and writes them to `dir` as
/// `{prefix}{index:03}.png` (16-bit depth PNGs in millimetres), each atomically; returns the
/// paths.
pub fn write_sequence(
    moving: &MovingScene,
    count: usize,
    dir: &Path,
    prefix: &str,
) -> Result<Vec<PathBuf>> {
    (0..count)
        .map(|i| {
            let frame = moving.render_frame(i)?;
            let cloud = &frame.cloud;
            let png = write_png(&cloud_to_depth(cloud)?, cloud.width(), cloud.height())?;
            let path = dir.join(format!("{prefix}{i:03}.png"));
            swerve::io::write_atomically(&path, &png)?;
            Ok(path)
        })
        .collect()
}

/// The camera's pose as a scene's `depth.camera_pose` takes it: position and unit quaternion.
pub fn camera_pose_json(camera: &SyntheticCamera) -> serde_json::Value {
    let Translation3 { vector: t } = camera.pose.translation;
    let q = camera.pose.rotation;
    serde_json::json!({
        "position": [t.x, t.y, t.z],
        "rotation": {"w": q.w, "x": q.i, "y": q.j, "z": q.k},
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn objects_move_at_their_velocities() {
        let moving = moving_bottle().unwrap();
        let later = moving.at(1.5).unwrap();
        let Solid::Cylinder { center, .. } = later.objects[0] else {
            panic!("the bottle is a cylinder");
        };
        assert!((center - Vector3::new(0.05, -0.05, 0.1)).norm() < 1e-12);
        assert_eq!(later.objects[1], moving.scene.objects[1]);
        assert_eq!(moving.center_at(0, 1.5), Some(center));
        assert!((moving.frame_time(3) - 0.3).abs() < 1e-12);
        let wrong = MovingScene {
            velocities: vec![Vector3::zeros()],
            ..moving
        };
        assert!(wrong.at(0.0).is_err());
    }
}
