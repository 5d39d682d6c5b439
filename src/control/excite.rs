//! Open-loop pressure excitations, the data sets of Fig. 3.2 and the ballistic test of
//! Fig. 2.8: each joint gets a control signal u(t) in [-1, 1] and a co-contraction level p0(t),
//! mapped to its two muscles by Eq. 2.6 so that every pressure stays in its muscle's range.

use std::f64::consts::TAU;

use super::pid::co_contraction;
use crate::data::{N_JOINTS, N_MUSCLES};
use crate::rng::Rng;

/// What drives a joint: a sum of sinusoids, random holds, a chirp or bang-bang switching.
#[derive(Debug, Clone)]
enum Signal {
    /// sum of a_k sin(2 pi f_k t + phi_k)
    Sines(Vec<(f64, f64, f64)>),
    /// piecewise constant values starting at the given times
    Holds(Vec<(f64, f64)>),
    /// linear chirp from f0 to f1 over `span` seconds
    Chirp {
        f0: f64,
        f1: f64,
        span: f64,
        phase: f64,
    },
    /// +1 / -1 alternating every half period, starting at `delay`
    Bang { period: f64, delay: f64 },
}

impl Signal {
    fn at(&self, t: f64) -> f64 {
        match self {
            Signal::Sines(v) => v
                .iter()
                .map(|&(a, f, ph)| a * (TAU * f * t + ph).sin())
                .sum(),
            Signal::Holds(v) => {
                let i = v.partition_point(|&(t0, _)| t0 <= t);
                if i == 0 {
                    0.0
                } else {
                    v[i - 1].1
                }
            }
            Signal::Chirp {
                f0,
                f1,
                span,
                phase,
            } => {
                let k = (f1 - f0) / span;
                let tt = t.min(*span);
                (TAU * (f0 * tt + 0.5 * k * tt * tt) + phase).sin()
            }
            Signal::Bang { period, delay } => {
                if t < *delay {
                    0.0
                } else if ((t - delay) / period).rem_euclid(1.0) < 0.5 {
                    1.0
                } else {
                    -1.0
                }
            }
        }
    }
}

#[derive(Debug, Clone)]
pub struct Excitation {
    /// (u, p0) per joint.
    joints: Vec<(Signal, Signal)>,
    /// Switch from the first to the second set at this time (the `mixed` data set).
    switch: Option<(f64, Box<Excitation>)>,
}

/// The open-loop excitations (the data sets of Fig. 3.2 and the thesis's identification
/// signals), by the names `pam record --excite` takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Slow,
    Fast,
    Mixed,
    Steps,
    Chirp,
    Random,
    Ballistic,
    Sweep,
}

impl Kind {
    pub const ALL: [Kind; 8] = [
        Kind::Slow,
        Kind::Fast,
        Kind::Mixed,
        Kind::Steps,
        Kind::Chirp,
        Kind::Random,
        Kind::Ballistic,
        Kind::Sweep,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Kind::Slow => "slow",
            Kind::Fast => "fast",
            Kind::Mixed => "mixed",
            Kind::Steps => "steps",
            Kind::Chirp => "chirp",
            Kind::Random => "random",
            Kind::Ballistic => "ballistic",
            Kind::Sweep => "sweep",
        }
    }

    pub fn from_name(name: &str) -> Option<Kind> {
        Kind::ALL.into_iter().find(|k| k.name() == name)
    }
}

fn sines(rng: &mut Rng, n: usize, f_lo: f64, f_hi: f64, amp: f64) -> Signal {
    // Frequencies drawn log-uniformly, amplitudes normalised so the sum stays within +-amp.
    let mut v: Vec<(f64, f64, f64)> = (0..n)
        .map(|_| {
            let f = f_lo * (f_hi / f_lo).powf(rng.uniform());
            (0.5 + rng.uniform(), f, TAU * rng.uniform())
        })
        .collect();
    let total: f64 = v.iter().map(|x| x.0).sum();
    for x in &mut v {
        x.0 *= amp / total;
    }
    Signal::Sines(v)
}

fn cocontraction(rng: &mut Rng, level: f64, swing: f64) -> Signal {
    Signal::Sines(vec![
        (level, 0.0, TAU / 4.0), // constant term: sin(pi/2) = 1
        (swing, 0.01 + 0.02 * rng.uniform(), TAU * rng.uniform()),
    ])
}

