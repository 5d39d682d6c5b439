//! PPO with the semantics of OpenAI baselines' ppo2 (Schulman et al. 2017; the thesis's
//! Table 4.1): a Gaussian policy whose mean is an MLP of the (normalised) observation and
//! whose log standard deviation is a free vector, a separate value MLP, generalised
//! advantage estimation, and the clipped surrogate with the clipped value loss and an
//! entropy bonus, `loss = pg_loss - ent_coef * entropy + vf_coef * vf_loss`, whose gradient
//! is computed here analytically (checked against finite differences in the tests).

use faer::Par;

use super::net::{Forward, Mlp, Real};
use crate::rng::Rng;

/// `0.5 ln(2 pi)`, and `0.5 ln(2 pi e)`: a unit Gaussian's log-density offset and entropy.
const HALF_LN_2PI: f64 = 0.918_938_533_204_672_7;
const HALF_LN_2PI_E: f64 = 1.418_938_533_204_672_7;

/// Generalised advantage estimation (Schulman et al. 2016), as ppo2's runner: with `done[t]`
/// the episode ending at step t, `delta_t = r_t + gamma V_{t+1} (1 - done_t) - V_t` and
/// `A_t = delta_t + gamma lambda (1 - done_t) A_{t+1}`; `V_{nsteps}` is `last_value`, the
/// value of the observation after the last step. The returns are `A + V`.
pub fn gae(
    rewards: &[f64],
    values: &[f64],
    done: &[bool],
    last_value: f64,
    gamma: f64,
    lambda: f64,
) -> (Vec<f64>, Vec<f64>) {
    let n = rewards.len();
    assert!(values.len() == n && done.len() == n);
    let mut adv = vec![0.0; n];
    let mut last = 0.0;
    for t in (0..n).rev() {
        let next_value = if t + 1 < n { values[t + 1] } else { last_value };
        let go_on = if done[t] { 0.0 } else { 1.0 };
        let delta = rewards[t] + gamma * next_value * go_on - values[t];
        last = delta + gamma * lambda * go_on * last;
        adv[t] = last;
    }
    let returns = adv.iter().zip(values).map(|(a, v)| a + v).collect();
    (adv, returns)
}

/// The policy and value networks, and the log standard deviations.
#[derive(Debug, Clone, PartialEq)]
pub struct ActorCritic<T> {
    pub pi: Mlp<T>,
    pub vf: Mlp<T>,
    pub log_std: Vec<T>,
}

/// One minibatch, row-major: observations (normalised), actions, and what the rollout
/// recorded of them.
pub struct Minibatch<'a, T> {
    pub obs: &'a [T],
    pub actions: &'a [T],
    /// `-log pi_old(a | s)`.
    pub old_neglogp: &'a [T],
    /// Advantages (normalised per minibatch by the caller, as ppo2).
    pub adv: &'a [T],
    pub returns: &'a [T],
    pub old_values: &'a [T],
}

/// The loss's parts over a minibatch (ppo2's logged `policy_loss`, `value_loss`,
/// `policy_entropy`, `approxkl`, `clipfrac`).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct LossParts {
    pub loss: f64,
    pub pg_loss: f64,
    pub vf_loss: f64,
    pub entropy: f64,
    /// `0.5 mean((neglogp - old_neglogp)^2)`.
    pub approx_kl: f64,
    /// The fraction of samples whose ratio is more than `clip` from 1.
    pub clip_frac: f64,
}

/// The coefficients of the loss.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LossCoefficients {
    /// The clip range of the ratio.
    pub clip: f64,
    /// The clip range of the value around the old one (ppo2: `clip`; infinite: no clipping).
    pub vf_clip: f64,
    pub vf_coef: f64,
    pub ent_coef: f64,
}

impl<T: Real> ActorCritic<T> {
    /// ppo2's networks for `obs` inputs and `act` actions: `hidden` tanh layers each,
    /// orthogonal weights with gain sqrt 2 in the hidden layers, 0.01 in the policy's head
    /// and 1 in the value's, zero biases, log standard deviations 0.
    pub fn new(obs: usize, act: usize, hidden: &[usize], rng: &mut Rng) -> ActorCritic<T> {
        let sizes = |out: usize| {
            let mut s = vec![obs];
            s.extend_from_slice(hidden);
            s.push(out);
            s
        };
        let gains = |head: f64| {
            let mut g = vec![std::f64::consts::SQRT_2; hidden.len()];
            g.push(head);
            g
        };
        ActorCritic {
            pi: Mlp::new(&sizes(act), &gains(0.01), rng),
            vf: Mlp::new(&sizes(1), &gains(1.0), rng),
            log_std: vec![T::zero(); act],
        }
    }

