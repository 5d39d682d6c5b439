//! The PPO loop of baselines' ppo2 over any [`Env`]: roll out `nsteps` with the stochastic
//! policy, estimate advantages (GAE), then `noptepochs` passes over shuffled minibatches,
//! each a clipped gradient step of Adam with a learning rate falling linearly to zero over
//! the run. Observations are normalised by running statistics updated as they arrive
//! (`VecNormalize`), which belong to the policy.
//!
//! One difference from ppo2, for runs that resume exactly: each update draws from a random
//! stream of its own (`Rng::stream(seed, update)`) and starts its rollout with a new
//! episode, so that the learner between updates is all the state there is (no environment
//! in mid-episode to save). The episode in progress at a rollout's end is cut there and
//! bootstrapped with the value, as ppo2 does for the one it carries over.

use faer::Par;

use super::net::Real;
use super::optim::{clip_global_norm, Adam, RunningMeanStd};
use super::ppo::{gae, ActorCritic, LossCoefficients, LossParts, Minibatch};
use crate::rng::Rng;

/// What one step of an environment returns.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    pub obs: Vec<f64>,
    pub reward: f64,
    /// The episode ended with this step (the next observation is a reset's).
    pub done: bool,
    /// It ended by a time limit, not by the task (gymnasium's `truncated`): `obs` is where
    /// it would have gone on.
    pub truncated: bool,
    /// At the end of an episode of a task with one, whether it succeeded (the ball was hit).
    pub success: Option<bool>,
}

/// An environment PPO learns in: continuous observations and actions.
pub trait Env {
    fn obs_dim(&self) -> usize;
    fn act_dim(&self) -> usize;
    /// A new episode's first observation.
    fn reset(&mut self, rng: &mut Rng) -> Vec<f64>;
    /// One step with `action` (as the policy sampled it: the environment bounds it).
    fn step(&mut self, action: &[f64], rng: &mut Rng) -> Step;
}

/// The settings of a run, by default the thesis's Table 4.1.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PpoConfig {
    pub hidden: Vec<usize>,
    pub nsteps: usize,
    pub nminibatches: usize,
    pub noptepochs: usize,
    pub cliprange: f64,
    pub vf_coef: f64,
    pub ent_coef: f64,
    pub gamma: f64,
    pub lam: f64,
    pub lr: f64,
    pub max_grad_norm: f64,
    pub adam_eps: f64,
    pub normalize_obs: bool,
    /// Clip the value around the old one as ppo2 does (stable-baselines3 by default does
    /// not).
    #[serde(default = "yes")]
    pub clip_value: bool,
    /// The learning rate falls linearly to 0 over the run (ppo2's `lambda f: lr * f`); else it
    /// stays (stable-baselines3's default).
    #[serde(default = "yes")]
    pub lr_decay: bool,
    /// An episode cut by a time limit gets `gamma V(s_T)` added to its last reward
    /// (stable-baselines3's handling of `truncated`); ppo2 treats it as an end.
    #[serde(default)]
    pub bootstrap_truncated: bool,
}

fn yes() -> bool {
    true
}

impl Default for PpoConfig {
    /// Table 4.1.
    fn default() -> PpoConfig {
        PpoConfig {
            hidden: vec![512],
            nsteps: 4096,
            nminibatches: 8,
            noptepochs: 32,
            cliprange: 0.4,
            vf_coef: 0.66023,
            ent_coef: 0.001,
            gamma: 0.9999,
            lam: 0.98438,
            lr: 1e-3,
            max_grad_norm: 0.05,
            adam_eps: 1e-5,
            normalize_obs: true,
            clip_value: true,
            lr_decay: true,
            bootstrap_truncated: false,
        }
    }
}

