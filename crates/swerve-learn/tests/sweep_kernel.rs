//! The sweep kernel against an independent rollout of the runtime library (3-D, plane z = 0).

use nalgebra::{Vector2, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use swerve::action::coupling::DeadZoneFree;
use swerve::action::dmp::{Dmp, DmpParams};
use swerve::decision::regressor_chain::CouplingParameters;
use swerve::geometry::ellipse::Ellipse;
use swerve_learn::grid::ParameterGrid;
use swerve_learn::kernel::{SweepScene, sweep_tau};

/// Clearance, convergence and whether it collided, from the runtime's 3-D rollout.
fn runtime_rollout(dmp: &Dmp, section: (f64, f64), p: &CouplingParameters) -> (f64, f64, bool) {
    let mut term = DeadZoneFree::new(Vector3::new(0.5, 0.0, 0.0), p.alpha, p.psi, p.kappa).unwrap();
    term.set_guidance_direction(Some(Vector3::y())).unwrap();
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
    let clearance = positions
        .iter()
        .map(|q| ellipse.signed_distance(&q.xy()))
        .fold(f64::INFINITY, f64::min);
    let end = positions[positions.len() - 1];
    (clearance, (end - Vector3::x()).norm(), clearance <= 0.0)
}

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
        let (clearance, convergence, collided) = runtime_rollout(&dmp, section, &params);
        assert_eq!(kernel.collided, collided, "{section:?} {params:?}");
        if !collided {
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
    assert!(free >= 40, "only {free} collision-free cases compared");
}
