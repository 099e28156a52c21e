//! The rejoin's unit tests: joins, replays, the stray search, bridges and bands on
//! analytic motions.

use proptest::prelude::*;

use super::motion::{Quintic, Replay, State};
use super::search::{beyond, leading};
use super::*;
use crate::action::trajectory::Trajectory;
use crate::geometry::distance_to_segment;

proptest! {
    /// The stray search steps over segments by the path's length, and must still find
    /// the nearest of them (or one within `floor`): on a spiral that slows into a crowded
    /// end, from any sample, against every segment of the window.
    #[test]
    fn the_stray_search_finds_the_nearest_segment(
        x in prop::array::uniform3(-0.3..0.3f64),
        slow in 0.5..8.0f64,
        window in (0usize..400, 0usize..400),
        start in 0usize..400,
        floor in 0.0..0.05f64,
    ) {
        let path: Vec<Vector3<f64>> = (0..400)
            .map(|k| {
                let s = 1.0 - (-slow * k as f64 / 400.0).exp();
                let r = 0.2 * (1.0 - 0.8 * s);
                Vector3::new(r * (9.0 * s).cos(), r * (9.0 * s).sin(), 0.02 * s)
            })
            .collect();
        let mut arc = vec![0.0];
        for w in path.windows(2) {
            arc.push(arc.last().unwrap() + (w[1] - w[0]).norm());
        }
        let x = Vector3::from(x);
        let (lo, hi) = (window.0.min(window.1), window.0.max(window.1));
        let (d, k) = beyond(&x, (&path, &arc), (lo, hi), start, floor);
        let exact = distance_to(&x, &path, lo, hi);
        if exact > floor || d > floor {
            prop_assert!((d - exact).abs() <= 1e-12, "{d} against {exact}");
        }
        if lo < hi {
            prop_assert!(k >= lo && k < hi);
            prop_assert_eq!(d, distance_to_segment(&x, &path[k], &path[k + 1]));
        }
    }

    /// The exponential search counts what a scan counts.
    #[test]
    fn leading_counts_the_leading_trues(n in 0usize..300, t in 0usize..320) {
        prop_assert_eq!(leading(n, |i| i < t), t.min(n));
    }
}

fn state(x: [f64; 3], v: [f64; 3], a: [f64; 3]) -> State {
    State {
        x: Vector3::from(x),
        v: Vector3::from(v),
        a: Vector3::from(a),
    }
}

/// The step of the test motions (s).
const DT: f64 = 0.005;

/// A motion along x at 0.3 m/s for `n` steps of [`DT`], `lateral(x)` off it in y.
fn along_x(n: usize, lateral: &dyn Fn(f64) -> f64) -> Motion {
    let mut tr = Trajectory::with_capacity(n);
    for k in 0..n {
        let (t, x) = (k as f64 * DT, 0.3 * k as f64 * DT);
        let dy = (lateral(x + 1e-6) - lateral(x - 1e-6)) / 2e-6 * 0.3;
        tr.t.push(t);
        tr.positions.push(Vector3::new(x, lateral(x), 0.0));
        tr.velocities.push(Vector3::new(0.3, dy, 0.0));
    }
    Motion {
        trajectory: tr,
        nominal: n - 1,
        arrived: true,
    }
}

