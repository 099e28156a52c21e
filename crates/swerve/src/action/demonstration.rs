//! A demonstrated motion: time-stamped positions with their velocities and accelerations, the
//! input of imitation learning (Sec. II-A).
//!
//! Velocities and accelerations are taken from the file when given; otherwise they are
//! estimated by second-order finite differences on the (possibly non-uniform) time grid:
//! central three-point differences inside, one-sided three-point differences at both ends.
//!
//! CSV format: one sample per line, `t,x,y,z` or `t,x,y,z,vx,vy,vz` or
//! `t,x,y,z,vx,vy,vz,ax,ay,az` (seconds, metres) for three DoF; in general `t` then `D`
//! positions, optionally followed by `D` velocities and then `D` accelerations. A first line that is not numeric is a
//! header; blank lines and lines starting with `#` are skipped. Every error names its line.

#[cfg(feature = "io")]
use std::path::Path;

use nalgebra::{SVector, Vector2, Vector3};

use crate::error::{Error, Result, ensure_finite};
#[cfg(feature = "io")]
use crate::io::limits::{InputKind, ReadLimits, read_bounded_string};

/// Fewest samples a demonstration may have (three-point finite differences need three).
pub const MIN_SAMPLES: usize = 3;

/// Most samples a generated demonstration may have.
pub const MAX_SAMPLES: usize = 10_000_000;

/// Samples in the default demonstration (the authors' public code).
pub const DEFAULT_SAMPLES: usize = 500;

/// Time-stamped positions, velocities and accelerations of `D` DoF (three by default), in
/// world coordinates.
#[derive(Debug, Clone, PartialEq)]
pub struct Demonstration<const D: usize = 3> {
    t: Vec<f64>,
    positions: Vec<SVector<f64, D>>,
    velocities: Vec<SVector<f64, D>>,
    accelerations: Vec<SVector<f64, D>>,
}

impl<const D: usize> Demonstration<D> {
    /// A validated demonstration. Missing velocities or accelerations are estimated by finite
    /// differences (see the module docs).
    ///
    /// Errors: fewer than [`MIN_SAMPLES`] samples, lengths that differ, non-finite values,
    /// time stamps that do not strictly increase.
    pub fn new(
        t: Vec<f64>,
        positions: Vec<SVector<f64, D>>,
        velocities: Option<Vec<SVector<f64, D>>>,
        accelerations: Option<Vec<SVector<f64, D>>>,
    ) -> Result<Self> {
        let n = t.len();
        if n < MIN_SAMPLES {
            return Err(Error::invalid(
                "demonstration",
                format!("has {n} samples, needs at least {MIN_SAMPLES}"),
            ));
        }
        let check_len = |what: &str, len: usize| {
            if len == n {
                Ok(())
            } else {
                Err(Error::invalid(
                    what,
                    format!("has {len} samples but there are {n} time stamps"),
                ))
            }
        };
        check_len("demonstration positions", positions.len())?;
        ensure_finite("demonstration time stamps", &t)?;
        for (i, w) in t.windows(2).enumerate() {
            if w[1] <= w[0] {
                return Err(Error::invalid(
                    "demonstration time stamps",
                    format!(
                        "must strictly increase, but sample {} has t = {} after t = {}",
                        i + 1,
                        w[1],
                        w[0]
                    ),
                ));
            }
        }
        let check_finite = |what: &str, values: &[SVector<f64, D>]| {
            values
                .iter()
                .enumerate()
                .try_for_each(|(i, v)| ensure_finite(&format!("{what}[{i}]"), v.as_slice()))
        };
        check_finite("demonstration position", &positions)?;
        let velocities = match velocities {
            Some(v) => {
                check_len("demonstration velocities", v.len())?;
                check_finite("demonstration velocity", &v)?;
                v
            }
            None => finite_difference(&t, &positions),
        };
        let accelerations = match accelerations {
            Some(a) => {
                check_len("demonstration accelerations", a.len())?;
                check_finite("demonstration acceleration", &a)?;
                a
            }
            None => finite_difference(&t, &velocities),
        };
        Ok(Self {
            t,
            positions,
            velocities,
            accelerations,
        })
    }

