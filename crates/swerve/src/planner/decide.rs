//! Steps 1-5 of [`super`] for the engaged obstacles: the route (Sec. IV-D), the section
//! `lambda'` (Sec. IV-B), the parameters (Sec. IV-C), the composition of coupling terms
//! (Sec. III-C) and the time scaling (Sec. IV-E).

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use super::{ParameterPredictor, PlanRequest, Planner};
use crate::action::coupling::{Composition, DeadZoneFree, HeadingGuidance, ObstacleCoupling};
use crate::action::frame::LocalFrame;
use crate::action::time_scaling::time_scaling;
use crate::decision::cost_rings::{CostRings, RouteDecision};
use crate::decision::regressor_chain::CouplingParameters;
use crate::error::Result;
use crate::geometry::ellipsoid::Ellipsoid;
use crate::geometry::section::PPlaneSection;

/// The smallest section half-extent given to the predictor (the sweep's smallest).
pub const MIN_DESCRIPTOR: f64 = 0.025;

/// The largest heading change per integration step that heading guidance (eq. 9) may ask for,
/// as a fraction of the heading error (see [`Planner`]'s coupling).
pub const HEADING_STEP: f64 = 0.2;

/// One engaged obstacle's decisions, in the local frame.
#[derive(Debug, Clone)]
pub(super) struct Engaged {
    pub(super) index: usize,
    pub(super) route: RouteDecision,
    pub(super) section: PPlaneSection,
    /// The centre the avoidance term acts on (local frame).
    pub(super) centre: Vector3<f64>,
    /// `lambda'` as given to the predictor.
    pub(super) descriptor: (f64, f64),
    pub(super) guided: bool,
    pub(super) guide_from: Vector3<f64>,
    pub(super) requested: f64,
    pub(super) parameters: CouplingParameters,
}

/// What the planner asks of each obstacle (indexed like the request's obstacles) when it
/// decides.
#[derive(Clone, Copy)]
pub(super) struct Asks<'a> {
    /// Whether the obstacle is engaged.
    pub(super) engaged: &'a [bool],
    /// The clearance asked of the predictor (`Delta`, or its refined value).
    pub(super) requested: &'a [f64],
    /// A ring direction `omega` to take instead of the ring's choice (a route retry).
    pub(super) routes: &'a [Option<f64>],
}

