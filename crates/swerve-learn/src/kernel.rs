//! The sweep's rollout kernel: the DMP of eqs. (1)-(5) with the dead-zone-free coupling term
//! of eq. (8) in the P-plane of the sweep's scene, with exact clearance, built for throughput.
//!
//! The scene of Sec. V-A: start `(0, 0)`, goal `(1, 0)`, an axis-aligned ellipse with
//! semi-axes `(lambda'_1, lambda'_2)` (`lambda'_1` along the baseline) centred at `(0.5, 0)`.
//! The local frame of this baseline is the world frame, so the P-plane is the local `xy`
//! plane (`z = 0`).
//!
//! **Dynamics: the runtime's step, in lanes.** Each step is [`lane_dynamics::step`], the
//! semi-implicit Euler step of eqs. (1)-(2) of [`Dmp::step`] (`zdot = (alpha_z (beta_z (g -
//! y) - z) + f + C) / tau`, `z += zdot dt`, `y += z dt / tau`), with the coupling term `C` of
//! eq. (8) from [`DeadZoneFreeLanes`], the runtime's [`DeadZoneFree`] operation for
//! operation, run with [`LANES`] `f64` per vector ([`F64s`]), in 3-D (the rollout stays in
//! `z = 0`, the z components are computed like at run time). Only `exp` and `atan` differ:
//! the lanes use the crate's own (within 1 ulp of the standard library's, which the runtime
//! uses), so a sweep rollout is the runtime's to rounding (see [`crate::lane_dynamics`]). The
//! forcing term `s f(k(t_n))` ([`Dmp::forcing_at`])
//! depends on time only and is tabulated once per scene for all its steps. Time scaling as
//! at run time ([`swerve::action::time_scaling`]): the primitive runs at its own pace for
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
//! **Throughput.** [`SweepScene::rollouts`] runs a batch of rollouts of one scene [`LANES`]
//! (16) at a time, one per lane of a vector, and the step is compiled for AVX-512 or AVX2
//! when the processor has them (selected at run time; same operations, same bits, checked
//! by the tests), else for the baseline instruction set. One step of one rollout is a long
//! chain of dependent operations (a square root and several divisions among them), so
//! 16 lanes in two or four registers keep the vector units busy while a chain waits. A
//! rollout stops at its first point inside or on the ellipse (`F <= 1`, eq. 10): a
//! collision; a lane whose rollout ends (collision or last step) takes the next rollout of
//! the batch at once, so a collision frees its lane instead of leaving it idle. The lanes'
//! points and `F` go to a ring of step rows (one vector store each per step), the path
//! length is summed in the lanes in the order of [`polyline_length`], and the point of
//! smallest `F` is tracked in the lanes; the scalar work per rollout is its exact clearance
//! below (about a quarter of the time). About 2.2x the throughput of the former kernel (four
//! interleaved scalar rollouts of `Dmp::step` with libm's `exp` and `atan`).
//!
//! **Clearance** is the minimum over the trajectory (start included) of the exact signed
//! distance to the ellipse ([`Ellipse::signed_distance`]), but the exact distance is only
//! evaluated where it can be the minimum. The rollout records every point with its
//! inside-outside value `F`; at its end the exact distance (and closest point) is evaluated
//! at the (first) point of smallest `F`, then at every point for which all lower bounds are
//! below the smallest exact distance `d*` found so far: the cheap bounds of
//! [`Ellipse::signed_distance_bounds`] in squared form (`(sqrt(F) - 1) lambda_min` and
//! `|p - c| - lambda_max`, compared without a square root), and the distances to the tangent
//! lines at the closest points of `d*` and of the last exact evaluation (the ellipse is
//! convex, so it lies in every tangent half-plane, and the distance to one is a lower bound,
//! tight around the point it was taken at). A point with a bound not below `d*` cannot be
//! the minimum, so the result is exactly the minimum over all points.

use crate::lane::{F64s, Lane, Vec3};
use crate::lane_dynamics::{self, DeadZoneFreeLanes};
use nalgebra::{Vector2, Vector3};
use serde::Serialize;
use swerve::Result;
use swerve::action::coupling::DeadZoneFree;
use swerve::action::dmp::{Dmp, DmpParams, Movement};
#[cfg(doc)]
use swerve::action::time_scaling::polyline_length;
use swerve::action::time_scaling::time_scaling;
use swerve::decision::regressor_chain::CouplingParameters;
use swerve::geometry::ellipse::Ellipse;

