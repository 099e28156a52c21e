//! The sweep kernel against an independent rollout of the runtime library (3-D, plane z = 0).

use nalgebra::{Vector2, Vector3};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use swerve::action::dmp::{Dmp, DmpParams};
use swerve::action::time_scaling::polyline_length;
use swerve::decision::regressor_chain::CouplingParameters;
use swerve::geometry::ellipse::Ellipse;
use swerve_learn::grid::{Axis, ParameterGrid, SEMI_AXIS_RANGE};
use swerve_learn::kernel::{LANES, Outcome, SweepScene, Workspace, sweep_tau, sweep_term};

#[test]
fn kernel_reproduces_the_runtime_rollout() {
    let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
    let grid = ParameterGrid::default_ranges(50).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut free = 0;
    for _ in 0..300 {
        let section = (rng.random_range(0.025..0.25), rng.random_range(0.025..0.25));
        let scene = SweepScene::new(&dmp, section).unwrap();
        let pick = |rng: &mut ChaCha8Rng, axis: &swerve_learn::grid::Axis| {
            axis.value(rng.random_range(0..axis.count))
        };
        let params = CouplingParameters {
            alpha: pick(&mut rng, &grid.alpha),
            psi: pick(&mut rng, &grid.psi),
            kappa: pick(&mut rng, &grid.kappa),
        };
        let kernel = scene.rollout(&params).unwrap();
        let Outcome {
            clearance,
            convergence,
            collided,
            ..
        } = runtime_outcome(&dmp, section, &params);
        assert_eq!(kernel.collided, collided, "{section:?} {params:?}");
        // Rollouts that do not reach the goal may circle the obstacle, where the 1-ulp
        // difference of the lanes' exp/atan grows (the training drops them).
        if !collided && convergence <= CONVERGED {
            free += 1;
            assert!(
                (kernel.clearance - clearance).abs() <= 1e-9,
                "{section:?} {params:?}: {} vs {clearance}",
                kernel.clearance
            );
            assert!(
                (kernel.convergence - convergence).abs() <= 1e-9,
                "{section:?} {params:?}: convergence {} vs {convergence}",
                kernel.convergence
            );
        }
    }
    assert!(free >= 40, "only {free} converging cases compared");
}

/// The training keeps rollouts that end within this of the goal (m); the kernel and the
/// runtime are compared on those.
const CONVERGED: f64 = 0.03;

/// The kernel's outcome against the runtime's: the same collision, and on a rollout that
/// reaches the goal the same clearance, convergence and length to rounding.
fn same_to_rounding(kernel: &Outcome, runtime: &Outcome) -> bool {
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-9;
    kernel.collided == runtime.collided
        && (runtime.collided
            || runtime.convergence > CONVERGED
            || (close(kernel.clearance, runtime.clearance)
                && close(kernel.convergence, runtime.convergence)
                && close(kernel.path_length, runtime.path_length)))
}

/// The kernel's outcome computed from the runtime's own rollout (`Dmp::rollout_time_scaled`
/// with `DeadZoneFree`, 3-D, world frame): the rollout stops at its first point with
/// `F <= 1` (a collision: the signed distance there, at most 0), else the minimum exact
/// signed distance over all points; `|end - goal|`; the length of the polyline.
fn runtime_outcome(dmp: &Dmp, section: (f64, f64), p: &CouplingParameters) -> Outcome {
    let term = sweep_term(p).unwrap();
    let traj = dmp
        .rollout_time_scaled(
            &Vector3::zeros(),
            &Vector3::x(),
            sweep_tau(section.1).unwrap(),
            &term,
        )
        .unwrap();
    let ellipse = Ellipse::new(
        Vector2::new(0.5, 0.0),
        Vector2::new(section.0, section.1),
        0.0,
    )
    .unwrap();
    let positions = &traj.positions;
    assert!(positions.iter().all(|q| q.z == 0.0), "left the plane z = 0");
    let hit = (1..positions.len()).find(|&k| ellipse.inside_outside(&positions[k].xy()) <= 1.0);
    let end = hit.unwrap_or(positions.len() - 1);
    let points = &positions[..=end];
    let clearance = match hit {
        Some(k) => ellipse.signed_distance(&positions[k].xy()).min(0.0),
        None => points
            .iter()
            .map(|q| ellipse.signed_distance(&q.xy()))
            .fold(f64::INFINITY, f64::min),
    };
    Outcome {
        clearance,
        collided: hit.is_some(),
        convergence: (positions[end] - Vector3::x()).norm(),
        path_length: polyline_length(points.iter().copied()),
    }
}

