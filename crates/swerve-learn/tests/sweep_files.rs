//! The sweep's files: deterministic for any thread count, resumable after an interruption,
//! shardable, and every kept row re-derived by the runtime library.

use std::path::{Path, PathBuf};

use indicatif::ProgressBar;
use nalgebra::{Vector2, Vector3};
use swerve::action::coupling::DeadZoneFree;
use swerve::action::dmp::{Dmp, DmpParams};
use swerve::geometry::ellipse::Ellipse;
use swerve_learn::dataset::Dataset;
use swerve_learn::grid::{ParameterGrid, sample_sections};
use swerve_learn::kernel::{SweepScene, dmp_settings, sweep_tau};
use swerve_learn::sweep::{
    COLUMNS, FORMAT, FORMAT_VERSION, RunOptions, Shard, SweepConfig, merge, prepare, run,
};

fn setup() -> (SweepConfig, Vec<SweepScene>, Dmp) {
    let dmp = Dmp::straight_line(DmpParams::default()).unwrap();
    let sections = sample_sections(4, 3);
    let config = SweepConfig {
        format: FORMAT.into(),
        format_version: FORMAT_VERSION,
        seed: 3,
        grid: ParameterGrid::default_ranges(8).unwrap(),
        sections: sections.iter().map(|&(a, b)| [a, b]).collect(),
        dmp: dmp_settings(&dmp),
    };
    let scenes = sections
        .iter()
        .map(|&s| SweepScene::new(&dmp, s).unwrap())
        .collect();
    (config, scenes, dmp)
}

fn fresh_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("swerve-sweep-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn sweep_with_threads(dir: &Path, threads: usize, options: RunOptions) {
    let (config, scenes, _) = setup();
    prepare(dir, &config).unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| run(dir, &config, &scenes, options, &ProgressBar::hidden()))
        .unwrap();
}

fn merged_bytes(dir: &Path) -> Vec<Vec<u8>> {
    merge(dir).unwrap();
    COLUMNS
        .iter()
        .map(|(name, _)| format!("{name}.npy"))
        .chain(["metadata.json".to_string()])
        .map(|f| std::fs::read(dir.join(f)).unwrap())
        .collect()
}

const ALL: RunOptions = RunOptions {
    shard: Shard::ALL,
    max_units: None,
};

