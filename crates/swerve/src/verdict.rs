//! The verdict on a plan: is the modulated motion safe, and does it arrive? A plan is judged
//! against the request it answers, from its trajectory alone, so that a plan that collides is
//! never reported as fine, whatever the planner believed.
//!
//! Not from the paper, which reports clearance and convergence as statistics over many runs;
//! a user who runs one plan needs a yes or no, and the reasons. A plan fails when
//! - it enters an obstacle (a unified system-obstacle ellipsoid, Sec. IV-B): its samples, and
//!   between two samples the segment joining them wherever the samples alone could miss a
//!   crossing (a segment longer than twice the clearance its ends keep is subdivided at an
//!   eighth of the obstacle's smallest semi-axis);
//! - it goes below the table: samples whose reference point is under the surface plus the
//!   end-effector's half-height ([`TableConstraint::violated_by`]), exactly what the cost rings
//!   keep the route off (a half-space is convex, so samples suffice);
//! - it leaves the workspace (convex too);
//! - it passes an obstacle closer than the requested clearance `Delta` by more than
//!   [`VerdictOptions::clearance_tolerance`] (a fraction of `Delta`: the learned parameters
//!   keep `Delta` to a few millimetres on the sweep's scenes, Table II, not exactly);
//! - it does not arrive ([`arrived`]);
//! - the planner's budget of rollouts ran out before its search was done
//!   ([`crate::planner::Tuning::max_rollouts`]): the motion is the best rollout made, not the
//!   plan the search would have answered, so it is never reported as a success, even when the
//!   checks above pass.
//!
//! The refinement of the planner may lower the clearance it asks the predictor for (an obstacle
//! near the start or the goal leaves no room for `Delta`), and the regressor chain clamps a
//! clearance above the range it was trained on ([`model_clamps`]): the verdict lists each
//! lowered request ([`LoweredClearance`]), so it is said, whether or not the plan then fails.
//!
//! [`check_request`] refuses, before any planning, a request whose start or goal already
//! breaks the table or the workspace, or whose clearance is not a length a motion can keep.

use std::fmt;

use nalgebra::Vector3;
use serde::Serialize;

use crate::action::trajectory::Trajectory;
use crate::decision::cost_rings::{TableConstraint, Workspace};
use crate::decision::regressor_chain::RegressorChain;
use crate::error::{Error, Result};
use crate::geometry::ellipsoid::Ellipsoid;
use crate::planner::{Plan, PlanRequest};

/// The largest requested clearance accepted (m). Larger values are not a distance a motion
/// between two points can keep (and make the time scaling of Sec. IV-E overflow).
pub const MAX_CLEARANCE: f64 = 100.0;

/// Tolerances of the verdict.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[non_exhaustive]
pub struct VerdictOptions {
    /// How far below `Delta` the clearance of the motion may fall, as a fraction of `Delta`
    /// (default 0.25: a plan asked for 15 cm fails below 11.25 cm).
    pub clearance_tolerance: f64,
    /// The largest distance between the motion's end and the goal for it to have arrived (m;
    /// default 0.02, the planner's convergence tolerance).
    pub arrival_tolerance: f64,
}

impl Default for VerdictOptions {
    fn default() -> Self {
        Self {
            clearance_tolerance: 0.25,
            arrival_tolerance: 0.02,
        }
    }
}

impl VerdictOptions {
    /// Checks the tolerances: a fraction in `[0, 1]`, a finite length `>= 0`.
    pub fn validate(&self) -> Result<()> {
        if !(0.0..=1.0).contains(&self.clearance_tolerance) {
            return Err(Error::invalid(
                "clearance tolerance",
                format!(
                    "must be a fraction of the requested clearance in [0, 1], got {:?}",
                    self.clearance_tolerance
                ),
            ));
        }
        if !(self.arrival_tolerance.is_finite() && self.arrival_tolerance >= 0.0) {
            return Err(Error::invalid(
                "arrival tolerance",
                format!(
                    "must be a finite length >= 0 m, got {:?}",
                    self.arrival_tolerance
                ),
            ));
        }
        Ok(())
    }
}

