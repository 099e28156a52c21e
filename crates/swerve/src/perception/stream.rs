//! A depth stream (issue 14, "from a depth stream"): a sequence of 16-bit depth PNGs taken at a
//! fixed rate, each perceived (table, clusters, fits: [`super::pipeline::perceive`]) and its
//! obstacles matched to the previous frames' ([`super::track`]), so the online loop receives,
//! per frame, its time and the obstacles with stable ids and velocities.
//!
//! Not from the paper, which perceives one frame before the motion. The frames are the files
//! a pattern `dir/name*.png` matches ([`frame_paths`]), sorted by file name (name the frames
//! with zero-padded numbers: `frame_2.png` sorts after `frame_10.png`); frame `i` is taken at
//! `i / rate` seconds. Each frame is read as the scene's single `depth` frame is: bounded
//! ([`ReadLimits::depth`], [`ReadLimits::depth_pixels`]) and back-projected through the same
//! intrinsics, the camera's pose in [`PerceptionOptions::camera_pose`].

use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result, ensure_finite};
use crate::geometry::ellipsoid::Ellipsoid;
use crate::io::limits::{InputKind, ReadLimits, check_file};
use crate::perception::camera::PinholeIntrinsics;
use crate::perception::io::depth::read_png_file;
use crate::perception::pipeline::{Perception, PerceptionOptions, perceive};
use crate::perception::track::{TrackUpdate, Tracker, TrackerOptions};

/// The most frames a pattern may match (over nine hours at 30 Hz): the list of paths stays
/// bounded whatever folder a pattern names.
pub const MAX_FRAMES: usize = 1 << 20;

/// One obstacle of a frame, with its identity across frames.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct TrackedObstacle {
    /// Its track's id ([`crate::perception::track::Track::id`]): the same while the obstacle
    /// moves.
    pub id: u64,
    /// The unified ellipsoid (Sec. IV-B) at the frame's time: the last detection's shape at
    /// the filtered centre, or, for an obstacle missed in this frame, predicted on its
    /// velocity.
    pub ellipsoid: Ellipsoid,
    /// The estimated velocity of its centre (m/s).
    pub velocity: Vector3<f64>,
    /// Whether the velocity is an estimate (seen in two frames at least), not the zero of a
    /// first sighting.
    pub velocity_known: bool,
    /// Consecutive frames it was missed in (0: detected in this one).
    pub missed: u32,
    /// Its index among the frame's perceived obstacles ([`Perception::obstacles`]), if it
    /// was detected in this frame.
    pub detection: Option<usize>,
}

/// One frame of a [`DepthStream`].
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct StreamFrame {
    /// Its index in the stream (from 0).
    pub index: usize,
    /// Its time (s): `index / rate`.
    pub time: f64,
    /// The file.
    pub path: PathBuf,
    /// What perception saw in it (table, obstacles, labels).
    pub perception: Perception,
    /// The live obstacles by increasing id: detected in this frame, or coasting through a
    /// few missed ones ([`TrackerOptions::max_missed`]).
    pub obstacles: Vec<TrackedObstacle>,
    /// The ids that appeared in this frame.
    pub started: Vec<u64>,
    /// The ids that ended in this frame: their obstacles are gone.
    pub ended: Vec<u64>,
}

/// A sequence of depth frames, perceived and tracked one by one: an iterator of
/// [`StreamFrame`]s.
///
/// A frame that cannot be read or perceived (missing, corrupt, of the wrong size) is an
/// error naming its file; the iteration goes on with the next frame, which the tracker sees
/// after a gap (its tracks missed nothing: the bad frame is not a frame for it).
#[derive(Debug, Clone)]
pub struct DepthStream {
    frames: Vec<PathBuf>,
    rate: f64,
    intrinsics: PinholeIntrinsics,
    perception: PerceptionOptions,
    limits: ReadLimits,
    tracker: Tracker,
    next: usize,
}

