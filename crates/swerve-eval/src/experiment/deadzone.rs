//! Fig. 3: the dead zone of the original coupling term (eqs 6-7) and its absence in the
//! dead-zone-free term (eq 8), on a point obstacle.
//!
//! (a) The heading response: the turning rate `|theta_dot| = |C| / |ydot|` (both terms are
//! orthogonal to the velocity) as a function of the angle `theta` between the heading and the
//! obstacle, read off the library's terms at a fixed distance. (b) The rollouts from
//! `(0, 0, 0)` to `(1, 0, 0)` past a point obstacle on the baseline at `x = 0.5`: heading
//! straight at it, the original term does not react at all (its response vanishes at
//! `theta = 0`) and runs through it; eq. (8) reacts most there (its turn set to `+y`, so the
//! path stays in the figure's plane). The table adds the same scene with the obstacle 1 mm
//! off the baseline: with `gamma = 1000` the original term then does react, late.

use nalgebra::Vector3;
use plotters::style::{BLACK, RED, RGBColor};
use swerve::action::coupling::{CouplingTerm, DeadZoneFree, Hoffmann};
use swerve::action::trajectory::Trajectory;
use swerve::geometry::ellipsoid::Ellipsoid;

use super::{Context, Experiment, Outcome};
use crate::error::Result;
use crate::plot::chart::{LineChart, Series};
use crate::plot::palette::MODULATED;
use crate::plot::scene::{PathLayer, SceneFigure};
use crate::report::{Table, metres};

/// The point obstacle of Fig. 3b (on the baseline's middle).
pub const OBSTACLE: [f64; 3] = [0.5, 0.0, 0.0];
/// The obstacle of the table's second scene, 1 mm off the baseline.
pub const OFFSET_OBSTACLE: [f64; 3] = [0.5, 0.001, 0.0];
/// Parameters of eq (8) in Fig. 3: `(alpha, psi, kappa)`, hand-set (strong, narrow in heading,
/// reaching about 0.3 m).
pub const DEAD_ZONE_FREE: (f64, f64, f64) = (1500.0, 0.6, 10.0);
/// Distance of the heading-response curves (m).
pub const RESPONSE_DISTANCE: f64 = 0.2;

/// The two rollouts of Fig. 3b and their minimum distances to the obstacle.
#[derive(Debug, Clone)]
pub struct DeadzoneRollouts {
    /// With eqs (6)-(7), `gamma = 1000`, `beta = 20 / pi`.
    pub hoffmann: Trajectory,
    /// With eq (8).
    pub dead_zone_free: Trajectory,
    /// Minimum distance of `hoffmann` to the obstacle (m).
    pub hoffmann_distance: f64,
    /// Minimum distance of `dead_zone_free` to the obstacle (m).
    pub dead_zone_free_distance: f64,
}

fn dead_zone_free(obstacle: Vector3<f64>) -> swerve::Result<DeadZoneFree> {
    let (alpha, psi, kappa) = DEAD_ZONE_FREE;
    let mut term = DeadZoneFree::new(obstacle, alpha, psi, kappa)?;
    term.set_guidance_direction(Some(Vector3::y()))?;
    Ok(term)
}

/// Fig. 3b's rollouts with `ctx.dmp` past the point obstacle `obstacle`.
pub fn rollouts(ctx: &Context, obstacle: [f64; 3]) -> Result<DeadzoneRollouts> {
    let o = Vector3::from(obstacle);
    let (start, goal) = (Vector3::zeros(), Vector3::x());
    let hoffmann = ctx
        .dmp
        .rollout(&start, &goal, 1.0, &Hoffmann::with_defaults(o)?)?;
    let dzf = ctx.dmp.rollout(&start, &goal, 1.0, &dead_zone_free(o)?)?;
    Ok(DeadzoneRollouts {
        hoffmann_distance: hoffmann.min_distance_to(&o),
        dead_zone_free_distance: dzf.min_distance_to(&o),
        hoffmann,
        dead_zone_free: dzf,
    })
}

/// `|theta_dot|` of a term for headings `theta` in `[-pi, pi]` (`steps + 1` samples) at
/// distance `d` from the obstacle, unit speed along `+x`.
pub fn heading_response<C: CouplingTerm>(
    term_at: impl Fn(Vector3<f64>) -> swerve::Result<C>,
    d: f64,
    steps: usize,
) -> Result<Vec<(f64, f64)>> {
    let ydot = Vector3::x();
    (0..=steps)
        .map(|i| {
            let theta = -std::f64::consts::PI + std::f64::consts::TAU * i as f64 / steps as f64;
            let o = Vector3::new(theta.cos(), theta.sin(), 0.0) * d;
            let c = term_at(o)?.acceleration(&Vector3::zeros(), &ydot);
            Ok((theta, c.norm() / ydot.norm()))
        })
        .collect()
}

/// Fig. 3 measured: the heading responses and the rollouts past both obstacles.
#[derive(Debug, Clone)]
pub struct Measured {
    /// `(theta, |theta_dot|)` of eqs (6)-(7) at [`RESPONSE_DISTANCE`].
    pub hoffmann_response: Vec<(f64, f64)>,
    /// `(theta, |theta_dot|)` of eq (8) at [`RESPONSE_DISTANCE`].
    pub dead_zone_free_response: Vec<(f64, f64)>,
    /// The rollouts past [`OBSTACLE`] (on the baseline).
    pub on_baseline: DeadzoneRollouts,
    /// The rollouts past [`OFFSET_OBSTACLE`] (1 mm off it).
    pub off_baseline: DeadzoneRollouts,
}