/// One reason a plan fails.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
#[non_exhaustive]
pub enum Failure {
    /// The motion enters obstacles.
    Collision {
        /// The obstacles entered (indices in the request).
        obstacles: Vec<usize>,
        /// The deepest penetration: the smallest signed distance (m, <= 0).
        min_clearance: f64,
    },
    /// The motion goes below the table (its surface plus the end-effector's half-height).
    Table {
        /// Samples below it.
        samples: usize,
        /// Of all samples.
        of: usize,
        /// How far the lowest sample is below it (m, > 0).
        depth: f64,
    },
    /// The motion leaves the workspace.
    Workspace {
        /// Samples outside.
        samples: usize,
        /// Of all samples.
        of: usize,
    },
    /// The motion passes obstacles closer than the requested clearance beyond the tolerance.
    BelowClearance {
        /// The obstacles passed too close.
        obstacles: Vec<usize>,
        /// The smallest clearance among them (m).
        min_clearance: f64,
        /// The requested clearance `Delta` (m).
        requested: f64,
        /// The clearance below which a plan fails (m).
        threshold: f64,
    },
    /// The motion ends too far from the goal.
    NotArrived {
        /// Distance from the motion's end to the goal (m).
        convergence: f64,
        /// The arrival tolerance (m).
        tolerance: f64,
    },
    /// The planner stopped at its budget of rollouts with its search not done.
    BudgetExhausted {
        /// The rollouts made.
        rollouts: usize,
    },
}

impl Failure {
    /// Whether the failure is one of safety (collision, table, workspace, clearance) rather
    /// than of arrival.
    pub fn is_safety(&self) -> bool {
        !matches!(
            self,
            Failure::NotArrived { .. } | Failure::BudgetExhausted { .. }
        )
    }
}

/// A list of indices for messages: `0, 3 and 7`, or the first few and how many more.
fn indices(list: &[usize]) -> String {
    const SHOWN: usize = 5;
    let shown: Vec<String> = list.iter().take(SHOWN).map(|i| i.to_string()).collect();
    match list.len() {
        0 => String::new(),
        1 => shown[0].clone(),
        n if n <= SHOWN => format!("{} and {}", shown[..n - 1].join(", "), shown[n - 1]),
        n => format!("{} and {} more", shown.join(", "), n - SHOWN),
    }
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let plural = |n: usize| if n == 1 { "" } else { "s" };
        match self {
            Failure::Collision {
                obstacles,
                min_clearance,
            } => write!(
                f,
                "collides with obstacle{} {} (penetration {:.3} m)",
                plural(obstacles.len()),
                indices(obstacles),
                -min_clearance
            ),
            Failure::Table { samples, of, depth } => write!(
                f,
                "goes below the table: {samples} of {of} samples, the lowest {depth:.3} m under \
                 the surface plus the end-effector's half-height"
            ),
            Failure::Workspace { samples, of } => {
                write!(f, "leaves the workspace: {samples} of {of} samples outside")
            }
            Failure::BelowClearance {
                obstacles,
                min_clearance,
                requested,
                threshold,
            } => write!(
                f,
                "passes obstacle{} {} at {min_clearance:.3} m, below the requested clearance \
                 {requested} m (the tolerance allows down to {threshold:.3} m)",
                plural(obstacles.len()),
                indices(obstacles),
            ),
            Failure::NotArrived {
                convergence,
                tolerance,
            } => write!(
                f,
                "does not arrive: ends {convergence:.3} m from the goal (tolerance {tolerance} m)"
            ),
            Failure::BudgetExhausted { rollouts } => write!(
                f,
                "the planning budget ran out after {rollouts} rollouts with the search not done: \
                 the motion is the best rollout made"
            ),
        }
    }
}

/// Who lowered a clearance.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LoweredBy {
    /// The planner's refinement (an obstacle near the start or the goal leaves no room).
    Refinement,
    /// The regressor chain, which clamps a clearance to the range it was trained on.
    ModelRange,
}

