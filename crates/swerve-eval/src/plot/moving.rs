//! Obstacles that appear and move in a scene figure (issue 14's closed loop; beyond the
//! paper, whose figures show a static scene): each moving obstacle's track (its centre over
//! the executed motion's duration, from when it appears to when it vanishes) and the
//! obstacles at a few instants, light (early) to dark (late), each instant with the executed
//! path's position then marked in the same shade, so a reader sees where an obstacle was when
//! the robot passed it. Obstacles that neither move nor appear nor vanish stay drawn as the
//! figure's ordinary obstacles.

use nalgebra::Vector3;
use swerve::action::trajectory::Trajectory;
use swerve::geometry::ellipsoid::Ellipsoid;
use swerve::geometry::moving::MovingEllipsoid;
use swerve::planner::{Plan, ellipsoid_to_local};

use crate::plot::scene::{DrawFrame, SceneFigure};

/// How many instants a moving scene is drawn at.
pub const INSTANTS: usize = 4;
/// How many points a track is sampled with.
const TRACK_SAMPLES: usize = 100;

/// The scene at one instant of the motion.
#[derive(Debug, Clone, PartialEq)]
pub struct Instant {
    /// The time (s).
    pub time: f64,
    /// The moving obstacles present then.
    pub obstacles: Vec<Ellipsoid>,
    /// The executed path's position then.
    pub robot: Vector3<f64>,
}

/// The `n` instants a motion of duration `duration` is drawn at: the middles of `n` equal
/// parts, so neither the start nor the goal (where nothing happens) is one of them.
pub fn instant_times(duration: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|k| duration * (k as f64 + 0.5) / n as f64)
        .collect()
}

/// The position of `trajectory` at time `t`: linear between its samples, held at its ends.
pub fn position_at(trajectory: &Trajectory, t: f64) -> Option<Vector3<f64>> {
    let next = trajectory.t.partition_point(|ti| *ti <= t);
    let positions = &trajectory.positions;
    match (next.checked_sub(1), trajectory.t.get(next)) {
        (None, _) => positions.first().copied(),
        (Some(k), None) => positions.get(k).or(positions.last()).copied(),
        (Some(k), Some(t1)) => {
            let (t0, p0, p1) = (trajectory.t[k], positions.get(k)?, positions.get(next)?);
            let s = if t1 > &t0 { (t - t0) / (t1 - t0) } else { 0.0 };
            Some(p0 + (p1 - p0) * s)
        }
    }
}

/// The centre of `o` over its life span within `[0, duration]`, sampled; a single point for
/// one that does not move, empty for one never there.
pub fn track(o: &MovingEllipsoid, duration: f64) -> Vec<Vector3<f64>> {
    let (from, to) = (o.appears_at, o.vanishes_at.min(duration));
    if from > to {
        return Vec::new();
    }
    if !o.moves() {
        return vec![o.center_at(from)];
    }
    (0..=TRACK_SAMPLES)
        .map(|i| o.center_at(from + (to - from) * i as f64 / TRACK_SAMPLES as f64))
        .collect()
}

