//! # swerve-learn
//!
//! The offline learning half of the decision level: the parameter-sweep dataset of Sec. V-A
//! (2-D P-plane rollouts of the dead-zone-free coupling term over a grid of
//! `(alpha, psi, kappa)`) and the Levenberg-Marquardt training of the regressor chain of
//! Sec. IV-C.
//!
//! * [`grid`]: the parameter grid and the sampled section ellipses;
//! * [`kernel`]: the fast 2-D rollout with exact clearance (the runtime's arithmetic);
//! * [`sweep`]: work units, shards, resumable runs, the merged columnar dataset;
//! * [`npy`]: the NumPy `.npy` columns it is stored in; [`dataset`]: reading it back;
//! * [`mlp`], [`lm`]: the networks and Levenberg-Marquardt;
//! * [`train`]: the samples of each recipe, the chains, Table I;
//! * [`evaluate`]: the predictions rolled out (Fig. 7's familiar scenarios).

pub mod dataset;
pub mod evaluate;
pub mod grid;
pub mod kernel;
pub mod lane;
pub mod lane_dynamics;
pub mod lm;
pub mod mlp;
pub mod npy;
pub mod recipe;
pub mod sweep;
pub mod train;
