//! The episode of the thesis's Algorithm 2 as a type any learner can drive: a recorded ball
//! flight, drawn uniformly from a set, is replayed until the racket touches the ball; the
//! rebound (Eq. 4.5) and the rest of the flight are simulated; the arm is a [`Plant`] (the
//! simulated one, or a real one behind the trait) driven by changes of its 8 desired
//! pressures at the plant's control rate (100 Hz).
//!
//! State (Sec. 4.2.2): `[ball position (3), ball velocity (3), q (4), dq (4), p (8)]`; before
//! the contact the ball's are the recording's (its velocity the vision system's estimate),
//! after it the simulation's; `dq` is the backward difference of the measured angles.
//! Action: the change of each desired pressure (bar, times `action_scale`), clipped to
//! `max_pressure_step`, the desired pressures clipped to the plant's ranges.
//!
//! The episode ends when the ball, after a hit, lands on the table's plane (on the table or
//! beside it) or is stopped (net, floor); when, without a hit, it has passed the robot
//! (`passed_margin` behind the base) or its recording ends; or after `max_steps`. The reward
//! is given once, at the end (Eq. 4.2): Eq. 4.4 after a hit, Eq. 4.3 without one.

use super::ball::{BallState, World};
use super::flights::RecordedFlight;
use super::kinematics::{Arm, Racket};
use super::racket::{contact, rebound, RACKET_RADIUS, RACKET_RESTITUTION};
use crate::data::{N_JOINTS, N_MUSCLES};
use crate::plant::Plant;
use crate::rng::Rng;

/// Entries of the state vector.
pub const STATE_DIM: usize = 6 + 2 * N_JOINTS + N_MUSCLES;
/// Entries of the action vector.
pub const ACTION_DIM: usize = N_MUSCLES;

/// The task of Sec. 4.3: return the ball to a point, or return it there fast.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Task {
    Return,
    Smash,
}

/// The episode's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeConfig {
    pub world: World,
    pub arm: Arm,
    pub racket_radius: f64,
    pub racket_restitution: f64,
    /// b_des: the desired landing point (x, y) on the table.
    pub target: [f64; 2],
    pub task: Task,
    /// The largest change of a desired pressure per step (bar).
    pub max_pressure_step: f64,
    /// Bar per unit of action: a step changes a desired pressure by `action_scale * action`,
    /// clipped to `max_pressure_step` (1: the action is in bar).
    pub action_scale: f64,
    pub max_steps: usize,
    /// Without a hit the episode ends once the ball is this far behind the base (m, in y).
    pub passed_margin: f64,
}

impl EpisodeConfig {
    /// The recorded set-up: its table, the arm where the group's scene puts it, the target
    /// 1 m beyond the net on the opponent's half (intelligent-soft-robots/
    /// learning_table_tennis_from_scratch, config/hysr_demos.json: (0.45, 2.7)), steps of at
    /// most 0.3 bar (a tenth of the range), 3 s at most.
    pub fn recorded(task: Task) -> EpisodeConfig {
        EpisodeConfig {
            world: World::recorded(),
            arm: Arm::pamy1(),
            racket_radius: RACKET_RADIUS,
            racket_restitution: RACKET_RESTITUTION,
            target: [0.45, 2.7],
            task,
            max_pressure_step: 0.3,
            action_scale: 1.0,
            max_steps: 300,
            passed_margin: 0.5,
        }
    }
}

/// Eq. 4.3: minus the smallest distance between the ball and the racket's centre over the
/// episode (m).
pub fn hit_reward(min_distance: f64) -> f64 {
    -min_distance
}

/// Eq. 4.4 with the cap of Sec. 4.2.2: `1 - c ||b_land - b_des||^(3/4)`, times the largest
/// ball speed after the hit for the smash, at least -0.2, with `c = 1 / ||tau_0^r -
/// b_des||` (the initial racket centre's distance to the target on the table's surface;
/// the landing and the target are compared in the table's plane).
pub fn table_tennis_reward(
    task: Task,
    landing: [f64; 2],
    target: [f64; 2],
    racket0: [f64; 3],
    surface: f64,
    max_speed_after: f64,
) -> f64 {
    let to_target = [
        racket0[0] - target[0],
        racket0[1] - target[1],
        racket0[2] - surface,
    ];
    let c = 1.0 / (to_target.iter().map(|v| v * v).sum::<f64>()).sqrt();
    let miss = ((landing[0] - target[0]).powi(2) + (landing[1] - target[1]).powi(2)).sqrt();
    let base = 1.0 - c * miss.powf(0.75);
    let r = match task {
        Task::Return => base,
        Task::Smash => base * max_speed_after,
    };
    r.max(-0.2)
}

