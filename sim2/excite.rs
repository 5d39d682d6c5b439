//! The simulator's own excitations, defined in continuous time so that every control rate
//! samples the same experiment: per joint a drive `u` in [-1, 1] and a co-contraction `c`
//! (bar), mapped to the pair as `p = c ± min(c, 3 - c) u`. `mixed` (the default) strings
//! together random holds, smooth band-limited commands and steps with a weak angle feedback
//! that keeps the joints near ±1 rad; `holds` is open loop with switch times on a 0.1 s grid
//! (identical at every rate whose period divides 0.1 s); `step` is the fixed pressure-step
//! schedule used to check the pneumatics and the signs.

use crate::rng::Rng;

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mode {
    Mixed,
    Holds,
    Step,
}

impl Mode {
    pub fn parse(s: &str) -> Option<Mode> {
        match s {
            "mixed" => Some(Mode::Mixed),
            "holds" => Some(Mode::Holds),
            "step" => Some(Mode::Step),
            _ => None,
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Mode::Mixed => "mixed",
            Mode::Holds => "holds",
            Mode::Step => "step",
        }
    }
}

/// Highest commanded pressure (thesis: operated at 0-3 bar).
pub const P_MAX: f64 = 3.0;

/// A held value of drive and co-contraction from `t0` on.
#[derive(Clone, Copy, Debug)]
struct Piece {
    t0: f64,
    u: f64,
    c: f64,
}

#[derive(Clone, Debug)]
enum Segment {
    Pieces(Vec<Piece>),
    Smooth {
        t0: f64,
        amp: f64,
        freq: [f64; 4],
        phase: [f64; 4],
        weight: [f64; 4],
        c_mean: f64,
        c_amp: f64,
        c_freq: f64,
        c_phase: f64,
    },
}

impl Segment {
    fn start(&self) -> f64 {
        match self {
            Segment::Pieces(p) => p[0].t0,
            Segment::Smooth { t0, .. } => *t0,
        }
    }
    /// (u, c) at time t (t at or after the segment's start).
    fn eval(&self, t: f64) -> (f64, f64) {
        match self {
            Segment::Pieces(p) => {
                let k = p.partition_point(|x| x.t0 <= t + 1e-9).max(1) - 1;
                (p[k].u, p[k].c)
            }
            Segment::Smooth {
                t0,
                amp,
                freq,
                phase,
                weight,
                c_mean,
                c_amp,
                c_freq,
                c_phase,
            } => {
                let tau = std::f64::consts::TAU;
                let x = t - t0;
                let mut u = 0.0;
                let mut norm = 0.0;
                for k in 0..4 {
                    u += weight[k] * (tau * freq[k] * x + phase[k]).sin();
                    norm += weight[k] * weight[k];
                }
                let u = amp * u / (norm.sqrt() * std::f64::consts::SQRT_2);
                let c = c_mean + c_amp * (tau * c_freq * x + c_phase).sin();
                (u, c)
            }
        }
    }
}

/// Angle beyond which the mixed excitation's feedback pushes back, rad.
const FB_WIDTH: f64 = 0.6;
/// Feedback beyond `FB_WIDTH`: drive per rad, and per rad/s of the measured velocity.
const FB_GAIN: f64 = 1.0;
const FB_DAMPING: f64 = 0.05;
/// Slow centring: integral gain (drive per rad s) and its bound.
const FB_INTEGRAL: f64 = 0.08;
const FB_INTEGRAL_MAX: f64 = 0.4;
/// Joint 0's 1 m muscles change their contraction less per radian: a smaller drive.
const JOINT_GAIN: [f64; 4] = [0.6, 1.0, 1.0, 1.0];

pub struct Excitation {
    mode: Mode,
    plans: Vec<Vec<Segment>>,
    integral: [f64; 4],
    last_t: Option<f64>,
    last_q: [f64; 4],
}

fn pieces(
    rng: &mut Rng,
    t0: f64,
    t1: f64,
    dur: (f64, f64),
    mut value: impl FnMut(&mut Rng, usize) -> (f64, f64),
) -> Segment {
    let mut v = Vec::new();
    let mut t = t0;
    let mut k = 0;
    while t < t1 {
        let (u, c) = value(rng, k);
        v.push(Piece { t0: t, u, c });
        t += rng.range(dur.0, dur.1);
        k += 1;
    }
    Segment::Pieces(v)
}

fn mixed_plan(rng: &mut Rng, duration: f64) -> Vec<Segment> {
    let mut segs = Vec::new();
    let mut t = 0.0;
    while t < duration {
        let len = rng.range(3.0, 9.0);
        let end = (t + len).min(duration);
        let kind = rng.uniform();
        let seg = if kind < 0.4 {
            // Random holds of random duration, small or large, co-contraction varied.
            let a = if rng.uniform() < 0.5 {
                rng.range(0.03, 0.12)
            } else {
                rng.range(0.15, 0.4)
            };
            pieces(rng, t, end, (0.1, 1.5), |r, _| {
                (a * r.range(-1.0, 1.0), r.range(0.5, 2.2))
            })
        } else if kind < 0.75 {
            let f_max: f64 = rng.range(0.4, 3.0);
            let mut freq = [0.0; 4];
            let mut phase = [0.0; 4];
            let mut weight = [0.0; 4];
            for k in 0..4 {
                freq[k] = rng.range(0.08f64.ln(), f_max.ln()).exp();
                phase[k] = rng.range(0.0, std::f64::consts::TAU);
                weight[k] = rng.range(0.2, 1.0);
            }
            Segment::Smooth {
                t0: t,
                amp: rng.range(0.08, 0.35),
                freq,
                phase,
                weight,
                c_mean: rng.range(0.8, 1.8),
                c_amp: rng.range(0.0, 0.5),
                c_freq: rng.range(0.05, 0.3),
                c_phase: rng.range(0.0, std::f64::consts::TAU),
            }
        } else {
            // Steps: alternating drives, fast motions.
            let a = rng.range(0.15, 0.4);
            let c = rng.range(0.8, 2.0);
            let sign0 = if rng.uniform() < 0.5 { 1.0 } else { -1.0 };
            pieces(rng, t, end, (0.15, 0.6), move |r, k| {
                let s = if k % 2 == 0 { sign0 } else { -sign0 };
                (s * a * r.range(0.7, 1.0), c)
            })
        };
        segs.push(seg);
        t = end;
    }
    segs
}

