//! The multilayer perceptron of each regressor `Y_i` (Sec. IV-C), as a function of a flat
//! parameter vector so that Levenberg-Marquardt can work on it: `tanh` hidden layers and a
//! log-sigmoid (logistic) output, the bounded output on min-max-normalised targets.
//!
//! Parameter layout: layer by layer, first the `outputs x inputs` weights (row-major), then the
//! `outputs` biases: the same layout as [`swerve::decision::model::DenseLayer`], so
//! [`Mlp::to_network`] is a copy.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use swerve::decision::model::{Activation, DenseLayer, MAX_LAYERS, MAX_WIDTH, Network};
use swerve::{Error, Result};

use crate::lm::LeastSquares;

/// The architecture: input width, hidden widths, one output.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Mlp {
    sizes: Vec<usize>,
}

/// Per-sample work buffers of [`Mlp::output_and_gradient`] (allocated once per chunk).
pub struct Scratch {
    activations: Vec<Vec<f64>>,
    deltas: Vec<Vec<f64>>,
}

impl Mlp {
    /// `inputs -> hidden[0] -> ... -> 1`.
    pub fn new(inputs: usize, hidden: &[usize]) -> Result<Self> {
        let mut sizes = vec![inputs];
        sizes.extend_from_slice(hidden);
        sizes.push(1);
        if sizes.iter().any(|&s| s == 0 || s > MAX_WIDTH) || sizes.len() > MAX_LAYERS + 1 {
            return Err(Error::invalid(
                "network sizes",
                format!(
                    "every width must be in 1..={MAX_WIDTH} and at most {MAX_LAYERS} layers, got {sizes:?}"
                ),
            ));
        }
        Ok(Self { sizes })
    }

    /// Number of parameters (weights and biases).
    pub fn n_params(&self) -> usize {
        self.sizes.windows(2).map(|w| w[1] * (w[0] + 1)).sum()
    }

    /// Input width.
    pub fn inputs(&self) -> usize {
        self.sizes[0]
    }

    /// Random initial parameters: Glorot-uniform weights, zero biases.
    pub fn initial_parameters(&self, rng: &mut ChaCha8Rng) -> Vec<f64> {
        let mut p = Vec::with_capacity(self.n_params());
        for w in self.sizes.windows(2) {
            let limit = (6.0 / (w[0] + w[1]) as f64).sqrt();
            for _ in 0..w[0] * w[1] {
                p.push(rng.random_range(-limit..limit));
            }
            p.extend(std::iter::repeat_n(0.0, w[1]));
        }
        p
    }

    /// Work buffers for this architecture.
    pub fn scratch(&self) -> Scratch {
        Scratch {
            activations: self.sizes.iter().map(|&s| vec![0.0; s]).collect(),
            deltas: self.sizes.iter().map(|&s| vec![0.0; s]).collect(),
        }
    }

    fn activation(&self, layer: usize) -> Activation {
        if layer + 2 == self.sizes.len() {
            Activation::Logistic
        } else {
            Activation::Tanh
        }
    }

    fn forward_into(&self, params: &[f64], x: &[f64], s: &mut Scratch) -> f64 {
        s.activations[0].copy_from_slice(x);
        let mut offset = 0;
        for l in 0..self.sizes.len() - 1 {
            let (n_in, n_out) = (self.sizes[l], self.sizes[l + 1]);
            let (w, rest) = params[offset..].split_at(n_in * n_out);
            let b = &rest[..n_out];
            let (before, after) = s.activations.split_at_mut(l + 1);
            let input = &before[l];
            let act = self.activation(l);
            for (o, out) in after[0].iter_mut().enumerate() {
                let z = w[o * n_in..(o + 1) * n_in]
                    .iter()
                    .zip(input)
                    .fold(b[o], |acc, (wi, xi)| acc + wi * xi);
                *out = act.apply(z);
            }
            offset += n_out * (n_in + 1);
        }
        s.activations[self.sizes.len() - 1][0]
    }

    /// The output for normalised inputs `x`.
    pub fn output(&self, params: &[f64], x: &[f64], s: &mut Scratch) -> f64 {
        self.forward_into(params, x, s)
    }

