//! Small runs of each experiment with the shipped model (or the model file `SWERVE_MODEL`
//! names), asserting their outcomes, and `all` writing every file its README links.

use std::path::PathBuf;

use swerve::action::dmp::{Dmp, DmpParams};
use swerve::decision::Section;
use swerve::decision::regressor_chain::RegressorChain;
use swerve::planner::SectionOnly;
use swerve_eval::experiment::familiar::{Model, familiar_sections, run_one};
use swerve_eval::experiment::novel::{BASELINES, Method, runs};
use swerve_eval::experiment::readme::run_all;
use swerve_eval::experiment::{
    Context, Experiment, deadzone, perception, routes, table1, tabletop,
};
use swerve_eval::progress::Silent;
use swerve_eval::scenario::Variant;
use swerve_eval::truth::box_clearance;
use swerve_learn::kernel::SweepScene;

fn chain() -> RegressorChain {
    match std::env::var_os("SWERVE_MODEL") {
        Some(path) => RegressorChain::load(std::path::Path::new(&path)).unwrap(),
        None => RegressorChain::embedded_default().expect("the shipped model must load"),
    }
}

fn out_dir(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("swerve-eval-{name}-{}", std::process::id()))
}

fn with_context<T>(name: &str, novel: usize, f: impl FnOnce(&Context) -> T) -> T {
    let chain = chain();
    let section = SectionOnly(&chain);
    let familiar = familiar_sections(chain.model()).unwrap();
    let ctx = Context {
        out: out_dir(name),
        seed: 2019,
        dmp: Dmp::straight_line(DmpParams::default()).unwrap(),
        section: &section,
        section_clearance: &chain,
        model: Some(chain.model()),
        familiar: familiar.into_iter().take(20).collect(),
        novel_scenarios: novel,
        dynamic_scenes: 2,
        dataset: None,
        scans: Some(PathBuf::from(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../data"
        ))),
        progress: &Silent,
    };
    let r = f(&ctx);
    std::fs::remove_dir_all(&ctx.out).ok();
    r
}

#[test]
fn deadzone_original_term_runs_through_the_dead_zone_and_eq8_clears_it() {
    with_context("deadzone", 0, |ctx| {
        let r = deadzone::rollouts(ctx, deadzone::OBSTACLE).unwrap();
        assert!(r.hoffmann_distance < 0.01, "{}", r.hoffmann_distance);
        assert!(
            r.dead_zone_free_distance >= 0.1,
            "{}",
            r.dead_zone_free_distance
        );
        // The heading response: zero for the aligned heading (eqs 6-7), maximal there (eq 8).
        let h =
            deadzone::heading_response(swerve::action::coupling::Hoffmann::with_defaults, 0.2, 360)
                .unwrap();
        let (_, at_zero) = h[180];
        assert!(at_zero.abs() < 1e-9, "{at_zero}");
        let peak = h
            .iter()
            .fold((0.0, 0.0), |a, &p| if p.1 > a.1 { p } else { a });
        // theta exp(-beta theta) peaks at 1 / beta = pi / 20.
        assert!(
            (peak.0.abs() - std::f64::consts::PI / 20.0).abs() < 0.02,
            "{peak:?}"
        );
    });
}

#[test]
fn familiar_set_at_delta_015_has_no_collision_and_keeps_the_clearance() {
    with_context("familiar", 0, |ctx| {
        for &s in &ctx.familiar {
            let r = run_one(ctx, s, Model::SectionClearance(0.15), true).unwrap();
            assert!(!r.collided(), "{r:?}");
            assert!((r.clearance - 0.15).abs() < 0.02, "{r:?}");
            // Exactly the sweep's scenario: the training kernel's rollout of the same
            // parameters gives the same clearance (the path does not depend on the time
            // scaling); the run, given the duration of the detour through `lambda'_2 +
            // Delta`, ends at least as close to the goal as the sweep's shorter one.
            let p = ctx
                .section_clearance
                .predict(Section::from(s), 0.15)
                .unwrap();
            let sweep = SweepScene::new(&ctx.dmp, s).unwrap().rollout(&p).unwrap();
            assert!(
                (sweep.clearance - r.clearance).abs() < 1e-9,
                "{sweep:?} {r:?}"
            );
            assert!(r.convergence <= sweep.convergence + 1e-9, "{sweep:?} {r:?}");
        }
    });
}

#[test]
fn table1_reads_the_recorded_nmse() {
    let chain = chain();
    let nmse = table1::recorded_nmse(chain.model()).unwrap();
    for &(train, test) in nmse.iter().flatten() {
        assert!(
            train > 0.0 && train < 1.5 && test > 0.0 && test < 1.5,
            "{nmse:?}"
        );
    }
    // The paper's finding: the clearance input makes every target easier to predict.
    for target in 0..3 {
        assert!(nmse[1][target].1 < 0.6 * nmse[0][target].1, "{nmse:?}");
    }
}

#[test]
fn novel_scenarios_refined_planner_is_collision_free() {
    with_context("novel", 20, |ctx| {
        for b in 0..BASELINES.len() {
            let rs = runs(ctx, Variant::Paper, b, ctx.novel_scenarios).unwrap();
            assert_eq!(rs.len(), 20);
            for (s, r) in &rs {
                let refined = r[1];
                assert!(!refined.collided, "{s:?} {refined:?}");
                assert!(refined.clearance > 0.03, "{s:?} {refined:?}");
            }
            // Deterministic: the same runs again.
            let again = runs(ctx, Variant::Paper, b, ctx.novel_scenarios).unwrap();
            assert!(rs.iter().zip(&again).all(|(a, b)| a.1 == b.1));
        }
        assert_eq!(Method::BOTH.len(), 2);
    });
}

