//! What several subcommands share: the model and planner options, and the presentation of a
//! plan (table, JSON).

use std::fmt::Write as _;
use std::path::PathBuf;

use serde::Serialize;
use swerve::decision::regressor_chain::RegressorChain;
use swerve::planner::{ObstacleDecision, PathMetrics, Plan, PlannerOptions};

use crate::CliResult;
use crate::exit::emit;

/// Which regressor chain to use.
#[derive(clap::Args, Debug, Clone)]
pub struct ModelArgs {
    /// A model file written by `swerve train` (default: the shipped model).
    #[arg(long)]
    pub model: Option<PathBuf>,
}

impl ModelArgs {
    /// Loads the model.
    pub fn load(&self) -> CliResult<RegressorChain> {
        Ok(match &self.model {
            Some(p) => RegressorChain::load(p)?,
            None => RegressorChain::embedded_default()?,
        })
    }
}

/// Planner options.
#[derive(clap::Args, Debug, Clone)]
pub struct PlannerArgs {
    /// The paper's open-loop method: every obstacle engaged, no plan-time refinement or route
    /// retries.
    #[arg(long)]
    pub paper: bool,
    /// Do not scale the duration by the detour length (Sec. IV-E).
    #[arg(long)]
    pub no_time_scaling: bool,
    /// Plan-time corrections of the requested clearance (default 4; 0 = open loop).
    #[arg(long)]
    pub refinement: Option<usize>,
    /// Plan-time route retries round another side of a colliding obstacle (default 2; 0 = one
    /// route per obstacle, as eq. 12 picks it).
    #[arg(long)]
    pub route_retries: Option<usize>,
    /// Directions of each cost ring (default 72).
    #[arg(long)]
    pub directions: Option<usize>,
    /// No clearance barrier under the learned terms (on by default, off with --paper).
    #[arg(long)]
    pub no_barrier: bool,
    /// Give the learned terms their whole range and do not hold the motion to its pre-planned
    /// path (both on by default, off with --paper).
    #[arg(long)]
    pub unconfined: bool,
}

impl PlannerArgs {
    /// The options they select.
    pub fn options(&self) -> PlannerOptions {
        let mut o = if self.paper {
            PlannerOptions::paper()
        } else {
            PlannerOptions::default()
        };
        o.time_scaling = !self.no_time_scaling;
        if let Some(r) = self.refinement {
            o.refinement = r;
        }
        if let Some(r) = self.route_retries {
            o.route_retries = r;
        }
        if let Some(d) = self.directions {
            o.directions = d;
        }
        if self.no_barrier {
            o.barrier = None;
        }
        if self.unconfined {
            o.reach = None;
            o.hold = None;
        }
        o
    }
}

/// Prints the decisions and metrics of a plan as a short report ([`format_plan`]).
pub fn print_plan(name: &str, plan: &Plan) -> CliResult {
    emit(&format_plan(name, plan))
}

/// The decisions and metrics of a plan as a short report.
pub fn format_plan(name: &str, plan: &Plan) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{name}: {} obstacle(s), time scale = {:.3}, {} rollout(s)",
        plan.obstacles.len(),
        plan.time_scale,
        plan.rollouts
    );
    let _ = writeln!(
        s,
        "  obstacle  engaged  route[deg]  lambda'1  lambda'2   alpha      psi    kappa   clearance  (pre-planned)"
    );
    for (i, o) in plan.obstacles.iter().enumerate() {
        let route = o
            .route
            .as_ref()
            .map_or("-".into(), |r| format!("{:.0}", r.omega.to_degrees()));
        let (l1, l2) = o.descriptor.map_or(("-".into(), "-".into()), |s| {
            (format!("{:.3}", s.along), format!("{:.3}", s.across))
        });
        let (a, p, k) = o
            .parameters
            .map_or(("-".into(), "-".into(), "-".into()), |c| {
                (
                    format!("{:.0}", c.alpha),
                    format!("{:.3}", c.psi),
                    format!("{:.1}", c.kappa),
                )
            });
        let _ = writeln!(
            s,
            "  {i:>8}  {:>7}  {route:>10}  {l1:>8}  {l2:>8}  {a:>6}  {p:>7}  {k:>7}  {:>9.3}  ({:.3})",
            if o.engaged { "yes" } else { "no" },
            o.min_clearance,
            o.preplanned_min_clearance
        );
    }
    let m = &plan.metrics;
    let p = &plan.preplanned_metrics;
    for (i, o) in plan.obstacles.iter().enumerate() {
        if o.route.as_ref().is_some_and(|r| r.constrained_everywhere()) {
            let _ = writeln!(
                s,
                "  warning: every route round obstacle {i} meets the table or leaves the workspace; \
                 the least bad one is taken"
            );
        }
    }
    let _ = writeln!(
        s,
        "                 clearance [m]  convergence [m]  collisions  below clearance"
    );
    let _ = writeln!(
        s,
        "  pre-planned   {:>13.3}  {:>15.2e}  {:>10}  {:>15}",
        p.min_clearance, p.convergence, p.collisions, p.below_clearance
    );
    let _ = writeln!(
        s,
        "  modulated     {:>13.3}  {:>15.2e}  {:>10}  {:>15}",
        m.min_clearance, m.convergence, m.collisions, m.below_clearance
    );
    s
}

/// The plan's part of the JSON report: its decisions and metrics (the library's serialized
/// [`ObstacleDecision`]s and [`PathMetrics`]), without its trajectories (those go to the CSV).
#[derive(Debug, Serialize)]
pub struct PlanReport<'a> {
    /// The time scale the planner chose ([`Plan::time_scale`]).
    pub time_scale: f64,
    /// The requested clearance `Delta` (m).
    pub requested_clearance: f64,
    /// Rollouts made.
    pub rollouts: usize,
    /// Whether the search stopped at its rollout budget.
    pub budget_exhausted: bool,
    /// Per obstacle, its decisions.
    pub obstacles: &'a [ObstacleDecision],
    /// Metrics of the pre-planned path.
    pub preplanned: &'a PathMetrics,
    /// Metrics of the modulated path.
    pub modulated: &'a PathMetrics,
}

impl<'a> PlanReport<'a> {
    /// The report of `plan`.
    pub fn new(plan: &'a Plan) -> Self {
        Self {
            time_scale: plan.time_scale,
            requested_clearance: plan.requested_clearance,
            rollouts: plan.rollouts,
            budget_exhausted: plan.budget_exhausted,
            obstacles: &plan.obstacles,
            preplanned: &plan.preplanned_metrics,
            modulated: &plan.metrics,
        }
    }
}