fn bits(o: &Outcome) -> (u64, bool, u64, u64) {
    (
        o.clearance.to_bits(),
        o.collided,
        o.convergence.to_bits(),
        o.path_length.to_bits(),
    )
}

/// A value log-uniform over an axis of the paper's grid.
fn log_uniform(axis: Axis) -> impl Strategy<Value = f64> {
    (axis.min.ln()..=axis.max.ln()).prop_map(f64::exp)
}

fn coupling_parameters() -> impl Strategy<Value = CouplingParameters> {
    let grid = ParameterGrid::default_ranges(2).unwrap();
    (
        log_uniform(grid.alpha),
        log_uniform(grid.psi),
        log_uniform(grid.kappa),
    )
        .prop_map(|(alpha, psi, kappa)| CouplingParameters { alpha, psi, kappa })
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 40,
        rng_seed: RngSeed::Fixed(2019),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// Every outcome of the lanes, for batches of 1 to 2.5 x LANES rollouts (so partial lane
    /// groups, lanes refilled after collisions at different steps, and idle lanes at the
    /// end), is the outcome of the runtime's rollout (to rounding, see `same_to_rounding`),
    /// and bit for bit the kernel's own outcome of that rollout alone.
    #[test]
    fn kernel_outcomes_are_the_runtime_rollouts(
        section in (SEMI_AXIS_RANGE.0..SEMI_AXIS_RANGE.1, SEMI_AXIS_RANGE.0..SEMI_AXIS_RANGE.1),
        params in proptest::collection::vec(coupling_parameters(), 1..=(5 * LANES / 2)),
    ) {
        let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
        let scene = SweepScene::new(&dmp, section).unwrap();
        let mut out = vec![Outcome::UNSET; params.len()];
        scene.rollouts(&params, &mut Workspace::default(), &mut out).unwrap();
        for (p, kernel) in params.iter().zip(&out) {
            let runtime = runtime_outcome(&dmp, section, p);
            prop_assert!(same_to_rounding(kernel, &runtime), "{:?} {:?}: {:?} vs {:?}", section, p, kernel, runtime);
            prop_assert_eq!(bits(kernel), bits(&scene.rollout(p).unwrap()));
        }
    }
}

#[test]
fn small_batches_and_reused_workspaces_give_the_same_outcomes() {
    let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
    let grid = ParameterGrid::default_ranges(7).unwrap();
    let mut work = Workspace::default();
    let mut collided = 0;
    for (s, section) in [(0.05, 0.2), (0.2, 0.04), (0.12, 0.12)]
        .into_iter()
        .enumerate()
    {
        let scene = SweepScene::new(&dmp, section).unwrap();
        for count in 1..=3 {
            let params: Vec<CouplingParameters> = (0..count)
                .map(|i| CouplingParameters {
                    alpha: grid.alpha.value((s + 2 * i) % 7),
                    psi: grid.psi.value((s + i) % 7),
                    kappa: grid.kappa.value((3 * i + s) % 7),
                })
                .collect();
            let mut out = vec![Outcome::UNSET; count];
            scene.rollouts(&params, &mut work, &mut out).unwrap();
            for (p, kernel) in params.iter().zip(&out) {
                let runtime = runtime_outcome(&dmp, section, p);
                assert!(
                    same_to_rounding(kernel, &runtime),
                    "{kernel:?} vs {runtime:?}"
                );
                assert_eq!(bits(kernel), bits(&scene.rollout(p).unwrap()));
                collided += usize::from(kernel.collided);
            }
        }
    }
    assert!(collided > 0 && collided < 18, "{collided} of 18 collided");
}

#[test]
fn invalid_parameters_are_errors() {
    let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
    let scene = SweepScene::new(&dmp, (0.1, 0.1)).unwrap();
    let bad = CouplingParameters {
        alpha: 10.0,
        psi: 0.0,
        kappa: 1.0,
    };
    assert!(scene.rollout(&bad).is_err());
    let mut out = vec![Outcome::UNSET; 3];
    let good = CouplingParameters { psi: 0.5, ..bad };
    let params = [good, good, bad];
    assert!(
        scene
            .rollouts(&params, &mut Workspace::default(), &mut out)
            .is_err()
    );
}