impl SceneFigure {
    /// Adds the obstacles that move, appear or vanish (`moving`, indexed as `plan.obstacles`,
    /// in the world frame) as tracks and instants of the executed motion `plan.modulated`,
    /// in the figure's frame; they leave the figure's ordinary obstacles.
    pub fn with_motion(mut self, plan: &Plan, moving: &[MovingEllipsoid]) -> Self {
        let local = self.frame == DrawFrame::Local;
        let point = |p: Vector3<f64>| {
            if local {
                plan.frame.to_local_point(&p)
            } else {
                p
            }
        };
        let shape = |e: Ellipsoid| {
            if local {
                ellipsoid_to_local(&plan.frame, &e)
            } else {
                e
            }
        };
        let timed: Vec<&MovingEllipsoid> = moving.iter().filter(|o| !o.is_static()).collect();
        if timed.is_empty() {
            return self;
        }
        let statics: Vec<Ellipsoid> = moving
            .iter()
            .filter(|o| o.is_static())
            .map(|o| shape(o.ellipsoid))
            .collect();
        if moving.len() == self.ellipsoids.len() {
            self.ellipsoids = statics;
        }
        let duration = plan.modulated.t.last().copied().unwrap_or(0.0);
        self.tracks = timed
            .iter()
            .map(|o| {
                track(o, duration)
                    .into_iter()
                    .map(point)
                    .collect::<Vec<_>>()
            })
            .filter(|t| t.len() > 1)
            .collect();
        self.instants = instant_times(duration, INSTANTS)
            .into_iter()
            .filter_map(|time| {
                Some(Instant {
                    time,
                    obstacles: timed.iter().filter_map(|o| o.at(time)).map(shape).collect(),
                    robot: point(position_at(&plan.modulated, time)?),
                })
            })
            .collect();
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::scene::FigureOptions;
    use swerve::decision::regressor_chain::CouplingParameters;
    use swerve::geometry::moving::ObstacleMotion;
    use swerve::planner::{ClosedLoopOptions, ParameterPredictor, PlanRequest, Planner};

    struct Fixed;
    impl ParameterPredictor for Fixed {
        fn predict(
            &self,
            _: swerve::decision::Section,
            _: f64,
        ) -> swerve::Result<CouplingParameters> {
            Ok(CouplingParameters {
                alpha: 1000.0,
                psi: 1.0,
                kappa: 30.0,
            })
        }
    }

    /// Far from the world's origin: one obstacle that appears on the path, one that crosses
    /// it, one that stays; executed in the simulated loop.
    fn scene() -> (Plan, Vec<MovingEllipsoid>) {
        let (start, goal) = (Vector3::new(0.6, -0.2, 0.3), Vector3::new(0.6, 0.5, 0.3));
        let ball = |c: Vector3<f64>| Ellipsoid::sphere(c, 0.04).unwrap();
        let moving = vec![
            MovingEllipsoid {
                appears_at: 0.6,
                ..MovingEllipsoid::fixed(ball(Vector3::new(0.6, 0.25, 0.3)))
            },
            MovingEllipsoid {
                motion: ObstacleMotion::Velocity(Vector3::new(0.15, 0.0, 0.0)),
                ..MovingEllipsoid::fixed(ball(Vector3::new(0.3, 0.05, 0.3)))
            },
            MovingEllipsoid::fixed(ball(Vector3::new(0.9, 0.1, 0.2))),
        ];
        let request = PlanRequest {
            start,
            goal,
            requested_clearance: 0.04,
            obstacles: Vec::new(),
            table: None,
            workspace: None,
        };
        let dmp = swerve::action::dmp::Dmp::straight_line(Default::default()).unwrap();
        let planner = Planner {
            dmp: &dmp,
            predictor: &Fixed,
            options: Default::default(),
        };
        let run = planner
            .execute(&request, &moving, 30.0, &ClosedLoopOptions::default())
            .unwrap();
        (run.plan, moving)
    }

    fn inside(range: (f64, f64), v: f64) -> bool {
        range.0 < v && v < range.1
    }

    /// Every panel's ranges contain the moving obstacles' tracks (with their radius), in the
    /// world frame and in the local one; the instants are drawn in time order with the
    /// obstacles present then, and the static obstacle stays an ordinary one.
    #[test]
    fn the_ranges_contain_the_tracks() {
        let (plan, moving) = scene();
        let duration = *plan.modulated.t.last().unwrap();
        for frame in [DrawFrame::World, DrawFrame::Local] {
            let options = FigureOptions { frame, view: None };
            let fig = SceneFigure::from_plan(&plan, "t", options).with_motion(&plan, &moving);
            assert_eq!(fig.ellipsoids.len(), 1);
            assert_eq!(fig.tracks.len(), 1, "the appearing ball does not move");
            assert_eq!(fig.instants.len(), INSTANTS);
            assert!(fig.instants.windows(2).all(|w| w[0].time < w[1].time));
            for i in &fig.instants {
                let present = moving[..2].iter().filter(|o| o.present(i.time)).count();
                assert_eq!(i.obstacles.len(), present, "at {} s", i.time);
            }
            let to_frame = |p: Vector3<f64>| match frame {
                DrawFrame::World => p,
                DrawFrame::Local => plan.frame.to_local_point(&p),
            };
            let (top, side) = (
                fig.panel_ranges(0, 1, 1.3),
                fig.panel_ranges(fig.side_axis(), 2, 1.3),
            );
            let (c, half) = fig.cube();
            let check = |p: Vector3<f64>| {
                assert!(inside(top.0, p.x) && inside(top.1, p.y), "{p} {top:?}");
                let s = p[fig.side_axis()];
                assert!(inside(side.0, s) && inside(side.1, p.z), "{p} {side:?}");
                assert!((p - c).amax() < half / 2.0, "{p} {c} {half}");
            };
            // The tracks' centres, from the scene (not from the figure).
            for o in &moving[..2] {
                for k in 0..=10 {
                    let t = o.appears_at + (duration - o.appears_at) * f64::from(k) / 10.0;
                    check(to_frame(o.center_at(t)));
                }
            }
            // The obstacles at the instants, their radius included.
            for i in &fig.instants {
                for o in moving[..2].iter().filter_map(|o| o.at(i.time)) {
                    for d in [-0.039, 0.039] {
                        check(to_frame(o.center) + Vector3::repeat(d));
                    }
                }
            }
        }
    }

    /// A scene figure of the moving scene draws as a PNG and an SVG.
    #[test]
    fn draws() {
        let (plan, moving) = scene();
        let dir = std::env::temp_dir().join(format!("swerve-moving-plot-{}", std::process::id()));
        let fig = SceneFigure::from_plan(&plan, "t", FigureOptions::default())
            .with_motion(&plan, &moving);
        for name in ["m.png", "m.svg"] {
            fig.draw(&dir.join(name)).unwrap();
            assert!(std::fs::metadata(dir.join(name)).unwrap().len() > 1000);
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    fn trajectory() -> Trajectory {
        Trajectory {
            t: vec![0.0, 1.0, 2.0],
            positions: vec![Vector3::zeros(), Vector3::x(), Vector3::new(1.0, 1.0, 0.0)],
            velocities: vec![Vector3::zeros(); 3],
        }
    }

    #[test]
    fn positions_are_interpolated_and_held_at_the_ends() {
        let t = trajectory();
        assert_eq!(position_at(&t, -1.0), Some(Vector3::zeros()));
        assert!((position_at(&t, 1.5).unwrap() - Vector3::new(1.0, 0.5, 0.0)).norm() < 1e-12);
        assert_eq!(position_at(&t, 9.0), Some(Vector3::new(1.0, 1.0, 0.0)));
    }

    #[test]
    fn instants_are_the_middles_of_equal_parts() {
        let t = instant_times(2.0, 4);
        assert_eq!(t, vec![0.25, 0.75, 1.25, 1.75]);
    }

    #[test]
    fn a_track_runs_over_the_life_span_within_the_motion() {
        let e = Ellipsoid::sphere(Vector3::zeros(), 0.05).unwrap();
        let o = MovingEllipsoid {
            ellipsoid: e,
            appears_at: 0.5,
            vanishes_at: f64::INFINITY,
            motion: swerve::geometry::moving::ObstacleMotion::Velocity(Vector3::y()),
        };
        let t = track(&o, 2.0);
        assert_eq!(t.len(), TRACK_SAMPLES + 1);
        assert!((t[0] - Vector3::new(0.0, 0.5, 0.0)).norm() < 1e-12);
        assert!((t[TRACK_SAMPLES] - Vector3::new(0.0, 2.0, 0.0)).norm() < 1e-12);
        assert!(
            track(
                &MovingEllipsoid {
                    appears_at: 3.0,
                    ..o
                },
                2.0
            )
            .is_empty()
        );
    }
}