    /// A minimum-jerk straight line from `start` to `goal` over `duration` seconds, sampled
    /// `samples` times including both ends, with its exact velocities and accelerations:
    /// `y(u) = start + (goal - start)(10u^3 - 15u^4 + 6u^5)`, `u = t / duration`.
    pub fn minimum_jerk(
        start: &SVector<f64, D>,
        goal: &SVector<f64, D>,
        duration: f64,
        samples: usize,
    ) -> Result<Self> {
        ensure_finite("minimum-jerk start", start.as_slice())?;
        ensure_finite("minimum-jerk goal", goal.as_slice())?;
        if !(duration.is_finite() && duration > 0.0) {
            return Err(Error::invalid(
                "minimum-jerk duration",
                format!("must be positive and finite, got {duration}"),
            ));
        }
        if !(MIN_SAMPLES..=MAX_SAMPLES).contains(&samples) {
            return Err(Error::invalid(
                "minimum-jerk samples",
                format!("got {samples}, must be in [{MIN_SAMPLES}, {MAX_SAMPLES}]"),
            ));
        }
        let delta = goal - start;
        let last = (samples - 1) as f64;
        let mut t = Vec::with_capacity(samples);
        let mut positions = Vec::with_capacity(samples);
        let mut velocities = Vec::with_capacity(samples);
        let mut accelerations = Vec::with_capacity(samples);
        for i in 0..samples {
            let u = i as f64 / last;
            let (u2, u3) = (u * u, u * u * u);
            t.push(u * duration);
            positions.push(start + delta * (10.0 * u3 - 15.0 * u3 * u + 6.0 * u3 * u2));
            velocities.push(delta * ((30.0 * u2 - 60.0 * u3 + 30.0 * u2 * u2) / duration));
            accelerations
                .push(delta * ((60.0 * u - 180.0 * u2 + 120.0 * u3) / (duration * duration)));
        }
        Self::new(t, positions, Some(velocities), Some(accelerations))
    }

    /// Parses a demonstration CSV (see the module docs); `origin` names the source in errors.
    pub fn from_csv_str(text: &str, origin: &str) -> Result<Self> {
        let mut samples = CsvSamples::default();
        let mut seen_content = false;
        for (index, raw) in text.lines().enumerate() {
            let text = raw.trim();
            if text.is_empty() || text.starts_with('#') {
                continue;
            }
            let line = CsvLine {
                origin,
                number: index + 1,
                text,
            };
            let first_content = !seen_content;
            seen_content = true;
            let values = match line.numbers() {
                Ok(v) => v,
                Err(_) if first_content => continue, // the header
                Err(e) => {
                    return Err(line.error(format!("not a number in `{}`: {e}", line.text)));
                }
            };
            samples.push(&line, &values)?;
        }
        samples.into_demonstration(origin)
    }

    #[cfg(feature = "io")]
    /// Reads a demonstration CSV file (see the module docs), of at most the default
    /// [`ReadLimits::demonstration`] bytes.
    pub fn read_csv(path: impl AsRef<Path>) -> Result<Self> {
        Self::read_csv_limited(path, ReadLimits::default().demonstration)
    }

    #[cfg(feature = "io")]
    /// [`Demonstration::read_csv`] with a size limit of `max_bytes` (a regular file only:
    /// see [`crate::io::limits`]).
    pub fn read_csv_limited(path: impl AsRef<Path>, max_bytes: u64) -> Result<Self> {
        let path = path.as_ref();
        let text = read_bounded_string(path, InputKind::Demonstration, max_bytes)?;
        Self::from_csv_str(&text, &path.display().to_string())
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Always false: a demonstration has at least [`MIN_SAMPLES`] samples.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Time stamps (s).
    pub fn t(&self) -> &[f64] {
        &self.t
    }

    /// Positions (m).
    pub fn positions(&self) -> &[SVector<f64, D>] {
        &self.positions
    }

    /// Velocities (m/s).
    pub fn velocities(&self) -> &[SVector<f64, D>] {
        &self.velocities
    }

    /// Accelerations (m/s^2).
    pub fn accelerations(&self) -> &[SVector<f64, D>] {
        &self.accelerations
    }

    /// The duration `T = t_last - t_first` (s).
    pub fn duration(&self) -> f64 {
        self.t[self.t.len() - 1] - self.t[0]
    }
}

/// A plane to put a planar demonstration on: `origin + u x_axis + v y_axis` for the
/// demonstration's `(u, v)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DemonstrationPlane {
    /// Where the demonstration's `(0, 0)` goes (m, world frame).
    pub origin: Vector3<f64>,
    /// The direction of its `u` axis (normalised).
    pub x_axis: Vector3<f64>,
    /// The direction of its `v` axis (made orthogonal to `x_axis`, normalised).
    pub y_axis: Vector3<f64>,
}

