//! Figs 4 and 6: route selection.
//!
//! - Fig. 4a: one obstacle slightly above and to the side of the baseline; the reactive
//!   term (eq. 8 alone) goes round the side away from its centre, the guided composition
//!   (eqs 8 + 9, Sec. III-C) takes the route over it: heading guidance towards the detour
//!   point above the obstacle, active until the obstacle's centre (set by hand, as the paper
//!   does for Fig. 4).
//! - Fig. 4b: two obstacles, three behaviours: reactive, one decision (over the first), two
//!   decisions (over the first, then over the second).
//! - Fig. 6: an obstacle just above a table, its centre above the baseline: the reactive term
//!   would go under it, into the table; the cost rings (eq. 12) of the planner choose the
//!   route, shown as a polar plot of `eta(omega)` and its three terms with `omega_d` marked.
//!
//! The start is the origin and the goal on `+x` (or a translate of them), so the local frame
//! of the DMP is the world frame up to a translation; the parameters of eq. (8) come from
//! `RC(lambda', Delta)` with `Delta` = [`CLEARANCE`].

use nalgebra::Vector3;
use plotters::style::{BLACK, RGBColor};
use swerve::action::coupling::{Composition, Window};
use swerve::action::dmp::Arrival;
use swerve::action::time_scaling::time_scaling;
use swerve::action::trajectory::Trajectory;
use swerve::decision::Section;
use swerve::decision::cost_rings::{RingCost, RouteDecision, TableConstraint};
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve::geometry::section::PPlaneSection;
use swerve::planner::{
    CouplingDecision, Guidance, PathMetrics, Plan, PlanRequest, Planner, PlannerOptions, couple,
    path_metrics,
};

use super::{Context, Experiment, Outcome};
use crate::error::{Error, Result};
use crate::plot::chart::{LineChart, Series};
use crate::plot::palette::{MODULATED, PREPLANNED};
use crate::plot::scene::{PathLayer, SceneFigure, TablePlane};
use crate::report::{Table, metres};

/// The requested clearance of the examples (m).
pub const CLEARANCE: f64 = 0.15;
/// Height above the table the end-effector must keep in Fig. 6 (m; its half-height).
pub const TABLE_MARGIN: f64 = 0.05;
/// Green: the two-decision path of Fig. 4b.
const TWO_DECISIONS: RGBColor = crate::plot::palette::THIRD;

/// One obstacle's avoidance, reactive (`route = None`) or guided towards `route` (a unit
/// direction orthogonal to the baseline) with guidance from `from`.
struct Avoid {
    obstacle: Ellipsoid,
    route: Option<Vector3<f64>>,
    from: Vector3<f64>,
}

/// The coupling of eqs (8)-(9) for each obstacle ([`couple`], as the planner composes it),
/// parameters from `RC(lambda', Delta)` on the section along the motion and the route (or the
/// reactive side), with guidance from `from` towards the detour point when a route is given,
/// active until the obstacle's centre, and the scaled `tau` through the extreme points (the
/// primitive is given `tau T` at its own pace).
fn coupling(
    ctx: &Context,
    start: &Vector3<f64>,
    goal: &Vector3<f64>,
    avoid: &[Avoid],
) -> Result<(f64, Composition)> {
    let mut cuts = Vec::with_capacity(avoid.len());
    let mut decisions = Vec::with_capacity(avoid.len());
    for a in avoid {
        let e = &a.obstacle;
        let across = Vector3::new(0.0, e.center.y - start.y, e.center.z - start.z);
        let side = a.route.unwrap_or(-across.normalize());
        // The section by the plane of the motion and the side passed, as the planner cuts it.
        let x = Vector3::x();
        let cut = PPlaneSection::new(e, &(e.center - x), &x, &x, &side)?;
        let parameters = ctx
            .section_clearance
            .predict(Section::new(cut.lambda.x, cut.lambda.y), CLEARANCE)?;
        let guidance = a.route.map(|dir| Guidance {
            heading: e.support(&dir) + dir * CLEARANCE - a.from,
            window: Window::default(),
        });
        decisions.push(CouplingDecision {
            centre: e.center,
            parameters,
            direction: side,
            guidance,
            reach: None,
        });
        cuts.push(cut);
    }
    let mut extremes: Vec<Vector3<f64>> = cuts.iter().map(|c| c.extreme_point).collect();
    extremes.sort_by(|a, b| a.x.total_cmp(&b.x));
    let tau = time_scaling(start, goal, &extremes)?;
    let c = couple(&decisions, ctx.dmp.params().dt, ctx.dmp.pace())?;
    Ok((tau, c))
}

