//! The recording loop: the fine fixed-step integration between control instants, the command
//! history the (delayed) valves read, the sensors (encoder latency, quantisation, pressure
//! noise and ADC), and the excitation closing the loop at the control rate.

use std::collections::VecDeque;

use crate::arm::{Arm, Strengths, DELAY, SENSOR_DELAY};
use crate::excite::Excitation;
use crate::physics::State;
use crate::rng::Rng;

/// The physics' own fixed step, s (independent of the control rate).
pub const H: f64 = 2.0e-4;
/// Time the arm runs under the first command before the recording starts, s.
pub const PRE_ROLL: f64 = 2.0;
/// Encoder resolution, deg per count (thesis: 0.036-0.07 deg).
pub const ENCODER_DEG: f64 = 0.05;
/// Pressure sensor noise, bar (one standard deviation).
pub const PRESSURE_SIGMA: f64 = 0.008;
/// Pressure ADC step: 12 bits over 10 bar.
pub const PRESSURE_LSB: f64 = 10.0 / 4096.0;

/// One row of the contract's table.
pub struct Row {
    pub t: f64,
    pub q: [f64; 4],
    pub p: [f64; 8],
    pub p_des: [f64; 8],
}

/// The command signal as the valves see it: zero-order hold from each control instant.
struct History {
    /// (start time, command), sorted; the first entry extends to -infinity.
    seg: VecDeque<(f64, [f64; 8])>,
}

impl History {
    /// The mean of the held command over [a, b] (exact for a piecewise-constant signal, so a
    /// delay off the fine grid is resolved within each step).
    fn mean(&self, a: f64, b: f64) -> [f64; 8] {
        let mut out = [0.0; 8];
        let n = self.seg.len();
        for k in 0..n {
            let lo = if k == 0 {
                f64::NEG_INFINITY
            } else {
                self.seg[k].0
            };
            let hi = if k + 1 < n {
                self.seg[k + 1].0
            } else {
                f64::INFINITY
            };
            let w = b.min(hi) - a.max(lo);
            if w > 0.0 {
                for (o, c) in out.iter_mut().zip(&self.seg[k].1) {
                    *o += w * c;
                }
            }
        }
        let len = b - a;
        out.map(|x| x / len)
    }
    /// Drops segments that end before `t`.
    fn prune(&mut self, t: f64) {
        while self.seg.len() > 1 && self.seg[1].0 <= t {
            self.seg.pop_front();
        }
    }
}

/// The measured angles' history for the encoder latency: (time, q) at every step end.
struct Trace {
    pts: VecDeque<(f64, [f64; 4])>,
}

impl Trace {
    fn at(&self, t: f64) -> [f64; 4] {
        let k = self.pts.partition_point(|x| x.0 <= t);
        if k == 0 {
            return self.pts[0].1;
        }
        if k == self.pts.len() {
            return self.pts[k - 1].1;
        }
        let (t0, a) = self.pts[k - 1];
        let (t1, b) = self.pts[k];
        let w = (t - t0) / (t1 - t0);
        let mut q = [0.0; 4];
        for j in 0..4 {
            q[j] = a[j] + w * (b[j] - a[j]);
        }
        q
    }
}

/// Runs the arm for `duration` s at `rate` Hz and returns the table.
pub fn record(
    arm: &Arm,
    s: &Strengths,
    seed: u64,
    duration: f64,
    rate: f64,
    excitation: &mut Excitation,
) -> Vec<Row> {
    let delay = s[DELAY] * arm.delay_ms * 1e-3;
    let sensor_delay = s[SENSOR_DELAY] * arm.sensor_delay_ms * 1e-3;
    let first = excitation.initial();
    let mut state = State::at_rest(arm, s, first);
    let mut hist = History {
        seg: VecDeque::from([(f64::NEG_INFINITY, first)]),
    };
    let mut trace = Trace {
        pts: VecDeque::new(),
    };
    let mut noise = Rng::new(seed, 2);
    let res = ENCODER_DEG.to_radians();

    let n_rows = (duration * rate).round() as usize;
    let mut rows = Vec::with_capacity(n_rows);
    let mut t = -PRE_ROLL;
    let mut current = first;
    for n in 0..n_rows {
        let t_n = n as f64 / rate;
        // Fine steps up to t_n: on the grid k H, a control instant inside a step splits it.
        while t < t_n - 1e-12 {
            let k_next = ((t / H) + 1e-6).floor() + 1.0;
            let mut t_end = k_next * H;
            if t_end > t_n - 1e-9 {
                t_end = t_n;
            }
            let cmd = if delay > 0.0 {
                hist.mean(t - delay, t_end - delay)
            } else {
                current
            };
            state.step(arm, s, t_end - t, &cmd);
            t = t_end;
            if sensor_delay > 0.0 {
                trace.pts.push_back((t, state.q));
                while trace.pts.len() > 2 && trace.pts[1].0 < t - sensor_delay - 2.0 * H {
                    trace.pts.pop_front();
                }
            }
        }
        // Sensors at t_n.
        let q_true = if sensor_delay > 0.0 {
            trace.at(t_n - sensor_delay)
        } else {
            state.q
        };
        let mut q = [0.0; 4];
        for j in 0..4 {
            q[j] = res * (q_true[j] / res + arm.enc_phase[j]).floor();
        }
        let p = state.p.map(|true_p| {
            let x = true_p + PRESSURE_SIGMA * noise.normal();
            PRESSURE_LSB * (x / PRESSURE_LSB).round()
        });
        // The controller reads the sensors and sets the command held until the next row.
        current = excitation.command(t_n, &q);
        if delay > 0.0 {
            hist.seg.push_back((t_n, current));
            hist.prune(t_n - delay - 2.0 * H);
        }
        rows.push(Row {
            t: t_n,
            q,
            p,
            p_des: current,
        });
    }
    rows
}