/// The heading responses and the rollouts of Fig. 3.
pub fn measure(ctx: &Context) -> Result<Measured> {
    Ok(Measured {
        hoffmann_response: heading_response(Hoffmann::with_defaults, RESPONSE_DISTANCE, 720)?,
        dead_zone_free_response: heading_response(dead_zone_free, RESPONSE_DISTANCE, 720)?,
        on_baseline: rollouts(ctx, OBSTACLE)?,
        off_baseline: rollouts(ctx, OFFSET_OBSTACLE)?,
    })
}

/// Runs Fig. 3: [`measure`], then [`report`].
pub fn run(ctx: &Context) -> Result<Outcome> {
    report(ctx, &measure(ctx)?)
}

/// The two figures, the table of minimum distances and the checks of `m`.
pub fn report(ctx: &Context, m: &Measured) -> Result<Outcome> {
    let mut out = Outcome::new(Experiment::Deadzone);
    let (alpha, psi, kappa) = DEAD_ZONE_FREE;
    LineChart {
        title: format!(
            "Fig. 3a heading response at d = {RESPONSE_DISTANCE} m: horizontal theta [rad], vertical |theta_dot| [rad/s]"
        ),
        series: vec![
            Series {
                label: "eqs (6)-(7), gamma 1000, beta 20/pi".into(),
                color: BLACK,
                points: m.hoffmann_response.clone(),
            },
            Series {
                label: format!("eq (8), alpha {alpha}, psi {psi}, kappa {kappa}"),
                color: RED,
                points: m.dead_zone_free_response.clone(),
            },
        ],
        markers: vec![],
        equal_axes: false,
    }
    .draw(&out.figure(ctx, "fig3a_heading_response.png"), 1000, 600)?;
    let (r, off) = (&m.on_baseline, &m.off_baseline);
    fig3b(r)?.draw(&out.figure(ctx, "fig3b_trajectories.png"))?;
    out.table(ctx, "distances", distances(r, off))?;
    out.check(
        "eqs (6)-(7) come within 1 cm of the obstacle",
        metres(r.hoffmann_distance),
        r.hoffmann_distance < 0.01,
    );
    out.check(
        "eq (8) keeps at least 0.1 m",
        metres(r.dead_zone_free_distance),
        r.dead_zone_free_distance >= 0.1,
    );
    out.notes.push(format!(
        "Point obstacle at {OBSTACLE:?}, start (0, 0, 0), goal (1, 0, 0), tau = 1, the default straight-line DMP; eq (8)'s turn for the aligned heading set to +y. With the obstacle {OFFSET_OBSTACLE:?} the original term reacts (min distance {} m): with gamma = 1000 its dead zone here is the aligned heading itself, a weak response for small theta (Fig. 3a) that grows as the obstacle comes closer.",
        metres(off.hoffmann_distance)
    ));
    Ok(out)
}

/// Fig. 3b: both rollouts past the point obstacle on the baseline.
fn fig3b(r: &DeadzoneRollouts) -> Result<SceneFigure> {
    let point = Ellipsoid::sphere(Vector3::from(OBSTACLE), 0.01)?;
    Ok(SceneFigure {
        title: "Fig. 3b: eqs (6)-(7) (black) pass through the point obstacle, eq (8) (red) circumvents it".into(),
        paths: vec![
            PathLayer {
                label: "eqs (6)-(7)".into(),
                points: r.hoffmann.positions.clone(),
                color: RGBColor(0, 0, 0),
            },
            PathLayer {
                label: "eq (8)".into(),
                points: r.dead_zone_free.positions.clone(),
                color: MODULATED,
            },
        ],
        ellipsoids: vec![point],
        sections: vec![],
        markers: vec![Vector3::from(OBSTACLE)],
        ..SceneFigure::default()
    })
}

/// The table of minimum distances and convergences, on and off the baseline.
fn distances(r: &DeadzoneRollouts, off: &DeadzoneRollouts) -> Table {
    let (alpha, psi, kappa) = DEAD_ZONE_FREE;
    let mut t = Table::new(
        "Fig. 3b: minimum distance to the point obstacle",
        &[
            "obstacle",
            "coupling term",
            "parameters",
            "min distance [m]",
            "convergence [m]",
        ],
    );
    let conv = |traj: &Trajectory| {
        traj.final_position()
            .map_or(f64::NAN, |p| (p - Vector3::x()).norm())
    };
    for (where_, run) in [
        ("on the baseline (Fig. 3b)", r),
        ("1 mm off the baseline", off),
    ] {
        t.push(vec![
            where_.into(),
            "eqs (6)-(7) (Hoffmann)".into(),
            "gamma 1000, beta 20/pi".into(),
            metres(run.hoffmann_distance),
            metres(conv(&run.hoffmann)),
        ]);
        t.push(vec![
            where_.into(),
            "eq (8) (dead-zone-free)".into(),
            format!("alpha {alpha}, psi {psi}, kappa {kappa}"),
            metres(run.dead_zone_free_distance),
            metres(conv(&run.dead_zone_free)),
        ]);
    }
    t
}