/// A rollout of the DMP with `avoid` and its metrics.
fn rollout(
    ctx: &Context,
    start: &Vector3<f64>,
    goal: &Vector3<f64>,
    avoid: &[Avoid],
) -> Result<(Trajectory, PathMetrics)> {
    let (tau, c) = coupling(ctx, start, goal, avoid)?;
    let motion = ctx
        .dmp
        .rollout_arriving(start, goal, tau, &c, &Arrival::default())?;
    let obstacles: Vec<Ellipsoid> = avoid.iter().map(|a| a.obstacle).collect();
    let (m, _) = path_metrics(&motion, &obstacles, goal, CLEARANCE);
    Ok((motion.trajectory, m))
}

fn layer(label: &str, traj: &Trajectory, color: RGBColor) -> PathLayer {
    PathLayer {
        label: label.into(),
        points: traj.positions.clone(),
        color,
    }
}

fn highest(traj: &Trajectory) -> f64 {
    traj.positions
        .iter()
        .map(|p| p.z)
        .fold(f64::NEG_INFINITY, f64::max)
}

fn lowest(traj: &Trajectory) -> f64 {
    traj.positions
        .iter()
        .map(|p| p.z)
        .fold(f64::INFINITY, f64::min)
}

/// One path of Figs 4 and 6 with what its table shows.
#[derive(Debug, Clone)]
pub struct RoutePath {
    /// The figure: `"4a"`, `"4b"` or `"6"`.
    pub figure: &'static str,
    /// The behaviour, e.g. `"reactive"`.
    pub path: &'static str,
    /// The rolled-out path.
    pub trajectory: Trajectory,
    /// Its metrics against the figure's obstacles (requested clearance [`CLEARANCE`]).
    pub metrics: PathMetrics,
    /// The largest `z` of the path (m).
    pub highest: f64,
    /// The smallest `z` of the path (m).
    pub lowest: f64,
}

impl RoutePath {
    fn new(
        figure: &'static str,
        path: &'static str,
        (trajectory, metrics): (Trajectory, PathMetrics),
    ) -> Self {
        Self {
            figure,
            path,
            highest: highest(&trajectory),
            lowest: lowest(&trajectory),
            trajectory,
            metrics,
        }
    }
}

/// Fig. 4a measured: one obstacle, reactive and guided over it.
#[derive(Debug, Clone)]
pub struct Fig4a {
    /// The obstacle ([`fig4a_obstacle`]).
    pub obstacle: Ellipsoid,
    /// Eq. (8) alone.
    pub reactive: RoutePath,
    /// Eqs (8) + (9), guided towards the detour point over the obstacle.
    pub guided: RoutePath,
}

/// Fig. 4b measured: two obstacles, three behaviours.
#[derive(Debug, Clone)]
pub struct Fig4b {
    /// The first and the second obstacle along the motion.
    pub obstacles: [Ellipsoid; 2],
    /// The detour points: over the first, left of the second.
    pub detours: [Vector3<f64>; 2],
    /// Reactive, one decision (over the first), two decisions (then left of the second).
    pub paths: [RoutePath; 3],
}

/// Fig. 6 measured: the obstacle above the table, reactive and planned by the cost rings.
#[derive(Debug, Clone)]
pub struct Fig6 {
    /// The scene ([`fig6_scene`]).
    pub request: PlanRequest,
    /// Its table.
    pub table: TableConstraint,
    /// The plan of [`PlannerOptions::paper`].
    pub plan: Plan,
    /// The route the cost rings chose for the obstacle.
    pub route: RouteDecision,
    /// Eq. (8) alone.
    pub reactive: RoutePath,
    /// The plan's modulated path.
    pub guided: RoutePath,
}

impl Fig6 {
    /// Whether `traj` goes below the table top.
    pub fn into_table(&self, traj: &Trajectory) -> bool {
        traj.positions.iter().any(|p| self.table.height(p) < 0.0)
    }
}

/// Figs 4 and 6 measured.
#[derive(Debug, Clone)]
pub struct Measured {
    /// Fig. 4a.
    pub fig4a: Fig4a,
    /// Fig. 4b.
    pub fig4b: Fig4b,
    /// Fig. 6.
    pub fig6: Fig6,
}