#[test]
fn routes_and_tabletop_meet_their_route_and_collision_targets() {
    with_context("routes", 0, |ctx| {
        let m = routes::measure(ctx).unwrap();
        // Fig. 4a: the guided path goes over the obstacle's top, the reactive one does not.
        let e = m.fig4a.obstacle;
        let top = e.center.z + e.semi_axes.z;
        assert!(m.fig4a.guided.highest > top, "{}", m.fig4a.guided.highest);
        assert!(
            m.fig4a.reactive.highest < top,
            "{}",
            m.fig4a.reactive.highest
        );
        // Every path of Figs 4 and 6 but the reactive one of Fig. 6 is collision-free; that
        // one goes into the table, the planned one stays above it and keeps Delta.
        assert_eq!(m.paths().len(), 7);
        for p in m.paths() {
            if (p.figure, p.path) != ("6", "reactive") {
                assert_eq!(p.metrics.collisions, 0, "{} {}", p.figure, p.path);
            }
        }
        assert!(m.fig6.into_table(&m.fig6.reactive.trajectory));
        assert!(!m.fig6.into_table(&m.fig6.plan.modulated));
        assert!(m.fig6.guided.lowest > 0.0, "{}", m.fig6.guided.lowest);
        // The report checks what was measured.
        let routes = routes::report(ctx, &m).unwrap();
        assert_eq!(routes.checks.len(), 3);
        for c in &routes.checks {
            assert!(c.passed, "{}: {}", c.target, c.measured);
        }
        let tabletop = Experiment::Tabletop.run(ctx).unwrap();
        let preplanned: Vec<_> = tabletop
            .checks
            .iter()
            .filter(|c| c.target.contains("pre-planned path collides"))
            .collect();
        assert_eq!(preplanned.len(), 3);
        assert!(preplanned.iter().all(|c| c.passed), "{preplanned:?}");
        // The refined modulated paths keep Delta from every true solid, above the table.
        let refined: Vec<_> = tabletop
            .checks
            .iter()
            .filter(|c| c.target.contains("refined"))
            .collect();
        assert_eq!(refined.len(), 3);
        for c in refined {
            assert!(c.passed && c.measured.contains(" 0 collisions"), "{c:?}");
        }
    });
}

/// Every Table III task leaves room for Delta at its ends: the end-effector box at the
/// start and at the goal keeps 0.2 m from every true solid.
#[test]
fn tabletop_tasks_leave_room_for_delta_at_start_and_goal() {
    for (name, _, task) in tabletop::tasks(2019) {
        for solid in &task.scene.objects {
            for end in [task.start, task.goal] {
                let d = box_clearance(&[end], solid, &task.end_effector);
                assert!(d >= 0.2 - 1e-9, "{name}: {end:?} is {d} m from {solid:?}");
            }
        }
    }
}

/// Fig. 7's convergence target: with time scaling, every familiar run at Delta = 0.25 m ends
/// within 3 cm of the goal, collision-free (a request a section leaves no room for gets the
/// nearest feasible clearance: the recipe's saturation).
#[test]
fn familiar_set_at_delta_025_converges_with_time_scaling() {
    with_context("familiar25", 0, |ctx| {
        for &s in &ctx.familiar {
            let r = run_one(ctx, s, Model::SectionClearance(0.25), true).unwrap();
            assert!(!r.collided() && r.convergence <= 0.03, "{r:?}");
        }
    });
}

#[test]
fn all_writes_every_file_its_readme_links() {
    with_context("all", 5, |ctx| {
        let outcomes = run_all(ctx).unwrap();
        assert_eq!(outcomes.len(), Experiment::ALL.len());
        let readme = std::fs::read_to_string(ctx.out.join("README.md")).unwrap();
        let mut links = 0;
        for part in readme.split("](").skip(1) {
            let target = &part[..part.find(')').unwrap()];
            if target.starts_with('#') {
                continue;
            }
            links += 1;
            assert!(
                ctx.out.join(target).is_file(),
                "README links {target}, not written"
            );
        }
        let written: usize = outcomes.iter().map(|o| o.written().len()).sum();
        assert!(links >= written, "{links} links for {written} files");
        for o in &outcomes {
            for f in o.written() {
                assert!(readme.contains(&format!("]({f})")), "{f} is not linked");
            }
        }
    });
}

/// The perception experiment on the real scans: the 14 mOSD objects and the milk carton are
/// all measured, its synthetic and mOSD targets are met, each scan has its figure, and the
/// superquadric beats the ellipsoid on every scanned object.
#[test]
fn perception_measures_every_scanned_object() {
    with_context("perception", 0, |ctx| {
        let m = perception::measure(ctx).unwrap();
        let objects = m.objects();
        assert_eq!(objects.len(), 15);
        assert_eq!(
            objects
                .iter()
                .filter(|o| o.name.starts_with("mosd"))
                .count(),
            14
        );
        for o in &objects {
            assert!(o.superquadric_error() < o.ellipsoid_error(), "{o:?}");
        }
        let outcome = perception::report(ctx, &m).unwrap();
        let scans = &outcome
            .tables
            .iter()
            .find(|(stem, _)| stem.ends_with("scans"))
            .expect("the scans table")
            .1;
        assert_eq!(scans.rows.len(), objects.len());
        assert_eq!(outcome.figures.len(), perception::SCANS.len());
        for check in &outcome.checks {
            if !check.target.starts_with("milk") {
                assert!(check.passed, "{check:?}");
            }
        }
    });
}