/// A clearance that was not used as requested: lowered for one obstacle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LoweredClearance {
    /// The obstacle (index in the request).
    pub obstacle: usize,
    /// The clearance requested (m): `Delta`, or what the planner asked the predictor for.
    pub requested: f64,
    /// What was used instead (m).
    pub used: f64,
    /// Who lowered it.
    pub by: LoweredBy,
}

impl fmt::Display for LoweredClearance {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.by {
            LoweredBy::Refinement => write!(
                f,
                "the planner lowered the clearance asked for obstacle {} from {} m to {:.3} m \
                 (no room for it near the start or the goal)",
                self.obstacle, self.requested, self.used
            ),
            LoweredBy::ModelRange => write!(
                f,
                "the model predicts obstacle {}'s parameters for a clearance of {:.3} m, not \
                 {} m: it was trained on clearances up to {:.3} m",
                self.obstacle, self.used, self.requested, self.used
            ),
        }
    }
}

/// The clearances the regressor chain clamped to its trained range (see
/// [`crate::decision::regressor_chain`]), for the engaged obstacles of `plan`: a request above
/// the range is predicted as the range's top.
pub fn model_clamps(plan: &Plan, chain: &RegressorChain) -> Vec<LoweredClearance> {
    let Some(top) = chain
        .model()
        .section_clearance
        .kappa
        .inputs
        .iter()
        .find(|q| q.name == "clearance")
        .map(|q| q.max)
    else {
        return Vec::new();
    };
    plan.obstacles
        .iter()
        .enumerate()
        .filter(|(_, o)| o.engaged && o.requested_clearance > top)
        .map(|(i, o)| LoweredClearance {
            obstacle: i,
            requested: o.requested_clearance,
            used: top,
            by: LoweredBy::ModelRange,
        })
        .collect()
}

/// The verdict on a plan.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[non_exhaustive]
pub struct Verdict {
    /// No collision, table, workspace or clearance failure.
    pub safe: bool,
    /// The motion ends at the goal ([`arrived`]).
    pub arrived: bool,
    /// Every reason the plan fails, safety first.
    pub failures: Vec<Failure>,
    /// The clearances lowered by the planner ([`judge`]) and by the model's range
    /// ([`model_clamps`], added by who knows the predictor).
    pub lowered: Vec<LoweredClearance>,
}

impl Verdict {
    /// Safe and arrived: the plan does what was asked.
    pub fn passed(&self) -> bool {
        self.failures.is_empty()
    }
}

/// Whether the plan arrives: the one place the verdict reads arrival from. Today the distance
/// from the motion's end to the goal against [`VerdictOptions::arrival_tolerance`]; when the
/// planner's metrics carry their own arrival flag, this is where it is read.
pub fn arrived(plan: &Plan, options: &VerdictOptions) -> bool {
    plan.metrics.convergence <= options.arrival_tolerance
}

/// Judges `plan` against the `request` it answers (see the module docs).
pub fn judge(plan: &Plan, request: &PlanRequest, options: &VerdictOptions) -> Verdict {
    let threshold = request.requested_clearance * (1.0 - options.clearance_tolerance);
    let per = clearances(&plan.modulated, &request.obstacles, threshold);
    judge_clearances(plan, request, &per, options)
}