impl Measured {
    /// Every path, in the order of the table.
    pub fn paths(&self) -> Vec<&RoutePath> {
        let mut all = vec![&self.fig4a.reactive, &self.fig4a.guided];
        all.extend(&self.fig4b.paths);
        all.extend([&self.fig6.reactive, &self.fig6.guided]);
        all
    }
}

/// Fig. 4a's obstacle.
pub fn fig4a_obstacle() -> Result<Ellipsoid> {
    Ok(Ellipsoid::axis_aligned(
        Vector3::new(0.5, 0.03, 0.02),
        Vector3::new(0.08, 0.1, 0.07),
    )?)
}

/// Fig. 6's scene: start, goal, obstacle, table (top at z = 0).
pub fn fig6_scene() -> Result<PlanRequest> {
    Ok(PlanRequest {
        start: Vector3::new(0.0, 0.0, 0.12),
        goal: Vector3::new(1.0, 0.0, 0.12),
        requested_clearance: CLEARANCE,
        obstacles: vec![Ellipsoid::axis_aligned(
            Vector3::new(0.5, 0.0, 0.15),
            Vector3::new(0.1, 0.1, 0.11),
        )?],
        table: Some(TableConstraint::new(Vector3::z(), 0.0, TABLE_MARGIN)?),
        workspace: None,
    })
}

/// The reactive avoidance of `obstacle` from `from`.
fn reactive(obstacle: Ellipsoid, from: Vector3<f64>) -> Avoid {
    Avoid {
        obstacle,
        route: None,
        from,
    }
}

/// The avoidance of `obstacle` guided towards `route` from `from`.
fn guided(obstacle: Ellipsoid, route: Vector3<f64>, from: Vector3<f64>) -> Avoid {
    Avoid {
        obstacle,
        route: Some(route),
        from,
    }
}

/// Fig. 4a: one obstacle, reactive and guided over it.
pub fn measure_fig4a(ctx: &Context) -> Result<Fig4a> {
    let (start, goal) = (Vector3::zeros(), Vector3::x());
    let e = fig4a_obstacle()?;
    let reactive = rollout(ctx, &start, &goal, &[reactive(e, start)])?;
    let guided = rollout(ctx, &start, &goal, &[guided(e, Vector3::z(), start)])?;
    Ok(Fig4a {
        obstacle: e,
        reactive: RoutePath::new("4a", "reactive", reactive),
        guided: RoutePath::new("4a", "guided over", guided),
    })
}

/// Fig. 4b: two obstacles, reactive, one decision and two decisions.
pub fn measure_fig4b(ctx: &Context) -> Result<Fig4b> {
    let (start, goal) = (Vector3::zeros(), Vector3::x());
    let a = Ellipsoid::axis_aligned(
        Vector3::new(0.33, 0.02, 0.01),
        Vector3::new(0.06, 0.07, 0.06),
    )?;
    let b = Ellipsoid::axis_aligned(
        Vector3::new(0.7, -0.03, 0.03),
        Vector3::new(0.06, 0.08, 0.07),
    )?;
    let over_a = a.support(&Vector3::z()) + Vector3::z() * CLEARANCE;
    let r0 = rollout(
        ctx,
        &start,
        &goal,
        &[reactive(a, start), reactive(b, start)],
    )?;
    let r1 = rollout(
        ctx,
        &start,
        &goal,
        &[guided(a, Vector3::z(), start), reactive(b, start)],
    )?;
    let r2 = rollout(
        ctx,
        &start,
        &goal,
        &[
            guided(a, Vector3::z(), start),
            guided(b, Vector3::y(), over_a),
        ],
    )?;
    Ok(Fig4b {
        obstacles: [a, b],
        detours: [over_a, b.support(&Vector3::y()) + Vector3::y() * CLEARANCE],
        paths: [
            RoutePath::new("4b", "reactive", r0),
            RoutePath::new("4b", "one decision", r1),
            RoutePath::new("4b", "two decisions", r2),
        ],
    })
}

