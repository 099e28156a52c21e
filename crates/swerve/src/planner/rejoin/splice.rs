//! Beyond the paper (the rejoin, [`super`]): one stretch away from the obstacles made the
//! pre-planned motion (a join out, its replay, a join back), the bridge between two of the
//! rollout's bands, and the rollout with its splices in place.

use nalgebra::Vector3;

use super::Timing;
use super::motion::{Quintic, Replay, Sampled, State, gentlest_first};
use super::search::{Join, MEET, Search, spread};
use crate::action::dmp::Motion;
use crate::action::trajectory::Trajectory;

/// How many joins leaving the rollout before a stretch between two obstacles are tried for
/// a join back after it.
pub(super) const BACK_SEARCHES: usize = 6;

/// Two of the rollout's steps: a band's first and last, or the closest approaches in it that
/// a join back into it and a join out of it start from.
pub(super) type Steps = (usize, usize);

/// How a stretch away from the obstacles is made: the rollout up to sample `leave` and a
/// join to the pre-planned motion (none before the first obstacle), its replay, and a join
/// back into the rollout at its sample `back` (none after the last obstacle, where the
/// replay runs on to the pre-planned motion's end at the plan's pace).
pub(super) struct Splice {
    pub(super) leave: Option<(usize, Join)>,
    pub(super) replay: Vec<State>,
    pub(super) back: Option<(usize, Join)>,
}

/// The splice of the stretch `lo..=hi` of the pre-planned path ([`splice`]) at the first pace
/// that gives one. Between two obstacles the replay keeps the rollout's own time across the
/// stretch (its later samples keep theirs): at the plan's pace, else at the pace that
/// crosses the stretch as fast as the rollout does, else halfway. Elsewhere, at the plan's.
pub(super) fn splice_paced(
    search: &Search,
    m: &Sampled,
    bands: (&[Steps], &[Steps]),
    (after, before): (Option<usize>, Option<usize>),
    (lo, hi): (usize, usize),
    nominals: (usize, usize),
) -> Option<Splice> {
    let ends = bands.0;
    let paces = match (after, before) {
        (Some(a), Some(b)) => {
            let own = (ends[b].0 - ends[a].1) as f64;
            let f = ((hi - lo) as f64 / search.rate / own).clamp(0.5, 2.0);
            [1.0, f, 0.5 * (1.0 + f)]
        }
        _ => [1.0; 3],
    };
    (0..paces.len())
        .filter(|&i| i == 0 || (paces[i] - paces[i - 1]).abs() >= 0.05)
        .find_map(|i| {
            let pace = search.rate * paces[i];
            splice(search, m, bands, (after, before), (lo, hi), nominals, pace)
        })
}

