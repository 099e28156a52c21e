//! Obstacle identity across depth frames (issue 14, "from a depth stream"; the paper's Sec. I
//! motivation of obstacles that appear and move while the robot moves): each frame's unified
//! ellipsoids ([`super::pipeline::perceive`]) are matched to the tracks of the previous frames,
//! so an obstacle keeps one id, and with it its decisions, while it moves.
//!
//! Not from the paper, which perceives once before the motion. The matching is greedy by
//! increasing distance between a track's predicted centre and a detection's centre, within a
//! gate (a distance, and optionally a bound on how much the shape may change): optimal
//! assignment buys nothing for the handful of objects a table holds, and the greedy order is
//! made deterministic (ties broken by track id, then by the detection's index). A track that
//! finds no detection coasts on its velocity for up to [`TrackerOptions::max_missed`] frames
//! (an object occluded for a frame keeps its id), then ends. A detection that finds no track
//! starts one with a fresh id.
//!
//! The velocity is an alpha-beta filter on the centre (the steady-state Kalman filter of a
//! constant-velocity model): each sighting corrects the predicted centre and velocity by
//! `alpha` and `beta / dt` times the innovation, with the gains of a least-squares line
//! through the sightings so far while those are larger (the second sighting gives the finite
//! difference of the two centres). For an object at constant velocity the estimate has no
//! steady-state error; the centre noise of a partial view (a few millimetres) is smoothed
//! where a raw finite difference at 30 Hz would multiply it by 30.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result, ensure_finite};
use crate::geometry::ellipsoid::Ellipsoid;

/// Options of a [`Tracker`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
#[non_exhaustive]
pub struct TrackerOptions {
    /// The largest distance (m) between a track's predicted centre and a detection's centre
    /// for the two to match. It must cover what an object moves between two frames beyond
    /// what the velocity predicts: a track seen once predicts no motion.
    pub gate: f64,
    /// The largest ratio between the sorted semi-axes of a track's ellipsoid and a detection's
    /// (`max_i max(a_i / b_i, b_i / a_i)`) for the two to match; `None` matches on distance
    /// only. A partial view of a moving object changes its fitted shape somewhat from frame to
    /// frame; a different object nearby usually changes it more.
    pub max_shape_ratio: Option<f64>,
    /// A track survives this many consecutive frames without a detection (predicted on its
    /// velocity), and ends at the next one it misses.
    pub max_missed: u32,
    /// Gain of the alpha-beta filter on the position, in `(0, 1]` (1: the measured centre).
    pub alpha: f64,
    /// Gain of the alpha-beta filter on the velocity, in `(0, 4 - 2 alpha)` (stability).
    pub beta: f64,
    /// At most this many tracks at once; detections beyond it stay untracked
    /// ([`TrackUpdate::assigned`] is `None`): the tracker's memory and work per frame are
    /// bounded whatever a frame holds.
    pub max_tracks: usize,
}

impl Default for TrackerOptions {
    /// A 10 cm gate (3 m/s at 30 Hz before the velocity is known), shapes within a factor of
    /// 2, tracks ending after 3 missed frames (0.1 s at 30 Hz), `alpha = 0.3` and the
    /// critically damped `beta = alpha^2 / (2 - alpha) = 0.053`, at most 64 tracks. With
    /// these gains a centre noise of `sigma` per axis leaves `0.075 sigma / dt` of noise on
    /// each velocity component (2 mm at 30 Hz: 4.5 mm/s, where a finite difference has
    /// 85 mm/s), and the velocity follows a change within about 10 frames
    /// (`tests/perception_stream.rs`).
    fn default() -> Self {
        Self {
            gate: 0.1,
            max_shape_ratio: Some(2.0),
            max_missed: 3,
            alpha: 0.3,
            beta: 0.3 * 0.3 / 1.7,
            max_tracks: 64,
        }
    }
}

impl TrackerOptions {
    /// Checks the values; the error names the option.
    pub fn validate(&self) -> Result<()> {
        ensure_finite("tracker gate", &[self.gate])?;
        if self.gate <= 0.0 {
            return Err(Error::invalid(
                "tracker gate",
                format!("must be positive, got {}", self.gate),
            ));
        }
        if let Some(r) = self.max_shape_ratio
            && (r.is_nan() || r < 1.0)
        {
            return Err(Error::invalid(
                "tracker max_shape_ratio",
                format!("must be at least 1, got {r}"),
            ));
        }
        ensure_finite("tracker alpha and beta", &[self.alpha, self.beta])?;
        if self.alpha <= 0.0 || self.alpha > 1.0 {
            return Err(Error::invalid(
                "tracker alpha",
                format!("must be in (0, 1], got {}", self.alpha),
            ));
        }
        if self.beta <= 0.0 || self.beta >= 4.0 - 2.0 * self.alpha {
            return Err(Error::invalid(
                "tracker beta",
                format!(
                    "must be in (0, 4 - 2 alpha) = (0, {}), got {}",
                    4.0 - 2.0 * self.alpha,
                    self.beta
                ),
            ));
        }
        if self.max_tracks == 0 {
            return Err(Error::invalid("tracker max_tracks", "must be at least 1"));
        }
        Ok(())
    }
}