/// Fig. 6: the obstacle above the table, reactive and planned by [`PlannerOptions::paper`].
pub fn measure_fig6(ctx: &Context) -> Result<Fig6> {
    let request = fig6_scene()?;
    let table = request
        .table
        .ok_or_else(|| Error::Experiment("Fig. 6 needs its table".into()))?;
    let planner = Planner {
        dmp: &ctx.dmp,
        predictor: ctx.section_clearance,
        options: PlannerOptions::paper(),
    };
    let plan = planner.plan(&request)?;
    let route = plan.obstacles[0]
        .route
        .clone()
        .ok_or_else(|| Error::Experiment("the Fig. 6 obstacle was not engaged".into()))?;
    let o = request.obstacles[0];
    let reactive6 = rollout(
        ctx,
        &request.start,
        &request.goal,
        &[reactive(o, request.start)],
    )?;
    let guided = RoutePath::new(
        "6",
        "guided (cost rings)",
        (plan.modulated.clone(), plan.metrics),
    );
    Ok(Fig6 {
        reactive: RoutePath::new("6", "reactive", reactive6),
        guided,
        request,
        table,
        plan,
        route,
    })
}

/// Figs 4 and 6 measured.
pub fn measure(ctx: &Context) -> Result<Measured> {
    Ok(Measured {
        fig4a: measure_fig4a(ctx)?,
        fig4b: measure_fig4b(ctx)?,
        fig6: measure_fig6(ctx)?,
    })
}

/// Runs Figs 4 and 6: [`measure`], then [`report`].
pub fn run(ctx: &Context) -> Result<Outcome> {
    report(ctx, &measure(ctx)?)
}

/// The figures, tables and checks of Figs 4 and 6.
pub fn report(ctx: &Context, m: &Measured) -> Result<Outcome> {
    let mut out = Outcome::new(Experiment::Routes);
    report_fig4a(ctx, &mut out, &m.fig4a)?;
    report_fig4b(ctx, &mut out, &m.fig4b)?;
    report_fig6(ctx, &mut out, &m.fig6)?;
    let mut t = Table::new(
        format!("Figs 4 and 6: the paths (Delta = {CLEARANCE} m)"),
        &[
            "figure",
            "path",
            "clearance [m]",
            "convergence [m]",
            "collisions",
            "highest z [m]",
            "lowest z [m]",
        ],
    );
    for r in m.paths() {
        t.push(vec![
            r.figure.into(),
            r.path.into(),
            metres(r.metrics.min_clearance),
            metres(r.metrics.convergence),
            r.metrics.collisions.to_string(),
            metres(r.highest),
            metres(r.lowest),
        ]);
    }
    out.table(ctx, "routes", t)?;
    out.table(ctx, "fig6_ring", ring_table(&m.fig6.route))?;
    out.notes.push(format!(
        "Fig. 6: omega measured from local +y towards local +z; chosen omega_d = {:.0} deg (magenta).",
        m.fig6.route.omega.to_degrees()
    ));
    Ok(out)
}

fn report_fig4a(ctx: &Context, out: &mut Outcome, f: &Fig4a) -> Result<()> {
    let e = f.obstacle;
    SceneFigure {
        title: "Fig. 4a: reactive avoidance (blue) and guided over the obstacle (red)".into(),
        paths: vec![
            layer("reactive (eq. 8)", &f.reactive.trajectory, PREPLANNED),
            layer("guided over (eqs 8 + 9)", &f.guided.trajectory, MODULATED),
        ],
        ellipsoids: vec![e],
        sections: vec![],
        markers: vec![e.support(&Vector3::z()) + Vector3::z() * CLEARANCE],
        ..SceneFigure::default()
    }
    .draw(&out.figure(ctx, "fig4a_single.png"))?;
    let top = e.center.z + e.semi_axes.z;
    out.check(
        "Fig. 4a: guided path passes over the obstacle, reactive one does not",
        format!(
            "highest point: guided {} m, reactive {} m (obstacle top {} m)",
            metres(f.guided.highest),
            metres(f.reactive.highest),
            metres(top)
        ),
        f.guided.highest > top && f.reactive.highest < top,
    );
    Ok(())
}

