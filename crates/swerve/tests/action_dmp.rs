//! The unperturbed DMP: reproduction of the demonstration, generalisation to new starts and
//! goals, time scaling, demonstrations from CSV, degenerate inputs.

use nalgebra::Vector3;
use swerve::action::coupling::NoCoupling;
use swerve::action::demonstration::Demonstration;
use swerve::action::dmp::{Dmp, DmpParams};
use swerve::action::frame::LocalFrame;
use swerve::{Error, ErrorKind};

fn rms(a: &[Vector3<f64>], b: &[Vector3<f64>]) -> f64 {
    assert_eq!(a.len(), b.len());
    (a.iter()
        .zip(b)
        .map(|(p, q)| (p - q).norm_squared())
        .sum::<f64>()
        / a.len() as f64)
        .sqrt()
}

/// `T` plus settling: twice the demonstration's duration.
fn settled(dmp: &Dmp, tau: f64) -> f64 {
    2.0 * tau * dmp.duration()
}

#[test]
fn reproduces_a_minimum_jerk_demonstration_within_a_millimetre() {
    let params = DmpParams::default();
    let (s, g) = (Vector3::new(0.1, -0.2, 0.3), Vector3::new(0.7, 0.4, 0.1));
    let demo = Demonstration::minimum_jerk(&s, &g, 499.0 * params.dt, 500).unwrap();
    let dmp = Dmp::learn(&demo, params).unwrap();
    let tr = dmp.rollout(&s, &g, 1.0, &NoCoupling).unwrap();
    assert_eq!(tr.len(), demo.len());
    let error = rms(&tr.positions, demo.positions());
    assert!(error < 1e-3, "RMS error {error} m");
    // The shape is a straight line: no lateral deviation in the local frame.
    let frame = LocalFrame::new(&s, &g).unwrap();
    for p in &tr.positions {
        let local = frame.to_local_point(p);
        assert!(local.y.abs() < 1e-12 && local.z.abs() < 1e-12, "{local:?}");
    }
}

#[test]
fn converges_to_new_starts_and_goals() {
    let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
    let cases = [
        (Vector3::new(0.0, 0.0, 0.0), Vector3::new(1.0, 0.0, 0.0)),
        (Vector3::new(0.4, -0.3, 0.2), Vector3::new(-0.2, 0.5, 0.6)),
        (Vector3::new(1.0, 1.0, 1.0), Vector3::new(1.3, 0.9, 0.2)),
        (
            Vector3::new(-0.5, 0.2, 0.0),
            Vector3::new(-0.45, 0.25, 0.02),
        ),
    ];
    for (s, g) in cases {
        let tr = dmp
            .rollout_for(&s, &g, 1.0, settled(&dmp, 1.0), &NoCoupling)
            .unwrap();
        assert_eq!(tr.positions[0], s);
        let error = (tr.final_position().unwrap() - g).norm();
        assert!(error < 1e-3, "{s:?} -> {g:?}: final error {error} m");
        // The motion is the demonstrated one, scaled: a minimum-jerk line from s to g.
        let reference = Demonstration::minimum_jerk(&s, &g, dmp.duration(), 500).unwrap();
        let nominal = dmp.rollout(&s, &g, 1.0, &NoCoupling).unwrap();
        let relative = rms(&nominal.positions, reference.positions()) / (g - s).norm();
        assert!(relative < 1e-3, "{s:?} -> {g:?}: relative RMS {relative}");
    }
}

#[test]
fn tau_slows_the_same_path_down() {
    let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
    let (s, g) = (Vector3::zeros(), Vector3::new(0.0, 1.0, 0.5));
    let fast = dmp.rollout(&s, &g, 1.0, &NoCoupling).unwrap();
    let slow = dmp.rollout(&s, &g, 2.0, &NoCoupling).unwrap();
    assert_eq!(slow.len(), 2 * fast.len() - 1);
    // Same path at half the speed (to the integration error of the coarser sampling).
    for i in (0..fast.len()).step_by(25) {
        let d = (slow.positions[2 * i] - fast.positions[i]).norm();
        assert!(d < 2e-3, "sample {i}: {d} m");
        let v = (slow.velocities[2 * i] * 2.0 - fast.velocities[i]).norm();
        assert!(v < 2e-2, "sample {i}: velocity {v} m/s");
    }
}

#[test]
fn learns_a_curved_demonstration_from_csv_with_finite_differences() {
    // A minimum-jerk line with a lateral bump, positions only (velocities and accelerations
    // by finite differences), written as CSV with a header.
    let n = 500;
    let duration = 2.495;
    let mut text = String::from("t,x,y,z\n");
    let mut positions = Vec::new();
    for i in 0..n {
        let u = i as f64 / (n - 1) as f64;
        let s = 10.0 * u.powi(3) - 15.0 * u.powi(4) + 6.0 * u.powi(5);
        let p = Vector3::new(0.8 * s, 0.1 * (std::f64::consts::PI * s).sin(), 0.2);
        text.push_str(&format!("{},{},{},{}\n", u * duration, p.x, p.y, p.z));
        positions.push(p);
    }
    let demo = Demonstration::from_csv_str(&text, "bump.csv").unwrap();
    let dmp = Dmp::learn(&demo, DmpParams::default()).unwrap();
    let tr = dmp
        .rollout(&positions[0], &positions[n - 1], 1.0, &NoCoupling)
        .unwrap();
    let error = rms(&tr.positions, &positions);
    assert!(error < 2e-3, "RMS error {error} m");
    // The bump is reproduced (peak 0.1 m at mid-way).
    let peak = tr.positions.iter().map(|p| p.y).fold(f64::MIN, f64::max);
    assert!((peak - 0.1).abs() < 3e-3, "peak {peak}");
    // Generalised to a baseline twice as long, in another direction, the bump scales too.
    let (s, g) = (Vector3::zeros(), Vector3::new(0.0, 1.6, 0.0));
    let long = dmp.rollout(&s, &g, 1.0, &NoCoupling).unwrap();
    let frame = LocalFrame::new(&s, &g).unwrap();
    let lateral = long
        .positions
        .iter()
        .map(|p| frame.to_local_point(p).y)
        .fold(f64::MIN, f64::max);
    assert!((lateral - 0.2).abs() < 6e-3, "scaled bump {lateral}");
}

