//! The clearance barrier of a plan or an online motion (beyond the paper, see
//! [`crate::action::coupling::ClearanceBarrier`]): every obstacle of the request guarded at
//! a share of `Delta`, braking from where a head-on approach at the pre-planned motion's
//! peak speed needs it.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::action::coupling::{ClearanceBarrier, Floor, Guard};
use crate::action::frame::LocalFrame;
use crate::decision::cost_rings::TableConstraint;
use crate::error::{Error, Result};
use crate::geometry::ellipsoid::Ellipsoid;

use super::ellipsoid_to_local;

/// Where the clearance barrier acts ([`super::PlannerOptions::barrier`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct BarrierOptions {
    /// The clearance kept in every case, as a share of `Delta` (default 0.95: the learned
    /// terms, refined, aim at `Delta`; the barrier catches what they miss).
    pub level: f64,
    /// How far above the level (as a share of `Delta`) a head-on approach at the pre-planned
    /// motion's peak speed starts braking (default 0.5).
    pub reach: f64,
}

impl Default for BarrierOptions {
    fn default() -> Self {
        Self {
            level: 0.95,
            reach: 0.5,
        }
    }
}

impl BarrierOptions {
    /// Errors unless `0 <= level` and `0 < reach`, both finite.
    pub fn validate(&self) -> Result<()> {
        let valid = self.level.is_finite()
            && self.level >= 0.0
            && self.reach.is_finite()
            && self.reach > 0.0;
        match valid {
            true => Ok(()),
            false => Err(Error::invalid(
                "barrier options",
                format!(
                    "need level >= 0 and reach > 0, got level {} and reach {}",
                    self.level, self.reach
                ),
            )),
        }
    }

    /// A barrier with room for `capacity` obstacles for a motion of peak speed `speed` (m/s)
    /// and clearance `delta`, integrated at `dt`. A clearance of zero still guards at
    /// contact, braking within 1 cm.
    pub fn barrier(
        &self,
        capacity: usize,
        speed: f64,
        delta: f64,
        dt: f64,
    ) -> Result<ClearanceBarrier> {
        self.validate()?;
        let reach = (self.reach * delta).max(0.01);
        ClearanceBarrier::with_capacity(capacity, ClearanceBarrier::rate_for(speed, reach, dt)?)
    }

    /// The guard of `obstacle` (world frame, moving at `velocity`) in `frame`, for a motion
    /// from `here` to `goal` (world frame): its level is [`BarrierOptions::level`] `delta`,
    /// or `ROOM` (0.9) times the clearance of `here` or of `goal` if that is less (an obstacle closer to
    /// either than the level leaves no room for it there: the barrier would push the system
    /// off its start, or hold it off its goal).
    pub fn guard(
        &self,
        frame: &LocalFrame,
        (obstacle, velocity): (&Ellipsoid, &Vector3<f64>),
        delta: f64,
        (here, goal): (&Vector3<f64>, &Vector3<f64>),
    ) -> Guard {
        let room = obstacle
            .signed_distance(here)
            .min(obstacle.signed_distance(goal));
        Guard {
            ellipsoid: ellipsoid_to_local(frame, obstacle),
            velocity: frame.to_local_vector(velocity),
            level: (self.level * delta).min(ROOM * room).max(0.0),
        }
    }
}

/// The share of the room an obstacle leaves at the start or the goal that its guard keeps.
pub const ROOM: f64 = 0.9;

/// The floor of `table` in `frame`, at the table's margin (or `ROOM` (0.9) times the height of
/// `here` or `goal` above the surface if that is less).
pub fn floor(
    frame: &LocalFrame,
    table: &TableConstraint,
    (here, goal): (&Vector3<f64>, &Vector3<f64>),
) -> Floor {
    let height = |p: &Vector3<f64>| table.normal.dot(p) + table.offset;
    let level = table
        .margin
        .min(ROOM * height(here).min(height(goal)))
        .max(0.0);
    Floor {
        normal: frame.to_local_vector(&table.normal),
        offset: table.normal.dot(frame.origin()) + table.offset - level,
    }
}

/// How far (in `Delta`, at least [`NEAR_MIN`]) an obstacle may lie from the pre-planned path
/// and still be guarded in every rollout; farther ones are guarded once a rollout passes them
/// closer than `Delta` (they are then engaged).
pub const NEAR: f64 = 3.0;

/// The least distance (m) within which an obstacle counts as near the pre-planned path.
pub const NEAR_MIN: f64 = 0.05;

/// Per obstacle of `local`, whether the pre-planned `path` (same frame) passes it within
/// [`NEAR`] `delta` (a bound by the path's boxes first: far obstacles cost no exact distance).
pub(super) fn near(path: &[Vector3<f64>], local: &[Ellipsoid], delta: f64) -> Vec<bool> {
    let bounds = super::metrics::PathBounds::new(path);
    let cap = (NEAR * delta).max(NEAR_MIN);
    local
        .iter()
        .map(|e| bounds.clearance(e, cap) <= cap)
        .collect()
}

/// The barrier `full` (guarding every obstacle, in their order) reduced to the obstacles
/// `kept` marks (sized for them: a rollout does not copy the far obstacles' guards).
pub(super) fn select(
    full: &ClearanceBarrier,
    kept: impl Fn(usize) -> bool,
) -> Result<ClearanceBarrier> {
    let count = (0..full.guards().len()).filter(|&i| kept(i)).count();
    let mut barrier = ClearanceBarrier::with_capacity(count, full.rate())?;
    barrier.set_floor(full.floor().copied())?;
    barrier.replace(
        full.guards()
            .iter()
            .enumerate()
            .filter(|(i, _)| kept(*i))
            .map(|(_, g)| *g),
    )?;
    Ok(barrier)
}

/// The largest speed of `velocities` (m/s).
pub(super) fn peak_speed(velocities: &[Vector3<f64>]) -> f64 {
    velocities.iter().map(|v| v.norm()).fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_obstacles_near_the_path_are_guarded_from_the_start() {
        let path: Vec<Vector3<f64>> = (0..=100)
            .map(|i| Vector3::new(i as f64 * 0.01, 0.0, 0.0))
            .collect();
        let sphere = |y: f64| Ellipsoid::sphere(Vector3::new(0.5, y, 0.0), 0.05).unwrap();
        // Delta 0.05: within 3 Delta = 0.15 m of the path is near.
        let local = [sphere(0.1), sphere(0.19), sphere(0.21), sphere(1.0)];
        assert_eq!(near(&path, &local, 0.05), [true, true, false, false]);
        let options = BarrierOptions::default();
        let mut full = options.barrier(4, 0.5, 0.05, 0.005).unwrap();
        let still = Vector3::zeros();
        let frame = LocalFrame::new(&Vector3::zeros(), &Vector3::x()).unwrap();
        let ends = (&Vector3::zeros(), &Vector3::x());
        full.replace(
            local
                .iter()
                .map(|e| options.guard(&frame, (e, &still), 0.05, ends)),
        )
        .unwrap();
        let kept = select(&full, |i| i == 1 || i == 3).unwrap();
        assert_eq!(kept.guards(), &[full.guards()[1], full.guards()[3]]);
        assert_eq!(kept.guards()[0].level, 0.95 * 0.05);
    }
}