fn sigmoid(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

/// The smallest signed distance from `x` to `obstacles`.
fn distance(obstacles: &[Ellipsoid], x: &Vector3<f64>) -> f64 {
    obstacles
        .iter()
        .map(|e| e.signed_distance(x))
        .fold(f64::INFINITY, f64::min)
}

/// `modulated` rejoined to `pre` round `obstacles` at `Delta` = 3 cm, at `tau` = 1 with
/// its last sample at `tau T`; and the rollout's own clearance.
fn rejoined(
    modulated: &Motion,
    pre: &Motion,
    obstacles: &[Ellipsoid],
    tail: bool,
) -> (Option<Motion>, f64) {
    let last = modulated.trajectory.positions.len() - 1;
    rejoined_by(modulated, pre, obstacles, tail, last)
}

/// [`rejoined`], `tau T` at the rollout's step `nominal`.
fn rejoined_by(
    modulated: &Motion,
    pre: &Motion,
    obstacles: &[Ellipsoid],
    tail: bool,
    nominal: usize,
) -> (Option<Motion>, f64) {
    let m = &modulated.trajectory.positions;
    let own = m
        .iter()
        .map(|x| distance(obstacles, x))
        .fold(f64::INFINITY, f64::min);
    let arrival = Arrival::default();
    let timing = Timing {
        tau: 1.0,
        nominal: nominal as f64 * DT,
        arrival: &arrival,
        goal: pre.trajectory.positions.last().unwrap(),
    };
    let limits = Limits {
        obstacles,
        clearance: 0.03,
        table: None,
        workspace: None,
        own_clearance: own,
    };
    (rejoin(modulated, pre, tail, timing, limits), own)
}

#[test]
fn a_join_matches_both_states() {
    let (from, to) = (
        state([0.0, 0.1, 0.0], [0.3, -0.2, 0.0], [1.0, 0.0, -2.0]),
        state([0.2, 0.0, 0.05], [0.3, 0.0, 0.1], [0.0, 0.5, 0.0]),
    );
    let q = Quintic::new(&from, &to, 80, 0.005);
    for (s, want) in [(0.0, from), (1.0, to)] {
        let got = q.at(s);
        assert!((got.x - want.x).norm() < 1e-12);
        assert!((got.v - want.v).norm() < 1e-10);
        assert!((got.a - want.a).norm() < 1e-8);
    }
}

#[test]
fn a_replay_at_its_own_pace_is_uniform() {
    let r = Replay {
        from: 10.0,
        to: 60.0,
        samples: 100,
        pace: (0.5, 0.5),
    };
    for j in 0..=100 {
        let (u, du) = r.at(j);
        assert!((u - (10.0 + 0.5 * j as f64)).abs() < 1e-9, "{j}: {u}");
        assert!((du - 0.5).abs() < 1e-9);
    }
}

#[test]
fn runs_are_the_set_stretches() {
    let f = [true, true, false, false, true, false, true];
    assert_eq!(runs(&f), vec![(0, 1), (4, 4), (6, 6)]);
    assert!(runs(&[false; 4]).is_empty());
}

/// Two balls 10 cm apart on the pre-planned line (x = 0.43 and 0.53), the rollout 5 cm off
/// it past both and bulging to 9 cm between them.
fn bulge_between_two_balls() -> (Motion, Motion, [Ellipsoid; 2]) {
    let lateral = |x: f64| {
        0.05 * (sigmoid((x - 0.40) / 0.01) - sigmoid((x - 0.56) / 0.01))
            + 0.04 * (-((x - 0.48) / 0.02).powi(2)).exp()
    };
    let balls = [
        Ellipsoid::sphere(Vector3::new(0.43, 0.0, 0.0), 0.015).unwrap(),
        Ellipsoid::sphere(Vector3::new(0.53, 0.0, 0.0), 0.015).unwrap(),
    ];
    (along_x(400, &|_| 0.0), along_x(400, &lateral), balls)
}

/// Two balls 10 cm apart on a line, the rollout 5 cm off it past both and bulging to
/// 9 cm between them, out of both bands: the pre-planned line is within `2 Delta` of one
/// or the other throughout, so nothing is replayed there, and the bulge is bridged
/// within the bands in the rollout's own time.
#[test]
fn a_bulge_between_two_obstacles_is_bridged_within_their_bands() {
    let (pre, modulated, balls) = bulge_between_two_balls();
    let (delta, m) = (0.03, &modulated.trajectory.positions);
    assert!(
        m.iter()
            .any(|x| distance(&balls, x) > 2.0 * delta && x.y > 0.08)
    );
    let (out, own) = rejoined(&modulated, &pre, &balls, true);
    let out = out.expect("bridged");
    let p = &out.trajectory.positions;
    assert_eq!(p.len(), m.len(), "the rollout's own time");
    // The bulge is gone (the stretches before and after the balls are replayed).
    let between = p.iter().filter(|x| (0.45..0.51).contains(&x.x));
    assert!(between.clone().count() > 30);
    assert!(
        between.clone().all(|x| x.y < 0.07),
        "{:?}",
        between.collect::<Vec<_>>()
    );
    for x in p {
        let d = distance(&balls, x);
        assert!(d >= own.min(delta) - 1e-9, "{d}");
        assert!(d <= 2.0 * delta || x.y.abs() <= STRAY, "{x:?} {d}");
    }
}

/// A rollout that bulges out of the band of an obstacle the pre-planned path stays near
/// has a band more than the pre-planned path: its two bands there pass one, and the
/// stretch between the obstacles is still replayed.
#[test]
fn a_band_left_and_entered_again_passes_one_band() {
    let gauss = |x: f64, c: f64, w: f64| (-((x - c) / w).powi(2)).exp();
    let lateral = |x: f64| {
        0.04 * gauss(x, 0.15, 0.04)
            + 0.02 * (sigmoid((x - 0.24) / 0.01) - sigmoid((x - 0.36) / 0.01))
            + 0.04 * gauss(x, 0.45, 0.04)
            + 0.06 * gauss(x, 0.45, 0.012)
    };
    let (pre, modulated) = (along_x(400, &|_| 0.0), along_x(400, &lateral));
    let balls = [
        Ellipsoid::sphere(Vector3::new(0.15, 0.0, 0.0), 0.015).unwrap(),
        Ellipsoid::sphere(Vector3::new(0.45, 0.0, 0.0), 0.015).unwrap(),
    ];
    let m = &modulated.trajectory.positions;
    let flags: Vec<bool> = m.iter().map(|x| distance(&balls, x) <= 0.06).collect();
    assert_eq!(
        runs(&flags).len(),
        3,
        "the rollout leaves the second band once"
    );
    let (out, _) = rejoined(&modulated, &pre, &balls, true);
    let p = out.expect("rejoined").trajectory.positions;
    let between = p.iter().filter(|x| (0.27..0.33).contains(&x.x));
    assert!(between.clone().count() > 30);
    assert!(
        between.clone().all(|x| x.y.abs() <= STRAY),
        "{:?}",
        between.collect::<Vec<_>>()
    );
}

/// A motion slower than planned is still in the bulge at `tau T`: the bridge runs past it,
/// passing it nearer the goal than the bulge does.
#[test]
fn a_bulge_at_tau_t_is_bridged_past_it() {
    let (pre, modulated, balls) = bulge_between_two_balls();
    // `tau T` at x = 0.48, the bulge's top, before the second ball's band.
    let nominal = 320;
    let m = &modulated.trajectory.positions;
    let second = (0..m.len())
        .find(|&k| m[k].x > 0.5 && distance(&balls, &m[k]) <= 0.06)
        .unwrap();
    assert!(second > nominal, "{second}");
    let (out, _) = rejoined_by(&modulated, &pre, &balls, true, nominal);
    let p = out.expect("bridged").trajectory.positions;
    let goal = pre.trajectory.positions.last().unwrap();
    assert!((p[nominal] - goal).norm() <= (m[nominal] - goal).norm());
    assert!(
        p[nominal].y < 0.07 && m[nominal].y > 0.08,
        "{:?}",
        p[nominal]
    );
}

/// Without the tail (a pre-planned motion that runs past its goal), the stretch after the
/// last obstacle is still replayed, up to `NEAR_GOAL` of the goal, and joined back into
/// the rollout's own end, which is kept.
#[test]
fn without_the_tail_the_rollout_keeps_its_own_end() {
    // Round a ball at x = 0.3, left 3 cm off, back on the line near the goal (0.5985).
    let lateral = |x: f64| {
        0.06 * (-((x - 0.3) / 0.03).powi(2)).exp()
            + 0.03 * sigmoid((x - 0.3) / 0.02) * (1.0 - sigmoid((x - 0.55) / 0.01))
    };
    let (pre, modulated) = (along_x(400, &|_| 0.0), along_x(400, &lateral));
    let ball = [Ellipsoid::sphere(Vector3::new(0.3, 0.0, 0.0), 0.02).unwrap()];
    let (delta, m) = (0.03, &modulated.trajectory.positions);
    assert!(m.iter().any(|x| x.x > 0.45 && x.x < 0.5 && x.y > 0.025));
    let (out, own) = rejoined(&modulated, &pre, &ball, false);
    let out = out.expect("rejoined");
    let p = &out.trajectory.positions;
    assert_eq!(p.len(), m.len());
    assert_eq!(p[p.len() - 1], m[m.len() - 1], "the rollout's own end");
    for x in p {
        assert!(ball[0].signed_distance(x) >= own.min(delta) - 1e-9);
        if ball[0].signed_distance(x) > 2.0 * delta && x.x < 0.57 {
            assert!(x.y.abs() <= STRAY, "{x:?}");
        }
    }
}

/// A motion along x at 0.3 m/s, its rollout pushed 6 cm sideways round a ball and left
/// 3 cm off after it: rejoined, beyond `2 Delta` of the ball it is on the pre-planned
/// line, it keeps its clearance and ends where the pre-planned motion does.
#[test]
fn a_detour_left_off_the_path_rejoins_it() {
    let dt = DT;
    let bump = |x: f64| {
        let up = 0.06 * (-((x - 0.5) / 0.03).powi(2)).exp();
        let rest = 0.03 / (1.0 + (-(x - 0.5) / 0.02).exp());
        up + rest
    };
    let n = 400; // 0.6 m
    let (pre, modulated) = (along_x(n, &|_| 0.0), along_x(n, &bump));
    let ball = [Ellipsoid::sphere(Vector3::new(0.5, 0.0, 0.0), 0.02).unwrap()];
    let delta = 0.03;
    let before = modulated
        .trajectory
        .positions
        .iter()
        .map(|p| p.y)
        .fold(0.0, f64::max);
    assert!(before > 0.06);
    let (out, own) = rejoined(&modulated, &pre, &ball, true);
    let out = out.expect("rejoined");
    let p = &out.trajectory.positions;
    let mut away = 0;
    for x in p {
        let d = ball[0].signed_distance(x);
        assert!(d >= own.min(delta) - 1e-9, "{d}");
        if d > 2.0 * delta {
            away += 1;
            assert!(x.y.abs() <= STRAY, "{x:?}");
        }
    }
    assert!(away > 100);
    assert!((p[p.len() - 1] - pre.trajectory.positions[n - 1]).norm() < 1e-9);
    // No step jumps: the speed stays that of the two motions' range.
    for w in p.windows(2) {
        assert!((w[1] - w[0]).norm() / dt < 1.0);
    }
}