/// A recording cut at its target at 0.4 m/s (a line at constant speed) is learned with its
/// end braked (`Demonstration::ending_at_rest`): the primitive comes to rest at its goal,
/// not 3 cm past it, in about 13 % more time than recorded.
#[test]
fn a_recording_cut_at_speed_is_learned_to_stop_at_its_goal() {
    use swerve::action::dmp::Arrival;
    let t: Vec<f64> = (0..401).map(|i| i as f64 * 0.005).collect();
    let p: Vec<Vector3<f64>> = t.iter().map(|&t| Vector3::new(0.4 * t, 0.0, 0.0)).collect();
    let goal = p[400];
    let cut = Demonstration::new(t, p.clone(), None, None).unwrap();
    let dmp = Dmp::learn(&cut, DmpParams::default()).unwrap();
    let added = dmp.duration() / cut.duration() - 1.0;
    assert!(added > 0.05 && added < 0.15, "{added}");
    let motion = dmp
        .rollout_arriving(&p[0], &goal, 1.0, &NoCoupling, &Arrival::default())
        .unwrap();
    assert!(motion.arrived);
    let past = motion
        .trajectory
        .positions
        .iter()
        .map(|q| q.x - goal.x)
        .fold(f64::MIN, f64::max);
    assert!(past < 3e-3, "{past} m past the goal");
}

#[test]
fn vertical_baseline_moves_straight_up() {
    let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
    let (s, g) = (Vector3::new(0.3, 0.2, 0.0), Vector3::new(0.3, 0.2, 0.8));
    let movement = dmp.movement(&s, &g, 1.0).unwrap();
    assert!((movement.frame().rotation().column(2) - Vector3::y()).norm() < 1e-15);
    let tr = dmp
        .rollout_for(&s, &g, 1.0, settled(&dmp, 1.0), &NoCoupling)
        .unwrap();
    for p in &tr.positions {
        assert!(
            (p.x - 0.3).abs() < 1e-12 && (p.y - 0.2).abs() < 1e-12,
            "{p:?}"
        );
    }
    assert!((tr.final_position().unwrap() - g).norm() < 1e-3);
}

#[test]
fn degenerate_and_non_finite_inputs_are_errors() {
    let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
    let p = Vector3::new(0.2, 0.3, 0.4);
    let err = dmp.rollout(&p, &p, 1.0, &NoCoupling).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::DegenerateBaseline, "{err}");
    let nan = Vector3::new(f64::NAN, 0.0, 0.0);
    for (s, g, tau) in [
        (nan, Vector3::x(), 1.0),
        (Vector3::zeros(), nan, 1.0),
        (Vector3::zeros(), Vector3::x(), f64::NAN),
        (Vector3::zeros(), Vector3::x(), -1.0),
        (Vector3::zeros(), Vector3::new(f64::INFINITY, 0.0, 0.0), 1.0),
    ] {
        let err = dmp.rollout(&s, &g, tau, &NoCoupling).unwrap_err();
        assert!(matches!(err, Error::InvalidInput { .. }), "{err}");
    }
    // A demonstration that returns to its start has no local frame.
    let t = vec![0.0, 0.5, 1.0];
    let loop_back = vec![Vector3::zeros(), Vector3::x(), Vector3::zeros()];
    let demo = Demonstration::new(t, loop_back, None, None).unwrap();
    let err = Dmp::learn(&demo, DmpParams::default()).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::DegenerateBaseline, "{err}");
}

#[test]
fn reads_a_demonstration_file() {
    let dir = std::env::temp_dir().join(format!("swerve-demo-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("demo.csv");
    let demo = Demonstration::minimum_jerk(&Vector3::zeros(), &Vector3::x(), 1.0, 50).unwrap();
    let mut text = String::new();
    for i in 0..demo.len() {
        let (p, v, a) = (
            demo.positions()[i],
            demo.velocities()[i],
            demo.accelerations()[i],
        );
        text.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{}\n",
            demo.t()[i],
            p.x,
            p.y,
            p.z,
            v.x,
            v.y,
            v.z,
            a.x,
            a.y,
            a.z
        ));
    }
    std::fs::write(&path, text).unwrap();
    let read = Demonstration::read_csv(&path).unwrap();
    assert_eq!(read, demo);
    let missing = Demonstration::<3>::read_csv(dir.join("missing.csv")).unwrap_err();
    assert!(missing.to_string().contains("missing.csv"), "{missing}");
    std::fs::remove_dir_all(&dir).unwrap();
}
