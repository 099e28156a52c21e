//! The sweep's rollout kernel: the DMP of eqs. (1)-(5) with the dead-zone-free coupling term
//! of eq. (8) in the P-plane of the sweep's scene, with exact clearance, built for throughput.
//!
//! The scene of Sec. V-A: start `(0, 0)`, goal `(1, 0)`, an axis-aligned ellipse with
//! semi-axes `(lambda'_1, lambda'_2)` (`lambda'_1` along the baseline) centred at `(0.5, 0)`.
//! The local frame of this baseline is the world frame, so the P-plane is the local `xy`
//! plane (`z = 0`).
//!
//! **Dynamics: the runtime's own step.** Each step is [`Dmp::step`] of the runtime library
//! with the runtime's [`DeadZoneFree`] term: the same integrator (semi-implicit Euler), the
//! same forcing-term table ([`Dmp::movement`]) and the same eq. (8), so a sweep rollout *is*
//! the runtime rollout of the same scene, to the last bit, whatever the runtime's internal
//! arithmetic (no second implementation to drift from it; rollouts with a strong term can
//! chatter around a degenerate heading, where any difference would grow). Time scaling as at
//! run time ([`swerve::action::time_scaling`]): the primitive runs at its own pace for
//! `tau T`, `tau` from [`time_scaling`] over the polyline start -> `(0.5, lambda'_2)` ->
//! goal, i.e. `tau = 2 sqrt(0.25 + lambda'_2^2)`; a rollout lasts `round(tau T / dt)` steps.
//! The path does not depend on `tau`, only the convergence recorded at its end does.
//!
//! **Degenerate heading.** At the start (and on the baseline) the system heads straight at
//! the centre, where eq. (8) has no turn direction; the runtime then turns towards the
//! heading-guidance direction if one is set, else local `+z` ("go over"). The sweep sets it
//! to local `+y`, the 2-D image of "the guidance side" inside the P-plane, so the rollout
//! stays in `z = 0` (it would leave the plane only if the velocity were along `y` at a
//! degenerate heading, which the sweep's scenes never produce; the clearance is measured in
//! the plane).
//!
//! **Throughput.** [`LANES`] independent rollouts of one scene advance in lockstep: one
//! rollout is a long chain of dependent operations, and interleaving independent chains lets
//! the processor overlap them. A rollout stops at its first point inside or on the ellipse
//! (`F <= 1`, eq. 10): a collision.
//!
//! **Clearance** is the minimum over the trajectory (start included) of the exact signed
//! distance to the ellipse ([`Ellipse::signed_distance`]), but the exact distance is only
//! evaluated where it can be the minimum. The rollout records every point with its
//! inside-outside value `F`; afterwards the exact distance (and closest point) is evaluated
//! at the point of smallest `F`, then at every point for which all lower bounds are below the
//! smallest exact distance `d*` found so far: the cheap bounds of
//! [`Ellipse::signed_distance_bounds`] in squared form (`(sqrt(F) - 1) lambda_min` and
//! `|p - c| - lambda_max`, compared without a square root), and the distances to the tangent
//! lines at the closest points of `d*` and of the last exact evaluation (the ellipse is
//! convex, so it lies in every tangent half-plane, and the distance to one is a lower bound,
//! tight around the point it was taken at). A point with a bound not below `d*` cannot be
//! the minimum, so the result is exactly the minimum over all points.

use nalgebra::{Vector2, Vector3};
use swerve::Result;
use swerve::action::coupling::DeadZoneFree;
use swerve::action::dmp::{Dmp, LocalState, Movement};
use swerve::action::time_scaling::{polyline_length, time_scaling};
use swerve::decision::regressor_chain::CouplingParameters;
use swerve::geometry::ellipse::Ellipse;

/// The DMP settings a sweep records in its metadata.
pub fn dmp_settings(dmp: &Dmp) -> serde_json::Value {
    let p = dmp.params();
    serde_json::json!({
        "demonstration": "minimum-jerk straight line (Dmp::straight_line)",
        "n_basis": p.n_basis,
        "alpha_k": p.alpha_k,
        "alpha_z": p.alpha_z,
        "beta_z": p.beta_z,
        "dt": p.dt,
        "duration": dmp.duration(),
        "coupling": "DeadZoneFree (eq. 8) only, degenerate-heading fallback +y",
        "tau": "2 sqrt(0.25 + lambda2^2) (Sec. IV-E)",
        "start": [0.0, 0.0],
        "goal": [1.0, 0.0],
        "ellipse_centre": [0.5, 0.0],
    })
}

