//! The closed loop of Sec. I's motivating example, simulated: a controller ticking at `dt`,
//! perception delivering frames at its own rate after a latency, [`OnlineAvoidance`]
//! re-deciding when what it sees changes.
//!
//! Beyond the paper (which decides once, for a static scene). A [`Sensor`] yields frames in
//! time order; each frame's obstacles reach the controller `latency` seconds after the frame
//! was taken. The first frame (at `t = 0`) is known at the start, as a static plan's scene
//! is. [`SimulatedSensor`] is perception of [`MovingEllipsoid`]s as they are at each frame's
//! time, each keeping its identity, with the velocity estimated from successive frames (not
//! read from the scene); a depth stream's tracker gives the same frames from images.

use nalgebra::Vector3;

use super::metrics::moving_path_metrics;
use super::online::{OnlineAvoidance, OnlineDecision, Tracked, refine_steps_for};
use super::{ObstacleDecision, ParameterPredictor, Plan, PlanRequest, Planner};
use crate::action::coupling::NoCoupling;
use crate::action::dmp::Motion;
use crate::action::frame::LocalFrame;
use crate::action::trajectory::Trajectory;
use crate::error::{Error, Result};
use crate::geometry::ellipsoid::Ellipsoid;
use crate::geometry::moving::MovingEllipsoid;

/// One perception frame: the obstacles seen, each with the identity perception gave it.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// When it was taken (s, the motion's time).
    pub time: f64,
    /// `(identity, obstacle)` for each obstacle seen.
    pub obstacles: Vec<(usize, Tracked)>,
}

/// A source of perception frames, in time order.
pub trait Sensor {
    /// The next frame, or `None` when there are no more (the last one stays in force).
    fn next_frame(&mut self) -> Option<Frame>;
}

/// A list of frames (e.g. a depth stream's, perceived and tracked).
impl Sensor for std::vec::IntoIter<Frame> {
    fn next_frame(&mut self) -> Option<Frame> {
        self.next()
    }
}

/// Perception of moving obstacles at `rate` frames per second: frame `k` at `k / rate` sees
/// every obstacle there then, its identity its index, its velocity the difference of its
/// centre over the last two frames it was seen in (zero in the first).
#[derive(Debug, Clone)]
pub struct SimulatedSensor<'a> {
    obstacles: &'a [MovingEllipsoid],
    rate: f64,
    frame: usize,
    /// Each obstacle's centre in the previous frame, if it was seen then.
    previous: Vec<Option<Vector3<f64>>>,
}

impl<'a> SimulatedSensor<'a> {
    /// Perception of `obstacles` at `rate` Hz (finite and positive).
    pub fn new(obstacles: &'a [MovingEllipsoid], rate: f64) -> Result<Self> {
        if !(rate.is_finite() && rate > 0.0) {
            return Err(Error::invalid(
                "perception.rate",
                format!("must be finite and > 0 Hz, got {rate}"),
            ));
        }
        Ok(Self {
            obstacles,
            rate,
            frame: 0,
            previous: vec![None; obstacles.len()],
        })
    }
}

impl Sensor for SimulatedSensor<'_> {
    fn next_frame(&mut self) -> Option<Frame> {
        let time = self.frame as f64 / self.rate;
        self.frame += 1;
        let mut seen = Vec::new();
        for (i, o) in self.obstacles.iter().enumerate() {
            let now = o.at(time);
            if let Some(e) = now {
                let velocity =
                    self.previous[i].map_or(Vector3::zeros(), |c| (e.center - c) * self.rate);
                seen.push((
                    i,
                    Tracked {
                        ellipsoid: e,
                        velocity,
                        seen_at: time,
                    },
                ));
            }
            self.previous[i] = now.map(|e| e.center);
        }
        Some(Frame {
            time,
            obstacles: seen,
        })
    }
}

/// Options of the simulated loop.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct ClosedLoopOptions {
    /// Time from a frame to its obstacles reaching the controller (s; default one frame at
    /// 30 Hz).
    pub latency: f64,
    /// How far (m) an obstacle to decide for must move before the decisions are taken again
    /// (default 5 mm).
    pub tolerance: f64,
    /// Decide for moving obstacles where they will be (default on); off: where they were
    /// seen, as a loop without prediction would.
    pub predict: bool,
    /// Integration steps of a re-decision's refinement per tick
    /// ([`OnlineAvoidance::refine`]); default (`None`): [`refine_steps_for`] the DMP's `dt`,
    /// the share of each tick that [`super::REFINE_STEPS`] takes of a 1 kHz tick.
    pub refine_steps: Option<usize>,
}

