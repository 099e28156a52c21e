//! A scene's `robot` key ([`swerve::scene::RobotSpec`], plain data in the runtime crate) made
//! concrete: the robot read from its URDF and SRDF, placed at its base pose, and its initial
//! joint values checked against the limits. Relative paths are the scene's (its folder).

use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
use swerve::scene::{InitialJoints, RobotSpec, Scene};
use swerve::{Error, Result};

use crate::model::{JointVector, Robot};

/// The robot of a scene's `robot` key and its initial joint values; `None` without the key.
pub fn robot_of(scene: &Scene) -> Result<Option<(Robot, JointVector)>> {
    scene
        .robot
        .as_ref()
        .map(|spec| resolve(scene, spec))
        .transpose()
}

/// The robot of `spec`, paths resolved against `scene`'s folder.
pub fn resolve(scene: &Scene, spec: &RobotSpec) -> Result<(Robot, JointVector)> {
    spec.validate()?;
    let mut robot = Robot::from_urdf_file(scene.resolve(&spec.urdf), &spec.tcp_link)?;
    if let Some(srdf) = &spec.srdf {
        robot = robot.with_srdf_file(scene.resolve(srdf))?;
    }
    if let Some(base) = &spec.base {
        let rotation = match &base.rotation {
            Some(r) => r.matrix("robot.base.rotation")?,
            None => Matrix3::identity(),
        };
        robot = robot.with_base(Isometry3::from_parts(
            Translation3::from(Vector3::from(base.position)),
            UnitQuaternion::from_matrix(&rotation),
        ));
    }
    let q = match &spec.initial {
        InitialJoints::Named(name) => robot
            .named_pose(name)
            .map_err(|e| Error::invalid("robot.initial", e.to_string()))?,
        InitialJoints::Values(values) => {
            if values.len() != robot.dof() {
                return Err(Error::invalid(
                    "robot.initial",
                    format!(
                        "{} values for the {} joints of `{}`",
                        values.len(),
                        robot.dof(),
                        robot.name
                    ),
                ));
            }
            let mut q = JointVector::zeros();
            q.as_mut_slice()[..values.len()].copy_from_slice(values);
            robot
                .check_joints(&q)
                .map_err(|e| Error::invalid("robot.initial", e.to_string()))?;
            q
        }
    };
    Ok((robot, q))
}
