//! A whole end-effector path executed by the arm (beyond the paper): the inverse kinematics
//! of [`crate::ik`] at the path's own control rate, one tick per sample, the hand's
//! orientation held; what the arm did, tick by tick, and how well.
//!
//! Before the path, the arm moves from its initial configuration (the SRDF's `ready`, say) to
//! the path's start by ticks of the same inverse kinematics ([`Ik::solve`]): that approach is
//! not recorded, the path starts where it converged. The held orientation is the hand's at the
//! initial configuration unless one is given.
//!
//! The per-tick link clearances are exact (the capsule-ellipsoid distance's tolerance, 0.1
//! mm) for the pairs whose bounding-sphere bound lies within [`FollowOptions::exact_within`]
//! of them, and that bound otherwise: the smallest clearance of a link over the motion is
//! exact whenever it is below that distance.

use std::path::Path;

use nalgebra::{UnitQuaternion, Vector3};
use swerve::action::trajectory::Trajectory;
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve::{Error, Result};

use crate::clearance::{Table, bounding_distance, capsule_ellipsoid, capsule_table, table_exempt};
use crate::ik::{Ik, IkOptions, Target, Unreachable};
use crate::kinematics::Kinematics;
use crate::model::{JointVector, Robot};

/// Options of [`follow`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct FollowOptions {
    /// The inverse kinematics.
    pub ik: IkOptions,
    /// The hand's orientation along the path (default: its orientation at the initial
    /// configuration).
    pub orientation: Option<UnitQuaternion<f64>>,
    /// Ticks of the approach to the path's start at most (default 4,000).
    pub approach_ticks: usize,
    /// The approach's tick (s; default 0.01).
    pub approach_dt: f64,
    /// Link clearances are computed exactly below this distance (m; default 0.3).
    pub exact_within: f64,
}

impl Default for FollowOptions {
    fn default() -> Self {
        Self {
            ik: IkOptions::default(),
            orientation: None,
            approach_ticks: 4000,
            approach_dt: 0.01,
            exact_within: 0.3,
        }
    }
}

impl FollowOptions {
    /// The options with the inverse kinematics `ik`.
    pub fn with_ik(self, ik: IkOptions) -> Self {
        Self { ik, ..self }
    }
}

/// What the arm did along a path: one entry per path sample.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmMotion {
    /// The links' names, in the order of the per-link values.
    pub links: Vec<String>,
    /// Time stamps (s).
    pub t: Vec<f64>,
    /// Joint values.
    pub q: Vec<JointVector>,
    /// Joint velocities commanded over the tick that ended at the sample (0 at the start).
    pub qdot: Vec<JointVector>,
    /// The tracked point reached (world).
    pub tool: Vec<Vector3<f64>>,
    /// The TCP reached (world).
    pub tcp: Vec<Vector3<f64>>,
    /// Distance from the tracked point to the path (m).
    pub position_error: Vec<f64>,
    /// Angle from the hand's orientation to the held one (rad).
    pub orientation_error: Vec<f64>,
    /// The smallest distance of any joint to its nearer position limit (rad or m).
    pub limit_margin: Vec<f64>,
    /// The largest `|qdot_i| / velocity limit_i`.
    pub velocity_ratio: Vec<f64>,
    /// Per sample, per link: the smallest distance to an obstacle (m).
    pub link_clearance: Vec<Vec<f64>>,
    /// Per sample, per link: the smallest distance to the table (m; +inf for the base column
    /// or without a table).
    pub link_table_clearance: Vec<Vec<f64>>,
    /// The samples farther from the path than the tolerance, and why.
    pub unreachable: Vec<(usize, Unreachable)>,
}

impl ArmMotion {
    fn fold(values: &[f64], init: f64, f: fn(f64, f64) -> f64) -> f64 {
        values.iter().copied().fold(init, f)
    }

    /// The largest position error (m).
    pub fn max_position_error(&self) -> f64 {
        Self::fold(&self.position_error, 0.0, f64::max)
    }

    /// The largest orientation error (rad).
    pub fn max_orientation_error(&self) -> f64 {
        Self::fold(&self.orientation_error, 0.0, f64::max)
    }

    /// The smallest joint-limit margin (rad or m).
    pub fn min_limit_margin(&self) -> f64 {
        Self::fold(&self.limit_margin, f64::INFINITY, f64::min)
    }

    /// The largest velocity ratio (1 = at a limit).
    pub fn max_velocity_ratio(&self) -> f64 {
        Self::fold(&self.velocity_ratio, 0.0, f64::max)
    }

