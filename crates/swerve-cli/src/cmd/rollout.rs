//! `swerve rollout`: roll a DMP out from a start to a goal past point obstacles, with
//! dead-zone-free avoidance (eq 8) and optional heading guidance (eq 9), and write the
//! trajectory as CSV.

use std::path::PathBuf;

use nalgebra::Vector3;
use swerve::action::coupling::{Composition, DeadZoneFree, HeadingGuidance, ObstacleCoupling};
use swerve::action::demonstration::Demonstration;
use swerve::action::dmp::{Dmp, DmpParams};

use crate::CliResult;

/// The built-in example: a 1 m straight line past a point obstacle at its middle, 2 cm above
/// the line.
const EXAMPLE_OBSTACLE: [f64; 3] = [0.5, 0.0, 0.02];

/// Arguments of `swerve rollout`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Demonstration CSV `t,x,y,z[,vx,vy,vz[,ax,ay,az]]` (default: a minimum-jerk straight
    /// line of 500 samples).
    #[arg(long, value_name = "CSV")]
    pub demo: Option<PathBuf>,
    /// Start position `x,y,z` (m, world frame).
    #[arg(long, value_parser = parse_vector, allow_hyphen_values = true, default_value = "0,0,0")]
    pub start: Vector3<f64>,
    /// Goal position `x,y,z` (m, world frame).
    #[arg(long, value_parser = parse_vector, allow_hyphen_values = true, default_value = "1,0,0")]
    pub goal: Vector3<f64>,
    /// A point obstacle `x,y,z` (m, world frame); repeat for several.
    #[arg(long = "obstacle", value_parser = parse_vector, allow_hyphen_values = true)]
    pub obstacles: Vec<Vector3<f64>>,
    /// Gain alpha of the avoidance term (eq 8), also the guidance's unless --guide-alpha.
    #[arg(long, default_value_t = 20.0)]
    pub alpha: f64,
    /// Angular width psi (rad) of the avoidance term (eq 8).
    #[arg(long, default_value_t = 1.0)]
    pub psi: f64,
    /// Distance decay kappa (1/m^2) of both terms (eqs 8, 9).
    #[arg(long, default_value_t = 5.0)]
    pub kappa: f64,
    /// Desired heading `dx,dy,dz` (world frame) of a heading-guidance term (eq 9) for every
    /// obstacle, active until the system passes it.
    #[arg(long, value_parser = parse_vector, allow_hyphen_values = true)]
    pub guide: Option<Vector3<f64>>,
    /// Gain of the heading-guidance term (default: --alpha).
    #[arg(long)]
    pub guide_alpha: Option<f64>,
    /// Time scale (the DMP's temporal factor tau): the rollout lasts time-scale T.
    #[arg(long, visible_alias = "tau", default_value_t = 1.0)]
    pub time_scale: f64,
    /// Output CSV `t,x,y,z,vx,vy,vz` (directories are created).
    #[arg(long, default_value = "out/rollout.csv")]
    pub out: PathBuf,
    /// Run the built-in example: 0,0,0 -> 1,0,0 past a point obstacle at 0.5,0,0.02.
    #[arg(long, conflicts_with_all = ["demo", "start", "goal", "obstacles"])]
    pub example: bool,
}

/// Parses `x,y,z`.
fn parse_vector(text: &str) -> Result<Vector3<f64>, String> {
    let values: Vec<f64> = text
        .split(',')
        .map(|v| v.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("`{text}` is not x,y,z: {e}"))?;
    match values[..] {
        [x, y, z] if values.iter().all(|v| v.is_finite()) => Ok(Vector3::new(x, y, z)),
        [_, _, _] => Err(format!("`{text}` has a non-finite component")),
        _ => Err(format!(
            "`{text}` has {} components, expected 3 (x,y,z)",
            values.len()
        )),
    }
}

