//! The Dynamic Movement Primitive (eqs 1-5) in its local frame (Sec. II-A).
//!
//! The formulation, fixed for the whole project (the training sweep re-implements it):
//!
//! - **Transformation systems**, one per DoF of the local frame, one shared canonical system:
//!   `tau zdot = alpha_z (beta_z (g - y) - z) + s f(k) + C(y, ydot)` (eq 1), `tau ydot = z`
//!   (eq 2), `tau kdot = -alpha_k k` (eq 5), the phase taken analytically as
//!   `k(t) = exp(-alpha_k t / tau)`.
//! - **Forcing term** `f` (eqs 3-4): see [`ForcingTerm`]; learned from the demonstration in
//!   the demonstration's own local frame with `tau = 1`:
//!   `f_target = yddot_d - alpha_z (beta_z (g_d - y_d) - ydot_d)`.
//! - **Spatial generalisation**: the DMP runs in the local frame of the new start and goal, so
//!   the start is `0` and the goal `g = (|goal - start|, 0, 0)`; the forcing term is scaled by
//!   `s = |g - y0| / |g_d - y0_d|`, the ratio of the new baseline length to the demonstrated
//!   one, which scales the demonstrated shape uniformly. (The classic per-DoF factor
//!   `(g - y0)` would cancel the lateral DoFs, which are 0 in the local frame.)
//! - **Time normalisation** (beyond the paper, which learns every demonstration at its own
//!   pace): each demonstration is learned on a time axis on which it moves at the reference
//!   motion's mean speed, that of the default demonstration the training sweep ran (Sec. V-A:
//!   1 m in [`REFERENCE_DURATION`]). A demonstration of `T_d` seconds and path length `L_d`
//!   lasts `D = REFERENCE_DURATION L_d / L_ref` there; its *pace* is `p = T_d / D`, its samples
//!   are learned at `t / p` (velocities times `p`, accelerations times `p^2`), and it is
//!   replayed with the temporal factor `tau p` of eqs (1), (2) and (5), so that a rollout with
//!   `tau = 1` takes the demonstration's own `T_d`. The reference demonstration has `p = 1`.
//! - **A demonstration that ends moving** (beyond the paper) is learned with its end braked
//!   to rest along the same path ([`Demonstration::ending_at_rest`],
//!   [`crate::action::braking`]), so that the primitive stops at its goal instead of running
//!   through it; `T` is then the braked demonstration's duration. One that ends at rest (the
//!   minimum-jerk default) is learned as it is.
//! - **Past the demonstration** (beyond the paper): the forcing term is learned on the
//!   demonstration's duration only; past it (a time-scaled rollout, or one that runs on until
//!   it arrives) it fades as `exp(-((u - D) / (FORCING_FADE D))^2)` in phase time `u`, so the
//!   attractor alone brings the system to rest at the goal instead of a forcing term
//!   extrapolated beyond its data.
//! - **Coupling term** `C` (see [`crate::action::coupling`]) is evaluated on the local
//!   position and the phase-time velocity `z = tau p ydot` (the velocity of the reference
//!   motion), and added to eq (1) as printed. In phase time `t / (tau p)` the whole system is
//!   then one at the reference motion's speed, so a demonstration taught slower or faster, or
//!   replayed at another `tau`, makes the same path round the same obstacle with the same
//!   parameters, and the path's curvature under a given term is the reference motion's: the
//!   chain's predictions, learned on the reference motion, hold at any speed. (With the
//!   physical velocity, as the paper writes eq. 8, the term's gains would be divided by the
//!   pace: a slower motion turns harder.) For the reference pace and `tau = 1`, `z = ydot`.
//! - **Integration**: semi-implicit Euler with step `dt`: `z += dt zdot`, then
//!   `y += dt z / tau` with the new `z`. A rollout starts at rest on the start.
//! - **Duration**: the (braked) demonstration's `T = t_last - t_first` (500 samples at `dt`:
//!   `T = 499 dt`; several demonstrations: their mean); a rollout lasts `tau T`, i.e.
//!   `round(tau T / dt)` steps, and its convergence is `|y(end) - g|`.
//! - **Several demonstrations** of one motion ([`Dmp::learn_all`]): each in its own local
//!   frame and on the normalised time axis, its forcing targets scaled to the first one's
//!   baseline length, regressed together by the same locally weighted regression (which
//!   then averages them).
//!
//! Defaults ([`DmpParams::default`], the authors' public code): `N = 35` RBFs,
//! `alpha_k = 0.5`, `alpha_z = 10`, `beta_z = alpha_z / 4` (critically damped),
//! `dt = 0.005` s; the default demonstration ([`Dmp::straight_line`]) is a minimum-jerk
//! straight line of 500 samples over `T = 499 dt`.

