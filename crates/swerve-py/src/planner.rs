//! `swerve.Planner`: the whole framework of Fig. 1 for ellipsoidal obstacles, a DMP and a
//! regressor chain with the planner's options; `Planner.plan` is the library's
//! `Planner::plan` on a request made of Python values, run with the GIL released.
//!
//! The options are keyword arguments named as the library's `PlannerOptions` fields, on top
//! of the library's defaults, or of the paper's open-loop method with `paper=True`. The other
//! files that build a planner (`swerve.plan` of a scene, `swerve.OnlineAvoidance`) take them
//! from [`options`] and their requests from [`request`].

use std::sync::Arc;

use pyo3::prelude::*;
use pyo3::types::PyDict;
use swerve::action::dmp::{Dmp, DmpParams};
use swerve::decision::cost_rings::{TableConstraint, Workspace};
use swerve::decision::regressor_chain::RegressorChain;
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve::planner::{
    BarrierOptions, HOLD_FACTOR, PlanRequest, Planner, PlannerOptions, ReachBand,
};

use crate::arrays::vector3;
use crate::chain::PyRegressorChain;
use crate::dmp::PyDmp;
use crate::ellipsoid::{PyEllipsoid, type_name};
use crate::errors::{ToPyResult, invalid};
use crate::perception::PyTablePlane;
use crate::plan::{PyPlan, PyTable};

/// The planner's options from keyword arguments (`paper`, `directions`, `time_scaling`,
/// `refinement`, `route_retries`, `engage_only_needed`, `guide_only_needed`,
/// `equivalent_section`, `path_relative`, `goal_release`, `goal_plane`, `rejoin`, `barrier`, `reach`,
/// `hold`: the fields of `PlannerOptions`, the last three on or off with their defaults,
/// `hold` also a factor); an unknown key is an error naming it.
pub fn options(kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<PlannerOptions> {
    let Some(kwargs) = kwargs else {
        return Ok(PlannerOptions::default());
    };
    let paper = match kwargs.get_item("paper")? {
        Some(v) => v
            .extract::<bool>()
            .map_err(|_| invalid("paper", "expected a bool"))?,
        None => false,
    };
    let mut o = if paper {
        PlannerOptions::paper()
    } else {
        PlannerOptions::default()
    };
    for (key, value) in kwargs.iter() {
        let key: String = key.extract()?;
        let count = |v: &Bound<'_, PyAny>| {
            v.extract::<usize>()
                .map_err(|_| invalid(&key, format!("expected a non-negative integer, got {v}")))
        };
        let flag = |v: &Bound<'_, PyAny>| {
            v.extract::<bool>()
                .map_err(|_| invalid(&key, format!("expected a bool, got {v}")))
        };
        match key.as_str() {
            "paper" => {}
            "directions" => o.directions = count(&value)?,
            "refinement" => o.refinement = count(&value)?,
            "route_retries" => o.route_retries = count(&value)?,
            "time_scaling" => o.time_scaling = flag(&value)?,
            "engage_only_needed" => o.engage_only_needed = flag(&value)?,
            "guide_only_needed" => o.guide_only_needed = flag(&value)?,
            "equivalent_section" => o.equivalent_section = flag(&value)?,
            "path_relative" => o.path_relative = flag(&value)?,
            "goal_release" => o.goal_release = flag(&value)?,
            "goal_plane" => o.goal_plane = flag(&value)?,
            "rejoin" => o.rejoin = flag(&value)?,
            "barrier" => o.barrier = flag(&value)?.then(BarrierOptions::default),
            "reach" => o.reach = flag(&value)?.then(ReachBand::default),
            "hold" => o.hold = hold(&value)?,
            other => {
                return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                    "unknown planner option {other:?} (expected paper, directions, time_scaling, \
                     refinement, route_retries, engage_only_needed, guide_only_needed, \
                     equivalent_section, path_relative, goal_release, goal_plane, rejoin, barrier, \
                     reach or hold)"
                )));
            }
        }
    }
    Ok(o)
}

