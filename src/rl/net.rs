//! Multilayer perceptrons with tanh hidden layers and a linear output, their batched forward
//! pass and the backward pass of a loss's gradient to every weight, through faer's matrix
//! products; orthogonal initialisation as OpenAI baselines' `ortho_init` (a Haar-random
//! orthogonal matrix times a gain, zero biases). Generic over the float type: f32 for
//! training, f64 for the finite-difference checks of the gradients.

use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};

use crate::rng::Rng;

/// The float type of a network: f32 or f64.
pub trait Real:
    faer::traits::RealField + Copy + Send + Sync + std::ops::Neg<Output = Self> + 'static
{
    fn of(x: f64) -> Self;
    fn f64(self) -> f64;
    fn tanh(self) -> Self;
    fn exp(self) -> Self;
    fn ln(self) -> Self;
    fn sqrt(self) -> Self;
    /// tanh of every element, in place: the standard library's for f64, a vectorisable
    /// approximation for f32 ([`tanh_f32`]).
    fn tanh_all(xs: &mut [Self]);
}

/// tanh for f32 as `1 - 2 / (e^(2x) + 1)` with `e^y = 2^k e^r` (k the nearest integer to
/// `y / ln 2`, `|r| <= ln 2 / 2`, `e^r` by its Taylor polynomial to degree 7), `y` clamped
/// to +-40 (tanh is 1 in f32 beyond 9): within 2e-7 of tanh everywhere, branch-free, so
/// that a loop of it vectorises.
#[inline(always)]
pub fn tanh_f32(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const LN2: f32 = std::f32::consts::LN_2;
    // 1.5 * 2^23: adding and subtracting it rounds to the nearest integer.
    const ROUND: f32 = 12_582_912.0;
    let y = (2.0 * x).clamp(-40.0, 40.0);
    let shifted = y * LOG2E + ROUND;
    let k = shifted - ROUND;
    let r = y - k * LN2;
    let p = 1.0
        + r * (1.0
            + r * (0.5
                + r * (1.0 / 6.0
                    + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (1.0 / 720.0 + r / 5040.0))))));
    // 2^k from k's bits in the shifted sum (its last mantissa bits hold k + 2^22), with
    // integer operations only: `k as i32` is a saturating conversion that does not vectorise.
    let k_bits = shifted.to_bits().wrapping_sub(ROUND.to_bits());
    let two_k = f32::from_bits(k_bits.wrapping_add(127) << 23);
    1.0 - 2.0 / (p * two_k + 1.0)
}

macro_rules! real {
    ($t:ty, $tanh_all:expr) => {
        impl Real for $t {
            fn tanh_all(xs: &mut [Self]) {
                let f: fn(&mut [Self]) = $tanh_all;
                f(xs)
            }
            fn of(x: f64) -> Self {
                x as $t
            }
            fn f64(self) -> f64 {
                self as f64
            }
            fn tanh(self) -> Self {
                <$t>::tanh(self)
            }
            fn exp(self) -> Self {
                <$t>::exp(self)
            }
            fn ln(self) -> Self {
                <$t>::ln(self)
            }
            fn sqrt(self) -> Self {
                <$t>::sqrt(self)
            }
        }
    };
}
real!(f32, |xs| xs.iter_mut().for_each(|x| *x = tanh_f32(*x)));
real!(f64, |xs| xs.iter_mut().for_each(|x| *x = x.tanh()));

/// A perceptron: `sizes[0]` inputs, tanh layers of `sizes[1..n-1]`, a linear output of
/// `sizes[n-1]`. The parameters are one flat vector, layer by layer: the weights (outputs x
/// inputs, row-major), then the biases.
#[derive(Debug, Clone, PartialEq)]
pub struct Mlp<T> {
    pub sizes: Vec<usize>,
    pub params: Vec<T>,
}

/// The activations of a batch's forward pass, kept for the backward pass.
#[derive(Debug, Clone)]
pub struct Forward<T> {
    n: usize,
    /// `acts[0]` the input, `acts[l]` layer l's output (tanh, the last one linear).
    acts: Vec<Vec<T>>,
}

impl<T: Real> Forward<T> {
    /// The network's outputs, row-major (batch x outputs).
    pub fn output(&self) -> &[T] {
        self.acts.last().expect("at least the input")
    }
    pub fn rows(&self) -> usize {
        self.n
    }
}

/// A Haar-random orthogonal `rows x cols` matrix (orthonormal columns if rows >= cols, else
/// rows) times `gain`, row-major: the Q of a Gaussian matrix's QR with the signs of R's
/// diagonal taken out (Mezzadri 2007).
pub fn orthogonal(rows: usize, cols: usize, gain: f64, rng: &mut Rng) -> Vec<f64> {
    let (r, c) = (rows.max(cols), rows.min(cols));
    let a = faer::Mat::<f64>::from_fn(r, c, |_, _| rng.normal());
    let qr = a.qr();
    let q = qr.compute_thin_Q();
    let rr = qr.thin_R();
    let sign: Vec<f64> = (0..c)
        .map(|j| if rr[(j, j)] < 0.0 { -1.0 } else { 1.0 })
        .collect();
    (0..rows * cols)
        .map(|k| {
            let (i, j) = (k / cols, k % cols);
            // Tall: Q itself; wide: its transpose.
            let (a, b) = if rows >= cols { (i, j) } else { (j, i) };
            gain * q[(a, b)] * sign[b]
        })
        .collect()
}