#[test]
fn same_bytes_for_one_and_two_threads_resumed_and_sharded() {
    let one = fresh_dir("one");
    sweep_with_threads(&one, 1, ALL);
    let reference = merged_bytes(&one);

    let two = fresh_dir("two");
    sweep_with_threads(&two, 2, ALL);
    assert_eq!(merged_bytes(&two), reference);

    // interrupted after 5 units, with a leftover temporary file and a truncated unit file
    let resumed = fresh_dir("resumed");
    sweep_with_threads(
        &resumed,
        2,
        RunOptions {
            shard: Shard::ALL,
            max_units: Some(5),
        },
    );
    assert!(merge(&resumed).is_err(), "merge must refuse missing units");
    let units = resumed.join("units");
    std::fs::write(units.join("unit-000007.tmp"), b"half a unit").unwrap();
    let done = units.join("unit-000002.bin");
    let bytes = std::fs::read(&done).unwrap();
    std::fs::write(&done, &bytes[..bytes.len() / 2]).unwrap();
    let (config, scenes, _) = setup();
    let summary = run(&resumed, &config, &scenes, ALL, &ProgressBar::hidden()).unwrap();
    assert_eq!((summary.already_done, summary.computed), (4, 28));
    assert_eq!(merged_bytes(&resumed), reference);

    // two shards into one directory
    let sharded = fresh_dir("sharded");
    for index in [1, 0] {
        let shard = Shard { index, count: 2 };
        sweep_with_threads(
            &sharded,
            1,
            RunOptions {
                shard,
                max_units: None,
            },
        );
    }
    assert_eq!(merged_bytes(&sharded), reference);

    // a different configuration in the same directory is refused
    let mut other = config.clone();
    other.seed = 4;
    assert!(prepare(&one, &other).is_err());

    for d in [one, two, resumed, sharded] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

#[test]
fn kept_rows_are_collision_free_and_rederived_by_the_runtime() {
    let dir = fresh_dir("rows");
    sweep_with_threads(&dir, 2, ALL);
    merge(&dir).unwrap();
    let ds = Dataset::load(&dir).unwrap();
    let (config, _, dmp) = setup();
    assert!(ds.len() > 100, "{} rows", ds.len());
    assert!((ds.len() as u64) < ds.metadata.rollouts);
    let mut converging = 0;
    for r in 0..ds.len() {
        let [l1, l2] = config.sections[ds.ellipse[r] as usize];
        assert_eq!((ds.lambda1[r], ds.lambda2[r]), (l1, l2));
        assert!(ds.clearance[r] > 0.0);
        let mut term = DeadZoneFree::new(
            Vector3::new(0.5, 0.0, 0.0),
            ds.alpha[r],
            ds.psi[r],
            ds.kappa[r],
        )
        .unwrap();
        term.set_guidance_direction(Some(Vector3::y())).unwrap();
        let traj = dmp
            .rollout_time_scaled(
                &Vector3::zeros(),
                &Vector3::x(),
                sweep_tau(l2).unwrap(),
                &term,
            )
            .unwrap();
        let ellipse = Ellipse::new(Vector2::new(0.5, 0.0), Vector2::new(l1, l2), 0.0).unwrap();
        let clearance = traj
            .positions
            .iter()
            .map(|p| ellipse.signed_distance(&p.xy()))
            .fold(f64::INFINITY, f64::min);
        // The kernel's exp/atan are the runtime's to 1 ulp (as the standard library's of two
        // machines may be): a rollout that reaches the goal (the rows the per-bin recipes
        // train on) is the runtime's to rounding; one that circles without arriving keeps
        // its clearance to 0.1 mm, but where it ends is chaotic.
        let end = traj.positions[traj.positions.len() - 1];
        let convergence = (end - Vector3::x()).norm();
        let arrives = ds.convergence[r] <= 0.03;
        let tolerance = if arrives { 1e-9 } else { 1e-4 };
        assert!(
            (clearance - ds.clearance[r]).abs() <= tolerance,
            "row {r}: {} vs runtime {clearance}",
            ds.clearance[r]
        );
        if arrives {
            converging += 1;
            assert!(
                (convergence - ds.convergence[r]).abs() <= 1e-9,
                "row {r}: convergence {} vs runtime {convergence}",
                ds.convergence[r]
            );
        }
    }
    assert!(
        converging >= 20,
        "only {converging} converging rows compared"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn corrupt_units_and_configurations_are_clear_errors() {
    let dir = fresh_dir("corrupt");
    sweep_with_threads(&dir, 2, ALL);
    let unit = dir.join("units").join("unit-000003.bin");
    let mut bytes = std::fs::read(&unit).unwrap();
    let middle = bytes.len() / 2;
    bytes[middle] ^= 0x40;
    std::fs::write(&unit, &bytes).unwrap();
    let e = merge(&dir).unwrap_err().to_string();
    assert!(e.contains("checksum") && e.contains("unit-000003"), "{e}");
    // a run recomputes the corrupt unit
    let (config, scenes, _) = setup();
    let summary = run(&dir, &config, &scenes, ALL, &ProgressBar::hidden()).unwrap();
    assert_eq!(summary.computed, 1);
    merge(&dir).unwrap();
    // a hand-edited configuration with an empty axis is refused, not used
    let path = dir.join("sweep.json");
    let text = std::fs::read_to_string(&path).unwrap();
    let mut value: serde_json::Value = serde_json::from_str(&text).unwrap();
    value["grid"]["psi"]["count"] = 0.into();
    std::fs::write(&path, value.to_string()).unwrap();
    let e = merge(&dir).unwrap_err().to_string();
    assert!(e.contains("psi"), "{e}");
    assert!(Shard::parse("2/2").is_err() && Shard::parse("1").is_err());
    assert_eq!(Shard::parse("1/3").unwrap(), Shard { index: 1, count: 3 });
    std::fs::remove_dir_all(dir).unwrap();
}