/// Why an episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum End {
    /// After a hit, the ball reached the table's plane (or the net or the floor stopped it).
    Landed,
    /// No hit: the ball passed the robot.
    Passed,
    /// No hit: the recording ended first.
    RecordingEnded,
    /// `max_steps` reached.
    Timeout,
}

/// One step's result: the reward (non-zero only at the end) and, at the end, why.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome {
    pub reward: f64,
    pub done: Option<End>,
}

/// The hit: where and how.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Seconds since the episode's start.
    pub t: f64,
    pub ball: [f64; 3],
    pub v_in: [f64; 3],
    pub v_out: [f64; 3],
    pub racket: Racket,
}

/// An episode in progress.
pub struct Episode<'a, P: Plant> {
    cfg: &'a EpisodeConfig,
    plant: P,
    flight: &'a RecordedFlight,
    /// The recording's sample the ball is at (before the hit).
    k: usize,
    ball: BallState,
    racket: Racket,
    racket0: [f64; 3],
    q_prev: [f64; N_JOINTS],
    p_des: [f64; N_MUSCLES],
    min_distance: f64,
    hit: Option<Hit>,
    max_speed_after: f64,
    landing: Option<[f64; 3]>,
    /// The landing is where the net or the floor stopped the ball.
    stopped: bool,
    steps: usize,
    done: Option<End>,
}

impl<'a, P: Plant> Episode<'a, P> {
    /// Algorithm 2, line 1: a flight drawn uniformly from `flights` (not empty).
    pub fn new(
        cfg: &'a EpisodeConfig,
        plant: P,
        flights: &'a [RecordedFlight],
        rng: &mut Rng,
    ) -> Self {
        assert!(!flights.is_empty(), "an episode needs a flight");
        let i = rng.below(flights.len());
        Self::with_flight(cfg, plant, &flights[i])
    }

    /// An episode with a given flight.
    pub fn with_flight(cfg: &'a EpisodeConfig, plant: P, flight: &'a RecordedFlight) -> Self {
        let obs = plant.observe().clone();
        let racket = cfg.arm.racket(&obs.q, &[0.0; N_JOINTS]);
        let ball = flight.states[0];
        Episode {
            cfg,
            flight,
            k: 0,
            ball,
            racket0: racket.p,
            min_distance: distance(&ball.p, &racket.p),
            racket,
            q_prev: obs.q,
            p_des: obs.p,
            plant,
            hit: None,
            max_speed_after: 0.0,
            landing: None,
            stopped: false,
            steps: 0,
            done: None,
        }
    }

    /// The state vector (Sec. 4.2.2).
    pub fn state(&self) -> [f64; STATE_DIM] {
        let obs = self.plant.observe();
        let dt = self.plant.control_period();
        let mut s = [0.0; STATE_DIM];
        s[..3].copy_from_slice(&self.ball.p);
        s[3..6].copy_from_slice(&self.ball.v);
        for j in 0..N_JOINTS {
            s[6 + j] = obs.q[j];
            s[6 + N_JOINTS + j] = if self.steps == 0 {
                0.0
            } else {
                (obs.q[j] - self.q_prev[j]) / dt
            };
        }
        s[6 + 2 * N_JOINTS..].copy_from_slice(&obs.p);
        s
    }

    pub fn ball(&self) -> &BallState {
        &self.ball
    }
    pub fn racket(&self) -> &Racket {
        &self.racket
    }
    pub fn hit(&self) -> Option<&Hit> {
        self.hit.as_ref()
    }
    /// The ball's largest speed since the hit (m/s; the smash's bonus in Eq. 4.4, Fig.
    /// 4.6), once there was one.
    pub fn max_speed_after_hit(&self) -> Option<f64> {
        self.hit.map(|_| self.max_speed_after)
    }
    /// Where the ball reached the table's plane after the hit, once it has.
    pub fn landing(&self) -> Option<[f64; 3]> {
        self.landing
    }
    /// Whether the landing is where the net or the floor stopped the ball (not the table's
    /// plane).
    pub fn stopped(&self) -> bool {
        self.stopped
    }
    /// The desired pressures in force.
    pub fn p_des(&self) -> &[f64; N_MUSCLES] {
        &self.p_des
    }
    pub fn plant(&self) -> &P {
        &self.plant
    }
    /// Control steps taken.
    pub fn steps(&self) -> usize {
        self.steps
    }
    /// Seconds since the start.
    pub fn time(&self) -> f64 {
        self.steps as f64 * self.plant.control_period()
    }

