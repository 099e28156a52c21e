//! Route selection via heuristic cost rings (Sec. IV-D, eq. 12, Fig. 6).
//!
//! Each obstacle (the unified system-obstacle ellipsoid, in the local frame of the DMP) is
//! projected orthographically onto the plane across the pre-planned heading where the path
//! passes it ([`Passing`]; the paper's local YZ plane on a straight line). For `M` directions
//! `omega_j = 2 pi j / M` (`u_j = cos omega_j a_0 + sin omega_j a_1` with the passing's basis
//! `a_0, a_1`: on a straight line `(0, cos omega_j, sin omega_j)`, `omega = 0` along local +y,
//! `pi / 2` along local +z, "up"), the *detour point* lies on the ray from the path along
//! `u_j`, beyond the projection's support in that direction by the requested clearance
//! `Delta`: `p_j = q + (h(u_j) + Delta) u_j`, with `h(u) = max_p u . (p - q)` the support
//! value of the obstacle seen from `q`, the passing's point on the path (on a straight line
//! `q = c_x x`, the centre's position along the baseline). It is the point the avoidance
//! passes when it acts in the plane of the heading and `u_j` (see [`crate::planner`]). The
//! cost of a direction is eq. (12):
//!
//! `eta(omega) = eta_table(omega) + eta_length(omega) + eta_limits(omega)`, with
//! - `eta_table = 1` if the detour point lies below the table top (less than `margin` above
//!   the table plane; the polyline through it then dips into the table, since the start and
//!   the goal are above it), else 0; the check allows for the path swinging past its
//!   detour point by [`OVERSHOOT`] of the clearance;
//! - `eta_length in [0, 1]`: the length of the polyline `previous -> p_j -> goal`, min-max
//!   normalised over the ring (0 when all directions are equally long);
//! - `eta_limits = 1` if the detour point (with the same allowance) lies outside the
//!   workspace, else 0.
//!
//! `omega_d = argmin eta`. Ties (e.g. a sphere on the baseline with nothing else around) are
//! broken deterministically towards "up" (the direction closest to local +z), the same
//! preference as the dead-zone-free term's fallback turn.
//!
//! Several obstacles are decided in order along the path (Fig. 4b): the polyline of the
//! i-th decision starts at the (i-1)-th chosen detour point.

use nalgebra::{Isometry3, Point3, Vector3};
use serde::{Deserialize, Serialize};

use super::passing::Passing;
use crate::error::{Error, Result, ensure_finite};
use crate::geometry::ellipsoid::Ellipsoid;

/// How far past its detour point (as a fraction of the clearance) a path is assumed to swing
/// when the table and the workspace are checked: the avoidance term keeps the clearance only
/// approximately, and overshoots it more often than not.
pub const OVERSHOOT: f64 = 0.5;

/// The default number of directions on a ring.
pub const DEFAULT_DIRECTIONS: usize = 72;

/// A table top, in Hessian normal form like the perception's table plane (`normal . p +
/// offset = 0` on the surface, the normal pointing up, away from the table): the half-space
/// `normal . p + offset >= margin` is free.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TableConstraint {
    /// Unit normal pointing away from the table, into free space.
    pub normal: Vector3<f64>,
    /// Plane offset: the table surface is `normal . p + offset = 0`.
    pub offset: f64,
    /// The end-effector's reference point must stay at least this far above the surface
    /// (its half-height along the normal; 0 for a point).
    pub margin: f64,
}

impl TableConstraint {
    /// A validated table constraint (the normal is normalised).
    pub fn new(normal: Vector3<f64>, offset: f64, margin: f64) -> Result<Self> {
        ensure_finite("table normal", normal.as_slice())?;
        ensure_finite("table offset and margin", &[offset, margin])?;
        let n = normal.norm();
        if n < 1e-12 {
            return Err(Error::invalid("table normal", "must be non-zero"));
        }
        if margin < 0.0 {
            return Err(Error::invalid(
                "table margin",
                format!("must be >= 0, got {margin}"),
            ));
        }
        Ok(Self {
            normal: normal / n,
            offset: offset / n,
            margin,
        })
    }