impl PpoConfig {
    /// stable-baselines3 2.9's PPO defaults in ppo2's terms: separate 2 x 64 tanh networks,
    /// 2048 steps, minibatches of 64 (32), 10 epochs, clip 0.2 for the ratio only, its value
    /// loss `0.5 MSE` (ppo2's is `0.5 MSE` times vf_coef: 1), no entropy bonus, gamma 0.99,
    /// lambda 0.95, a constant 3e-4, gradients clipped at 0.5, no observation
    /// normalisation, time limits bootstrapped.
    pub fn sb3() -> PpoConfig {
        PpoConfig {
            hidden: vec![64, 64],
            nsteps: 2048,
            nminibatches: 32,
            noptepochs: 10,
            cliprange: 0.2,
            vf_coef: 1.0,
            ent_coef: 0.0,
            gamma: 0.99,
            lam: 0.95,
            lr: 3e-4,
            max_grad_norm: 0.5,
            adam_eps: 1e-5,
            normalize_obs: false,
            clip_value: false,
            lr_decay: false,
            bootstrap_truncated: true,
        }
    }
}

/// What one update did.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct UpdateLog {
    pub update: usize,
    pub steps: usize,
    pub lr: f64,
    /// Episodes that ended during the rollout, their rewards' mean and spread (NaN without),
    /// and the fraction that succeeded (NaN for a task without success).
    pub episodes: usize,
    pub episode_reward_mean: f64,
    pub episode_reward_std: f64,
    pub success_rate: f64,
    /// The losses averaged over the update's minibatches.
    pub loss: LossParts,
    /// `1 - Var(returns - values) / Var(returns)` of the rollout.
    pub explained_variance: f64,
}

/// A learner: the networks, their optimiser, the observation statistics and the rollout's
/// state, resumable between updates.
pub struct Ppo<T> {
    pub cfg: PpoConfig,
    pub ac: ActorCritic<T>,
    pub adam: Adam,
    pub obs_rms: RunningMeanStd,
    pub updates: usize,
    pub total_updates: usize,
    pub seed: u64,
    pub par: Par,
}

impl<T: Real> Ppo<T> {
    /// A learner for `env` that will run `total_updates` updates, seeded.
    pub fn new<E: Env>(env: &E, cfg: PpoConfig, total_updates: usize, seed: u64) -> Ppo<T> {
        let mut init = Rng::stream(seed, 0);
        let ac = ActorCritic::new(env.obs_dim(), env.act_dim(), &cfg.hidden, &mut init);
        Ppo {
            adam: Adam::new(ac.n_params(), cfg.adam_eps),
            obs_rms: RunningMeanStd::new(env.obs_dim()),
            cfg,
            ac,
            updates: 0,
            total_updates,
            seed,
            par: Par::Seq,
        }
    }

    /// The observation as the networks see it.
    pub fn normalized(&self, obs: &[f64]) -> Vec<T> {
        if !self.cfg.normalize_obs {
            return obs.iter().map(|&x| T::of(x)).collect();
        }
        let mut out = vec![0.0; obs.len()];
        self.obs_rms.normalize(obs, &mut out);
        out.into_iter().map(T::of).collect()
    }

    /// The policy's mean action for an observation (deterministic evaluation).
    pub fn mean_action(&self, obs: &[f64]) -> Vec<f64> {
        let x = self.normalized(obs);
        let f = self.ac.pi.forward(&x, 1, Par::Seq);
        f.output().iter().map(|v| v.f64()).collect()
    }

    /// An action drawn from the policy's Gaussian (sampled evaluation): the mean plus
    /// `exp(log_std)` times a standard normal, entry by entry, as in the rollouts.
    pub fn sampled_action(&self, obs: &[f64], rng: &mut Rng) -> Vec<f64> {
        let mean = self.mean_action(obs);
        mean.iter()
            .zip(&self.ac.log_std)
            .map(|(m, ls)| m + ls.f64().exp() * rng.normal())
            .collect()
    }

    /// One update: a rollout of `nsteps` in `env`, then the optimisation epochs. A
    /// non-finite observation or reward from the environment, or a non-finite loss, stops it
    /// before anything of the learner has changed.
    pub fn update<E: Env>(&mut self, env: &mut E) -> Result<UpdateLog, TrainError> {
        let before = (self.obs_rms.clone(), self.ac.clone(), self.adam.clone());
        let out = self.try_update(env);
        if out.is_err() {
            (self.obs_rms, self.ac, self.adam) = before;
        }
        out
    }

