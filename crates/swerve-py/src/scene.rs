//! `swerve.plan(scene)`: a scene (a dict with the scene file's keys, or the path of a TOML or
//! JSON scene file) planned as `swerve plan` does: its demonstration, its clouds and depth
//! frame perceived, its ellipsoids dilated by the end-effector, then the planner.
//!
//! A dict is serialised to JSON (numpy arrays and scalars through their `tolist`) and parsed
//! by the library's scene parser, so an error names the key (`at obstacles[0].semi_axes`);
//! its relative paths are resolved against the working directory.

use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyCFunction, PyDict, PyTuple};
use swerve::planner::Planner;
use swerve::scene::Scene;
use swerve::scene::SceneWorld;

use crate::chain::PyRegressorChain;
use crate::errors::ToPyResult;
use crate::perception::PyPerception;
use crate::plan::PyPlan;
use crate::planner::options;

/// The JSON text of a Python mapping; numpy values go through their `tolist`.
fn json_text(scene: &Bound<'_, PyAny>) -> PyResult<String> {
    let py = scene.py();
    let plain =
        PyCFunction::new_closure(
            py,
            None,
            None,
            |args: &Bound<'_, PyTuple>, _| -> PyResult<Py<PyAny>> {
                let value = args.get_item(0)?;
                value.call_method0("tolist").map(Bound::unbind).map_err(|_| {
            PyTypeError::new_err(format!(
                "scene value {value} of type {} is not JSON: use numbers, lists, dicts and \
                 strings (or numpy arrays)",
                value.get_type().name().map_or_else(|_| "?".into(), |n| n.to_string())
            ))
        })
            },
        )?;
    let kwargs = PyDict::new(py);
    kwargs.set_item("default", plain)?;
    py.import("json")?
        .call_method("dumps", (scene,), Some(&kwargs))?
        .extract()
}

/// Plans a scene: a dict with the scene file's keys (``start``, ``goal``, ``clearance``,
/// ``obstacles``, ``end_effector``, ``table``, ``workspace``, ``depth``, ``demonstration``,
/// ``dt``) or the path of a TOML or JSON scene file, as ``swerve plan`` does.
///
/// Args:
///     scene: the dict, or a path (``str`` or ``os.PathLike``).
///     chain: the regressor chain (default: :meth:`RegressorChain.default`).
///     options: the planner's options, as for :class:`Planner`.
///
/// Raises:
///     ValueError: a bad key or value (the message names it), an unreadable cloud.
///     OSError: a file that cannot be read.
#[pyfunction(name = "plan")]
#[pyo3(signature = (scene, *, chain = None, **options))]
pub fn py_plan(
    py: Python<'_>,
    scene: &Bound<'_, PyAny>,
    chain: Option<&Bound<'_, PyAny>>,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<PyPlan> {
    let options = self::options(options)?;
    let chain = PyRegressorChain::or_default(chain)?;
    let scene = if scene.cast::<PyDict>().is_ok() || scene.hasattr("keys")? {
        Scene::parse_json(&json_text(scene)?, "(dict)").py_err()?
    } else {
        let path: std::path::PathBuf = scene.extract().map_err(|_| {
            PyTypeError::new_err(format!(
                "scene must be a dict or a path, got {}",
                scene
                    .get_type()
                    .name()
                    .map_or_else(|_| "?".into(), |n| n.to_string())
            ))
        })?;
        py.detach(|| Scene::from_path(&path)).py_err()?
    };
    let (world, plan) = py
        .detach(|| {
            let world = SceneWorld::from_scene(&scene)?;
            let planner = Planner {
                dmp: &world.dmp,
                predictor: &*chain,
                options,
            };
            let plan = planner.plan(&world.request)?;
            Ok((world, plan))
        })
        .py_err()?;
    let perceptions = world
        .perceptions
        .iter()
        .map(|p| PyPerception::new(py, p, None))
        .collect::<PyResult<Vec<_>>>()?;
    PyPlan::new(py, &plan, perceptions)
}