use nalgebra::Vector3;

use crate::action::coupling::CouplingTerm;
use crate::action::demonstration::{DEFAULT_SAMPLES, Demonstration};
use crate::action::forcing::{ForcingTerm, MAX_BASIS};
use crate::action::frame::LocalFrame;
use crate::action::trajectory::Trajectory;
use crate::error::{Error, Result, ensure_finite};
use crate::geometry::polyline_length;

/// The most integration steps one rollout may ask for (its trajectory is allocated up front).
pub const MAX_STEPS: usize = 10_000_000;

/// The duration (s) of the reference motion (see the module docs): the default
/// demonstration's at the default `dt`, `499 x 0.005 s`, the motion of the training sweep.
pub const REFERENCE_DURATION: f64 = (DEFAULT_SAMPLES - 1) as f64 * 0.005;

/// The width of the forcing term's fade past the demonstration, as a fraction of its
/// phase-time duration (see the module docs).
pub const FORCING_FADE: f64 = 0.1;

/// The DMP's constants.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DmpParams {
    /// Number of RBFs `N` of the forcing term.
    pub n_basis: usize,
    /// Canonical-system decay `alpha_k` (eq 5).
    pub alpha_k: f64,
    /// Damping `alpha_z` (eq 1).
    pub alpha_z: f64,
    /// Stiffness ratio `beta_z` (eq 1).
    pub beta_z: f64,
    /// Integration step (s).
    pub dt: f64,
}

impl Default for DmpParams {
    fn default() -> Self {
        Self {
            n_basis: 35,
            alpha_k: 0.5,
            alpha_z: 10.0,
            beta_z: 10.0 / 4.0,
            dt: 0.005,
        }
    }
}

impl DmpParams {
    /// Checks every constant: `2 <= n_basis <= MAX_BASIS`, the others finite and positive.
    pub fn validate(&self) -> Result<()> {
        if !(2..=MAX_BASIS).contains(&self.n_basis) {
            return Err(Error::invalid(
                "DMP n_basis",
                format!("must be in [2, {MAX_BASIS}], got {}", self.n_basis),
            ));
        }
        for (what, value) in [
            ("DMP alpha_k", self.alpha_k),
            ("DMP alpha_z", self.alpha_z),
            ("DMP beta_z", self.beta_z),
            ("DMP dt", self.dt),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(Error::invalid(
                    what,
                    format!("must be finite and > 0, got {value}"),
                ));
            }
        }
        Ok(())
    }
}

/// The state of the transformation systems in the local frame: position `y` and scaled
/// velocity `z = tau ydot`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LocalState {
    /// Position `y` (m, local frame).
    pub y: Vector3<f64>,
    /// Scaled velocity `z = tau ydot` (m/s, local frame).
    pub z: Vector3<f64>,
}

/// What does not depend on the state over one rollout: the local frame, the local goal,
/// `tau`, the forcing-term scale `s`, the number of steps of the nominal duration `tau T`, and
/// the scaled forcing term `s f(k(t_n))` at every step `t_n = n dt` of that duration (it
/// depends on time only; tabulating it once lets many rollouts of one movement, and every
/// control tick, skip eqs 3-4).
///
/// A movement belongs to the [`Dmp`] that made it ([`Dmp::movement`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Movement {
    frame: LocalFrame,
    goal: Vector3<f64>,
    tau: f64,
    inv_tau: f64,
    /// `dt / tau`, the factor of eq (2)'s update.
    position_rate: f64,
    phase_rate: f64,
    scale: f64,
    steps: usize,
    forcing: Vec<Vector3<f64>>,
}

