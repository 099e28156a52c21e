//! Decision level (Sec. IV-C, IV-D): the regressor chain predicting the coupling parameters
//! and the cost-ring route selection, both taken where the pre-planned path passes each
//! obstacle.

pub mod cost_rings;
pub mod model;
pub mod passing;
pub mod regressor_chain;

use serde::{Deserialize, Serialize};

/// The section descriptor `lambda'` (Sec. IV-B, IV-C): the half-extents (m) of an obstacle's
/// section by the P-plane, `lambda'_1` along the motion and `lambda'_2` across it (towards the
/// route). What the regressor chain takes as its first two inputs.
///
/// ```
/// use swerve::decision::Section;
/// let s = Section::new(0.1, 0.05);
/// assert_eq!((s.along, s.across), (0.1, 0.05));
/// assert_eq!(Section::from((0.1, 0.05)), s);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Section {
    /// `lambda'_1`: the half-extent along the motion (m).
    pub along: f64,
    /// `lambda'_2`: the half-extent across the motion, along the route (m).
    pub across: f64,
}

impl Section {
    /// The section of half-extents `along` and `across` (m).
    pub const fn new(along: f64, across: f64) -> Self {
        Self { along, across }
    }
}

impl From<(f64, f64)> for Section {
    fn from((along, across): (f64, f64)) -> Self {
        Self { along, across }
    }
}

impl From<Section> for (f64, f64) {
    fn from(s: Section) -> Self {
        (s.along, s.across)
    }
}