/// One obstacle followed across frames.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct Track {
    /// The obstacle's identity: unique within a [`Tracker`], increasing in order of
    /// appearance, never reused.
    pub id: u64,
    /// The last detection's ellipsoid, its centre the filtered position at [`Track::updated`].
    pub ellipsoid: Ellipsoid,
    /// The estimated velocity of the centre (m/s); zero until the track is seen twice.
    pub velocity: Vector3<f64>,
    /// The time (s) of the last detection.
    pub updated: f64,
    /// How many frames the track was detected in.
    pub seen: u32,
    /// Consecutive frames without a detection, up to the current one.
    pub missed: u32,
}

impl Track {
    /// Whether the velocity is an estimate (the track was seen at least twice) rather than
    /// the zero of a first sighting.
    pub fn velocity_known(&self) -> bool {
        self.seen >= 2
    }

    /// The centre predicted at time `t` on the constant-velocity model.
    pub fn center_at(&self, t: f64) -> Vector3<f64> {
        self.ellipsoid.center + self.velocity * (t - self.updated)
    }

    /// The ellipsoid moved to its predicted centre at time `t` (where the online loop should
    /// expect the obstacle to be).
    pub fn ellipsoid_at(&self, t: f64) -> Ellipsoid {
        Ellipsoid {
            center: self.center_at(t),
            ..self.ellipsoid
        }
    }
}

/// What one [`Tracker::update`] did.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[non_exhaustive]
pub struct TrackUpdate {
    /// Per detection, in the frame's order: the id of its track (an existing one it matched
    /// or one it started), `None` when [`TrackerOptions::max_tracks`] left it untracked.
    pub assigned: Vec<Option<u64>>,
    /// The ids of the tracks this frame started.
    pub started: Vec<u64>,
    /// The ids of the tracks that ended this frame (missed more than
    /// [`TrackerOptions::max_missed`] frames in a row): their obstacles are gone.
    pub ended: Vec<u64>,
}

/// Matches each frame's detections to the tracks of the previous frames and keeps each
/// track's velocity (see the module's documentation).
#[derive(Debug, Clone)]
pub struct Tracker {
    options: TrackerOptions,
    /// Live tracks, by increasing id.
    tracks: Vec<Track>,
    next_id: u64,
    last_time: Option<f64>,
}

impl Tracker {
    /// A tracker without tracks; the first id is 0.
    pub fn new(options: TrackerOptions) -> Result<Self> {
        options.validate()?;
        Ok(Self {
            options,
            tracks: Vec::new(),
            next_id: 0,
            last_time: None,
        })
    }

    /// The options.
    pub fn options(&self) -> &TrackerOptions {
        &self.options
    }

    /// The live tracks, by increasing id: those detected in the last frame (`missed == 0`)
    /// and those coasting through a few missed frames.
    pub fn tracks(&self) -> &[Track] {
        &self.tracks
    }

    /// The live track of id `id`.
    pub fn track(&self, id: u64) -> Option<&Track> {
        self.tracks
            .binary_search_by_key(&id, |t| t.id)
            .ok()
            .map(|i| &self.tracks[i])
    }

    /// The time of the last frame, if any.
    pub fn last_time(&self) -> Option<f64> {
        self.last_time
    }

