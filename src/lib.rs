//! pam: robot learning for pneumatic-muscle robots. The library behind the `pam` binary:
//! the simulated arm (`plant`), its controllers and excitations (`control`),
//! the time-series data layer (`data`), the models fitted to it (`model`), the diagnosis
//! (`diagnose`), tuning (`tune`), the optimisers and the table-tennis world (`world`).
//! Nothing here depends on the command line; `cmd` in the binary sits on top.

// Numerics over joints and muscles read best with explicit indices (j, 2j, 2j+1).
#![allow(clippy::needless_range_loop)]

pub mod bo;
pub mod cluster;
pub mod control;
pub mod data;
pub mod diagnose;
pub mod gp;
pub mod linalg;
pub mod model;
pub mod par;
pub mod plant;
pub mod report;
pub mod rl;
pub mod rng;
pub mod stats;
pub mod sweep;
pub mod tune;
pub mod world;
