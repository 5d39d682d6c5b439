//! The table-tennis world of thesis chapter 4 (issue 16, in progress): the ball's flight with
//! air drag and its bounce on the table (`ball`), recorded flights (`flights`), the flight
//! model fitted to them (`fit`), the arm's forward kinematics to its racket (`kinematics`),
//! the racket's contact and rebound (Eq. 4.5, `racket`), and the episode of Algorithm 2
//! with its rewards (Eqs. 4.2-4.4, `episode`). `pam replay-balls`, episodes as time series
//! and MCAP, and the episode's speed benchmark follow.
//!
//! Frame: the table frame of the recorded flights (`datasets/README.md`): x along the
//! table's short edge, y along its long edge (the launcher at y = +3 m, balls flying towards
//! negative y), z up; metres, seconds.

pub mod ball;
pub mod episode;
pub mod fit;
pub mod flights;
pub mod kinematics;
pub mod racket;
