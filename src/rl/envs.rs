//! Environments for PPO: the table-tennis episode of Algorithm 2 on the simulated arm
//! (`TableTennis`), gymnasium's Pendulum-v1 written in Rust (the reference task on which
//! pam's PPO is compared with stable-baselines3), and a free environment of the table-tennis
//! task's dimensions whose step costs nothing (for timing the learner alone).

use super::train::{Env, Step};
use crate::plant::{PlantConfig, SimArm};
use crate::rng::Rng;
use crate::world::episode::{End, Episode, EpisodeConfig, ACTION_DIM, STATE_DIM};
use crate::world::flights::RecordedFlight;

/// gymnasium's Pendulum-v1 (classic_control/pendulum.py): g = 10, m = l = 1, dt = 0.05,
/// torque within +-2, speed within +-8, reward `-(theta^2 + 0.1 thetadot^2 + 0.001 u^2)`
/// with theta wrapped to [-pi, pi), observation `[cos theta, sin theta, thetadot]`, a start
/// uniform in theta within +-pi and thetadot within +-1, episodes of 200 steps (a time
/// limit: ended as a termination, as ppo2 does).
#[derive(Debug, Clone, Default)]
pub struct Pendulum {
    theta: f64,
    theta_dot: f64,
    steps: usize,
}

impl Pendulum {
    fn obs(&self) -> Vec<f64> {
        vec![self.theta.cos(), self.theta.sin(), self.theta_dot]
    }
}

impl Env for Pendulum {
    fn obs_dim(&self) -> usize {
        3
    }
    fn act_dim(&self) -> usize {
        1
    }
    fn reset(&mut self, rng: &mut Rng) -> Vec<f64> {
        use std::f64::consts::PI;
        self.theta = PI * (2.0 * rng.uniform() - 1.0);
        self.theta_dot = 2.0 * rng.uniform() - 1.0;
        self.steps = 0;
        self.obs()
    }
    fn step(&mut self, action: &[f64], _: &mut Rng) -> Step {
        use std::f64::consts::PI;
        let (g, m, l, dt) = (10.0, 1.0, 1.0, 0.05);
        let u = action[0].clamp(-2.0, 2.0);
        let wrapped = (self.theta + PI).rem_euclid(2.0 * PI) - PI;
        let cost = wrapped * wrapped + 0.1 * self.theta_dot * self.theta_dot + 0.001 * u * u;
        let dot = (self.theta_dot
            + (3.0 * g / (2.0 * l) * self.theta.sin() + 3.0 / (m * l * l) * u) * dt)
            .clamp(-8.0, 8.0);
        self.theta += dot * dt;
        self.theta_dot = dot;
        self.steps += 1;
        Step {
            obs: self.obs(),
            reward: -cost,
            done: self.steps >= 200,
            truncated: self.steps >= 200,
            success: None,
        }
    }
}

/// An environment of `obs` observations and `act` actions whose step does nothing: each
/// episode is 100 steps of a fixed observation and a reward of minus the squared action.
/// For timing PPO's own work.
#[derive(Debug, Clone)]
pub struct FreeStep {
    pub obs: usize,
    pub act: usize,
    steps: usize,
}

impl FreeStep {
    pub fn new(obs: usize, act: usize) -> FreeStep {
        FreeStep { obs, act, steps: 0 }
    }
}

impl Env for FreeStep {
    fn obs_dim(&self) -> usize {
        self.obs
    }
    fn act_dim(&self) -> usize {
        self.act
    }
    fn reset(&mut self, _: &mut Rng) -> Vec<f64> {
        self.steps = 0;
        vec![0.5; self.obs]
    }
    fn step(&mut self, action: &[f64], _: &mut Rng) -> Step {
        self.steps += 1;
        Step {
            obs: vec![0.5; self.obs],
            reward: -action.iter().map(|a| a * a).sum::<f64>(),
            done: self.steps >= 100,
            truncated: self.steps >= 100,
            success: None,
        }
    }
}

/// The table-tennis task: each episode a flight drawn uniformly from the set, replayed
/// against the simulated arm (a fresh plant per episode, its noise seeded from the
/// environment's generator) until the racket touches it (Algorithm 2).
///
/// After the contact nothing the arm does changes the ball or the reward.
/// [`TableTennis::hold_after_hit`] takes the steps from there to the episode's end away from
/// the agent: the arm holds its desired pressures and one step returns the end, as the
/// group's environment skips them (intelligent-soft-robots/learning_table_tennis_from_scratch,
/// `hysr_one_ball_env.py`: "Ignore steps after hitting the ball"), so that they do not carry
/// the stroke's advantage to actions that had no part in it. That may be how the thesis's
/// 1.5 million steps of 10 ms made 183 updates of 4096 steps: the agent saw half of them.
pub struct TableTennis<'a> {
    cfg: &'a EpisodeConfig,
    plant: PlantConfig,
    flights: &'a [RecordedFlight],
    episode: Option<Episode<'a, SimArm>>,
    hold_after_hit: bool,
}

impl<'a> TableTennis<'a> {
    /// `flights` must not be empty.
    pub fn new(cfg: &'a EpisodeConfig, plant: PlantConfig, flights: &'a [RecordedFlight]) -> Self {
        assert!(!flights.is_empty(), "a ball set needs a flight");
        TableTennis {
            cfg,
            plant,
            flights,
            episode: None,
            hold_after_hit: false,
        }
    }