    pub fn n_params(&self) -> usize {
        self.pi.params.len() + self.vf.params.len() + self.log_std.len()
    }

    /// The parameters in the order of [`ActorCritic::loss_and_grad`]'s gradient.
    pub fn parts_mut(&mut self) -> [&mut [T]; 3] {
        [&mut self.pi.params, &mut self.vf.params, &mut self.log_std]
    }

    /// `-log pi(a | s)` of a diagonal Gaussian with means `mean` (one row).
    pub fn neglogp(&self, mean: &[T], action: &[T]) -> f64 {
        mean.iter()
            .zip(action)
            .zip(&self.log_std)
            .map(|((m, a), ls)| {
                let z = (a.f64() - m.f64()) / ls.f64().exp();
                0.5 * z * z + ls.f64() + HALF_LN_2PI
            })
            .sum()
    }

    /// The loss over a minibatch and its gradient, added to `grad` (`n_params` long: the
    /// policy's weights, the value's, the log standard deviations).
    pub fn loss_and_grad(
        &self,
        b: &Minibatch<T>,
        c: LossCoefficients,
        grad: &mut [T],
        par: Par,
    ) -> LossParts {
        let na = self.log_std.len();
        let n = b.adv.len();
        let nf = n as f64;
        // With threads, the two networks side by side, each on one: at these sizes that is
        // faster than splitting each product, and the bytes do not depend on the threads.
        let both = matches!(par, Par::Rayon(_));
        let (pi, vf): (Forward<T>, Forward<T>) = if both {
            rayon::join(
                || self.pi.forward(b.obs, n, Par::Seq),
                || self.vf.forward(b.obs, n, Par::Seq),
            )
        } else {
            (
                self.pi.forward(b.obs, n, Par::Seq),
                self.vf.forward(b.obs, n, Par::Seq),
            )
        };
        let mean = pi.output();
        let v = vf.output();
        let std: Vec<f64> = self.log_std.iter().map(|l| l.f64().exp()).collect();
        let mut d_mean = vec![T::zero(); n * na];
        let mut d_log_std = vec![0.0; na];
        let mut d_v = vec![T::zero(); n];
        let mut parts = LossParts::default();
        for i in 0..n {
            let m = &mean[i * na..(i + 1) * na];
            let a = &b.actions[i * na..(i + 1) * na];
            let neglogp = self.neglogp(m, a);
            let old = b.old_neglogp[i].f64();
            let ratio = (old - neglogp).exp();
            let adv = b.adv[i].f64();
            let (pg1, pg2) = (-adv * ratio, -adv * ratio.clamp(1.0 - c.clip, 1.0 + c.clip));
            parts.pg_loss += pg1.max(pg2) / nf;
            parts.approx_kl += 0.5 * (neglogp - old).powi(2) / nf;
            if (ratio - 1.0).abs() > c.clip {
                parts.clip_frac += 1.0 / nf;
            }
            // d pg / d logp: through the unclipped term when it is the larger (ties too, as
            // TensorFlow's maximum), else zero (the clipped ratio is constant there).
            let d_logp = if pg1 >= pg2 { -adv * ratio / nf } else { 0.0 };
            for j in 0..na {
                let z = (a[j].f64() - m[j].f64()) / std[j];
                // d logp / d mean_j = z / std_j; d logp / d log_std_j = z^2 - 1.
                d_mean[i * na + j] = T::of(d_logp * z / std[j]);
                d_log_std[j] += d_logp * (z * z - 1.0);
            }
            // The value, clipped around the old one.
            let (vi, old_v, ret) = (v[i].f64(), b.old_values[i].f64(), b.returns[i].f64());
            let vc = old_v + (vi - old_v).clamp(-c.vf_clip, c.vf_clip);
            let (l1, l2) = ((vi - ret).powi(2), (vc - ret).powi(2));
            parts.vf_loss += 0.5 * l1.max(l2) / nf;
            let dv = if l1 >= l2 {
                (vi - ret) / nf
            } else if (vi - old_v).abs() < c.vf_clip {
                (vc - ret) / nf
            } else {
                0.0
            };
            d_v[i] = T::of(c.vf_coef * dv);
        }
        parts.entropy = self
            .log_std
            .iter()
            .map(|l| l.f64() + HALF_LN_2PI_E)
            .sum::<f64>();
        parts.loss = parts.pg_loss - c.ent_coef * parts.entropy + c.vf_coef * parts.vf_loss;
        let (np, nv) = (self.pi.params.len(), self.vf.params.len());
        let (g_pi, rest) = grad.split_at_mut(np);
        let (g_vf, g_ls) = rest.split_at_mut(nv);
        if both {
            rayon::join(
                || self.pi.backward(&pi, &d_mean, g_pi, Par::Seq),
                || self.vf.backward(&vf, &d_v, g_vf, Par::Seq),
            );
        } else {
            self.pi.backward(&pi, &d_mean, g_pi, Par::Seq);
            self.vf.backward(&vf, &d_v, g_vf, Par::Seq);
        }
        for j in 0..na {
            g_ls[j] += T::of(d_log_std[j] - c.ent_coef);
        }
        parts
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Three steps, an episode ending after the second: by hand with gamma 0.9, lambda 0.8.
    #[test]
    fn gae_by_hand() {
        let (r, v) = ([1.0, 0.0, 2.0], [0.5, 0.4, 0.3]);
        let done = [false, true, false];
        let (adv, ret) = gae(&r, &v, &done, 0.7, 0.9, 0.8);
        let d2 = 2.0 + 0.9 * 0.7 - 0.3;
        let d1 = 0.0 - 0.4; // the episode ends: no bootstrap
        let d0 = 1.0 + 0.9 * 0.4 - 0.5;
        let a2 = d2;
        let a1 = d1;
        let a0 = d0 + 0.9 * 0.8 * a1;
        for (got, want) in adv.iter().zip([a0, a1, a2]) {
            assert!((got - want).abs() < 1e-15, "{adv:?}");
        }
        assert!((ret[0] - (a0 + 0.5)).abs() < 1e-15);
    }

    fn setup(seed: u64) -> (ActorCritic<f64>, Vec<Vec<f64>>) {
        let mut rng = Rng::new(seed);
        let mut ac: ActorCritic<f64> = ActorCritic::new(3, 2, &[5], &mut rng);
        // Heads away from their small initial scale, so that ratios move.
        for p in ac.pi.params.iter_mut().chain(ac.vf.params.iter_mut()) {
            *p += 0.3 * rng.normal();
        }
        ac.log_std = vec![-0.3, 0.2];
        let n = 16;
        let obs: Vec<f64> = (0..n * 3).map(|_| rng.normal()).collect();
        let actions: Vec<f64> = (0..n * 2).map(|_| rng.normal()).collect();
        let fwd = ac.pi.forward(&obs, n, Par::Seq);
        // Old log-probabilities near the current ones, some far enough to be clipped.
        let old_neglogp: Vec<f64> = (0..n)
            .map(|i| {
                ac.neglogp(&fwd.output()[i * 2..i * 2 + 2], &actions[i * 2..i * 2 + 2])
                    + 0.3 * rng.normal()
            })
            .collect();
        let adv: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
        let returns: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
        let v = ac.vf.forward(&obs, n, Par::Seq).output().to_vec();
        let old_values: Vec<f64> = v.iter().map(|x| x + 0.4 * rng.normal()).collect();
        (
            ac,
            vec![obs, actions, old_neglogp, adv, returns, old_values],
        )
    }

    fn batch(d: &[Vec<f64>]) -> Minibatch<'_, f64> {
        Minibatch {
            obs: &d[0],
            actions: &d[1],
            old_neglogp: &d[2],
            adv: &d[3],
            returns: &d[4],
            old_values: &d[5],
        }
    }

