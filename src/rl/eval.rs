//! A policy judged on the table-tennis task of thesis 4.3 (Table 4.2, Figs. 4.6 and 4.7):
//! episodes over a ball set with the policy's mean action (deterministic) or actions drawn
//! from its Gaussian (sampled), each episode's hit, landing and the ball's largest speed
//! after the hit (as Fig. 4.6 counts it), and the rates over them with their Wilson intervals.
//!
//! Episode `i` replays flight `i mod n` of the set (every flight equally often, in order)
//! against a fresh simulated arm whose noise, like the sampled actions, comes from the
//! stream `(seed, i)`: the same seed gives the same episodes, and episode `i` does not depend
//! on how many come after it.

use super::train::Ppo;
use crate::plant::{PlantConfig, SimArm};
use crate::rng::Rng;
use crate::world::ball::Table;
use crate::world::episode::{End, Episode, EpisodeConfig, Hit, ACTION_DIM, STATE_DIM};
use crate::world::flights::RecordedFlight;
use crate::world::trace::Trace;

/// How the policy acts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Actions {
    /// The Gaussian's mean: the deterministic policy.
    Mean,
    /// Drawn from the Gaussian, as in training.
    Sampled,
}

/// One episode's result.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeResult {
    /// The flight's index in the set.
    pub flight: usize,
    pub end: End,
    /// Eq. 4.2.
    pub reward: f64,
    pub steps: usize,
    pub hit: Option<Hit>,
    /// Where the ball reached the table's plane after the hit (or where the net or the floor
    /// stopped it).
    pub landing: Option<[f64; 3]>,
    /// The ball reached the table's plane on the opponent's half (not stopped by the net).
    pub returned: bool,
    /// The ball's largest speed after the hit (m/s; Fig. 4.6 and the smash's bonus).
    pub speed_after: Option<f64>,
}

impl EpisodeResult {
    /// The landing's distance to b_des in the table's plane (m).
    pub fn miss(&self, target: [f64; 2]) -> Option<f64> {
        self.landing
            .map(|p| ((p[0] - target[0]).powi(2) + (p[1] - target[1]).powi(2)).sqrt())
    }
}

/// Whether a point of the table's plane is on the opponent's half: over the playing surface
/// beyond the net (the robot stands behind the end `y[0]`).
pub fn on_opponents_half(table: &Table, p: &[f64; 3]) -> bool {
    (table.x[0]..=table.x[1]).contains(&p[0]) && p[1] > table.net_y() && p[1] <= table.y[1]
}

/// Runs `episodes` episodes of `policy` on `flights` (not empty; see the module's doc),
/// each also recorded in `trace` when one is given.
#[allow(clippy::too_many_arguments)]
pub fn evaluate(
    policy: &Ppo<f32>,
    cfg: &EpisodeConfig,
    plant: &PlantConfig,
    flights: &[RecordedFlight],
    episodes: usize,
    actions: Actions,
    seed: u64,
    mut trace: Option<&mut Trace>,
) -> Vec<EpisodeResult> {
    assert!(!flights.is_empty(), "an evaluation needs a flight");
    (0..episodes)
        .map(|i| {
            let mut rng = Rng::stream(seed, i as u64);
            let flight = i % flights.len();
            let arm = SimArm::new(plant, rng.next_u64());
            let mut ep = Episode::with_flight(cfg, arm, &flights[flight]);
            let mut act = |s: &[f64; STATE_DIM]| -> [f64; ACTION_DIM] {
                let a = match actions {
                    Actions::Mean => policy.mean_action(s),
                    Actions::Sampled => policy.sampled_action(s, &mut rng),
                };
                std::array::from_fn(|k| a[k])
            };
            let out = match trace.as_deref_mut() {
                Some(t) => t.run(&mut ep, &mut act),
                None => loop {
                    let o = ep.step(&act(&ep.state()));
                    if o.done.is_some() {
                        break o;
                    }
                },
            };
            let landing = ep.landing();
            EpisodeResult {
                flight,
                end: out.done.expect("the episode ran to its end"),
                reward: out.reward,
                steps: ep.steps(),
                hit: ep.hit().copied(),
                landing,
                returned: !ep.stopped()
                    && landing.is_some_and(|p| on_opponents_half(&cfg.world.table, &p)),
                speed_after: ep.max_speed_after_hit(),
            }
        })
        .collect()
}

