//! pam: robot learning for pneumatic-muscle robots. The library behind the `pam` binary:
//! the simulated arm (`plant`), its controllers and excitations (`control`), and the
//! time-series data layer (`data`). Nothing here depends on the command line; `cli` and
//! `cmd` in the binary sit on top.

pub mod control;
pub mod data;
pub mod plant;
pub mod rng;