/// Judges `plan` as [`judge`] does, with each obstacle's clearance `per[i]` measured by the
/// caller: for obstacles that move, against where each was at each sample's time
/// ([`crate::planner::moving_path_metrics`]); `plan.obstacles` and `per` share their indices.
pub fn judge_clearances(
    plan: &Plan,
    request: &PlanRequest,
    per: &[f64],
    options: &VerdictOptions,
) -> Verdict {
    let path = &plan.modulated;
    let delta = request.requested_clearance;
    let threshold = delta * (1.0 - options.clearance_tolerance);
    let mut failures = Vec::new();
    let hit: Vec<usize> = (0..per.len()).filter(|&i| per[i] <= 0.0).collect();
    if !hit.is_empty() {
        failures.push(Failure::Collision {
            min_clearance: hit.iter().map(|&i| per[i]).fold(f64::INFINITY, f64::min),
            obstacles: hit,
        });
    }
    if let Some(table) = &request.table
        && let Some(f) = table_failure(path, table)
    {
        failures.push(f);
    }
    if let Some(workspace) = &request.workspace {
        let outside = path
            .positions
            .iter()
            .filter(|p| !workspace.contains(p))
            .count();
        if outside > 0 {
            failures.push(Failure::Workspace {
                samples: outside,
                of: path.len(),
            });
        }
    }
    let close: Vec<usize> = (0..per.len())
        .filter(|&i| per[i] > 0.0 && per[i] < threshold)
        .collect();
    if !close.is_empty() {
        failures.push(Failure::BelowClearance {
            min_clearance: close.iter().map(|&i| per[i]).fold(f64::INFINITY, f64::min),
            obstacles: close,
            requested: delta,
            threshold,
        });
    }
    let arrived = arrived(plan, options);
    if !arrived {
        failures.push(Failure::NotArrived {
            convergence: plan.metrics.convergence,
            tolerance: options.arrival_tolerance,
        });
    }
    if plan.budget_exhausted {
        failures.push(Failure::BudgetExhausted {
            rollouts: plan.rollouts,
        });
    }
    let lowered = plan
        .obstacles
        .iter()
        .enumerate()
        .filter(|(_, o)| o.engaged && o.requested_clearance < delta * (1.0 - 1e-9))
        .map(|(i, o)| LoweredClearance {
            obstacle: i,
            requested: delta,
            used: o.requested_clearance,
            by: LoweredBy::Refinement,
        })
        .collect();
    Verdict {
        safe: !failures.iter().any(Failure::is_safety),
        arrived,
        failures,
        lowered,
    }
}

/// Per obstacle, the smallest signed distance of the path (m), exact where it matters: an
/// obstacle whose bounding sphere stays farther than `threshold` from the path's bounding box
/// cannot fail the verdict and gets that bound instead of its exact distance.
fn clearances(path: &Trajectory, obstacles: &[Ellipsoid], threshold: f64) -> Vec<f64> {
    let Some(first) = path.positions.first() else {
        return vec![f64::INFINITY; obstacles.len()];
    };
    let (lo, hi) = path
        .positions
        .iter()
        .fold((*first, *first), |(lo, hi), p| (lo.inf(p), hi.sup(p)));
    let longest = path
        .positions
        .windows(2)
        .map(|w| (w[1] - w[0]).norm())
        .fold(0.0, f64::max);
    obstacles
        .iter()
        .map(|e| {
            let to_box = (e.center.sup(&lo).inf(&hi) - e.center).norm();
            let bound = to_box - e.semi_axes.max();
            if bound > threshold.max(0.0) {
                bound
            } else {
                path_clearance(&path.positions, e, longest)
            }
        })
        .collect()
}

/// The smallest signed distance from the polyline through `points` to `e`: at the samples, and
/// along the segments where the samples alone could miss a crossing (a point of a segment of
/// length `l` lies within `l / 2` of one of its ends).
fn path_clearance(points: &[Vector3<f64>], e: &Ellipsoid, longest: f64) -> f64 {
    let at: Vec<f64> = points.iter().map(|p| e.signed_distance(p)).collect();
    let mut best = at.iter().copied().fold(f64::INFINITY, f64::min);
    if best <= 0.0 || best > longest / 2.0 {
        return best;
    }
    let step = e.semi_axes.min() / 8.0;
    for (w, d) in points.windows(2).zip(at.windows(2)) {
        let length = (w[1] - w[0]).norm();
        if d[0].min(d[1]) > length / 2.0 || length <= step {
            continue;
        }
        let pieces = (length / step).ceil().min(1e6) as usize;
        for k in 1..pieces {
            let p = w[0] + (w[1] - w[0]) * (k as f64 / pieces as f64);
            best = best.min(e.signed_distance(&p));
        }
    }
    best
}

/// The table failure of a path, if any of its samples is too low.
fn table_failure(path: &Trajectory, table: &TableConstraint) -> Option<Failure> {
    let (count, depth) = path
        .positions
        .iter()
        .filter(|p| table.violated_by(p))
        .fold((0usize, 0.0f64), |(n, d), p| {
            (n + 1, d.max(table.margin - table.height(p)))
        });
    (count > 0).then_some(Failure::Table {
        samples: count,
        of: path.len(),
        depth,
    })
}

