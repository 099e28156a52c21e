//! The regressor-chain model file (docs/design.md §4): versioned, self-describing JSON.
//!
//! A file holds both chains of Sec. IV-C, `RC(lambda')` (inputs `lambda'_1, lambda'_2`) and
//! `RC(lambda', Delta)` (inputs `lambda'_1, lambda'_2, Delta`), each the ordered chain
//! `Y1: h -> kappa`, `Y2: (h, kappa) -> psi`, `Y3: (h, kappa, psi) -> alpha` of small
//! multilayer perceptrons, with everything needed to use and to trust them:
//! * `format` (`"swerve-regressor-chain"`) and `format_version` ([`FORMAT_VERSION`]);
//! * per network the layer sizes, activations, weights (row-major, `outputs x inputs`) and
//!   biases;
//! * per input and target the transform (linear or log) and the min-max range used to
//!   normalise it: inputs map to `[-1, 1]`, the bounded (logistic) output maps from `(0, 1)`
//!   back to the target's range, so a prediction never leaves the range of the training data;
//! * the provenance: the sweep's grid, seed and sections, the DMP settings, and the training
//!   metrics (Table I), kept as free-form JSON for people and tools.
//!
//! [`ModelFile::from_json`] checks all of it: a truncated or corrupted file, a wrong format or
//! version, inconsistent layer sizes, non-finite weights or networks wider than [`MAX_WIDTH`]
//! are errors that say what is wrong.

#[cfg(feature = "io")]
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
#[cfg(feature = "io")]
use crate::io::limits::{InputKind, ReadLimits, read_bounded_string};

/// The `format` field of a model file.
pub const FORMAT: &str = "swerve-regressor-chain";
/// The version of the format this build reads and writes.
pub const FORMAT_VERSION: u32 = 1;
/// Widest layer a model may have (inference works in fixed stack buffers of this size).
pub const MAX_WIDTH: usize = 32;
/// Most layers a network may have.
pub const MAX_LAYERS: usize = 8;

/// The activation of a layer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Activation {
    /// Hyperbolic tangent sigmoid (hidden layers).
    Tanh,
    /// Log-sigmoid `1 / (1 + exp(-x))`, the bounded output of Sec. IV-C.
    Logistic,
    /// Identity.
    Linear,
}

impl Activation {
    /// Applies the activation.
    ///
    /// `tanh` is evaluated as `1 - 2 / (exp(2x) + 1)` (saturated to `+-1` beyond `|x| > 20`,
    /// where `1 - tanh` is below 1e-17): half the cost of the library's `tanh`, within 3e-16
    /// of it (an absolute error, negligible for a network). Training uses the same function.
    #[inline]
    pub fn apply(self, x: f64) -> f64 {
        match self {
            Activation::Tanh => {
                if x.abs() > 20.0 {
                    x.signum()
                } else {
                    1.0 - 2.0 / ((2.0 * x).exp() + 1.0)
                }
            }
            Activation::Logistic => 1.0 / (1.0 + (-x).exp()),
            Activation::Linear => x,
        }
    }
}

/// A fully connected layer `a = act(W x + b)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DenseLayer {
    /// Input width.
    pub inputs: usize,
    /// Output width.
    pub outputs: usize,
    /// Activation.
    pub activation: Activation,
    /// `outputs x inputs`, row-major.
    pub weights: Vec<f64>,
    /// `outputs`.
    pub biases: Vec<f64>,
}

/// A multilayer perceptron with one output.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Network {
    /// Layers from input to output.
    pub layers: Vec<DenseLayer>,
}

impl Network {
    /// Checks sizes and values; `inputs` is the expected input width.
    pub fn validate(&self, inputs: usize, origin: &str) -> Result<()> {
        let bad = |why: String| Error::format("model file", origin.to_string(), why);
        if self.layers.is_empty() || self.layers.len() > MAX_LAYERS {
            return Err(bad(format!(
                "a network needs 1 to {MAX_LAYERS} layers, has {}",
                self.layers.len()
            )));
        }
        let mut width = inputs;
        for (i, layer) in self.layers.iter().enumerate() {
            if layer.inputs != width {
                return Err(bad(format!(
                    "layer {i} takes {} inputs but receives {width}",
                    layer.inputs
                )));
            }
            if layer.outputs == 0 || layer.outputs > MAX_WIDTH {
                return Err(bad(format!(
                    "layer {i} has {} outputs (allowed 1 to {MAX_WIDTH})",
                    layer.outputs
                )));
            }
            if layer.weights.len() != layer.inputs * layer.outputs
                || layer.biases.len() != layer.outputs
            {
                return Err(bad(format!(
                    "layer {i} is {}x{} but holds {} weights and {} biases",
                    layer.outputs,
                    layer.inputs,
                    layer.weights.len(),
                    layer.biases.len()
                )));
            }
            if let Some(v) = layer
                .weights
                .iter()
                .chain(&layer.biases)
                .find(|v| !v.is_finite())
            {
                return Err(bad(format!("layer {i} holds a non-finite value {v}")));
            }
            width = layer.outputs;
        }
        if width != 1 {
            return Err(bad(format!("the last layer has {width} outputs, needs 1")));
        }
        Ok(())
    }

