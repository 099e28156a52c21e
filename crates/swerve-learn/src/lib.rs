//! # swerve-learn
//!
//! The offline learning half of the decision level: the parameter-sweep dataset of Sec. V-A
//! (2-D P-plane rollouts of the dead-zone-free coupling term over a grid of
//! `(alpha, psi, kappa)`) and the Levenberg-Marquardt training of the regressor chain of
//! Sec. IV-C.