/// Describes where `p` lies relative to `workspace`, for errors.
fn workspace_text(workspace: &Workspace) -> String {
    match workspace {
        Workspace::Box { min, max } => format!(
            "the box [{}, {}, {}] .. [{}, {}, {}]",
            min.x, min.y, min.z, max.x, max.y, max.z
        ),
        Workspace::Sphere { center, radius } => format!(
            "the sphere of radius {radius} m round [{}, {}, {}]",
            center.x, center.y, center.z
        ),
    }
}

/// Checks a request before planning: the clearance is a finite length in
/// `[0, MAX_CLEARANCE]`, and the start and the goal are inside the workspace and above the
/// table (its surface plus the end-effector's half-height). Errors name `start`, `goal` or
/// `clearance`.
pub fn check_request(request: &PlanRequest) -> Result<()> {
    let c = request.requested_clearance;
    if !(c.is_finite() && (0.0..=MAX_CLEARANCE).contains(&c)) {
        return Err(Error::invalid(
            "clearance",
            format!("must be a length in [0, {MAX_CLEARANCE}] m, got {c:?}"),
        ));
    }
    for (name, p) in [("start", &request.start), ("goal", &request.goal)] {
        if let Some(t) = &request.table
            && t.violated_by(p)
        {
            let h = t.height(p);
            let where_ = if h < 0.0 {
                format!("{:.3} m below the table's surface", -h)
            } else {
                format!("{h:.3} m above the table's surface")
            };
            return Err(Error::invalid(
                name,
                format!(
                    "[{}, {}, {}] is {where_}; the end-effector needs {} m above it",
                    p.x, p.y, p.z, t.margin
                ),
            ));
        }
        if let Some(w) = &request.workspace
            && !w.contains(p)
        {
            return Err(Error::invalid(
                name,
                format!(
                    "[{}, {}, {}] lies outside the workspace, {}",
                    p.x,
                    p.y,
                    p.z,
                    workspace_text(w)
                ),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn straight(from: Vector3<f64>, to: Vector3<f64>, samples: usize) -> Trajectory {
        let mut t = Trajectory::with_capacity(samples);
        for k in 0..samples {
            let s = k as f64 / (samples - 1) as f64;
            t.push(s, from + (to - from) * s, to - from);
        }
        t
    }

    fn sphere(c: [f64; 3], r: f64) -> Ellipsoid {
        Ellipsoid::sphere(Vector3::from(c), r).unwrap()
    }

    #[test]
    fn a_crossing_between_two_samples_is_found() {
        // Three samples 0.5 m apart jump over a 5 cm ball between the first two.
        let path = straight(Vector3::zeros(), Vector3::new(1.0, 0.0, 0.0), 3);
        let ball = sphere([0.25, 0.0, 0.0], 0.05);
        let at_samples = path
            .positions
            .iter()
            .map(|p| ball.signed_distance(p))
            .fold(f64::INFINITY, f64::min);
        assert!((at_samples - 0.20).abs() < 1e-12);
        let per = clearances(&path, &[ball], 0.1);
        assert!(per[0] <= -0.04, "{}", per[0]);
        // Off the line by 3 cm: entered 2 cm deep.
        let off = sphere([0.25, 0.03, 0.0], 0.05);
        let per = clearances(&path, &[off], 0.1);
        assert!((per[0] + 0.02).abs() < 2e-3, "{}", per[0]);
    }

    #[test]
    fn far_obstacles_get_a_bound_and_near_ones_their_distance() {
        let path = straight(Vector3::zeros(), Vector3::new(1.0, 0.0, 0.0), 201);
        let far = sphere([0.5, 3.0, 0.0], 0.1);
        let near = sphere([0.5, 0.3, 0.0], 0.1);
        let per = clearances(&path, &[far, near], 0.15);
        assert!((per[0] - 2.9).abs() < 1e-12, "{}", per[0]);
        assert!((per[1] - 0.2).abs() < 1e-12, "{}", per[1]);
    }

    #[test]
    fn samples_under_the_table_are_counted() {
        // From 0.3 m above the table to 0.2 m below it, 51 samples at s = k / 50: those of
        // s > 0.51 (k = 26..=50) are below the 4.5 cm margin.
        let path = straight(
            Vector3::new(0.0, 0.0, 0.3),
            Vector3::new(1.0, 0.0, -0.2),
            51,
        );
        let table = TableConstraint::new(Vector3::z(), 0.0, 0.045).unwrap();
        let Some(Failure::Table { samples, of, depth }) = table_failure(&path, &table) else {
            panic!("no table failure");
        };
        assert_eq!((samples, of), (25, 51));
        assert!((depth - 0.245).abs() < 1e-12, "{depth}");
        let above = TableConstraint::new(Vector3::z(), 0.5, 0.05).unwrap();
        assert_eq!(table_failure(&path, &above), None);
    }

    fn request() -> PlanRequest {
        PlanRequest {
            start: Vector3::new(0.0, 0.0, 0.3),
            goal: Vector3::new(1.0, 0.0, 0.3),
            requested_clearance: 0.15,
            obstacles: Vec::new(),
            table: Some(TableConstraint::new(Vector3::z(), 0.0, 0.05).unwrap()),
            workspace: Some(Workspace::Box {
                min: Vector3::new(-0.5, -1.0, 0.0),
                max: Vector3::new(1.5, 1.0, 1.0),
            }),
        }
    }

    fn refused(r: &PlanRequest) -> String {
        match check_request(r) {
            Err(Error::InvalidInput { what, why }) => format!("{what}: {why}"),
            other => panic!("expected an invalid input, got {other:?}"),
        }
    }

    #[test]
    fn start_and_goal_must_be_above_the_table_and_in_the_workspace() {
        check_request(&request()).unwrap();
        let mut r = request();
        r.goal.z = -0.2;
        let e = refused(&r);
        assert!(e.starts_with("goal:") && e.contains("0.200 m below"), "{e}");
        let mut r = request();
        r.start.z = 0.02;
        let e = refused(&r);
        assert!(e.starts_with("start:") && e.contains("0.05 m above"), "{e}");
        let mut r = request();
        r.goal.x = 2.0;
        let e = refused(&r);
        assert!(
            e.starts_with("goal:") && e.contains("outside the workspace"),
            "{e}"
        );
        let mut r = request();
        r.workspace = Some(Workspace::Sphere {
            center: Vector3::new(1.0, 0.0, 0.3),
            radius: 0.5,
        });
        let e = refused(&r);
        assert!(e.starts_with("start:") && e.contains("radius 0.5"), "{e}");
        for c in [1e300, f64::INFINITY, -0.1, f64::NAN] {
            let mut r = request();
            r.requested_clearance = c;
            assert!(refused(&r).starts_with("clearance:"));
        }
    }

    #[test]
    fn failures_read_as_sentences() {
        let f = Failure::Collision {
            obstacles: (0..8).collect(),
            min_clearance: -0.01,
        };
        assert_eq!(
            f.to_string(),
            "collides with obstacles 0, 1, 2, 3, 4 and 3 more (penetration 0.010 m)"
        );
        let f = Failure::BelowClearance {
            obstacles: vec![2, 5],
            min_clearance: 0.05,
            requested: 0.15,
            threshold: 0.1125,
        };
        assert!(
            f.to_string()
                .starts_with("passes obstacles 2 and 5 at 0.050 m")
        );
        assert!(f.is_safety());
        let f = Failure::NotArrived {
            convergence: 0.126,
            tolerance: 0.02,
        };
        assert!(!f.is_safety());
        let json = serde_json::to_value(&f).unwrap();
        assert_eq!(json["kind"], "not_arrived");
        assert!(VerdictOptions::default().validate().is_ok());
        let o = VerdictOptions {
            clearance_tolerance: 1.5,
            ..VerdictOptions::default()
        };
        assert!(o.validate().is_err());
    }
}
