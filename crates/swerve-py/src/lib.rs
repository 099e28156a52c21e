//! The Python package `swerve` (its extension module `swerve._swerve`): the library's API in
//! Python's idioms, numpy `float64` arrays in and out.
//!
//! One file per Python class or function family, each the one place that calls the library
//! for its concept: [`dmp`] (`Dmp`, `Trajectory`), [`ellipsoid`], [`superquadric`], [`fit`]
//! (`fit_ellipsoid`, `fit_superquadric`), [`perception`] (`perceive`, `perceive_depth`,
//! `read_cloud`), [`chain`] (`RegressorChain`), [`planner`] (`Planner`), [`plan`] (`Plan` and
//! its parts), [`scene`] (`plan(scene)`), [`online`] (`OnlineAvoidance`). [`arrays`] reads and
//! writes the arrays, [`errors`] maps the library's errors to Python exceptions.
//!
//! Where it departs from the library: routes and sections are given in the world frame (the
//! library keeps them in the local frame of start and goal), and results are named after the
//! style guide (`time_scale` for `tau`, `min_clearance` for a path's smallest distance).

pub mod arrays;
pub mod chain;
pub mod dmp;
pub mod ellipsoid;
pub mod errors;
pub mod fit;
pub mod online;
pub mod perception;
pub mod plan;
pub mod planner;
pub mod scene;
pub mod superquadric;

use pyo3::prelude::*;

/// The extension module.
#[pymodule]
fn _swerve(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<dmp::PyDmp>()?;
    m.add_class::<dmp::PyTrajectory>()?;
    m.add_class::<ellipsoid::PyEllipsoid>()?;
    m.add_class::<superquadric::PySuperquadric>()?;
    m.add_class::<fit::PyEllipsoidFit>()?;
    m.add_class::<fit::PySuperquadricFit>()?;
    m.add_function(wrap_pyfunction!(fit::py_fit_ellipsoid, m)?)?;
    m.add_function(wrap_pyfunction!(fit::py_fit_superquadric, m)?)?;
    m.add_class::<perception::PyPerception>()?;
    m.add_class::<perception::PyPerceivedObstacle>()?;
    m.add_class::<perception::PyTablePlane>()?;
    m.add_function(wrap_pyfunction!(perception::py_perceive, m)?)?;
    m.add_function(wrap_pyfunction!(perception::py_perceive_depth, m)?)?;
    m.add_function(wrap_pyfunction!(perception::py_read_cloud, m)?)?;
    m.add_class::<chain::PyRegressorChain>()?;
    m.add_class::<chain::PyCouplingParameters>()?;
    m.add_class::<planner::PyPlanner>()?;
    m.add_class::<plan::PyPlan>()?;
    m.add_class::<plan::PyPathMetrics>()?;
    m.add_class::<plan::PyObstacleDecision>()?;
    m.add_class::<plan::PyRoute>()?;
    m.add_class::<plan::PySection>()?;
    m.add_class::<plan::PyTable>()?;
    m.add_function(wrap_pyfunction!(scene::py_plan, m)?)?;
    m.add_class::<online::PyOnlineAvoidance>()?;
    Ok(())
}
