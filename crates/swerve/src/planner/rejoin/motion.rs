//! Beyond the paper (the rejoin, [`super`]): the motions it splices. A sampled motion's
//! states, the quintic join between two states (position, velocity and acceleration matched
//! at both ends: the minimum-jerk join), its peak acceleration, and the replay of the
//! pre-planned motion on its own path along a cubic time warp.

use nalgebra::Vector3;

use crate::action::trajectory::Trajectory;

/// At how many points of its time a join's peak acceleration is taken.
pub(super) const PEAK_POINTS: usize = 32;

/// A state of a motion: position, velocity, acceleration.
#[derive(Debug, Clone, Copy)]
pub(super) struct State {
    pub(super) x: Vector3<f64>,
    pub(super) v: Vector3<f64>,
    pub(super) a: Vector3<f64>,
}

/// A motion sampled at a fixed step, with its accelerations (central differences of the
/// velocities).
pub(super) struct Sampled<'a> {
    pub(super) x: &'a [Vector3<f64>],
    pub(super) v: &'a [Vector3<f64>],
    pub(super) dt: f64,
}

impl<'a> Sampled<'a> {
    pub(super) fn new(t: &'a Trajectory) -> Option<Self> {
        let dt = t.t.get(1)? - t.t[0];
        (t.positions.len() >= 3 && dt > 0.0).then_some(Self {
            x: &t.positions,
            v: &t.velocities,
            dt,
        })
    }

    pub(super) fn len(&self) -> usize {
        self.x.len()
    }

    pub(super) fn acceleration(&self, n: usize) -> Vector3<f64> {
        let (a, b) = (n.saturating_sub(1), (n + 1).min(self.len() - 1));
        (self.v[b] - self.v[a]) / ((b - a) as f64 * self.dt)
    }

    pub(super) fn peak_acceleration(&self) -> f64 {
        (0..self.len())
            .map(|n| self.acceleration(n).norm())
            .fold(0.0, f64::max)
    }

    /// The state at sample `n`, replayed `rate` times as fast.
    pub(super) fn state(&self, n: usize, rate: f64) -> State {
        State {
            x: self.x[n],
            v: self.v[n] * rate,
            a: self.acceleration(n) * rate * rate,
        }
    }

    /// The state at the fractional sample `u` (linear between samples), replayed `rate`
    /// times as fast.
    pub(super) fn state_at(&self, u: f64, rate: f64) -> State {
        let k = (u.floor() as usize).min(self.len() - 2);
        let f = (u - k as f64).clamp(0.0, 1.0);
        let (s, e) = (self.state(k, rate), self.state(k + 1, rate));
        State {
            x: s.x + (e.x - s.x) * f,
            v: s.v + (e.v - s.v) * f,
            a: s.a + (e.a - s.a) * f,
        }
    }
}

/// The quintic from `from` to `to` over `steps` steps of `dt`: its coefficients in the
/// normalised time `s = t / (steps dt)`.
pub(super) struct Quintic {
    pub(super) c: [Vector3<f64>; 6],
    pub(super) duration: f64,
}

impl Quintic {
    pub(super) fn new(from: &State, to: &State, steps: usize, dt: f64) -> Self {
        let t = steps as f64 * dt;
        let (c0, c1, c2) = (from.x, from.v * t, from.a * (t * t / 2.0));
        let d = to.x - c0 - c1 - c2;
        let dv = to.v * t - c1 - c2 * 2.0;
        let da = to.a * (t * t) - c2 * 2.0;
        Self {
            c: [
                c0,
                c1,
                c2,
                d * 10.0 - dv * 4.0 + da * 0.5,
                d * -15.0 + dv * 7.0 - da,
                d * 6.0 - dv * 3.0 + da * 0.5,
            ],
            duration: t,
        }
    }

    /// The largest acceleration at [`PEAK_POINTS`] points evenly spread in its time (the
    /// same points at any step: a join's rank does not depend on the control rate).
    pub(super) fn peak(&self) -> f64 {
        self.peak_at(0..=PEAK_POINTS)
    }

    /// A lower bound of [`Self::peak`], a tenth of its cost: the largest acceleration at its
    /// ends and its middle (three of the same points).
    pub(super) fn peak_bound(&self) -> f64 {
        self.peak_at([0, PEAK_POINTS / 2, PEAK_POINTS])
    }

    /// The largest acceleration at the points `k / PEAK_POINTS` of its time.
    pub(super) fn peak_at(&self, points: impl IntoIterator<Item = usize>) -> f64 {
        let c = &self.c;
        let (a0, a1, a2, a3) = (c[2] * 2.0, c[3] * 6.0, c[4] * 12.0, c[5] * 20.0);
        let peak = points
            .into_iter()
            .map(|k| {
                let s = k as f64 / PEAK_POINTS as f64;
                (a0 + (a1 + (a2 + a3 * s) * s) * s).norm_squared()
            })
            .fold(0.0, f64::max);
        peak.sqrt() / (self.duration * self.duration)
    }

