//! Scenario generators of the experiments on novel scenarios (Sec. V-C).
//!
//! The paper's protocol, for a start-goal baseline of length `L` along the local x axis
//! (start at the origin, goal at `(L, 0, 0)`): one axis-aligned ellipsoid with semi-axes
//! uniform in `[0.025, 0.25]` m, `lambda_1` at most `(L - 0.1) / 2` (0.20 m for the 0.5 m
//! baseline, as the paper limits it, and 0.25 m for the longer ones), centred with 5 cm
//! between the ellipsoid and the start and goal along x (`x_c - lambda_1 >= 0.05`,
//! `x_c + lambda_1 <= L - 0.05`) and `y_c, z_c` uniform in `[-0.4, 0.4]` m. A scenario whose
//! start or goal lies inside an obstacle is drawn again.
//!
//! Beyond the paper: [`Variant::Rotated`] turns each ellipsoid by a uniformly random rotation
//! (the x margin then applies to its rotated half-width along x), and
//! [`Variant::Multi`] puts 2 to 5 such axis-aligned obstacles in a scene (Fig. 8b).
//!
//! Scenario `index` of a seed is drawn from its own stream
//! (`ChaCha8Rng::seed_from_u64(seed)`, stream `index`), so a scenario does not depend on the
//! others, on the order they are made in, or on the number of threads.

use nalgebra::{Matrix3, UnitQuaternion, Vector3, Vector4};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve::planner::min_signed_distance;

use crate::error::{Error, Result};

/// Range of every semi-axis (m), Sec. V-C.
pub const SEMI_AXIS_RANGE: (f64, f64) = (0.025, 0.25);
/// Margin along x between the obstacle and the start and goal (m).
pub const X_MARGIN: f64 = 0.05;
/// Range of the centre's y and z (m).
pub const LATERAL_RANGE: (f64, f64) = (-0.4, 0.4);
/// Number of obstacles of a [`Variant::Multi`] scene.
pub const MULTI_OBSTACLES: (usize, usize) = (2, 5);
/// Draws allowed before a scenario is given up (an impossible setting, not bad luck).
const MAX_DRAWS: usize = 10_000;

/// A scenario is kept only if its straight path passes closer than this to an obstacle (m).
pub const REQUIRED_CLEARANCE: f64 = 0.15;

/// The minimum signed distance from the straight path `start -> goal` to `e` (dense samples
/// of the segment, exact distance at each).
pub fn straight_path_clearance(start: &Vector3<f64>, goal: &Vector3<f64>, e: &Ellipsoid) -> f64 {
    let samples: Vec<Vector3<f64>> = (0..=400)
        .map(|i| start + (goal - start) * (i as f64 / 400.0))
        .collect();
    min_signed_distance(&samples, e)
}

/// Which kind of scenario.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Variant {
    /// The paper's: one axis-aligned ellipsoid.
    Paper,
    /// One ellipsoid with a uniformly random orientation.
    Rotated,
    /// 2 to 5 axis-aligned ellipsoids.
    Multi,
}

impl Variant {
    /// A short name for files and tables.
    pub fn name(self) -> &'static str {
        match self {
            Variant::Paper => "paper",
            Variant::Rotated => "rotated",
            Variant::Multi => "multi",
        }
    }
}

/// One novel scenario: start, goal and the unified system-obstacle ellipsoids.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// The start (the origin).
    pub start: Vector3<f64>,
    /// The goal `(L, 0, 0)`.
    pub goal: Vector3<f64>,
    /// The obstacles.
    pub obstacles: Vec<Ellipsoid>,
    /// How many draws were rejected (start or goal inside an obstacle) before this one.
    pub rejected: usize,
}

/// Largest `lambda_1` on a baseline of length `L`: `min(0.25, (L - 0.1) / 2)`, so that the
/// obstacle fits between the two 5 cm margins.
pub fn max_lambda1(baseline: f64) -> f64 {
    SEMI_AXIS_RANGE.1.min((baseline - 2.0 * X_MARGIN) / 2.0)
}