/// The DMP and kernel settings a sweep records in its metadata ([`dmp_settings`]): the DMP's
/// constants (serialized [`DmpParams`], flattened) and what the kernel does with them.
#[derive(Debug, Clone, Serialize)]
pub struct DmpSettings {
    /// How the DMP was made.
    pub demonstration: &'static str,
    /// Its constants.
    #[serde(flatten)]
    pub params: DmpParams,
    /// Its duration `T` (s).
    pub duration: f64,
    /// The coupling the rollouts use.
    pub coupling: &'static str,
    /// The temporal scaling the rollouts use.
    pub tau: &'static str,
    /// Start of every rollout (local frame, the P-plane).
    pub start: [f64; 2],
    /// Goal of every rollout.
    pub goal: [f64; 2],
    /// Centre of every section ellipse.
    pub ellipse_centre: [f64; 2],
}

impl DmpSettings {
    /// The settings of `dmp` in the sweep's kernel.
    pub fn of(dmp: &Dmp) -> Self {
        Self {
            demonstration: "minimum-jerk straight line (Dmp::straight_line)",
            params: *dmp.params(),
            duration: dmp.duration(),
            coupling: "DeadZoneFree (eq. 8) only, degenerate-heading fallback +y",
            tau: "2 sqrt(0.25 + lambda2^2) (Sec. IV-E)",
            start: [0.0, 0.0],
            goal: [1.0, 0.0],
            ellipse_centre: [0.5, 0.0],
        }
    }
}