    fn try_update<E: Env>(&mut self, env: &mut E) -> Result<UpdateLog, TrainError> {
        let update = self.updates + 1;
        let bad = |what: &'static str, step: usize| TrainError::NonFinite { update, step, what };
        let (od, ad, n) = (env.obs_dim(), env.act_dim(), self.cfg.nsteps);
        let frac = 1.0 - self.updates as f64 / self.total_updates.max(1) as f64;
        let lr = if self.cfg.lr_decay {
            self.cfg.lr * frac
        } else {
            self.cfg.lr
        };
        let mut rng = Rng::stream(self.seed, 1 + self.updates as u64);
        let mut current = env.reset(&mut rng);
        if current.iter().any(|x| !x.is_finite()) {
            return Err(bad("observation", 0));
        }
        if self.cfg.normalize_obs {
            self.obs_rms.update(&current);
        }
        let mut episode_reward = 0.0;
        let mut successes = (0usize, 0usize);
        let mut obs = Vec::with_capacity(n * od);
        let mut actions = Vec::with_capacity(n * ad);
        let mut neglogp = Vec::with_capacity(n);
        let mut values = Vec::with_capacity(n);
        let mut rewards = Vec::with_capacity(n);
        let mut dones = Vec::with_capacity(n);
        let mut finished = Vec::new();
        for k in 0..n {
            let x = self.normalized(&current);
            let mean = self.ac.pi.forward(&x, 1, Par::Seq).output().to_vec();
            let v = self.ac.vf.forward(&x, 1, Par::Seq).output()[0].f64();
            let a: Vec<T> = mean
                .iter()
                .zip(&self.ac.log_std)
                .map(|(m, ls)| T::of(m.f64() + ls.f64().exp() * rng.normal()))
                .collect();
            neglogp.push(T::of(self.ac.neglogp(&mean, &a)));
            let a64: Vec<f64> = a.iter().map(|v| v.f64()).collect();
            let step = env.step(&a64, &mut rng);
            if !step.reward.is_finite() {
                return Err(bad("reward", k));
            }
            if step.obs.iter().any(|x| !x.is_finite()) {
                return Err(bad("observation", k));
            }
            obs.extend_from_slice(&x);
            actions.extend_from_slice(&a);
            values.push(v);
            let mut r = step.reward;
            if step.done && step.truncated && self.cfg.bootstrap_truncated {
                let x_end = self.normalized(&step.obs);
                r += self.cfg.gamma * self.ac.vf.forward(&x_end, 1, Par::Seq).output()[0].f64();
            }
            rewards.push(r);
            dones.push(step.done);
            episode_reward += step.reward;
            if let Some(hit) = step.success {
                successes.0 += usize::from(hit);
                successes.1 += 1;
            }
            current = if step.done {
                finished.push(episode_reward);
                episode_reward = 0.0;
                env.reset(&mut rng)
            } else {
                step.obs
            };
            if self.cfg.normalize_obs {
                self.obs_rms.update(&current);
            }
        }
        let x = self.normalized(&current);
        let last_value = self.ac.vf.forward(&x, 1, Par::Seq).output()[0].f64();
        let (adv, returns) = gae(
            &rewards,
            &values,
            &dones,
            last_value,
            self.cfg.gamma,
            self.cfg.lam,
        );
        let explained_variance = {
            let var = |v: &[f64]| {
                let m = v.iter().sum::<f64>() / v.len() as f64;
                v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64
            };
            let resid: Vec<f64> = returns.iter().zip(&values).map(|(r, v)| r - v).collect();
            1.0 - var(&resid) / var(&returns)
        };

        let coef = LossCoefficients {
            clip: self.cfg.cliprange,
            vf_clip: if self.cfg.clip_value {
                self.cfg.cliprange
            } else {
                f64::INFINITY
            },
            vf_coef: self.cfg.vf_coef,
            ent_coef: self.cfg.ent_coef,
        };
        let mb = n / self.cfg.nminibatches.max(1);
        let mut idx: Vec<usize> = (0..n).collect();
        let mut sum = LossParts::default();
        let mut count = 0.0;
        let mut grad = vec![T::zero(); self.ac.n_params()];
        let (mut b_obs, mut b_act) = (Vec::new(), Vec::new());
        let (mut b_nlp, mut b_adv, mut b_ret, mut b_val) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for _ in 0..self.cfg.noptepochs {
            for i in (1..n).rev() {
                idx.swap(i, rng.below(i + 1));
            }
            for chunk in idx.chunks(mb.max(1)) {
                b_obs.clear();
                b_act.clear();
                b_nlp.clear();
                b_ret.clear();
                b_val.clear();
                for &i in chunk {
                    b_obs.extend_from_slice(&obs[i * od..(i + 1) * od]);
                    b_act.extend_from_slice(&actions[i * ad..(i + 1) * ad]);
                    b_nlp.push(neglogp[i]);
                    b_ret.push(T::of(returns[i]));
                    b_val.push(T::of(values[i]));
                }
                // Advantages normalised per minibatch (ppo2's train()).
                let a: Vec<f64> = chunk.iter().map(|&i| adv[i]).collect();
                let m = a.iter().sum::<f64>() / a.len() as f64;
                let sd = (a.iter().map(|x| (x - m).powi(2)).sum::<f64>() / a.len() as f64).sqrt();
                b_adv.clear();
                b_adv.extend(a.iter().map(|x| T::of((x - m) / (sd + 1e-8))));
                let batch = Minibatch {
                    obs: &b_obs,
                    actions: &b_act,
                    old_neglogp: &b_nlp,
                    adv: &b_adv,
                    returns: &b_ret,
                    old_values: &b_val,
                };
                grad.iter_mut().for_each(|g| *g = T::zero());
                let parts = self.ac.loss_and_grad(&batch, coef, &mut grad, self.par);
                if !parts.loss.is_finite() || grad.iter().any(|g| !g.f64().is_finite()) {
                    return Err(bad("loss", 0));
                }
                clip_global_norm(&mut grad, self.cfg.max_grad_norm);
                let [p_pi, p_vf, p_ls] = self.ac.parts_mut();
                let (g_pi, rest) = grad.split_at(p_pi.len());
                let (g_vf, g_ls) = rest.split_at(p_vf.len());
                self.adam
                    .step_parts(&mut [p_pi, p_vf, p_ls], &[g_pi, g_vf, g_ls], lr);
                for (s, v) in [
                    (&mut sum.loss, parts.loss),
                    (&mut sum.pg_loss, parts.pg_loss),
                    (&mut sum.vf_loss, parts.vf_loss),
                    (&mut sum.entropy, parts.entropy),
                    (&mut sum.approx_kl, parts.approx_kl),
                    (&mut sum.clip_frac, parts.clip_frac),
                ] {
                    *s += v;
                }
                count += 1.0;
            }
        }
        for v in [
            &mut sum.loss,
            &mut sum.pg_loss,
            &mut sum.vf_loss,
            &mut sum.entropy,
            &mut sum.approx_kl,
            &mut sum.clip_frac,
        ] {
            *v /= count;
        }
        self.updates += 1;
        let ne = finished.len();
        let mean = finished.iter().sum::<f64>() / ne as f64;
        let std = (finished.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / ne as f64).sqrt();
        Ok(UpdateLog {
            update: self.updates,
            steps: self.updates * n,
            lr,
            episodes: ne,
            episode_reward_mean: mean,
            episode_reward_std: std,
            success_rate: successes.0 as f64 / successes.1 as f64,
            loss: sum,
            explained_variance,
        })
    }
}

