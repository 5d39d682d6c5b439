//! The arm's continuous-time state and one integration step of it: valve orifice flows and
//! pressures, muscle forces (force law, force-velocity, Bouc-Wen hysteresis, temperature,
//! tendon play), joint torques and the coupled rigid-body dynamics. The equations are listed
//! in the module doc of `main.rs`; the numbers here are the ones stated there.

use crate::arm::{Arm, Strengths, CROSSTALK, FRICTION, HYSTERESIS, SLACK, THERMAL, VISCOUS_EXTRA};

/// Atmospheric pressure, bar absolute.
pub const P_ATM: f64 = 1.013;
/// Supply pressure, bar gauge (Festo installations run 6 bar; plausible, chosen).
pub const P_SUPPLY: f64 = 6.0;
const BAR: f64 = 1.0e5;
const G: f64 = 9.81;
/// Critical pressure ratio of the valve orifice (ISO 6358 style; plausible, chosen).
const B_CRIT: f64 = 0.45;
/// Polytropic exponent of the air in the muscle (between isothermal and adiabatic).
const N_POLY: f64 = 1.2;
/// Relative growth of a muscle's volume per unit contraction (plausible, chosen).
const A_VOL: f64 = 1.5;
/// The vent rate is stated at this absolute pressure (3 bar gauge).
const P_VENT_REF: f64 = 3.0 + P_ATM;
/// Stiffness of a Dyneema tendon, 2 mm, about 0.5 m (E about 100 GPa), N/m.
const K_TENDON: f64 = 6.0e5;
/// Joint end stops act beyond this angle (about 86 deg; robot model: ±85 deg).
pub const Q_STOP: f64 = 1.5;
const K_STOP: f64 = 3000.0; // N m / rad^1.5
const STOP_DAMPING: f64 = 0.8; // s / rad (Hunt-Crossley)
/// Width of the smooth sign in the friction law, rad/s.
const V_EPS: f64 = 0.015;

/// The arm's state. Pressures in bar gauge, angles in rad.
#[derive(Clone, Debug)]
pub struct State {
    pub q: [f64; 4],
    pub dq: [f64; 4],
    pub p: [f64; 8],
    /// Bouc-Wen internal variable of each muscle, in [-1, 1].
    pub z: [f64; 8],
    /// Rubber temperature above ambient, K.
    pub temp: [f64; 8],
    /// Contraction displacement of each muscle's free end (m): the tendon is taut when it
    /// exceeds the joint's demand by the play.
    pub ym: [f64; 8],
    /// Supply pressure, bar gauge.
    pub ps: f64,
}

/// Valve flow characteristic: 1 while choked, the elliptic subsonic law above the critical
/// pressure ratio `r` (downstream / upstream), 0 without a pressure drop.
fn orifice(r: f64) -> f64 {
    if r <= B_CRIT {
        1.0
    } else if r >= 1.0 {
        0.0
    } else {
        let x = (r - B_CRIT) / (1.0 - B_CRIT);
        (1.0 - x * x).sqrt()
    }
}

/// Muscle `i`'s side of joint `i / 2`: +1 for the agonist (shortens as q grows).
fn side(i: usize) -> f64 {
    if i % 2 == 0 {
        1.0
    } else {
        -1.0
    }
}

/// Static tension of muscle `i` at gauge pressure `p` (bar), contraction `kappa` and thermal
/// softening factor `warm` (1 at ambient): `A p (1 - kappa / kappa_max(p))` plus the locked
/// braid's quadratic stiffness when stretched. May be negative: the muscle would shorten less.
pub fn static_force(arm: &Arm, i: usize, p: f64, kappa: f64, warm: f64) -> f64 {
    let p = p.max(0.0);
    let k_inf = warm * arm.kappa_inf[i];
    // p / kappa_max(p), with its finite limit at p = 0.
    let p_over_kmax = if p > 0.0 {
        p / (k_inf * -(-p / arm.p_kappa[i]).exp_m1())
    } else {
        arm.p_kappa[i] / k_inf
    };
    let active = arm.area[i] * BAR * (p - kappa * p_over_kmax);
    let lock = if kappa < 0.0 {
        arm.lock[i] * kappa * kappa
    } else {
        0.0
    };
    active + lock
}

impl State {
    /// At rest at q = 0 with the given pressures, tendons just taut.
    pub fn at_rest(arm: &Arm, s: &Strengths, p: [f64; 8]) -> State {
        let mut ym = [0.0; 8];
        for (i, y) in ym.iter_mut().enumerate() {
            *y = s[SLACK] * arm.play[i];
        }
        State {
            q: [0.0; 4],
            dq: [0.0; 4],
            p,
            z: [0.0; 8],
            temp: [0.0; 8],
            ym,
            ps: P_SUPPLY,
        }
    }

