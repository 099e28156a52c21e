//! Decision level (Sec. IV-C, IV-D): the regressor chain predicting the coupling parameters
//! and the cost-ring route selection.

pub mod cost_rings;
pub mod model;
pub mod regressor_chain;
