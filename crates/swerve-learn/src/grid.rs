//! The `(alpha, psi, kappa)` grid of the parameter sweep (Sec. V-A) and the sampled section
//! ellipses.

use rand::RngExt;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use swerve::{Error, Result};

/// How the values of an [`Axis`] are spaced.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Spacing {
    /// `min + (max - min) i / (n - 1)`.
    Linear,
    /// `min (max / min)^(i / (n - 1))`, `min > 0`.
    Log,
}

/// One axis of the grid: `count` values from `min` to `max` inclusive.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Axis {
    /// First value.
    pub min: f64,
    /// Last value.
    pub max: f64,
    /// Number of values (>= 2).
    pub count: usize,
    /// Spacing of the values.
    pub spacing: Spacing,
}

impl Axis {
    /// A validated axis.
    pub fn new(min: f64, max: f64, count: usize, spacing: Spacing) -> Result<Self> {
        if !(min.is_finite() && max.is_finite() && min < max) {
            return Err(Error::invalid(
                "grid axis",
                format!("needs finite min < max, got [{min}, {max}]"),
            ));
        }
        if spacing == Spacing::Log && min <= 0.0 {
            return Err(Error::invalid(
                "grid axis",
                format!("a log-spaced axis needs min > 0, got {min}"),
            ));
        }
        if count < 2 {
            return Err(Error::invalid("grid axis", "needs at least 2 values"));
        }
        Ok(Self {
            min,
            max,
            count,
            spacing,
        })
    }

    /// The `i`-th value (`i < count`); the last one is exactly `max`.
    pub fn value(&self, i: usize) -> f64 {
        if i + 1 == self.count {
            return self.max;
        }
        let u = i as f64 / (self.count - 1) as f64;
        match self.spacing {
            Spacing::Linear => self.min + (self.max - self.min) * u,
            Spacing::Log => self.min * (self.max / self.min).powf(u),
        }
    }
}

/// The parameter grid of eq. (8): the sweep visits every `(alpha, psi, kappa)` combination.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ParameterGrid {
    /// Strength `alpha` of the coupling term.
    pub alpha: Axis,
    /// Heading width `psi` (rad).
    pub psi: Axis,
    /// Distance decay `kappa` (1/m^2).
    pub kappa: Axis,
}

impl ParameterGrid {
    /// The project's default ranges with `n` values per axis (the paper: `n = 50`), all
    /// log-spaced (each parameter acts through a product or an exponent, so equal ratios are
    /// equal changes of behaviour).
    ///
    /// Chosen by surveying this formulation (the coupling term is added to `tau zdot` and
    /// evaluated on the physical velocity, peak ~0.75 m/s, so `alpha` is a rate in 1/s and is
    /// ~10x smaller than the authors' 600-30000, which acted on an unscaled acceleration) on
    /// the extreme sections (2.5 and 25 cm semi-axes):
    /// * `alpha` in [5, 2500]: below ~5 even the smallest section is hit by most rollouts,
    ///   above ~2500 the turn saturates (clearances stop growing, loops appear);
    /// * `psi` in [0.15, 2.5] rad (the authors': 0.12-1.0): the largest sections need
    ///   `psi >~ 0.6` to be avoided at all, the small ones use the narrow end;
    /// * `kappa` in [0.5, 500] 1/m^2 (the authors': 0-1000): at 0.5 `exp(-kappa d^2)` is
    ///   ~1 over the whole scene (the same as 0, which a log axis cannot hold), above ~200 the
    ///   large sections are hit by every rollout and above ~500 the small ones too.
    ///
    /// The collision-free share is then 15-90 % depending on the section, and the kept
    /// clearances cover 0 to `0.5 - lambda'_1` (the start's own distance), i.e. up to
    /// 0.475 m.
    pub fn default_ranges(n: usize) -> Result<Self> {
        Ok(Self {
            alpha: Axis::new(5.0, 2500.0, n, Spacing::Log)?,
            psi: Axis::new(0.15, 2.5, n, Spacing::Log)?,
            kappa: Axis::new(0.5, 500.0, n, Spacing::Log)?,
        })
    }

    /// Number of grid points.
    pub fn len(&self) -> usize {
        self.alpha.count * self.psi.count * self.kappa.count
    }

    /// Whether the grid is empty (never, for a validated grid).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Semi-axes range of the sampled sections (Sec. V-A): uniform in [2.5, 25] cm.
pub const SEMI_AXIS_RANGE: (f64, f64) = (0.025, 0.25);

/// The `count` section ellipses of the sweep, `(lambda'_1, lambda'_2)` each, drawn uniformly
/// in [`SEMI_AXIS_RANGE`] from `ChaCha8Rng::seed_from_u64(seed)` in order
/// (`lambda'_1` then `lambda'_2` for each ellipse).
pub fn sample_sections(count: usize, seed: u64) -> Vec<(f64, f64)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (lo, hi) = SEMI_AXIS_RANGE;
    (0..count)
        .map(|_| {
            let l1 = rng.random_range(lo..=hi);
            let l2 = rng.random_range(lo..=hi);
            (l1, l2)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_values_hit_both_ends_and_are_monotonic() {
        for spacing in [Spacing::Linear, Spacing::Log] {
            let a = Axis::new(0.5, 400.0, 50, spacing).unwrap();
            assert_eq!(a.value(0), 0.5);
            assert_eq!(a.value(49), 400.0);
            assert!((1..50).all(|i| a.value(i) > a.value(i - 1)));
        }
        let log = Axis::new(1.0, 100.0, 3, Spacing::Log).unwrap();
        assert!((log.value(1) - 10.0).abs() < 1e-12);
        assert!(Axis::new(0.0, 1.0, 5, Spacing::Log).is_err());
        assert!(Axis::new(1.0, f64::NAN, 5, Spacing::Linear).is_err());
        assert!(Axis::new(1.0, 2.0, 1, Spacing::Linear).is_err());
    }

    #[test]
    fn sections_are_seeded_and_in_range() {
        let a = sample_sections(100, 7);
        assert_eq!(a, sample_sections(100, 7));
        assert_ne!(a, sample_sections(100, 8));
        let (lo, hi) = SEMI_AXIS_RANGE;
        assert!(
            a.iter()
                .all(|&(l1, l2)| (lo..=hi).contains(&l1) && (lo..=hi).contains(&l2))
        );
    }
}
