//! The table-tennis world of thesis chapter 4: the ball's flight with air drag and its
//! bounce on the table (`ball`), recorded flights and ball tables (`flights`), the flight
//! model fitted to them (`fit`), a set's spread, the launcher model and the two-sample test
//! at the hitting plane (`spread`), the arm's forward kinematics to its racket
//! (`kinematics`), the racket's contact and rebound (Eq. 4.5, `racket`), the episode of
//! Algorithm 2 with its rewards (Eqs. 4.2-4.4, `episode`), and episodes as time series
//! (`trace`). `pam replay-balls` is its command.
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
pub mod spread;
pub mod trace;