    /// Signed height of `p` above the table surface.
    pub fn height(&self, p: &Vector3<f64>) -> f64 {
        self.normal.dot(p) + self.offset
    }

    /// Whether `p` is too low: below the surface plus the margin.
    pub fn violated_by(&self, p: &Vector3<f64>) -> bool {
        self.height(p) < self.margin
    }
}

/// The robot's reachable workspace.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Workspace {
    /// An axis-aligned box `[min, max]`.
    Box {
        /// Lower corner.
        min: Vector3<f64>,
        /// Upper corner.
        max: Vector3<f64>,
    },
    /// A reach sphere.
    Sphere {
        /// Centre (e.g. the robot's shoulder).
        center: Vector3<f64>,
        /// Reach.
        radius: f64,
    },
}

impl Workspace {
    /// Checks the workspace's values.
    pub fn validate(&self) -> Result<()> {
        match self {
            Workspace::Box { min, max } => {
                ensure_finite("workspace min", min.as_slice())?;
                ensure_finite("workspace max", max.as_slice())?;
                if (0..3).any(|i| min[i] >= max[i]) {
                    return Err(Error::invalid(
                        "workspace",
                        "box min must be below max on every axis",
                    ));
                }
            }
            Workspace::Sphere { center, radius } => {
                ensure_finite("workspace center", center.as_slice())?;
                if !(radius.is_finite() && *radius > 0.0) {
                    return Err(Error::invalid(
                        "workspace radius",
                        format!("must be positive, got {radius}"),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Whether `p` is inside.
    pub fn contains(&self, p: &Vector3<f64>) -> bool {
        match self {
            Workspace::Box { min, max } => (0..3).all(|i| p[i] >= min[i] && p[i] <= max[i]),
            Workspace::Sphere { center, radius } => (p - center).norm() <= *radius,
        }
    }
}

/// The cost of one direction of a ring.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RingCost {
    /// The unit direction `u(omega)` (local frame).
    pub direction: Vector3<f64>,
    /// `omega`, radians, from local +y towards local +z.
    pub omega: f64,
    /// The detour point (local frame).
    pub detour: Vector3<f64>,
    /// `eta_table` (0 or 1).
    pub table: f64,
    /// `eta_length` in [0, 1].
    pub length: f64,
    /// `eta_limits` (0 or 1).
    pub limits: f64,
}

impl RingCost {
    /// `eta(omega)`, eq. (12).
    pub fn total(&self) -> f64 {
        self.table + self.length + self.limits
    }
}

/// The route chosen for one obstacle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct RouteDecision {
    /// `omega_d`.
    pub omega: f64,
    /// The unit direction `u(omega_d)` in the local frame (across the path's heading).
    pub direction: Vector3<f64>,
    /// The chosen detour point (support point + clearance, local frame).
    pub detour: Vector3<f64>,
    /// The whole ring, for plots and reports (left out of serialized plans: 72 entries an
    /// obstacle).
    #[serde(skip_serializing, default)]
    pub ring: Vec<RingCost>,
}

impl RouteDecision {
    /// Takes the ring's direction nearest `omega` instead of the ring's choice (the ring
    /// stays as it was computed).
    pub fn take(&mut self, omega: f64) {
        let Some(c) = self.ring.iter().min_by(|a, b| {
            angular_distance(a.omega, omega).total_cmp(&angular_distance(b.omega, omega))
        }) else {
            return;
        };
        self.omega = c.omega;
        self.direction = c.direction;
        self.detour = c.detour;
    }

    /// Whether every direction of the ring violated a hard constraint (table or workspace):
    /// the chosen route is then only the least bad.
    pub fn constrained_everywhere(&self) -> bool {
        self.ring.iter().all(|c| c.table + c.limits > 0.0)
    }
}

/// Route selection by cost rings. The obstacles and the goal are given in the local frame of
/// the DMP (start at the origin, goal on +x); the table and the workspace stay in the world
/// frame, where the user gave them, and `local_to_world` maps detour points there.
#[derive(Debug, Clone)]
pub struct CostRings {
    /// Number of directions `M`.
    pub directions: usize,
    /// The table (world frame).
    pub table: Option<TableConstraint>,
    /// The workspace (world frame).
    pub workspace: Option<Workspace>,
    /// The local frame's pose in the world.
    pub local_to_world: Isometry3<f64>,
}

impl Default for CostRings {
    fn default() -> Self {
        Self {
            directions: DEFAULT_DIRECTIONS,
            table: None,
            workspace: None,
            local_to_world: Isometry3::identity(),
        }
    }
}

impl CostRings {
    /// Decides the route round each obstacle, in order of their centres along local x
    /// (Fig. 4b), on the baseline (the paper's straight line). Returns the decisions in the
    /// order of `obstacles` (not sorted).
    ///
    /// `from` is where the system is (the start, the origin of the local frame, when
    /// planning; the current position when re-deciding online), `goal` the goal, both in the
    /// local frame, and `clearance` the requested `Delta`.
    pub fn decide(
        &self,
        obstacles: &[Ellipsoid],
        from: &Vector3<f64>,
        goal: &Vector3<f64>,
        clearance: f64,
    ) -> Result<Vec<RouteDecision>> {
        let passings: Vec<Passing> = obstacles
            .iter()
            .map(|e| Passing::baseline(&e.center))
            .collect();
        self.decide_along(obstacles, &passings, from, goal, clearance)
    }

    /// As [`CostRings::decide`], each obstacle's ring across the path where it passes it
    /// (`passings[i]` for `obstacles[i]`), in order along the path.
    pub fn decide_along(
        &self,
        obstacles: &[Ellipsoid],
        passings: &[Passing],
        from: &Vector3<f64>,
        goal: &Vector3<f64>,
        clearance: f64,
    ) -> Result<Vec<RouteDecision>> {
        if self.directions < 3 {
            return Err(Error::invalid(
                "cost ring directions",
                format!("need at least 3, got {}", self.directions),
            ));
        }
        if passings.len() != obstacles.len() {
            return Err(Error::invalid(
                "cost ring passings",
                format!(
                    "{} passings for {} obstacles",
                    passings.len(),
                    obstacles.len()
                ),
            ));
        }
        ensure_finite("goal", goal.as_slice())?;
        ensure_finite("from", from.as_slice())?;
        if !(clearance.is_finite() && clearance >= 0.0) {
            return Err(Error::invalid(
                "clearance",
                format!("must be >= 0, got {clearance}"),
            ));
        }
        let mut order: Vec<usize> = (0..obstacles.len()).collect();
        order.sort_by(|&a, &b| passings[a].order(&passings[b]).then(a.cmp(&b)));
        let mut decisions: Vec<Option<RouteDecision>> = vec![None; obstacles.len()];
        let mut previous = *from;
        for i in order {
            let d = self.decide_one(&obstacles[i], &passings[i], &previous, goal, clearance);
            previous = d.detour;
            decisions[i] = Some(d);
        }
        Ok(decisions.into_iter().flatten().collect())
    }

    /// One ring: the obstacle `e`, the polyline from `from` through the detour to `goal`.
    fn decide_one(
        &self,
        e: &Ellipsoid,
        passing: &Passing,
        from: &Vector3<f64>,
        goal: &Vector3<f64>,
        clearance: f64,
    ) -> RouteDecision {
        let m = self.directions;
        let mut ring: Vec<RingCost> = (0..m)
            .map(|j| {
                let omega = std::f64::consts::TAU * j as f64 / m as f64;
                let u = passing.direction(omega);
                // The support value along u, from the path, plus the clearance: the path the
                // avoidance makes in the plane of the heading and u passes there.
                let reach_along_u = ((e.support(&u) - passing.point).dot(&u) + clearance).max(0.0);
                let detour = passing.point + reach_along_u * u;
                // The path may swing past its detour point: the constraints are checked at
                // the detour point pushed out by OVERSHOOT of the clearance.
                let reach = self.local_to_world * Point3::from(detour + OVERSHOOT * clearance * u);
                let table = match &self.table {
                    Some(t) if t.violated_by(&reach.coords) => 1.0,
                    _ => 0.0,
                };
                let limits = match &self.workspace {
                    Some(w) if !w.contains(&reach.coords) => 1.0,
                    _ => 0.0,
                };
                let length = (detour - from).norm() + (goal - detour).norm();
                RingCost {
                    direction: u,
                    omega,
                    detour,
                    table,
                    length,
                    limits,
                }
            })
            .collect();
        let (lo, hi) = ring
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), c| {
                (lo.min(c.length), hi.max(c.length))
            });
        let span = hi - lo;
        for c in &mut ring {
            c.length = if span > 1e-12 {
                (c.length - lo) / span
            } else {
                0.0
            };
        }
        let angular_distance_to_up = |omega| angular_distance(omega, std::f64::consts::FRAC_PI_2);
        let best = (0..m)
            .min_by(|&a, &b| {
                let (ca, cb) = (ring[a].total(), ring[b].total());
                if (ca - cb).abs() <= 1e-9 {
                    angular_distance_to_up(ring[a].omega)
                        .total_cmp(&angular_distance_to_up(ring[b].omega))
                } else {
                    ca.total_cmp(&cb)
                }
            })
            .unwrap_or(0);
        RouteDecision {
            omega: ring[best].omega,
            direction: ring[best].direction,
            detour: ring[best].detour,
            ring,
        }
    }
}

/// The unit direction `u(omega) = (0, cos omega, sin omega)` of the ring (local frame).
pub fn ring_direction(omega: f64) -> Vector3<f64> {
    Vector3::new(0.0, omega.cos(), omega.sin())
}

/// The angle (rad, in `[0, pi]`) between two ring directions `a` and `b`.
pub fn angular_distance(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(std::f64::consts::TAU);
    d.min(std::f64::consts::TAU - d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn sphere(c: [f64; 3], r: f64) -> Ellipsoid {
        Ellipsoid::sphere(Vector3::from(c), r).unwrap()
    }

    #[test]
    fn free_sphere_on_the_baseline_goes_over() {
        let rings = CostRings::default();
        let d = rings
            .decide(
                &[sphere([0.5, 0.0, 0.0], 0.1)],
                &Vector3::zeros(),
                &Vector3::new(1.0, 0.0, 0.0),
                0.15,
            )
            .unwrap();
        assert!((d[0].omega - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!((d[0].detour - Vector3::new(0.5, 0.0, 0.25)).norm() < 1e-12);
        assert_eq!(d[0].ring.len(), DEFAULT_DIRECTIONS);
    }

    #[test]
    fn a_route_takes_the_ring_direction_nearest_the_one_asked() {
        let e = Ellipsoid::axis_aligned(Vector3::new(0.5, 0.0, 0.0), Vector3::new(0.1, 0.3, 0.05))
            .unwrap();
        let goal = Vector3::new(1.0, 0.0, 0.0);
        let mut d = CostRings::default()
            .decide(&[e], &Vector3::zeros(), &goal, 0.1)
            .unwrap()
            .remove(0);
        let ring = d.ring.clone();
        // 181 degrees asked: the ring's 180 (local -y), 5 degrees apart.
        d.take(181f64.to_radians());
        assert!((d.omega - std::f64::consts::PI).abs() < 1e-12);
        assert!((d.direction - Vector3::new(0.0, -1.0, 0.0)).norm() < 1e-12);
        assert_eq!(d.detour, ring[DEFAULT_DIRECTIONS / 2].detour);
        // Round the flat box's side: its half-width 0.3 plus the clearance.
        assert!((d.detour - Vector3::new(0.5, -0.4, 0.0)).norm() < 1e-12);
        assert_eq!(d.ring, ring);
        assert!((angular_distance(0.1, std::f64::consts::TAU - 0.1) - 0.2).abs() < 1e-12);
        assert!((angular_distance(-3.0, 3.0) - (std::f64::consts::TAU - 6.0)).abs() < 1e-12);
    }

    #[test]
    fn off_axis_obstacle_is_passed_on_the_near_side() {
        // Centre 0.2 m to +y: the shortest detour keeps to -y (omega = pi).
        let rings = CostRings::default();
        let d = rings
            .decide(
                &[sphere([0.5, 0.2, 0.0], 0.1)],
                &Vector3::zeros(),
                &Vector3::new(1.0, 0.0, 0.0),
                0.15,
            )
            .unwrap();
        assert!(
            (d[0].omega - std::f64::consts::PI).abs() < 1e-12,
            "omega = {}",
            d[0].omega
        );
        // Beyond the sphere's near side (y = 0.1) by the clearance, on the -y ray.
        assert!(
            (d[0].detour - Vector3::new(0.5, -0.05, 0.0)).norm() < 1e-12,
            "{:?}",
            d[0].detour
        );
    }

    #[test]
    fn a_table_above_rules_out_going_over_and_a_wall_rules_out_one_side() {
        // The table under the obstacle: z >= -0.05 is free (z + 0.05 >= 0). A wide flat obstacle whose
        // cheapest detour would be below (semi-axis along z small, but the table forbids it).
        let table = TableConstraint::new(Vector3::z(), 0.05, 0.0).unwrap();
        let wall = Workspace::Box {
            min: Vector3::new(-1.0, -0.1, -1.0),
            max: Vector3::new(2.0, 1.0, 1.0),
        };
        let rings = CostRings {
            table: Some(table),
            workspace: Some(wall),
            ..CostRings::default()
        };
        let e = Ellipsoid::axis_aligned(Vector3::new(0.5, 0.0, 0.0), Vector3::new(0.1, 0.3, 0.05))
            .unwrap();
        let d = rings
            .decide(&[e], &Vector3::zeros(), &Vector3::new(1.0, 0.0, 0.0), 0.1)
            .unwrap();
        let chosen = &d[0];
        assert!(
            chosen.detour.z >= -0.05,
            "detour below the table: {:?}",
            chosen.detour
        );
        assert!(wall.contains(&chosen.detour));
        // Over the top is shorter than round the +y side for this flat obstacle.
        assert!(
            (chosen.omega - std::f64::consts::FRAC_PI_2).abs() < 1e-12,
            "omega = {}",
            chosen.omega
        );
        // Directions under the table cost at least 1.
        assert!(
            chosen
                .ring
                .iter()
                .filter(|c| c.detour.z < -0.05)
                .all(|c| c.total() >= 1.0)
        );
        assert!(!chosen.constrained_everywhere());
    }

    #[test]
    fn obstacles_are_decided_in_order_along_the_baseline() {
        let rings = CostRings::default();
        let a = sphere([0.3, 0.0, 0.0], 0.05);
        let b = sphere([0.7, 0.0, 0.0], 0.05);
        let d = rings
            .decide(
                &[b, a],
                &Vector3::zeros(),
                &Vector3::new(1.0, 0.0, 0.0),
                0.1,
            )
            .unwrap();
        assert_eq!(d.len(), 2);
        assert!((d[1].detour.x - 0.3).abs() < 1e-12 && (d[0].detour.x - 0.7).abs() < 1e-12);
    }

    #[test]
    fn rejects_bad_inputs() {
        let rings = CostRings::default();
        let goal = Vector3::new(1.0, 0.0, 0.0);
        let e = sphere([0.5, 0.0, 0.0], 0.1);
        assert!(rings.decide(&[e], &Vector3::zeros(), &goal, -0.1).is_err());
        assert!(
            rings
                .decide(&[e], &Vector3::zeros(), &goal, f64::NAN)
                .is_err()
        );
        assert!(
            rings
                .decide(
                    &[e],
                    &Vector3::zeros(),
                    &Vector3::new(f64::NAN, 0.0, 0.0),
                    0.1
                )
                .is_err()
        );
        let few = CostRings {
            directions: 2,
            ..CostRings::default()
        };
        assert!(few.decide(&[e], &Vector3::zeros(), &goal, 0.1).is_err());
        assert!(TableConstraint::new(Vector3::zeros(), 0.0, 0.0).is_err());
        assert!(
            Workspace::Sphere {
                center: Vector3::zeros(),
                radius: -1.0
            }
            .validate()
            .is_err()
        );
    }
}
