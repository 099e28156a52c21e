//! The sweep's rollout kernel: the DMP of eqs. (1)-(5) with the dead-zone-free coupling term
//! of eq. (8) in the 2-D P-plane, specialised for speed but with the runtime's arithmetic.
//!
//! The scene of Sec. V-A: start `(0, 0)`, goal `(1, 0)`, an axis-aligned ellipse with
//! semi-axes `(lambda'_1, lambda'_2)` (`lambda'_1` along the baseline) centred at `(0.5, 0)`.
//! The local frame of this baseline is the world frame, so the P-plane is the local `xy` plane
//! and the 3-D runtime rollout of the same scene stays in `z = 0` — if the dead-zone-free term
//! turns to local `+y` when the system heads straight at the centre (see below).
//!
//! Per step (`dt`; `n = 0, 1, ...`; `tau` the time scaling):
//! * `v = z / tau` (the physical velocity, on which the coupling term is evaluated);
//! * `C = R v alpha exp(-theta^2 / psi^2) exp(-kappa d^2)` (eq. 8), `a = o - y`,
//!   `theta = atan2(|a x v|, a . v)`, `d = |a|`; `R v` is `v` turned by `pi/2` away from the
//!   obstacle: in the plane, `unit(a x v) x v = sign((a x v)_z) (-v_y, v_x)`;
//! * the degenerate heading (`|a x v| <= 1e-12 |a| |v|`: the system heads straight at, or
//!   straight away from, the centre — at the start of every sweep rollout) turns towards the
//!   component of a fallback direction orthogonal to `v`. At run time the fallback is the
//!   heading-guidance direction (else local `+z`, "go over"); here the 2-D image of that
//!   "guidance side" is the P-plane's own second axis, `+y`: the turn is
//!   `unit(v x y) x v = sign(v_x) (-v_y, v_x)`. The 3-D runtime reproduces the kernel with the
//!   guidance direction (hence the fallback) set to `+y`. (Were `v` parallel to `y` as well,
//!   the runtime would turn out of the plane; the kernel has no coupling then. The sweep
//!   never meets that case: its degenerate headings are along the baseline.)
//! * `|v| < 1e-12`: no coupling;
//! * `tau zdot = alpha_z (beta_z (g - y) - z) + s f(k_n) + C` (eq. 1), `z += dt zdot`,
//!   `y += dt z / tau` (eq. 2, semi-implicit Euler); `s f(k_n)` comes from a precomputed table
//!   built with the runtime DMP ([`ForcingTable`]); the lateral DoF has no forcing (the
//!   demonstration is a straight line).
//!
//! **Clearance** is the minimum over the trajectory (start included) of the exact signed
//! distance to the ellipse ([`Ellipse::signed_distance`]), but the exact distance is only
//! evaluated where it can be the minimum. The rollout records every point with its
//! inside-outside value `F` (eq. 10); afterwards the exact distance (and closest point) is
//! evaluated at the point of smallest `F`, then at every point for which all lower bounds are
//! below the smallest exact distance `d*` found so far: the cheap bounds of
//! [`Ellipse::signed_distance_bounds`] in squared form (`(sqrt(F) - 1) lambda_min` and
//! `|p - c| - lambda_max`, compared without a square root), and the distances to the tangent
//! lines at the closest points of `d*` and of the last exact evaluation (the ellipse is
//! convex, so it lies in every tangent half-plane, and the distance to one is a lower bound,
//! tight around the point it was taken at). A point with a bound not below `d*` cannot be
//! the minimum, so
//! the result is exactly the minimum over all points. A rollout stops at its first point inside or
//! on the ellipse (`F <= 1`, eq. 10): a collision.
//!
//! **Same arithmetic.** The step performs the runtime's floating-point operations in the
//! runtime's order on the two in-plane components (the out-of-plane ones are exact zeros
//! there), so a sweep rollout and the runtime rollout of the same scene agree to the last bit
//! as long as both use the same `libm`: this matters because rollouts with a strong term
//! can chatter around a degenerate heading, where any difference grows.

use nalgebra::{Vector2, Vector3};
use swerve::action::coupling::{MIN_FORCE, MIN_SPEED, PARALLEL_TOLERANCE};
use swerve::action::dmp::Dmp;
use swerve::action::time_scaling::{polyline_length, time_scaling};
use swerve::decision::regressor_chain::CouplingParameters;
use swerve::geometry::ellipse::Ellipse;
use swerve::{Error, Result};

