//! The per-tick inverse kinematics that makes the arm follow the modulated end-effector path
//! (beyond the paper, which executes its paths on the Panda without saying how): damped least
//! squares on the TCP's geometric Jacobian, the joint position and velocity limits enforced by
//! saturating joints one at a time, and the redundancy (7 joints, a 6-D task) used to keep
//! away from the joint limits and to push the links away from the obstacles and the table.
//!
//! One tick, at joint values `q`, for a target pose (position of the tracked point, the
//! hand's orientation):
//! 1. The task velocity `v = [e_p; e_o] / dt` corrects the whole error in one tick (`e_p` the
//!    position error, `e_o` the rotation vector of `R_target R^T`); the path's own velocity is
//!    in it, since the target moves along the path.
//! 2. Damped least squares, `qdot = J^T (J J^T + lambda^2 I)^(-1) v`, with the damping of
//!    Nakamura and Hanafusa: `lambda^2 = lambda_max^2 (1 - (w / w_0)^2)` below the
//!    manipulability `w_0` (`w = sqrt(det J J^T)`), 0 above, so away from singularities the
//!    solution is exact.
//! 3. The null space: the joints' pull towards the middle of their ranges, and per link
//!    capsule and obstacle (or the table) nearer than the influence distance `d_i`, a push
//!    `k ((d_i - d) / d_i)^2 J_c^T n` (`J_c` the linear Jacobian of the capsule's closest
//!    point, `n` the direction away from the obstacle), projected by
//!    `I - J^T (J J^T + lambda^2 I)^(-1) J` so it leaves the hand's motion alone. The pushes
//!    are summed per chain frame as a force `sum w n` and a moment `sum p x w n`, and all of
//!    them go through one `J^T` ([`Kinematics::add_wrenches_jacobian_transpose`]).
//! 4. Limits (the saturation in the null space of Flacco et al., "Control of redundant robots
//!    under hard joint constraints", 2015, without its task scaling): each joint's velocity is
//!    bounded by its velocity limit and by what keeps it inside its position limits over the
//!    tick; the joint that overshoots its bound most is fixed at that bound and the task is
//!    solved again with the others, until none overshoots. A final clamp makes the limits
//!    hold exactly whatever happens.
//! 5. Report: the error after the tick, and if it exceeds the tolerance (1 mm, 1 degree) the
//!    reason: out of reach, a singularity (the damping was active), a joint's position or
//!    velocity limit (a joint was saturated), or a target that jumped further than one tick
//!    corrects (lagging).
//!
//! The distances of step 3 are exact (to 0.1 mm) for the pairs whose cheap lower bound
//! ([`crate::clearance::bounding_distance`]) is within the influence distance, and the
//! search of a pair stops once its lower bound passes that distance: the others are farther
//! and push nothing; the ellipsoid's bounding sphere alone
//! ([`crate::clearance::bounding_sphere_distance`]) culls most far pairs before the full bound
//! is computed. Each pair's search starts from where the last tick found its minimum.
//!
//! Steps 2 and 3 share one factorisation: `J J^T` is formed once (its Cholesky factor gives
//! `w`), and each solve of step 4 factors `J J^T + lambda^2 I` of the free joints once and
//! solves it once for the task and the projected wish together,
//! `qdot = wish + J^T (J J^T + lambda^2 I)^(-1) (v - J wish)`. [`Ik::tick`] never allocates:
//! every buffer is made by [`Ik::new`].

use nalgebra::{Cholesky, SMatrix, SVector, UnitQuaternion, Vector3};
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve::{Error, Result};

use crate::clearance::{
    PreparedEllipsoid, Proximity, Table, WarmStart, bounding_sphere_distance,
    capsule_ellipsoid_warm, capsule_table, table_exempt,
};
use crate::kinematics::{Jacobian, Kinematics};
use crate::model::{Capsule, JointVector, MAX_JOINTS, Robot};