/// The splice of the stretch `lo..=hi` of the pre-planned path, between the rollout's bands
/// `after` and `before` (module docs), if its joins are found. The rollout's samples after
/// it keep their times: the replay's pace is warped to fit between the joins (and, after
/// the last obstacle, to bring the pre-planned motion's sample at `T` to the plan's `tau T`).
fn splice(
    search: &Search,
    m: &Sampled,
    bands: (&[Steps], &[Steps]),
    (after, before): (Option<usize>, Option<usize>),
    (lo, hi): (usize, usize),
    (nominal_step, pre_nominal): (usize, usize),
    pace: f64,
) -> Option<Splice> {
    let (m_bands, closest) = bands;
    // Leave the rollout between its band's edge and its closest approach there (latest
    // first) for the pre-planned motion just past its band (nearest first); between two
    // obstacles, in the first half of the stretch.
    // After the last obstacle, the replay from the pre-planned sample `from` at the plan's
    // step `start`: the pre-planned sample at `T` at the plan's `tau T` if it is still ahead
    // (none if that step is already past), the rest at the plan's pace.
    let warp = |from: usize, start: usize| -> Option<Option<Replay>> {
        if pre_nominal <= from {
            return Some(None);
        }
        // A join that ends after `tau T` leaves the pre-planned motion late there.
        Some(Some(Replay {
            from: from as f64,
            to: pre_nominal as f64,
            samples: nominal_step.checked_sub(start).filter(|&k| k > 0)?,
            pace: (pace, pace),
        }))
    };
    let tail = |from: usize, start: usize| -> Option<Vec<State>> {
        let last = search.pre.len() - 1;
        let mut u = from as f64;
        let mut states = Vec::new();
        if let Some(w) = warp(from, start)? {
            states = w.states(&search.pre, search.peak)?;
            states.pop();
            u = pre_nominal as f64;
        }
        while u < last as f64 {
            states.push(search.pre.state_at(u, pace));
            u += pace;
        }
        states.push(search.pre.state(last, pace));
        Some(states)
    };
    // Back from the pre-planned motion just before its next band `k` (nearest first) into
    // the rollout between its band's edge and its closest approach (earliest first), the
    // replay starting at the pre-planned sample `from` at the plan's step `start_step`.
    let back_from = |k: usize, from: usize, start_step: usize| {
        let candidates = (0..MEET.len())
            .map(|i| search.meeting(hi, i, false))
            .filter(|&sg| sg > from)
            .flat_map(|sg| spread(m_bands[k].0, closest[k].0).map(move |n| (n, sg)))
            // Back by `tau T`: a splice that runs past it would leave the plan on the
            // pre-planned path's middle there, where the rollout is near its goal.
            .filter(|&(n, _)| n <= nominal_step)
            .map(|(n, sg)| (search.pre.state(sg, pace), m.state(n, 1.0), sg, (n, sg)));
        let replay = |(n, sg): (usize, usize), join: &Join| {
            let end_step = n.checked_sub(join.samples.len() + 1)?;
            Some(Replay {
                from: from as f64,
                to: sg as f64,
                samples: end_step.checked_sub(start_step).filter(|&k| k > 0)?,
                pace: (pace, pace),
            })
        };
        let fits = |tag, j: &Join| replay(tag, j).is_some_and(|r| r.fits(&search.pre, search.peak));
        let ((n, sg), join) = search.best_kept(candidates, fits)?;
        let states = replay((n, sg), &join)?.states(&search.pre, search.peak)?;
        Some((states, Some((n, join))))
    };
    let leave = match after {
        None => None,
        Some(k) => {
            let limit = if before.is_some() { (lo + hi) / 2 } else { hi };
            let candidates = || {
                (0..MEET.len())
                    .map(|i| search.meeting(lo, i, true))
                    .filter(|&sg| sg <= limit)
                    .flat_map(|sg| spread(m_bands[k].1, closest[k].1).map(move |n| (n, sg)))
                    .map(|(n, sg)| (m.state(n, 1.0), search.pre.state(sg, pace), sg, (n, sg)))
            };
            let start = |(n, _): (usize, usize), j: &Join| n + j.samples.len() + 1;
            match before {
                // Between two obstacles the join must leave time for a join back: the
                // gentlest leave first, else up to `BACK_SEARCHES` leaves that may.
                Some(b) => {
                    let gentlest = search.best_kept(candidates(), |_, _| true)?;
                    let (tag, j) = &gentlest;
                    if back_from(b, tag.1, start(*tag, j)).is_some() {
                        Some(gentlest)
                    } else {
                        let searches = std::cell::Cell::new(0);
                        let fits = |tag: (usize, usize), j: &Join| {
                            searches.set(searches.get() + 1);
                            searches.get() <= BACK_SEARCHES
                                && back_from(b, tag.1, start(tag, j)).is_some()
                        };
                        Some(search.best_kept(candidates(), fits)?)
                    }
                }
                // After the last obstacle the join must leave room for the tail's warp.
                None => {
                    let fits = |tag: (usize, usize), j: &Join| {
                        warp(tag.1, start(tag, j))
                            .is_some_and(|w| w.is_none_or(|w| w.fits(&search.pre, search.peak)))
                    };
                    Some(search.best_kept(candidates(), fits)?)
                }
            }
        }
    };
    // Where the replay starts: its pre-planned sample and its step in the plan.
    let (from, start_step) = leave
        .as_ref()
        .map_or((0, 0), |((n, sg), j)| (*sg, n + j.samples.len() + 1));
    let (replay, back) = match before {
        Some(k) => back_from(k, from, start_step)?,
        None => (tail(from, start_step)?, None),
    };
    if !(lo..=hi).all(|n| search.limits.allowed(&search.pre.x[n])) {
        return None;
    }
    Some(Splice {
        leave: leave.map(|((n, _), j)| (n, j)),
        replay,
        back,
    })
}