impl<P: ParameterPredictor + ?Sized> Planner<'_, P> {
    /// Steps 1-3 of the module docs for the engaged obstacles.
    pub(super) fn decide(
        &self,
        frame: &LocalFrame,
        request: &PlanRequest,
        local: &[Ellipsoid],
        asks: Asks,
        from: &Vector3<f64>,
    ) -> Result<Vec<Engaged>> {
        let indices: Vec<usize> = (0..local.len()).filter(|&i| asks.engaged[i]).collect();
        let chosen: Vec<Ellipsoid> = indices.iter().map(|&i| local[i]).collect();
        let rings = CostRings {
            directions: self.options.directions,
            table: request.table,
            workspace: request.workspace,
            local_to_world: local_to_world(frame),
        };
        let goal_local = frame.to_local_point(&request.goal);
        let mut routes = rings.decide(&chosen, from, &goal_local, request.clearance)?;
        for (route, &index) in routes.iter_mut().zip(&indices) {
            if let Some(omega) = asks.routes[index] {
                route.take(omega);
            }
        }
        // The polyline of guidance runs through the detours in order along the baseline.
        let mut order: Vec<usize> = (0..chosen.len()).collect();
        order.sort_by(|&a, &b| {
            chosen[a]
                .center
                .x
                .total_cmp(&chosen[b].center.x)
                .then(a.cmp(&b))
        });
        let mut guide_from = vec![Vector3::zeros(); chosen.len()];
        let mut previous = *from;
        for &k in &order {
            guide_from[k] = previous;
            previous = routes[k].detour;
        }
        // The equivalent centred section stands on the baseline, which the system follows
        // only up to its first detour: with several engaged obstacles each is acted on at its
        // own centre.
        let single = indices.len() == 1;
        indices
            .iter()
            .zip(routes)
            .enumerate()
            .map(|(k, (&index, route))| {
                let e = local[index];
                let u = route.direction;
                // Seen from a point on the line through the centre along the baseline, heading
                // along it: the plane is spanned by the baseline direction and the route.
                let x = Vector3::x();
                let cut = PPlaneSection::new(&e, &(e.center - x), &x, &x, &u)?;
                let (centre, descriptor) = if self.options.equivalent_section && single {
                    // The sweep's obstacle is centred on the baseline; this one's top along
                    // the route stands `height` above it. The equivalent centred section has
                    // the same length and the same top, and the avoidance acts on its centre.
                    let height = cut.lambda.y + e.center.dot(&u);
                    let centre = Vector3::new(e.center.x, 0.0, 0.0);
                    let descriptor = (cut.lambda.x, height.max(MIN_DESCRIPTOR));
                    (centre, descriptor)
                } else {
                    (e.center, (cut.lambda.x, cut.lambda.y))
                };
                let parameters = self.predictor.predict(descriptor, asks.requested[index])?;
                // The side the avoidance term takes by itself, coming from the previous
                // decision point: away from the centre it acts on.
                let across = centre - guide_from[k];
                let across = across - x * across.x;
                let reactive = if across.norm() > 1e-9 {
                    -across.normalize()
                } else {
                    u
                };
                let guided = !self.options.guide_only_needed
                    || reactive.dot(&u) < std::f64::consts::FRAC_1_SQRT_2;
                Ok(Engaged {
                    index,
                    route,
                    section: cut,
                    centre,
                    descriptor,
                    guided,
                    guide_from: guide_from[k],
                    requested: asks.requested[index],
                    parameters,
                })
            })
            .collect()
    }

    /// Steps 4-5: the composition of coupling terms (local frame) and `tau`.
    pub(super) fn couple(
        &self,
        frame: &LocalFrame,
        goal: &Vector3<f64>,
        engaged: &[Engaged],
    ) -> Result<(f64, Composition)> {
        let tau = if self.options.time_scaling && !engaged.is_empty() {
            let mut detours: Vec<Vector3<f64>> = engaged.iter().map(|e| e.route.detour).collect();
            detours.sort_by(|a, b| a.x.total_cmp(&b.x));
            let world: Vec<Vector3<f64>> =
                detours.iter().map(|p| frame.to_world_point(p)).collect();
            time_scaling(frame.origin(), goal, &world)?
        } else {
            1.0
        };
        // Eq. (9) turns the heading at the rate alpha w(d) (rad/s per rad of error; the
        // primitive runs at its own pace, tau = 1); the integrator's step resolves that only
        // while alpha w dt stays well below 1, and the alphas of eq. (8) are far larger (the
        // sweep's). The guidance gain is capped at HEADING_STEP / dt: the heading still
        // settles within a few steps, without the overshoot (and the energy the explicit step
        // would inject) of a larger gain.
        let guidance_cap = HEADING_STEP / self.dmp.params().dt;
        let mut coupling = Composition::with_capacity(engaged.len());
        for e in engaged {
            let CouplingParameters { alpha, psi, kappa } = e.parameters;
            let mut avoidance = DeadZoneFree::new(e.centre, alpha, psi, kappa)?;
            avoidance.set_guidance_direction(Some(e.route.direction))?;
            let guidance = if e.guided {
                let heading = e.route.detour - e.guide_from;
                let mut g =
                    HeadingGuidance::new(e.centre, heading, alpha.min(guidance_cap), kappa)?;
                g.set_active_until_x(Some(e.centre.x))?;
                Some(g)
            } else {
                None
            };
            coupling.push(ObstacleCoupling {
                avoidance,
                guidance,
            })?;
        }
        Ok((tau, coupling))
    }
}

/// The local frame's pose as an isometry.
fn local_to_world(frame: &LocalFrame) -> Isometry3<f64> {
    let rotation = UnitQuaternion::from_matrix(frame.rotation());
    Isometry3::from_parts(Translation3::from(*frame.origin()), rotation)
}