impl Outcome {
    /// A placeholder (NaN distances), to be overwritten by a rollout.
    pub const UNSET: Outcome = Outcome {
        clearance: f64::NAN,
        collided: true,
        convergence: f64::NAN,
        path_length: f64::NAN,
    };
}

/// Rollouts advanced together by [`SweepScene::rollout_lanes`].
pub const LANES: usize = 4;

/// The result of one rollout.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome {
    /// Minimum exact signed distance to the ellipse; for a collision, the signed distance at
    /// the first point inside (<= 0).
    pub clearance: f64,
    /// Whether the trajectory touched or entered the ellipse.
    pub collided: bool,
    /// `|y(end) - g|` (only meaningful without collision).
    pub convergence: f64,
    /// Length of the polyline of positions (m).
    pub path_length: f64,
}

/// Time scaling of Sec. IV-E for the sweep's scene, computed by the runtime's
/// [`time_scaling`]: the polyline start -> extreme point `(0.5, lambda'_2)` -> goal over the
/// 1 m baseline, `tau = 2 sqrt(0.25 + lambda'_2^2)`.
pub fn sweep_tau(lambda2: f64) -> Result<f64> {
    time_scaling(
        &Vector3::zeros(),
        &Vector3::x(),
        &[Vector3::new(0.5, lambda2, 0.0)],
    )
}

/// Length of the polyline through the traced points.
fn trace_length(trace: &[(Vector2<f64>, f64)]) -> f64 {
    polyline_length(trace.iter().map(|(p, _)| Vector3::new(p.x, p.y, 0.0)))
}

/// The dead-zone-free term of the sweep: obstacle centre `(0.5, 0, 0)`, degenerate-heading
/// fallback `+y`.
pub fn sweep_term(params: &CouplingParameters) -> Result<DeadZoneFree> {
    let mut term = DeadZoneFree::new(
        Vector3::new(0.5, 0.0, 0.0),
        params.alpha,
        params.psi,
        params.kappa,
    )?;
    term.set_guidance_direction(Some(Vector3::y()))?;
    Ok(term)
}

/// One sweep scene: the ellipse, the DMP's movement (forcing table) and the time-scaled
/// number of steps for it.
#[derive(Debug, Clone)]
pub struct SweepScene {
    ellipse: Ellipse,
    dmp: Dmp,
    movement: Movement,
    steps: usize,
}

impl SweepScene {
    /// The scene for a section `(lambda'_1, lambda'_2)` (centre `(0.5, 0)`), rolled out with
    /// `dmp` from `(0, 0, 0)` to `(1, 0, 0)` for `sweep_tau(lambda'_2) T`.
    pub fn new(dmp: &Dmp, section: (f64, f64)) -> Result<Self> {
        let ellipse = Ellipse::new(
            Vector2::new(0.5, 0.0),
            Vector2::new(section.0, section.1),
            0.0,
        )?;
        let movement = dmp.movement(&Vector3::zeros(), &Vector3::x(), 1.0)?;
        let duration = sweep_tau(section.1)? * dmp.duration();
        let steps = (duration / dmp.params().dt).round() as usize;
        Ok(Self {
            ellipse,
            dmp: dmp.clone(),
            movement,
            steps,
        })
    }

    /// The ellipse.
    pub fn ellipse(&self) -> &Ellipse {
        &self.ellipse
    }

    /// Number of integration steps of a rollout.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// Rolls the DMP out with eq. (8) for `params` (see the module docs).
    pub fn rollout(&self, params: &CouplingParameters) -> Result<Outcome> {
        let mut out = [Outcome::UNSET];
        self.rollout_lanes(
            std::slice::from_ref(params),
            &mut [Vec::with_capacity(self.steps() + 1)],
            &mut out,
        )?;
        Ok(out[0])
    }