    /// Per link, its smallest obstacle clearance over the motion.
    pub fn min_link_clearance(&self) -> Vec<f64> {
        per_link_min(&self.link_clearance, self.links.len())
    }

    /// Per link, its smallest table clearance over the motion.
    pub fn min_link_table_clearance(&self) -> Vec<f64> {
        per_link_min(&self.link_table_clearance, self.links.len())
    }

    /// The smallest obstacle clearance of any link (m).
    pub fn min_clearance(&self) -> f64 {
        Self::fold(&self.min_link_clearance(), f64::INFINITY, f64::min)
    }

    /// The smallest table clearance of any link (m).
    pub fn min_table_clearance(&self) -> f64 {
        Self::fold(&self.min_link_table_clearance(), f64::INFINITY, f64::min)
    }

    /// Writes the CSV of [`ArmMotion::write_csv_to`] to `path` atomically (a temporary file
    /// in the same folder, renamed), creating missing parent folders.
    pub fn write_csv(&self, path: impl AsRef<Path>, dof: usize) -> Result<()> {
        use std::io::Write;
        let path = path.as_ref();
        let dir = path.parent().filter(|d| !d.as_os_str().is_empty());
        if let Some(dir) = dir {
            std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        }
        let name = path.file_name().ok_or_else(|| {
            Error::invalid("joints file", format!("{} names no file", path.display()))
        })?;
        let mut temporary = name.to_os_string();
        temporary.push(format!(".{}.tmp", std::process::id()));
        let temporary = path.with_file_name(temporary);
        let written = std::fs::File::create(&temporary).and_then(|file| {
            let mut out = std::io::BufWriter::new(file);
            self.write_csv_to(&mut out, dof)?;
            out.flush()?;
            out.into_inner().map_err(|e| e.into_error())?.sync_all()
        });
        match written.and_then(|()| std::fs::rename(&temporary, path)) {
            Ok(()) => Ok(()),
            Err(e) => {
                let _ = std::fs::remove_file(&temporary);
                Err(Error::io(path, e))
            }
        }
    }

    /// Writes `t,q1..qn,x,y,z` (the tracked point) with that header, full precision.
    pub fn write_csv_to(&self, out: &mut impl std::io::Write, dof: usize) -> std::io::Result<()> {
        let names: Vec<String> = (1..=dof).map(|i| format!("q{i}")).collect();
        writeln!(out, "t,{},x,y,z", names.join(","))?;
        for ((t, q), p) in self.t.iter().zip(&self.q).zip(&self.tool) {
            write!(out, "{t}")?;
            for v in q.iter().take(dof) {
                write!(out, ",{v}")?;
            }
            writeln!(out, ",{},{},{}", p.x, p.y, p.z)?;
        }
        Ok(())
    }
}

fn per_link_min(rows: &[Vec<f64>], links: usize) -> Vec<f64> {
    let mut out = vec![f64::INFINITY; links];
    for row in rows {
        for (o, v) in out.iter_mut().zip(row) {
            *o = o.min(*v);
        }
    }
    out
}

/// Per link, the clearance to the obstacles (exact below `exact_within`) and to the table.
fn clearances(
    kinematics: &Kinematics,
    links: usize,
    obstacles: &[Ellipsoid],
    table: Option<&Table>,
    exempt: &[bool],
    exact_within: f64,
    tolerance: f64,
) -> (Vec<f64>, Vec<f64>) {
    let mut to_obstacles = vec![f64::INFINITY; links];
    let mut to_table = vec![f64::INFINITY; links];
    for (c, capsule) in kinematics.capsules().iter().enumerate() {
        let l = kinematics.capsule_link(c);
        for e in obstacles {
            let bound = bounding_distance(&capsule.a, &capsule.b, capsule.radius, e);
            let d = if bound >= exact_within.min(to_obstacles[l]) {
                bound
            } else {
                capsule_ellipsoid(
                    &capsule.a,
                    &capsule.b,
                    capsule.radius,
                    e,
                    tolerance,
                    f64::NAN,
                )
                .lower_bound
            };
            to_obstacles[l] = to_obstacles[l].min(d);
        }
        if let Some(t) = table
            && !exempt[l]
        {
            to_table[l] =
                to_table[l].min(capsule_table(&capsule.a, &capsule.b, capsule.radius, t).distance);
        }
    }
    (to_obstacles, to_table)
}