/// Options of the inverse kinematics.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct IkOptions {
    /// The tracked point in the TCP frame (m; default the TCP itself).
    pub tool: Vector3<f64>,
    /// The largest damping `lambda_max` (default 0.05).
    pub max_damping: f64,
    /// The manipulability `w_0` below which the damping grows (default 0.01).
    pub manipulability_threshold: f64,
    /// The null-space pull towards the middle of the joint ranges, in rad/s at a limit
    /// (default 0.5).
    pub joint_centering: f64,
    /// Whether the null space pushes the links away from the obstacles and the table.
    pub avoidance: bool,
    /// The push's gain `k` (1/s; default 100).
    pub avoidance_gain: f64,
    /// The influence distance `d_i` (m; default 0.15): links farther than this are not pushed.
    pub influence: f64,
    /// The tolerance of the capsule distances (m; default 1e-4).
    pub distance_tolerance: f64,
    /// The position error above which a tick is reported (m; default 1e-3).
    pub position_tolerance: f64,
    /// The orientation error above which a tick is reported (rad; default 1 degree).
    pub orientation_tolerance: f64,
    /// Obstacles whose warm starts are kept between ticks (default 16; more are allowed,
    /// without warm start).
    pub max_obstacles: usize,
}

impl Default for IkOptions {
    fn default() -> Self {
        Self {
            tool: Vector3::zeros(),
            max_damping: 0.05,
            manipulability_threshold: 0.01,
            joint_centering: 0.5,
            avoidance: true,
            avoidance_gain: 100.0,
            influence: 0.15,
            distance_tolerance: 1e-4,
            position_tolerance: 1e-3,
            orientation_tolerance: 1f64.to_radians(),
            max_obstacles: 16,
        }
    }
}

impl IkOptions {
    /// The same options without the null-space avoidance of obstacles and table.
    pub fn without_avoidance(self) -> Self {
        Self {
            avoidance: false,
            ..self
        }
    }

    /// The same options tracking `tool` (TCP frame) instead of the TCP.
    pub fn with_tool(self, tool: Vector3<f64>) -> Self {
        Self { tool, ..self }
    }

    /// Checks that every value is finite and in its domain.
    pub fn validate(&self) -> Result<()> {
        swerve::error::ensure_finite("ik tool", self.tool.as_slice())?;
        let positive = [
            ("ik max_damping", self.max_damping, true),
            (
                "ik manipulability_threshold",
                self.manipulability_threshold,
                false,
            ),
            ("ik joint_centering", self.joint_centering, true),
            ("ik avoidance_gain", self.avoidance_gain, true),
            ("ik influence", self.influence, false),
            ("ik distance_tolerance", self.distance_tolerance, false),
            ("ik position_tolerance", self.position_tolerance, false),
            (
                "ik orientation_tolerance",
                self.orientation_tolerance,
                false,
            ),
        ];
        for (what, v, zero_ok) in positive {
            if !(v.is_finite() && (v > 0.0 || (zero_ok && v == 0.0))) {
                return Err(Error::invalid(
                    what,
                    format!("must be a finite value > 0, got {v}"),
                ));
            }
        }
        Ok(())
    }
}

/// A target of one tick: where the tracked point goes and how the hand is turned.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Target {
    /// The tracked point's position (world).
    pub position: Vector3<f64>,
    /// The TCP's orientation (world).
    pub rotation: UnitQuaternion<f64>,
}

/// Why a tick ended farther from its target than the tolerance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Unreachable {
    /// The target is farther from the first joint than the chain reaches.
    OutOfReach {
        /// Distance of the target from the first joint (m).
        distance: f64,
        /// The chain's reach (m): the sum of its links' lengths.
        reach: f64,
    },
    /// The Jacobian is near singular (the damping was active).
    Singularity {
        /// The manipulability `sqrt(det J J^T)`.
        manipulability: f64,
    },
    /// A joint was held at its position limit.
    PositionLimit {
        /// The joint's index.
        joint: usize,
    },
    /// A joint was held at its velocity limit.
    VelocityLimit {
        /// The joint's index.
        joint: usize,
    },
    /// The target moved further than one tick corrects; the next ticks catch up.
    Lagging,
}