    /// One control step with the pressure changes `action` (bar). After the end it does
    /// nothing and returns the end again with no reward.
    pub fn step(&mut self, action: &[f64; ACTION_DIM]) -> Outcome {
        if let Some(end) = self.done {
            return Outcome {
                reward: 0.0,
                done: Some(end),
            };
        }
        let (lo, hi) = self.plant.pressure_range();
        let cap = self.cfg.max_pressure_step;
        for m in 0..N_MUSCLES {
            let change = if action[m].is_finite() {
                (self.cfg.action_scale * action[m]).clamp(-cap, cap)
            } else {
                0.0
            };
            self.p_des[m] = (self.p_des[m] + change).clamp(lo[m], hi[m]);
        }
        let dt = self.plant.control_period();
        let q_before = self.plant.observe().q;
        self.plant.step(&self.p_des);
        let q = self.plant.observe().q;
        let dq: [f64; N_JOINTS] = std::array::from_fn(|j| (q[j] - q_before[j]) / dt);
        self.q_prev = q_before;
        let racket1 = self.cfg.arm.racket(&q, &dq);
        let t0 = self.time();
        self.steps += 1;
        let world = &self.cfg.world;
        if self.hit.is_none() {
            match self.flight.states.get(self.k + 1) {
                None => self.done = Some(End::RecordingEnded),
                Some(next) => {
                    let b0 = self.ball;
                    let touch = contact(
                        &b0,
                        next,
                        &self.racket,
                        &racket1,
                        dt,
                        world.radius,
                        self.cfg.racket_radius,
                    );
                    if let Some(c) = touch {
                        // The incoming velocity from the positions (the recorded one lags).
                        let v_in: [f64; 3] = std::array::from_fn(|i| (next.p[i] - b0.p[i]) / dt);
                        let v_out =
                            rebound(&v_in, &c.racket.v, &c.racket.n, self.cfg.racket_restitution);
                        self.hit = Some(Hit {
                            t: t0 + c.fraction * dt,
                            ball: c.ball,
                            v_in,
                            v_out,
                            racket: c.racket,
                        });
                        self.min_distance = 0.0;
                        self.ball = BallState {
                            p: c.ball,
                            v: v_out,
                        };
                        self.fly(world, (1.0 - c.fraction) * dt);
                    } else {
                        self.k += 1;
                        self.ball = *next;
                        self.min_distance =
                            self.min_distance.min(distance(&self.ball.p, &racket1.p));
                        if self.ball.p[1] < self.cfg.arm.base[1] - self.cfg.passed_margin {
                            self.done = Some(End::Passed);
                        }
                    }
                }
            }
        } else {
            self.fly(world, dt);
        }
        self.racket = racket1;
        if self.done.is_none() && self.steps >= self.cfg.max_steps {
            self.done = Some(End::Timeout);
        }
        let reward = match self.done {
            None => 0.0,
            Some(_) => self.final_reward(),
        };
        Outcome {
            reward,
            done: self.done,
        }
    }

