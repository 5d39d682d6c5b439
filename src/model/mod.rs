//! The models a user fits and compares with measurements: physics models, the plant's own
//! equations calibrated to a recording (`physics`), and learned forward-dynamics models, one
//! GP per joint (`dynamics`). Both have a versioned model file; `diagnose` reads either.

pub mod dynamics;
pub mod physics;