impl Movement {
    /// The local frame of the start and goal.
    pub fn frame(&self) -> &LocalFrame {
        &self.frame
    }

    /// The goal in the local frame, `(|goal - start|, 0, 0)`.
    pub fn goal(&self) -> &Vector3<f64> {
        &self.goal
    }

    /// The temporal factor of eqs (1), (2) and (5): the requested `tau` times the DMP's pace.
    pub fn tau(&self) -> f64 {
        self.tau
    }

    /// The forcing-term scale `s = |g - y0| / |g_d - y0_d|`.
    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// Steps of the nominal duration, `round(tau T / dt)`.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// The physical velocity `ydot = z / tau` of a state (eq 2).
    #[inline]
    pub fn velocity(&self, state: &LocalState) -> Vector3<f64> {
        state.z * self.inv_tau
    }

    /// The phase `k(t) = exp(-alpha_k t / tau)` (eq 5, solved).
    #[inline]
    pub fn phase(&self, t: f64) -> f64 {
        (-self.phase_rate * t).exp()
    }

    /// The scaled forcing term `s f(k(t_n))` tabulated for the steps of the nominal duration.
    pub fn forcing(&self) -> &[Vector3<f64>] {
        &self.forcing
    }
}

/// When a motion is over (beyond the paper, whose rollouts stop after `tau T`): at the goal
/// and at rest, or at a time limit. A rollout that reaches its limit first did not arrive.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Arrival {
    /// Arrived within this distance of the goal (m; default 1 mm) ...
    pub distance: f64,
    /// ... at a speed below this (m/s; default 1 mm/s).
    pub speed: f64,
    /// The limit, as a multiple of the rollout's nominal duration (default 3).
    pub limit: f64,
}

impl Default for Arrival {
    fn default() -> Self {
        Self {
            distance: 1e-3,
            speed: 1e-3,
            limit: 3.0,
        }
    }
}

impl Arrival {
    /// Checks that every threshold is finite and positive and the limit at least 1.
    pub fn validate(&self) -> Result<()> {
        if !(self.distance.is_finite() && self.distance > 0.0) {
            return Err(Error::invalid(
                "arrival distance",
                format!("must be finite and > 0, got {}", self.distance),
            ));
        }
        if !(self.speed.is_finite() && self.speed > 0.0) {
            return Err(Error::invalid(
                "arrival speed",
                format!("must be finite and > 0, got {}", self.speed),
            ));
        }
        if !(self.limit.is_finite() && self.limit >= 1.0) {
            return Err(Error::invalid(
                "arrival limit",
                format!("must be finite and >= 1, got {}", self.limit),
            ));
        }
        Ok(())
    }

    /// Whether a state `distance` from the goal at `speed` has arrived.
    #[inline]
    pub fn reached(&self, distance: f64, speed: f64) -> bool {
        distance < self.distance && speed < self.speed
    }
}

/// A rollout that ran until it arrived ([`Dmp::rollout_arriving`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Motion {
    /// The samples, from the start to the arrival (or the limit).
    pub trajectory: Trajectory,
    /// The index of the sample at the nominal duration `tau T` (where the paper measures
    /// convergence), or the last one if the motion arrived before it.
    pub nominal: usize,
    /// Whether it arrived before the limit.
    pub arrived: bool,
}