    /// The simulated flight after the hit for `dt`: the landing where it first reaches the
    /// table's plane (a bounce on the table, or the plane crossed beside it), the flight's
    /// end at the net or the floor.
    fn fly(&mut self, world: &World, dt: f64) {
        if dt <= 0.0 {
            return;
        }
        let before = self.ball;
        let events = world.step(&mut self.ball, dt);
        let speed = |v: &[f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        self.max_speed_after = self
            .max_speed_after
            .max(speed(&before.v))
            .max(speed(&self.ball.v));
        if self.landing.is_some() {
            return;
        }
        let plane = world.table.surface + world.radius;
        if let Some(b) = events.bounces[0] {
            self.landing = Some(b.p);
        } else if before.p[2] > plane && self.ball.p[2] <= plane {
            let f = (before.p[2] - plane) / (before.p[2] - self.ball.p[2]);
            self.landing = Some(std::array::from_fn(|i| {
                before.p[i] + f * (self.ball.p[i] - before.p[i])
            }));
        } else if events.stop.is_some() {
            self.landing = Some(self.ball.p);
            self.stopped = true;
        }
        if self.landing.is_some() {
            self.done = Some(End::Landed);
        }
    }

    /// Eq. 4.2: Eq. 4.4 after a hit (the landing, or the ball's place at a timeout), Eq. 4.3
    /// without.
    fn final_reward(&self) -> f64 {
        match self.hit {
            None => hit_reward(self.min_distance),
            Some(_) => {
                let at = self.landing.unwrap_or(self.ball.p);
                table_tennis_reward(
                    self.cfg.task,
                    [at[0], at[1]],
                    self.cfg.target,
                    self.racket0,
                    self.cfg.world.table.surface,
                    self.max_speed_after,
                )
            }
        }
    }
}

fn distance(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::{PlantConfig, SimArm};

    fn arm() -> SimArm {
        SimArm::new(&PlantConfig::preset("realistic").unwrap(), 1)
    }

    /// Eq. 4.4 by hand: the racket starts 2 m from the target, so c = 0.5; a landing on the
    /// target gives 1 (return) or the speed (smash); 1 m off, 1 - 0.5 = 0.5; 16 m off,
    /// 1 - 0.5 * 8 = -3, capped at -0.2. Eq. 4.3 is minus the distance.
    #[test]
    fn the_rewards_by_hand() {
        let target = [0.0, 2.0];
        let racket0 = [0.0, 0.0, 0.0];
        let r = |task, landing: [f64; 2], speed| {
            table_tennis_reward(task, landing, target, racket0, 0.0, speed)
        };
        assert_eq!(r(Task::Return, [0.0, 2.0], 5.0), 1.0);
        assert_eq!(r(Task::Smash, [0.0, 2.0], 5.0), 5.0);
        assert!((r(Task::Return, [0.0, 3.0], 5.0) - 0.5).abs() < 1e-12);
        assert!((r(Task::Smash, [1.0, 2.0], 4.0) - 2.0).abs() < 1e-12);
        assert_eq!(r(Task::Return, [0.0, 18.0], 5.0), -0.2);
        assert_eq!(hit_reward(0.25), -0.25);
        // The target on a table 0.5 m below: c = 1 / sqrt(2^2 + 0.5^2).
        let c = 1.0 / (4.25f64).sqrt();
        let got = table_tennis_reward(Task::Return, [0.0, 3.0], target, racket0, -0.5, 1.0);
        assert!((got - (1.0 - c)).abs() < 1e-12);
    }

    /// A flight (100 Hz samples of a straight path, as a recording gives them) aimed at the
    /// racket's centre of the arm at rest.
    fn flight_at(target: [f64; 3], offset_x: f64) -> RecordedFlight {
        let states = (0..80)
            .map(|k| {
                let t = k as f64 * 0.01;
                BallState {
                    p: [target[0] + offset_x, target[1] + 1.0 - 4.0 * t, target[2]],
                    v: [0.0, -4.0, 0.0],
                }
            })
            .collect();
        RecordedFlight {
            states,
            dropped: 0,
            skipped: 0,
        }
    }

    /// Aimed at the racket of the arm held at its start: a hit, the ball sent back at about
    /// epsilon_R times its speed plus the racket's, a landing on the table's plane in front
    /// of the robot, and the reward Eq. 4.4 gives for that landing.
    #[test]
    fn a_ball_aimed_at_the_racket_is_hit_and_lands_with_eq_4_4() {
        let cfg = EpisodeConfig::recorded(Task::Return);
        let racket0 = cfg.arm.racket(&arm().observe().q, &[0.0; 4]).p;
        let flight = flight_at(racket0, 0.0);
        let mut ep = Episode::with_flight(&cfg, arm(), &flight);
        let mut last = None;
        for _ in 0..cfg.max_steps {
            let out = ep.step(&[0.0; 8]);
            if out.done.is_some() {
                last = Some(out);
                break;
            }
            assert_eq!(out.reward, 0.0);
        }
        let out = last.expect("an end");
        assert_eq!(out.done, Some(End::Landed));
        let hit = *ep.hit().expect("a hit");
        // The surfaces meet when the centre is a ball's radius in front: 0.98 m at 4 m/s.
        assert!((hit.t - 0.245).abs() < 0.005, "{hit:?}");
        let n = hit.racket.n;
        let along = |v: &[f64; 3]| v[0] * n[0] + v[1] * n[1] + v[2] * n[2];
        let expected = along(&hit.racket.v) + 0.78 * (along(&hit.racket.v) - along(&hit.v_in));
        assert!((along(&hit.v_out) - expected).abs() < 1e-12);
        assert!(hit.v_out[1] > 2.5, "{hit:?}");
        let landing = ep.landing().unwrap();
        assert!(landing[1] > racket0[1] + 0.5, "{landing:?}");
        assert!((landing[2] - (cfg.world.table.surface + cfg.world.radius)).abs() < 1e-9);
        let expected = table_tennis_reward(
            Task::Return,
            [landing[0], landing[1]],
            cfg.target,
            racket0,
            cfg.world.table.surface,
            0.0,
        );
        assert_eq!(out.reward, expected);
        // After the end nothing moves.
        let again = ep.step(&[1.0; 8]);
        assert_eq!((again.reward, again.done), (0.0, Some(End::Landed)));
    }

    /// 30 cm beside the racket: no hit; the episode ends when the ball has passed the
    /// robot, with minus the closest distance, about the 30 cm (the arm at rest barely
    /// moves).
    #[test]
    fn a_ball_beside_the_racket_passes_with_eq_4_3() {
        let cfg = EpisodeConfig::recorded(Task::Return);
        let racket0 = cfg.arm.racket(&arm().observe().q, &[0.0; 4]).p;
        let flight = flight_at(racket0, 0.3);
        let mut ep = Episode::with_flight(&cfg, arm(), &flight);
        let out = loop {
            let out = ep.step(&[0.0; 8]);
            if out.done.is_some() {
                break out;
            }
        };
        assert!(ep.hit().is_none());
        assert_eq!(out.done, Some(End::Passed));
        assert!((out.reward + 0.3).abs() < 0.03, "{}", out.reward);
    }

    /// Same seed, same episode: the flight drawn, every state and the reward, bit for bit;
    /// and the desired pressures move by at most the step bound.
    #[test]
    fn episodes_are_deterministic_and_actions_bounded() {
        let cfg = EpisodeConfig::recorded(Task::Smash);
        let racket0 = cfg.arm.racket(&arm().observe().q, &[0.0; 4]).p;
        let flights: Vec<RecordedFlight> = (0..5)
            .map(|i| flight_at(racket0, 0.05 * i as f64))
            .collect();
        let run = |seed: u64| {
            let mut rng = Rng::new(seed);
            let mut ep = Episode::new(&cfg, arm(), &flights, &mut rng);
            let mut trace = Vec::new();
            loop {
                let before = *ep.p_des();
                let action: [f64; 8] = std::array::from_fn(|_| 2.0 * rng.normal());
                let out = ep.step(&action);
                for m in 0..8 {
                    assert!((ep.p_des()[m] - before[m]).abs() <= cfg.max_pressure_step + 1e-12);
                }
                trace.extend(ep.state().map(f64::to_bits));
                trace.push(out.reward.to_bits());
                if out.done.is_some() {
                    break;
                }
            }
            trace
        };
        assert_eq!(run(7), run(7));
        assert_ne!(run(7), run(8));
    }

    /// `action_scale` is bar per unit of action: 0.1 at a scale of 0.5 moves a desired
    /// pressure by 0.05 bar, 1.0 by the clip's 0.3 (the pressures start mid-range).
    #[test]
    fn the_action_scale_is_bar_per_unit() {
        let mut cfg = EpisodeConfig::recorded(Task::Return);
        cfg.action_scale = 0.5;
        let racket0 = cfg.arm.racket(&arm().observe().q, &[0.0; 4]).p;
        let f = flight_at(racket0, 0.0);
        let mut ep = Episode::with_flight(&cfg, arm(), &f);
        let p0 = *ep.p_des();
        let mut a = [0.0; 8];
        a[0] = 0.1;
        a[1] = -1.0;
        ep.step(&a);
        assert!((ep.p_des()[0] - p0[0] - 0.05).abs() < 1e-12);
        assert!((ep.p_des()[1] - p0[1] + 0.3).abs() < 1e-12);
        assert_eq!(ep.p_des()[2], p0[2]);
    }
}