impl Excitation {
    /// A seeded excitation of `kind`. `duration` sets the switch time of `mixed` and the
    /// chirp's span.
    pub fn new(kind: Kind, duration: f64, seed: u64) -> Excitation {
        let mut rng = Rng::stream(seed, 0xe7c1);
        let per_joint = |rng: &mut Rng, f: &mut dyn FnMut(&mut Rng, usize) -> (Signal, Signal)| {
            (0..N_JOINTS).map(|j| f(rng, j)).collect::<Vec<_>>()
        };
        let joints = match kind {
            // Slow periodic pressure trajectories: 0.05-0.3 Hz (Fig. 3.2a).
            Kind::Slow => per_joint(&mut rng, &mut |r, _| {
                (sines(r, 3, 0.05, 0.3, 0.8), cocontraction(r, 0.5, 0.1))
            }),
            // Fast periodic trajectories: 0.8-2.5 Hz, larger swings (Fig. 3.2c, d).
            Kind::Fast => per_joint(&mut rng, &mut |r, _| {
                (sines(r, 3, 0.8, 2.5, 0.95), cocontraction(r, 0.5, 0.1))
            }),
            Kind::Mixed => {
                let slow = Excitation::new(Kind::Slow, duration, seed);
                let fast = Excitation::new(Kind::Fast, duration, seed.wrapping_add(1));
                return Excitation {
                    joints: slow.joints,
                    switch: Some((0.5 * duration, Box::new(fast))),
                };
            }
            // Random pressure steps held 0.3-1.5 s.
            Kind::Steps => per_joint(&mut rng, &mut |r, _| {
                let mut v = Vec::new();
                let mut t = 0.0;
                while t < duration {
                    v.push((t, 2.0 * r.uniform() - 1.0));
                    t += 0.3 + 1.2 * r.uniform();
                }
                (Signal::Holds(v), cocontraction(r, 0.5, 0.0))
            }),
            // A linear chirp 0.05 -> 3 Hz over the recording.
            Kind::Chirp => per_joint(&mut rng, &mut |r, _| {
                (
                    Signal::Chirp {
                        f0: 0.05,
                        f1: 3.0,
                        span: duration.max(1.0),
                        phase: TAU * r.uniform(),
                    },
                    cocontraction(r, 0.5, 0.0),
                )
            }),
            // Broadband random: many sinusoids 0.05-3 Hz, varying co-contraction.
            Kind::Random => per_joint(&mut rng, &mut |r, _| {
                (sines(r, 10, 0.05, 3.0, 1.0), cocontraction(r, 0.5, 0.2))
            }),
            // Fig. 2.8: min/max pressures switched every second on every joint (the joints
            // start one after the other). p0 = 0.5 maps u = +-1 to (max, min) / (min, max).
            Kind::Ballistic => (0..N_JOINTS)
                .map(|j| {
                    (
                        Signal::Bang {
                            period: 2.0,
                            delay: 0.5 + 0.25 * j as f64,
                        },
                        cocontraction(&mut rng, 0.5, 0.0),
                    )
                })
                .collect(),
            // A slow up-and-down sweep of every pair (0.05 Hz sinusoid): hysteresis loops.
            Kind::Sweep => (0..N_JOINTS)
                .map(|_| {
                    (
                        Signal::Sines(vec![(0.9, 0.05, 0.0)]),
                        cocontraction(&mut rng, 0.5, 0.0),
                    )
                })
                .collect(),
        };
        Excitation {
            joints,
            switch: None,
        }
    }

    /// Desired pressures at time t.
    pub fn at(
        &self,
        t: f64,
        p_min: &[f64; N_MUSCLES],
        p_max: &[f64; N_MUSCLES],
    ) -> [f64; N_MUSCLES] {
        if let Some((ts, next)) = &self.switch {
            if t >= *ts {
                return next.at(t, p_min, p_max);
            }
        }
        let mut out = [0.0; N_MUSCLES];
        for (j, (u, p0)) in self.joints.iter().enumerate() {
            let (a, b) = (2 * j, 2 * j + 1);
            let (pa, pb) = co_contraction(
                u.at(t),
                p0.at(t).clamp(0.0, 1.0),
                (p_min[a], p_max[a]),
                (p_min[b], p_max[b]),
            );
            out[a] = pa;
            out[b] = pb;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn excitations_stay_in_range_and_are_seeded() {
        let (lo, hi) = ([0.3; 8], [3.0; 8]);
        for kind in Kind::ALL {
            let e = Excitation::new(kind, 20.0, 3);
            let e2 = Excitation::new(kind, 20.0, 3);
            for i in 0..2000 {
                let t = i as f64 * 0.01;
                let p = e.at(t, &lo, &hi);
                assert_eq!(p, e2.at(t, &lo, &hi));
                assert!(
                    p.iter().all(|x| (0.3..=3.0).contains(x)),
                    "{kind:?} t={t} {p:?}"
                );
            }
        }
        assert_eq!(Kind::from_name("warp"), None);
        for kind in Kind::ALL {
            assert_eq!(Kind::from_name(kind.name()), Some(kind));
        }
    }

    #[test]
    fn fast_moves_faster_than_slow() {
        // Mean absolute rate of change of the agonist pressure.
        let rate = |kind| {
            let e = Excitation::new(kind, 20.0, 1);
            let (lo, hi) = ([0.3; 8], [3.0; 8]);
            (1..2000)
                .map(|i| {
                    let t = i as f64 * 0.01;
                    (e.at(t, &lo, &hi)[0] - e.at(t - 0.01, &lo, &hi)[0]).abs()
                })
                .sum::<f64>()
        };
        assert!(rate(Kind::Fast) > 4.0 * rate(Kind::Slow));
    }
}