impl<T: Real> Mlp<T> {
    /// Orthogonally initialised weights with `gains[l]` for layer l, zero biases.
    pub fn new(sizes: &[usize], gains: &[f64], rng: &mut Rng) -> Mlp<T> {
        assert!(sizes.len() >= 2 && gains.len() == sizes.len() - 1);
        let mut params = Vec::new();
        for l in 0..sizes.len() - 1 {
            let (i, o) = (sizes[l], sizes[l + 1]);
            params.extend(orthogonal(o, i, gains[l], rng).into_iter().map(T::of));
            params.extend(std::iter::repeat_n(T::zero(), o));
        }
        Mlp {
            sizes: sizes.to_vec(),
            params,
        }
    }

    pub fn inputs(&self) -> usize {
        self.sizes[0]
    }
    pub fn outputs(&self) -> usize {
        *self.sizes.last().expect("two sizes")
    }

    /// Where layer l's weights and biases start in `params`.
    fn offsets(&self, l: usize) -> (usize, usize) {
        let mut at = 0;
        for k in 0..l {
            at += self.sizes[k + 1] * (self.sizes[k] + 1);
        }
        (at, at + self.sizes[l + 1] * self.sizes[l])
    }

    /// The forward pass of `n` inputs (row-major, n x inputs).
    pub fn forward(&self, x: &[T], n: usize, par: Par) -> Forward<T> {
        assert_eq!(x.len(), n * self.inputs());
        let layers = self.sizes.len() - 1;
        let mut acts = vec![x.to_vec()];
        for l in 0..layers {
            let (i, o) = (self.sizes[l], self.sizes[l + 1]);
            let (w, b) = self.offsets(l);
            let wm = MatRef::from_row_major_slice(&self.params[w..b], o, i);
            let mut z = vec![T::zero(); n * o];
            {
                let a = MatRef::from_row_major_slice(&acts[l], n, i);
                let zm = MatMut::from_row_major_slice_mut(&mut z, n, o);
                matmul(zm, Accum::Replace, a, wm.transpose(), T::one(), par);
            }
            crate::par::clear_upper_simd_state();
            let bias = &self.params[b..b + o];
            for row in z.chunks_exact_mut(o) {
                for (v, bb) in row.iter_mut().zip(bias) {
                    *v += *bb;
                }
            }
            if l + 1 < layers {
                T::tanh_all(&mut z);
            }
            acts.push(z);
        }
        Forward { n, acts }
    }

