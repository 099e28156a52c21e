//! Forward kinematics (every chain frame, the TCP, every capsule in the world) and the
//! geometric Jacobian of any point of the arm, the TCP's included (beyond the paper: its
//! motions are end-effector paths; an arm has to follow them).
//!
//! Frame `0` is the base link's, placed by the robot's base pose; frame `k + 1` is frame `k`
//! moved by the joint origin and the motion of joint `k` (a rotation about its axis, or a
//! translation along it). Joint `k`'s axis in the world is frame `k + 1`'s rotation of the
//! axis, and a revolute joint's axis passes through frame `k + 1`'s origin, so the Jacobian's
//! column `k` for a point `p` moving with frame `f > k` is `[z_k x (p - o_k); z_k]` (revolute)
//! or `[z_k; 0]` (prismatic), and zero for `f <= k`. Rows 0-2 are the linear velocity, rows
//! 3-5 the angular velocity, both in the world frame.
//!
//! [`Kinematics`] owns a copy of the chain and preallocated buffers: [`Kinematics::update`]
//! and the Jacobians never allocate.

use nalgebra::{Isometry3, Matrix3xX, SMatrix, Translation3, Unit, UnitQuaternion, Vector3};

use crate::model::{Capsule, JointKind, JointVector, MAX_JOINTS, Robot};

/// The geometric Jacobian: 6 rows (linear, angular), one column per joint (the unused
/// trailing columns of a shorter chain zero).
pub type Jacobian = SMatrix<f64, 6, MAX_JOINTS>;

/// The linear rows of a Jacobian: the velocity of one point.
pub type PointJacobian = SMatrix<f64, 3, MAX_JOINTS>;

/// One joint as the kinematics needs it.
#[derive(Debug, Clone, Copy)]
struct ChainJoint {
    origin: Isometry3<f64>,
    axis: Unit<Vector3<f64>>,
    kind: JointKind,
}

/// Forward kinematics of one robot, with its buffers.
#[derive(Debug, Clone)]
pub struct Kinematics {
    base: Isometry3<f64>,
    joints: Vec<ChainJoint>,
    tcp_offset: Isometry3<f64>,
    /// Every capsule in the frame of the chain frame it moves with.
    local_capsules: Vec<Capsule>,
    /// Per capsule: the chain frame it moves with.
    capsule_frames: Vec<usize>,
    /// Per capsule: the index of its link in [`Robot::links`].
    capsule_links: Vec<usize>,
    /// The chain frames in the world at the last update (`dof + 1`).
    frames: Vec<Isometry3<f64>>,
    /// The TCP in the world at the last update.
    tcp: Isometry3<f64>,
    /// The capsules in the world at the last update.
    capsules: Vec<Capsule>,
    /// Joint axes in the world at the last update.
    axes: Vec<Vector3<f64>>,
}