/// The DMP settings a sweep records in its metadata, as JSON ([`DmpSettings`]; the keys
/// every recorded sweep has).
pub fn dmp_settings(dmp: &Dmp) -> serde_json::Value {
    serde_json::to_value(DmpSettings::of(dmp)).unwrap_or(serde_json::Value::Null)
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

/// Rollouts advanced together by [`SweepScene::rollouts`] (the width of its lanes).
pub const LANES: usize = 16;

/// The lanes of the sweep: [`LANES`] rollouts in lockstep.
type Lanes = F64s<LANES>;

const _: () = assert!(LANES <= u32::BITS as usize);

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

/// The traced points of every lane after one step: position and inside-outside value `F`.
#[derive(Debug, Clone, Copy)]
struct TraceRow {
    x: Lanes,
    y: Lanes,
    f: Lanes,
}

/// The work space of [`SweepScene::rollouts`]: the traces of the lanes, kept between calls so
/// that the storage is reused.
///
/// Row `g mod R` (`R` = steps + 1) holds every lane's point after `g` steps of the batch; a
/// rollout started after step `g0` occupies rows `g0..=g0 + n` of its lane's column (its
/// start point overwrites the last point of the rollout before it, which has ended), so no
/// live point is ever overwritten.
#[derive(Debug, Clone, Default)]
pub struct Workspace {
    rows: Vec<TraceRow>,
}

/// The eq. (8) terms of the lanes.
fn coupling_lanes(terms: &[DeadZoneFree; LANES]) -> DeadZoneFreeLanes<Lanes> {
    DeadZoneFreeLanes::new(terms).expect("LANES terms fit LANES lanes")
}

/// One sweep scene: the ellipse, the DMP's movement, the time-scaled number of steps for it
/// and the scaled forcing term of every step.
#[derive(Debug, Clone)]
pub struct SweepScene {
    ellipse: Ellipse,
    dmp: Dmp,
    movement: Movement,
    steps: usize,
    /// [`Dmp::forcing_at`] for every step, by component: it depends on time only, so it is
    /// shared by all rollouts of the scene (past the movement's own table it would be
    /// evaluated per step).
    forcing: [Vec<f64>; 3],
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
        let table: Vec<Vector3<f64>> = (0..steps).map(|n| dmp.forcing_at(&movement, n)).collect();
        let forcing = [0, 1, 2].map(|k| table.iter().map(|f| f[k]).collect());
        Ok(Self {
            ellipse,
            dmp: dmp.clone(),
            movement,
            steps,
            forcing,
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
        self.rollouts(
            std::slice::from_ref(params),
            &mut Workspace::default(),
            &mut out,
        )?;
        Ok(out[0])
    }

    /// The rollouts of `params` (`params[i]` into `out[i]`, as many as both have), each exactly
    /// [`SweepScene::rollout`]; `work` is the work space (reused across calls). Errors on
    /// invalid parameters (the outcomes are then incomplete).
    ///
    /// The rollouts run [`LANES`] at a time in lockstep, one per lane; a lane whose rollout
    /// ends (collision or last step) takes the next rollout at once.
    pub fn rollouts(
        &self,
        params: &[CouplingParameters],
        work: &mut Workspace,
        out: &mut [Outcome],
    ) -> Result<()> {
        let count = params.len().min(out.len());
        let (params, out) = (&params[..count], &mut out[..count]);
        if count == 0 {
            return Ok(());
        }
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: the processor has the feature.
                return unsafe { self.rollouts_avx512(params, work, out) };
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the processor has the feature.
                return unsafe { self.rollouts_avx2(params, work, out) };
            }
        }
        self.rollouts_in_lanes(params, work, out)
    }

    /// [`SweepScene::rollouts_in_lanes`] compiled for AVX-512 (the same operations on wider
    /// registers).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    unsafe fn rollouts_avx512(
        &self,
        params: &[CouplingParameters],
        work: &mut Workspace,
        out: &mut [Outcome],
    ) -> Result<()> {
        self.rollouts_in_lanes(params, work, out)
    }

    /// [`SweepScene::rollouts_in_lanes`] compiled for AVX2 (the same operations on wider
    /// registers).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn rollouts_avx2(
        &self,
        params: &[CouplingParameters],
        work: &mut Workspace,
        out: &mut [Outcome],
    ) -> Result<()> {
        self.rollouts_in_lanes(params, work, out)
    }

    /// The inside-outside function of the ellipse (eq. 10) in every lane: the arithmetic of
    /// [`Ellipse::inside_outside`] for this axis-aligned ellipse (rotation `cos = 1`,
    /// `sin = 0`), operation for operation.
    #[inline(always)]
    fn inside_outside(&self, x: Lanes, y: Lanes) -> Lanes {
        let (c, s) = (Lanes::splat(1.0), Lanes::splat(0.0));
        let dx = x - Lanes::splat(self.ellipse.center.x);
        let dy = y - Lanes::splat(self.ellipse.center.y);
        let u = (c * dx + s * dy) / Lanes::splat(self.ellipse.semi_axes.x);
        let v = (c * dy - s * dx) / Lanes::splat(self.ellipse.semi_axes.y);
        u * u + v * v
    }

    /// [`SweepScene::rollouts`] for `params.len() == out.len() > 0`.
    #[inline(always)]
    fn rollouts_in_lanes(
        &self,
        params: &[CouplingParameters],
        work: &mut Workspace,
        out: &mut [Outcome],
    ) -> Result<()> {
        let start = Vector2::zeros();
        let start_f = self.ellipse.inside_outside(&start);
        let steps = self.steps;
        if steps == 0 {
            // every rollout ends on the start
            for (params, out) in params.iter().zip(out) {
                sweep_term(params)?;
                *out = Outcome {
                    clearance: self.exact_minimum(start, [(start, start_f)].into_iter()),
                    collided: false,
                    convergence: (start - Vector2::new(1.0, 0.0)).norm(),
                    path_length: 0.0,
                };
            }
            return Ok(());
        }
        let ring = steps + 1;
        let rows = &mut work.rows;
        rows.clear();
        rows.resize(
            ring,
            TraceRow {
                x: Lanes::splat(start.x),
                y: Lanes::splat(start.y),
                f: Lanes::splat(start_f),
            },
        );
        // lane i runs rollout `job[i]` (if bit i of `busy`), started after `g0[i]` steps of
        // the batch; `g` steps done; the next rollout to end does after `end` steps
        let mut terms = [sweep_term(&params[0])?; LANES];
        let (mut job, mut g0) = ([0usize; LANES], [0usize; LANES]);
        let mut busy: u32 = 0;
        let mut next = 0;
        for i in 0..LANES.min(params.len()) {
            terms[i] = sweep_term(&params[i])?;
            job[i] = i;
            busy |= 1 << i;
            next += 1;
        }
        let mut coupling = coupling_lanes(&terms);
        let (mut y, mut z) = (Vec3::<Lanes>::zeros(), Vec3::<Lanes>::zeros());
        // per lane: the length of the path so far (`polyline_length`'s sum, in its order) and
        // the first point of smallest `F` (the seed of the exact minimum)
        let mut path = Lanes::splat(0.0);
        let mut seed = TraceRow {
            x: Lanes::splat(start.x),
            y: Lanes::splat(start.y),
            f: Lanes::splat(start_f),
        };
        let mut g = 0usize;
        let mut end = steps;
        let [fx, fy, fz] = &self.forcing;
        while busy != 0 {
            let mut n = [0usize; LANES];
            for (n, g0) in n.iter_mut().zip(&g0) {
                *n = (g - g0).min(steps - 1);
            }
            let f = Vec3::new(
                Lanes::from_fn(|i| fx[n[i]]),
                Lanes::from_fn(|i| fy[n[i]]),
                Lanes::from_fn(|i| fz[n[i]]),
            );
            let (x0, y0) = (y.x, y.y);
            lane_dynamics::step(&self.dmp, &self.movement, &mut y, &mut z, &f, &coupling);
            g += 1;
            let (dx, dy, dz) = (y.x - x0, y.y - y0, Lanes::splat(0.0));
            path = path + (dx * dx + dy * dy + dz * dz).sqrt();
            let values = self.inside_outside(y.x, y.y);
            let lower = values.less(seed.f);
            seed = TraceRow {
                x: Lanes::select(lower, y.x, seed.x),
                y: Lanes::select(lower, y.y, seed.y),
                f: Lanes::select(lower, values, seed.f),
            };
            let row = g % ring;
            rows[row] = TraceRow {
                x: y.x,
                y: y.y,
                f: values,
            };
            let hits = values.less_eq(Lanes::splat(1.0)).bitmask() as u32 & busy;
            if hits == 0 && g < end {
                continue;
            }
            // some rollouts end: record them and start the next ones in their lanes
            let mut lanes = hits;
            for (i, g0) in g0.iter().enumerate() {
                if busy & (1 << i) != 0 && g - g0 == steps {
                    lanes |= 1 << i;
                }
            }
            while lanes != 0 {
                let i = lanes.trailing_zeros() as usize;
                lanes &= lanes - 1;
                let p = Vector2::new(y.x.0[i], y.y.0[i]);
                let clearance = if hits & (1 << i) != 0 {
                    self.ellipse.signed_distance(&p).min(0.0)
                } else {
                    // rows g0..=g of the lane, in order
                    let first = g0[i] % ring;
                    let wrapped = (first + steps + 1).saturating_sub(ring);
                    let (head, tail) =
                        (&rows[first..first + steps + 1 - wrapped], &rows[..wrapped]);
                    let trace = head
                        .iter()
                        .chain(tail)
                        .map(|r| (Vector2::new(r.x.0[i], r.y.0[i]), r.f.0[i]));
                    self.exact_minimum(Vector2::new(seed.x.0[i], seed.y.0[i]), trace)
                };
                out[job[i]] = Outcome {
                    clearance,
                    collided: hits & (1 << i) != 0,
                    convergence: (p - Vector2::new(1.0, 0.0)).norm(),
                    path_length: path.0[i],
                };
                if let Some(p) = params.get(next) {
                    terms[i] = sweep_term(p)?;
                    job[i] = next;
                    next += 1;
                    for v in [&mut y.x, &mut y.y, &mut y.z, &mut z.x, &mut z.y, &mut z.z] {
                        v.0[i] = 0.0;
                    }
                    path.0[i] = 0.0;
                    (seed.x.0[i], seed.y.0[i], seed.f.0[i]) = (start.x, start.y, start_f);
                    let r = &mut rows[row];
                    (r.x.0[i], r.y.0[i], r.f.0[i]) = (start.x, start.y, start_f);
                } else {
                    busy &= !(1 << i);
                }
                g0[i] = g;
            }
            coupling = coupling_lanes(&terms);
            end = (0..LANES)
                .filter(|&i| busy & (1 << i) != 0)
                .map(|i| g0[i] + steps)
                .min()
                .unwrap_or(g);
        }
        Ok(())
    }

    /// The minimum exact distance over the traced points `(position, F(position))`, `seed`
    /// the first point of smallest `F`, evaluating it only where the bounds say it could be
    /// the minimum (module docs).
    fn exact_minimum(
        &self,
        seed: Vector2<f64>,
        trace: impl Iterator<Item = (Vector2<f64>, f64)>,
    ) -> f64 {
        let (a, b) = (self.ellipse.semi_axes.x, self.ellipse.semi_axes.y);
        let (a_min, a_max) = (a.min(b), a.max(b));
        let centre = self.ellipse.center;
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
            if f >= f_min
                || (p - centre).norm_squared() >= r2_min
                || best_tangent.0.dot(&(p - best_tangent.1)) >= best
                || last_tangent.0.dot(&(p - last_tangent.1)) >= best
            {
                continue;
            }
            let (foot, d) = self.ellipse.closest_point_and_signed_distance(&p);
            last_tangent = tangent(&p, foot, d);
            if d < best {
                best = d;
                best_tangent = last_tangent;
                (f_min, r2_min) = thresholds(best);
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The serialized settings are the ones the shipped model's sweep recorded, key for key.
    #[test]
    fn dmp_settings_are_those_the_shipped_sweep_recorded() {
        let model: serde_json::Value =
            serde_json::from_str(include_str!("../../swerve/models/regressor_chain.json")).unwrap();
        let recorded = &model["sweep"]["settings"]["dmp"];
        assert!(recorded.is_object(), "no recorded settings");
        let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
        assert_eq!(&dmp_settings(&dmp), recorded);
    }

    fn params(count: usize) -> Vec<CouplingParameters> {
        (0..count)
            .map(|i| CouplingParameters {
                alpha: 5.0 * 1.9f64.powi((i % 11) as i32),
                psi: 0.15 + 0.11 * (i % 7) as f64,
                kappa: 0.5 * 2.3f64.powi((i % 9) as i32),
            })
            .collect()
    }

    fn bits(out: &[Outcome]) -> Vec<[u64; 4]> {
        out.iter()
            .map(|o| {
                [
                    o.clearance.to_bits(),
                    u64::from(o.collided),
                    o.convergence.to_bits(),
                    o.path_length.to_bits(),
                ]
            })
            .collect()
    }

    #[test]
    fn every_instruction_set_computes_the_same_bits() {
        let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
        let scene = SweepScene::new(&dmp, (0.08, 0.17)).unwrap();
        let params = params(3 * LANES + 5);
        let run = |f: &dyn Fn(&mut Workspace, &mut [Outcome]) -> Result<()>| {
            let mut out = vec![Outcome::UNSET; params.len()];
            f(&mut Workspace::default(), &mut out).unwrap();
            bits(&out)
        };
        let portable = run(&|w, o| scene.rollouts_in_lanes(&params, w, o));
        assert_eq!(portable, run(&|w, o| scene.rollouts(&params, w, o)));
        let collided = portable.iter().filter(|o| o[1] == 1).count();
        assert!(collided > 0 && collided < params.len(), "{collided}");
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the processor has the feature.
                let avx2 = run(&|w, o| unsafe { scene.rollouts_avx2(&params, w, o) });
                assert_eq!(portable, avx2);
            }
            if std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: the processor has the feature.
                let avx512 = run(&|w, o| unsafe { scene.rollouts_avx512(&params, w, o) });
                assert_eq!(portable, avx512);
            }
        }
    }

    #[test]
    fn lanes_inside_outside_is_the_ellipse_s() {
        let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
        let scene = SweepScene::new(&dmp, (0.21, 0.06)).unwrap();
        let x = Lanes::from_fn(|i| 0.5 + 0.031 * i as f64 - 0.2);
        let y = Lanes::from_fn(|i| -0.1 + 0.017 * i as f64);
        let f = scene.inside_outside(x, y);
        for i in 0..LANES {
            let p = Vector2::new(x.get(i), y.get(i));
            assert_eq!(
                f.get(i).to_bits(),
                scene.ellipse().inside_outside(&p).to_bits()
            );
        }
    }
}