/// A DMP learned from a demonstration (see the module docs for the formulation).
///
/// ```
/// use nalgebra::Vector3;
/// use swerve::action::coupling::NoCoupling;
/// use swerve::action::dmp::{Dmp, DmpParams};
///
/// // The primitive of a straight reach, rolled out from a start to a goal it never saw.
/// let dmp = Dmp::straight_line(DmpParams::default())?;
/// let (start, goal) = (Vector3::new(0.0, 0.0, 0.0), Vector3::new(0.4, 0.2, 0.1));
/// let path = dmp.rollout(&start, &goal, 1.0, &NoCoupling)?;
/// assert_eq!(path.positions[0], start);
/// assert!((path.positions.last().unwrap() - goal).norm() < 0.01);
/// # Ok::<(), swerve::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Dmp {
    params: DmpParams,
    forcing: ForcingTerm,
    duration: f64,
    /// The demonstration's pace `p` (see the module docs).
    pace: f64,
    /// Its phase-time duration `D` (s), the span of the forcing term's data.
    learned: f64,
    demo_length: f64,
    /// `f(k(t_n))` (unscaled) at every step of the nominal duration at `tau = 1`, the pace
    /// every time-scaled rollout runs at: a movement then only scales it.
    nominal: Vec<Vector3<f64>>,
}

impl Dmp {
    /// Learns the forcing term from `demo` in its own local frame (first to last sample), on
    /// the normalised time axis (see the module docs).
    ///
    /// Errors: invalid `params`, a demonstration whose first and last positions coincide (no
    /// local frame).
    pub fn learn(demo: &Demonstration, params: DmpParams) -> Result<Self> {
        Self::learn_all(std::slice::from_ref(demo), params)
    }

    /// Learns one forcing term from several demonstrations of one motion (see the module
    /// docs); the DMP's duration is their mean.
    ///
    /// Errors: no demonstration, invalid `params`, a demonstration whose first and last
    /// positions coincide (named by its index).
    pub fn learn_all(demos: &[Demonstration], params: DmpParams) -> Result<Self> {
        params.validate()?;
        if demos.is_empty() {
            return Err(Error::invalid(
                "demonstrations",
                "need at least one demonstration",
            ));
        }
        // A recording cut at its target would teach a primitive that runs through its goal.
        let demos = demos
            .iter()
            .map(Demonstration::ending_at_rest)
            .collect::<Result<Vec<_>>>()?;
        let (a, b) = (params.alpha_z, params.beta_z);
        let mut times = Vec::with_capacity(demos.iter().map(Demonstration::len).sum());
        let mut targets = Vec::with_capacity(times.capacity());
        let reference = reference_path_length()?;
        let spans: Vec<f64> = demos
            .iter()
            .map(|d| REFERENCE_DURATION * polyline_length(d.positions()) / reference)
            .collect();
        let learned = spans.iter().sum::<f64>() / spans.len() as f64;
        let mut first_length = None;
        for (i, demo) in demos.iter().enumerate() {
            let positions = demo.positions();
            let (first, last) = (&positions[0], &positions[positions.len() - 1]);
            let frame = LocalFrame::new(first, last).map_err(|e| {
                let which = if demos.len() == 1 {
                    "demonstration".to_string()
                } else {
                    format!("demonstration {i}")
                };
                Error::degenerate_baseline(
                    which,
                    format!("its first and last positions define no local frame: {e}"),
                )
            })?;
            let goal = frame.to_local_point(last);
            let unit = *first_length.get_or_insert(goal.x) / goal.x;
            let pace = demo.duration() / learned;
            let t0 = demo.t()[0];
            times.extend(demo.t().iter().map(|t| (t - t0) / pace));
            targets.extend(
                positions
                    .iter()
                    .zip(demo.velocities())
                    .zip(demo.accelerations())
                    .map(|((p, v), acc)| {
                        let (y, ydot, yddot) = (
                            frame.to_local_point(p),
                            frame.to_local_vector(v) * pace,
                            frame.to_local_vector(acc) * (pace * pace),
                        );
                        (yddot - a * (b * (goal - y) - ydot)) * unit
                    }),
            );
        }
        if !(learned.is_finite() && learned > 0.0) {
            return Err(Error::degenerate(
                "demonstration",
                "its path has no length: nothing to learn",
            ));
        }
        let forcing =
            ForcingTerm::learn_over(&times, &targets, learned, params.n_basis, params.alpha_k)?;
        let duration = demos.iter().map(Demonstration::duration).sum::<f64>() / demos.len() as f64;
        let mut dmp = Self {
            params,
            forcing,
            duration,
            pace: duration / learned,
            learned,
            demo_length: first_length.unwrap_or(1.0),
            nominal: Vec::new(),
        };
        let steps = dmp.steps_for(dmp.duration)?;
        dmp.nominal = dmp.tabulate(steps, params.alpha_k / dmp.pace);
        Ok(dmp)
    }

