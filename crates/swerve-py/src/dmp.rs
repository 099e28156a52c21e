//! `swerve.Dmp` and `swerve.Trajectory`: the Dynamic Movement Primitive (eqs 1-5), learned
//! from a demonstration, and its rollouts (world frame).
//!
//! The DMP's constants are keyword arguments with the library's defaults
//! ([`DmpParams::default`], the authors' public code); `beta_z` defaults to `alpha_z / 4`
//! (critically damped) whatever `alpha_z` is.

use nalgebra::Vector3;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use swerve::action::coupling::NoCoupling;
use swerve::action::demonstration::Demonstration;
use swerve::action::dmp::{Dmp, DmpParams};
use swerve::action::trajectory::Trajectory;

use crate::arrays::{converted, floats_out, points_out, vector3};
use crate::errors::ToPyResult;

/// The DMP's constants from the keyword arguments.
fn params(n_basis: usize, alpha_k: f64, alpha_z: f64, beta_z: Option<f64>, dt: f64) -> DmpParams {
    DmpParams {
        n_basis,
        alpha_k,
        alpha_z,
        beta_z: beta_z.unwrap_or(alpha_z / 4.0),
        dt,
    }
}

/// A Dynamic Movement Primitive (eqs 1-5) learned from a demonstration.
///
/// Make one with :meth:`Dmp.from_demonstration`, :meth:`Dmp.from_csv` or
/// :meth:`Dmp.straight_line`; every constructor takes the DMP's constants as keyword
/// arguments: ``n_basis`` (35 RBFs), ``alpha_k`` (0.5), ``alpha_z`` (10), ``beta_z``
/// (``alpha_z / 4``) and the integration step ``dt`` (0.005 s).
#[pyclass(frozen, module = "swerve", name = "Dmp")]
pub struct PyDmp {
    /// The library's DMP.
    pub inner: Dmp,
}