    /// Advances the state by `dt` seconds with the valves set to `cmd` (bar gauge). Pressures,
    /// forces and internal states use the state at the start of the step; the joints take a
    /// semi-implicit Euler step whose damping terms are treated implicitly (stable for any
    /// friction slope).
    pub fn step(&mut self, arm: &Arm, s: &Strengths, dt: f64, cmd: &[f64; 8]) {
        let mut tension = [0.0; 8];
        let mut new_ym = self.ym;
        let mut flow = [0.0; 8]; // orifice flow term, bar/s at the muscle's rest volume
        let mut dp = [0.0; 8];
        let mut vel = [0.0; 8];
        let supply_abs = self.ps + P_ATM;
        for i in 0..8 {
            let j = i / 2;
            let len = arm.length[i];
            let y_joint = side(i) * arm.radius[j] * self.q[j];
            let v = side(i) * arm.radius[j] * self.dq[j]; // shortening speed, m/s
            vel[i] = v;
            let kappa_joint = arm.pretension[i] + y_joint / len;
            let warm = if s[THERMAL] != 0.0 {
                1.0 + s[THERMAL] * arm.c_temp[i] * self.temp[i]
            } else {
                1.0
            };
            let kappa = if s[SLACK] != 0.0 {
                arm.pretension[i] + self.ym[i] / len
            } else {
                kappa_joint
            };
            let p = self.p[i];
            let mut f = static_force(arm, i, p, kappa, warm)
                * (1.0 - arm.fv_c[i] * (v / arm.fv_v0[i]).tanh());
            if s[HYSTERESIS] != 0.0 {
                f -= s[HYSTERESIS] * arm.bw_h[i] * p.max(0.0) * BAR * arm.area[i] * self.z[i];
            }
            if s[SLACK] != 0.0 {
                // Implicit Euler of the massless free end: c (dy/dt) = f - tendon(y), the
                // tendon pulling only beyond the play (a dead zone of tendon length).
                let c = s[SLACK] * arm.c_rubber[i];
                let taut_at = y_joint + s[SLACK] * arm.play[i];
                let y = self.ym[i];
                let free = y + dt * f / c;
                if free <= taut_at {
                    new_ym[i] = free;
                    tension[i] = 0.0;
                } else {
                    let yt = (c * y / dt + f + K_TENDON * taut_at) / (c / dt + K_TENDON);
                    new_ym[i] = yt;
                    tension[i] = K_TENDON * (yt - taut_at);
                }
            } else {
                tension[i] = f.max(0.0);
            }

            // Pneumatics: proportional valve opening, orifice flows, volume change.
            let u = (arm.gain[i] * (cmd[i] - p)).clamp(-1.0, 1.0);
            let pa = p + P_ATM;
            flow[i] = if u > 0.0 {
                u * arm.fill[i] * (supply_abs / (P_SUPPLY + P_ATM)) * orifice(pa / supply_abs)
            } else if u < 0.0 {
                u * arm.vent[i] * (pa / P_VENT_REF) * orifice(P_ATM / pa)
            } else {
                0.0
            };
            let vol = 1.0 + A_VOL * kappa_joint;
            let vol0 = 1.0 + A_VOL * arm.pretension[i];
            let kappa_rate = v / len;
            dp[i] = flow[i] * vol0 / vol - N_POLY * pa * A_VOL * kappa_rate / vol;
        }

        // Joint torques and the implicit part of the damping.
        let mut tau = [0.0; 4];
        let mut damp = [0.0; 4];
        for j in 0..4 {
            let (q, w) = (self.q[j], self.dq[j]);
            tau[j] = arm.radius[j] * (tension[2 * j] - tension[2 * j + 1]) - arm.damping[j] * w;
            damp[j] = arm.damping[j];
            let over = q.abs() - Q_STOP;
            if over > 0.0 {
                let sign = q.signum();
                let k = K_STOP * over.powf(1.5);
                tau[j] -= sign * (k * (1.0 + STOP_DAMPING * sign * w)).max(0.0);
                damp[j] += k * STOP_DAMPING;
            }
            if s[FRICTION] != 0.0 {
                let (c, st) = (arm.coulomb[j], arm.stiction[j]);
                let x = w / arm.v_stribeck[j];
                let mag = s[FRICTION] * (c + (st - c) * (-x * x).exp());
                let th = (w / V_EPS).tanh();
                tau[j] -= mag * th;
                damp[j] += mag * (1.0 - th * th) / V_EPS;
            }
            if s[VISCOUS_EXTRA] != 0.0 {
                let b2 = s[VISCOUS_EXTRA] * arm.quad[j];
                tau[j] -= b2 * w * w.abs();
                damp[j] += 2.0 * b2 * w.abs();
            }
        }

        // Rigid bodies: joints 0 and 3 alone; joints 1-2 a planar two-link arm under gravity
        // (q = 0 upright), link 2 carrying the forearm and the end mass.
        let mut acc = [0.0; 4];
        let mut diag = [0.0; 4];
        acc[0] = tau[0] / arm.inertia0;
        diag[0] = arm.inertia0;
        acc[3] = tau[3] / arm.inertia3;
        diag[3] = arm.inertia3;
        {
            let (q1, q2, w1, w2) = (self.q[1], self.q[2], self.dq[1], self.dq[2]);
            let i1c = arm.m1 * 0.29 * 0.29 / 12.0; // rod of 0.29 m (robot model)
            let i2c = arm.m2 * 0.15 * 0.15 / 12.0; // rod of 0.15 m
            let mass2 = arm.m2 + arm.m_end;
            let moment2 = arm.m2 * arm.d2 + arm.m_end * arm.l_end;
            let j2 = i2c + arm.m2 * arm.d2 * arm.d2 + arm.m_end * arm.l_end * arm.l_end;
            let j1 = i1c + arm.m1 * arm.d1 * arm.d1;
            let (s2, c2) = q2.sin_cos();
            let l1 = arm.l1;
            let m11 = j1 + mass2 * l1 * l1 + j2 + 2.0 * moment2 * l1 * c2;
            let m12 = j2 + moment2 * l1 * c2;
            let m22 = j2;
            let h1 = -moment2 * l1 * s2 * (2.0 * w1 * w2 + w2 * w2);
            let h2 = moment2 * l1 * s2 * w1 * w1;
            let g12 = G * moment2 * (q1 + q2).sin();
            let g1 = G * (arm.m1 * arm.d1 + mass2 * l1) * q1.sin() + g12;
            let r1 = tau[1] + g1 - h1;
            let r2 = tau[2] + g12 - h2;
            let det = m11 * m22 - m12 * m12;
            acc[1] = (m22 * r1 - m12 * r2) / det;
            acc[2] = (m11 * r2 - m12 * r1) / det;
            diag[1] = m11;
            diag[2] = m22;
        }
        for j in 0..4 {
            self.dq[j] += dt * acc[j] / (1.0 + dt * damp[j] / diag[j]);
            self.q[j] += dt * self.dq[j];
        }

        // Internal states, from the start-of-step values.
        let mut demand = 0.0;
        for i in 0..8 {
            if s[HYSTERESIS] != 0.0 {
                // Bouc-Wen: dz/dx = (1 - |z|^n (beta sgn(x' z) + gamma)) / x0, beta + gamma = 1.
                let v = vel[i];
                let z = self.z[i];
                let beta = arm.bw_beta[i];
                let gamma = 1.0 - beta;
                let zn = z.abs().powf(arm.bw_n[i]);
                let dz = (v - beta * v.abs() * zn * z.signum() - gamma * v * zn) / arm.bw_x0[i];
                self.z[i] = (z + dt * dz).clamp(-1.0, 1.0);
            }
            if s[THERMAL] != 0.0 {
                let dt_k = arm.heat[i] * flow[i].abs() - self.temp[i] / arm.tau_thermal[i];
                self.temp[i] += dt * dt_k;
            }
            if flow[i] > 0.0 {
                demand += flow[i] * arm.length[i] / 0.6;
            }
            self.p[i] = (self.p[i] + dt * dp[i]).max(0.0);
        }
        self.ym = new_ym;
        if s[CROSSTALK] != 0.0 {
            let dps = (P_SUPPLY - self.ps) / arm.tau_supply - s[CROSSTALK] * arm.k_supply * demand;
            self.ps = (self.ps + dt * dps).max(0.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn force_law_magnitudes() {
        let arm = Arm::draw(0, true);
        // 1200 N at 6 bar and no contraction (thesis 2.2.3).
        assert!((static_force(&arm, 2, 6.0, 0.0, 1.0) - 1200.0).abs() < 1e-9);
        // Falls with contraction, vanishes at kappa_max(p), rises when stretched.
        let f = |k| static_force(&arm, 2, 3.0, k, 1.0);
        assert!(f(0.1) < f(0.05) && f(0.05) < f(0.0) && f(0.0) < f(-0.02));
        let kmax = 0.25 * (1.0 - (-3.0f64).exp());
        assert!(f(kmax).abs() < 1e-9);
        // Continuous at p = 0.
        let a = static_force(&arm, 2, 1e-12, 0.05, 1.0);
        let b = static_force(&arm, 2, 0.0, 0.05, 1.0);
        assert!((a - b).abs() < 1e-6);
        // Warm rubber contracts further: more tension at the same contraction.
        assert!(static_force(&arm, 2, 2.0, 0.05, 1.1) > static_force(&arm, 2, 2.0, 0.05, 1.0));
    }

    #[test]
    fn orifice_law_is_continuous_and_choked_below_critical() {
        assert_eq!(orifice(0.2), 1.0);
        assert!((orifice(B_CRIT + 1e-12) - 1.0).abs() < 1e-9);
        assert!(orifice(0.99) < 0.3 && orifice(0.99) > 0.0);
        assert_eq!(orifice(1.0), 0.0);
    }
}