fn report_fig4b(ctx: &Context, out: &mut Outcome, f: &Fig4b) -> Result<()> {
    let [r0, r1, r2] = &f.paths;
    SceneFigure {
        title: "Fig. 4b: reactive (blue), one decision (red: over the first), two decisions (green: over the first, left of the second)".into(),
        paths: vec![
            layer("reactive", &r0.trajectory, PREPLANNED),
            layer("one decision", &r1.trajectory, MODULATED),
            layer("two decisions", &r2.trajectory, TWO_DECISIONS),
        ],
        ellipsoids: f.obstacles.to_vec(),
        sections: vec![],
        markers: f.detours.to_vec(),
        ..SceneFigure::default()
    }
    .draw(&out.figure(ctx, "fig4b_multi.png"))?;
    out.check(
        "Fig. 4b: all three behaviours collision-free",
        format!(
            "clearances {} / {} / {} m",
            metres(r0.metrics.min_clearance),
            metres(r1.metrics.min_clearance),
            metres(r2.metrics.min_clearance)
        ),
        f.paths.iter().all(|p| p.metrics.collisions == 0),
    );
    out.notes.push(
        "Fig. 4b: both guidance terms act from the start (each until its obstacle's centre), so the second decision's pull already bends the path before the first obstacle is passed: with the route left of the second obstacle the path is pulled under the first one instead of over it. Guidance that switches on at its decision point would need an activation start in the heading-guidance term.".into(),
    );
    Ok(())
}

fn report_fig6(ctx: &Context, out: &mut Outcome, f: &Fig6) -> Result<()> {
    let route = &f.route;
    SceneFigure {
        title: format!(
            "Fig. 6b: reactive (blue) goes under into the table; guided by the cost rings (red), omega_d = {:.0} deg",
            route.omega.to_degrees()
        ),
        paths: vec![
            layer("reactive (eq. 8)", &f.reactive.trajectory, PREPLANNED),
            layer("guided (cost rings)", &f.plan.modulated, MODULATED),
        ],
        ellipsoids: vec![f.request.obstacles[0]],
        sections: vec![],
        markers: vec![f.plan.frame.to_world_point(&route.detour)],
        table: Some(TablePlane::level(0.0)),
        ..SceneFigure::default()
    }
    .draw(&out.figure(ctx, "fig6b_table.png"))?;
    ring_chart(route).draw(&out.figure(ctx, "fig6a_cost_rings.png"), 800, 700)?;
    out.check(
        format!("Fig. 6: the reactive path goes below the table top, the guided one stays above it (the cost rings keep the detour points {TABLE_MARGIN} m above it) and keeps Delta"),
        format!(
            "reactive lowest z {} m, guided lowest z {} m, guided clearance {} m",
            metres(f.reactive.lowest),
            metres(f.guided.lowest),
            metres(f.plan.metrics.min_clearance)
        ),
        f.into_table(&f.reactive.trajectory)
            && !f.into_table(&f.plan.modulated)
            && f.plan.metrics.collisions == 0,
    );
    Ok(())
}

/// Fig. 6a: the cost ring of `route` as a polar plot, `omega_d` marked.
fn ring_chart(route: &RouteDecision) -> LineChart {
    let ring = |f: fn(&RingCost) -> f64| -> Vec<(f64, f64)> {
        route
            .ring
            .iter()
            .chain(route.ring.first())
            .map(|c| {
                let r = 1.0 + f(c);
                (r * c.omega.cos(), r * c.omega.sin())
            })
            .collect()
    };
    let best = route
        .ring
        .iter()
        .map(|c| c.total())
        .fold(f64::INFINITY, f64::min);
    LineChart {
        title: "Fig. 6a cost rings on the local YZ plane: radius 1 + cost, horizontal local y, vertical local z".into(),
        series: vec![
            Series { label: "eta (eq. 12)".into(), color: BLACK, points: ring(|c| c.total()) },
            Series { label: "eta_table".into(), color: RGBColor(160, 120, 80), points: ring(|c| c.table) },
            Series { label: "eta_length".into(), color: RGBColor(31, 119, 180), points: ring(|c| c.length) },
            Series { label: "eta_limits".into(), color: RGBColor(44, 160, 44), points: ring(|c| c.limits) },
        ],
        markers: vec![((1.0 + best) * route.omega.cos(), (1.0 + best) * route.omega.sin(), RGBColor(255, 0, 255))],
        equal_axes: true,
    }
}

/// Fig. 6a's table: the cost ring of `route`.
fn ring_table(route: &RouteDecision) -> Table {
    let mut t = Table::new(
        "Fig. 6a: the cost ring (eq. 12) of the obstacle above the table",
        &[
            "omega [deg]",
            "eta_table",
            "eta_length",
            "eta_limits",
            "eta",
        ],
    );
    for c in &route.ring {
        t.push(vec![
            format!("{:.0}", c.omega.to_degrees()),
            format!("{:.0}", c.table),
            format!("{:.3}", c.length),
            format!("{:.0}", c.limits),
            format!("{:.3}", c.total()),
        ]);
    }
    t
}
