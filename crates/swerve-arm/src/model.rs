//! The robot from its URDF (and SRDF): the serial chain from the base link to the TCP link,
//! its joints and limits, each link's collision primitives as capsules, a base pose and the
//! named poses (beyond the paper, which stops at the end-effector: its conclusion names the
//! whole arm as what is left).
//!
//! The chain is the unique path of the URDF's tree from the base link (by default the root,
//! the link that is no joint's child) to the TCP link. Its revolute and prismatic joints are
//! the robot's joints (at most [`MAX_JOINTS`]); its fixed joints fold into the transforms
//! between them. Every other link hangs rigidly off a chain link: through fixed joints, or
//! through movable joints off the chain (the Panda's fingers), which are frozen at 0 clamped
//! into their limits (the fingers closed); they are no joints of the robot, but their
//! capsules count for the clearance and the hand's box.
//!
//! Collision primitives become capsules in the link's frame: a cylinder (or a URDF capsule) of
//! radius `r` and length `l` becomes the capsule of radius `r` round its axis segment of
//! length `l` (it contains the cylinder, which it caps with two half-spheres), a sphere a
//! capsule of zero length. The URDFs of Franka's primitive collision model draw each capsule
//! as a cylinder and the two spheres that cap it: a sphere that lies inside another capsule of
//! its link is dropped, so the Panda has 13 capsules rather than 39. Boxes and meshes are
//! errors (no capsule represents them faithfully): use a primitive collision model.
//!
//! The SRDF gives the named poses (`group_state`); a state names joint values, and joints it
//! leaves out take 0 clamped into their limits. The Panda's `ready` pose is what
//! example-robot-data's SRDF calls `default` (Franka's MoveIt configuration calls it `ready`):
//! [`Robot::named_pose`] answers `ready` with `default` when the SRDF has no `ready`.

use std::path::Path;

use nalgebra::{Isometry3, SVector, Translation3, Unit, UnitQuaternion, Vector3};
use serde::Deserialize;
use swerve::{Error, Result};

/// The largest number of joints a chain may have (the Panda's 7): joint vectors and Jacobians
/// are fixed-size, so the control tick needs no heap.
pub const MAX_JOINTS: usize = 7;

/// Joint values (rad or m), the unused trailing entries of a shorter chain zero.
pub type JointVector = SVector<f64, MAX_JOINTS>;

/// A sphere lies inside a capsule when it does to this tolerance (m): the URDFs write the
/// cylinders' rotations to 3 decimals (`rpy="1.57 0 0"`), which moves their ends by ~0.1 mm.
const CONTAINED_TOLERANCE: f64 = 2e-4;

/// How a joint moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// A rotation about the axis (URDF `revolute`, or `continuous` with infinite limits).
    Revolute,
    /// A translation along the axis.
    Prismatic,
}

/// One joint of the chain.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// The URDF name.
    pub name: String,
    /// Revolute or prismatic.
    pub kind: JointKind,
    /// The unit axis in the joint's frame.
    pub axis: Unit<Vector3<f64>>,
    /// The joint's frame in the previous joint's moved frame (or the base link's), the fixed
    /// joints between them folded in.
    pub origin: Isometry3<f64>,
    /// Lower position limit.
    pub lower: f64,
    /// Upper position limit.
    pub upper: f64,
    /// Velocity limit (rad/s or m/s, > 0).
    pub velocity: f64,
}

/// A capsule: the points within `radius` of the segment from `a` to `b`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Capsule {
    /// One end of the axis segment.
    pub a: Vector3<f64>,
    /// The other end (equal to `a` for a sphere).
    pub b: Vector3<f64>,
    /// Radius (m, >= 0).
    pub radius: f64,
}

impl Capsule {
    /// The capsule moved by `pose`.
    pub fn transformed(&self, pose: &Isometry3<f64>) -> Self {
        Self {
            a: pose.transform_point(&self.a.into()).coords,
            b: pose.transform_point(&self.b.into()).coords,
            radius: self.radius,
        }
    }

    /// The distance from `p` to the axis segment.
    pub fn axis_distance(&self, p: &Vector3<f64>) -> f64 {
        let ab = self.b - self.a;
        let length_sq = ab.norm_squared();
        let s = if length_sq > 0.0 {
            ((p - self.a).dot(&ab) / length_sq).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (self.a + ab * s - p).norm()
    }
}

/// A link with collision geometry, rigidly attached to one frame of the chain.
#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    /// The URDF name.
    pub name: String,
    /// The chain frame it moves with: 0 the base link, `k` the frame moved by joint `k - 1`.
    pub frame: usize,
    /// The link's frame in that chain frame.
    pub offset: Isometry3<f64>,
    /// Its collision capsules in the link's frame.
    pub capsules: Vec<Capsule>,
}