    /// The analytic gradient of the whole loss against central differences, every
    /// parameter, with clipped and unclipped ratios and values in the batch.
    #[test]
    fn the_loss_gradient_matches_finite_differences() {
        let (ac, d) = setup(5);
        let c = LossCoefficients {
            clip: 0.2,
            vf_clip: 0.2,
            vf_coef: 0.66,
            ent_coef: 0.01,
        };
        let mut grad = vec![0.0; ac.n_params()];
        let parts = ac.loss_and_grad(&batch(&d), c, &mut grad, Par::Seq);
        assert!(parts.clip_frac > 0.1 && parts.clip_frac < 0.9, "{parts:?}");
        let loss = |ac: &ActorCritic<f64>| {
            let mut g = vec![0.0; ac.n_params()];
            ac.loss_and_grad(&batch(&d), c, &mut g, Par::Seq).loss
        };
        let mut k = 0;
        for part in 0..3 {
            let len = [ac.pi.params.len(), ac.vf.params.len(), 2][part];
            for i in 0..len {
                let h = 1e-6;
                let (mut up, mut down) = (ac.clone(), ac.clone());
                up.parts_mut()[part][i] += h;
                down.parts_mut()[part][i] -= h;
                let fd = (loss(&up) - loss(&down)) / (2.0 * h);
                assert!(
                    (fd - grad[k]).abs() < 1e-6 * (1.0 + fd.abs()),
                    "part {part} param {i}: {fd} vs {}",
                    grad[k]
                );
                k += 1;
            }
        }
    }

