//! `swerve.OnlineAvoidance`: the planner's decisions fed to the step-wise controller, one
//! control tick per `step()`, for obstacles that appear or move during the motion (the
//! library's `OnlineAvoidance`).
//!
//! The library's online avoidance borrows its DMP and regressor chain; here it owns them,
//! together with the avoidance that borrows them, in one self-referential cell. `step()` holds
//! the GIL: a tick takes well under a microsecond, less than releasing and taking the GIL
//! back would.

use std::sync::Arc;

use nalgebra::Vector3;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use swerve::action::dmp::Dmp;
use swerve::decision::regressor_chain::RegressorChain;
use swerve::planner::{OnlineAvoidance, Planner, REFINE_STEPS};

use crate::arrays::{vector_out, vector3};
use crate::chain::PyRegressorChain;
use crate::errors::ToPyResult;
use crate::planner::{dmp_or_default, ellipsoids, options, request};

/// A `(3,)` array.
type Vector<'py> = Bound<'py, PyArray1<f64>>;

/// What the online avoidance borrows.
struct Owner {
    dmp: Dmp,
    chain: Arc<RegressorChain>,
}

/// The library's online avoidance over borrowed parts.
type Online<'a> = OnlineAvoidance<'a, RegressorChain>;

self_cell::self_cell!(
    /// The parts and the online avoidance borrowing them.
    struct Cell {
        owner: Owner,
        #[covariant]
        dependent: Online,
    }
);

/// Obstacle avoidance one control tick at a time (a Python control loop).
///
/// The decisions (route, section, parameters, duration) are made at the start and again
/// whenever :meth:`update_obstacles` gets obstacles that moved by more than ``tolerance``;
/// a re-decision's refinement is advanced by :meth:`refine` in the time a tick leaves.
/// :meth:`step` integrates one tick of ``dt``.
///
/// Args:
///     start, goal: ``[x, y, z]`` (m, world frame).
///     obstacles: the ``Ellipsoid``s known at the start.
///     clearance: the requested clearance (m).
///     capacity: the most obstacles an update may bring (a tick never allocates).
///     tolerance: how far (m) an obstacle must move before the decisions are made again.
///     dmp, chain, table, workspace, options: as for :class:`Planner` and
///         :meth:`Planner.plan`.
#[pyclass(module = "swerve", name = "OnlineAvoidance")]
pub struct PyOnlineAvoidance {
    cell: Cell,
    time: f64,
    done: bool,
}

#[pymethods]
impl PyOnlineAvoidance {
    #[new]
    #[pyo3(signature = (start, goal, obstacles = None, *, clearance = 0.15, capacity = 8, tolerance = 0.005, dmp = None, chain = None, table = None, workspace = None, **options))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        start: &Bound<'_, PyAny>,
        goal: &Bound<'_, PyAny>,
        obstacles: Option<&Bound<'_, PyAny>>,
        clearance: f64,
        capacity: usize,
        tolerance: f64,
        dmp: Option<&Bound<'_, PyAny>>,
        chain: Option<&Bound<'_, PyAny>>,
        table: Option<&Bound<'_, PyAny>>,
        workspace: Option<&Bound<'_, PyAny>>,
        options: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let request = request(start, goal, obstacles, clearance, table, workspace)?;
        let options = self::options(options)?;
        let owner = Owner {
            dmp: dmp_or_default(dmp)?,
            chain: PyRegressorChain::or_default(chain)?,
        };
        let cell = Cell::try_new(owner, |owner| {
            let planner = Planner {
                dmp: &owner.dmp,
                predictor: &*owner.chain,
                options,
            };
            OnlineAvoidance::new(planner, request, capacity, tolerance)
        })
        .py_err()?;
        Ok(Self {
            cell,
            time: 0.0,
            done: false,
        })
    }

    /// Gives the current obstacles (``Ellipsoid``s, world frame); makes the decisions again,
    /// from the current position, if they moved by more than the tolerance. Returns whether
    /// it did.
    ///
    /// Raises:
    ///     ValueError: more obstacles than the capacity, an obstacle enclosing the current
    ///         position.
    fn update_obstacles(&mut self, obstacles: &Bound<'_, PyAny>) -> PyResult<bool> {
        let obstacles = ellipsoids(Some(obstacles))?;
        self.cell
            .with_dependent_mut(|_, online| online.update_obstacles(&obstacles))
            .py_err()
    }

    /// Advances the last re-decision's refinement by at most ``steps`` integration steps of
    /// its check rollouts (the default fits beside a 1 kHz tick). Returns whether better
    /// decisions were installed.
    #[pyo3(signature = (steps = REFINE_STEPS))]
    fn refine(&mut self, steps: usize) -> PyResult<bool> {
        self.cell
            .with_dependent_mut(|_, online| online.refine(steps))
            .py_err()
    }

    /// Whether the last re-decision's refinement is still in progress.
    #[getter]
    fn refining(&self) -> bool {
        self.cell.borrow_dependent().refining()
    }

    /// One control tick: returns the commanded ``(position, velocity)`` (world frame, two
    /// ``(3,)`` arrays). ``measured``, an optional ``(position, velocity)`` of the robot,
    /// replaces the integrated state before the tick.
    #[pyo3(signature = (measured = None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        measured: Option<(Bound<'py, PyAny>, Bound<'py, PyAny>)>,
    ) -> PyResult<(Vector<'py>, Vector<'py>)> {
        let measured: Option<(Vector3<f64>, Vector3<f64>)> = match measured {
            Some((p, v)) => Some((
                vector3(&p, "measured position")?,
                vector3(&v, "measured velocity")?,
            )),
            None => None,
        };
        let state = self
            .cell
            .with_dependent_mut(|_, online| online.step(measured))
            .py_err()?;
        self.time = state.time;
        self.done = state.done;
        Ok((
            vector_out(py, &state.position),
            vector_out(py, &state.velocity),
        ))
    }

    /// Whether the time-scaled duration ``tau T`` has elapsed (stepping on settles on the
    /// goal).
    #[getter]
    fn done(&self) -> bool {
        self.done
    }

    /// Time since the start of the motion (s).
    #[getter]
    fn time(&self) -> f64 {
        self.time
    }

    /// The control period (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.cell.borrow_owner().dmp.params().dt
    }

    /// How many times the decisions were made (1 at the start, +1 per accepted change).
    #[getter]
    fn decisions(&self) -> usize {
        self.cell.borrow_dependent().decisions()
    }

    /// The obstacles the motion is currently modulated for.
    #[getter]
    fn engaged(&self) -> usize {
        self.cell.borrow_dependent().coupling().len()
    }

    fn __repr__(&self) -> String {
        format!(
            "OnlineAvoidance(time={:.4}, done={}, decisions={}, engaged={})",
            self.time,
            crate::planner::py_bool(self.done),
            self.decisions(),
            self.engaged()
        )
    }
}