/// Scenario `index` of `seed` on a baseline of length `baseline` (see the module docs).
///
/// Errors: a baseline too short to hold the smallest obstacle between the margins, or not
/// finite.
pub fn scenario(variant: Variant, baseline: f64, seed: u64, index: u64) -> Result<Scenario> {
    if !(baseline.is_finite() && max_lambda1(baseline) >= SEMI_AXIS_RANGE.0) {
        return Err(Error::Experiment(format!(
            "baseline {baseline} m cannot hold a {} m semi-axis between {X_MARGIN} m margins",
            SEMI_AXIS_RANGE.0
        )));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index);
    let start = Vector3::zeros();
    let goal = Vector3::new(baseline, 0.0, 0.0);
    for rejected in 0..MAX_DRAWS {
        let count = match variant {
            Variant::Multi => rng.random_range(MULTI_OBSTACLES.0..=MULTI_OBSTACLES.1),
            _ => 1,
        };
        let obstacles = (0..count)
            .map(|_| draw_obstacle(&mut rng, variant, baseline))
            .collect::<Result<Vec<_>>>()?;
        let clear = obstacles
            .iter()
            .all(|e| e.inside_outside(&start) > 1.0 && e.inside_outside(&goal) > 1.0);
        let needs_modulation = obstacles
            .iter()
            .any(|e| straight_path_clearance(&start, &goal, e) < REQUIRED_CLEARANCE);
        if clear && needs_modulation {
            return Ok(Scenario {
                start,
                goal,
                obstacles,
                rejected,
            });
        }
    }
    Err(Error::Experiment(format!(
        "no {} scenario {index} with start and goal outside the obstacles and a straight path \
         within {REQUIRED_CLEARANCE} m of one in {MAX_DRAWS} draws",
        variant.name()
    )))
}

/// One obstacle of the protocol.
fn draw_obstacle(rng: &mut ChaCha8Rng, variant: Variant, baseline: f64) -> Result<Ellipsoid> {
    let (lo, hi) = SEMI_AXIS_RANGE;
    let rotation = match variant {
        Variant::Rotated => uniform_rotation(rng),
        _ => Matrix3::identity(),
    };
    let semi_axes = match variant {
        // lambda_1 is the extent along x only for an axis-aligned ellipsoid; a rotated one
        // is drawn whole and its x half-width checked below.
        Variant::Rotated => loop {
            let s = Vector3::new(
                rng.random_range(lo..=hi),
                rng.random_range(lo..=hi),
                rng.random_range(lo..=hi),
            );
            let probe = Ellipsoid::new(Vector3::zeros(), s, rotation)?;
            if probe.half_width(&Vector3::x()) <= max_lambda1(baseline) {
                break s;
            }
        },
        _ => Vector3::new(
            rng.random_range(lo..=max_lambda1(baseline)),
            rng.random_range(lo..=hi),
            rng.random_range(lo..=hi),
        ),
    };
    let probe = Ellipsoid::new(Vector3::zeros(), semi_axes, rotation)?;
    let half_x = probe.half_width(&Vector3::x());
    let x = rng.random_range(X_MARGIN + half_x..=baseline - X_MARGIN - half_x);
    let (ylo, yhi) = LATERAL_RANGE;
    let y = rng.random_range(ylo..=yhi);
    let z = rng.random_range(ylo..=yhi);
    Ok(Ellipsoid::new(Vector3::new(x, y, z), semi_axes, rotation)?)
}

/// A rotation uniform on SO(3): a normalised 4-D Gaussian quaternion.
fn uniform_rotation(rng: &mut ChaCha8Rng) -> Matrix3<f64> {
    loop {
        // Box-Muller pairs: two uniforms give two independent standard normals.
        let mut g = [0.0; 4];
        for pair in g.chunks_mut(2) {
            let u1: f64 = rng.random_range(f64::EPSILON..1.0);
            let u2: f64 = rng.random_range(0.0..1.0);
            let r = (-2.0 * u1.ln()).sqrt();
            let phi = std::f64::consts::TAU * u2;
            pair[0] = r * phi.cos();
            pair[1] = r * phi.sin();
        }
        let q = Vector4::from(g);
        if q.norm() > 1e-6 {
            let q = nalgebra::Quaternion::from_vector(q);
            return UnitQuaternion::from_quaternion(q)
                .to_rotation_matrix()
                .into_inner();
        }
    }
}