/// The bridge between two of the rollout's bands: a join from between the closest approach
/// and the edge of the first (`(edge, closest)`) to between the edge and the closest approach
/// of the second, in the rollout's own time (its later samples keep their times), all of it
/// within `2 Delta` of the obstacles and keeping the limits; the gentlest such. One that is
/// not over by `tau T` (`nominal_step`, where the plan's convergence is measured) passes it
/// no farther from `goal` than the rollout does.
pub(super) fn bridge(
    search: &Search,
    m: &Sampled,
    (first_edge, first_closest): (usize, usize),
    (second_edge, second_closest): (usize, usize),
    (nominal_step, goal): (usize, &Vector3<f64>),
) -> Option<Splice> {
    let tried: Vec<(usize, usize)> = spread(first_edge, first_closest)
        .flat_map(|n| spread(second_edge, second_closest).map(move |e| (n, e)))
        .filter(|&(n, e)| e > n + 2)
        .collect();
    let quintics: Vec<Quintic> = tried
        .iter()
        .map(|&(n, e)| Quintic::new(&m.state(n, 1.0), &m.state(e, 1.0), e - n, m.dt))
        .collect();
    gentlest_first(&quintics, search.peak).find_map(|i| {
        let (n, e) = tried[i];
        // Nothing beyond the band: a join there would stray from the pre-planned path.
        let join = search.join(&quintics[i], e - n, 0, 0.0)?;
        // One over after `tau T` passes it no farther from the goal than the rollout does.
        if n < nominal_step && nominal_step < e {
            let at = |x: &Vector3<f64>| (x - goal).norm();
            if at(&join.samples[nominal_step - n - 1].x) > at(&m.x[nominal_step]) {
                return None;
            }
        }
        let back = Join {
            samples: Vec::new(),
            stray: 0.0,
        };
        Some(Splice {
            leave: Some((n, join)),
            replay: Vec::new(),
            back: Some((e, back)),
        })
    })
}

/// The rollout with its splices in place, as a motion.
pub(super) fn assemble(
    m: &Sampled,
    splices: &[&Splice],
    modulated: &Motion,
    preplanned_arrived: bool,
    timing: Timing,
) -> Motion {
    let mut out = Trajectory::with_capacity(m.len());
    let push = |out: &mut Trajectory, s: &State| {
        out.t.push(out.t.len() as f64 * m.dt);
        out.positions.push(s.x);
        out.velocities.push(s.v);
    };
    let mut next = 0usize; // the rollout's next sample to take
    for s in splices {
        if let Some((n, join)) = &s.leave {
            for k in next..=*n {
                push(&mut out, &m.state(k, 1.0));
            }
            join.samples.iter().for_each(|j| push(&mut out, j));
        }
        s.replay.iter().for_each(|j| push(&mut out, j));
        next = match &s.back {
            Some((n, join)) => {
                join.samples.iter().for_each(|j| push(&mut out, j));
                *n
            }
            None => m.len(),
        };
    }
    for k in next..m.len() {
        push(&mut out, &m.state(k, 1.0));
    }
    let in_time = out
        .t
        .last()
        .is_some_and(|&t| t <= timing.arrival.limit * timing.nominal);
    let ends_replayed = splices.last().is_some_and(|s| s.back.is_none());
    let arrived = in_time
        && if ends_replayed {
            preplanned_arrived
        } else {
            modulated.arrived
        };
    let nominal = ((timing.nominal / m.dt).round() as usize).min(out.positions.len() - 1);
    Motion {
        trajectory: out,
        nominal,
        arrived,
    }
}