/// A serial arm: the chain, its links' capsules, its base pose and its named poses.
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    /// The URDF's robot name.
    pub name: String,
    /// The base link.
    pub base_link: String,
    /// The TCP link.
    pub tcp_link: String,
    /// The base link's pose in the world.
    pub base: Isometry3<f64>,
    /// The movable joints from the base to the TCP, in order.
    pub joints: Vec<Joint>,
    /// The TCP link's frame in the last joint's moved frame.
    pub tcp: Isometry3<f64>,
    /// The links that have collision geometry.
    pub links: Vec<Link>,
    /// Named poses `(name, joint values)`, from the SRDF.
    pub named_poses: Vec<(String, JointVector)>,
    /// The hand: the links (indices into `links`) of the link the TCP hangs from and of
    /// everything below it (the Panda's hand and fingers).
    pub hand: Vec<usize>,
}

/// The URDF's tree as the chain extraction sees it.
struct Tree<'a> {
    robot: &'a urdf_rs::Robot,
    origin: &'a str,
}

impl Tree<'_> {
    fn parent_joint(&self, link: &str) -> Option<&urdf_rs::Joint> {
        self.robot.joints.iter().find(|j| j.child.link == link)
    }

    fn has_link(&self, link: &str) -> bool {
        self.robot.links.iter().any(|l| l.name == link)
    }

    /// The joints from `base` down to `tip`, in order, or an error naming both.
    fn path(&self, base: &str, tip: &str) -> Result<Vec<&urdf_rs::Joint>> {
        let mut path = Vec::new();
        let mut link = tip;
        while link != base {
            let Some(joint) = self.parent_joint(link) else {
                return Err(Error::format(
                    "URDF",
                    self.origin,
                    format!("no path from the base link `{base}` to the TCP link `{tip}`"),
                ));
            };
            if path.len() > self.robot.joints.len() {
                return Err(Error::format(
                    "URDF",
                    self.origin,
                    format!("the joints above `{tip}` form a cycle"),
                ));
            }
            path.push(joint);
            link = &joint.parent.link;
        }
        path.reverse();
        Ok(path)
    }

    /// An error about this URDF.
    fn error(&self, why: impl Into<String>) -> Error {
        Error::format("URDF", self.origin, why)
    }

    /// The base link: `base_link` when given, else the tree's one root.
    fn base(&self, base_link: Option<&str>) -> Result<String> {
        if let Some(b) = base_link {
            return Ok(b.to_string());
        }
        let roots: Vec<&str> = self
            .robot
            .links
            .iter()
            .map(|l| l.name.as_str())
            .filter(|l| self.parent_joint(l).is_none())
            .collect();
        match roots.as_slice() {
            [root] => Ok(root.to_string()),
            [] => Err(self.error("no root link (no links, or a cycle)")),
            many => Err(self.error(format!(
                "several root links ({}): name the base link",
                many.join(", ")
            ))),
        }
    }

    /// The chain along `path` (from `base` to `tcp_link`): its movable joints, the fixed
    /// joints folded into them, and where each link of the path sits.
    fn chain(&self, base: &str, tcp_link: &str, path: &[&urdf_rs::Joint]) -> Result<Chain> {
        let mut joints = Vec::new();
        let mut placed: Placements = vec![(base.to_string(), 0, Isometry3::identity())];
        let mut pending = Isometry3::identity();
        for j in path {
            let at = pending * pose(&j.origin);
            match j.joint_type {
                urdf_rs::JointType::Fixed => pending = at,
                urdf_rs::JointType::Revolute
                | urdf_rs::JointType::Continuous
                | urdf_rs::JointType::Prismatic => {
                    joints.push(self.chain_joint(j, at)?);
                    pending = Isometry3::identity();
                }
                _ => {
                    return Err(self.error(format!(
                        "joint `{}`: only revolute, continuous, prismatic and fixed joints form a chain",
                        j.name
                    )));
                }
            }
            if joints.len() > MAX_JOINTS {
                return Err(self.error(format!(
                    "the chain to `{tcp_link}` has more than {MAX_JOINTS} joints"
                )));
            }
            placed.push((j.child.link.clone(), joints.len(), pending));
        }
        if joints.is_empty() {
            return Err(self.error(format!(
                "no movable joint between `{base}` and `{tcp_link}`"
            )));
        }
        Ok(Chain {
            joints,
            tcp: pending,
            placed,
        })
    }

    /// A movable joint of the chain at `origin` (its frame in the previous joint's moved
    /// frame), its axis and limits checked.
    fn chain_joint(&self, j: &urdf_rs::Joint, origin: Isometry3<f64>) -> Result<Joint> {
        let axis = Unit::try_new(Vector3::from(j.axis.xyz.0), 1e-9)
            .ok_or_else(|| self.error(format!("joint `{}`: zero axis", j.name)))?;
        let continuous = j.joint_type == urdf_rs::JointType::Continuous;
        let (lower, upper) = if continuous {
            (f64::NEG_INFINITY, f64::INFINITY)
        } else {
            (j.limit.lower, j.limit.upper)
        };
        let interval = lower.is_finite() && upper.is_finite() && lower < upper;
        if !continuous && !interval {
            return Err(self.error(format!(
                "joint `{}`: position limits [{lower}, {upper}] are not an interval",
                j.name
            )));
        }
        if !(j.limit.velocity.is_finite() && j.limit.velocity > 0.0) {
            return Err(self.error(format!(
                "joint `{}`: velocity limit {} must be positive",
                j.name, j.limit.velocity
            )));
        }
        Ok(Joint {
            name: j.name.clone(),
            kind: if j.joint_type == urdf_rs::JointType::Prismatic {
                JointKind::Prismatic
            } else {
                JointKind::Revolute
            },
            axis,
            origin,
            lower,
            upper,
            velocity: j.limit.velocity,
        })
    }

    /// Places every link off the chain from its parent, once its parent is placed (a tree,
    /// so this ends); movable joints off the chain are frozen at their rest value.
    fn place_off_chain(&self, placed: &mut Placements) {
        let mut remaining: Vec<&urdf_rs::Joint> = self
            .robot
            .joints
            .iter()
            .filter(|j| !placed.iter().any(|(l, _, _)| *l == j.child.link))
            .collect();
        while !remaining.is_empty() {
            let before = remaining.len();
            remaining.retain(|j| {
                let Some(&(_, frame, parent)) = placed.iter().find(|(l, _, _)| *l == j.parent.link)
                else {
                    return true;
                };
                let value = rest_value(j.limit.lower, j.limit.upper);
                let at = parent * pose(&j.origin) * frozen_motion(j, value);
                placed.push((j.child.link.clone(), frame, at));
                false
            });
            if remaining.len() == before {
                break;
            }
        }
    }

    /// The placed links that have collision geometry, in the file's order.
    fn collision_links(&self, placed: &Placements) -> Result<Vec<Link>> {
        let mut links = Vec::new();
        for link in &self.robot.links {
            let capsules = link_capsules(link, self.origin)?;
            if capsules.is_empty() {
                continue;
            }
            if let Some((_, frame, offset)) = placed.iter().find(|(l, _, _)| *l == link.name) {
                links.push(Link {
                    name: link.name.clone(),
                    frame: *frame,
                    offset: *offset,
                    capsules,
                });
            }
        }
        Ok(links)
    }

    /// The hand: the indices into `links` of the TCP link's parent (the last joint of
    /// `path`'s parent link) and of its descendants.
    fn hand(&self, path: &[&urdf_rs::Joint], links: &[Link]) -> Vec<usize> {
        let mut hand_names: Vec<&str> = path
            .last()
            .map(|j| j.parent.link.as_str())
            .into_iter()
            .collect();
        let mut grown = true;
        while grown {
            grown = false;
            for j in &self.robot.joints {
                if hand_names.contains(&j.parent.link.as_str())
                    && !hand_names.contains(&j.child.link.as_str())
                {
                    hand_names.push(&j.child.link);
                    grown = true;
                }
            }
        }
        links
            .iter()
            .enumerate()
            .filter(|(_, l)| hand_names.contains(&l.name.as_str()))
            .map(|(i, _)| i)
            .collect()
    }
}