    /// The network's output for `x` (normalised inputs), without allocating.
    ///
    /// The network must have been validated ([`Network::validate`]) for `x.len()` inputs.
    pub fn forward(&self, x: &[f64]) -> f64 {
        let mut buffers = [[0.0; MAX_WIDTH]; 2];
        buffers[0][..x.len()].copy_from_slice(x);
        let mut current = 0;
        for layer in &self.layers {
            let [first, second] = &mut buffers;
            let (input, output) = if current == 0 {
                (&first[..layer.inputs], &mut second[..layer.outputs])
            } else {
                (&second[..layer.inputs], &mut first[..layer.outputs])
            };
            for (o, out) in output.iter_mut().enumerate() {
                let row = &layer.weights[o * layer.inputs..(o + 1) * layer.inputs];
                let z = row
                    .iter()
                    .zip(input)
                    .fold(layer.biases[o], |acc, (w, v)| acc + w * v);
                *out = layer.activation.apply(z);
            }
            current = 1 - current;
        }
        buffers[current][0]
    }
}

/// How a quantity is transformed before min-max normalisation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Scale {
    /// The value itself.
    Linear,
    /// Its natural logarithm (for quantities swept on a log grid).
    Log,
}

/// A named quantity with its transform and range (physical units).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Quantity {
    /// `lambda1`, `lambda2`, `clearance`, `kappa`, `psi` or `alpha`.
    pub name: String,
    /// Transform before normalisation.
    pub scale: Scale,
    /// Smallest value of the training data.
    pub min: f64,
    /// Largest value of the training data.
    pub max: f64,
}

impl Quantity {
    fn validate(&self, origin: &str) -> Result<()> {
        let ok = self.min.is_finite()
            && self.max.is_finite()
            && self.min < self.max
            && (self.scale == Scale::Linear || self.min > 0.0);
        if ok {
            Ok(())
        } else {
            Err(Error::format(
                "model file",
                origin.to_string(),
                format!(
                    "`{}` needs a finite range min < max (min > 0 on a log scale), got [{}, {}]",
                    self.name, self.min, self.max
                ),
            ))
        }
    }

    /// The min-max normalisation of this quantity, its constants precomputed.
    pub fn normaliser(&self) -> Normaliser {
        let t = |v: f64| match self.scale {
            Scale::Linear => v,
            Scale::Log => v.ln(),
        };
        Normaliser {
            scale: self.scale,
            min: self.min,
            max: self.max,
            lo: t(self.min),
            span: t(self.max) - t(self.min),
        }
    }
}

/// The min-max normalisation of a [`Quantity`] (transform, then affine map).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Normaliser {
    scale: Scale,
    min: f64,
    max: f64,
    /// Transformed `min`.
    lo: f64,
    /// Transformed `max` minus transformed `min`.
    span: f64,
}

impl Normaliser {
    #[inline]
    fn transform(&self, v: f64) -> f64 {
        match self.scale {
            Scale::Linear => v,
            Scale::Log => v.ln(),
        }
    }

    /// `v` clamped to the range and mapped to `[-1, 1]`; the flag says whether it was clamped.
    #[inline]
    pub fn input(&self, v: f64) -> (f64, bool) {
        let c = v.clamp(self.min, self.max);
        (
            2.0 * (self.transform(c) - self.lo) / self.span - 1.0,
            c != v,
        )
    }

    /// The physical value for a normalised output `u` in `[0, 1]` (clamped to the range
    /// against rounding).
    #[inline]
    pub fn output(&self, u: f64) -> f64 {
        let t = self.lo + u * self.span;
        let v = match self.scale {
            Scale::Linear => t,
            Scale::Log => t.exp(),
        };
        v.clamp(self.min, self.max)
    }

    /// `v` mapped to `[0, 1]` (the training target of a logistic output).
    pub fn target(&self, v: f64) -> f64 {
        (self.transform(v) - self.lo) / self.span
    }
}

/// One regressor `Y_i` of the chain: a network with its input and target scalings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Regressor {
    /// The inputs, in order.
    pub inputs: Vec<Quantity>,
    /// The target.
    pub target: Quantity,
    /// The network (logistic output: the prediction stays in the target's range).
    pub network: Network,
}