impl std::fmt::Display for Unreachable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Unreachable::OutOfReach { distance, reach } => {
                write!(
                    f,
                    "out of reach ({distance:.3} m from the first joint, reach {reach:.3} m)"
                )
            }
            Unreachable::Singularity { manipulability } => {
                write!(
                    f,
                    "near a singularity (manipulability {manipulability:.2e})"
                )
            }
            Unreachable::PositionLimit { joint } => {
                write!(f, "joint {} at its position limit", joint + 1)
            }
            Unreachable::VelocityLimit { joint } => {
                write!(f, "joint {} at its velocity limit", joint + 1)
            }
            Unreachable::Lagging => write!(f, "lagging behind a target that jumped"),
        }
    }
}

/// What one tick did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tick {
    /// Distance from the tracked point to its target after the tick (m).
    pub position_error: f64,
    /// Angle between the hand's orientation and its target after the tick (rad).
    pub orientation_error: f64,
    /// Why the error exceeds the tolerance, if it does.
    pub unreachable: Option<Unreachable>,
    /// The joint velocities commanded (rad/s or m/s).
    pub velocity: JointVector,
    /// The smallest capsule-obstacle distance seen before the step (m): exact within the
    /// influence distance, a lower bound beyond.
    pub min_clearance: f64,
    /// The smallest capsule-table distance before the step (m; +inf without a table).
    pub min_table_clearance: f64,
}

/// How a joint's velocity bound came about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Bound {
    Velocity,
    Position,
}

type Matrix6 = SMatrix<f64, 6, 6>;

/// Added to the damping so that `J J^T` stays positive definite with saturated joints' columns
/// removed; it moves a solution by ~1e-7 of itself where `J` is well conditioned.
const REGULARISATION: f64 = 1e-9;
type Vector6 = SVector<f64, 6>;

/// The inverse kinematics of one robot, with its buffers.
#[derive(Debug, Clone)]
pub struct Ik {
    kinematics: Kinematics,
    options: IkOptions,
    dof: usize,
    lower: JointVector,
    upper: JointVector,
    velocity: JointVector,
    reach: f64,
    /// Per link: left out of the table's clearance (the base column).
    exempt: Vec<bool>,
    /// Warm starts per (capsule, obstacle).
    hints: Vec<WarmStart>,
    /// The obstacles of the current tick made ready for the capsule queries (capacity
    /// `max_obstacles`; further obstacles are made ready per query).
    prepared: Vec<PreparedEllipsoid>,
    /// The joint values the kinematics was last updated to.
    updated_at: JointVector,
}

/// The largest `|q_i - mid_i| / half_range_i` of a finite range is 1; a continuous joint has
/// no middle and is not pulled.
fn centering(q: f64, lower: f64, upper: f64) -> f64 {
    if lower.is_finite() && upper.is_finite() {
        let half = 0.5 * (upper - lower);
        (q - 0.5 * (upper + lower)) / half
    } else {
        0.0
    }
}

impl Ik {
    /// The inverse kinematics of `robot` with `options`.
    pub fn new(robot: &Robot, options: IkOptions) -> Result<Self> {
        options.validate()?;
        let dof = robot.dof();
        let mut lower = JointVector::zeros();
        let mut upper = JointVector::zeros();
        let mut velocity = JointVector::zeros();
        for (i, j) in robot.joints.iter().enumerate() {
            lower[i] = j.lower;
            upper[i] = j.upper;
            velocity[i] = j.velocity;
        }
        // The reach from the first joint: every later joint's offset, the TCP's and the tool's.
        let reach = robot
            .joints
            .iter()
            .skip(1)
            .map(|j| j.origin.translation.vector.norm())
            .sum::<f64>()
            + (robot.tcp.translation.vector + robot.tcp.rotation * options.tool).norm();
        let kinematics = Kinematics::new(robot);
        let capsules = kinematics.capsules().len();
        Ok(Self {
            updated_at: robot.rest_pose(),
            kinematics,
            options,
            dof,
            lower,
            upper,
            velocity,
            reach,
            exempt: table_exempt(robot),
            hints: vec![WarmStart::NONE; capsules * options.max_obstacles],
            prepared: Vec::with_capacity(options.max_obstacles),
        })
    }

    /// The options.
    pub fn options(&self) -> &IkOptions {
        &self.options
    }