impl DepthStream {
    /// The frames `pattern` matches ([`frame_paths`]) at `rate` Hz, read through
    /// `intrinsics` within `limits` and perceived with `perception` (its `camera_pose` the
    /// camera's pose in the world), tracked with the default [`TrackerOptions`].
    ///
    /// Errors: a rate that is not finite and positive, invalid intrinsics, a pattern that
    /// matches nothing or something that is not a regular file within the depth limit.
    pub fn open(
        pattern: impl AsRef<Path>,
        rate: f64,
        intrinsics: PinholeIntrinsics,
        perception: PerceptionOptions,
        limits: ReadLimits,
    ) -> Result<Self> {
        ensure_finite("depth stream rate", &[rate])?;
        if rate <= 0.0 {
            return Err(Error::invalid(
                "depth stream rate",
                format!("must be positive (Hz), got {rate}"),
            ));
        }
        intrinsics.validate()?;
        let frames = frame_paths(pattern.as_ref(), &limits)?;
        Ok(Self {
            frames,
            rate,
            intrinsics,
            perception,
            limits,
            tracker: Tracker::new(TrackerOptions::default())?,
            next: 0,
        })
    }

    /// The stream with its tracker's options replaced (before the first frame).
    pub fn with_tracker(mut self, options: TrackerOptions) -> Result<Self> {
        self.tracker = Tracker::new(options)?;
        Ok(self)
    }

    /// The frames' files, in order.
    pub fn frames(&self) -> &[PathBuf] {
        &self.frames
    }

    /// The rate (Hz).
    pub fn rate(&self) -> f64 {
        self.rate
    }

    /// The time (s) of frame `index`: `index / rate`.
    pub fn frame_time(&self, index: usize) -> f64 {
        index as f64 / self.rate
    }

    /// The tracker, with the live tracks after the last frame.
    pub fn tracker(&self) -> &Tracker {
        &self.tracker
    }

    /// Reads, perceives and tracks frame `index` (the next one when iterating).
    fn frame(&mut self, index: usize) -> Result<StreamFrame> {
        let path = &self.frames[index];
        let cloud = read_png_file(path, &self.intrinsics, &self.limits)?;
        let perception = perceive(&cloud, &self.perception).map_err(|e| e.in_file(path))?;
        let time = self.frame_time(index);
        let (obstacles, update) =
            track_perception(&mut self.tracker, time, &perception).map_err(|e| e.in_file(path))?;
        Ok(StreamFrame {
            index,
            time,
            path: path.clone(),
            perception,
            obstacles,
            started: update.started,
            ended: update.ended,
        })
    }
}

impl Iterator for DepthStream {
    type Item = Result<StreamFrame>;

    fn next(&mut self) -> Option<Self::Item> {
        let index = self.next;
        if index >= self.frames.len() {
            return None;
        }
        self.next += 1;
        Some(self.frame(index))
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        let left = self.frames.len() - self.next;
        (left, Some(left))
    }
}

impl ExactSizeIterator for DepthStream {}

/// Feeds one frame's perceived obstacles (their unified ellipsoids) to `tracker` at `time` and
/// returns the live obstacles by increasing id, with what the update did: the step of a
/// [`DepthStream`] after perception, for frames that come from elsewhere (a camera driver, the
/// synthetic camera).
pub fn track_perception(
    tracker: &mut Tracker,
    time: f64,
    perception: &Perception,
) -> Result<(Vec<TrackedObstacle>, TrackUpdate)> {
    let detections: Vec<Ellipsoid> = perception.obstacles.iter().map(|o| o.ellipsoid).collect();
    let update = tracker.update(time, &detections)?;
    let obstacles = tracker
        .tracks()
        .iter()
        .map(|t| TrackedObstacle {
            id: t.id,
            ellipsoid: t.ellipsoid_at(time),
            velocity: t.velocity,
            velocity_known: t.velocity_known(),
            missed: t.missed,
            detection: update.assigned.iter().position(|a| *a == Some(t.id)),
        })
        .collect();
    Ok((obstacles, update))
}

