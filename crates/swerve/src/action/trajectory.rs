//! A rolled-out trajectory: time stamps, positions and velocities, written as CSV
//! `t,x,y,z,vx,vy,vz` (with that header).

use std::io::Write;
#[cfg(feature = "io")]
use std::path::Path;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

#[cfg(feature = "io")]
use crate::error::Result;
#[cfg(feature = "io")]
use crate::io::atomic::write_atomically_with;

/// Samples of a motion, all in one frame (the world frame unless the producer says otherwise).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Trajectory {
    /// Time stamps (s), starting at 0.
    pub t: Vec<f64>,
    /// Positions (m).
    pub positions: Vec<Vector3<f64>>,
    /// Velocities (m/s).
    pub velocities: Vec<Vector3<f64>>,
}

impl Trajectory {
    /// An empty trajectory with room for `samples` samples.
    pub fn with_capacity(samples: usize) -> Self {
        Self {
            t: Vec::with_capacity(samples),
            positions: Vec::with_capacity(samples),
            velocities: Vec::with_capacity(samples),
        }
    }

    /// Appends one sample.
    pub fn push(&mut self, t: f64, position: Vector3<f64>, velocity: Vector3<f64>) {
        self.t.push(t);
        self.positions.push(position);
        self.velocities.push(velocity);
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether there is no sample.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// The last position, if any.
    pub fn final_position(&self) -> Option<&Vector3<f64>> {
        self.positions.last()
    }

    /// The smallest distance from the path to `point`, the path being the polyline through
    /// the positions (so the figure does not depend on how finely the motion is sampled);
    /// infinite when empty.
    pub fn min_distance_to(&self, point: &Vector3<f64>) -> f64 {
        let Some(first) = self.positions.first() else {
            return f64::INFINITY;
        };
        let segments = self.positions.windows(2).map(|w| {
            let (a, b) = (w[0], w[1]);
            let ab = b - a;
            let length_sq = ab.norm_squared();
            let u = if length_sq > 0.0 {
                ((point - a).dot(&ab) / length_sq).clamp(0.0, 1.0)
            } else {
                0.0
            };
            (a + ab * u - point).norm()
        });
        segments.fold((first - point).norm(), f64::min)
    }

    /// Writes the CSV (`t,x,y,z,vx,vy,vz` header, then one row per sample, full precision).
    pub fn write_csv_to(&self, out: &mut (impl Write + ?Sized)) -> std::io::Result<()> {
        writeln!(out, "t,x,y,z,vx,vy,vz")?;
        for ((t, p), v) in self.t.iter().zip(&self.positions).zip(&self.velocities) {
            writeln!(out, "{t},{},{},{},{},{},{}", p.x, p.y, p.z, v.x, v.y, v.z)?;
        }
        Ok(())
    }

    #[cfg(feature = "io")]
    /// Writes the CSV to `path`, creating missing parent directories; atomically (see
    /// [`crate::io::atomic`]): the file appears whole or not at all.
    pub fn write_csv(&self, path: impl AsRef<Path>) -> Result<()> {
        write_atomically_with(path, |out| self.write_csv_to(out))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Error;
    use crate::action::demonstration::Demonstration;

    #[test]
    fn csv_round_trips_through_the_demonstration_reader() {
        let mut tr = Trajectory::with_capacity(3);
        tr.push(0.0, Vector3::new(0.1, 0.2, 0.3), Vector3::zeros());
        tr.push(
            0.5,
            Vector3::new(0.4, 0.25, 1.0 / 3.0),
            Vector3::new(1.0, -2.0, 0.5),
        );
        tr.push(
            1.0,
            Vector3::new(1.0, 0.0, -0.3),
            Vector3::new(0.0, 0.0, 1e-17),
        );
        let mut bytes = Vec::new();
        tr.write_csv_to(&mut bytes).unwrap();
        let text = String::from_utf8(bytes).unwrap();
        assert!(text.starts_with("t,x,y,z,vx,vy,vz\n"));
        let back: Demonstration = Demonstration::from_csv_str(&text, "round trip").unwrap();
        assert_eq!(back.t(), &tr.t[..]);
        assert_eq!(back.positions(), &tr.positions[..]);
        assert_eq!(back.velocities(), &tr.velocities[..]);
    }

    #[test]
    fn distances_and_end() {
        let mut tr = Trajectory::default();
        assert_eq!(tr.min_distance_to(&Vector3::zeros()), f64::INFINITY);
        tr.push(0.0, Vector3::new(3.0, 4.0, 0.0), Vector3::zeros());
        assert_eq!(tr.min_distance_to(&Vector3::zeros()), 5.0);
        tr.push(1.0, Vector3::new(-3.0, 4.0, 0.0), Vector3::zeros());
        // Closest on the segment, between the samples.
        assert_eq!(tr.min_distance_to(&Vector3::zeros()), 4.0);
        tr.push(2.0, Vector3::new(0.0, 2.0, 0.0), Vector3::zeros());
        assert_eq!(tr.min_distance_to(&Vector3::zeros()), 2.0);
        assert!((tr.min_distance_to(&Vector3::new(0.0, 1.0, 0.0)) - 1.0).abs() < 1e-15);
        assert_eq!(tr.final_position(), Some(&Vector3::new(0.0, 2.0, 0.0)));
    }

    #[test]
    fn write_csv_creates_directories_and_reports_bad_paths() {
        let dir = std::env::temp_dir().join(format!("swerve-traj-{}", std::process::id()));
        let path = dir.join("nested/out.csv");
        let mut tr = Trajectory::default();
        tr.push(0.0, Vector3::zeros(), Vector3::zeros());
        tr.write_csv(&path).unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap().lines().count(), 2);
        // A path below a regular file cannot be created.
        let err = tr.write_csv(path.join("below-a-file.csv")).unwrap_err();
        assert!(matches!(err, Error::Io { .. }), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