    /// The DMP of the default demonstration: a minimum-jerk straight line of
    /// [`DEFAULT_SAMPLES`] samples over `T = (DEFAULT_SAMPLES - 1) dt`.
    pub fn straight_line(params: DmpParams) -> Result<Self> {
        params.validate()?;
        let duration = (DEFAULT_SAMPLES - 1) as f64 * params.dt;
        let demo = Demonstration::minimum_jerk(
            &Vector3::zeros(),
            &Vector3::x(),
            duration,
            DEFAULT_SAMPLES,
        )?;
        Self::learn(&demo, params)
    }

    /// The constants.
    pub fn params(&self) -> &DmpParams {
        &self.params
    }

    /// The learned forcing term.
    pub fn forcing(&self) -> &ForcingTerm {
        &self.forcing
    }

    /// The demonstration's duration `T` (s).
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// The demonstration's pace `p` (see the module docs).
    pub fn pace(&self) -> f64 {
        self.pace
    }

    /// The constants of a rollout from `start` to `goal` (world frame) with temporal scaling
    /// `tau > 0`, including the table of the forcing term over `tau T`.
    ///
    /// Errors: non-finite input, `start == goal`, `tau` not finite and positive, or a
    /// duration of more than [`MAX_STEPS`] steps.
    pub fn movement(
        &self,
        start: &Vector3<f64>,
        goal: &Vector3<f64>,
        tau: f64,
    ) -> Result<Movement> {
        let frame = LocalFrame::new(start, goal)?;
        if !(tau.is_finite() && tau > 0.0) {
            return Err(Error::invalid(
                "tau",
                format!("must be finite and > 0, got {tau}"),
            ));
        }
        let local_goal = frame.to_local_point(goal);
        let steps = self.steps_for(tau * self.duration)?;
        let requested = tau;
        let tau = requested * self.pace;
        let mut movement = Movement {
            frame,
            goal: local_goal,
            tau,
            inv_tau: 1.0 / tau,
            position_rate: self.params.dt / tau,
            phase_rate: self.params.alpha_k / tau,
            scale: local_goal.x / self.demo_length,
            steps,
            forcing: Vec::with_capacity(steps),
        };
        movement.forcing = if requested == 1.0 {
            self.nominal.iter().map(|f| f * movement.scale).collect()
        } else {
            self.tabulate(steps, movement.phase_rate)
                .into_iter()
                .map(|f| f * movement.scale)
                .collect()
        };
        Ok(movement)
    }

    /// `f(k(t_n))` (eqs 3-5, unscaled) for `n < steps`, with the phase decaying at
    /// `phase_rate = alpha_k / tau`.
    fn tabulate(&self, steps: usize, phase_rate: f64) -> Vec<Vector3<f64>> {
        // Consecutive phases have neighbouring peaks: each search starts at the last one.
        let mut peak = 0;
        (0..steps)
            .map(|n| {
                let k = (-phase_rate * (n as f64 * self.params.dt)).exp(); // eq 5
                let (f, at) = self.forcing.evaluate_near(k, peak); // eqs 3-4
                peak = at;
                f
            })
            .collect()
    }

    /// `s f(k(t_n))` (eqs 3-5) at step `n`, `t_n = n dt`, faded past the demonstration's
    /// duration (see the module docs).
    #[inline]
    fn scaled_forcing(&self, movement: &Movement, n: usize) -> Vector3<f64> {
        let t = n as f64 * self.params.dt;
        let past = (t * movement.inv_tau - self.learned).max(0.0) / (FORCING_FADE * self.learned);
        if past > 6.0 {
            return Vector3::zeros();
        }
        let k = movement.phase(t); // eq 5
        self.forcing.evaluate(k) * (movement.scale * (-past * past).exp()) // eqs 3-4
    }