    /// The output and its gradient with respect to every parameter (one Jacobian row of the
    /// residuals), by backpropagation.
    pub fn output_and_gradient(
        &self,
        params: &[f64],
        x: &[f64],
        grad: &mut [f64],
        s: &mut Scratch,
    ) -> f64 {
        let y = self.forward_into(params, x, s);
        let last = self.sizes.len() - 1;
        // d output / d pre-activation of the logistic output: y (1 - y)
        s.deltas[last][0] = y * (1.0 - y);
        let mut offsets = [0usize; MAX_LAYERS];
        let mut acc = 0;
        for (offset, w) in offsets.iter_mut().zip(self.sizes.windows(2)) {
            *offset = acc;
            acc += w[1] * (w[0] + 1);
        }
        for l in (0..last).rev() {
            let (n_in, n_out) = (self.sizes[l], self.sizes[l + 1]);
            let off = offsets[l];
            let (d_lo, d_hi) = s.deltas.split_at_mut(l + 1);
            let delta_out = &d_hi[0];
            let input = &s.activations[l];
            let (gw, gb) = grad[off..off + n_out * (n_in + 1)].split_at_mut(n_in * n_out);
            for o in 0..n_out {
                let d = delta_out[o];
                for (g, xi) in gw[o * n_in..(o + 1) * n_in].iter_mut().zip(input) {
                    *g = d * xi;
                }
                gb[o] = d;
            }
            if l > 0 {
                let w = &params[off..off + n_in * n_out];
                for i in 0..n_in {
                    let back: f64 = (0..n_out).map(|o| w[o * n_in + i] * delta_out[o]).sum();
                    let a = input[i];
                    d_lo[l][i] = back * (1.0 - a * a);
                }
            }
        }
        y
    }

    /// The trained network in the runtime's form.
    pub fn to_network(&self, params: &[f64]) -> Network {
        let mut layers = Vec::with_capacity(self.sizes.len() - 1);
        let mut offset = 0;
        for l in 0..self.sizes.len() - 1 {
            let (n_in, n_out) = (self.sizes[l], self.sizes[l + 1]);
            let weights = params[offset..offset + n_in * n_out].to_vec();
            let biases = params[offset + n_in * n_out..offset + n_out * (n_in + 1)].to_vec();
            offset += n_out * (n_in + 1);
            layers.push(DenseLayer {
                inputs: n_in,
                outputs: n_out,
                activation: self.activation(l),
                weights,
                biases,
            });
        }
        Network { layers }
    }
}

/// The least-squares problem of fitting `mlp` to samples: normalised inputs (row-major,
/// `mlp.inputs()` per sample) and targets; the residual of sample `i` is the network's output
/// minus its target, and back-propagation gives its Jacobian row.
pub struct Regression<'a> {
    /// The network.
    pub mlp: &'a Mlp,
    /// Inputs, row-major.
    pub inputs: &'a [f64],
    /// Targets, one per sample.
    pub targets: &'a [f64],
}

impl Regression<'_> {
    fn input(&self, i: usize) -> &[f64] {
        let d = self.mlp.inputs();
        &self.inputs[i * d..(i + 1) * d]
    }
}

impl LeastSquares for Regression<'_> {
    type Scratch = Scratch;

    fn n_params(&self) -> usize {
        self.mlp.n_params()
    }

    fn scratch(&self) -> Scratch {
        self.mlp.scratch()
    }

    fn residual(&self, p: &[f64], i: usize, s: &mut Scratch) -> f64 {
        self.mlp.output(p, self.input(i), s) - self.targets[i]
    }

    fn residual_gradient(&self, p: &[f64], i: usize, row: &mut [f64], s: &mut Scratch) -> f64 {
        self.mlp.output_and_gradient(p, self.input(i), row, s) - self.targets[i]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn gradient_matches_finite_differences_and_runtime_forward() {
        let mlp = Mlp::new(3, &[5, 4]).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut p = mlp.initial_parameters(&mut rng);
        for v in p.iter_mut() {
            *v += rng.random_range(-0.3..0.3);
        }
        let x = [0.3, -0.7, 0.9];
        let mut s = mlp.scratch();
        let mut g = vec![0.0; mlp.n_params()];
        let y = mlp.output_and_gradient(&p, &x, &mut g, &mut s);
        assert!((mlp.to_network(&p).forward(&x) - y).abs() < 1e-15);
        mlp.to_network(&p).validate(3, "test").unwrap();
        for k in 0..p.len() {
            let h = 1e-6;
            let mut q = p.clone();
            q[k] += h;
            let up = mlp.output(&q, &x, &mut s);
            q[k] -= 2.0 * h;
            let down = mlp.output(&q, &x, &mut s);
            let fd = (up - down) / (2.0 * h);
            assert!((fd - g[k]).abs() < 1e-8, "param {k}: {fd} vs {}", g[k]);
        }
    }
}