impl DemonstrationPlane {
    /// A validated plane: `y_axis` is made orthogonal to `x_axis` (Gram-Schmidt).
    ///
    /// Errors: a non-finite value, a zero axis, axes (nearly) parallel.
    pub fn new(origin: Vector3<f64>, x_axis: Vector3<f64>, y_axis: Vector3<f64>) -> Result<Self> {
        ensure_finite("demonstration plane origin", origin.as_slice())?;
        ensure_finite("demonstration plane x_axis", x_axis.as_slice())?;
        ensure_finite("demonstration plane y_axis", y_axis.as_slice())?;
        let x = x_axis
            .try_normalize(1e-12)
            .ok_or_else(|| Error::invalid("demonstration plane x_axis", "must be non-zero"))?;
        let y = (y_axis - x * y_axis.dot(&x)).try_normalize(1e-9 * y_axis.norm().max(1e-300));
        let y = y.ok_or_else(|| {
            Error::invalid(
                "demonstration plane y_axis",
                "must be non-zero and not parallel to x_axis",
            )
        })?;
        Ok(Self {
            origin,
            x_axis: x,
            y_axis: y,
        })
    }

    /// The world point of the plane's `(u, v)`.
    pub fn point(&self, uv: &Vector2<f64>) -> Vector3<f64> {
        self.origin + self.x_axis * uv.x + self.y_axis * uv.y
    }

    /// The world vector of the plane's `(u, v)` direction.
    pub fn vector(&self, uv: &Vector2<f64>) -> Vector3<f64> {
        self.x_axis * uv.x + self.y_axis * uv.y
    }
}

impl Demonstration<3> {
    /// A planar demonstration (`t, u, v`, e.g. a LASA handwriting shape) put on `plane`: the
    /// positions, velocities and accelerations mapped linearly into 3-D.
    pub fn on_plane(planar: &Demonstration<2>, plane: &DemonstrationPlane) -> Result<Self> {
        Self::new(
            planar.t().to_vec(),
            planar.positions().iter().map(|p| plane.point(p)).collect(),
            Some(
                planar
                    .velocities()
                    .iter()
                    .map(|v| plane.vector(v))
                    .collect(),
            ),
            Some(
                planar
                    .accelerations()
                    .iter()
                    .map(|a| plane.vector(a))
                    .collect(),
            ),
        )
    }
}

/// A non-blank, non-comment line of a demonstration CSV.
struct CsvLine<'a> {
    /// The source, for errors.
    origin: &'a str,
    /// The line's number (from 1).
    number: usize,
    /// The line, trimmed.
    text: &'a str,
}

impl CsvLine<'_> {
    /// An error at this line.
    fn error(&self, why: String) -> Error {
        Error::format(
            "demonstration CSV",
            format!("{}:{}", self.origin, self.number),
            why,
        )
    }

    /// The comma-separated values as numbers, or the first one that is none.
    fn numbers(&self) -> std::result::Result<Vec<f64>, std::num::ParseFloatError> {
        self.text
            .split(',')
            .map(|f| f.trim().parse::<f64>())
            .collect()
    }
}

/// The samples of a demonstration CSV, row by row.
struct CsvSamples<const D: usize> {
    /// The first data row's column count, which every row must have.
    columns: Option<usize>,
    t: Vec<f64>,
    positions: Vec<SVector<f64, D>>,
    velocities: Vec<SVector<f64, D>>,
    accelerations: Vec<SVector<f64, D>>,
}

impl<const D: usize> Default for CsvSamples<D> {
    fn default() -> Self {
        Self {
            columns: None,
            t: Vec::new(),
            positions: Vec::new(),
            velocities: Vec::new(),
            accelerations: Vec::new(),
        }
    }
}