    /// The number of steps of `duration` seconds, `round(duration / dt)`.
    fn steps_for(&self, duration: f64) -> Result<usize> {
        let steps = (duration / self.params.dt).round();
        if !(steps.is_finite() && (0.0..=MAX_STEPS as f64).contains(&steps)) {
            return Err(Error::invalid(
                "rollout duration",
                format!(
                    "{duration} s at dt = {} s is not between 0 and {MAX_STEPS} steps",
                    self.params.dt
                ),
            ));
        }
        Ok(steps as usize)
    }

    /// The scaled forcing term `s f(k(t_n))` of step `n` of `movement` (tabulated for the
    /// nominal duration, computed beyond it).
    #[inline]
    pub fn forcing_at(&self, movement: &Movement, n: usize) -> Vector3<f64> {
        match movement.forcing.get(n) {
            Some(f) => *f,
            None => self.scaled_forcing(movement, n),
        }
    }

    /// Step `n` of the DMP, from `t_n = n dt` to `t_{n+1}`: eqs (1)-(5) integrated by
    /// semi-implicit Euler (`z += dt zdot`, then `y += dt z / tau`), with the forcing and
    /// coupling terms evaluated at `t_n` (the forcing term from the movement's table within
    /// the nominal duration, evaluated past it). Returns the physical acceleration
    /// `yddot = zdot / tau` of the step.
    ///
    /// The one integrator of the crate: rollouts and the step-wise controller both call it.
    /// Does not allocate.
    #[inline]
    pub fn step<C: CouplingTerm + ?Sized>(
        &self,
        movement: &Movement,
        state: &mut LocalState,
        n: usize,
        coupling: &C,
    ) -> Vector3<f64> {
        let DmpParams {
            alpha_z,
            beta_z,
            dt,
            ..
        } = self.params;
        let f = self.forcing_at(movement, n);
        // The coupling sees the phase-time velocity z (see the module docs).
        let c = coupling.acceleration_at(n, &state.y, &state.z);
        let mut zdot =
            (alpha_z * (beta_z * (movement.goal - state.y) - state.z) + f + c) * movement.inv_tau; // eq 1
        // A constraining term's correction of the physical acceleration (zero for the
        // paper's terms; see `CouplingTerm::correction`).
        let correction = coupling.correction(
            &state.y,
            &(state.z * movement.inv_tau),
            &(zdot * movement.inv_tau),
        );
        zdot += correction * movement.tau;
        state.z += zdot * dt;
        state.y += state.z * movement.position_rate; // eq 2
        zdot * movement.inv_tau
    }

    /// A whole rollout from `start` to `goal` (world frame in and out) lasting `tau T`, with
    /// `coupling` expressed in the local frame of `start -> goal` (see [`LocalFrame`]).
    pub fn rollout<C: CouplingTerm + ?Sized>(
        &self,
        start: &Vector3<f64>,
        goal: &Vector3<f64>,
        tau: f64,
        coupling: &C,
    ) -> Result<Trajectory> {
        let movement = self.movement(start, goal, tau)?;
        self.integrate(&movement, movement.steps, coupling, Some(&movement.frame))
    }

    /// As [`Dmp::rollout`], but lasting `duration` seconds (e.g. `tau T` plus settling time).
    pub fn rollout_for<C: CouplingTerm + ?Sized>(
        &self,
        start: &Vector3<f64>,
        goal: &Vector3<f64>,
        tau: f64,
        duration: f64,
        coupling: &C,
    ) -> Result<Trajectory> {
        let movement = self.movement(start, goal, tau)?;
        let steps = self.steps_for(duration)?;
        self.integrate(&movement, steps, coupling, Some(&movement.frame))
    }

