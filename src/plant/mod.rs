//! The arm as a control system: the `Plant` trait (what a hardware backend would also
//! implement), the simulated arm, and its configuration of named physical effects.

pub mod config;
pub mod sim;

pub use config::{ConfigError, PlantConfig, EFFECTS};
pub use sim::SimArm;

use crate::data::{N_JOINTS, N_MUSCLES};

/// What the sensors report at one control step.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Observation {
    /// Seconds since the start of the recording.
    pub t: f64,
    /// Measured joint angles (rad).
    pub q: [f64; N_JOINTS],
    /// Measured muscle pressures (bar).
    pub p: [f64; N_MUSCLES],
}

/// A pneumatic-muscle arm driven at a fixed control rate. The sequence is: `observe()` the
/// sensors at time t, decide desired pressures, `step()` applies them for one control period.
pub trait Plant {
    /// Seconds between control steps.
    fn control_period(&self) -> f64;
    /// The commanded-pressure range of each muscle (bar): the arm's safety mechanism.
    fn pressure_range(&self) -> ([f64; N_MUSCLES], [f64; N_MUSCLES]);
    /// The latest measurement.
    fn observe(&self) -> &Observation;
    /// Applies desired pressures for one control period; returns what was applied (after
    /// clipping to the pressure ranges).
    fn step(&mut self, p_des: &[f64; N_MUSCLES]) -> [f64; N_MUSCLES];
}
