//! pam: robot learning for pneumatic-muscle robots. The library behind the `pam` binary:
//! the simulated arm (`plant`), its controllers and excitations (`control`), and the
//! time-series data layer (`data`). Nothing here depends on the command line; `cli` and
//! `cmd` in the binary sit on top.

// Numerics over joints and muscles read best with explicit indices (j, 2j, 2j+1).
#![allow(clippy::needless_range_loop)]

pub mod bo;
pub mod control;
pub mod data;
pub mod diagnose;
pub mod dynamics;
pub mod gp;
pub mod linalg;
pub mod par;
pub mod pareto;
pub mod physics;
pub mod plant;
pub mod report;
pub mod rng;
pub mod stats;
pub mod tune;
