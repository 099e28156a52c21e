//! Beyond the paper (the rejoin, [`super`]): what a rejoined plan must keep, the clearance
//! floor, the band `2 Delta` of the obstacles, the table and the workspace, and where a point
//! lies against them, the exact distance taken only where the ellipsoid's cheap bounds
//! ([`Ellipsoid::distance_bounds`]) leave it open.

use nalgebra::Vector3;

use crate::decision::cost_rings::{TableConstraint, Workspace};
use crate::geometry::ellipsoid::Ellipsoid;

/// What a rejoined plan must keep.
#[derive(Debug, Clone, Copy)]
pub(in crate::planner) struct Limits<'a> {
    /// The obstacles (world frame).
    pub obstacles: &'a [Ellipsoid],
    /// The requested clearance `Delta` (m).
    pub clearance: f64,
    /// The table, if any.
    pub table: Option<&'a TableConstraint>,
    /// The workspace, if any.
    pub workspace: Option<&'a Workspace>,
    /// The rollout's own smallest clearance (m): a join keeps `min(Delta, this)`.
    pub own_clearance: f64,
}

/// Where a point lies against a join's limits: closer to an obstacle than its floor, within
/// the band `2 Delta` of one, or beyond the band of every one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Zone {
    Below,
    Within,
    Beyond,
}

impl Limits<'_> {
    /// The obstacles that may lie within `bound` of `x` (their bounding spheres), with the
    /// cheap bounds of their signed distances ([`Ellipsoid::distance_bounds`]).
    pub(super) fn near<'s>(
        &'s self,
        x: &'s Vector3<f64>,
        bound: f64,
    ) -> impl Iterator<Item = (&'s Ellipsoid, (f64, f64))> + 's {
        self.obstacles
            .iter()
            .filter(move |e| (x - e.center).norm() - e.semi_axes.max() <= bound)
            .map(move |e| (e, e.distance_bounds(x)))
    }

    /// The smallest signed distance from `x` to the obstacles where it is at most `bound`,
    /// else a value above `bound` (`INFINITY` when a bounding sphere or the cheap bounds
    /// decide it): exact where it matters, the root finding only where the bounds leave it
    /// open.
    pub(super) fn distance(&self, x: &Vector3<f64>, bound: f64) -> f64 {
        self.near(x, bound)
            .fold(f64::INFINITY, |best, (e, (lo, _))| {
                if lo > bound || lo >= best {
                    best
                } else {
                    best.min(e.signed_distance(x))
                }
            })
    }

    /// Whether `x` is within the band `2 Delta` of an obstacle.
    pub(super) fn in_band(&self, x: &Vector3<f64>) -> bool {
        let band = 2.0 * self.clearance;
        self.near(x, band)
            .any(|(e, (lo, hi))| hi <= band || (lo <= band && e.signed_distance(x) <= band))
    }

    /// Where `x` lies against `floor` and the band: the exact distance only to the obstacles
    /// whose cheap bounds leave it open.
    pub(super) fn zone(&self, x: &Vector3<f64>, floor: f64) -> Zone {
        let band = 2.0 * self.clearance;
        let mut zone = Zone::Beyond;
        for (e, (lo, hi)) in self.near(x, band) {
            if lo > band || (zone == Zone::Within && lo >= floor) {
                continue;
            }
            let d = if hi < floor || (lo >= floor && hi <= band) {
                hi
            } else {
                e.signed_distance(x)
            };
            if d < floor {
                return Zone::Below;
            }
            if d <= band {
                zone = Zone::Within;
            }
        }
        zone
    }

    /// Whether `x` keeps off the table and within the workspace.
    pub(super) fn allowed(&self, x: &Vector3<f64>) -> bool {
        !self.table.is_some_and(|t| t.violated_by(x))
            && self.workspace.is_none_or(|w| w.contains(x))
    }
}
