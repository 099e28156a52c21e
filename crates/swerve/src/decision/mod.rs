//! Decision level (Sec. IV-C, IV-D): the regressor chain predicting the coupling parameters
//! and the cost-ring route selection, both taken where the pre-planned path passes each
//! obstacle.

pub mod cost_rings;
pub mod model;
pub mod passing;
pub mod regressor_chain;
