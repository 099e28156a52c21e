//! A scene's depth stream made concrete (Sec. I's obstacles that appear and move, seen by a
//! camera): every frame perceived and tracked ([`DepthStream`]), turned into the frames the
//! closed loop consumes ([`Frame`]) and into where perception saw each obstacle over time
//! (what the executed motion is measured against).
//!
//! Beyond the paper, which perceives one static frame. Perception's track ids become indices
//! in the order the tracks first appear; the scene's own obstacles follow them, seen in every
//! frame where they are then, their velocity the difference over one frame period (as
//! [`crate::planner::SimulatedSensor`] sees them).

use std::collections::BTreeMap;

use nalgebra::Vector3;

use crate::error::{Error, Result};
use crate::geometry::moving::{MovingEllipsoid, ObstacleMotion};
use crate::perception::{DepthStream, TablePlane};
use crate::planner::{Frame, Tracked};

/// A depth stream's frames for the closed loop, with the scene's own obstacles (`others`)
/// added to each, where each obstacle was (for the metrics), and the first frame's table.
pub struct StreamWorld {
    /// The frames, in time order.
    pub frames: Vec<Frame>,
    /// Per identity, where the obstacle was: perceived ones through their tracked centres,
    /// from the frame they were first seen in to the frame after the last (for ever if
    /// still tracked in the stream's last frame).
    pub truth: Vec<MovingEllipsoid>,
    /// The table the first frame saw, if any.
    pub table: Option<TablePlane>,
}

/// Perceives and tracks every frame of `stream`; errors name the frame's file.
pub fn perceive_stream(stream: DepthStream, others: &[MovingEllipsoid]) -> Result<StreamWorld> {
    let period = 1.0 / stream.rate();
    let Tracks {
        frames,
        tracks,
        table,
    } = track(stream, others.len())?;
    if frames.is_empty() {
        return Err(Error::invalid("depth.frames", "matched no frame"));
    }
    let perceived = tracks.len();
    let last_time = frames.last().map_or(0.0, |f| f.0);
    let frames = frames
        .into_iter()
        .map(|(time, seen)| with_others(time, seen, others, perceived, period))
        .collect();
    let mut truth: Vec<MovingEllipsoid> = tracks
        .iter()
        .map(|seen| track_truth(seen, last_time, period))
        .collect();
    truth.extend_from_slice(others);
    Ok(StreamWorld {
        frames,
        truth,
        table,
    })
}

/// What perception saw in a stream, its track ids made indices in the order they first
/// appear.
struct Tracks {
    /// Per frame, its time and its obstacles by index.
    frames: Vec<(f64, Vec<(usize, Tracked)>)>,
    /// Per index, the times it was seen at and how.
    tracks: Vec<Vec<(f64, Tracked)>>,
    /// The table the first frame saw, if any.
    table: Option<TablePlane>,
}

/// Perceives and tracks every frame of `stream`, each frame's obstacles with room for
/// `others` more (the scene's own, added by [`with_others`]).
fn track(stream: DepthStream, others: usize) -> Result<Tracks> {
    let mut ids: BTreeMap<u64, usize> = BTreeMap::new();
    let mut tracks: Vec<Vec<(f64, Tracked)>> = Vec::new();
    let mut frames = Vec::with_capacity(stream.len());
    let mut table = None;
    for frame in stream {
        let frame = frame?;
        if frame.index == 0 {
            table = frame.perception.table;
        }
        let mut seen = Vec::with_capacity(frame.obstacles.len() + others);
        for o in &frame.obstacles {
            let next = ids.len();
            let id = *ids.entry(o.id).or_insert(next);
            if id == tracks.len() {
                tracks.push(Vec::new());
            }
            let t = Tracked {
                ellipsoid: o.ellipsoid,
                velocity: o.velocity,
                seen_at: frame.time,
            };
            tracks[id].push((frame.time, t));
            seen.push((id, t));
        }
        frames.push((frame.time, seen));
    }
    Ok(Tracks {
        frames,
        tracks,
        table,
    })
}

/// The frame at `time`: the perceived obstacles `seen`, then the scene's own (`others`,
/// indexed from `perceived`) where they are then, their velocity the difference over one
/// `period`.
fn with_others(
    time: f64,
    mut seen: Vec<(usize, Tracked)>,
    others: &[MovingEllipsoid],
    perceived: usize,
    period: f64,
) -> Frame {
    for (j, o) in others.iter().enumerate() {
        if let Some(e) = o.at(time) {
            let velocity = o.at(time - period).map_or(Vector3::zeros(), |before| {
                (e.center - before.center) / period
            });
            seen.push((
                perceived + j,
                Tracked {
                    ellipsoid: e,
                    velocity,
                    seen_at: time,
                },
            ));
        }
    }
    Frame {
        time,
        obstacles: seen,
    }
}

/// Where a perceived obstacle was: through its tracked centres, from its first frame to the
/// frame after its last (for ever if still tracked at `last_time`, the stream's last frame).
fn track_truth(seen: &[(f64, Tracked)], last_time: f64, period: f64) -> MovingEllipsoid {
    let (first, last) = (seen[0], seen[seen.len() - 1]);
    MovingEllipsoid {
        ellipsoid: first.1.ellipsoid,
        appears_at: first.0,
        // Still tracked in the last frame: it stays where it was last seen.
        vanishes_at: match last.0 >= last_time {
            true => f64::INFINITY,
            false => last.0 + period,
        },
        motion: ObstacleMotion::Waypoints(
            seen.iter().map(|(t, o)| (*t, o.ellipsoid.center)).collect(),
        ),
    }
}