    /// One sample by hand: the ratio, the clipped surrogate, the value loss and the
    /// entropy of a unit Gaussian in one dimension.
    #[test]
    fn one_sample_by_hand() {
        let ac = ActorCritic {
            pi: Mlp {
                sizes: vec![1, 1],
                params: vec![0.0, 0.5], // mean 0.5 whatever the input
            },
            vf: Mlp {
                sizes: vec![1, 1],
                params: vec![0.0, 2.0], // value 2
            },
            log_std: vec![0.0f64],
        };
        let neglogp = 0.5 * 0.25 + HALF_LN_2PI; // action 1, mean 0.5, std 1
        let old = neglogp + 0.5; // ratio e^0.5 = 1.65: clipped at 1.2 for A > 0
        let (obs, act, oldn, adv, ret, oldv) = ([0.0], [1.0], [old], [2.0], [1.0], [1.5]);
        let b = Minibatch {
            obs: &obs,
            actions: &act,
            old_neglogp: &oldn,
            adv: &adv,
            returns: &ret,
            old_values: &oldv,
        };
        let c = LossCoefficients {
            clip: 0.2,
            vf_clip: 0.2,
            vf_coef: 0.5,
            ent_coef: 0.0,
        };
        let mut g = vec![0.0; ac.n_params()];
        let p = ac.loss_and_grad(&b, c, &mut g, Par::Seq);
        // pg: max(-2 * 1.65, -2 * 1.2) = -2.4; no gradient through the clipped ratio.
        assert!((p.pg_loss + 2.4).abs() < 1e-12 && g[1] == 0.0 && p.clip_frac == 1.0);
        // value 2, clipped to 1.7 around 1.5: max((2-1)^2, (1.7-1)^2) / 2 = 0.5.
        assert!((p.vf_loss - 0.5).abs() < 1e-12);
        assert!((p.entropy - HALF_LN_2PI_E).abs() < 1e-15);
        assert!((p.approx_kl - 0.125).abs() < 1e-12);

        // The value 2 against a return of 2.1 from an old value of 1: clipped to 1.2, the
        // loss is max(0.01, 0.81) / 2 = 0.405 with no gradient (the clipped term does not
        // move); unclipped (stable-baselines3), 0.005 with d/dv = 2 - 2.1 times vf_coef.
        let (ret, oldv) = ([2.1], [1.0]);
        let b = Minibatch {
            returns: &ret,
            old_values: &oldv,
            ..b
        };
        let mut g = vec![0.0; ac.n_params()];
        let p = ac.loss_and_grad(&b, c, &mut g, Par::Seq);
        assert!((p.vf_loss - 0.405).abs() < 1e-12, "{}", p.vf_loss);
        let bias_v = ac.pi.params.len() + 1;
        assert_eq!(g[bias_v], 0.0);
        let free = LossCoefficients {
            vf_clip: f64::INFINITY,
            ..c
        };
        let mut g = vec![0.0; ac.n_params()];
        let p = ac.loss_and_grad(&b, free, &mut g, Par::Seq);
        assert!((p.vf_loss - 0.005).abs() < 1e-12, "{}", p.vf_loss);
        assert!(
            (g[bias_v] - 0.5 * (2.0 - 2.1)).abs() < 1e-12,
            "{}",
            g[bias_v]
        );
    }
}
