//! A scene file planned as `swerve plan` plans it (the scene's perception and dilation, then
//! the planner with the shipped regressor chain), printed as JSON with the whole modulated
//! trajectory at full precision: the Rust side of the Python package's comparisons
//! (`crates/swerve-py/tests/test_same_as_rust.py`).
//!
//! `cargo run --release -p swerve-py-reference -- SCENE [--paper] [--refinement N]
//! [--route-retries N]`

use nalgebra::Vector3;
use serde_json::{Value, json};
use swerve::decision::regressor_chain::RegressorChain;
use swerve::planner::{PathMetrics, Plan, Planner, PlannerOptions, SceneWorld};
use swerve::scene::Scene;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let scene = args
        .next()
        .ok_or("usage: plan_scene SCENE [--paper] [--refinement N] [--route-retries N]")?;
    let mut options = PlannerOptions::default();
    while let Some(flag) = args.next() {
        let mut count = || -> Result<usize, Box<dyn std::error::Error>> {
            Ok(args
                .next()
                .ok_or(format!("{flag} needs a value"))?
                .parse()?)
        };
        match flag.as_str() {
            "--paper" => options = PlannerOptions::paper(),
            "--refinement" => options.refinement = count()?,
            "--route-retries" => options.route_retries = count()?,
            other => return Err(format!("unknown flag {other}").into()),
        }
    }
    let world = SceneWorld::from_scene(&Scene::from_path(&scene)?)?;
    let chain = RegressorChain::embedded_default()?;
    let plan = Planner {
        dmp: &world.dmp,
        predictor: &chain,
        options,
    }
    .plan(&world.request)?;
    println!("{}", report(&plan));
    Ok(())
}

/// The plan's numbers (local-frame routes as the library keeps them).
fn report(plan: &Plan) -> Value {
    let v3 = |v: &Vector3<f64>| json!([v.x, v.y, v.z]);
    let metrics = |m: &PathMetrics| {
        json!({"clearance": m.clearance, "convergence": m.convergence, "collisions": m.collisions,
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
                "descriptor": o.descriptor.map(|(a, b)| json!([a, b])),
                "requested_clearance": o.requested_clearance,
                "parameters": o.parameters.map(|p| json!([p.alpha, p.psi, p.kappa])),
                "clearance": o.clearance, "preplanned_clearance": o.preplanned_clearance,
            })
        })
        .collect();
    let m = &plan.modulated;
    json!({
        "tau": plan.tau,
        "clearance": plan.clearance,
        "rollouts": plan.rollouts,
        "modulated": metrics(&plan.metrics),
        "preplanned": metrics(&plan.preplanned_metrics),
        "obstacles": obstacles,
        "t": m.t,
        "positions": m.positions.iter().map(v3).collect::<Vec<_>>(),
        "velocities": m.velocities.iter().map(v3).collect::<Vec<_>>(),
    })
}
