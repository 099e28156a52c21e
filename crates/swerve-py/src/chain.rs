//! `swerve.RegressorChain` and `swerve.CouplingParameters`: the regressor chain of Sec. IV-C,
//! from a P-plane section `lambda'` (and a requested clearance `Delta`) to the parameters
//! `(alpha, psi, kappa)` of the dead-zone-free coupling term, eq. (8).

use std::sync::{Arc, OnceLock};

use pyo3::prelude::*;
use swerve::decision::Section;
use swerve::decision::regressor_chain::{CouplingParameters, RegressorChain};

use crate::errors::{ToPyResult, invalid};

/// The regressor chain ``Y1: h -> kappa``, ``Y2: (h, kappa) -> psi``,
/// ``Y3: (h, kappa, psi) -> alpha`` of Sec. IV-C.
///
/// :meth:`RegressorChain.default` is the model shipped with the library;
/// :meth:`RegressorChain.load` reads one written by ``swerve train``.
#[pyclass(frozen, module = "swerve", name = "RegressorChain")]
pub struct PyRegressorChain {
    /// The library's chain, shared with the planners made from it.
    pub inner: Arc<RegressorChain>,
}

impl PyRegressorChain {
    /// The chain of an optional `chain=` argument: the given one, or the shipped model.
    pub fn or_default(chain: Option<&Bound<'_, PyAny>>) -> PyResult<Arc<RegressorChain>> {
        match chain {
            Some(c) => c
                .cast::<PyRegressorChain>()
                .map(|c| c.get().inner.clone())
                .map_err(|_| {
                    invalid(
                        "chain",
                        format!("expected a swerve.RegressorChain, got {c}"),
                    )
                }),
            None => shipped(),
        }
    }
}

/// The shipped model, parsed once per process (its JSON takes longer to read than a plan).
fn shipped() -> PyResult<Arc<RegressorChain>> {
    static SHIPPED: OnceLock<Arc<RegressorChain>> = OnceLock::new();
    if let Some(chain) = SHIPPED.get() {
        return Ok(chain.clone());
    }
    let chain = Arc::new(RegressorChain::embedded_default().py_err()?);
    Ok(SHIPPED.get_or_init(|| chain).clone())
}

#[pymethods]
impl PyRegressorChain {
    /// The model shipped with the library (trained on the paper's sweep).
    #[staticmethod]
    fn default() -> PyResult<Self> {
        Ok(Self { inner: shipped()? })
    }

    /// A model file written by ``swerve train``.
    #[staticmethod]
    fn load(path: std::path::PathBuf) -> PyResult<Self> {
        let inner = Arc::new(RegressorChain::load(&path).py_err()?);
        Ok(Self { inner })
    }

    /// ``(alpha, psi, kappa)`` for the section half-extents ``(lambda'_1, lambda'_2)`` (m)
    /// and, if given, the requested clearance ``Delta`` (m): ``RC(lambda', Delta)`` with a
    /// clearance, ``RC(lambda')`` without. Inputs outside the trained domain are clamped to
    /// it.
    #[pyo3(signature = (section, clearance = None))]
    fn predict(
        &self,
        section: (f64, f64),
        clearance: Option<f64>,
    ) -> PyResult<PyCouplingParameters> {
        let p = self
            .inner
            .predict(Section::from(section), clearance)
            .py_err()?;
        Ok(PyCouplingParameters::from(p))
    }

    fn __repr__(&self) -> String {
        "RegressorChain(...)".into()
    }
}

/// The parameters of the dead-zone-free coupling term, eq. (8).
#[pyclass(frozen, module = "swerve", name = "CouplingParameters")]
#[derive(Clone, Copy)]
pub struct PyCouplingParameters {
    /// Strength ``alpha``.
    #[pyo3(get)]
    pub alpha: f64,
    /// Heading width ``psi`` (rad).
    #[pyo3(get)]
    pub psi: f64,
    /// Distance decay ``kappa`` (1/m^2).
    #[pyo3(get)]
    pub kappa: f64,
}

impl From<CouplingParameters> for PyCouplingParameters {
    fn from(p: CouplingParameters) -> Self {
        Self {
            alpha: p.alpha,
            psi: p.psi,
            kappa: p.kappa,
        }
    }
}

#[pymethods]
impl PyCouplingParameters {
    fn __repr__(&self) -> String {
        format!(
            "CouplingParameters(alpha={}, psi={}, kappa={})",
            self.alpha, self.psi, self.kappa
        )
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.cast::<PyCouplingParameters>().is_ok_and(|o| {
            let o = o.get();
            (o.alpha, o.psi, o.kappa) == (self.alpha, self.psi, self.kappa)
        })
    }
}