/// The per-step forcing term `s f(k_n)` of the longitudinal DoF and the DMP constants.
#[derive(Debug, Clone, PartialEq)]
pub struct ForcingTable {
    /// `s f(k_n)` for `n = 0 .. steps`.
    pub values: Vec<f64>,
    /// Spring constant `alpha_z` of eq. (1).
    pub alpha_z: f64,
    /// Damper ratio `beta_z` of eq. (1).
    pub beta_z: f64,
    /// Integration step (s).
    pub dt: f64,
    /// Time scaling `tau`.
    pub tau: f64,
}

impl ForcingTable {
    /// The table of `dmp` for the sweep's baseline `(0, 0, 0) -> (1, 0, 0)` and time scaling
    /// `tau`: `s f(k(n dt))` of the longitudinal DoF for the `round(tau T / dt)` steps, the
    /// runtime's own table ([`Dmp::movement`]).
    ///
    /// Errors if the DMP has a lateral forcing term (the kernel needs a straight-line
    /// demonstration) or `tau` is invalid.
    pub fn from_dmp(dmp: &Dmp, tau: f64) -> Result<Self> {
        let movement = dmp.movement(&Vector3::zeros(), &Vector3::x(), tau)?;
        let params = dmp.params();
        if movement.forcing().iter().any(|f| f.y != 0.0 || f.z != 0.0) {
            return Err(Error::invalid(
                "sweep DMP",
                "its forcing term moves the lateral DoF: the sweep needs a straight-line \
                 demonstration",
            ));
        }
        Ok(Self {
            values: movement.forcing().iter().map(|f| f.x).collect(),
            alpha_z: params.alpha_z,
            beta_z: params.beta_z,
            dt: params.dt,
            tau,
        })
    }
}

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

/// The scene of section `(lambda'_1, lambda'_2)` for `dmp`, with `tau = sweep_tau(lambda'_2)`.
pub fn sweep_scene(dmp: &Dmp, section: (f64, f64)) -> Result<SweepScene> {
    SweepScene::new(section, ForcingTable::from_dmp(dmp, sweep_tau(section.1)?)?)
}

/// One sweep scene: the ellipse and the DMP's forcing table for its time scaling.
#[derive(Debug, Clone)]
pub struct SweepScene {
    ellipse: Ellipse,
    table: ForcingTable,
    /// `1 / tau`, as the runtime's movement holds it.
    inv_tau: f64,
    /// `dt / tau`, as the runtime's movement holds it.
    position_rate: f64,
}

impl SweepScene {
    /// The scene for a section `(lambda'_1, lambda'_2)` (centre `(0.5, 0)`) and a table
    /// built for `tau = sweep_tau(lambda'_2)`.
    pub fn new(section: (f64, f64), table: ForcingTable) -> Result<Self> {
        let ellipse = Ellipse::new(
            Vector2::new(0.5, 0.0),
            Vector2::new(section.0, section.1),
            0.0,
        )?;
        if table.values.is_empty() || !table.tau.is_finite() || table.tau < 1.0 {
            return Err(Error::invalid(
                "forcing table",
                "needs at least one step and tau >= 1",
            ));
        }
        Ok(Self {
            ellipse,
            inv_tau: 1.0 / table.tau,
            position_rate: table.dt / table.tau,
            table,
        })
    }

    /// The ellipse.
    pub fn ellipse(&self) -> &Ellipse {
        &self.ellipse
    }

    /// Number of integration steps of a rollout.
    pub fn steps(&self) -> usize {
        self.table.values.len()
    }

    /// Rolls the DMP out with eq. (8) for `params` (see the module docs).
    pub fn rollout(&self, params: &CouplingParameters) -> Outcome {
        self.rollout_with(params, &mut Vec::with_capacity(self.steps() + 1))
    }

    /// As [`SweepScene::rollout`], reusing `trace` (positions and their `F`) as work space.
    pub fn rollout_with(
        &self,
        params: &CouplingParameters,
        trace: &mut Vec<(Vector2<f64>, f64)>,
    ) -> Outcome {
        let mut out = [Outcome::UNSET];
        self.rollout_lanes(
            std::slice::from_ref(params),
            std::slice::from_mut(trace),
            &mut out,
        );
        out[0]
    }