    /// The kinematics, updated to the joint values of the last tick (or [`Ik::update`]).
    pub fn kinematics(&self) -> &Kinematics {
        &self.kinematics
    }

    /// The chain's reach from its first joint (m).
    pub fn reach(&self) -> f64 {
        self.reach
    }

    /// Updates the kinematics to `q` (a no-op when they already are).
    pub fn update(&mut self, q: &JointVector) {
        if *q != self.updated_at {
            self.kinematics.update(q);
            self.updated_at = *q;
        }
    }

    /// The tracked point in the world at the last update.
    pub fn tool_position(&self) -> Vector3<f64> {
        self.kinematics.tcp_point(&self.options.tool)
    }

    /// The position and orientation errors (m, rad) to `target` at the last update.
    pub fn errors(&self, target: &Target) -> (Vector3<f64>, Vector3<f64>) {
        let position = target.position - self.tool_position();
        let rotation = (target.rotation * self.kinematics.tcp().rotation.inverse()).scaled_axis();
        (position, rotation)
    }

    /// The null-space velocity that pushes the links away from the obstacles and the table
    /// (added to `out`); returns the smallest obstacle and table clearances seen.
    fn avoidance(
        &mut self,
        obstacles: &[Ellipsoid],
        table: Option<&Table>,
        out: &mut JointVector,
    ) -> (f64, f64) {
        let o = self.options;
        self.prepared.clear();
        self.prepared.extend(
            obstacles
                .iter()
                .take(o.max_obstacles)
                .map(PreparedEllipsoid::new),
        );
        let mut min_obstacle = f64::INFINITY;
        let mut min_table = f64::INFINITY;
        // Per chain frame, the pushes' sum and moment about the origin (one `J^T` at the end).
        let mut force = [Vector3::zeros(); MAX_JOINTS + 1];
        let mut moment = [Vector3::zeros(); MAX_JOINTS + 1];
        let capsules = self.kinematics.capsules().len();
        for c in 0..capsules {
            let capsule = self.kinematics.capsules()[c];
            let frame = self.kinematics.capsule_frame(c);
            let link = self.kinematics.capsule_link(c);
            let mut push = |d: f64, point: &Vector3<f64>, normal: &Vector3<f64>| {
                if o.avoidance && d < o.influence {
                    let w = o.avoidance_gain * ((o.influence - d) / o.influence).powi(2);
                    let f = normal * w;
                    force[frame] += f;
                    moment[frame] += point.cross(&f);
                }
            };
            for (k, e) in obstacles.iter().enumerate() {
                if let Some(p) = self.proximity(c, &capsule, k, e, &mut min_obstacle) {
                    push(p.distance, &p.point, &p.normal);
                }
            }
            if let Some(t) = table
                && !self.exempt[link]
            {
                let p = capsule_table(&capsule.a, &capsule.b, capsule.radius, t);
                min_table = min_table.min(p.distance);
                push(p.distance, &p.point, &p.normal);
            }
        }
        let frames = self.dof + 1;
        self.kinematics
            .add_wrenches_jacobian_transpose(&force[..frames], &moment[..frames], out);
        (min_obstacle, min_table)
    }

    /// The proximity of capsule `c` (`capsule`) to obstacle `k` (`e`) when it may push (its
    /// bound within the influence distance), its search warm-started from the last tick's;
    /// `min_obstacle` lowered to the clearance seen (a bound for a pair beyond the influence).
    /// `None` for a pair beyond both the influence and `min_obstacle`.
    fn proximity(
        &mut self,
        c: usize,
        capsule: &Capsule,
        k: usize,
        e: &Ellipsoid,
        min_obstacle: &mut f64,
    ) -> Option<Proximity> {
        let o = self.options;
        // The bounding sphere alone culls most far pairs: it never exceeds the full
        // bound, so a pair it puts beyond both the influence and the smallest
        // clearance so far changes neither the push nor that minimum.
        let sphere = bounding_sphere_distance(&capsule.a, &capsule.b, capsule.radius, e);
        if sphere >= o.influence && sphere >= *min_obstacle {
            return None;
        }
        let beyond;
        let prepared = match self.prepared.get(k) {
            Some(p) => p,
            None => {
                beyond = PreparedEllipsoid::new(e);
                &beyond
            }
        };
        let bound = prepared.bounding_distance(&capsule.a, &capsule.b, capsule.radius);
        if bound >= o.influence {
            *min_obstacle = min_obstacle.min(bound);
            return None;
        }
        let slot = (k < o.max_obstacles).then(|| c * o.max_obstacles + k);
        let mut warm = slot.map_or(WarmStart::NONE, |s| self.hints[s]);
        let p = capsule_ellipsoid_warm(
            &capsule.a,
            &capsule.b,
            capsule.radius,
            prepared,
            o.distance_tolerance,
            &mut warm,
            o.influence,
        );
        if let Some(s) = slot {
            self.hints[s] = warm;
        }
        *min_obstacle = min_obstacle.min(p.lower_bound);
        Some(p)
    }