/// Why an update stopped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrainError {
    #[error("update {update}: a non-finite {what} (step {step} of the rollout); the learner is as it was before this update")]
    NonFinite {
        update: usize,
        step: usize,
        what: &'static str,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A one-step task: the observation is a target in [-1, 1], the reward minus the squared
    /// miss of the action. The best policy's mean is the target.
    struct Target {
        target: f64,
    }

    impl Env for Target {
        fn obs_dim(&self) -> usize {
            1
        }
        fn act_dim(&self) -> usize {
            1
        }
        fn reset(&mut self, rng: &mut Rng) -> Vec<f64> {
            self.target = 2.0 * rng.uniform() - 1.0;
            vec![self.target]
        }
        fn step(&mut self, action: &[f64], _: &mut Rng) -> Step {
            Step {
                obs: vec![self.target],
                reward: -(action[0] - self.target).powi(2),
                done: true,
                truncated: false,
                success: None,
            }
        }
    }

    /// An environment that turns its reward to NaN from the 300th step on.
    struct Breaks {
        inner: Target,
        steps: usize,
    }

    impl Env for Breaks {
        fn obs_dim(&self) -> usize {
            1
        }
        fn act_dim(&self) -> usize {
            1
        }
        fn reset(&mut self, rng: &mut Rng) -> Vec<f64> {
            self.inner.reset(rng)
        }
        fn step(&mut self, action: &[f64], rng: &mut Rng) -> Step {
            self.steps += 1;
            let mut s = self.inner.step(action, rng);
            if self.steps >= 300 {
                s.reward = f64::NAN;
            }
            s
        }
    }

    /// A non-finite reward stops the update that met it, names it, and leaves the learner
    /// as the update before left it.
    #[test]
    fn a_non_finite_reward_stops_the_update_and_keeps_the_learner() {
        let mut env = Breaks {
            inner: Target { target: 0.0 },
            steps: 0,
        };
        let mut ppo: Ppo<f64> = Ppo::new(&env, small(), 10, 3);
        ppo.update(&mut env).unwrap();
        let (ac, rms, t) = (ppo.ac.clone(), ppo.obs_rms.clone(), ppo.adam.t);
        let err = ppo.update(&mut env).unwrap_err();
        assert_eq!(
            err,
            TrainError::NonFinite {
                update: 2,
                step: 43,
                what: "reward"
            }
        );
        assert_eq!(
            (ppo.ac.clone(), ppo.obs_rms.clone(), ppo.adam.t, ppo.updates),
            (ac, rms, t, 1)
        );
    }

    fn small() -> PpoConfig {
        PpoConfig {
            hidden: vec![16],
            nsteps: 256,
            nminibatches: 4,
            noptepochs: 8,
            cliprange: 0.2,
            lr: 3e-3,
            max_grad_norm: 0.5,
            gamma: 0.99,
            lam: 0.95,
            ent_coef: 0.0,
            ..PpoConfig::default()
        }
    }

    /// PPO learns the one-step task: the episode reward rises from about -1.4 (a unit
    /// Gaussian around 0) to near the noise floor, the mean action follows the target and
    /// the standard deviation shrinks; the same seed gives the same run, bit for bit.
    #[test]
    fn ppo_learns_a_one_step_task_and_repeats_itself() {
        let run = |seed: u64| {
            let mut env = Target { target: 0.0 };
            let mut ppo: Ppo<f64> = Ppo::new(&env, small(), 40, seed);
            let logs: Vec<UpdateLog> = (0..40).map(|_| ppo.update(&mut env).unwrap()).collect();
            (ppo, logs)
        };
        let (ppo, logs) = run(1);
        let first = logs[0].episode_reward_mean;
        let last = logs.last().unwrap().episode_reward_mean;
        assert!(first < -0.8, "{first}");
        assert!(last > -0.15, "{first} -> {last}");
        for t in [-0.8, 0.0, 0.6] {
            let a = ppo.mean_action(&[t])[0];
            assert!((a - t).abs() < 0.2, "target {t}: {a}");
        }
        assert!(ppo.ac.log_std[0] < -0.5, "{:?}", ppo.ac.log_std);
        let (again, logs2) = run(1);
        assert_eq!(again.ac.pi.params, ppo.ac.pi.params);
        // NaN (no success rate here) is not equal to itself: compare the printed logs.
        assert!(
            format!("{logs2:?}") == format!("{logs:?}"),
            "the runs differ"
        );
    }
}