    pub(super) fn at(&self, s: f64) -> State {
        let c = &self.c;
        let t = self.duration;
        State {
            x: c[0] + (c[1] + (c[2] + (c[3] + (c[4] + c[5] * s) * s) * s) * s) * s,
            v: (c[1] + (c[2] * 2.0 + (c[3] * 3.0 + (c[4] * 4.0 + c[5] * (5.0 * s)) * s) * s) * s)
                / t,
            a: (c[2] * 2.0 + (c[3] * 6.0 + (c[4] * 12.0 + c[5] * (20.0 * s)) * s) * s) / (t * t),
        }
    }
}

/// The indices of `quintics` whose peak acceleration is within `limit`, gentlest first (equal
/// peaks in their order): a peak is taken in full only when its cheap lower bound
/// ([`Quintic::peak_bound`]) comes first, so a search that takes one of the first few
/// candidates ranks only those.
pub(super) fn gentlest_first(quintics: &[Quintic], limit: f64) -> impl Iterator<Item = usize> + '_ {
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;
    /// A rank: the peak (or its bound, `exact` false), then the index.
    #[derive(PartialEq)]
    struct Rank(f64, usize, bool);
    impl Eq for Rank {}
    impl PartialOrd for Rank {
        fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
            Some(self.cmp(other))
        }
    }
    impl Ord for Rank {
        fn cmp(&self, other: &Self) -> std::cmp::Ordering {
            self.0.total_cmp(&other.0).then(self.1.cmp(&other.1))
        }
    }
    let mut heap: BinaryHeap<Reverse<Rank>> = quintics
        .iter()
        .enumerate()
        .map(|(i, q)| Reverse(Rank(q.peak_bound(), i, false)))
        .collect();
    std::iter::from_fn(move || {
        while let Some(Reverse(Rank(peak, i, exact))) = heap.pop() {
            if peak > limit {
                return None;
            }
            if exact {
                return Some(i);
            }
            heap.push(Reverse(Rank(quintics[i].peak(), i, true)));
        }
        None
    })
}

/// A replay of the pre-planned motion over `samples` steps, from its sample `from` to `to`,
/// its pace (pre-planned samples per step) going from `pace.0` to `pace.1` along a cubic in
/// time (a time warp: the positions stay on the pre-planned path).
#[derive(Debug, Clone, Copy)]
pub(super) struct Replay {
    pub(super) from: f64,
    pub(super) to: f64,
    pub(super) samples: usize,
    pub(super) pace: (f64, f64),
}

impl Replay {
    /// The pre-planned sample and the pace at step `j` (`0..=samples`).
    pub(super) fn at(&self, j: usize) -> (f64, f64) {
        let k = self.samples.max(1) as f64;
        let s = j as f64 / k;
        let (s2, s3) = (s * s, s * s * s);
        let (a, b) = (self.from, self.to);
        let (r0, r1) = (self.pace.0 * k, self.pace.1 * k);
        let u = (2.0 * s3 - 3.0 * s2 + 1.0) * a
            + (s3 - 2.0 * s2 + s) * r0
            + (-2.0 * s3 + 3.0 * s2) * b
            + (s3 - s2) * r1;
        let du = ((6.0 * s2 - 6.0 * s) * a
            + (3.0 * s2 - 4.0 * s + 1.0) * r0
            + (-6.0 * s2 + 6.0 * s) * b
            + (3.0 * s2 - 2.0 * s) * r1)
            / k;
        (u, du)
    }

    /// Its states, if its pace stays positive and its acceleration within `peak`.
    pub(super) fn states(&self, pre: &Sampled, peak: f64) -> Option<Vec<State>> {
        let mut out: Vec<State> = Vec::with_capacity(self.samples + 1);
        self.walk(pre, peak, |s| out.push(s)).then_some(out)
    }

    /// Whether its pace stays positive and its acceleration within `peak` (no allocation).
    pub(super) fn fits(&self, pre: &Sampled, peak: f64) -> bool {
        self.walk(pre, peak, |_| {})
    }

    /// Its states in order, each given to `each`, while they keep the limits of
    /// [`Self::states`]; whether all did.
    pub(super) fn walk(&self, pre: &Sampled, peak: f64, mut each: impl FnMut(State)) -> bool {
        let mut last: Option<Vector3<f64>> = None;
        for j in 0..=self.samples {
            let (u, du) = self.at(j);
            if du <= 0.0 {
                return false;
            }
            let mut s = pre.state_at(u, du);
            if let Some(v) = last {
                s.a = (s.v - v) / pre.dt;
                if s.a.norm() > peak {
                    return false;
                }
            }
            last = Some(s.v);
            each(s);
        }
        true
    }
}