    /// The time-scaled rollout of Sec. IV-E: the primitive at its own pace (`tau = 1`) given
    /// `time_scale` times its nominal duration `T` (see [`crate::action::time_scaling`]).
    pub fn rollout_time_scaled<C: CouplingTerm + ?Sized>(
        &self,
        start: &Vector3<f64>,
        goal: &Vector3<f64>,
        time_scale: f64,
        coupling: &C,
    ) -> Result<Trajectory> {
        if !(time_scale.is_finite() && time_scale >= 1.0) {
            return Err(Error::invalid(
                "time scale",
                format!("must be finite and >= 1, got {time_scale}"),
            ));
        }
        self.rollout_for(start, goal, 1.0, time_scale * self.duration, coupling)
    }

    /// The time-scaled rollout of [`Dmp::rollout_time_scaled`], run past its nominal duration
    /// `time_scale T` until it arrives (or until `arrival.limit` times that duration).
    pub fn rollout_arriving<C: CouplingTerm + ?Sized>(
        &self,
        start: &Vector3<f64>,
        goal: &Vector3<f64>,
        time_scale: f64,
        coupling: &C,
        arrival: &Arrival,
    ) -> Result<Motion> {
        if !(time_scale.is_finite() && time_scale >= 1.0) {
            return Err(Error::invalid(
                "time scale",
                format!("must be finite and >= 1, got {time_scale}"),
            ));
        }
        arrival.validate()?;
        let movement = self.movement(start, goal, 1.0)?;
        let duration = time_scale * self.duration;
        let nominal = self.steps_for(duration)?;
        let limit = self.steps_for(arrival.limit * duration)?;
        let mut trajectory = Trajectory::with_capacity(nominal + 1);
        let mut state = LocalState::default();
        let frame = &movement.frame;
        let record = |trajectory: &mut Trajectory, t: f64, state: &LocalState| {
            let ydot = movement.velocity(state);
            trajectory.push(
                t,
                frame.to_world_point(&state.y),
                frame.to_world_vector(&ydot),
            );
        };
        record(&mut trajectory, 0.0, &state);
        let dt = self.params.dt;
        let mut arrived = false;
        for n in 0..limit {
            self.step(&movement, &mut state, n, coupling);
            record(&mut trajectory, (n + 1) as f64 * dt, &state);
            if n + 1 >= nominal {
                let speed = movement.velocity(&state).norm();
                if arrival.reached((state.y - movement.goal).norm(), speed) {
                    arrived = true;
                    break;
                }
            }
        }
        check_finite_state(&state)?;
        Ok(Motion {
            nominal: nominal.min(trajectory.len() - 1),
            trajectory,
            arrived,
        })
    }

    /// The local positions of `steps` steps of `movement` from `state` at step `from_step`
    /// (the state itself first): the rest of a motion under way, e.g. the remaining
    /// pre-planned path (with [`crate::action::coupling::NoCoupling`]).
    pub fn continue_local<C: CouplingTerm + ?Sized>(
        &self,
        movement: &Movement,
        mut state: LocalState,
        from_step: usize,
        steps: usize,
        coupling: &C,
    ) -> Vec<Vector3<f64>> {
        let mut positions = Vec::with_capacity(steps + 1);
        positions.push(state.y);
        for n in from_step..from_step + steps {
            self.step(movement, &mut state, n, coupling);
            positions.push(state.y);
        }
        positions
    }

    /// A rollout of a prepared `movement` (world frame out) lasting `duration` seconds: for
    /// many rollouts of one start, goal and `tau` with different coupling terms.
    pub fn rollout_movement<C: CouplingTerm + ?Sized>(
        &self,
        movement: &Movement,
        duration: f64,
        coupling: &C,
    ) -> Result<Trajectory> {
        let steps = self.steps_for(duration)?;
        self.integrate(movement, steps, coupling, Some(&movement.frame))
    }

    /// A rollout of a prepared `movement` lasting `duration` seconds, in the local frame
    /// (positions and velocities are local), for callers that already work in it.
    pub fn rollout_local<C: CouplingTerm + ?Sized>(
        &self,
        movement: &Movement,
        duration: f64,
        coupling: &C,
    ) -> Result<Trajectory> {
        let steps = self.steps_for(duration)?;
        self.integrate(movement, steps, coupling, None)
    }

