//! The regressor chain of Sec. IV-C: from the P-plane section `lambda'` (and optionally a
//! requested clearance `Delta`) to the parameters `(alpha, psi, kappa)` of the dead-zone-free
//! coupling term, eq. (8).
//!
//! The chain is `Y1: h -> kappa`, `Y2: (h, kappa) -> psi`, `Y3: (h, kappa, psi) -> alpha` with
//! `h = (lambda'_1, lambda'_2)` for `RC(lambda')` or `h = (lambda'_1, lambda'_2, Delta)` for
//! `RC(lambda', Delta)`; each `Y_i` feeds the previous predictions forward.
//!
//! **Domain.** The networks were trained on a bounded set of sections and clearances (the
//! ranges recorded in the model file). An input outside it is clamped to it before the
//! prediction, so the result stays a parameter set the sweep actually saw behave; the clamp is
//! reported by [`RegressorChain::predict_flagged`]. Outputs are bounded by construction (a
//! logistic output mapped to the training targets' range).

#[cfg(feature = "io")]
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::decision::Section;
use crate::decision::model::{
    ChainModel, ModelFile, Normaliser, Regressor, SECTION_CLEARANCE_INPUTS, SECTION_INPUTS,
};
use crate::error::{Error, Result};

/// The shipped default model (trained by `swerve train` on the paper's sweep).
const EMBEDDED_MODEL: &str = include_str!("../../models/regressor_chain.json");

/// The parameters of the dead-zone-free coupling term, eq. (8).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CouplingParameters {
    /// Strength `alpha`.
    pub alpha: f64,
    /// Heading width `psi` (rad).
    pub psi: f64,
    /// Distance decay `kappa` (1/m^2).
    pub kappa: f64,
}

/// Which inputs of a prediction lay outside the trained domain and were clamped to it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DomainClamp {
    /// `lambda'_1` or `lambda'_2` was clamped.
    pub section: bool,
    /// `Delta` was clamped.
    pub clearance: bool,
}

impl DomainClamp {
    /// Whether any input was clamped.
    pub fn any(&self) -> bool {
        self.section || self.clearance
    }
}

/// Most inputs of one regressor: `lambda'_1, lambda'_2, Delta, kappa, psi`.
const MAX_INPUTS: usize = SECTION_CLEARANCE_INPUTS.len() + 2;

/// One regressor's normalisations, precomputed.
#[derive(Debug, Clone, Copy)]
struct Prepared {
    inputs: [Normaliser; MAX_INPUTS],
    target: Normaliser,
}

impl Prepared {
    fn new(r: &Regressor) -> Self {
        let mut inputs = [r.target.normaliser(); MAX_INPUTS];
        for (slot, q) in inputs.iter_mut().zip(&r.inputs) {
            *slot = q.normaliser();
        }
        Self {
            inputs,
            target: r.target.normaliser(),
        }
    }
}

/// Both regressor chains of a model file, validated, ready to predict.
#[derive(Debug, Clone)]
pub struct RegressorChain {
    model: ModelFile,
    /// `(kappa, psi, alpha)` regressors of `RC(lambda')` and of `RC(lambda', Delta)`.
    prepared: [[Prepared; 3]; 2],
}

impl RegressorChain {
    /// Wraps a validated model file.
    pub fn from_model(model: ModelFile) -> Self {
        let prepare = |c: &ChainModel| [&c.kappa, &c.psi, &c.alpha].map(Prepared::new);
        Self {
            prepared: [prepare(&model.section), prepare(&model.section_clearance)],
            model,
        }
    }

    /// Parses and validates a model file's text.
    pub fn from_json(text: &str, origin: &str) -> Result<Self> {
        ModelFile::from_json(text, origin).map(Self::from_model)
    }

    /// Loads a model file.
    #[cfg(feature = "io")]
    pub fn load(path: &Path) -> Result<Self> {
        ModelFile::load(path).map(Self::from_model)
    }

    /// The model shipped with the library (`crates/swerve/models/regressor_chain.json`, embedded at build
    /// time): works with no file around.
    pub fn embedded_default() -> Result<Self> {
        Self::from_json(EMBEDDED_MODEL, "embedded models/regressor_chain.json")
    }

    /// The underlying model file (provenance, metrics).
    pub fn model(&self) -> &ModelFile {
        &self.model
    }

    /// Coupling parameters for a section `lambda'` and, if given, a
    /// requested clearance `Delta` (m): `RC(lambda', Delta)` with a clearance, `RC(lambda')`
    /// without. Inputs outside the trained domain are clamped (see the module docs); no
    /// allocation.
    pub fn predict(&self, section: Section, clearance: Option<f64>) -> Result<CouplingParameters> {
        self.predict_flagged(section, clearance).map(|(p, _)| p)
    }

    /// As [`RegressorChain::predict`], also saying which inputs were clamped.
    pub fn predict_flagged(
        &self,
        section: Section,
        clearance: Option<f64>,
    ) -> Result<(CouplingParameters, DomainClamp)> {
        let (l1, l2) = (section.along, section.across);
        if !(l1.is_finite() && l2.is_finite() && l1 > 0.0 && l2 > 0.0) {
            return Err(Error::invalid(
                "section",
                format!("semi-axes must be finite and positive, got ({l1}, {l2})"),
            ));
        }
        // physical inputs, completed with each prediction along the chain
        let mut raw = [l1, l2, 0.0, 0.0, 0.0, 0.0];
        let (chain, prepared, h) = match clearance {
            None => (&self.model.section, &self.prepared[0], SECTION_INPUTS.len()),
            Some(delta) => {
                if !delta.is_finite() {
                    return Err(Error::invalid(
                        "clearance",
                        format!("must be finite, got {delta}"),
                    ));
                }
                raw[2] = delta;
                (
                    &self.model.section_clearance,
                    &self.prepared[1],
                    SECTION_CLEARANCE_INPUTS.len(),
                )
            }
        };
        let mut clamp = DomainClamp::default();
        for (j, &v) in raw[..h].iter().enumerate() {
            let clamped = prepared[0].inputs[j].input(v).1;
            if j < 2 {
                clamp.section |= clamped;
            } else {
                clamp.clearance |= clamped;
            }
        }
        let networks = [
            &chain.kappa.network,
            &chain.psi.network,
            &chain.alpha.network,
        ];
        let mut x = [0.0; MAX_INPUTS];
        for (k, (p, network)) in prepared.iter().zip(networks).enumerate() {
            let n = h + k;
            for j in 0..n {
                x[j] = p.inputs[j].input(raw[j]).0;
            }
            raw[n] = p.target.output(network.forward(&x[..n]).clamp(0.0, 1.0));
        }
        let (kappa, psi, alpha) = (raw[h], raw[h + 1], raw[h + 2]);
        Ok((CouplingParameters { alpha, psi, kappa }, clamp))
    }
}