#[pymethods]
impl PyDmp {
    /// Learns the forcing term from a demonstration: time stamps ``t`` ``(N,)`` (s,
    /// strictly increasing) and ``positions`` ``(N, 3)`` (m, world frame), with optional
    /// ``velocities`` and ``accelerations`` ``(N, 3)`` (finite differences otherwise). The
    /// arrays are copied, so any layout and numeric dtype will do.
    #[staticmethod]
    #[pyo3(signature = (t, positions, velocities = None, accelerations = None, *, n_basis = 35, alpha_k = 0.5, alpha_z = 10.0, beta_z = None, dt = 0.005))]
    #[allow(clippy::too_many_arguments)]
    fn from_demonstration(
        py: Python<'_>,
        t: &Bound<'_, PyAny>,
        positions: &Bound<'_, PyAny>,
        velocities: Option<&Bound<'_, PyAny>>,
        accelerations: Option<&Bound<'_, PyAny>>,
        n_basis: usize,
        alpha_k: f64,
        alpha_z: f64,
        beta_z: Option<f64>,
        dt: f64,
    ) -> PyResult<Self> {
        let t = converted(t, "demonstration time stamps", "(N,)", |s| s.len() == 1)?
            .as_slice()
            .to_vec();
        let rows = |obj: &Bound<'_, PyAny>, what: &str| -> PyResult<Vec<Vector3<f64>>> {
            let view = converted(obj, what, "(N, 3)", |s| matches!(s, [_, 3]))?;
            Ok(crate::arrays::rows(view.as_slice()).to_vec())
        };
        let positions = rows(positions, "demonstration positions")?;
        let optional =
            |obj: Option<&Bound<'_, PyAny>>, what: &str| obj.map(|o| rows(o, what)).transpose();
        let velocities = optional(velocities, "demonstration velocities")?;
        let accelerations = optional(accelerations, "demonstration accelerations")?;
        let params = params(n_basis, alpha_k, alpha_z, beta_z, dt);
        let inner = py
            .detach(|| {
                let demo = Demonstration::new(t, positions, velocities, accelerations)?;
                Dmp::learn(&demo, params)
            })
            .py_err()?;
        Ok(Self { inner })
    }

    /// Learns from a demonstration CSV file (``t,x,y,z[,vx,vy,vz[,ax,ay,az]]``, a header
    /// line allowed).
    #[staticmethod]
    #[pyo3(signature = (path, *, n_basis = 35, alpha_k = 0.5, alpha_z = 10.0, beta_z = None, dt = 0.005))]
    fn from_csv(
        py: Python<'_>,
        path: std::path::PathBuf,
        n_basis: usize,
        alpha_k: f64,
        alpha_z: f64,
        beta_z: Option<f64>,
        dt: f64,
    ) -> PyResult<Self> {
        let params = params(n_basis, alpha_k, alpha_z, beta_z, dt);
        let inner = py
            .detach(|| Dmp::learn(&Demonstration::read_csv(&path)?, params))
            .py_err()?;
        Ok(Self { inner })
    }

    /// The DMP of the default demonstration: a minimum-jerk straight line of 500 samples
    /// over ``T = 499 dt``.
    #[staticmethod]
    #[pyo3(signature = (*, n_basis = 35, alpha_k = 0.5, alpha_z = 10.0, beta_z = None, dt = 0.005))]
    fn straight_line(
        n_basis: usize,
        alpha_k: f64,
        alpha_z: f64,
        beta_z: Option<f64>,
        dt: f64,
    ) -> PyResult<Self> {
        let inner = Dmp::straight_line(params(n_basis, alpha_k, alpha_z, beta_z, dt)).py_err()?;
        Ok(Self { inner })
    }

    /// The unmodulated motion from ``start`` to ``goal`` (world frame) lasting ``tau T``.
    #[pyo3(signature = (start, goal, tau = 1.0))]
    fn rollout(
        &self,
        py: Python<'_>,
        start: &Bound<'_, PyAny>,
        goal: &Bound<'_, PyAny>,
        tau: f64,
    ) -> PyResult<PyTrajectory> {
        let (start, goal) = (vector3(start, "start")?, vector3(goal, "goal")?);
        let trajectory = py
            .detach(|| self.inner.rollout(&start, &goal, tau, &NoCoupling))
            .py_err()?;
        PyTrajectory::new(py, &trajectory)
    }

    /// The demonstration's duration ``T`` (s).
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.duration()
    }

    /// The integration step (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.params().dt
    }

    /// The number of RBFs of the forcing term.
    #[getter]
    fn n_basis(&self) -> usize {
        self.inner.params().n_basis
    }

    /// The canonical system's decay ``alpha_k`` (eq 5).
    #[getter]
    fn alpha_k(&self) -> f64 {
        self.inner.params().alpha_k
    }

    /// The damping ``alpha_z`` (eq 1).
    #[getter]
    fn alpha_z(&self) -> f64 {
        self.inner.params().alpha_z
    }

    /// The stiffness ratio ``beta_z`` (eq 1).
    #[getter]
    fn beta_z(&self) -> f64 {
        self.inner.params().beta_z
    }

    fn __repr__(&self) -> String {
        let p = self.inner.params();
        format!(
            "Dmp(duration={:.4}, n_basis={}, alpha_k={}, alpha_z={}, beta_z={}, dt={})",
            self.inner.duration(),
            p.n_basis,
            p.alpha_k,
            p.alpha_z,
            p.beta_z,
            p.dt
        )
    }
}

/// A rolled-out motion (world frame): ``times`` ``(N,)`` (s), ``positions`` and
/// ``velocities`` ``(N, 3)``.
#[pyclass(frozen, module = "swerve", name = "Trajectory")]
pub struct PyTrajectory {
    /// Time stamps (s), ``(N,)``.
    #[pyo3(get)]
    pub times: Py<PyArray1<f64>>,
    /// Positions (m), ``(N, 3)``.
    #[pyo3(get)]
    pub positions: Py<PyArray2<f64>>,
    /// Velocities (m/s), ``(N, 3)``.
    #[pyo3(get)]
    pub velocities: Py<PyArray2<f64>>,
    len: usize,
}

impl PyTrajectory {
    /// The arrays of a library trajectory.
    pub fn new(py: Python<'_>, trajectory: &Trajectory) -> PyResult<Self> {
        Ok(Self {
            times: floats_out(py, &trajectory.t).unbind(),
            positions: points_out(py, &trajectory.positions)?.unbind(),
            velocities: points_out(py, &trajectory.velocities)?.unbind(),
            len: trajectory.len(),
        })
    }
}

#[pymethods]
impl PyTrajectory {
    fn __len__(&self) -> usize {
        self.len
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let last = self.times.bind(py).get_item(self.len.saturating_sub(1))?;
        Ok(format!(
            "Trajectory({} samples over {:.4} s)",
            self.len,
            if self.len == 0 {
                0.0
            } else {
                last.extract::<f64>()?
            }
        ))
    }
}
