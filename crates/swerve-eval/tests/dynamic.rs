//! The dynamic experiment (obstacles that appear and move) on a handful of scenes: the
//! scenes are what their family says, the table prints what the measure gives, and the
//! measures are the same on one thread and on the default pool.

use std::path::PathBuf;

use swerve::action::dmp::{Dmp, DmpParams};
use swerve::decision::regressor_chain::RegressorChain;
use swerve::planner::SectionOnly;
use swerve_eval::experiment::Context;
use swerve_eval::experiment::dynamic::{
    DELTA, Family, Measured, RATE, SceneResult, demonstrations, measure, scenes, summarise, table,
};
use swerve_eval::progress::Silent;

fn data() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../data"))
}

fn with_context<T>(f: impl FnOnce(&Context) -> T) -> T {
    let chain = RegressorChain::embedded_default().unwrap();
    let section = SectionOnly(&chain);
    let ctx = Context {
        out: std::env::temp_dir().join(format!("swerve-eval-dynamic-{}", std::process::id())),
        seed: 2019,
        dmp: Dmp::straight_line(DmpParams::default()).unwrap(),
        section: &section,
        section_clearance: &chain,
        model: Some(chain.model()),
        familiar: Vec::new(),
        novel_scenarios: 0,
        dynamic_scenes: 3,
        dataset: None,
        scans: Some(data()),
        progress: &Silent,
    };
    f(&ctx)
}

/// The measures without the wall-clock times.
fn outcomes(results: &[SceneResult]) -> Vec<[Measured; 3]> {
    results.iter().map(|r| r.measured).collect()
}

#[test]
fn scenes_follow_their_family_and_the_seed() {
    with_context(|ctx| {
        let demos = demonstrations(ctx, &data().join("lasa")).unwrap();
        assert_eq!(demos.len(), 2);
        // The curved demonstration is scaled to a 1 m path (its rollout close to it).
        assert!(
            (demos[1].length() - 1.0).abs() < 0.2,
            "{}",
            demos[1].length()
        );
        let a = scenes(&demos, 5, 7).unwrap();
        let b = scenes(&demos, 8, 7).unwrap();
        // Seeded per scene: the first 5 of 8 are the 5.
        for s in &a {
            let t = b
                .iter()
                .find(|t| t.family == s.family && t.demo == s.demo && t.draw == s.draw)
                .unwrap();
            assert_eq!(s.obstacles, t.obstacles);
        }
        for s in &b {
            let demo = &demos[s.demo];
            match s.family {
                Family::Appears => {
                    let o = &s.obstacles[0];
                    let t = o.appears_at / demo.dmp.duration();
                    assert!(
                        (0.2..0.8).contains(&t) && !o.moves() && s.speed == 0.0,
                        "{t}"
                    );
                    // On the pre-planned path.
                    let on = demo
                        .path
                        .iter()
                        .map(|p| (p - o.ellipsoid.center).norm())
                        .fold(f64::INFINITY, f64::min);
                    assert!(on < 0.01, "{on}");
                }
                Family::Crosses | Family::HeadOn => {
                    assert!(s.obstacles.len() == 1 && s.obstacles[0].moves());
                    assert!((0.05..0.3).contains(&s.speed), "{}", s.speed);
                }
                Family::Several => assert!((2..=3).contains(&s.obstacles.len())),
            }
            // The goal is clear at the end.
            for o in &s.obstacles {
                if let Some(e) = o.at(demo.dmp.duration()) {
                    assert!(e.signed_distance(&demo.goal) > DELTA, "{:?}", s.family);
                }
            }
            assert_eq!(s.feasible(), s.ahead >= 0.3 && s.speed <= 0.2);
        }
    });
}

#[test]
fn the_measure_is_what_the_table_prints_and_is_the_same_on_any_thread_count() {
    with_context(|ctx| {
        let demos = demonstrations(ctx, &data().join("lasa")).unwrap();
        let scenes = scenes(&demos, 2, ctx.seed).unwrap();
        let results = measure(ctx, &demos, &scenes).unwrap();
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
            .install(|| measure(ctx, &demos, &scenes).unwrap());
        assert_eq!(outcomes(&results), outcomes(&one));
        // Decided once, an obstacle that appears later is not in the plan: the appearing
        // ones are all hit, and nothing is re-decided.
        for (s, r) in scenes.iter().zip(&results) {
            if s.family == Family::Appears {
                assert!(r.measured[1].collided, "{:?}", r.measured[1]);
            }
            assert_eq!(r.measured[1].redecisions, 0);
            // A re-decision answers a frame: at most one per frame of the executed motion.
            for m in [&r.measured[0], &r.measured[2]] {
                let frames = m.arrival_time.map_or(f64::INFINITY, |t| t * RATE);
                assert!((m.redecisions as f64) <= frames + 1.0, "{m:?}");
            }
        }
        // Over all scenes, every frame re-decides more often than the online loop (scene by
        // scene their motions, and so their frames, differ).
        let total = |m: usize| {
            results
                .iter()
                .map(|r| r.measured[m].redecisions)
                .sum::<usize>()
        };
        assert!(total(2) > total(0), "{} {}", total(2), total(0));
        // The table's first row is the summary of the first group's online measures.
        let t = table(&demos, &scenes, &results);
        let md = t.to_markdown();
        let group = |s: &&swerve_eval::experiment::dynamic::Scene| {
            s.family == Family::Appears && s.demo == 0
        };
        // The table lists the feasible scenes of a group first.
        let feasible = scenes.iter().filter(group).any(|s| s.feasible());
        let first: Vec<&SceneResult> = scenes
            .iter()
            .zip(&results)
            .filter(|(s, _)| group(s) && s.feasible() == feasible)
            .map(|(_, r)| r)
            .collect();
        let s = summarise(&first, 0);
        let row = md
            .lines()
            .find(|l| l.starts_with("| appears | straight |"))
            .unwrap();
        let cells: Vec<&str> = row.split('|').map(str::trim).collect();
        assert_eq!(cells[4], "swerve online");
        assert_eq!(cells[5], s.scenes.to_string());
        assert_eq!(cells[6], s.collisions.to_string());
        assert_eq!(cells[9], format!("{:.1} %", 100.0 * s.kept));
        assert_eq!(cells[10], format!("{:.1} %", 100.0 * s.arrived));
        let clearances: Vec<f64> = first.iter().map(|r| r.measured[0].clearance).collect();
        let mean = clearances.iter().sum::<f64>() / clearances.len() as f64;
        assert!((s.clearance_mean - mean).abs() < 1e-15);
    });
}

/// Online, a modulated motion does not run past its goal: the goal plane is set across its
/// own approach where it enters the plane's radius (`swerve reproduce dynamic` measured
/// 6.6 mm at most on the feasible scenes and 12 mm on the others without it, 0.9 mm with it).
#[test]
fn online_motions_do_not_run_past_their_goal() {
    with_context(|ctx| {
        let demos = demonstrations(ctx, &data().join("lasa")).unwrap();
        let scenes = scenes(&demos, 25, ctx.seed).unwrap();
        let results = measure(ctx, &demos, &scenes).unwrap();
        let worst = results
            .iter()
            .map(|r| r.measured[0].overshoot)
            .fold(0.0, f64::max);
        assert!(worst <= 5e-3, "{worst}");
        assert!(results.iter().all(|r| r.measured[0].arrived));
    });
}