    /// Takes the frame at `time` (s, after the previous frame's) with its detections: matches
    /// them to the tracks, updates the matched tracks' positions and velocities, starts a
    /// track per unmatched detection and ends the tracks that missed too many frames.
    ///
    /// Errors: a time that is not finite or not after the previous frame's, a detection with
    /// a non-finite centre or non-positive semi-axes (named by its index).
    pub fn update(&mut self, time: f64, detections: &[Ellipsoid]) -> Result<TrackUpdate> {
        self.check_frame(time, detections)?;
        let pairs = self.candidates(time, detections);
        let mut assigned: Vec<Option<u64>> = vec![None; detections.len()];
        let mut track_taken = vec![false; self.tracks.len()];
        for (_, ti, di) in pairs {
            if track_taken[ti] || assigned[di].is_some() {
                continue;
            }
            track_taken[ti] = true;
            assigned[di] = Some(self.tracks[ti].id);
            correct(&mut self.tracks[ti], &detections[di], time, &self.options);
        }
        let mut ended = Vec::new();
        let max_missed = self.options.max_missed;
        let mut k = 0;
        self.tracks.retain_mut(|t| {
            let taken = track_taken[k];
            k += 1;
            if !taken {
                t.missed += 1;
            }
            let keep = t.missed <= max_missed;
            if !keep {
                ended.push(t.id);
            }
            keep
        });
        let mut started = Vec::new();
        for (slot, d) in assigned.iter_mut().zip(detections) {
            if slot.is_some() || self.tracks.len() >= self.options.max_tracks {
                continue;
            }
            let id = self.next_id;
            self.next_id += 1;
            self.tracks.push(Track {
                id,
                ellipsoid: *d,
                velocity: Vector3::zeros(),
                updated: time,
                seen: 1,
                missed: 0,
            });
            *slot = Some(id);
            started.push(id);
        }
        self.last_time = Some(time);
        Ok(TrackUpdate {
            assigned,
            started,
            ended,
        })
    }

    /// The frame's time and detections checked.
    fn check_frame(&self, time: f64, detections: &[Ellipsoid]) -> Result<()> {
        ensure_finite("frame time", &[time])?;
        if let Some(last) = self.last_time
            && time <= last
        {
            return Err(Error::invalid(
                "frame time",
                format!("{time} s is not after the previous frame's {last} s"),
            ));
        }
        for (j, d) in detections.iter().enumerate() {
            let what = format!("detections[{j}]");
            ensure_finite(&what, d.center.as_slice())?;
            ensure_finite(&what, d.semi_axes.as_slice())?;
            if d.semi_axes.iter().any(|&a| a <= 0.0) {
                return Err(Error::invalid(what, "semi-axes must be positive"));
            }
        }
        Ok(())
    }

