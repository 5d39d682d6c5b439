//! Episodes as time series: one row per control step in the contract (`t`, `q_*`, `dq_*`,
//! `p_*`, `p_des_*`, `episode`) plus the ball's columns of the ball table (`ball_x`..
//! `ball_vz`), the racket's (`racket_x`, `racket_y`, `racket_z`, its velocity
//! `racket_vx`.. and face normal `racket_nx`..), `hit` (the ball has touched the racket by
//! this row) and `reward` (Eq. 4.2: non-zero at an episode's last row only). Written as
//! MCAP, the ball and the racket are the channels `/pam/ball` and `/pam/racket`.

use super::episode::{Episode, Outcome, ACTION_DIM, STATE_DIM};
use crate::data::{ColumnData, Table, N_JOINTS, N_MUSCLES};
use crate::plant::Plant;

/// The rows of one or more episodes.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trace {
    /// Per row: t, q (4), dq (4), p (8), p_des (8), ball (6), racket p, v, n (9), reward.
    rows: Vec<[f64; ROW]>,
    hit: Vec<bool>,
    episode: Vec<u32>,
    /// The next episode's label, and the time its first row gets.
    next_episode: u32,
    t0: f64,
}

const ROW: usize = 1 + 2 * N_JOINTS + 2 * N_MUSCLES + 6 + 9 + 1;

impl Trace {
    pub fn new() -> Trace {
        Trace::default()
    }

    pub fn nrows(&self) -> usize {
        self.rows.len()
    }

    /// Runs an episode to its end with `policy` choosing the action from the state vector,
    /// a row before the first step and after each; the end. The episode's `t` continues
    /// from the last recorded episode's, one control period later.
    pub fn run<P: Plant>(
        &mut self,
        ep: &mut Episode<P>,
        mut policy: impl FnMut(&[f64; STATE_DIM]) -> [f64; ACTION_DIM],
    ) -> Outcome {
        let dt = ep.plant().control_period();
        let label = self.next_episode;
        self.push(ep, label, 0.0);
        let out = loop {
            let action = policy(&ep.state());
            let out = ep.step(&action);
            // A row's p_des is the command applied from its t until the next row.
            let last = self.rows.len() - 1;
            self.rows[last][P_DES..P_DES + N_MUSCLES].copy_from_slice(ep.p_des());
            self.push(ep, label, out.reward);
            if out.done.is_some() {
                break out;
            }
        };
        self.next_episode += 1;
        self.t0 = self.rows.last().map_or(0.0, |r| r[0]) + dt;
        out
    }

    fn push<P: Plant>(&mut self, ep: &Episode<P>, label: u32, reward: f64) {
        let s = ep.state();
        let obs = ep.plant().observe();
        let mut row = [0.0; ROW];
        row[0] = self.t0 + ep.time();
        row[1..1 + N_JOINTS].copy_from_slice(&obs.q);
        row[1 + N_JOINTS..1 + 2 * N_JOINTS].copy_from_slice(&s[6 + N_JOINTS..6 + 2 * N_JOINTS]);
        row[P..P + N_MUSCLES].copy_from_slice(&obs.p);
        row[P_DES..P_DES + N_MUSCLES].copy_from_slice(ep.p_des());
        let b = ep.ball();
        row[BALL..BALL + 3].copy_from_slice(&b.p);
        row[BALL + 3..BALL + 6].copy_from_slice(&b.v);
        let r = ep.racket();
        row[BALL + 6..BALL + 9].copy_from_slice(&r.p);
        row[BALL + 9..BALL + 12].copy_from_slice(&r.v);
        row[BALL + 12..BALL + 15].copy_from_slice(&r.n);
        row[ROW - 1] = reward;
        self.rows.push(row);
        self.hit.push(ep.hit().is_some());
        self.episode.push(label);
    }