impl<const D: usize> CsvSamples<D> {
    /// Appends one row of finite values: `t` after the previous row's, then `D` positions,
    /// optionally `D` velocities and `D` accelerations, as many columns as the first row.
    fn push(&mut self, line: &CsvLine, values: &[f64]) -> Result<()> {
        if let Some(bad) = values.iter().position(|v| !v.is_finite()) {
            return Err(line.error(format!(
                "column {} is {} (must be finite)",
                bad + 1,
                values[bad]
            )));
        }
        let expected = *self.columns.get_or_insert(values.len());
        if values.len() != expected || ![1 + D, 1 + 2 * D, 1 + 3 * D].contains(&values.len()) {
            return Err(line.error(format!(
                "has {} columns; every row needs the same {} (t and {D} positions), {} \
                 (+ velocities) or {} (+ accelerations) columns (first data row had \
                 {expected})",
                values.len(),
                1 + D,
                1 + 2 * D,
                1 + 3 * D
            )));
        }
        if let Some(&previous) = self.t.last()
            && values[0] <= previous
        {
            return Err(line.error(format!(
                "time {} does not increase (previous row has {previous})",
                values[0]
            )));
        }
        let block = |i: usize| SVector::<f64, D>::from_column_slice(&values[1 + i * D..][..D]);
        self.t.push(values[0]);
        self.positions.push(block(0));
        if values.len() > 2 * D {
            self.velocities.push(block(1));
        }
        if values.len() == 1 + 3 * D {
            self.accelerations.push(block(2));
        }
        Ok(())
    }

    /// The demonstration of the rows read (at least [`MIN_SAMPLES`]); `origin` names the
    /// source in errors.
    fn into_demonstration(self, origin: &str) -> Result<Demonstration<D>> {
        if self.t.len() < MIN_SAMPLES {
            return Err(Error::format(
                "demonstration CSV",
                origin.to_string(),
                format!("has {} samples, needs at least {MIN_SAMPLES}", self.t.len()),
            ));
        }
        let velocities = (!self.velocities.is_empty()).then_some(self.velocities);
        let accelerations = (!self.accelerations.is_empty()).then_some(self.accelerations);
        Demonstration::new(self.t, self.positions, velocities, accelerations)
    }
}

