//! The shipped regressor-chain model and the model file format.

use nalgebra::{Vector2, Vector3};
use swerve::action::coupling::DeadZoneFree;
use swerve::action::dmp::{Dmp, DmpParams};
use swerve::action::time_scaling::time_scaling;
use swerve::decision::Section;
use swerve::decision::model::{FORMAT_VERSION, ModelFile};
use swerve::decision::regressor_chain::RegressorChain;
use swerve::geometry::ellipse::Ellipse;

const EMBEDDED: &str = include_str!("../models/regressor_chain.json");

fn shipped() -> RegressorChain {
    RegressorChain::embedded_default().expect("the embedded model loads")
}

#[test]
fn shipped_model_predicts_finite_in_range_parameters_over_its_domain() {
    let chain = shipped();
    let model = chain.model();
    for (name, c, with_clearance) in [
        ("RC(l')", &model.section, false),
        ("RC(l', D)", &model.section_clearance, true),
    ] {
        let l1 = &c.kappa.inputs[0];
        let l2 = &c.kappa.inputs[1];
        let clearances: Vec<Option<f64>> = if with_clearance {
            let d = &c.kappa.inputs[2];
            (0..=20)
                .map(|k| Some(d.min + (d.max - d.min) * k as f64 / 20.0))
                .collect()
        } else {
            vec![None]
        };
        for i in 0..=20 {
            for j in 0..=20 {
                let s = (
                    l1.min + (l1.max - l1.min) * i as f64 / 20.0,
                    l2.min + (l2.max - l2.min) * j as f64 / 20.0,
                );
                for &delta in &clearances {
                    let (p, clamp) = chain.predict_flagged(Section::from(s), delta).unwrap();
                    assert!(!clamp.any(), "{name} {s:?} {delta:?} is inside the domain");
                    for (v, q) in [
                        (p.kappa, &c.kappa.target),
                        (p.psi, &c.psi.target),
                        (p.alpha, &c.alpha.target),
                    ] {
                        assert!(
                            v.is_finite() && v >= q.min && v <= q.max,
                            "{name} {s:?} {delta:?}: {} = {v}",
                            q.name
                        );
                        assert!(v > 0.0);
                    }
                }
            }
        }
    }
}

#[test]
fn inputs_outside_the_domain_are_clamped_and_flagged() {
    let chain = shipped();
    let d = &chain.model().section_clearance.kappa.inputs[2];
    let (far, clamp) = chain
        .predict_flagged(Section::new(5.0, 0.001), Some(d.max + 3.0))
        .unwrap();
    assert!(clamp.section && clamp.clearance);
    let l1 = &chain.model().section_clearance.kappa.inputs[0];
    let l2 = &chain.model().section_clearance.kappa.inputs[1];
    let (edge, none) = chain
        .predict_flagged(Section::new(l1.max, l2.min), Some(d.max))
        .unwrap();
    assert!(!none.any());
    assert_eq!(far, edge);
    assert_eq!(
        chain
            .predict(Section::new(5.0, 0.001), Some(d.max + 3.0))
            .unwrap(),
        far
    );
    assert!(chain.predict(Section::new(f64::NAN, 0.1), None).is_err());
    assert!(chain.predict(Section::new(0.1, -0.1), None).is_err());
    assert!(
        chain
            .predict(Section::new(0.1, 0.1), Some(f64::INFINITY))
            .is_err()
    );
}

#[test]
fn corrupted_truncated_and_wrong_version_files_are_clear_errors() {
    let err = |text: &str| {
        RegressorChain::from_json(text, "test.json")
            .map(|_| ())
            .unwrap_err()
            .to_string()
    };
    assert!(err(&EMBEDDED[..EMBEDDED.len() / 2]).contains("not valid JSON"));
    assert!(err("").contains("not valid JSON"));
    let value: serde_json::Value = serde_json::from_str(EMBEDDED).unwrap();
    let with = |f: &dyn Fn(&mut serde_json::Value)| {
        let mut v = value.clone();
        f(&mut v);
        err(&v.to_string())
    };
    let e = with(&|v| v["format_version"] = (FORMAT_VERSION + 1).into());
    assert!(
        e.contains("format_version") && e.contains(&FORMAT_VERSION.to_string()),
        "{e}"
    );
    assert!(with(&|v| v["format"] = "something else".into()).contains("format"));
    let e = with(&|v| {
        v["section"]["kappa"]["network"]["layers"][0]["weights"]
            .as_array_mut()
            .unwrap()
            .pop();
    });
    assert!(e.contains("weights"), "{e}");
    let e = with(&|v| v["section"]["psi"]["network"]["layers"][0]["outputs"] = 100_000.into());
    assert!(e.contains("outputs"), "{e}");
    let e = with(&|v| v["section_clearance"]["alpha"]["target"]["min"] = 1e300.into());
    assert!(e.contains("range"), "{e}");
    let e = with(&|v| v["section"]["kappa"]["inputs"][1]["name"] = "lambda3".into());
    assert!(e.contains("lambda2"), "{e}");
    let e = with(&|v| {
        v.as_object_mut().unwrap().remove("sweep");
    });
    assert!(e.contains("sweep"), "{e}");
    // a round trip keeps the model
    let model = ModelFile::from_json(EMBEDDED, "embedded").unwrap();
    assert_eq!(
        ModelFile::from_json(&model.to_json().unwrap(), "again").unwrap(),
        model
    );
    assert!(RegressorChain::load(std::path::Path::new("/nonexistent/model.json")).is_err());
}

/// Sec. V-B (Fig. 7) with the runtime library: `RC(lambda', 0.15)` on the 100 training
/// sections, rolled out with the 3-D DMP in the plane `z = 0`, never collides.
#[test]
fn shipped_model_avoids_every_training_section_at_delta_015() {
    let chain = shipped();
    let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
    let sections = &chain.model().sweep.sections;
    assert_eq!(sections.len(), 100);
    let mut clearances = Vec::new();
    for &[l1, l2] in sections {
        let p = chain.predict(Section::new(l1, l2), Some(0.15)).unwrap();
        let mut term =
            DeadZoneFree::new(Vector3::new(0.5, 0.0, 0.0), p.alpha, p.psi, p.kappa).unwrap();
        term.set_guidance_direction(Some(Vector3::y())).unwrap();
        let tau = time_scaling(
            &Vector3::zeros(),
            &Vector3::x(),
            &[Vector3::new(0.5, l2, 0.0)],
        )
        .unwrap();
        let traj = dmp
            .rollout_time_scaled(&Vector3::zeros(), &Vector3::x(), tau, &term)
            .unwrap();
        let ellipse = Ellipse::new(Vector2::new(0.5, 0.0), Vector2::new(l1, l2), 0.0).unwrap();
        let clearance = traj
            .positions
            .iter()
            .map(|q| ellipse.signed_distance(&q.xy()))
            .fold(f64::INFINITY, f64::min);
        assert!(
            clearance > 0.0,
            "section ({l1}, {l2}) collides: {clearance}"
        );
        clearances.push(clearance);
    }
    let mean = clearances.iter().sum::<f64>() / clearances.len() as f64;
    assert!((mean - 0.15).abs() < 0.02, "mean clearance {mean}");
}