impl Default for ClosedLoopOptions {
    fn default() -> Self {
        Self {
            latency: 1.0 / 30.0,
            tolerance: 0.005,
            predict: true,
            refine_steps: None,
        }
    }
}

/// One re-decision of the loop.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[non_exhaustive]
pub struct Redecision {
    /// When (s).
    pub time: f64,
    /// The engaged obstacles' decisions, `obstacle` being the perception identity.
    pub decisions: Vec<OnlineDecision>,
    /// Whether these are the refinement of the re-decision before (better decisions its
    /// check rollouts found), not a response to what perception reported.
    pub refined: bool,
}

/// The executed motion of a simulated loop and its decisions.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct ClosedLoop {
    /// The executed motion, from the start until it arrived or its time limit (its nominal
    /// sample at the duration as last decided).
    pub executed: Motion,
    /// Each time the decisions were taken, the first at the start.
    pub redecisions: Vec<Redecision>,
    /// Frames delivered to the controller.
    pub frames: usize,
}

/// Simulates the loop for `request` (its obstacles are ignored: the sensor's frames replace
/// them) with room for `capacity` obstacles at once. Each tick: the newest frame that has
/// reached the controller goes to [`OnlineAvoidance::update_tracks`], the controller steps,
/// and the last re-decision's refinement advances by [`ClosedLoopOptions::refine_steps`].
///
/// Errors: those of [`OnlineAvoidance`] (a frame with more obstacles than `capacity`), an
/// invalid latency or tolerance.
pub fn simulate<P: ParameterPredictor + ?Sized>(
    planner: Planner<'_, P>,
    request: &PlanRequest,
    sensor: &mut dyn Sensor,
    capacity: usize,
    options: &ClosedLoopOptions,
) -> Result<ClosedLoop> {
    if !(options.latency.is_finite() && options.latency >= 0.0) {
        return Err(Error::invalid(
            "perception.latency",
            format!("must be finite and >= 0 s, got {}", options.latency),
        ));
    }
    let first = sensor.next_frame().unwrap_or(Frame {
        time: 0.0,
        obstacles: Vec::new(),
    });
    let start = PlanRequest {
        obstacles: first.obstacles.iter().map(|(_, t)| t.ellipsoid).collect(),
        ..request.clone()
    };
    let dt = planner.dmp.params().dt;
    let arrival = planner.options.arrival;
    let slice = options.refine_steps.unwrap_or_else(|| refine_steps_for(dt));
    let mut online = OnlineAvoidance::new(planner, start, capacity, options.tolerance)?;
    let mut redecisions = vec![Redecision {
        time: 0.0,
        decisions: named(online.decided(), &first.obstacles),
        refined: false,
    }];
    let mut frames = 1;
    let mut pending = sensor.next_frame();
    let mut trajectory = Trajectory::with_capacity(online.controller().movement().steps() + 1);
    trajectory.push(0.0, request.start, Vector3::zeros());
    let mut tracks: Vec<Tracked> = Vec::with_capacity(capacity);
    // The identities of the last frame's obstacles, for a refinement's decisions.
    let mut seen = first.obstacles.clone();
    loop {
        let now = online.controller().time();
        // The newest frame that has reached the controller by now.
        let mut delivered = None;
        while let Some(frame) = pending.take_if(|f| f.time + options.latency <= now + dt * 1e-6) {
            delivered = Some(frame);
            pending = sensor.next_frame();
        }
        if let Some(frame) = delivered {
            frames += 1;
            tracks.clear();
            tracks.extend(frame.obstacles.iter().map(|(_, t)| match options.predict {
                true => *t,
                false => Tracked::still(t.ellipsoid, t.seen_at),
            }));
            if online.update_tracks(&tracks)? {
                redecisions.push(Redecision {
                    time: now,
                    decisions: named(online.decided(), &frame.obstacles),
                    refined: false,
                });
            }
            seen = frame.obstacles;
        }
        let state = online.step(None)?;
        if online.refine(slice)? {
            redecisions.push(Redecision {
                time: state.time,
                decisions: named(online.decided(), &seen),
                refined: true,
            });
        }
        trajectory.push(state.time, state.position, state.velocity);
        if state.done {
            let arrived = arrival.reached(
                (state.position - request.goal).norm(),
                state.velocity.norm(),
            );
            let nominal = ((online.duration() / dt).round() as usize).min(trajectory.len() - 1);
            return Ok(ClosedLoop {
                executed: Motion {
                    trajectory,
                    nominal,
                    arrived,
                },
                redecisions,
                frames,
            });
        }
    }
}