    /// Runs `steps` steps from rest at the start; `world` converts the samples out of the
    /// local frame.
    fn integrate<C: CouplingTerm + ?Sized>(
        &self,
        movement: &Movement,
        steps: usize,
        coupling: &C,
        world: Option<&LocalFrame>,
    ) -> Result<Trajectory> {
        let mut trajectory = Trajectory::with_capacity(steps + 1);
        let mut state = LocalState::default();
        let record = |trajectory: &mut Trajectory, t: f64, state: &LocalState| {
            let ydot = movement.velocity(state);
            match world {
                Some(frame) => trajectory.push(
                    t,
                    frame.to_world_point(&state.y),
                    frame.to_world_vector(&ydot),
                ),
                None => trajectory.push(t, state.y, ydot),
            }
        };
        record(&mut trajectory, 0.0, &state);
        let dt = self.params.dt;
        for n in 0..steps {
            self.step(movement, &mut state, n, coupling);
            record(&mut trajectory, (n + 1) as f64 * dt, &state);
        }
        check_finite_state(&state)?;
        Ok(trajectory)
    }
}

/// The path length of the reference demonstration (a minimum-jerk 1 m line of
/// [`DEFAULT_SAMPLES`] samples over [`REFERENCE_DURATION`]), computed as every
/// demonstration's is, so that the reference demonstration's pace is exactly 1.
fn reference_path_length() -> Result<f64> {
    static LENGTH: std::sync::OnceLock<f64> = std::sync::OnceLock::new();
    if let Some(l) = LENGTH.get() {
        return Ok(*l);
    }
    let demo = Demonstration::minimum_jerk(
        &Vector3::zeros(),
        &Vector3::x(),
        REFERENCE_DURATION,
        DEFAULT_SAMPLES,
    )?;
    Ok(*LENGTH.get_or_init(|| polyline_length(demo.positions())))
}

/// An error if a rollout's final state is not finite (a coupling term blew it up).
fn check_finite_state(state: &LocalState) -> Result<()> {
    ensure_finite("rollout state", state.y.as_slice())
        .and_then(|()| ensure_finite("rollout state", state.z.as_slice()))
        .map_err(|_| {
            Error::invalid(
                "coupling term",
                "the rollout became non-finite (check the coupling terms' parameters)",
            )
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::action::coupling::NoCoupling;

    #[test]
    fn params_are_validated() {
        let bad = [
            DmpParams {
                n_basis: 1,
                ..DmpParams::default()
            },
            DmpParams {
                dt: 0.0,
                ..DmpParams::default()
            },
            DmpParams {
                alpha_z: f64::NAN,
                ..DmpParams::default()
            },
        ];
        for p in bad {
            assert!(p.validate().is_err(), "{p:?}");
            assert!(Dmp::straight_line(p).is_err());
        }
    }

    #[test]
    fn default_rollout_has_499_steps() {
        let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
        assert!((dmp.duration() - 2.495).abs() < 1e-12);
        let tr = dmp
            .rollout(&Vector3::zeros(), &Vector3::x(), 1.0, &NoCoupling)
            .unwrap();
        assert_eq!(tr.len(), 500);
        assert!((tr.t[499] - 2.495).abs() < 1e-12);
        let slow = dmp
            .rollout(&Vector3::zeros(), &Vector3::x(), 2.0, &NoCoupling)
            .unwrap();
        assert_eq!(slow.len(), 999);
    }

    #[test]
    fn movement_errors() {
        let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
        let (s, g) = (Vector3::zeros(), Vector3::x());
        assert!(dmp.movement(&s, &s, 1.0).is_err());
        assert!(dmp.movement(&s, &g, 0.0).is_err());
        assert!(dmp.movement(&s, &g, f64::NAN).is_err());
        assert!(dmp.movement(&s, &g, 1e12).is_err());
        assert!(dmp.rollout_for(&s, &g, 1.0, -1.0, &NoCoupling).is_err());
    }
}
