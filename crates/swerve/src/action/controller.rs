//! The step-wise DMP controller for a control loop: one [`Dmp::step`] per tick, from the
//! measured state (or its own integrated one), with the coupling terms of that tick.

use nalgebra::Vector3;

use crate::action::coupling::CouplingTerm;
use crate::action::dmp::{Dmp, LocalState, Movement};
use crate::action::frame::LocalFrame;
use crate::error::{Error, Result, ensure_finite};

/// The commanded state after one tick, in the world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State {
    /// Commanded position (m).
    pub position: Vector3<f64>,
    /// Commanded velocity (m/s).
    pub velocity: Vector3<f64>,
    /// The acceleration of the tick that led here (m/s^2).
    pub acceleration: Vector3<f64>,
    /// The phase `k` at `time` (eq 5).
    pub phase: f64,
    /// Time since the start of the motion (s).
    pub time: f64,
    /// Whether the nominal duration `tau T` has elapsed. Stepping on keeps integrating (the
    /// system settles on the goal).
    pub done: bool,
}

/// Runs a DMP from a start to a goal one control tick (`dt`) at a time.
#[derive(Debug, Clone)]
pub struct Controller {
    dmp: Dmp,
    movement: Movement,
    state: LocalState,
    ticks: usize,
}

impl Controller {
    /// A controller at rest on `start`, heading for `goal` (world frame), with temporal
    /// scaling `tau` (see [`Dmp::movement`] for the errors).
    pub fn new(dmp: Dmp, start: &Vector3<f64>, goal: &Vector3<f64>, tau: f64) -> Result<Self> {
        let movement = dmp.movement(start, goal, tau)?;
        Ok(Self {
            dmp,
            movement,
            state: LocalState::default(),
            ticks: 0,
        })
    }

    /// The rollout constants (local frame, goal, tau, number of steps).
    pub fn movement(&self) -> &Movement {
        &self.movement
    }

    /// The local frame: coupling terms passed to [`Controller::step`] are expressed in it.
    pub fn frame(&self) -> &LocalFrame {
        self.movement.frame()
    }

    /// The integrated state in the local frame.
    pub fn local_state(&self) -> &LocalState {
        &self.state
    }

    /// Time since the start (s).
    pub fn time(&self) -> f64 {
        self.ticks as f64 * self.dmp.params().dt
    }

    /// Advances one `dt`. `measured` is the robot's position and velocity in the world frame
    /// (`None`: continue from the controller's own integrated state); `coupling` is this
    /// tick's coupling term in the local frame. Returns the commanded next state.
    ///
    /// Does not allocate (except to build an error). Errors, leaving the controller
    /// unchanged: a non-finite measurement, or a coupling term that makes the state
    /// non-finite.
    pub fn step<C: CouplingTerm + ?Sized>(
        &mut self,
        measured: Option<(Vector3<f64>, Vector3<f64>)>,
        coupling: &C,
    ) -> Result<State> {
        let frame = self.movement.frame();
        let mut state = self.state;
        if let Some((position, velocity)) = measured {
            ensure_finite("measured position", position.as_slice())?;
            ensure_finite("measured velocity", velocity.as_slice())?;
            state.y = frame.to_local_point(&position);
            state.z = frame.to_local_vector(&velocity) * self.movement.tau();
        }
        let acceleration = self
            .dmp
            .step(&self.movement, &mut state, self.ticks, coupling);
        if !(state.y.iter().chain(state.z.iter()).all(|v| v.is_finite())
            && acceleration.iter().all(|v| v.is_finite()))
        {
            return Err(Error::invalid(
                "coupling term",
                format!(
                    "made the state non-finite at t = {} s (check its parameters)",
                    self.time()
                ),
            ));
        }
        self.state = state;
        self.ticks += 1;
        let time = self.time();
        let frame = self.movement.frame();
        Ok(State {
            position: frame.to_world_point(&state.y),
            velocity: frame.to_world_vector(&self.movement.velocity(&state)),
            acceleration: frame.to_world_vector(&acceleration),
            phase: self.movement.phase(time),
            time,
            done: self.ticks >= self.movement.steps(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::action::coupling::NoCoupling;
    use crate::action::dmp::DmpParams;

    #[test]
    fn free_running_controller_matches_the_rollout() {
        let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
        let (s, g) = (Vector3::new(0.2, 0.1, 0.3), Vector3::new(-0.4, 0.9, 0.5));
        let rollout = dmp.rollout(&s, &g, 1.3, &NoCoupling).unwrap();
        let mut c = Controller::new(dmp, &s, &g, 1.3).unwrap();
        for i in 1..rollout.len() {
            let st = c.step(None, &NoCoupling).unwrap();
            assert_eq!(st.position, rollout.positions[i]);
            assert_eq!(st.velocity, rollout.velocities[i]);
            assert_eq!(st.time, rollout.t[i]);
            assert_eq!(st.done, i == rollout.len() - 1);
        }
    }

    #[test]
    fn measured_state_replaces_the_integrated_one() {
        let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
        let (s, g) = (Vector3::zeros(), Vector3::x());
        let mut c = Controller::new(dmp, &s, &g, 1.0).unwrap();
        // Measured at the goal, at rest, at t = 0: the attractor holds it there but the
        // forcing term of the start pushes it on along x.
        let st = c.step(Some((g, Vector3::zeros())), &NoCoupling).unwrap();
        let f0 = c.dmp.forcing().evaluate(1.0).x;
        assert!((st.acceleration.x - f0).abs() < 1e-12 * f0.abs().max(1.0));
        assert!((st.velocity.x - 0.005 * f0).abs() < 1e-12 * f0.abs().max(1.0));
        let nan = Some((Vector3::new(f64::NAN, 0.0, 0.0), Vector3::zeros()));
        let before = c.time();
        assert!(c.step(nan, &NoCoupling).is_err());
        assert_eq!(c.time(), before);
    }
}
