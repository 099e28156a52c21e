//! Criterion benchmarks of the action code: one DMP step with 1 and 10 obstacles
//! (dead-zone-free avoidance + heading guidance each), its two parts (the forcing term of
//! eqs 3-4 at one phase, the coupling pair of one obstacle), a whole 500-step rollout from
//! start, goal and tau (`rollout_500_1obs`, including the local frame and the forcing-term
//! table) and the same rollout of an already prepared movement (`rollout_500_1obs_prepared`).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector3;
use swerve::action::coupling::{Composition, DeadZoneFree, HeadingGuidance, ObstacleCoupling};
use swerve::action::dmp::{Dmp, DmpParams, LocalState};

/// The pair of terms for an obstacle at `x` along a 1 m baseline, guided over it.
fn obstacle(x: f64, lateral: f64) -> ObstacleCoupling {
    let o = Vector3::new(x, lateral, 0.0);
    ObstacleCoupling {
        avoidance: DeadZoneFree::new(o, 40.0, 0.8, 20.0).unwrap(),
        guidance: Some(HeadingGuidance::new(o, Vector3::z(), 40.0, 20.0).unwrap()),
        reach: None,
    }
}

fn composition(n: usize) -> Composition {
    let mut c = Composition::with_capacity(n);
    c.replace((0..n).map(|i| obstacle(0.2 + 0.6 * i as f64 / n as f64, 0.01 * i as f64)))
        .unwrap();
    c
}

fn benches(c: &mut Criterion) {
    let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
    let (start, goal) = (Vector3::zeros(), Vector3::x());
    let movement = dmp.movement(&start, &goal, 1.0).unwrap();
    let state = LocalState {
        y: Vector3::new(0.3, 0.01, 0.02),
        z: Vector3::new(0.7, 0.0, 0.05),
    };
    let one = obstacle(0.5, 0.02);
    let ten = composition(10);
    c.bench_function("dmp_step_1obs", |b| {
        b.iter(|| {
            let mut s = black_box(state);
            dmp.step(&movement, &mut s, black_box(200), black_box(&one));
            s
        })
    });
    c.bench_function("dmp_step_10obs", |b| {
        b.iter(|| {
            let mut s = black_box(state);
            dmp.step(&movement, &mut s, black_box(200), black_box(&ten));
            s
        })
    });
    c.bench_function("forcing_term_eval", |b| {
        b.iter(|| dmp.forcing().evaluate(black_box(0.6)))
    });
    c.bench_function("coupling_pair_1obs", |b| {
        b.iter(|| {
            swerve::action::coupling::CouplingTerm::acceleration(
                black_box(&one),
                black_box(&state.y),
                black_box(&state.z),
            )
        })
    });
    let duration = 500.0 * dmp.params().dt;
    c.bench_function("rollout_500_1obs_prepared", |b| {
        b.iter(|| {
            dmp.rollout_movement(&movement, duration, black_box(&one))
                .unwrap()
        })
    });
    c.bench_function("rollout_500_1obs", |b| {
        b.iter(|| {
            dmp.rollout_for(&start, &goal, 1.0, duration, black_box(&one))
                .unwrap()
        })
    });
}

criterion_group!(action, benches);
criterion_main!(action);
