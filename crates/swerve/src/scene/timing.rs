//! The scene's keys for time: when each obstacle appears and vanishes, how it moves, and how
//! often and how late perception sees it (Sec. I's obstacle that appears during the motion;
//! beyond the paper's static scenes). See [`super`] for the keys.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::ObstacleSpec;
use crate::error::{Error, Result, ensure_finite};
use crate::geometry::ellipsoid::Ellipsoid;
use crate::geometry::moving::{MovingEllipsoid, ObstacleMotion};

/// The default perception rate (Hz).
pub const DEFAULT_RATE: f64 = 30.0;

/// How often and how late perception sees the obstacles.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensingSpec {
    /// Frames per second (default 30).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rate: Option<f64>,
    /// From a frame to its obstacles reaching the controller (s; default one frame).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub latency: Option<f64>,
}

impl SensingSpec {
    /// The rate (Hz).
    pub fn rate(&self) -> f64 {
        self.rate.unwrap_or(DEFAULT_RATE)
    }

    /// The latency (s).
    pub fn latency(&self) -> f64 {
        self.latency.unwrap_or(1.0 / self.rate())
    }

    /// Checks the values; errors name the key.
    pub fn validate(&self) -> Result<()> {
        let rate = self.rate();
        if !(rate.is_finite() && rate > 0.0 && rate <= 1e4) {
            return Err(Error::invalid(
                "perception.rate",
                format!("must be a rate in (0, 10000] Hz, got {rate}"),
            ));
        }
        let latency = self.latency();
        if !(latency.is_finite() && (0.0..=10.0).contains(&latency)) {
            return Err(Error::invalid(
                "perception.latency",
                format!("must be a time in [0, 10] s, got {latency}"),
            ));
        }
        Ok(())
    }
}

/// An obstacle's time keys.
struct Timing<'a> {
    appears_at: Option<f64>,
    vanishes_at: Option<f64>,
    velocity: Option<&'a [f64; 3]>,
    waypoints: Option<&'a [[f64; 4]]>,
}

impl ObstacleSpec {
    fn timing(&self) -> Timing<'_> {
        let (appears_at, vanishes_at, velocity, waypoints) = match self {
            ObstacleSpec::Ellipsoid {
                appears_at,
                vanishes_at,
                velocity,
                waypoints,
                ..
            }
            | ObstacleSpec::Cloud {
                appears_at,
                vanishes_at,
                velocity,
                waypoints,
                ..
            } => (appears_at, vanishes_at, velocity, waypoints),
        };
        Timing {
            appears_at: *appears_at,
            vanishes_at: *vanishes_at,
            velocity: velocity.as_ref(),
            waypoints: waypoints.as_deref(),
        }
    }

    /// Whether it appears, vanishes or moves (any time key is given).
    pub fn is_timed(&self) -> bool {
        let t = self.timing();
        t.appears_at.is_some()
            || t.vanishes_at.is_some()
            || t.velocity.is_some()
            || t.waypoints.is_some()
    }

    /// `ellipsoid` (the obstacle's, or one of its cloud's objects) with the obstacle's time
    /// keys; `what` names the obstacle (`obstacles[i]`) in the errors. With waypoints, an
    /// ellipsoid obstacle's centre runs through them; a cloud's objects move rigidly by the
    /// waypoints' displacement from the first.
    pub fn moving(&self, what: &str, ellipsoid: &Ellipsoid) -> Result<MovingEllipsoid> {
        let t = self.timing();
        if t.velocity.is_some() && t.waypoints.is_some() {
            return Err(Error::invalid(
                format!("{what}.velocity"),
                "give either velocity or waypoints, not both",
            ));
        }
        for (key, value) in [("appears_at", t.appears_at), ("vanishes_at", t.vanishes_at)] {
            if let Some(v) = value {
                ensure_finite(&format!("{what}.{key}"), &[v])?;
            }
        }
        let motion = match (t.velocity, t.waypoints) {
            (Some(v), _) => ObstacleMotion::Velocity(Vector3::from(*v)),
            (None, Some(points)) => {
                let shift = match self {
                    ObstacleSpec::Ellipsoid { .. } => Vector3::zeros(),
                    ObstacleSpec::Cloud { .. } => match points.first() {
                        Some(w) => ellipsoid.center - Vector3::new(w[1], w[2], w[3]),
                        None => Vector3::zeros(),
                    },
                };
                ObstacleMotion::Waypoints(
                    points
                        .iter()
                        .map(|w| (w[0], Vector3::new(w[1], w[2], w[3]) + shift))
                        .collect(),
                )
            }
            (None, None) => ObstacleMotion::Fixed,
        };
        let moving = MovingEllipsoid {
            ellipsoid: *ellipsoid,
            appears_at: t.appears_at.unwrap_or(0.0),
            vanishes_at: t.vanishes_at.unwrap_or(f64::INFINITY),
            motion,
        };
        moving.validate(what)?;
        Ok(moving)
    }
}