/// The files `pattern` names, sorted by file name: `dir/name` for one file, or a file name
/// with `*` wildcards (each matching any run of characters, none included) in a folder without
/// any. A wildcard does not match a leading `.` (hidden files, e.g. the temporaries of an
/// unfinished atomic write). Each match must be a regular file within [`ReadLimits::depth`].
///
/// Errors name the pattern: a wildcard in the folder part, a folder that cannot be listed, no
/// match, more than [`MAX_FRAMES`] matches.
pub fn frame_paths(pattern: &Path, limits: &ReadLimits) -> Result<Vec<PathBuf>> {
    let what = || format!("depth frames {}", pattern.display());
    let name = pattern
        .file_name()
        .ok_or_else(|| Error::invalid(what(), "names no file"))?;
    let dir = match pattern.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if dir.as_os_str().as_encoded_bytes().contains(&b'*') {
        return Err(Error::invalid(
            what(),
            "a `*` may only stand in the file name, not in the folder",
        ));
    }
    let name = name.as_encoded_bytes();
    let mut frames = Vec::new();
    if !name.contains(&b'*') {
        frames.push(pattern.to_path_buf());
    } else {
        let entries = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
        for entry in entries {
            let entry = entry.map_err(|e| Error::io(dir, e))?;
            let file = entry.file_name();
            if wildcard_match(name, file.as_encoded_bytes()) {
                if frames.len() == MAX_FRAMES {
                    return Err(Error::invalid(
                        what(),
                        format!("matches more than {MAX_FRAMES} files"),
                    ));
                }
                frames.push(entry.path());
            }
        }
        if frames.is_empty() {
            return Err(Error::invalid(what(), "matches no file"));
        }
        frames.sort_by(|a, b| a.file_name().cmp(&b.file_name()));
    }
    for f in &frames {
        check_file(f, InputKind::Depth, limits.depth)?;
    }
    Ok(frames)
}

/// Whether `name` matches `pattern`, where each `*` stands for any run of bytes (none
/// included) and every other byte for itself; a leading `.` of `name` only matches a leading
/// `.` of the pattern. Linear in `name` times the pattern's `*` count at worst (the classic
/// backtrack to the last `*`).
fn wildcard_match(pattern: &[u8], name: &[u8]) -> bool {
    if name.first() == Some(&b'.') && pattern.first() != Some(&b'.') {
        return false;
    }
    let (mut p, mut n) = (0, 0);
    let mut star: Option<(usize, usize)> = None;
    while n < name.len() {
        if p < pattern.len() && pattern[p] == b'*' {
            star = Some((p, n));
            p += 1;
        } else if p < pattern.len() && pattern[p] == name[n] {
            p += 1;
            n += 1;
        } else if let Some((sp, sn)) = star {
            p = sp + 1;
            n = sn + 1;
            star = Some((sp, sn + 1));
        } else {
            return false;
        }
    }
    pattern[p..].iter().all(|&b| b == b'*')
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wildcards_match_runs_of_characters() {
        let m = |p: &str, n: &str| wildcard_match(p.as_bytes(), n.as_bytes());
        assert!(m("*.png", "frame_000.png"));
        assert!(m("frame_*.png", "frame_.png"));
        assert!(m("f*_*.png", "frame_01.png"));
        assert!(m("*", "x"));
        assert!(m("a*b*c", "abbbc"));
        assert!(!m("*.png", "frame.pngx"));
        assert!(!m("*.png", "frame.pgm"));
        assert!(!m("frame_*.png", "other_1.png"));
        assert!(!m("a*b*c", "acb"));
        // Hidden files only match a pattern that starts with a dot.
        assert!(!m("*.png", ".frame.123-0.tmp.png"));
        assert!(m(".*.png", ".frame.png"));
    }
}
