//! The sweep's dynamics in lanes: eqs (1)-(2) of the DMP step and the dead-zone-free term of
//! eq (8), for [`Lane::WIDTH`] independent rollouts of one movement at once (lane `i` of every
//! vector is one rollout), written over [`Lane`] so that the compiler turns them into vector
//! instructions.
//!
//! They are the runtime's equations ([`swerve::action::dmp::Dmp::step`],
//! [`swerve::action::coupling::DeadZoneFree`]), operation for operation, with its constants
//! ([`MIN_SPEED`], [`PARALLEL_TOLERANCE`], [`MIN_FORCE`]) and its degenerate-heading rule,
//! except for `exp` and `atan`: the standard library's cannot be evaluated in lanes, so the
//! lanes use [`crate::lane::exp`] and [`crate::lane::atan`] (within 1 ulp of them). The
//! runtime keeps the standard library's, the fastest scalar ones (the control loop is
//! latency-bound). A rollout is therefore the runtime's to rounding, not bit for bit: the
//! tests compare them on rollouts that reach the goal (the ones the training keeps); one that
//! circles the obstacle without arriving amplifies a 1-ulp difference (micrometres after a
//! few hundred steps).

use nalgebra::Vector3;
use swerve::action::coupling::{DeadZoneFree, MIN_FORCE, MIN_SPEED, PARALLEL_TOLERANCE};
use swerve::action::dmp::{Dmp, Movement};

use crate::lane::{self, Lane, Mask, Vec3};

/// Eq (8) for [`Lane::WIDTH`] dead-zone-free terms, one per lane.
#[derive(Debug, Clone, Copy)]
pub struct DeadZoneFreeLanes<L: Lane> {
    obstacle: Vec3<L>,
    alpha: L,
    inv_psi_sq: L,
    kappa: L,
    preferred: Vec3<L>,
    has_preferred: L::Mask,
}

impl<L: Lane> DeadZoneFreeLanes<L> {
    /// Lane `i` evaluates `terms[i]` (with its guidance direction as the tie-breaker); lanes
    /// past the end of `terms` repeat its last term. `None` if `terms` is empty or longer than
    /// the lanes.
    pub fn new(terms: &[DeadZoneFree]) -> Option<Self> {
        if terms.is_empty() || terms.len() > L::WIDTH {
            return None;
        }
        let term = |i: usize| &terms[i.min(terms.len() - 1)];
        let gather = |f: &dyn Fn(&DeadZoneFree) -> f64| L::from_fn(|i| f(term(i)));
        let gather3 = |f: &dyn Fn(&DeadZoneFree) -> Vector3<f64>| {
            Vec3::new(
                gather(&|t| f(t).x),
                gather(&|t| f(t).y),
                gather(&|t| f(t).z),
            )
        };
        let preferred = |t: &DeadZoneFree| t.guidance_direction().copied().unwrap_or_default();
        let has = gather(&|t| f64::from(u8::from(t.guidance_direction().is_some())));
        Some(Self {
            obstacle: gather3(&|t| *t.obstacle()),
            alpha: gather(&|t| t.alpha()),
            // as the runtime computes it
            inv_psi_sq: gather(&|t| 1.0 / (t.psi() * t.psi())),
            kappa: gather(&|t| t.kappa()),
            preferred: gather3(&preferred),
            has_preferred: has.greater(L::splat(0.0)),
        })
    }

    /// Eq (8) in every lane: `R ydot alpha exp(-(theta^2 / psi^2 + kappa d^2))` (see
    /// [`DeadZoneFree`]), zero where `|ydot| < MIN_SPEED`, the fallback turn where the heading
    /// is degenerate, zero below [`MIN_FORCE`].
    #[inline(always)]
    pub fn acceleration(&self, y: &Vec3<L>, ydot: &Vec3<L>) -> Vec3<L> {
        let speed_sq = ydot.norm_squared();
        let moving = !speed_sq.less(L::splat(MIN_SPEED * MIN_SPEED));
        if !moving.any() {
            return Vec3::zeros();
        }
        let a = self.obstacle - *y;
        let d_sq = a.norm_squared();
        let (theta, r, r_norm) = angle_between(&a, ydot);
        let regular = (r_norm * r_norm)
            .greater(L::splat(PARALLEL_TOLERANCE * PARALLEL_TOLERANCE) * d_sq * speed_sq);
        let mut turn = rotate_quarter_turn(&r, r_norm, ydot);
        if !regular.all() {
            let fallback = fallback_turn(ydot, &self.preferred, self.has_preferred);
            turn = Vec3::select(regular, &turn, &fallback);
        }
        let gain = self.alpha * lane::exp(-(theta * theta * self.inv_psi_sq + self.kappa * d_sq));
        let c = turn.scale(gain);
        Vec3::select(moving & !is_tiny(&c), &c, &Vec3::zeros())
    }
}

