//! How well a trained chain does its job: its predictions rolled out with the sweep kernel on
//! the sweep's sections (the familiar-scenario experiment of Sec. V-B, Fig. 7): collisions,
//! clearance against the requested one, convergence.

use serde::Serialize;
use swerve::Result;
use swerve::decision::Section;
use swerve::decision::regressor_chain::RegressorChain;

use crate::kernel::SweepScene;

/// The requested clearances of Fig. 7 (m).
pub const FIG7_CLEARANCES: [f64; 5] = [0.05, 0.10, 0.15, 0.20, 0.25];

/// A rollout converges when it ends within this of the goal (m): the bound of Fig. 7.
pub const CONVERGED: f64 = 0.03;

/// Rollouts of one chain's predictions for one request.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct RolloutCheck {
    /// Requested clearance (`None`: `RC(lambda')`).
    pub requested: Option<f64>,
    /// Number of rollouts (sections).
    pub runs: usize,
    /// Rollouts that touched the ellipse.
    pub collisions: usize,
    /// Collision-free rollouts that end farther than [`CONVERGED`] from the goal.
    pub unconverged: usize,
    /// Mean clearance (m).
    pub mean_clearance: f64,
    /// Smallest clearance (m).
    pub min_clearance: f64,
    /// Mean `|clearance - requested|` (m), for a request.
    pub mean_abs_error: Option<f64>,
    /// Largest `|clearance - requested|` (m), for a request.
    pub max_abs_error: Option<f64>,
    /// Mean convergence `|y(end) - g|` (m).
    pub mean_convergence: f64,
    /// Largest convergence (m).
    pub max_convergence: f64,
}

/// Rolls out the predictions of `chain` for every scene (`sections[i]` is the section of
/// `scenes[i]`) with the requested clearance (or none).
pub fn check_chain(
    chain: &RegressorChain,
    scenes: &[SweepScene],
    sections: &[[f64; 2]],
    requested: Option<f64>,
) -> Result<RolloutCheck> {
    let mut outcomes = Vec::with_capacity(scenes.len());
    for (scene, s) in scenes.iter().zip(sections) {
        let params = chain.predict(Section::new(s[0], s[1]), requested)?;
        outcomes.push(scene.rollout(&params)?);
    }
    let n = outcomes.len().max(1) as f64;
    let errors: Option<Vec<f64>> =
        requested.map(|d| outcomes.iter().map(|o| (o.clearance - d).abs()).collect());
    Ok(RolloutCheck {
        requested,
        runs: outcomes.len(),
        collisions: outcomes.iter().filter(|o| o.collided).count(),
        unconverged: outcomes
            .iter()
            .filter(|o| !o.collided && o.convergence > CONVERGED)
            .count(),
        mean_clearance: outcomes.iter().map(|o| o.clearance).sum::<f64>() / n,
        min_clearance: outcomes
            .iter()
            .map(|o| o.clearance)
            .fold(f64::INFINITY, f64::min),
        mean_abs_error: errors.as_ref().map(|e| e.iter().sum::<f64>() / n),
        max_abs_error: errors.map(|e| e.into_iter().fold(0.0, f64::max)),
        mean_convergence: outcomes.iter().map(|o| o.convergence).sum::<f64>() / n,
        max_convergence: outcomes.iter().map(|o| o.convergence).fold(0.0, f64::max),
    })
}
