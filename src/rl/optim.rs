//! What PPO's update needs around the gradient: Adam as TensorFlow's `AdamOptimizer` (the
//! ppo2 of OpenAI baselines runs on it), clipping by the global norm
//! (`tf.clip_by_global_norm`), and the running mean and variance that normalise the
//! observations (baselines' `RunningMeanStd` / `VecNormalize`).

use super::net::Real;

/// Adam with TensorFlow's update: `m = b1 m + (1 - b1) g`, `v = b2 v + (1 - b2) g^2`,
/// `theta -= lr sqrt(1 - b2^t) / (1 - b1^t) m / (sqrt(v) + eps)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Adam {
    pub beta1: f64,
    pub beta2: f64,
    pub eps: f64,
    pub t: u64,
    pub m: Vec<f64>,
    pub v: Vec<f64>,
}

impl Adam {
    /// For `n` parameters, ppo2's settings: b1 0.9, b2 0.999 and `eps`.
    pub fn new(n: usize, eps: f64) -> Adam {
        Adam {
            beta1: 0.9,
            beta2: 0.999,
            eps,
            t: 0,
            m: vec![0.0; n],
            v: vec![0.0; n],
        }
    }

    /// One step of length `lr` on `params` with `grad` (both as long as the moments).
    pub fn step<T: Real>(&mut self, params: &mut [T], grad: &[T], lr: f64) {
        self.step_parts(&mut [params], &[grad], lr);
    }

    /// One step on parameters kept in parts (the moments run over the parts in order).
    pub fn step_parts<T: Real>(&mut self, params: &mut [&mut [T]], grad: &[&[T]], lr: f64) {
        let total: usize = params.iter().map(|p| p.len()).sum();
        assert!(total == self.m.len() && params.len() == grad.len());
        self.t += 1;
        let t = self.t as i32;
        let lr_t = lr * (1.0 - self.beta2.powi(t)).sqrt() / (1.0 - self.beta1.powi(t));
        let mut i = 0;
        for (p, g) in params.iter_mut().zip(grad) {
            assert_eq!(p.len(), g.len());
            for (p, g) in p.iter_mut().zip(g.iter()) {
                let g = g.f64();
                self.m[i] = self.beta1 * self.m[i] + (1.0 - self.beta1) * g;
                self.v[i] = self.beta2 * self.v[i] + (1.0 - self.beta2) * g * g;
                let step = lr_t * self.m[i] / (self.v[i].sqrt() + self.eps);
                *p = T::of(p.f64() - step);
                i += 1;
            }
        }
    }
}

/// Scales `grad` so that its Euclidean norm is at most `max_norm`; the norm before.
pub fn clip_global_norm<T: Real>(grad: &mut [T], max_norm: f64) -> f64 {
    let norm = grad.iter().map(|g| g.f64() * g.f64()).sum::<f64>().sqrt();
    if norm > max_norm {
        let s = T::of(max_norm / norm);
        grad.iter_mut().for_each(|g| *g *= s);
    }
    norm
}

/// A running mean and (population) variance per dimension, updated batch by batch with the
/// parallel formula of Chan, Golub and LeVeque; the count starts at 1e-4 as baselines'.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunningMeanStd {
    pub mean: Vec<f64>,
    pub var: Vec<f64>,
    pub count: f64,
}

impl RunningMeanStd {
    pub fn new(dim: usize) -> RunningMeanStd {
        RunningMeanStd {
            mean: vec![0.0; dim],
            var: vec![1.0; dim],
            count: 1e-4,
        }
    }

    /// Adds a batch of rows (row-major, `rows.len() / dim` of them).
    pub fn update(&mut self, rows: &[f64]) {
        let d = self.mean.len();
        let n = rows.len() / d;
        if n == 0 {
            return;
        }
        let nb = n as f64;
        for j in 0..d {
            let col = rows.iter().skip(j).step_by(d);
            let bm = col.clone().sum::<f64>() / nb;
            let bv = col.map(|x| (x - bm).powi(2)).sum::<f64>() / nb;
            let delta = bm - self.mean[j];
            let tot = self.count + nb;
            let m2 = self.var[j] * self.count + bv * nb + delta * delta * self.count * nb / tot;
            self.mean[j] += delta * nb / tot;
            self.var[j] = m2 / tot;
        }
        self.count += nb;
    }

    /// `clip((x - mean) / sqrt(var + 1e-8), -10, 10)`, as baselines' `VecNormalize`.
    pub fn normalize(&self, x: &[f64], out: &mut [f64]) {
        for (j, (o, v)) in out.iter_mut().zip(x).enumerate() {
            let d = self.mean.len();
            let k = j % d;
            *o = ((v - self.mean[k]) / (self.var[k] + 1e-8).sqrt()).clamp(-10.0, 10.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two Adam steps by hand: g = 0.5 then -1 with lr 0.1, eps 1e-5.
    #[test]
    fn adam_by_hand() {
        let mut a = Adam::new(1, 1e-5);
        let mut p = [1.0f64];
        a.step(&mut p, &[0.5], 0.1);
        // m = 0.05, v = 0.00025, lr_t = 0.1 sqrt(0.001) / 0.1.
        let want1 = 1.0 - 0.1 * 0.001f64.sqrt() / 0.1 * 0.05 / (0.00025f64.sqrt() + 1e-5);
        assert!((p[0] - want1).abs() < 1e-15, "{} vs {want1}", p[0]);
        a.step(&mut p, &[-1.0], 0.1);
        let (m, v) = (0.9 * 0.05 - 0.1, 0.999 * 0.00025 + 0.001);
        let lr_t = 0.1 * (1.0 - 0.999f64.powi(2)).sqrt() / (1.0 - 0.9f64.powi(2));
        let want2 = want1 - lr_t * m / (f64::sqrt(v) + 1e-5);
        assert!((p[0] - want2).abs() < 1e-15);
    }

    #[test]
    fn clipping_scales_to_the_norm_and_leaves_small_gradients() {
        let mut g = [3.0f32, 4.0];
        assert_eq!(clip_global_norm(&mut g, 1.0), 5.0);
        assert!((g[0] - 0.6).abs() < 1e-7 && (g[1] - 0.8).abs() < 1e-7);
        let mut h = [0.1f64, 0.2];
        clip_global_norm(&mut h, 1.0);
        assert_eq!(h, [0.1, 0.2]);
    }

    /// Batches in turn give the mean and variance of all rows at once (within the 1e-4
    /// prior count's pull).
    #[test]
    fn running_statistics_match_the_whole_sample() {
        let mut rng = crate::rng::Rng::new(4);
        let rows: Vec<f64> = (0..300)
            .map(|i| (i % 3) as f64 + 2.0 * rng.normal())
            .collect();
        let mut r = RunningMeanStd::new(3);
        for chunk in rows.chunks(30) {
            r.update(chunk);
        }
        for j in 0..3 {
            let col: Vec<f64> = rows.iter().skip(j).step_by(3).copied().collect();
            let m = col.iter().sum::<f64>() / 100.0;
            let v = col.iter().map(|x| (x - m).powi(2)).sum::<f64>() / 100.0;
            assert!((r.mean[j] - m).abs() < 1e-5 && (r.var[j] - v).abs() < 1e-5);
        }
        let mut out = [0.0; 3];
        r.normalize(&[r.mean[0], 1e9, r.mean[2] - r.var[2].sqrt()], &mut out);
        assert!(out[0].abs() < 1e-12 && out[1] == 10.0 && (out[2] + 1.0).abs() < 1e-6);
    }
}