    /// One control tick: moves `q` towards `target` over `dt` seconds inside the joint limits,
    /// the links pushed away from `obstacles` and `table` in the null space.
    pub fn tick(
        &mut self,
        q: &mut JointVector,
        target: &Target,
        obstacles: &[Ellipsoid],
        table: Option<&Table>,
        dt: f64,
    ) -> Tick {
        let n = self.dof;
        let o = self.options;
        self.update(q);
        let (e_p, e_o) = self.errors(target);
        let mut v = Vector6::zeros();
        v.fixed_rows_mut::<3>(0).copy_from(&(e_p / dt));
        v.fixed_rows_mut::<3>(3).copy_from(&(e_o / dt));
        let mut j = Jacobian::zeros();
        self.kinematics.jacobian(&self.tool_position(), &mut j);

        // The null-space wish: away from the limits and from the obstacles.
        let mut wish = JointVector::zeros();
        for i in 0..n {
            wish[i] = -o.joint_centering * centering(q[i], self.lower[i], self.upper[i]);
        }
        let (min_clearance, min_table_clearance) = self.avoidance(obstacles, table, &mut wish);

        // Per joint, the velocity bounds over this tick.
        let mut lo = JointVector::zeros();
        let mut hi = JointVector::zeros();
        let mut lo_kind = [Bound::Velocity; MAX_JOINTS];
        let mut hi_kind = [Bound::Velocity; MAX_JOINTS];
        for i in 0..n {
            let (to_lower, to_upper) = ((self.lower[i] - q[i]) / dt, (self.upper[i] - q[i]) / dt);
            (lo[i], lo_kind[i]) = if to_lower > -self.velocity[i] {
                (to_lower.min(0.0), Bound::Position)
            } else {
                (-self.velocity[i], Bound::Velocity)
            };
            (hi[i], hi_kind[i]) = if to_upper < self.velocity[i] {
                (to_upper.max(0.0), Bound::Position)
            } else {
                (self.velocity[i], Bound::Velocity)
            };
        }

        // `J J^T` once: its Cholesky factor gives the manipulability, and the first solve
        // (no joint saturated) factors it plus the damping.
        let jjt = j * j.transpose();
        let full = manipulability(&jjt);
        let damping_sq = if full < o.manipulability_threshold {
            o.max_damping.powi(2) * (1.0 - (full / o.manipulability_threshold).powi(2))
        } else {
            0.0
        };
        let mut saturated = [None::<Bound>; MAX_JOINTS];
        let mut qdot = JointVector::zeros();
        let mut first_saturated = None;
        for round in 0..=n {
            // Solve with the free joints; the saturated ones at their bounds.
            let mut jf = j;
            let mut fixed = JointVector::zeros();
            let mut free_wish = wish;
            for i in 0..n {
                if saturated[i].is_some() {
                    fixed[i] = qdot[i];
                    free_wish[i] = 0.0;
                    jf.column_mut(i).fill(0.0);
                }
            }
            let jfjt = if round == 0 { jjt } else { jf * jf.transpose() };
            let a = jfjt + Matrix6::identity() * (damping_sq + REGULARISATION);
            let Some(chol) = Cholesky::new(a) else {
                break;
            };
            // The task and the projected wish with one solve of the factored system:
            // `J^T A^-1 (v - J fixed) + (I - J^T A^-1 J) wish
            //  = wish + J^T A^-1 (v - J fixed - J wish)` (the free columns only).
            let rhs = v - j * fixed - jf * free_wish;
            let candidate = fixed + free_wish + jf.transpose() * chol.solve(&rhs);
            // The free joint that overshoots its bound most (relative to its velocity limit).
            let mut worst: Option<(usize, f64, f64, Bound)> = None;
            for i in 0..n {
                if saturated[i].is_some() {
                    continue;
                }
                let (excess, bound, kind) = if candidate[i] > hi[i] {
                    (candidate[i] - hi[i], hi[i], hi_kind[i])
                } else if candidate[i] < lo[i] {
                    (lo[i] - candidate[i], lo[i], lo_kind[i])
                } else {
                    continue;
                };
                let relative = excess / self.velocity[i];
                if worst.is_none_or(|w| relative > w.1) {
                    worst = Some((i, relative, bound, kind));
                }
            }
            qdot = candidate;
            match worst {
                None => break,
                Some((i, _, bound, kind)) => {
                    qdot[i] = bound;
                    saturated[i] = Some(kind);
                    first_saturated.get_or_insert((i, kind));
                }
            }
        }
        for i in 0..n {
            qdot[i] = qdot[i].clamp(lo[i], hi[i]);
            q[i] = (q[i] + qdot[i] * dt).clamp(self.lower[i], self.upper[i]);
        }
        self.update(q);
        let (e_p, e_o) = self.errors(target);
        let (position_error, orientation_error) = (e_p.norm(), e_o.norm());
        let unreachable = (position_error > o.position_tolerance
            || orientation_error > o.orientation_tolerance)
            .then(|| {
                let distance =
                    (target.position - self.kinematics.frames()[1].translation.vector).norm();
                if distance > self.reach {
                    Unreachable::OutOfReach {
                        distance,
                        reach: self.reach,
                    }
                } else if damping_sq > 0.0 {
                    Unreachable::Singularity {
                        manipulability: full,
                    }
                } else if let Some((joint, kind)) = first_saturated {
                    match kind {
                        Bound::Position => Unreachable::PositionLimit { joint },
                        Bound::Velocity => Unreachable::VelocityLimit { joint },
                    }
                } else {
                    Unreachable::Lagging
                }
            });
        Tick {
            position_error,
            orientation_error,
            unreachable,
            velocity: qdot,
            min_clearance,
            min_table_clearance,
        }
    }