    /// Up to [`LANES`] independent rollouts (`params[i]` into `out[i]`, `traces[i]` its work
    /// space) advanced in lockstep. Each lane's arithmetic is exactly that of
    /// [`SweepScene::rollout`]; the steps of one rollout form a long chain of dependent
    /// operations, and interleaving independent chains lets the processor overlap them.
    pub fn rollout_lanes(
        &self,
        params: &[CouplingParameters],
        traces: &mut [Vec<(Vector2<f64>, f64)>],
        out: &mut [Outcome],
    ) {
        let lanes = params.len().min(traces.len()).min(out.len()).min(LANES);
        let goal = Vector2::new(1.0, 0.0);
        let mut inv_psi2 = [0.0; LANES];
        let mut y = [Vector2::zeros(); LANES];
        let mut z = [Vector2::zeros(); LANES];
        let mut active = [false; LANES];
        for i in 0..lanes {
            inv_psi2[i] = 1.0 / (params[i].psi * params[i].psi);
            active[i] = true;
            traces[i].clear();
            traces[i].push((y[i], self.ellipse.inside_outside(&y[i])));
        }
        let mut running = lanes;
        for &forcing in &self.table.values {
            for i in 0..lanes {
                if !active[i] {
                    continue;
                }
                self.step(&mut y[i], &mut z[i], forcing, &params[i], inv_psi2[i]);
                let trace = &mut traces[i];
                let f = self.ellipse.inside_outside(&y[i]);
                if f <= 1.0 {
                    out[i] = Outcome {
                        clearance: self.ellipse.signed_distance(&y[i]).min(0.0),
                        collided: true,
                        convergence: (y[i] - goal).norm(),
                        path_length: trace_length(trace) + (y[i] - trace[trace.len() - 1].0).norm(),
                    };
                    active[i] = false;
                    running -= 1;
                } else {
                    trace.push((y[i], f));
                }
            }
            if running == 0 {
                return;
            }
        }
        for i in (0..lanes).filter(|&i| active[i]) {
            out[i] = Outcome {
                clearance: self.exact_minimum(&traces[i]),
                collided: false,
                convergence: (y[i] - goal).norm(),
                path_length: trace_length(&traces[i]),
            };
        }
    }

    /// One step of eqs. (1), (2) and (8) (see the module docs), in the runtime's operation
    /// order.
    #[inline(always)]
    fn step(
        &self,
        y: &mut Vector2<f64>,
        z: &mut Vector2<f64>,
        forcing: f64,
        params: &CouplingParameters,
        inv_psi2: f64,
    ) {
        let (inv_tau, position_rate) = (self.inv_tau, self.position_rate);
        let ForcingTable {
            alpha_z,
            beta_z,
            dt,
            ..
        } = self.table;
        let obstacle = Vector2::new(0.5, 0.0);
        let goal = Vector2::new(1.0, 0.0);
        let v = *z * inv_tau;
        let mut coupling = Vector2::zeros();
        let speed_sq = v.norm_squared();
        if speed_sq >= MIN_SPEED * MIN_SPEED {
            let a = obstacle - *y;
            let d_sq = a.norm_squared();
            // (a x v)_z; the runtime's 3-D cross product has only this component
            let cross = a.x * v.y - a.y * v.x;
            let cross_norm = cross.abs();
            let theta = cross_norm.atan2(a.dot(&v));
            let turn = if cross_norm * cross_norm
                > PARALLEL_TOLERANCE * PARALLEL_TOLERANCE * d_sq * speed_sq
            {
                // unit(a x v) x v
                Vector2::new(-(cross * v.y), cross * v.x) * cross_norm.recip()
            } else if v.x.abs() > PARALLEL_TOLERANCE * speed_sq.sqrt() {
                // fallback +y: unit(v x y) x v, the part of +y orthogonal to v
                Vector2::new(-(v.x * v.y), v.x * v.x) * v.x.abs().recip()
            } else {
                Vector2::zeros()
            };
            coupling =
                turn * (params.alpha * (-(theta * theta * inv_psi2 + params.kappa * d_sq)).exp());
            // the runtime flushes forces too small to stay orthogonal to v
            if coupling.amax() < MIN_FORCE {
                coupling = Vector2::zeros();
            }
        }
        let accel = (alpha_z * (beta_z * (goal - *y) - *z) + Vector2::new(forcing, 0.0) + coupling)
            * inv_tau;
        *z += accel * dt;
        *y += *z * position_rate;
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