/// Where each link sits: (link, chain frame, offset in that frame).
type Placements = Vec<(String, usize, Isometry3<f64>)>;

/// The chain from the base link to the TCP link as [`Tree::chain`] extracts it.
struct Chain {
    /// The movable joints, in order.
    joints: Vec<Joint>,
    /// The TCP link's frame in the last joint's moved frame.
    tcp: Isometry3<f64>,
    /// The base link and every link of the path, placed.
    placed: Placements,
}

fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p.xyz[0], p.xyz[1], p.xyz[2]),
        UnitQuaternion::from_euler_angles(p.rpy[0], p.rpy[1], p.rpy[2]),
    )
}

/// The motion of a joint off the chain frozen at `value`.
fn frozen_motion(joint: &urdf_rs::Joint, value: f64) -> Isometry3<f64> {
    let axis = Vector3::from(joint.axis.xyz.0);
    let Some(axis) = Unit::try_new(axis, 1e-12) else {
        return Isometry3::identity();
    };
    match joint.joint_type {
        urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_axis_angle(&axis, value),
        ),
        urdf_rs::JointType::Prismatic => {
            Isometry3::translation(axis.x * value, axis.y * value, axis.z * value)
        }
        _ => Isometry3::identity(),
    }
}

/// The value a joint takes when nothing sets it: 0 clamped into its limits.
fn rest_value(lower: f64, upper: f64) -> f64 {
    if lower <= upper {
        0.0f64.clamp(lower, upper)
    } else {
        0.0
    }
}