    /// Adds to `grad` (as long as `params`) the gradient of a loss whose gradient with
    /// respect to the outputs of `fwd` is `d_out` (row-major, n x outputs).
    pub fn backward(&self, fwd: &Forward<T>, d_out: &[T], grad: &mut [T], par: Par) {
        let n = fwd.n;
        let layers = self.sizes.len() - 1;
        assert_eq!(d_out.len(), n * self.outputs());
        assert_eq!(grad.len(), self.params.len());
        let mut dz = d_out.to_vec();
        for l in (0..layers).rev() {
            let (i, o) = (self.sizes[l], self.sizes[l + 1]);
            let (w, b) = self.offsets(l);
            let a = &fwd.acts[l];
            {
                let (gw, gb) = grad[w..b + o].split_at_mut(b - w);
                let dzm = MatRef::from_row_major_slice(&dz, n, o);
                let am = MatRef::from_row_major_slice(a, n, i);
                let gwm = MatMut::from_row_major_slice_mut(gw, o, i);
                matmul(gwm, Accum::Add, dzm.transpose(), am, T::one(), par);
                crate::par::clear_upper_simd_state();
                for row in dz.chunks_exact(o) {
                    for (g, d) in gb.iter_mut().zip(row) {
                        *g += *d;
                    }
                }
            }
            if l == 0 {
                break;
            }
            let mut da = vec![T::zero(); n * i];
            {
                let dzm = MatRef::from_row_major_slice(&dz, n, o);
                let wm = MatRef::from_row_major_slice(&self.params[w..b], o, i);
                let dam = MatMut::from_row_major_slice_mut(&mut da, n, i);
                matmul(dam, Accum::Replace, dzm, wm, T::one(), par);
            }
            crate::par::clear_upper_simd_state();
            // Through tanh: d tanh = 1 - tanh^2.
            for (d, &y) in da.iter_mut().zip(a) {
                *d *= T::one() - y * y;
            }
            dz = da;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Orthogonal: the rows (wide) or columns (tall) are orthonormal times the gain.
    #[test]
    fn orthogonal_matrices_have_orthonormal_rows_or_columns() {
        let mut rng = Rng::new(1);
        for (r, c) in [(5, 3), (3, 5), (4, 4)] {
            let w = orthogonal(r, c, 2.0, &mut rng);
            let k = r.min(c);
            for a in 0..k {
                for b in 0..k {
                    let dot: f64 = if r >= c {
                        (0..r).map(|i| w[i * c + a] * w[i * c + b]).sum()
                    } else {
                        (0..c).map(|j| w[a * c + j] * w[b * c + j]).sum()
                    };
                    let want = if a == b { 4.0 } else { 0.0 };
                    assert!((dot - want).abs() < 1e-12, "{r}x{c} ({a},{b}): {dot}");
                }
            }
        }
    }

    /// The backward pass against central differences of `L = sum c * y` for a 3-4-5-2 net
    /// on a batch of 6, every parameter.
    #[test]
    fn backward_matches_finite_differences() {
        let mut rng = Rng::new(3);
        let mut net: Mlp<f64> = Mlp::new(&[3, 4, 5, 2], &[1.4, 1.4, 0.5], &mut rng);
        for p in net.params.iter_mut() {
            *p += 0.1 * rng.normal(); // non-zero biases too
        }
        let n = 6;
        let x: Vec<f64> = (0..n * 3).map(|_| rng.normal()).collect();
        let c: Vec<f64> = (0..n * 2).map(|_| rng.normal()).collect();
        let loss = |net: &Mlp<f64>| -> f64 {
            let f = net.forward(&x, n, Par::Seq);
            f.output().iter().zip(&c).map(|(y, c)| y * c).sum()
        };
        let fwd = net.forward(&x, n, Par::Seq);
        let mut grad = vec![0.0; net.params.len()];
        net.backward(&fwd, &c, &mut grad, Par::Seq);
        for k in 0..net.params.len() {
            let h = 1e-6;
            let mut up = net.clone();
            up.params[k] += h;
            let mut down = net.clone();
            down.params[k] -= h;
            let fd = (loss(&up) - loss(&down)) / (2.0 * h);
            assert!(
                (fd - grad[k]).abs() < 1e-7 * (1.0 + fd.abs()),
                "param {k}: {fd} vs {}",
                grad[k]
            );
        }
        // Accumulates: a second backward pass doubles it.
        let once = grad.clone();
        net.backward(&fwd, &c, &mut grad, Par::Seq);
        assert!(grad
            .iter()
            .zip(&once)
            .all(|(g, o)| (g - 2.0 * o).abs() < 1e-12));
    }

    /// The f32 tanh is within 2e-7 of the exact one from -20 to 20, odd, and saturates; its
    /// power of two is the one of the rounded exponent.
    #[test]
    fn the_f32_tanh_is_within_2e_7() {
        let mut worst = 0.0f64;
        for i in -200_000..=200_000 {
            let x = i as f32 * 1e-4;
            let got = tanh_f32(x) as f64;
            worst = worst.max((got - (x as f64).tanh()).abs());
        }
        assert!(worst < 2e-7, "{worst}");
        assert_eq!((tanh_f32(50.0), tanh_f32(-50.0)), (1.0, -1.0));
        assert!(tanh_f32(0.0).abs() < 1e-7);
        // 2^k from the shifted sum's bits is 2^k from the rounded k, bit for bit, over the
        // whole clamped range.
        for i in -45_000..=45_000 {
            let y = (2.0 * (i as f32 * 1e-3)).clamp(-40.0, 40.0);
            let k = (y * std::f32::consts::LOG2_E + 12_582_912.0) - 12_582_912.0;
            let from_k = f32::from_bits(((k as i32 + 127) as u32) << 23);
            let shifted = y * std::f32::consts::LOG2_E + 12_582_912.0;
            let from_bits = f32::from_bits(
                shifted
                    .to_bits()
                    .wrapping_sub(12_582_912.0f32.to_bits())
                    .wrapping_add(127)
                    << 23,
            );
            assert_eq!(from_k.to_bits(), from_bits.to_bits(), "y = {y}");
        }
    }

    /// f32 and f64 nets with the same weights agree to f32's precision, and a forward pass
    /// by hand of a 2-2-1 net.
    #[test]
    fn forward_by_hand_and_in_single_precision() {
        let net = Mlp {
            sizes: vec![2, 2, 1],
            params: vec![1.0, 2.0, -1.0, 0.5, 0.1, -0.2, 3.0, -2.0, 0.25],
        };
        let x = [0.3, -0.4];
        let h = [(0.3f64 - 0.8 + 0.1).tanh(), (-0.3f64 - 0.2 - 0.2).tanh()];
        let y = 3.0 * h[0] - 2.0 * h[1] + 0.25;
        let got = net.forward(&x, 1, Par::Seq).output()[0];
        assert!((got - y).abs() < 1e-15);
        let single = Mlp {
            sizes: net.sizes.clone(),
            params: net.params.iter().map(|&p| p as f32).collect(),
        };
        let g32 = single.forward(&[0.3f32, -0.4], 1, Par::Seq).output()[0];
        assert!((g32 as f64 - y).abs() < 1e-6);
    }
}