    /// The time series (see the module's doc).
    pub fn to_table(&self) -> Table {
        let mut names: Vec<String> = vec!["t".into()];
        names.extend((0..N_JOINTS).map(|j| format!("q_{j}")));
        names.extend((0..N_JOINTS).map(|j| format!("dq_{j}")));
        names.extend((0..N_MUSCLES).map(|m| format!("p_{m}")));
        names.extend((0..N_MUSCLES).map(|m| format!("p_des_{m}")));
        names.extend(super::flights::BALL_COLUMNS.iter().map(|c| c.to_string()));
        for kind in ["", "v", "n"] {
            names.extend(["x", "y", "z"].iter().map(|c| format!("racket_{kind}{c}")));
        }
        names.push("reward".into());
        let mut table = Table::new();
        for (i, name) in names.iter().enumerate() {
            table.set(
                name,
                ColumnData::F64(self.rows.iter().map(|r| r[i]).collect()),
            );
        }
        table.set("hit", ColumnData::Bool(self.hit.clone()));
        table.set("episode", ColumnData::U32(self.episode.clone()));
        table
    }
}

const P: usize = 1 + 2 * N_JOINTS;
const P_DES: usize = P + N_MUSCLES;
const BALL: usize = P_DES + N_MUSCLES;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::{PlantConfig, SimArm};
    use crate::world::ball::BallState;
    use crate::world::episode::{EpisodeConfig, Task};
    use crate::world::flights::RecordedFlight;

    /// Two episodes of a ball aimed at the resting racket: rows before and after every
    /// step, the columns equal to the episode's own values, `t` increasing across the
    /// episodes, each row's p_des the command of the step after it, the reward on the
    /// last row only, `hit` from the contact on.
    #[test]
    fn an_episode_table_holds_what_the_episode_did() {
        let cfg = EpisodeConfig::recorded(Task::Return);
        let arm = || SimArm::new(&PlantConfig::preset("realistic").unwrap(), 1);
        let r0 = cfg.arm.racket(&arm().observe().q, &[0.0; 4]).p;
        let states: Vec<BallState> = (0..80)
            .map(|k| BallState {
                p: [r0[0], r0[1] + 1.0 - 0.04 * k as f64, r0[2]],
                v: [0.0, -4.0, 0.0],
            })
            .collect();
        let flight = RecordedFlight {
            states,
            dropped: 0,
            skipped: 0,
        };
        let mut trace = Trace::new();
        let mut ep = Episode::with_flight(&cfg, arm(), &flight);
        let mut actions = Vec::new();
        let out = trace.run(&mut ep, |_| {
            let a = [0.05 * ((actions.len() % 3) as f64 - 1.0); 8];
            actions.push(a);
            a
        });
        let n1 = trace.nrows();
        assert_eq!(n1, actions.len() + 1);
        let mut ep2 = Episode::with_flight(&cfg, arm(), &flight);
        trace.run(&mut ep2, |_| [0.0; 8]);
        let t = trace.to_table();
        let col = |c: &str| t.f64(c).unwrap();
        assert!(col("t").windows(2).all(|w| w[1] > w[0]));
        assert_eq!(col("reward")[n1 - 1], out.reward);
        assert!(out.reward != 0.0 && col("reward")[..n1 - 1].iter().all(|&r| r == 0.0));
        // p_des of row k is the command of step k+1: the start plus the actions so far.
        let p0 = col("p_des_0")[0] - actions[0][0];
        let mut want = p0;
        for (k, a) in actions.iter().enumerate() {
            want += a[0];
            assert!((col("p_des_0")[k] - want).abs() < 1e-12, "row {k}");
        }
        assert_eq!(col("ball_y")[n1 - 1], ep.ball().p[1]);
        assert_eq!(col("racket_nz")[n1 - 1], ep.racket().n[2]);
        let Some(ColumnData::Bool(hit)) = t.column("hit").map(|c| c.data.clone()) else {
            panic!("no hit column")
        };
        assert!(!hit[0] && hit[n1 - 1]);
        let Some(ColumnData::U32(e)) = t.column("episode").map(|c| c.data.clone()) else {
            panic!("no episode column")
        };
        assert_eq!((e[0], e[n1 - 1], e[n1]), (0, 0, 1));
        t.validate_contract().unwrap();
        assert!(crate::data::check::first(&t, &crate::data::Limits::default()).is_none());
    }
}
