//! A scene file planned as `swerve plan` plans it (the scene's perception and dilation, then
//! the planner with the shipped regressor chain), printed as JSON with the whole modulated
//! trajectory at full precision: the Rust side of the Python package's comparisons
//! (`crates/swerve-py/tests/test_same_as_rust.py`).
//!
//! `cargo run --release -p swerve-py-reference -- SCENE [--paper] [--refinement N]
//! [--route-retries N] [--time]`
//!
//! With `--time` it prints instead how long reading, perceiving and planning the scene takes
//! (`plan_scene MS ms`: the median over 11 batches of 5, after a warm-up batch, as `swerve
//! bench` measures), for the Python package's `bench.py`.

use nalgebra::Vector3;
use serde_json::{Value, json};
use swerve::decision::regressor_chain::RegressorChain;
use swerve::planner::{PathMetrics, Plan, Planner, PlannerOptions};
use swerve::scene::Scene;
use swerve::scene::SceneWorld;

/// What the program fails with.
type Failure = Box<dyn std::error::Error>;

fn main() -> Result<(), Failure> {
    let mut args = std::env::args().skip(1);
    let scene = args
        .next()
        .ok_or("usage: plan_scene SCENE [--paper] [--refinement N] [--route-retries N] [--time]")?;
    let mut options = PlannerOptions::default();
    let mut time = false;
    while let Some(flag) = args.next() {
        let mut count = || -> Result<usize, Failure> {
            Ok(args
                .next()
                .ok_or(format!("{flag} needs a value"))?
                .parse()?)
        };
        match flag.as_str() {
            "--paper" => options = PlannerOptions::paper(),
            "--refinement" => options.refinement = count()?,
            "--route-retries" => options.route_retries = count()?,
            "--time" => time = true,
            other => return Err(format!("unknown flag {other}").into()),
        }
    }
    let chain = RegressorChain::embedded_default()?;
    let plan = || -> Result<Plan, Failure> {
        let world = SceneWorld::from_scene(&Scene::from_path(&scene)?)?;
        let planner = Planner {
            dmp: &world.dmp,
            predictor: &chain,
            options,
        };
        Ok(planner.plan(&world.request)?)
    };
    if time {
        println!("plan_scene {:.4} ms", median_ms(5, 11, plan)?);
    } else {
        println!("{}", report(&plan()?));
    }
    Ok(())
}

/// The median over `batches` of the mean time (ms) per call of `f`, after a warm-up batch.
fn median_ms(
    calls: usize,
    batches: usize,
    f: impl Fn() -> Result<Plan, Failure>,
) -> Result<f64, Failure> {
    for _ in 0..calls {
        std::hint::black_box(f()?);
    }
    let mut samples = Vec::with_capacity(batches);
    for _ in 0..batches {
        let start = std::time::Instant::now();
        for _ in 0..calls {
            std::hint::black_box(f()?);
        }
        samples.push(start.elapsed().as_secs_f64() * 1e3 / calls as f64);
    }
    samples.sort_by(f64::total_cmp);
    Ok(samples[batches / 2])
}

/// The plan's numbers (local-frame routes as the library keeps them).
fn report(plan: &Plan) -> Value {
    let v3 = |v: &Vector3<f64>| json!([v.x, v.y, v.z]);
    let metrics = |m: &PathMetrics| {
        json!({"min_clearance": m.min_clearance, "convergence": m.convergence, "collisions": m.collisions,
               "below_clearance": m.below_clearance, "length": m.length})
    };
    let obstacles: Vec<Value> = plan
        .obstacles
        .iter()
        .map(|o| {
            let e = &o.ellipsoid;
            let rows: Vec<Value> = (0..3).map(|r| v3(&e.rotation.row(r).transpose())).collect();
            json!({
                "center": v3(&e.center), "semi_axes": v3(&e.semi_axes), "rotation": rows,
                "engaged": o.engaged, "guided": o.guided,
                "omega": o.route.as_ref().map(|r| r.omega),
                "detour_local": o.route.as_ref().map(|r| v3(&r.detour)),
                "section": o.section.map(|s| json!([s.lambda.x, s.lambda.y])),
                "descriptor": o.descriptor.map(|s| json!([s.along, s.across])),
                "requested_clearance": o.requested_clearance,
                "parameters": o.parameters.map(|p| json!([p.alpha, p.psi, p.kappa])),
                "min_clearance": o.min_clearance, "preplanned_min_clearance": o.preplanned_min_clearance,
            })
        })
        .collect();
    let m = &plan.modulated;
    json!({
        "time_scale": plan.time_scale,
        "requested_clearance": plan.requested_clearance,
        "rollouts": plan.rollouts,
        "modulated": metrics(&plan.metrics),
        "preplanned": metrics(&plan.preplanned_metrics),
        "obstacles": obstacles,
        "t": m.t,
        "positions": m.positions.iter().map(v3).collect::<Vec<_>>(),
        "velocities": m.velocities.iter().map(v3).collect::<Vec<_>>(),
    })
}
