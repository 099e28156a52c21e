//! Coupling terms (eq. 1's `C`): accelerations added to the transformation system.
