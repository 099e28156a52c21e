//! Whether each learned LASA primitive, with no obstacle, settles at its goal once its
//! demonstrated time `T` is over, or runs through the goal and comes back (beyond the paper).
//!
//! The recordings of the LASA shapes end where the pen crossed the target, many of them still
//! moving (up to 0.43 m/s for `Sharpc`) or stopping with a jolt in their last samples. Learned
//! as recorded, the primitive reached the goal at `T` with that speed, or with the forcing
//! term's last push, and the attractor brought it back: 29 of the 30 ran through by more than
//! 5 mm, `Leaf_1` by 33 cm. Learning now brakes each demonstration's end
//! ([`swerve::action::braking`]); this table is the measure that it works. Per shape (flat
//! placement; the tilted one is the same motion): the distance to the goal at `T` and the
//! largest one after it, the run-through being their difference.

use swerve::action::coupling::NoCoupling;
use swerve::action::dmp::Arrival;

use super::{PlacedShape, Placement};
use crate::error::Result;
use crate::report::{Table, metres};

/// One shape's settling.
#[derive(Debug, Clone, PartialEq)]
pub struct Settling {
    /// The shape's name.
    pub name: String,
    /// Distance (m) to the goal at `T`.
    pub at_duration: f64,
    /// Largest distance (m) to the goal after `T`.
    pub after: f64,
}

impl Settling {
    /// How far (m) the primitive runs on past where it was at `T`.
    pub fn run_through(&self) -> f64 {
        (self.after - self.at_duration).max(0.0)
    }
}

/// The settling of every flat-placed shape's primitive, from its demonstration's start to
/// its goal with no obstacle, rolled out until it arrives.
pub fn measure(shapes: &[PlacedShape]) -> Result<Vec<Settling>> {
    shapes
        .iter()
        .filter(|s| s.placement == Placement::Flat)
        .map(|shape| {
            let points = shape.demo.positions();
            let goal = points[points.len() - 1];
            let motion = shape.dmp.rollout_arriving(
                &points[0],
                &goal,
                1.0,
                &NoCoupling,
                &Arrival::default(),
            )?;
            let positions = &motion.trajectory.positions;
            let distance = |k: usize| (positions[k] - goal).norm();
            Ok(Settling {
                name: shape.name.clone(),
                at_duration: distance(motion.nominal),
                after: (motion.nominal..positions.len())
                    .map(distance)
                    .fold(0.0, f64::max),
            })
        })
        .collect()
}

/// Per shape, the worst first.
pub fn table(settling: &[Settling]) -> Table {
    let mut t = Table::new(
        "LASA primitives without obstacles: distance to the goal at the demonstrated time T and \
         after it (a primitive that runs through its goal and comes back)",
        &[
            "shape",
            "at T [m]",
            "largest after T [m]",
            "run-through [m]",
        ],
    );
    let mut rows: Vec<&Settling> = settling.iter().collect();
    rows.sort_by(|a, b| b.run_through().total_cmp(&a.run_through()));
    for s in rows {
        t.push(vec![
            s.name.clone(),
            metres(s.at_duration),
            metres(s.after),
            metres(s.run_through()),
        ]);
    }
    t
}

#[cfg(test)]
mod tests {
    use nalgebra::Vector3;
    use swerve::action::demonstration::Demonstration;
    use swerve::action::dmp::{Dmp, DmpParams};

    use super::*;

    fn placed(name: &str, demo: Demonstration) -> PlacedShape {
        PlacedShape {
            name: name.into(),
            placement: Placement::Flat,
            dmp: Dmp::learn(&demo, DmpParams::default()).unwrap(),
            demo,
        }
    }

    /// A primitive taught a motion that ends at rest settles, and so does one taught a motion
    /// cut at 0.4 m/s (a line at constant speed), its end braked when it is learned (learned
    /// as recorded it ran on through its goal by centimetres); the table lists the worst first.
    #[test]
    fn a_motion_cut_at_speed_settles_once_braked() {
        let at_rest =
            Demonstration::minimum_jerk(&Vector3::zeros(), &Vector3::new(0.4, 0.0, 0.0), 1.0, 201)
                .unwrap();
        let t: Vec<f64> = (0..201).map(|i| i as f64 * 0.005).collect();
        let p = t.iter().map(|&t| Vector3::new(0.4 * t, 0.0, 0.0)).collect();
        let cut = Demonstration::new(t, p, None, None).unwrap();
        let s = measure(&[placed("rest", at_rest), placed("cut", cut)]).unwrap();
        assert!(s[0].run_through() < 1e-3, "{:?}", s[0]);
        assert!(s[1].run_through() < 3e-3, "{:?}", s[1]);
        let worse = Settling {
            name: "worse".into(),
            at_duration: 0.0,
            after: 0.02,
        };
        let t = table(&[s[0].clone(), worse]).to_markdown();
        assert!(t.find("| worse |") < t.find("| rest |"));
    }

    #[test]
    fn the_run_through_is_what_lies_beyond_the_distance_at_t() {
        let s = Settling {
            name: "x".into(),
            at_duration: 0.002,
            after: 0.05,
        };
        assert!((s.run_through() - 0.048).abs() < 1e-15);
        let settled = Settling { after: 0.002, ..s };
        assert_eq!(settled.run_through(), 0.0);
    }
}