impl Regressor {
    fn validate(&self, names: &[&str], target: &str, origin: &str) -> Result<()> {
        let got: Vec<&str> = self.inputs.iter().map(|q| q.name.as_str()).collect();
        if got != names || self.target.name != target {
            return Err(Error::format(
                "model file",
                origin.to_string(),
                format!(
                    "expected a regressor {names:?} -> {target}, found {got:?} -> {}",
                    self.target.name
                ),
            ));
        }
        for q in self.inputs.iter().chain(std::iter::once(&self.target)) {
            q.validate(origin)?;
        }
        let last = self.network.layers.last();
        if last.is_some_and(|l| l.activation != Activation::Logistic) {
            return Err(Error::format(
                "model file",
                origin.to_string(),
                "the output layer must be logistic (bounded output)",
            ));
        }
        self.network.validate(self.inputs.len(), origin)
    }
}

/// One regressor chain `(Y1, Y2, Y3)` of Sec. IV-C.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChainModel {
    /// `Y1: h -> kappa`.
    pub kappa: Regressor,
    /// `Y2: (h, kappa) -> psi`.
    pub psi: Regressor,
    /// `Y3: (h, kappa, psi) -> alpha`.
    pub alpha: Regressor,
}

impl ChainModel {
    /// Checks the chain for the descriptor `h` (input names).
    pub fn validate(&self, h: &[&str], origin: &str) -> Result<()> {
        let mut names: Vec<&str> = h.to_vec();
        self.kappa
            .validate(&names, "kappa", &format!("{origin}.kappa"))?;
        names.push("kappa");
        self.psi.validate(&names, "psi", &format!("{origin}.psi"))?;
        names.push("psi");
        self.alpha
            .validate(&names, "alpha", &format!("{origin}.alpha"))
    }
}

/// Input names of `RC(lambda')`.
pub const SECTION_INPUTS: [&str; 2] = ["lambda1", "lambda2"];
/// Input names of `RC(lambda', Delta)`.
pub const SECTION_CLEARANCE_INPUTS: [&str; 3] = ["lambda1", "lambda2", "clearance"];

/// The whole model file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelFile {
    /// Always [`FORMAT`].
    pub format: String,
    /// Always [`FORMAT_VERSION`] for files this build reads.
    pub format_version: u32,
    /// `RC(lambda')`.
    pub section: ChainModel,
    /// `RC(lambda', Delta)`.
    pub section_clearance: ChainModel,
    /// The sweep the chains were trained on.
    pub sweep: SweepProvenance,
    /// How the chains were trained and how well they do (Table I and rollout checks).
    pub training: serde_json::Value,
}

/// Where the training data came from (Sec. V-A).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepProvenance {
    /// Master seed of the sweep.
    pub seed: u64,
    /// The section ellipses `(lambda'_1, lambda'_2)`, in sweep order.
    pub sections: Vec<[f64; 2]>,
    /// The `(alpha, psi, kappa)` grid and the DMP settings, as the sweep recorded them.
    pub settings: serde_json::Value,
}

impl ModelFile {
    /// Parses and validates a model file; `origin` names it in errors (e.g. its path).
    pub fn from_json(text: &str, origin: &str) -> Result<Self> {
        let value: serde_json::Value = serde_json::from_str(text).map_err(|e| {
            Error::format(
                "model file",
                origin.to_string(),
                format!("not valid JSON: {e}"),
            )
        })?;
        let format = value.get("format").and_then(|v| v.as_str());
        if format != Some(FORMAT) {
            return Err(Error::format(
                "model file",
                origin.to_string(),
                format!("`format` is {format:?}, expected \"{FORMAT}\""),
            ));
        }
        let version = value.get("format_version").and_then(|v| v.as_u64());
        if version != Some(u64::from(FORMAT_VERSION)) {
            return Err(Error::format(
                "model file",
                origin.to_string(),
                format!(
                    "`format_version` is {version:?}; this build reads version {FORMAT_VERSION}"
                ),
            ));
        }
        let model: ModelFile = serde_json::from_value(value).map_err(|e| {
            Error::format(
                "model file",
                origin.to_string(),
                format!("bad content: {e}"),
            )
        })?;
        model
            .section
            .validate(&SECTION_INPUTS, &format!("{origin}: section"))?;
        model.section_clearance.validate(
            &SECTION_CLEARANCE_INPUTS,
            &format!("{origin}: section_clearance"),
        )?;
        Ok(model)
    }

    #[cfg(feature = "io")]
    /// Reads and validates a model file (a regular file of at most
    /// [`ReadLimits::model`] bytes).
    pub fn load(path: &Path) -> Result<Self> {
        let limit = ReadLimits::default().model;
        let text = read_bounded_string(path, InputKind::Model, limit)?;
        Self::from_json(&text, &path.display().to_string())
    }

    /// The file's JSON text (pretty-printed).
    pub fn to_json(&self) -> Result<String> {
        serde_json::to_string_pretty(self)
            .map_err(|e| Error::format("model file", "serialisation", e.to_string()))
    }
}