/// Second-order finite-difference derivative of `values` sampled at strictly increasing `t`
/// (at least three samples): three-point central differences on the non-uniform grid inside,
/// three-point one-sided differences at the ends.
pub(crate) fn finite_difference<const D: usize>(
    t: &[f64],
    values: &[SVector<f64, D>],
) -> Vec<SVector<f64, D>> {
    let n = t.len();
    // Derivative at t[at] of the parabola through the samples i, j, k.
    let parabola = |at: usize, i: usize, j: usize, k: usize| {
        let (x, a, b, c) = (t[at], t[i], t[j], t[k]);
        values[i] * ((2.0 * x - b - c) / ((a - b) * (a - c)))
            + values[j] * ((2.0 * x - a - c) / ((b - a) * (b - c)))
            + values[k] * ((2.0 * x - a - b) / ((c - a) * (c - b)))
    };
    (0..n)
        .map(|i| match i {
            0 => parabola(0, 0, 1, 2),
            _ if i == n - 1 => parabola(i, n - 3, n - 2, n - 1),
            _ => parabola(i, i - 1, i, i + 1),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn finite_differences_are_exact_on_a_parabola_with_uneven_steps() {
        let t = vec![0.0, 0.1, 0.25, 0.3, 0.7];
        let p: Vec<_> = t
            .iter()
            .map(|&s| Vector3::new(3.0 * s * s - s + 2.0, -s * s, 0.5 * s))
            .collect();
        let demo = Demonstration::new(t.clone(), p, None, None).unwrap();
        for (i, &s) in t.iter().enumerate() {
            let v = Vector3::new(6.0 * s - 1.0, -2.0 * s, 0.5);
            assert!((demo.velocities()[i] - v).norm() < 1e-12, "velocity at {s}");
            let a = Vector3::new(6.0, -2.0, 0.0);
            assert!(
                (demo.accelerations()[i] - a).norm() < 1e-9,
                "acceleration at {s}"
            );
        }
    }

    #[test]
    fn minimum_jerk_ends_at_rest_on_the_goal() {
        let g = Vector3::new(1.0, 2.0, -1.0);
        let d = Demonstration::minimum_jerk(&Vector3::zeros(), &g, 2.0, 101).unwrap();
        assert_eq!(d.len(), 101);
        assert!((d.duration() - 2.0).abs() < 1e-15);
        assert!((d.positions()[100] - g).norm() < 1e-15);
        assert!(d.velocities()[100].norm() < 1e-12);
        assert!(d.accelerations()[0].norm() < 1e-12);
        // Peak speed of a minimum-jerk profile: 1.875 |g - s| / T at the middle.
        let peak = d.velocities()[50].norm();
        assert!((peak - 1.875 * g.norm() / 2.0).abs() < 1e-12);
    }

    #[test]
    fn csv_with_header_and_velocities() {
        let text = "t,x,y,z,vx,vy,vz\n0,0,0,0,0,0,0\n0.5,1,0,0,2,0,0\n1,2,0,0,2,0,0\n";
        let d = Demonstration::from_csv_str(text, "demo.csv").unwrap();
        assert_eq!(d.len(), 3);
        assert_eq!(d.velocities()[1], Vector3::new(2.0, 0.0, 0.0));
        // Accelerations by finite differences of the given velocities.
        assert!((d.accelerations()[1] - Vector3::new(2.0, 0.0, 0.0)).norm() < 1e-12);
        assert!((d.accelerations()[0] - Vector3::new(6.0, 0.0, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn csv_with_two_dof_and_accelerations() {
        let text = "0,0,0,0,0,1,1\n1,1,2,2,2,1,1\n2,3,4,2,2,1,1\n";
        let d = Demonstration::<2>::from_csv_str(text, "planar.csv").unwrap();
        assert_eq!(d.positions()[2], nalgebra::Vector2::new(3.0, 4.0));
        assert_eq!(d.accelerations()[0], nalgebra::Vector2::new(1.0, 1.0));
        // Four columns are neither 3, 5 nor 7 for two DoF.
        assert!(Demonstration::<2>::from_csv_str("0,0,0,0\n", "planar.csv").is_err());
    }

    #[test]
    fn csv_errors_name_the_line() {
        let cases = [
            (
                "0,0,0,0\n1,1,0,0\n0.5,2,0,0\n",
                "demo.csv:3",
                "does not increase",
            ),
            ("0,0,0,0\n1,1,x,0\n2,2,0,0\n", "demo.csv:2", "not a number"),
            ("0,0,0,0\n1,1,NaN,0\n2,2,0,0\n", "demo.csv:2", "finite"),
            ("0,0,0,0\n1,1,0\n2,2,0,0\n", "demo.csv:2", "columns"),
            ("0,0,0,0,1\n", "demo.csv:1", "columns"),
            ("t,x,y,z\n0,0,0,0\n1,1,0,0\n", "demo.csv", "at least 3"),
        ];
        for (text, origin, why) in cases {
            let msg = Demonstration::<3>::from_csv_str(text, "demo.csv")
                .unwrap_err()
                .to_string();
            assert!(msg.contains(origin) && msg.contains(why), "{msg}");
        }
    }

    #[test]
    fn constructor_rejects_bad_input() {
        let p = vec![Vector3::zeros(), Vector3::x(), Vector3::x() * 2.0];
        assert!(Demonstration::new(vec![0.0, 1.0], p[..2].to_vec(), None, None).is_err());
        assert!(Demonstration::new(vec![0.0, 1.0, 1.0], p.clone(), None, None).is_err());
        assert!(Demonstration::new(vec![0.0, 1.0, 2.0], p[..2].to_vec(), None, None).is_err());
        let mut nan = p.clone();
        nan[1].y = f64::NAN;
        assert!(Demonstration::new(vec![0.0, 1.0, 2.0], nan, None, None).is_err());
        assert!(Demonstration::minimum_jerk(&Vector3::zeros(), &Vector3::x(), 0.0, 10).is_err());
        assert!(Demonstration::minimum_jerk(&Vector3::zeros(), &Vector3::x(), 1.0, 2).is_err());
        assert!(
            Demonstration::minimum_jerk(&Vector3::zeros(), &Vector3::x(), 1.0, usize::MAX).is_err()
        );
    }
}