fn holds_plan(rng: &mut Rng, duration: f64) -> Vec<Segment> {
    let mut v = Vec::new();
    let mut m: u64 = 0; // deciseconds
    while (m as f64) / 10.0 < duration {
        v.push(Piece {
            t0: m as f64 / 10.0,
            u: 0.25 * rng.range(-1.0, 1.0),
            c: rng.range(0.8, 2.0),
        });
        m += (rng.range(1.0, 15.0).round() as u64).max(1);
    }
    vec![Segment::Pieces(v)]
}

/// The step schedule: (start s, agonist bar, antagonist bar), the same on every joint.
pub const STEP_SCHEDULE: [(f64, f64, f64); 7] = [
    (0.0, 0.0, 0.0),
    (1.0, 3.0, 3.0),
    (2.0, 1.5, 1.5),
    (3.0, 2.0, 1.0),
    (4.0, 1.5, 1.5),
    (5.0, 1.0, 2.0),
    (6.0, 1.5, 1.5),
];

impl Excitation {
    pub fn new(mode: Mode, seed: u64, duration: f64) -> Excitation {
        let plans = (0..4)
            .map(|j| {
                let mut rng = Rng::new(seed, 10 + j as u64);
                match mode {
                    Mode::Mixed => mixed_plan(&mut rng, duration.max(1.0)),
                    Mode::Holds => holds_plan(&mut rng, duration.max(1.0)),
                    Mode::Step => Vec::new(),
                }
            })
            .collect();
        Excitation {
            mode,
            plans,
            integral: [0.0; 4],
            last_t: None,
            last_q: [0.0; 4],
        }
    }

    fn open_loop(&self, j: usize, t: f64) -> (f64, f64) {
        let plan = &self.plans[j];
        let k = plan.partition_point(|s| s.start() <= t + 1e-9).max(1) - 1;
        plan[k].eval(t)
    }

    /// The command before the recording starts (held through the pre-roll).
    pub fn initial(&self) -> [f64; 8] {
        self.open_loop_all(0.0)
    }

    fn open_loop_all(&self, t: f64) -> [f64; 8] {
        let mut p = [0.0; 8];
        for j in 0..4 {
            let (a, b) = match self.mode {
                Mode::Step => {
                    let k = STEP_SCHEDULE.partition_point(|x| x.0 <= t + 1e-9).max(1) - 1;
                    (STEP_SCHEDULE[k].1, STEP_SCHEDULE[k].2)
                }
                _ => {
                    let (u, c) = self.open_loop(j, t);
                    pair(u * JOINT_GAIN[j], c)
                }
            };
            p[2 * j] = a;
            p[2 * j + 1] = b;
        }
        p
    }

    /// The command from control time `t` on, given the angles measured at `t`.
    pub fn command(&mut self, t: f64, q: &[f64; 4]) -> [f64; 8] {
        if self.mode != Mode::Mixed {
            return self.open_loop_all(t);
        }
        let dt = self.last_t.map_or(0.0, |l| t - l);
        self.last_t = Some(t);
        let mut p = [0.0; 8];
        for j in 0..4 {
            self.integral[j] = (self.integral[j] + dt * FB_INTEGRAL * q[j])
                .clamp(-FB_INTEGRAL_MAX, FB_INTEGRAL_MAX);
            let beyond = q[j].signum() * (q[j].abs() - FB_WIDTH).max(0.0);
            let velocity = if dt > 0.0 {
                (q[j] - self.last_q[j]) / dt
            } else {
                0.0
            };
            let brake = if beyond != 0.0 {
                FB_DAMPING * velocity
            } else {
                0.0
            };
            let (u, c) = self.open_loop(j, t);
            let u = u * JOINT_GAIN[j] - FB_GAIN * beyond - brake - self.integral[j];
            let (a, b) = pair(u, c);
            p[2 * j] = a;
            p[2 * j + 1] = b;
        }
        self.last_q = *q;
        p
    }
}

/// `c ± min(c, 3 - c) u` with u saturated to [-1, 1] (the adapted symmetric co-contraction
/// idea of thesis Eq. 2.6, in bar), kept within 0-3 bar.
fn pair(u: f64, c: f64) -> (f64, f64) {
    let c = c.clamp(0.0, P_MAX);
    let u = u.clamp(-1.0, 1.0);
    let span = c.min(P_MAX - c);
    (
        (c + span * u).clamp(0.0, P_MAX),
        (c - span * u).clamp(0.0, P_MAX),
    )
}