/// A link's collision primitives as capsules in its frame (spheres inside another of its
/// capsules dropped).
fn link_capsules(link: &urdf_rs::Link, origin: &str) -> Result<Vec<Capsule>> {
    let mut capsules = Vec::new();
    for (k, c) in link.collision.iter().enumerate() {
        let at = pose(&c.origin);
        let what = || format!("link `{}` collision {k}", link.name);
        let capsule = match &c.geometry {
            urdf_rs::Geometry::Cylinder { radius, length }
            | urdf_rs::Geometry::Capsule { radius, length } => {
                let half = Vector3::new(0.0, 0.0, length / 2.0);
                Capsule {
                    a: at.transform_point(&(-half).into()).coords,
                    b: at.transform_point(&half.into()).coords,
                    radius: *radius,
                }
            }
            urdf_rs::Geometry::Sphere { radius } => {
                let c = at.translation.vector;
                Capsule {
                    a: c,
                    b: c,
                    radius: *radius,
                }
            }
            urdf_rs::Geometry::Box { .. } | urdf_rs::Geometry::Mesh { .. } => {
                return Err(Error::format(
                    "URDF",
                    origin,
                    format!(
                        "{}: only cylinders, capsules and spheres become capsules (use a primitive collision model)",
                        what()
                    ),
                ));
            }
        };
        let values = [
            capsule.a.as_slice(),
            capsule.b.as_slice(),
            &[capsule.radius],
        ]
        .concat();
        if values.iter().any(|v| !v.is_finite()) || capsule.radius < 0.0 {
            return Err(Error::format(
                "URDF",
                origin,
                format!("{}: non-finite or negative size", what()),
            ));
        }
        capsules.push(capsule);
    }
    let contained = |i: usize, s: &Capsule| {
        s.a == s.b
            && capsules.iter().enumerate().any(|(j, c)| {
                j != i
                    && (c.a != c.b || j < i)
                    && c.axis_distance(&s.a) + s.radius <= c.radius + CONTAINED_TOLERANCE
            })
    };
    let keep: Vec<bool> = capsules
        .iter()
        .enumerate()
        .map(|(i, s)| !contained(i, s))
        .collect();
    Ok(capsules
        .into_iter()
        .zip(keep)
        .filter_map(|(c, k)| k.then_some(c))
        .collect())
}