/// Mean, standard deviation (population), median and largest of some values.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Moments {
    pub mean: f64,
    pub std: f64,
    pub median: f64,
    pub max: f64,
}

impl Moments {
    /// `None` for no values.
    pub fn of(values: &[f64]) -> Option<Moments> {
        if values.is_empty() {
            return None;
        }
        // Not `stats::mean_std`, which gives constants a spread of 1 for standardising.
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let std = (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let n = v.len();
        let median = if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        };
        Some(Moments {
            mean,
            std,
            median,
            max: v[n - 1],
        })
    }
}

/// The rates and spreads over an evaluation's episodes.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Summary {
    pub episodes: usize,
    pub hits: usize,
    pub returns: usize,
    pub hit_rate: f64,
    /// The 95 % Wilson interval of the hit rate.
    pub hit_rate_ci: (f64, f64),
    /// The fraction of episodes whose ball landed on the opponent's half.
    pub return_rate: f64,
    pub return_rate_ci: (f64, f64),
    /// Eq. 4.2 over all episodes.
    pub reward: Option<Moments>,
    /// The ball's largest speed after the hit, over the hits (m/s).
    pub speed_after_hit: Option<Moments>,
    /// The landings' distance to b_des, over the returned balls (m).
    pub miss_returned: Option<Moments>,
    /// The returned balls' landing points: mean and standard deviation of x and of y (m).
    pub landing_mean: Option<[f64; 2]>,
    pub landing_std: Option<[f64; 2]>,
}

impl Summary {
    pub fn of(results: &[EpisodeResult], target: [f64; 2]) -> Summary {
        let n = results.len();
        let hits = results.iter().filter(|r| r.hit.is_some()).count();
        let returns = results.iter().filter(|r| r.returned).count();
        let rate = |k: usize| {
            if n == 0 {
                f64::NAN
            } else {
                k as f64 / n as f64
            }
        };
        let rewards: Vec<f64> = results.iter().map(|r| r.reward).collect();
        let speeds: Vec<f64> = results.iter().filter_map(|r| r.speed_after).collect();
        let returned: Vec<&EpisodeResult> = results.iter().filter(|r| r.returned).collect();
        let misses: Vec<f64> = returned.iter().filter_map(|r| r.miss(target)).collect();
        let axis = |k: usize| -> Option<(f64, f64)> {
            let v: Vec<f64> = returned
                .iter()
                .filter_map(|r| r.landing.map(|p| p[k]))
                .collect();
            Moments::of(&v).map(|m| (m.mean, m.std))
        };
        let (lx, ly) = (axis(0), axis(1));
        Summary {
            episodes: n,
            hits,
            returns,
            hit_rate: rate(hits),
            hit_rate_ci: crate::stats::wilson_interval(hits, n, 1.96),
            return_rate: rate(returns),
            return_rate_ci: crate::stats::wilson_interval(returns, n, 1.96),
            reward: Moments::of(&rewards),
            speed_after_hit: Moments::of(&speeds),
            miss_returned: Moments::of(&misses),
            landing_mean: lx.zip(ly).map(|(x, y)| [x.0, y.0]),
            landing_std: lx.zip(ly).map(|(x, y)| [x.1, y.1]),
        }
    }
}