/// Executes `path` (the tracked point's positions, [`IkOptions::tool`]) with the arm from the
/// joint values `initial`, the links kept from `obstacles` and `table`.
pub fn follow(
    robot: &Robot,
    path: &Trajectory,
    initial: &JointVector,
    obstacles: &[Ellipsoid],
    table: Option<&Table>,
    options: &FollowOptions,
) -> Result<ArmMotion> {
    check_time_stamps(path)?;
    robot.check_joints(initial)?;
    let mut ik = Ik::new(robot, options.ik)?;
    let mut q = *initial;
    ik.update(&q);
    let rotation = options
        .orientation
        .unwrap_or(ik.kinematics().tcp().rotation);
    let target = |p: &Vector3<f64>| Target {
        position: *p,
        rotation,
    };
    ik.solve(
        &mut q,
        &target(&path.positions[0]),
        obstacles,
        table,
        options.approach_dt,
        options.approach_ticks,
    )
    .map_err(|e| {
        Error::degenerate(
            "the path's start",
            format!("the arm does not get there from its initial configuration: {e}"),
        )
    })?;
    let exempt = table_exempt(robot);
    let links = robot.links.len();
    let mut m = ArmMotion::with_capacity(robot, path.len());
    for k in 0..path.len() {
        let goal = target(&path.positions[k]);
        let (qdot, unreachable) = if k == 0 {
            (JointVector::zeros(), None)
        } else {
            let tick = ik.tick(&mut q, &goal, obstacles, table, path.t[k] - path.t[k - 1]);
            (tick.velocity, tick.unreachable)
        };
        ik.update(&q);
        let (to_obstacles, to_table) = clearances(
            ik.kinematics(),
            links,
            obstacles,
            table,
            &exempt,
            options.exact_within,
            options.ik.distance_tolerance,
        );
        if let Some(u) = unreachable {
            m.unreachable.push((k, u));
        }
        m.record(robot, &ik, &goal, path.t[k], (q, qdot));
        m.link_clearance.push(to_obstacles);
        m.link_table_clearance.push(to_table);
    }
    Ok(m)
}

/// Errors unless `path` has a sample and increasing time stamps.
fn check_time_stamps(path: &Trajectory) -> Result<()> {
    if path.is_empty() {
        return Err(Error::invalid("path", "has no sample"));
    }
    if let Some(k) = path
        .t
        .windows(2)
        .position(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater))
    {
        return Err(Error::invalid(
            "path",
            format!("time stamps must increase (samples {k} and {})", k + 1),
        ));
    }
    Ok(())
}

/// The smallest distance of any joint at `q` to its nearer limit, and the largest ratio of a
/// joint velocity in `qdot` to its limit.
fn limit_margins(robot: &Robot, q: &JointVector, qdot: &JointVector) -> (f64, f64) {
    let mut margin = f64::INFINITY;
    let mut ratio: f64 = 0.0;
    for (i, j) in robot.joints.iter().enumerate() {
        margin = margin.min((q[i] - j.lower).min(j.upper - q[i]));
        ratio = ratio.max(qdot[i].abs() / j.velocity);
    }
    (margin, ratio)
}

impl ArmMotion {
    /// No sample yet of the motion of `robot`, room for `samples`.
    fn with_capacity(robot: &Robot, samples: usize) -> Self {
        Self {
            links: robot.links.iter().map(|l| l.name.clone()).collect(),
            t: Vec::with_capacity(samples),
            q: Vec::with_capacity(samples),
            qdot: Vec::with_capacity(samples),
            tool: Vec::with_capacity(samples),
            tcp: Vec::with_capacity(samples),
            position_error: Vec::with_capacity(samples),
            orientation_error: Vec::with_capacity(samples),
            limit_margin: Vec::with_capacity(samples),
            velocity_ratio: Vec::with_capacity(samples),
            link_clearance: Vec::with_capacity(samples),
            link_table_clearance: Vec::with_capacity(samples),
            unreachable: Vec::new(),
        }
    }

    /// Records the sample at time `t` of joint values and velocities `(q, qdot)`, `ik`
    /// updated at `q`: what the hand reached, its errors to `goal`, the joints' margins (the
    /// clearances are the caller's).
    fn record(
        &mut self,
        robot: &Robot,
        ik: &Ik,
        goal: &Target,
        t: f64,
        (q, qdot): (JointVector, JointVector),
    ) {
        let (e_p, e_o) = ik.errors(goal);
        let (margin, ratio) = limit_margins(robot, &q, &qdot);
        self.t.push(t);
        self.q.push(q);
        self.qdot.push(qdot);
        self.tool.push(ik.tool_position());
        self.tcp.push(ik.kinematics().tcp().translation.vector);
        self.position_error.push(e_p.norm());
        self.orientation_error.push(e_o.norm());
        self.limit_margin.push(margin);
        self.velocity_ratio.push(ratio);
    }
}