/// `decided` with each obstacle's index in its frame replaced by its perception identity.
fn named(decided: &[OnlineDecision], seen: &[(usize, Tracked)]) -> Vec<OnlineDecision> {
    decided
        .iter()
        .map(|d| OnlineDecision {
            obstacle: seen.get(d.obstacle).map_or(d.obstacle, |(id, _)| *id),
            ..*d
        })
        .collect()
}

/// A scene with obstacles that move or appear, executed in the simulated loop.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct Execution {
    /// The plan's view of it: the executed motion as the modulated path, every obstacle (as
    /// it is when it appears) with the last decisions taken for it and its clearance measured
    /// against where it was at each sample's time, the metrics likewise.
    pub plan: Plan,
    /// Each time the decisions were taken.
    pub redecisions: Vec<Redecision>,
    /// Frames delivered to the controller.
    pub frames: usize,
}

impl<P: ParameterPredictor + ?Sized> Planner<'_, P> {
    /// Executes `request` (its obstacles are ignored) round `obstacles` in the simulated loop,
    /// perception at `rate` Hz ([`SimulatedSensor`]), and measures it against where each
    /// obstacle was at each sample's time.
    pub fn execute(
        &self,
        request: &PlanRequest,
        obstacles: &[MovingEllipsoid],
        rate: f64,
        options: &ClosedLoopOptions,
    ) -> Result<Execution> {
        for (i, o) in obstacles.iter().enumerate() {
            o.validate(&format!("obstacles[{i}]"))?;
        }
        let mut sensor = SimulatedSensor::new(obstacles, rate)?;
        self.execute_sensed(request, &mut sensor, obstacles, options)
    }

    /// Executes `request` (its obstacles are ignored) in the loop fed by `sensor` (e.g. a
    /// depth stream's tracked frames), and measures it against `truth`: the obstacles, indexed
    /// by the sensor's identities, where they were at each time (for a depth stream, where
    /// perception saw them).
    pub fn execute_sensed(
        &self,
        request: &PlanRequest,
        sensor: &mut dyn Sensor,
        truth: &[MovingEllipsoid],
        options: &ClosedLoopOptions,
    ) -> Result<Execution> {
        let planner = Planner {
            dmp: self.dmp,
            predictor: self.predictor,
            options: self.options,
        };
        let run = simulate(planner, request, sensor, truth.len(), options)?;
        let obstacles = truth;
        let preplanned = self.dmp.rollout_arriving(
            &request.start,
            &request.goal,
            1.0,
            &NoCoupling,
            &self.options.arrival,
        )?;
        let (goal, delta) = (request.goal, request.requested_clearance);
        let (preplanned_metrics, pre_per) =
            moving_path_metrics(&preplanned, obstacles, &goal, delta);
        let (metrics, per) = moving_path_metrics(&run.executed, obstacles, &goal, delta);
        let last = |i: usize| {
            run.redecisions
                .iter()
                .rev()
                .find_map(|r| r.decisions.iter().find(|d| d.obstacle == i))
        };
        let decisions = obstacles
            .iter()
            .enumerate()
            .map(|(i, o)| {
                let d = last(i);
                ObstacleDecision {
                    ellipsoid: Ellipsoid {
                        center: o.center_at(o.appears_at),
                        ..o.ellipsoid
                    },
                    engaged: d.is_some(),
                    route: None,
                    section: None,
                    descriptor: d.map(|d| d.descriptor),
                    requested_clearance: delta,
                    parameters: d.map(|d| d.parameters),
                    guided: d.is_some_and(|d| d.guided),
                    min_clearance: per[i],
                    preplanned_min_clearance: pre_per[i],
                }
            })
            .collect();
        let dt = self.dmp.params().dt;
        let plan = Plan {
            frame: LocalFrame::new(&request.start, &request.goal)?,
            time_scale: run.executed.nominal as f64 * dt / self.dmp.duration(),
            requested_clearance: delta,
            preplanned: preplanned.trajectory,
            modulated: run.executed.trajectory,
            obstacles: decisions,
            preplanned_metrics,
            metrics,
            rollouts: run.redecisions.len(),
            table: request.table,
            budget_exhausted: false,
        };
        Ok(Execution {
            plan,
            redecisions: run.redecisions,
            frames: run.frames,
        })
    }
}