    /// Ticks from `q` towards a fixed `target` until the error is below a hundredth of the
    /// tolerances, at most `max_ticks` ticks of `dt` (the limits hold on the way); an error
    /// when the target is not reached.
    pub fn solve(
        &mut self,
        q: &mut JointVector,
        target: &Target,
        obstacles: &[Ellipsoid],
        table: Option<&Table>,
        dt: f64,
        max_ticks: usize,
    ) -> Result<Tick> {
        let o = self.options;
        let mut last = None;
        for _ in 0..max_ticks {
            let t = self.tick(q, target, obstacles, table, dt);
            last = Some(t);
            if t.position_error < 0.01 * o.position_tolerance
                && t.orientation_error < 0.01 * o.orientation_tolerance
            {
                return Ok(t);
            }
        }
        let why = match last {
            Some(t) => format!(
                "{:.1} mm and {:.2} degrees away after {max_ticks} ticks{}",
                t.position_error * 1e3,
                t.orientation_error.to_degrees(),
                t.unreachable.map_or(String::new(), |u| format!(": {u}"))
            ),
            None => "no tick allowed".into(),
        };
        Err(Error::degenerate(
            format!(
                "target ({:.3}, {:.3}, {:.3})",
                target.position.x, target.position.y, target.position.z
            ),
            why,
        ))
    }
}

/// `sqrt(det J J^T)` from `J J^T`, by the Cholesky factor's diagonal (0 when it fails:
/// singular).
fn manipulability(jjt: &Matrix6) -> f64 {
    match Cholesky::new(*jjt) {
        Some(c) => c.l_dirty().diagonal().iter().product::<f64>().abs(),
        None => 0.0,
    }
}