    /// Up to [`LANES`] independent rollouts (`params[i]` into `out[i]`, `traces[i]` its work
    /// space: positions and their `F`) advanced in lockstep; each is exactly
    /// [`SweepScene::rollout`]. Errors on invalid parameters.
    pub fn rollout_lanes(
        &self,
        params: &[CouplingParameters],
        traces: &mut [Vec<(Vector2<f64>, f64)>],
        out: &mut [Outcome],
    ) -> Result<()> {
        let lanes = params.len().min(traces.len()).min(out.len()).min(LANES);
        let goal = Vector2::new(1.0, 0.0);
        let mut terms = [None; LANES];
        let mut states = [LocalState::default(); LANES];
        let mut active = [false; LANES];
        for i in 0..lanes {
            terms[i] = Some(sweep_term(&params[i])?);
            active[i] = true;
            let start = states[i].y.xy();
            traces[i].clear();
            traces[i].push((start, self.ellipse.inside_outside(&start)));
        }
        let mut running = lanes;
        for n in 0..self.steps {
            for i in 0..lanes {
                let (true, Some(term)) = (active[i], &terms[i]) else {
                    continue;
                };
                let state = &mut states[i];
                self.dmp.step(&self.movement, state, n, term);
                let p = state.y.xy();
                let f = self.ellipse.inside_outside(&p);
                let trace = &mut traces[i];
                if f <= 1.0 {
                    out[i] = Outcome {
                        clearance: self.ellipse.signed_distance(&p).min(0.0),
                        collided: true,
                        convergence: (p - goal).norm(),
                        path_length: trace_length(trace) + (p - trace[trace.len() - 1].0).norm(),
                    };
                    active[i] = false;
                    running -= 1;
                } else {
                    trace.push((p, f));
                }
            }
            if running == 0 {
                return Ok(());
            }
        }
        for i in (0..lanes).filter(|&i| active[i]) {
            let end = states[i].y.xy();
            out[i] = Outcome {
                clearance: self.exact_minimum(&traces[i]),
                collided: false,
                convergence: (end - goal).norm(),
                path_length: trace_length(&traces[i]),
            };
        }
        Ok(())
    }

    /// The minimum exact distance over the traced points `(position, F(position))`,
    /// evaluating it only where the bounds say it could be the minimum (module docs).
    fn exact_minimum(&self, trace: &[(Vector2<f64>, f64)]) -> f64 {
        let (a, b) = (self.ellipse.semi_axes.x, self.ellipse.semi_axes.y);
        let (a_min, a_max) = (a.min(b), a.max(b));
        let centre = self.ellipse.center;
        let seed = trace
            .iter()
            .min_by(|p, q| p.1.total_cmp(&q.1))
            .map_or(Vector2::zeros(), |p| p.0);
        let (foot, mut best) = self.ellipse.closest_point_and_signed_distance(&seed);
        // Every exact evaluation gives a tangent half-plane containing the ellipse (outward
        // normal at the closest point): the distance to it bounds the distance from below.
        // Keep the one of the best point and the one of the last evaluated point.
        let tangent = |p: &Vector2<f64>, foot: Vector2<f64>, d: f64| ((p - foot) / d, foot);
        let mut best_tangent = tangent(&seed, foot, best);
        let mut last_tangent = best_tangent;
        // squared forms of the cheap bounds (see `Ellipse::signed_distance_bounds`):
        // d >= (sqrt(F) - 1) a_min and d >= |p - c| - a_max
        let thresholds = |best: f64| ((1.0 + best / a_min).powi(2), (best + a_max).powi(2));
        let (mut f_min, mut r2_min) = thresholds(best);
        for (p, f) in trace {
            if *f >= f_min
                || (p - centre).norm_squared() >= r2_min
                || best_tangent.0.dot(&(p - best_tangent.1)) >= best
                || last_tangent.0.dot(&(p - last_tangent.1)) >= best
            {
                continue;
            }
            let (foot, d) = self.ellipse.closest_point_and_signed_distance(p);
            last_tangent = tangent(p, foot, d);
            if d < best {
                best = d;
                best_tangent = last_tangent;
                (f_min, r2_min) = thresholds(best);
            }
        }
        best
    }
}
