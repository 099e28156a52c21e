//! Crowded scenes for the planner's cost in the number of obstacles (beyond the paper, whose
//! scenes hold one to five obstacles; issue 13's hostile reading planned 1,000 random
//! spheres).
//!
//! - [`random_spheres`]: `count` spheres with radii uniform in [`CROWD_RADIUS`], centres uniform
//!   in the [`CROWD_BOX`] (3 x 2 x 2 m), and a 1.5 m motion along the box's length through
//!   its middle; a sphere that would leave the start or the goal less than `Delta` of room is
//!   drawn again (the start or the goal inside an obstacle is refused by the planner, and no
//!   motion keeps `Delta` from an obstacle at its goal).
//! - [`with_far_spheres`]: a request with `count` more spheres added at least [`FAR`] from its
//!   straight start-goal segment: obstacles that cost a plan nothing but their culling.
//!
//! Each scene is drawn from its own seed (`ChaCha8Rng::seed_from_u64(seed)`).

use nalgebra::Vector3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve::planner::PlanRequest;

use crate::error::Result;

/// The box of a crowd (m): `[0, 3] x [0, 2] x [0, 2]`.
pub const CROWD_BOX: [f64; 3] = [3.0, 2.0, 2.0];
/// Range of a crowd's radii (m).
pub const CROWD_RADIUS: (f64, f64) = (0.02, 0.06);
/// The requested clearance of a crowd's plan (m).
pub const CROWD_CLEARANCE: f64 = 0.05;
/// How far (m) the spheres of [`with_far_spheres`] stay at least from the start-goal segment.
pub const FAR: f64 = 1.0;

/// `count` random spheres in the [`CROWD_BOX`] and a motion from `(0.75, 1, 1)` to
/// `(2.25, 1, 1)` past them (see the module docs).
pub fn random_spheres(count: usize, seed: u64) -> Result<PlanRequest> {
    let start = Vector3::new(0.75, 1.0, 1.0);
    let goal = Vector3::new(2.25, 1.0, 1.0);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut obstacles = Vec::with_capacity(count);
    while obstacles.len() < count {
        let centre = Vector3::from_fn(|i, _| rng.random_range(0.0..CROWD_BOX[i]));
        let radius = rng.random_range(CROWD_RADIUS.0..=CROWD_RADIUS.1);
        let room = radius + CROWD_CLEARANCE;
        if (centre - start).norm() > room && (centre - goal).norm() > room {
            obstacles.push(Ellipsoid::sphere(centre, radius)?);
        }
    }
    Ok(PlanRequest {
        start,
        goal,
        requested_clearance: CROWD_CLEARANCE,
        obstacles,
        table: None,
        workspace: None,
    })
}

/// `request` with `count` spheres of radius 0.05 m added, their centres uniform in the box
/// 4 m round the start-goal segment's middle and at least [`FAR`] plus the radius from the
/// segment.
pub fn with_far_spheres(request: &PlanRequest, count: usize, seed: u64) -> Result<PlanRequest> {
    const RADIUS: f64 = 0.05;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let middle = (request.start + request.goal) / 2.0;
    let mut far = request.clone();
    let mut added = 0;
    while added < count {
        let centre = middle + Vector3::from_fn(|_, _| rng.random_range(-2.0..2.0));
        if segment_distance(&request.start, &request.goal, &centre) >= FAR + RADIUS {
            far.obstacles.push(Ellipsoid::sphere(centre, RADIUS)?);
            added += 1;
        }
    }
    Ok(far)
}

/// The distance from `p` to the segment `a`-`b`.
fn segment_distance(a: &Vector3<f64>, b: &Vector3<f64>, p: &Vector3<f64>) -> f64 {
    let ab = b - a;
    let t = match ab.norm_squared() {
        l if l > 0.0 => ((p - a).dot(&ab) / l).clamp(0.0, 1.0),
        _ => 0.0,
    };
    (a + ab * t - p).norm()
}