impl Robot {
    /// Reads a URDF file; `tcp_link` names the end of the chain, the base is the tree's root.
    pub fn from_urdf_file(path: impl AsRef<Path>, tcp_link: &str) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Self::from_urdf_str(&text, &path.display().to_string(), None, tcp_link)
    }

    /// Parses URDF text; `origin` names it in errors. `base_link` defaults to the tree's root.
    pub fn from_urdf_str(
        text: &str,
        origin: &str,
        base_link: Option<&str>,
        tcp_link: &str,
    ) -> Result<Self> {
        let urdf = urdf_rs::read_from_string(text)
            .map_err(|e| Error::format("URDF", origin, format!("malformed: {e}")))?;
        let tree = Tree {
            robot: &urdf,
            origin,
        };
        let base = tree.base(base_link)?;
        for (role, link) in [("base", base.as_str()), ("TCP", tcp_link)] {
            if !tree.has_link(link) {
                return Err(tree.error(format!("the {role} link `{link}` is not in the file")));
            }
        }
        let path = tree.path(&base, tcp_link)?;
        let Chain {
            joints,
            tcp,
            mut placed,
        } = tree.chain(&base, tcp_link, &path)?;
        tree.place_off_chain(&mut placed);
        let links = tree.collision_links(&placed)?;
        let hand = tree.hand(&path, &links);
        Ok(Self {
            name: urdf.name.clone(),
            base_link: base,
            tcp_link: tcp_link.to_string(),
            base: Isometry3::identity(),
            joints,
            tcp,
            links,
            named_poses: Vec::new(),
            hand,
        })
    }

    /// The robot with its base at `base` in the world.
    pub fn with_base(mut self, base: Isometry3<f64>) -> Self {
        self.base = base;
        self
    }

    /// Reads the named poses of an SRDF file.
    pub fn with_srdf_file(self, path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        self.with_srdf_str(&text, &path.display().to_string())
    }

    /// Reads the named poses (`group_state`) of SRDF text; `origin` names it in errors.
    ///
    /// Parsed with quick-xml's serde reader (the XML crate urdf-rs itself depends on).
    pub fn with_srdf_str(mut self, text: &str, origin: &str) -> Result<Self> {
        #[derive(Deserialize)]
        struct Srdf {
            #[serde(rename = "group_state", default)]
            states: Vec<State>,
        }
        #[derive(Deserialize)]
        struct State {
            #[serde(rename = "@name")]
            name: String,
            #[serde(rename = "joint", default)]
            joints: Vec<StateJoint>,
        }
        #[derive(Deserialize)]
        struct StateJoint {
            #[serde(rename = "@name")]
            name: String,
            #[serde(rename = "@value")]
            value: f64,
        }
        let srdf: Srdf = quick_xml::de::from_str(text)
            .map_err(|e| Error::format("SRDF", origin, format!("malformed: {e}")))?;
        for state in srdf.states {
            let mut q = self.rest_pose();
            for j in &state.joints {
                if let Some(i) = self.joints.iter().position(|c| c.name == j.name) {
                    let joint = &self.joints[i];
                    if !(j.value >= joint.lower && j.value <= joint.upper) {
                        return Err(Error::format(
                            "SRDF",
                            origin,
                            format!(
                                "pose `{}`: joint `{}` = {} is outside its limits [{}, {}]",
                                state.name, j.name, j.value, joint.lower, joint.upper
                            ),
                        ));
                    }
                    q[i] = j.value;
                }
            }
            self.named_poses.retain(|(n, _)| *n != state.name);
            self.named_poses.push((state.name, q));
        }
        Ok(self)
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// Every joint at 0 clamped into its limits.
    pub fn rest_pose(&self) -> JointVector {
        let mut q = JointVector::zeros();
        for (i, j) in self.joints.iter().enumerate() {
            q[i] = rest_value(j.lower, j.upper);
        }
        q
    }

    /// The named pose `name` (`ready` falls back on `default`, see the module's doc).
    pub fn named_pose(&self, name: &str) -> Result<JointVector> {
        let find = |n: &str| {
            self.named_poses
                .iter()
                .find(|(p, _)| p == n)
                .map(|(_, q)| *q)
        };
        find(name)
            .or_else(|| (name == "ready").then(|| find("default")).flatten())
            .ok_or_else(|| {
                let known: Vec<&str> = self.named_poses.iter().map(|(n, _)| n.as_str()).collect();
                Error::invalid(
                    "named pose",
                    format!(
                        "`{name}` is not one of the SRDF's poses ({})",
                        if known.is_empty() {
                            "none read".into()
                        } else {
                            known.join(", ")
                        }
                    ),
                )
            })
    }

    /// Checks that `q` has finite values inside the position limits, naming the joint.
    pub fn check_joints(&self, q: &JointVector) -> Result<()> {
        for (i, j) in self.joints.iter().enumerate() {
            if !(q[i] >= j.lower && q[i] <= j.upper) {
                return Err(Error::invalid(
                    format!("joint `{}`", j.name),
                    format!("{} is outside its limits [{}, {}]", q[i], j.lower, j.upper),
                ));
            }
        }
        Ok(())
    }

    /// The index of the link named `name`, among the links with collision geometry.
    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }

    /// Total number of capsules.
    pub fn capsule_count(&self) -> usize {
        self.links.iter().map(|l| l.capsules.len()).sum()
    }
}