/// Runs `swerve rollout`.
pub fn run(args: Args) -> CliResult {
    let (start, goal, obstacles) = if args.example {
        (
            Vector3::zeros(),
            Vector3::x(),
            vec![Vector3::from(EXAMPLE_OBSTACLE)],
        )
    } else {
        (args.start, args.goal, args.obstacles.clone())
    };
    let params = DmpParams::default();
    let dmp = match &args.demo {
        Some(path) => Dmp::learn(&Demonstration::read_csv(path)?, params)?,
        None => Dmp::straight_line(params)?,
    };
    let movement = dmp.movement(&start, &goal, args.time_scale)?;
    let frame = movement.frame();
    let mut coupling = Composition::with_capacity(obstacles.len());
    for world in &obstacles {
        let obstacle = frame.to_local_point(world);
        let guidance = args
            .guide
            .map(|heading| {
                HeadingGuidance::new(
                    obstacle,
                    frame.to_local_vector(&heading),
                    args.guide_alpha.unwrap_or(args.alpha),
                    args.kappa,
                )
            })
            .transpose()?;
        coupling.push(ObstacleCoupling {
            avoidance: DeadZoneFree::new(obstacle, args.alpha, args.psi, args.kappa)?,
            guidance,
            reach: None,
        })?;
    }
    let duration = args.time_scale * dmp.duration();
    let trajectory = dmp.rollout_movement(&movement, duration, &coupling)?;
    trajectory.write_csv(&args.out)?;
    let clearances: Vec<String> = obstacles
        .iter()
        .enumerate()
        .map(|(i, o)| {
            format!(
                "min distance to obstacle {}: {:.4} m",
                i + 1,
                trajectory.min_distance_to(o)
            )
        })
        .collect();
    let end = trajectory.final_position().copied().unwrap_or(start);
    let mut summary = clearances;
    summary.push(format!("convergence {:.4} m", (end - goal).norm()));
    summary.push(format!(
        "duration {:.3} s",
        trajectory.t.last().copied().unwrap_or(0.0)
    ));
    summary.push(format!("trajectory: {}", args.out.display()));
    crate::outln!("{}", summary.join("; "))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_vectors() {
        assert_eq!(parse_vector("1, -2,3.5"), Ok(Vector3::new(1.0, -2.0, 3.5)));
        assert!(parse_vector("1,2").unwrap_err().contains("2 components"));
        assert!(parse_vector("1,2,x").is_err());
        assert!(parse_vector("1,NaN,0").unwrap_err().contains("non-finite"));
    }

    fn args(out: PathBuf) -> Args {
        Args {
            demo: None,
            start: Vector3::zeros(),
            goal: Vector3::x(),
            obstacles: Vec::new(),
            alpha: 20.0,
            psi: 1.0,
            kappa: 5.0,
            guide: None,
            guide_alpha: None,
            time_scale: 1.0,
            out,
            example: false,
        }
    }

    #[test]
    fn example_writes_a_trajectory_that_avoids_the_obstacle() {
        let dir = std::env::temp_dir().join(format!("swerve-cli-rollout-{}", std::process::id()));
        let out = dir.join("nested/rollout.csv");
        run(Args {
            example: true,
            ..args(out.clone())
        })
        .unwrap();
        let demo: Demonstration = Demonstration::read_csv(&out).unwrap();
        assert_eq!(demo.len(), 500);
        let obstacle = Vector3::from(EXAMPLE_OBSTACLE);
        let closest = demo
            .positions()
            .iter()
            .map(|p| (p - obstacle).norm())
            .fold(f64::INFINITY, f64::min);
        assert!(closest > 0.1, "{closest}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn guided_rollout_from_a_demonstration_file() {
        let dir = std::env::temp_dir().join(format!("swerve-cli-guided-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let demo_path = dir.join("demo.csv");
        let line = Demonstration::minimum_jerk(&Vector3::zeros(), &Vector3::x(), 2.0, 400).unwrap();
        let text: String = line
            .t()
            .iter()
            .zip(line.positions())
            .map(|(t, p)| format!("{t},{},{},{}\n", p.x, p.y, p.z))
            .collect();
        std::fs::write(&demo_path, text).unwrap();
        let out = dir.join("guided.csv");
        let (start, goal) = (Vector3::new(0.0, 0.0, 0.5), Vector3::new(0.0, 1.0, 0.5));
        let obstacle = Vector3::new(0.0, 0.5, 0.5);
        run(Args {
            demo: Some(demo_path),
            start,
            goal,
            obstacles: vec![obstacle],
            guide: Some(Vector3::new(1.0, 0.0, 0.0)),
            guide_alpha: Some(5.0),
            ..args(out.clone())
        })
        .unwrap();
        let tr: Demonstration = Demonstration::read_csv(&out).unwrap();
        // Guided towards world +x: passes the obstacle on that side.
        let passing = tr.positions().iter().find(|p| p.y >= obstacle.y).unwrap();
        assert!(passing.x > 0.1, "{passing:?}");
        assert!((tr.positions().last().unwrap() - goal).norm() < 0.02);
        // Bad input is an error, not a panic.
        let bad = run(Args {
            time_scale: -1.0,
            ..args(dir.join("bad.csv"))
        });
        assert!(bad.unwrap_err().to_string().contains("tau"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