    /// Every (distance, track index, detection index) within the gates, in matching order:
    /// by increasing distance, ties by track id (the tracks are sorted by id), then by
    /// detection index.
    fn candidates(&self, time: f64, detections: &[Ellipsoid]) -> Vec<(f64, usize, usize)> {
        let mut pairs = Vec::new();
        for (ti, track) in self.tracks.iter().enumerate() {
            let predicted = track.center_at(time);
            for (di, d) in detections.iter().enumerate() {
                let distance = (d.center - predicted).norm();
                let similar = self
                    .options
                    .max_shape_ratio
                    .is_none_or(|r| shape_ratio(&track.ellipsoid, d) <= r);
                if distance <= self.options.gate && similar {
                    pairs.push((distance, ti, di));
                }
            }
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
        pairs
    }
}

/// The alpha-beta correction of `track` by the detection `d` at `time`; the track takes the
/// detection's shape. The `n`-th sighting uses the gains of a least-squares line through the
/// `n` centres so far, `alpha_n = 2 (2n - 1) / (n (n + 1))`, `beta_n = 6 / (n (n + 1))`
/// (the second sighting: the finite difference), until they fall to the steady-state gains
/// of the options: a track's first velocity is as good as its few sightings allow, not the
/// slow transient of fixed gains from a noisy first difference.
fn correct(track: &mut Track, d: &Ellipsoid, time: f64, options: &TrackerOptions) {
    let dt = time - track.updated;
    let n = f64::from(track.seen) + 1.0;
    let alpha = options.alpha.max(2.0 * (2.0 * n - 1.0) / (n * (n + 1.0)));
    let beta = options.beta.max(6.0 / (n * (n + 1.0)));
    let predicted = track.center_at(time);
    let innovation = d.center - predicted;
    track.velocity += innovation * (beta / dt);
    track.ellipsoid = Ellipsoid {
        center: predicted + innovation * alpha,
        ..*d
    };
    track.updated = time;
    track.seen = track.seen.saturating_add(1);
    track.missed = 0;
}

/// `max_i max(a_i / b_i, b_i / a_i)` over the sorted semi-axes of `a` and `b`: 1 for equal
/// shapes whatever their orientations.
fn shape_ratio(a: &Ellipsoid, b: &Ellipsoid) -> f64 {
    let sorted = |e: &Ellipsoid| {
        let mut s = [e.semi_axes.x, e.semi_axes.y, e.semi_axes.z];
        s.sort_by(f64::total_cmp);
        s
    };
    let (sa, sb) = (sorted(a), sorted(b));
    sa.iter()
        .zip(&sb)
        .map(|(x, y)| (x / y).max(y / x))
        .fold(1.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ball(x: f64, y: f64, r: f64) -> Ellipsoid {
        Ellipsoid::sphere(Vector3::new(x, y, 0.1), r).unwrap()
    }

    #[test]
    fn shape_ratio_ignores_orientation() {
        let a = Ellipsoid::axis_aligned(Vector3::zeros(), Vector3::new(0.1, 0.2, 0.3)).unwrap();
        let b = Ellipsoid::axis_aligned(Vector3::zeros(), Vector3::new(0.3, 0.1, 0.2)).unwrap();
        assert_eq!(shape_ratio(&a, &b), 1.0);
        let c = Ellipsoid::axis_aligned(Vector3::zeros(), Vector3::new(0.1, 0.2, 0.9)).unwrap();
        assert!((shape_ratio(&a, &c) - 3.0).abs() < 1e-12);
    }

    #[test]
    fn options_are_checked() {
        let bad = [
            TrackerOptions {
                gate: 0.0,
                ..TrackerOptions::default()
            },
            TrackerOptions {
                alpha: 1.5,
                ..TrackerOptions::default()
            },
            TrackerOptions {
                beta: 3.5,
                ..TrackerOptions::default()
            },
            TrackerOptions {
                max_shape_ratio: Some(0.5),
                ..TrackerOptions::default()
            },
            TrackerOptions {
                max_tracks: 0,
                ..TrackerOptions::default()
            },
        ];
        for (o, key) in bad
            .iter()
            .zip(["gate", "alpha", "beta", "max_shape_ratio", "max_tracks"])
        {
            let e = Tracker::new(*o).unwrap_err();
            assert!(matches!(e, Error::InvalidInput { .. }), "{e}");
            assert!(e.to_string().contains(key), "{e}");
        }
    }

    #[test]
    fn times_must_increase_and_detections_be_finite() {
        let mut t = Tracker::new(TrackerOptions::default()).unwrap();
        t.update(0.0, &[ball(0.0, 0.0, 0.05)]).unwrap();
        assert!(matches!(
            t.update(0.0, &[]).unwrap_err(),
            Error::InvalidInput { .. }
        ));
        assert!(t.update(f64::NAN, &[]).is_err());
        let mut nan = ball(0.0, 0.0, 0.05);
        nan.center.y = f64::NAN;
        let e = t.update(0.1, &[ball(0.0, 0.0, 0.05), nan]).unwrap_err();
        assert!(e.to_string().contains("detections[1]"), "{e}");
        // A refused frame changes nothing.
        assert_eq!(t.tracks().len(), 1);
        assert_eq!(t.last_time(), Some(0.0));
    }

    #[test]
    fn ties_are_broken_by_track_id_then_detection_index() {
        // Two tracks and two detections all equally far apart: track 0 takes detection 0.
        let mut t = Tracker::new(TrackerOptions::default()).unwrap();
        t.update(0.0, &[ball(0.0, 0.0, 0.05), ball(0.0, 0.04, 0.05)])
            .unwrap();
        let u = t
            .update(0.1, &[ball(0.02, 0.02, 0.05), ball(-0.02, 0.02, 0.05)])
            .unwrap();
        assert_eq!(u.assigned, vec![Some(0), Some(1)]);
    }

    #[test]
    fn the_track_bound_leaves_extra_detections_untracked() {
        let mut t = Tracker::new(TrackerOptions {
            max_tracks: 2,
            ..TrackerOptions::default()
        })
        .unwrap();
        let u = t
            .update(
                0.0,
                &[
                    ball(0.0, 0.0, 0.05),
                    ball(0.5, 0.0, 0.05),
                    ball(1.0, 0.0, 0.05),
                ],
            )
            .unwrap();
        assert_eq!(u.assigned, vec![Some(0), Some(1), None]);
        assert_eq!(t.tracks().len(), 2);
    }

    #[test]
    fn a_different_shape_starts_a_new_track() {
        let mut t = Tracker::new(TrackerOptions::default()).unwrap();
        t.update(0.0, &[ball(0.0, 0.0, 0.05)]).unwrap();
        let u = t.update(0.1, &[ball(0.01, 0.0, 0.15)]).unwrap();
        assert_eq!(u.started, vec![1]);
        let mut t = Tracker::new(TrackerOptions {
            max_shape_ratio: None,
            ..TrackerOptions::default()
        })
        .unwrap();
        t.update(0.0, &[ball(0.0, 0.0, 0.05)]).unwrap();
        assert_eq!(
            t.update(0.1, &[ball(0.01, 0.0, 0.15)]).unwrap().assigned,
            vec![Some(0)]
        );
    }
}