impl Kinematics {
    /// The kinematics of `robot`, updated at its rest pose.
    pub fn new(robot: &Robot) -> Self {
        let mut local_capsules = Vec::new();
        let mut capsule_frames = Vec::new();
        let mut capsule_links = Vec::new();
        for (l, link) in robot.links.iter().enumerate() {
            for c in &link.capsules {
                local_capsules.push(c.transformed(&link.offset));
                capsule_frames.push(link.frame);
                capsule_links.push(l);
            }
        }
        let mut k = Self {
            base: robot.base,
            joints: robot
                .joints
                .iter()
                .map(|j| ChainJoint {
                    origin: j.origin,
                    axis: j.axis,
                    kind: j.kind,
                })
                .collect(),
            tcp_offset: robot.tcp,
            capsules: local_capsules.clone(),
            local_capsules,
            capsule_frames,
            capsule_links,
            frames: vec![Isometry3::identity(); robot.dof() + 1],
            tcp: Isometry3::identity(),
            axes: vec![Vector3::zeros(); robot.dof()],
        };
        k.update(&robot.rest_pose());
        k
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// Moves every frame, the TCP and the capsules to the joint values `q`.
    pub fn update(&mut self, q: &JointVector) {
        let mut at = self.base;
        self.frames[0] = at;
        for (k, j) in self.joints.iter().enumerate() {
            let motion = match j.kind {
                JointKind::Revolute => Isometry3::from_parts(
                    Translation3::identity(),
                    UnitQuaternion::from_axis_angle(&j.axis, q[k]),
                ),
                JointKind::Prismatic => {
                    let t = j.axis.into_inner() * q[k];
                    Isometry3::translation(t.x, t.y, t.z)
                }
            };
            at = at * j.origin * motion;
            self.frames[k + 1] = at;
            self.axes[k] = at.rotation * j.axis.into_inner();
        }
        self.tcp = at * self.tcp_offset;
        for ((world, local), &f) in self
            .capsules
            .iter_mut()
            .zip(&self.local_capsules)
            .zip(&self.capsule_frames)
        {
            *world = local.transformed(&self.frames[f]);
        }
    }

    /// The chain frames in the world (`dof + 1`: the base link's, then one per joint).
    pub fn frames(&self) -> &[Isometry3<f64>] {
        &self.frames
    }

    /// The TCP's pose in the world.
    pub fn tcp(&self) -> &Isometry3<f64> {
        &self.tcp
    }

    /// Every capsule in the world, links in [`Robot::links`] order.
    pub fn capsules(&self) -> &[Capsule] {
        &self.capsules
    }

    /// The chain frame capsule `c` moves with.
    pub fn capsule_frame(&self, c: usize) -> usize {
        self.capsule_frames[c]
    }

    /// The link (index into [`Robot::links`]) capsule `c` belongs to.
    pub fn capsule_link(&self, c: usize) -> usize {
        self.capsule_links[c]
    }

    /// The world position of a point fixed in the TCP frame (`local` in TCP coordinates).
    pub fn tcp_point(&self, local: &Vector3<f64>) -> Vector3<f64> {
        self.tcp.transform_point(&(*local).into()).coords
    }

    /// The linear Jacobian of the world point `p` moving with chain frame `frame`.
    pub fn point_jacobian(&self, p: &Vector3<f64>, frame: usize, out: &mut PointJacobian) {
        out.fill(0.0);
        for k in 0..frame.min(self.dof()) {
            let z = self.axes[k];
            let column = match self.joints[k].kind {
                JointKind::Revolute => z.cross(&(p - self.frames[k + 1].translation.vector)),
                JointKind::Prismatic => z,
            };
            out.fixed_view_mut::<3, 1>(0, k).copy_from(&column);
        }
    }

    /// Adds `weight J_p^T n` to `out`, `J_p` the linear Jacobian of the world point `p` moving
    /// with chain frame `frame` ([`Kinematics::point_jacobian`]): the joint velocities that
    /// push `p` along `n`, without forming `J_p` (its columns past `frame` are zero and add
    /// nothing).
    #[inline]
    pub fn add_point_jacobian_transpose(
        &self,
        p: &Vector3<f64>,
        frame: usize,
        n: &Vector3<f64>,
        weight: f64,
        out: &mut JointVector,
    ) {
        for k in 0..frame.min(self.dof()) {
            let z = self.axes[k];
            let column = match self.joints[k].kind {
                JointKind::Revolute => z.cross(&(p - self.frames[k + 1].translation.vector)),
                JointKind::Prismatic => z,
            };
            out[k] += (column.x * n.x + column.y * n.y + column.z * n.z) * weight;
        }
    }

    /// Adds the joint velocities `sum_j w_j J_j^T n_j` of many pushes at once: `force[f]` and
    /// `moment[f]` (one per chain frame, `dof + 1`) are the sums `sum w n` and
    /// `sum p x (w n)` (about the world origin) over the pushes at points `p` moving with frame
    /// `f`. Joint `k`'s share is `z_k . (M - o_k x F)` (revolute) or `z_k . F` (prismatic),
    /// `F` and `M` summed over the frames after `k`: what
    /// [`Kinematics::add_point_jacobian_transpose`] adds push by push, in `O(dof)` per tick
    /// instead of per push.
    pub fn add_wrenches_jacobian_transpose(
        &self,
        force: &[Vector3<f64>],
        moment: &[Vector3<f64>],
        out: &mut JointVector,
    ) {
        let mut f = Vector3::zeros();
        let mut m = Vector3::zeros();
        for k in (0..self.dof()).rev() {
            if let (Some(fk), Some(mk)) = (force.get(k + 1), moment.get(k + 1)) {
                f += fk;
                m += mk;
            }
            let z = self.axes[k];
            out[k] += match self.joints[k].kind {
                JointKind::Revolute => {
                    z.dot(&(m - self.frames[k + 1].translation.vector.cross(&f)))
                }
                JointKind::Prismatic => z.dot(&f),
            };
        }
    }

    /// The geometric Jacobian of the world point `p` moving with the last chain frame (the
    /// TCP's): linear velocity of `p`, angular velocity of the hand.
    pub fn jacobian(&self, p: &Vector3<f64>, out: &mut Jacobian) {
        out.fill(0.0);
        for k in 0..self.dof() {
            let z = self.axes[k];
            let (linear, angular) = match self.joints[k].kind {
                JointKind::Revolute => (z.cross(&(p - self.frames[k + 1].translation.vector)), z),
                JointKind::Prismatic => (z, Vector3::zeros()),
            };
            out.fixed_view_mut::<3, 1>(0, k).copy_from(&linear);
            out.fixed_view_mut::<3, 1>(3, k).copy_from(&angular);
        }
    }

    /// The geometric Jacobian of the TCP.
    pub fn tcp_jacobian(&self, out: &mut Jacobian) {
        let p = self.tcp.translation.vector;
        self.jacobian(&p, out);
    }

    /// The positions of the chain frames' origins, base first, then the TCP (for figures).
    pub fn skeleton(&self) -> Matrix3xX<f64> {
        let mut m = Matrix3xX::zeros(self.frames.len() + 1);
        for (k, f) in self.frames.iter().enumerate() {
            m.set_column(k, &f.translation.vector);
        }
        m.set_column(self.frames.len(), &self.tcp.translation.vector);
        m
    }
}