    /// After the contact the arm holds its pressures to the end, in one step of the agent.
    pub fn hold_after_hit(mut self, yes: bool) -> Self {
        self.hold_after_hit = yes;
        self
    }

    /// The episode in progress.
    pub fn episode(&self) -> Option<&Episode<'a, SimArm>> {
        self.episode.as_ref()
    }
}

impl Env for TableTennis<'_> {
    fn obs_dim(&self) -> usize {
        STATE_DIM
    }
    fn act_dim(&self) -> usize {
        ACTION_DIM
    }
    fn reset(&mut self, rng: &mut Rng) -> Vec<f64> {
        let arm = SimArm::new(&self.plant, rng.next_u64());
        let ep = Episode::new(self.cfg, arm, self.flights, rng);
        let s = ep.state().to_vec();
        self.episode = Some(ep);
        s
    }
    fn step(&mut self, action: &[f64], _: &mut Rng) -> Step {
        let ep = self.episode.as_mut().expect("reset before step");
        let a: [f64; ACTION_DIM] = std::array::from_fn(|i| action[i]);
        let mut out = ep.step(&a);
        while self.hold_after_hit && out.done.is_none() && ep.hit().is_some() {
            out = ep.step(&[0.0; ACTION_DIM]);
        }
        let done = out.done.is_some();
        Step {
            obs: ep.state().to_vec(),
            reward: out.reward,
            done,
            truncated: out.done == Some(End::Timeout),
            success: done.then(|| ep.hit().is_some()),
        }
    }
}

/// For tests: a flight at 4 m/s straight along -y at the height of the resting arm's racket,
/// `dx` beside it, with a vertical velocity `vz` (recorded, so it is replayed as it is).
#[cfg(test)]
pub(crate) fn straight_at_the_racket(
    cfg: &EpisodeConfig,
    plant: &PlantConfig,
    dx: f64,
    vz: f64,
) -> RecordedFlight {
    use crate::world::ball::BallState;
    let arm = SimArm::new(plant, 0);
    let r0 = cfg
        .arm
        .racket(&crate::plant::Plant::observe(&arm).q, &[0.0; 4])
        .p;
    RecordedFlight {
        states: (0..80)
            .map(|k| BallState {
                p: [r0[0] + dx, r0[1] + 1.0 - 0.04 * k as f64, r0[2]],
                v: [0.0, -4.0, vz],
            })
            .collect(),
        dropped: 0,
        skipped: 0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A ball flown straight at the resting racket is hit; holding after the hit ends the
    /// agent's episode on the step of the contact, with the reward of the whole episode
    /// (the held arm is the one a zero action leaves alone).
    #[test]
    fn holding_after_the_hit_ends_the_agents_episode_at_the_contact() {
        let cfg = EpisodeConfig::recorded(crate::world::episode::Task::Return);
        let plant = PlantConfig::preset("ideal").unwrap();
        let flights = vec![straight_at_the_racket(&cfg, &plant, 0.0, 0.0)];
        let run = |hold: bool| {
            let mut env = TableTennis::new(&cfg, plant.clone(), &flights).hold_after_hit(hold);
            let mut rng = Rng::new(7);
            env.reset(&mut rng);
            let mut n = 0;
            let mut hit_at = None;
            loop {
                let s = env.step(&[0.0; ACTION_DIM], &mut rng);
                n += 1;
                if hit_at.is_none() && env.episode().unwrap().hit().is_some() {
                    hit_at = Some(n);
                }
                if s.done {
                    return (n, hit_at, s.reward, s.success);
                }
            }
        };
        let (n_act, hit_act, r_act, ok_act) = run(false);
        let (n_hold, hit_hold, r_hold, ok_hold) = run(true);
        assert_eq!((ok_act, ok_hold), (Some(true), Some(true)));
        assert_eq!(hit_hold, Some(n_hold));
        assert_eq!(hit_act, hit_hold);
        assert!(n_act > n_hold + 10, "{n_act} {n_hold}");
        assert_eq!(r_act, r_hold);
    }

    /// Pendulum-v1 by hand from theta = 0.5, thetadot = -0.2 with u = 1.5: the cost of the
    /// state before the step, the semi-implicit Euler step after it.
    #[test]
    fn pendulum_steps_as_gymnasium() {
        let mut p = Pendulum {
            theta: 0.5,
            theta_dot: -0.2,
            steps: 0,
        };
        let s = p.step(&[1.5], &mut Rng::new(0));
        let cost = 0.25 + 0.1 * 0.04 + 0.001 * 2.25;
        let dot = -0.2 + (15.0 * 0.5f64.sin() + 3.0 * 1.5) * 0.05;
        let th = 0.5 + dot * 0.05;
        assert!((s.reward + cost).abs() < 1e-15);
        assert!((s.obs[0] - th.cos()).abs() < 1e-15 && (s.obs[2] - dot).abs() < 1e-15);
        // Torque clipped at 2, speed at 8, the angle wrapped in the cost.
        let mut q = Pendulum {
            theta: 3.0 * std::f64::consts::PI,
            theta_dot: 7.9,
            steps: 199,
        };
        let s = q.step(&[10.0], &mut Rng::new(0));
        assert!((s.reward + (std::f64::consts::PI.powi(2) + 0.1 * 7.9 * 7.9 + 0.004)).abs() < 1e-9);
        assert_eq!(s.obs[2], 8.0);
        assert!(s.done);
    }
}