/// One step of eqs (1)-(2) in every lane, as [`Dmp::step`]: with the scaled forcing term `f`
/// of the step and the coupling `coupling` evaluated on the physical velocity `ydot = z / tau`,
/// `zdot = (alpha_z (beta_z (g - y) - z) + f + C) / tau`, `z += zdot dt`, `y += z dt / tau`.
#[inline(always)]
pub fn step<L: Lane>(
    dmp: &Dmp,
    movement: &Movement,
    y: &mut Vec3<L>,
    z: &mut Vec3<L>,
    f: &Vec3<L>,
    coupling: &DeadZoneFreeLanes<L>,
) {
    let p = dmp.params();
    // as the runtime's movement holds them
    let inv_tau = L::splat(1.0 / movement.tau());
    let position_rate = L::splat(p.dt / movement.tau());
    let ydot = z.scale(inv_tau); // eq 2
    let c = coupling.acceleration(y, &ydot);
    let spring = (Vec3::splat(movement.goal()) - *y).scale(L::splat(p.beta_z)) - *z;
    let zdot = (spring.scale(L::splat(p.alpha_z)) + *f + c).scale(inv_tau); // eq 1
    *z = *z + zdot.scale(L::splat(p.dt));
    *y = *y + z.scale(position_rate); // eq 2
}

/// The angle between `a` and `b` in `[0, pi]` as `atan2(|a x b|, a . b)`, with the cross
/// product `a x b` and its norm.
#[inline(always)]
fn angle_between<L: Lane>(a: &Vec3<L>, b: &Vec3<L>) -> (L, Vec3<L>, L) {
    let cross = a.cross(b);
    let norm = cross.norm();
    (atan2_upper(norm, a.dot(b)), cross, norm)
}

/// `atan2(s, c)` for `s >= 0`, in `[0, pi]`, from [`lane::atan`] of a ratio in `[0, 1]`;
/// `(0, 0)` gives 0. Branch-free (the octant is selected per lane).
#[inline(always)]
fn atan2_upper<L: Lane>(s: L, c: L) -> L {
    use std::f64::consts::{FRAC_PI_2, PI};
    let abs_c = c.abs();
    let steep = !s.less_eq(abs_c);
    let base = lane::atan(L::select(steep, abs_c, s) / L::select(steep, s, abs_c));
    // |c| >= s: base from the c axis (0 for (0, 0)); s > |c|: from the s axis
    let flat = L::select(
        c.greater(L::splat(0.0)),
        base,
        L::select(
            abs_c.equal(L::splat(0.0)),
            L::splat(0.0),
            L::splat(PI) - base,
        ),
    );
    let steep_angle = L::select(
        c.greater_eq(L::splat(0.0)),
        L::splat(FRAC_PI_2) - base,
        L::splat(FRAC_PI_2) + base,
    );
    L::select(steep, steep_angle, flat)
}

/// `unit(axis) x ydot`, computed as `(axis x ydot) (1 / axis_norm)`.
#[inline(always)]
fn rotate_quarter_turn<L: Lane>(axis: &Vec3<L>, axis_norm: L, ydot: &Vec3<L>) -> Vec3<L> {
    axis.cross(ydot).scale(L::splat(1.0) / axis_norm)
}

/// The runtime's turn of a degenerate heading: `ydot` rotated by `pi/2` towards the first of
/// `preferred` (where `has_preferred`), local `+z`, local `+y` that is not parallel to it.
#[inline(always)]
fn fallback_turn<L: Lane>(ydot: &Vec3<L>, preferred: &Vec3<L>, has_preferred: L::Mask) -> Vec3<L> {
    let speed = ydot.norm();
    let (up_valid, up) = turn_towards(ydot, speed, &Vec3::splat(&Vector3::z()));
    let mut turn = up;
    if !up_valid.all() {
        let (side_valid, side) = turn_towards(ydot, speed, &Vec3::splat(&Vector3::y()));
        turn = Vec3::select(
            up_valid,
            &turn,
            &Vec3::select(side_valid, &side, &Vec3::zeros()),
        );
    }
    if has_preferred.any() {
        let (valid, towards) = turn_towards(ydot, speed, preferred);
        turn = Vec3::select(has_preferred & valid, &towards, &turn);
    }
    turn
}

/// The turn of `ydot` (of norm `speed`) towards `c`, and where it is defined.
#[inline(always)]
fn turn_towards<L: Lane>(ydot: &Vec3<L>, speed: L, c: &Vec3<L>) -> (L::Mask, Vec3<L>) {
    let axis = ydot.cross(c);
    let axis_norm = axis.norm();
    let valid = axis_norm.greater(L::splat(PARALLEL_TOLERANCE) * speed * c.norm());
    (valid, rotate_quarter_turn(&axis, axis_norm, ydot))
}

/// Whether every component of `c` is below [`MIN_FORCE`] in magnitude.
#[inline(always)]
fn is_tiny<L: Lane>(c: &Vec3<L>) -> L::Mask {
    let below = |v: L| v.abs().less(L::splat(MIN_FORCE));
    below(c.x) & below(c.y) & below(c.z)
}