/// Counts of `values` in the bins `[edges[k], edges[k + 1])`, the last bin closed; values
/// outside the edges are not counted.
pub fn histogram(values: &[f64], edges: &[f64]) -> Vec<usize> {
    let bins = edges.len().saturating_sub(1);
    let mut counts = vec![0; bins];
    for &v in values {
        if bins == 0 || !(v >= edges[0] && v <= edges[bins]) {
            continue;
        }
        let k = edges.partition_point(|&e| e <= v).saturating_sub(1);
        counts[k.min(bins - 1)] += 1;
    }
    counts
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rl::envs::TableTennis;
    use crate::rl::train::PpoConfig;
    use crate::world::episode::Task;

    fn norm(v: &[f64; 3]) -> f64 {
        (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
    }

    /// Bins by hand: edges 0, 1, 2, 3; 1.0 opens the second bin, 3.0 closes the last, -0.1
    /// and 3.1 fall outside.
    #[test]
    fn histogram_by_hand() {
        let v = [0.0, 0.5, 1.0, 1.5, 2.9, 3.0, -0.1, 3.1];
        assert_eq!(histogram(&v, &[0.0, 1.0, 2.0, 3.0]), vec![2, 2, 2]);
        assert_eq!(histogram(&v, &[0.0]), Vec::<usize>::new());
    }

    /// The opponent's half: beyond the net, over the surface; the net's line and the robot's
    /// half are not.
    #[test]
    fn the_opponents_half() {
        let t = Table::recorded();
        let at = |x: f64, y: f64| on_opponents_half(&t, &[x, y, t.surface]);
        assert!(at(0.8, 2.7) && at(t.x[0], t.y[1]));
        assert!(!at(0.8, t.net_y()) && !at(0.8, 1.0) && !at(0.0, 2.7) && !at(0.8, 3.2));
    }

    /// Two balls flown straight at the resting racket's centre and one that misses it by 1
    /// m: an untrained policy whose mean action is nothing (its head's weights set to 0)
    /// hits the first two, not the third; its results are what the episodes did; the summary
    /// counts them, and the same seed gives the same results.
    #[test]
    fn an_evaluation_reports_what_its_episodes_did() {
        let cfg = EpisodeConfig::recorded(Task::Return);
        let plant = PlantConfig::preset("ideal").unwrap();
        let flight = |dx, vz| crate::rl::envs::straight_at_the_racket(&cfg, &plant, dx, vz);
        let flights = vec![flight(0.0, 0.0), flight(0.0, 0.1), flight(1.0, 0.0)];
        let env = TableTennis::new(&cfg, plant.clone(), &flights);
        let pc = PpoConfig {
            hidden: vec![8],
            nsteps: 64,
            nminibatches: 2,
            ..PpoConfig::default()
        };
        let mut ppo: Ppo<f32> = Ppo::new(&env, pc, 1, 3);
        let n_head = 8 * 9;
        let len = ppo.ac.pi.params.len();
        ppo.ac.pi.params[len - n_head..].fill(0.0);
        let mut trace = Trace::new();
        let res = evaluate(
            &ppo,
            &cfg,
            &plant,
            &flights,
            6,
            Actions::Mean,
            5,
            Some(&mut trace),
        );
        assert_eq!(res.len(), 6);
        assert_eq!(
            res.iter().map(|r| r.flight).collect::<Vec<_>>(),
            [0, 1, 2, 0, 1, 2]
        );
        for r in &res {
            assert_eq!(r.hit.is_some(), r.flight != 2, "{r:?}");
            if let Some(h) = r.hit {
                // The largest speed after the hit is at least the speed just after it.
                assert!(r.speed_after.unwrap() >= norm(&h.v_out) - 1e-12);
                assert_eq!(r.end, End::Landed);
                assert!(r.landing.is_some());
            } else {
                assert_eq!(r.end, End::Passed);
                assert!(r.reward < -0.9 && r.reward > -1.1, "{}", r.reward);
            }
        }
        assert_eq!(
            trace.nrows(),
            res.iter().map(|r| r.steps + 1).sum::<usize>()
        );
        let s = Summary::of(&res, cfg.target);
        assert_eq!((s.episodes, s.hits), (6, 4));
        assert!((s.hit_rate - 4.0 / 6.0).abs() < 1e-15);
        assert_eq!(s.returns, res.iter().filter(|r| r.returned).count());
        assert_eq!(s.speed_after_hit.map(|m| m.max), {
            res.iter().filter_map(|r| r.speed_after).reduce(f64::max)
        });
        let again = evaluate(&ppo, &cfg, &plant, &flights, 6, Actions::Mean, 5, None);
        assert_eq!(again, res);
        // Sampled actions move the arm: the episodes differ from the mean policy's.
        let sampled = evaluate(&ppo, &cfg, &plant, &flights, 6, Actions::Sampled, 5, None);
        assert_ne!(sampled, res);
    }

    #[test]
    fn moments_by_hand() {
        let m = Moments::of(&[3.0, 1.0, 2.0, 10.0]).unwrap();
        assert_eq!((m.mean, m.median, m.max), (4.0, 2.5, 10.0));
        assert!((m.std - 3.5355339059327378).abs() < 1e-15);
        assert_eq!(Moments::of(&[]), None);
        let one = Moments::of(&[0.7]).unwrap();
        assert_eq!(
            (one.mean, one.std, one.median, one.max),
            (0.7, 0.0, 0.7, 0.7)
        );
    }
}