/// The `hold` option: `None` or `False` for none, `True` for the default factor, or the
/// factor (a number >= 1).
fn hold(v: &Bound<'_, PyAny>) -> PyResult<Option<f64>> {
    if v.is_none() {
        return Ok(None);
    }
    if let Ok(on) = v.extract::<bool>() {
        return Ok(on.then_some(HOLD_FACTOR));
    }
    match v.extract::<f64>() {
        Ok(f) if f.is_finite() && f >= 1.0 => Ok(Some(f)),
        _ => Err(invalid(
            "hold",
            format!("expected None, a bool or a factor >= 1, got {v}"),
        )),
    }
}

/// The obstacles of a Python iterable of `Ellipsoid`s.
pub fn ellipsoids(obstacles: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<Ellipsoid>> {
    let Some(obstacles) = obstacles else {
        return Ok(Vec::new());
    };
    let items = obstacles.try_iter().map_err(|_| {
        invalid(
            "obstacles",
            format!(
                "expected a list of swerve.Ellipsoid, got {}",
                type_name(obstacles)
            ),
        )
    })?;
    items
        .enumerate()
        .map(|(i, item)| PyEllipsoid::extract_from(&item?, &format!("obstacles[{i}]")))
        .collect()
}

/// A table of a Python value: a `swerve.Table`, a perceived `swerve.TablePlane` (margin 0),
/// or a mapping with `normal`, `offset` and optionally `margin`.
pub fn table(obj: &Bound<'_, PyAny>) -> PyResult<TableConstraint> {
    if let Ok(t) = obj.cast::<PyTable>() {
        return Ok(t.get().inner);
    }
    if let Ok(t) = obj.cast::<PyTablePlane>() {
        let t = t.get().inner;
        return TableConstraint::new(t.normal, t.offset, 0.0).py_err();
    }
    let get = |key: &str| obj.get_item(key).ok();
    let (Some(normal), Some(offset)) = (get("normal"), get("offset")) else {
        return Err(invalid(
            "table",
            format!(
                "expected a swerve.Table, a swerve.TablePlane or a dict with \"normal\" and \
                 \"offset\" (and \"margin\"), got {obj}"
            ),
        ));
    };
    let offset: f64 = offset
        .extract()
        .map_err(|_| invalid("table.offset", format!("expected a number, got {offset}")))?;
    let margin: f64 = match get("margin") {
        Some(m) => m
            .extract()
            .map_err(|_| invalid("table.margin", format!("expected a number, got {m}")))?,
        None => 0.0,
    };
    TableConstraint::new(vector3(&normal, "table.normal")?, offset, margin).py_err()
}

/// A workspace of a mapping with the scene file's keys: `{"type": "box", "min", "max"}` or
/// `{"type": "sphere", "center", "radius"}`.
pub fn workspace(obj: &Bound<'_, PyAny>) -> PyResult<Workspace> {
    let text: String = obj
        .py()
        .import("json")?
        .call_method1("dumps", (obj,))
        .and_then(|t| t.extract())
        .map_err(|e| {
            invalid(
                "workspace",
                format!("expected a dict with the scene file's keys: {e}"),
            )
        })?;
    let w: Workspace = serde_json::from_str(&text).map_err(|e| invalid("workspace", e))?;
    w.validate().py_err()?;
    Ok(w)
}

/// The request of Python values (world frame).
pub fn request(
    start: &Bound<'_, PyAny>,
    goal: &Bound<'_, PyAny>,
    obstacles: Option<&Bound<'_, PyAny>>,
    clearance: f64,
    table: Option<&Bound<'_, PyAny>>,
    workspace: Option<&Bound<'_, PyAny>>,
) -> PyResult<PlanRequest> {
    Ok(PlanRequest {
        start: vector3(start, "start")?,
        goal: vector3(goal, "goal")?,
        requested_clearance: clearance,
        obstacles: ellipsoids(obstacles)?,
        table: table.map(self::table).transpose()?,
        workspace: workspace.map(self::workspace).transpose()?,
    })
}

/// The DMP of an optional `dmp=` argument: the given one, or the default straight line.
pub fn dmp_or_default(dmp: Option<&Bound<'_, PyAny>>) -> PyResult<Dmp> {
    match dmp {
        Some(d) => d
            .cast::<PyDmp>()
            .map(|d| d.get().inner.clone())
            .map_err(|_| {
                invalid(
                    "dmp",
                    format!("expected a swerve.Dmp, got {}", type_name(d)),
                )
            }),
        None => Dmp::straight_line(DmpParams::default()).py_err(),
    }
}

/// The planner (Fig. 1): a DMP, a regressor chain and the options.
///
/// Args:
///     dmp: the movement primitive (default: :meth:`Dmp.straight_line`).
///     chain: the parameter predictor (default: :meth:`RegressorChain.default`).
///     paper: start from the paper's open-loop method (every obstacle engaged and guided, no
///         refinement or route retries) instead of the library's defaults.
///     directions: directions of each cost ring (72).
///     time_scaling: scale the duration by the detour length, Sec. IV-E (True).
///     refinement: plan-time corrections of the requested clearance (4; 0 = open loop).
///     route_retries: retries round another side of a colliding obstacle (2).
///     engage_only_needed: engage only obstacles the unmodulated path passes too close (True).
///     guide_only_needed: add heading guidance only where the route is not the reactive
///         side (True).
///     equivalent_section: describe a single engaged obstacle by its equivalent centred
///         section (True).
#[pyclass(frozen, module = "swerve", name = "Planner")]
pub struct PyPlanner {
    dmp: Dmp,
    chain: Arc<RegressorChain>,
    options: PlannerOptions,
}

#[pymethods]
impl PyPlanner {
    #[new]
    #[pyo3(signature = (dmp = None, chain = None, **options))]
    fn new(
        dmp: Option<&Bound<'_, PyAny>>,
        chain: Option<&Bound<'_, PyAny>>,
        options: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        Ok(Self {
            dmp: dmp_or_default(dmp)?,
            chain: PyRegressorChain::or_default(chain)?,
            options: self::options(options)?,
        })
    }

    /// Plans from ``start`` to ``goal`` (world frame) past ``obstacles`` (unified
    /// system-obstacle ``Ellipsoid``s, already dilated by the end-effector), keeping
    /// ``clearance`` (m), above ``table`` and inside ``workspace`` if given.
    ///
    /// Raises:
    ///     ValueError: non-finite values, start = goal, the start or the goal inside an
    ///         obstacle.
    #[pyo3(signature = (start, goal, obstacles = None, *, clearance = 0.15, table = None, workspace = None))]
    #[allow(clippy::too_many_arguments)]
    fn plan(
        &self,
        py: Python<'_>,
        start: &Bound<'_, PyAny>,
        goal: &Bound<'_, PyAny>,
        obstacles: Option<&Bound<'_, PyAny>>,
        clearance: f64,
        table: Option<&Bound<'_, PyAny>>,
        workspace: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyPlan> {
        let request = request(start, goal, obstacles, clearance, table, workspace)?;
        let planner = Planner {
            dmp: &self.dmp,
            predictor: &*self.chain,
            options: self.options,
        };
        let plan = py.detach(|| planner.plan(&request)).py_err()?;
        PyPlan::new(py, &plan, Vec::new())
    }

    fn __repr__(&self) -> String {
        let o = &self.options;
        format!(
            "Planner(directions={}, time_scaling={}, refinement={}, route_retries={}, \
             engage_only_needed={}, guide_only_needed={}, equivalent_section={})",
            o.directions,
            py_bool(o.time_scaling),
            o.refinement,
            o.route_retries,
            py_bool(o.engage_only_needed),
            py_bool(o.guide_only_needed),
            py_bool(o.equivalent_section)
        )
    }
}

/// `True` / `False`, as Python prints a bool.
pub fn py_bool(b: bool) -> &'static str {
    if b { "True" } else { "False" }
}
