//! The simulated four-joint, eight-muscle arm. A fixed internal step (1 ms or finer) integrates
//! pneumatics, muscle forces and joint dynamics; sensors are read and commands applied at the
//! control rate. Every effect of `config::EFFECTS` is compiled into `Params` with its scale
//! applied, and a switched-off effect is the exact identity (not a small value), so data can be
//! made with any subset of effects.
//!
//! Conventions: joint `j` is driven by muscles `2j` (agonist: shortens as `q_j` grows) and
//! `2j+1` (antagonist). Muscle shortening `x` in metres, contraction ratio `k = x / L`.
//! Pressures in bar inside the state, converted to Pa for forces.

use std::collections::VecDeque;

use super::config::PlantConfig;
use super::{Observation, Plant};
use crate::data::{N_JOINTS, N_MUSCLES};
use crate::rng::Rng;

const BAR: f64 = 1e5;

/// The configuration compiled for the inner loop: SI units, scales applied, off = neutral.
#[derive(Debug, Clone)]
struct Params {
    h: f64,
    substeps: usize,
    period: f64,
    inertia: [f64; N_JOINTS],
    lever: [f64; N_JOINTS],
    length: [f64; N_MUSCLES],
    area: f64,
    k0: [f64; N_MUSCLES],
    p_min: [f64; N_MUSCLES],
    p_max: [f64; N_MUSCLES],
    limit: [f64; N_JOINTS],
    delay: f64,
    /// The encoders' latency (s): the mechanics see the pressures that long late.
    encoder_delay: f64,
    lag_on: bool,
    lag_decay: [f64; N_MUSCLES],
    max_rate: f64,
    /// Compressible air: absolute supply pressure (bar), venting over filling flow, the
    /// polytropic exponent times the effect's scale, cos^2 of the braid angle, and per muscle
    /// the dead volume in units of the McKibben volume function (`Params::air_volume`).
    air_on: bool,
    supply_abs: f64,
    vent_ratio: f64,
    polytropic: f64,
    cos2_braid: f64,
    dead: [f64; N_MUSCLES],
    // McKibben: f(k) = a (1 - eps k)^2 - b, blended with f(k0) by `mck_scale`.
    a: f64,
    b: f64,
    eps: f64,
    mck_scale: f64,
    rubber: f64,
    threshold: [f64; N_MUSCLES],
    stretch: f64,
    fv_on: bool,
    v_max: f64,
    curvature: f64,
    eccentric: f64,
    hyst: f64,
    hyst_len: f64,
    /// Bouc-Wen shape of the braid hysteresis: beta (gamma = 1 - beta) and n; (1, 1) is Dahl.
    hyst_beta: f64,
    hyst_n: f64,
    slack: f64,
    free_speed: f64,
    slack_on: bool,
    damping: [f64; N_JOINTS],
    drag: [f64; N_JOINTS],
    coulomb: [f64; N_JOINTS],
    stiction: [f64; N_JOINTS],
    stribeck: f64,
    friction_on: bool,
    mgl: [f64; N_JOINTS],
    /// Joints 1-2 as a planar two-link arm, and its coupling moment c (kg m^2), clamped.
    two_link: bool,
    moment: f64,
    heating: f64,
    cooling: f64,
    thermal_coeff: f64,
    /// Relative fall of epsilon per kelvin (warm rubber contracts further), and the heating
    /// per bar of pressure change (K/bar).
    thermal_contraction: f64,
    flow_heating: f64,
    thermal_on: bool,
    coupling: f64,
    resolution: [f64; N_JOINTS],
    sigma: f64,
}

fn arr<const N: usize>(v: &[f64], f: impl Fn(f64) -> f64) -> [f64; N] {
    std::array::from_fn(|i| f(v[i]))
}

impl Params {
    fn new(c: &PlantConfig) -> Params {
        let on = |e: &str| c.effects[e].enabled;
        // A disabled effect contributes a zero scale: the code below is then the identity.
        let sc = |e: &str| if on(e) { c.effects[e].scale } else { 0.0 };
        let ep = |e: &str, k: &str| &c.effects[e].params[k];
        let period = 1.0 / c.arm["control_hz"][0];
        let substeps = (period / (c.arm["substep_ms"][0] * 1e-3) - 1e-9).ceil() as usize;
        let h = period / substeps as f64;
        let alpha = ep("mckibben", "braid_angle")[0].to_radians();
        let cos2 = alpha.cos().powi(2);
        let lag_scale = c.effects["pressure_lag"].scale.max(1e-9);
        let r = c.arm["muscle_radius"][0] * 1e-3;
        Params {
            h,
            substeps,
            period,
            inertia: arr(&c.arm["inertia"], |x| x),
            lever: arr(&c.arm["lever"], |x| x),
            length: arr(&c.arm["muscle_length"], |x| x),
            area: std::f64::consts::PI * r * r,
            k0: arr(&c.arm["rest_contraction"], |x| x),
            p_min: arr(&c.arm["p_min"], |x| x),
            p_max: arr(&c.arm["p_max"], |x| x),
            limit: arr(&c.arm["joint_limit"], f64::to_radians),
            delay: sc("delay") * ep("delay", "delay_ms")[0] * 1e-3,
            encoder_delay: sc("encoder_delay") * ep("encoder_delay", "delay_ms")[0] * 1e-3,
            lag_on: on("pressure_lag"),
            // Exact decay of a first-order lag over one substep.
            lag_decay: arr(ep("pressure_lag", "tau_ms"), |tau| {
                (-h / (tau * 1e-3 * lag_scale)).exp()
            }),
            max_rate: ep("pressure_lag", "max_rate")[0],
            air_on: on("air"),
            supply_abs: ep("air", "supply")[0] + P_ATM,
            vent_ratio: ep("air", "vent_ratio")[0],
            polytropic: sc("air") * ep("air", "polytropic")[0],
            cos2_braid: cos2,
            dead: arr(&c.arm["rest_contraction"], |k0| {
                ep("air", "dead_volume")[0] * air_volume(cos2, k0)
            }),
            a: 3.0 / alpha.tan().powi(2),
            b: 1.0 / alpha.sin().powi(2),
            eps: ep("mckibben", "epsilon")[0],
            mck_scale: sc("mckibben"),
            rubber: sc("mckibben") * ep("mckibben", "rubber_stiffness")[0],
            threshold: arr(ep("mckibben", "threshold"), |x| x),
            stretch: sc("mckibben") * ep("mckibben", "stretch_stiffness")[0],
            fv_on: on("force_velocity") && c.effects["force_velocity"].scale > 0.0,
            v_max: ep("force_velocity", "v_max")[0] / c.effects["force_velocity"].scale.max(1e-9),
            curvature: ep("force_velocity", "curvature")[0],
            eccentric: ep("force_velocity", "eccentric_gain")[0],
            hyst: sc("hysteresis") * ep("hysteresis", "friction")[0],
            hyst_len: ep("hysteresis", "length_scale")[0] * 1e-3,
            hyst_beta: ep("hysteresis", "shape")[0],
            hyst_n: ep("hysteresis", "exponent")[0],
            slack: sc("slack") * ep("slack", "slack")[0] * 1e-3,
            free_speed: ep("slack", "free_speed")[0] / c.effects["slack"].scale.max(1e-9),
            slack_on: on("slack") && c.effects["slack"].scale > 0.0,
            damping: arr(ep("viscous", "damping"), |x| sc("viscous") * x),
            drag: arr(ep("drag", "coefficient"), |x| sc("drag") * x),
            coulomb: arr(ep("friction", "coulomb"), |x| sc("friction") * x),
            stiction: arr(ep("friction", "stiction"), |x| sc("friction") * x),
            stribeck: ep("friction", "stribeck_velocity")[0],
            friction_on: sc("friction") > 0.0,
            mgl: arr(ep("gravity", "mgl"), |x| sc("gravity") * x),
            two_link: on("two_link"),
            // Kept below 0.95 sqrt(I1 I2): det M = I1 I2 - c^2 cos^2 q2 stays positive.
            moment: (sc("two_link") * ep("two_link", "moment")[0])
                .min(0.95 * (c.arm["inertia"][1] * c.arm["inertia"][2]).sqrt()),
            heating: ep("thermal", "heating")[0],
            cooling: 1.0 / ep("thermal", "time_constant")[0],
            thermal_coeff: sc("thermal") * ep("thermal", "force_coefficient")[0],
            thermal_contraction: sc("thermal") * ep("thermal", "contraction_coefficient")[0],
            flow_heating: ep("thermal", "flow_heating")[0],
            thermal_on: sc("thermal") != 0.0
                && (ep("thermal", "force_coefficient")[0] != 0.0
                    || ep("thermal", "contraction_coefficient")[0] != 0.0),
            coupling: sc("crosstalk") * ep("crosstalk", "coupling")[0],
            resolution: arr(ep("quantization", "resolution"), |x| {
                sc("quantization") * x.to_radians()
            }),
            sigma: sc("pressure_noise") * ep("pressure_noise", "sigma")[0],
        }
    }

    /// `static_force_warm` of rubber at ambient temperature.
    #[cfg(test)]
    fn static_force(&self, pa: f64, k: f64, m: usize) -> f64 {
        self.static_force_warm(pa, k, m, 1.0)
    }

    /// Static force (N) of muscle `m` at pressure force scale `pa` = p A0 and contraction k:
    /// Chou-Hannaford with Tondu-Lopez's eps, F = pa (a (1 - eps k)^2 - b), less the rubber's
    /// elastic resistance to contraction (from its rest contraction k0) and its threshold,
    /// plus the locked braid's stiffness when stretched (k < 0). The length dependence is
    /// blended towards k0 when the effect is scaled down; off, the force is pa times its
    /// value at k0. Warm rubber (thermal) contracts further: eps times `warm` (1 at ambient,
    /// below 1 when warm), so the maximal contraction 1 / eps grows.
    #[inline]
    fn static_force_warm(&self, pa: f64, k: f64, m: usize, warm: f64) -> f64 {
        let k0 = self.k0[m];
        let eps = self.eps * warm;
        let f = |k: f64| {
            let s = 1.0 - eps * k;
            self.a * s * s - self.b
        };
        let f0 = f(k0);
        let law = pa * (f0 + self.mck_scale * (f(k) - f0));
        let rubber = self.rubber * (k - k0);
        let stretch = self.stretch * (-k).max(0.0);
        (law - rubber - self.threshold[m] + stretch).max(0.0)
    }

    /// Shortening (m) at which an unloaded muscle of length `len` at force scale `pa` rests:
    /// where `static_force` falls to zero (bisection; only needed while a cable is slack).
    fn free_shortening(&self, pa: f64, len: f64, m: usize, warm: f64) -> f64 {
        // The law's zero lies below 1 / eps (or the whole length, for eps below 1).
        let (mut lo, mut hi) = (0.0f64, 1.0 / (self.eps * warm).max(1.0));
        if self.static_force_warm(pa, lo, m, warm) <= 0.0 {
            return 0.0;
        }
        for _ in 0..30 {
            let mid = 0.5 * (lo + hi);
            if self.static_force_warm(pa, mid, m, warm) > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo * len
    }

    /// Gravity torque on joint `j`, q = 0 upright: `mgl_j sin q_j`; with the two-link arm the
    /// forearm's acts at its absolute angle q1 + q2, on the elbow and on the shoulder.
    #[inline]
    fn gravity(&self, j: usize, q: &[f64; N_JOINTS]) -> f64 {
        if !self.two_link || !(1..=2).contains(&j) {
            return if self.mgl[j] != 0.0 {
                self.mgl[j] * q[j].sin()
            } else {
                0.0
            };
        }
        let forearm = self.mgl[2] * (q[1] + q[2]).sin();
        if j == 1 {
            self.mgl[1] * q[1].sin() + forearm
        } else {
            forearm
        }
    }

    /// The mass matrix and the Coriolis and centripetal torques h (M ddq + h = tau + g).
    /// Diagonal `inertia` for independent joints; for the two-link arm (joints 1-2), with
    /// I1, I2 = inertia[1], inertia[2] and c the coupling moment:
    /// M11 = I1 + I2 + 2 c cos q2, M12 = I2 + c cos q2, M22 = I2,
    /// h1 = -c sin q2 (2 dq1 dq2 + dq2^2), h2 = c sin q2 dq1^2.
    /// c is kept below 0.95 sqrt(I1 I2) (`Params::new`), so det M stays positive.
    fn mass(
        &self,
        q: &[f64; N_JOINTS],
        dq: &[f64; N_JOINTS],
    ) -> ([[f64; N_JOINTS]; N_JOINTS], [f64; N_JOINTS]) {
        let mut m = [[0.0; N_JOINTS]; N_JOINTS];
        for (j, row) in m.iter_mut().enumerate() {
            row[j] = self.inertia[j];
        }
        let mut h = [0.0; N_JOINTS];
        if self.two_link {
            let (i1, i2) = (self.inertia[1], self.inertia[2]);
            let c = self.moment;
            let (s2, c2) = q[2].sin_cos();
            m[1][1] = i1 + i2 + 2.0 * c * c2;
            m[1][2] = i2 + c * c2;
            m[2][1] = m[1][2];
            m[2][2] = i2;
            h[1] = -c * s2 * (2.0 * dq[1] * dq[2] + dq[2] * dq[2]);
            h[2] = c * s2 * dq[1] * dq[1];
        }
        (m, h)
    }

    /// One substep of joint `j` alone under `torque` with inertia `inertia`, with Coulomb
    /// friction and stiction (Karnopp): stuck while the applied torque stays below breakaway;
    /// sliding friction never reverses the motion within a step. Returns the new velocity.
    #[inline]
    fn advance(&self, j: usize, w: f64, torque: f64, inertia: f64) -> f64 {
        let h = self.h;
        if !self.friction_on {
            return w + torque / inertia * h;
        }
        if w == 0.0 {
            if torque.abs() <= self.stiction[j] {
                0.0
            } else {
                (torque - self.stiction[j].copysign(torque)) / inertia * h
            }
        } else {
            let ff = self.sliding(j, w);
            let wn = w + (torque - ff.copysign(w)) / inertia * h;
            // Friction stops the joint rather than reversing it; a joint without friction
            // (strength 0) moves as with friction off.
            if wn * w < 0.0 && ff > 0.0 {
                0.0
            } else {
                wn
            }
        }
    }

    /// Velocity-dependent joint torque opposing the motion: viscous damping `b w` and
    /// quadratic drag `c w |w|`.
    #[inline]
    fn damping_torque(&self, j: usize, w: f64) -> f64 {
        self.damping[j] * w + self.drag[j] * w * w.abs()
    }

    /// Sliding friction magnitude of joint `j` at speed `w` (Stribeck decay from stiction to
    /// Coulomb).
    #[inline]
    fn sliding(&self, j: usize, w: f64) -> f64 {
        let g = w / self.stribeck;
        self.coulomb[j] + (self.stiction[j] - self.coulomb[j]) * exp_neg(g * g)
    }

    /// One substep of the two-link pair (joints 1, 2) under `torque` with mass matrix `m`,
    /// with the same Karnopp friction as `advance`: a joint at rest stays stuck while the
    /// torque needed to hold it (given the other joint's acceleration) is below its breakaway
    /// torque, else it breaks away against its stiction; a sliding joint feels its Stribeck
    /// friction and stops rather than reversing within the step.
    fn advance_pair(&self, w: [f64; 2], torque: [f64; 2], m: [[f64; 2]; 2]) -> [f64; 2] {
        let h = self.h;
        let det = m[0][0] * m[1][1] - m[0][1] * m[0][1];
        let solve = |r: [f64; 2]| {
            [
                (m[1][1] * r[0] - m[0][1] * r[1]) / det,
                (m[0][0] * r[1] - m[0][1] * r[0]) / det,
            ]
        };
        if !self.friction_on {
            let a = solve(torque);
            return [w[0] + a[0] * h, w[1] + a[1] * h];
        }
        let joint = [1, 2];
        // Friction of the sliding joints; the joints at rest start stuck.
        let mut r = torque;
        let mut stuck = [false; 2];
        for k in 0..2 {
            if w[k] == 0.0 {
                stuck[k] = true;
            } else {
                r[k] -= self.sliding(joint[k], w[k]).copysign(w[k]);
            }
        }
        // Release stuck joints whose holding torque exceeds breakaway, until none does (at
        // most two rounds: a released joint never sticks again within the step).
        let mut a = [0.0; 2];
        for _ in 0..3 {
            a = match stuck {
                [true, true] => [0.0, 0.0],
                [true, false] => [0.0, r[1] / m[1][1]],
                [false, true] => [r[0] / m[0][0], 0.0],
                [false, false] => solve(r),
            };
            let mut released = false;
            for k in 0..2 {
                if stuck[k] {
                    // Torque the joint's friction must supply to keep it at rest.
                    let hold = m[k][1 - k] * a[1 - k] - r[k];
                    if hold.abs() > self.stiction[joint[k]] {
                        stuck[k] = false;
                        r[k] += self.stiction[joint[k]].copysign(hold);
                        released = true;
                    }
                }
            }
            if !released {
                break;
            }
        }
        let mut out = [0.0; 2];
        for k in 0..2 {
            let wn = w[k] + a[k] * h;
            out[k] = if w[k] != 0.0 && wn * w[k] < 0.0 && self.sliding(joint[k], w[k]) > 0.0 {
                0.0
            } else {
                wn
            };
        }
        out
    }

    /// Hill-type force-velocity factor (Eq. 2.1 rearranged): v is the shortening velocity.
    #[inline]
    fn force_velocity(&self, v: f64) -> f64 {
        if !self.fv_on {
            return 1.0;
        }
        // (1 - v/vmax) / (1 + v/(c vmax)) with one division: c (vmax - v) / (c vmax + v).
        let cv = self.curvature * self.v_max;
        if v >= 0.0 {
            (self.curvature * (self.v_max - v) / (cv + v)).max(0.0)
        } else {
            let u = -v;
            1.0 + self.eccentric * u / (u + cv)
        }
    }
}

/// The braid's hysteresis state after a length change `dl` (in units of the characteristic
/// length) from `z`: the Bouc-Wen law dz/dl = 1 - |z|^n (beta sgn(dl z) + gamma) with
/// gamma = 1 - beta (Bouc 1967, Wen 1976: A = 1, beta + gamma = 1, so |z| saturates at 1).
/// At beta = 1, n = 1 it is Dahl's model dz/dl = 1 - z sgn(dl), solved exactly; otherwise
/// by [`bouc_wen_exponential`].
#[inline]
fn braid_state(z: f64, dl: f64, beta: f64, n: f64) -> f64 {
    if beta == 1.0 && n == 1.0 {
        let decay = exp_neg(dl.abs());
        return if dl >= 0.0 {
            1.0 - (1.0 - z) * decay
        } else {
            -1.0 + (1.0 + z) * decay
        };
    }
    bouc_wen_exponential(z, dl, beta, n)
}

/// The Bouc-Wen law of [`braid_state`] in the distance to saturation in the direction of
/// motion, u = 1 - sgn(dl) z: du/d|l| = -G(z) u with G = (1 - |z|^n (beta s + gamma)) / u,
/// s = sgn(dl z). G is bounded and positive for beta in [0.5, 1] (n at |z| = 1 while
/// loading, 1 at z = 0, within [0.5, 2] while unloading), so two exponential midpoint steps
/// (u1 = u0 exp(-G(z_mid) |dl|/2) each) keep z in [-1, 1] and moving with the motion for any
/// length change, are smooth in `dl` and the shape (a fixed number of steps: no kinks for a
/// finite-difference Jacobian), exact for Dahl's shape (G = 1) and second order otherwise.
fn bouc_wen_exponential(z: f64, dl: f64, beta: f64, n: f64) -> f64 {
    if dl == 0.0 {
        return z;
    }
    let dir = dl.signum();
    let gamma = 1.0 - beta;
    let g = |z: f64| {
        let u = 1.0 - dir * z;
        let az = z.abs().min(1.0);
        if dir * z > 0.0 {
            // Loading: (1 - |z|^n) / (1 - |z|), its series n - n (n - 1) u / 2 near
            // saturation, where the quotient loses its digits.
            if u < 1e-4 {
                n - 0.5 * n * (n - 1.0) * u
            } else {
                (1.0 - az.powf(n)) / u
            }
        } else {
            (1.0 - az.powf(n) * (gamma - beta)) / u
        }
    };
    let half = 0.25 * dl.abs();
    let mut z = z.clamp(-1.0, 1.0);
    for _ in 0..2 {
        let u0 = 1.0 - dir * z;
        let mid = dir * (1.0 - u0 * exp_neg(g(z) * half));
        z = dir * (1.0 - u0 * exp_neg(g(mid) * 2.0 * half));
    }
    z
}

/// exp(-x) for x >= 0, fast where the inner loop needs it: a Taylor polynomial for tiny x
/// (error below x^5 / 120 < 1e-12 for x < 4e-3), 0 beyond 40 (exp(-40) < 5e-18), else exact.
#[inline]
fn exp_neg(x: f64) -> f64 {
    if x < 4e-3 {
        1.0 - x * (1.0 - x * (0.5 - x * (1.0 / 6.0 - x / 24.0)))
    } else if x > 40.0 {
        0.0
    } else {
        (-x).exp()
    }
}

/// Atmospheric pressure, bar absolute.
const P_ATM: f64 = 1.013;
/// Ratio of specific heats of air, and the critical pressure ratio (2 / (k + 1))^(k / (k - 1))
/// below which an orifice is choked.
const KAPPA_AIR: f64 = 1.4;
const R_CHOKED: f64 = 0.528_281_787_717_174_5;

/// St Venant-Wantzel flow function of an orifice at pressure ratio r = downstream / upstream
/// (absolute), normalised to 1 while choked: sqrt((r^(2/k) - r^((k+1)/k)) / (the same at
/// r = R_CHOKED)) above the critical ratio, 0 at r >= 1.
fn orifice_flow(r: f64) -> f64 {
    if r <= R_CHOKED {
        return 1.0;
    }
    if r >= 1.0 {
        return 0.0;
    }
    let psi = |r: f64| r.powf(2.0 / KAPPA_AIR) - r.powf((KAPPA_AIR + 1.0) / KAPPA_AIR);
    (psi(r) / psi(R_CHOKED)).sqrt()
}

/// The McKibben volume function at contraction k, up to the constant b^3 cos(alpha0) /
/// (4 pi n^2): sin^2(theta) cos(theta) / cos(alpha0) with cos(theta) = cos(alpha0) (1 - k).
fn air_volume(cos2: f64, k: f64) -> f64 {
    let l = 1.0 - k;
    l - cos2 * l * l * l
}

/// Its derivative in k.
fn air_volume_slope(cos2: f64, k: f64) -> f64 {
    let l = 1.0 - k;
    -1.0 + 3.0 * cos2 * l * l
}

impl Params {
    /// Flow factor of the valve at gauge pressure `p` (bar), filling or venting: 1 at 1.5 bar
    /// for both (with vent_ratio 1), so that tau_ms and max_rate keep their meaning there.
    /// Filling: choked flow from the supply, subsonic as p nears it. Venting: the mass flow
    /// is proportional to the upstream (muscle) absolute pressure, subsonic near atmosphere.
    #[inline]
    fn air_flow(&self, p: f64, filling: bool) -> f64 {
        let pa = p.max(0.0) + P_ATM;
        if filling {
            orifice_flow(pa / self.supply_abs)
        } else {
            self.vent_ratio * (pa / (1.5 + P_ATM)) * orifice_flow(P_ATM / pa)
        }
    }

    /// Relative pressure change of muscle `m` over a substep in which its contraction grows
    /// by `dk`, at contraction `k`: -n dV / (V + V_dead), the polytropic law p V^n = const
    /// for the air in muscle and tubing (the valve's flow is the other term).
    #[inline]
    fn air_compression(&self, m: usize, k: f64, dk: f64) -> f64 {
        let v = air_volume(self.cos2_braid, k) + self.dead[m];
        -self.polytropic * air_volume_slope(self.cos2_braid, k) * dk / v
    }
}

/// The full internal state, including what no sensor sees (for tests and diagnosis).
#[derive(Debug, Clone, PartialEq)]
pub struct TrueState {
    pub t: f64,
    pub q: [f64; N_JOINTS],
    pub dq: [f64; N_JOINTS],
    /// True pressures (bar).
    pub p: [f64; N_MUSCLES],
    /// Braid hysteresis state z in [-1, 1].
    pub z: [f64; N_MUSCLES],
    /// Muscle shortening (m); differs from the geometric one while a cable is slack.
    pub x: [f64; N_MUSCLES],
    /// Rubber temperature above ambient (K).
    pub temp: [f64; N_MUSCLES],
    /// Tendon tensions (N) of the last substep.
    pub tension: [f64; N_MUSCLES],
}

/// The pressures at time `at` from a history oldest first whose second entry (if any) is
/// later than `at`: linear between the first two, the first before it.
fn lagged_at(hist: &VecDeque<(f64, [f64; N_MUSCLES])>, at: f64) -> [f64; N_MUSCLES] {
    let (t0, p0) = hist[0];
    match hist.get(1) {
        Some(&(t1, p1)) if at > t0 => {
            let f = (at - t0) / (t1 - t0);
            std::array::from_fn(|m| p0[m] + (p1[m] - p0[m]) * f)
        }
        _ => p0,
    }
}

pub struct SimArm {
    par: Params,
    s: TrueState,
    /// Commands with the time they were issued, oldest first (the transport delay line).
    cmds: VecDeque<(f64, [f64; N_MUSCLES])>,
    /// Pressures with the time they held, oldest first, over the encoders' latency (empty
    /// without it): what the mechanics see.
    lagged: VecDeque<(f64, [f64; N_MUSCLES])>,
    noise: Rng,
    obs: Observation,
    substep_count: u64,
    /// Pressures forced along a line over the current control step (start, end, substep
    /// index), instead of the pneumatics: for predicting the mechanics from measured pressures.
    forced: Option<([f64; N_MUSCLES], [f64; N_MUSCLES], usize)>,
    /// No measurements ([`SimArm::unobserved`]).
    unobserved: bool,
    /// Only the pneumatics are stepped ([`SimArm::pressures_only`]).
    pressures_only: bool,
}

impl SimArm {
    /// A plant at rest: every muscle at mid-range pressure, settled for one second before
    /// `t = 0` so that recordings do not open with a start-up transient.
    pub fn new(cfg: &PlantConfig, seed: u64) -> SimArm {
        let par = Params::new(cfg);
        let mid: [f64; N_MUSCLES] = std::array::from_fn(|m| 0.5 * (par.p_min[m] + par.p_max[m]));
        let x = std::array::from_fn(|m| par.length[m] * par.k0[m] + par.slack);
        let s = TrueState {
            t: 0.0,
            q: [0.0; N_JOINTS],
            dq: [0.0; N_JOINTS],
            p: mid,
            z: [0.0; N_MUSCLES],
            x,
            temp: [0.0; N_MUSCLES],
            tension: [0.0; N_MUSCLES],
        };
        let mut arm = SimArm {
            cmds: VecDeque::from([(f64::NEG_INFINITY, mid)]),
            lagged: VecDeque::new(),
            par,
            s,
            noise: Rng::stream(seed, 0x5e5e),
            obs: Observation::default(),
            substep_count: 0,
            forced: None,
            unobserved: false,
            pressures_only: false,
        };
        let settle = (1.0 / arm.par.period).round() as usize;
        for _ in 0..settle * arm.par.substeps {
            arm.substep();
        }
        arm.s.t = 0.0;
        arm.substep_count = 0;
        arm.cmds = VecDeque::from([(f64::NEG_INFINITY, mid)]);
        // Settled: the pressures have held still for as long as the latency looks back.
        arm.lagged.clear();
        arm.measure();
        arm
    }

    /// The same plant without its sensors: `step` takes no measurement (`observe` keeps
    /// the one at rest, the noise stream stays where it was). For model rollouts, which
    /// read `true_state`; the trajectory is the same bit for bit.
    pub fn unobserved(mut self) -> SimArm {
        self.unobserved = true;
        self
    }

    /// The same plant stepping its pneumatics alone, where they do not depend on the motion
    /// (without `air`'s volume change; with it the plant is returned as it was): the
    /// pressures follow the same path bit for bit, while the angles, velocities and every
    /// mechanical state stay where they are. For fitting the pneumatics to the measured
    /// pressures (the first stage of a calibration) at a fraction of a full step's cost.
    pub fn pressures_only(mut self) -> SimArm {
        self.pressures_only = self.par.polytropic == 0.0;
        self
    }

    /// Whether [`SimArm::pressures_only`] took effect.
    pub fn steps_pressures_only(&self) -> bool {
        self.pressures_only
    }

    pub fn true_state(&self) -> &TrueState {
        &self.s
    }

    /// Re-anchor the observable state to measured values (angles, velocities, pressures),
    /// keeping every unobserved state (braid hysteresis, rubber temperature, tendon slack,
    /// the commands in the delay line). This is how a physics model predicts from measured
    /// data: anchor at a row, then step with the recorded commands.
    pub fn anchor(&mut self, q: &[f64; N_JOINTS], dq: &[f64; N_JOINTS], p: &[f64; N_MUSCLES]) {
        self.s.q = *q;
        self.s.dq = *dq;
        for m in 0..N_MUSCLES {
            self.s.p[m] = p[m].max(0.0);
        }
    }

    /// One control step with the pressures forced to go linearly from `p0` to `p1` (measured
    /// pressures at both ends of the step) instead of following the pneumatics; the command
    /// still enters the delay line. Isolates the mechanics from the pneumatics.
    pub fn step_with_pressures(
        &mut self,
        p_des: &[f64; N_MUSCLES],
        p0: &[f64; N_MUSCLES],
        p1: &[f64; N_MUSCLES],
    ) {
        self.forced = Some((*p0, *p1, 0));
        self.step(p_des);
        self.forced = None;
    }

    /// Forget the commands in the delay line: the valve sees `u` until the next `step`'s
    /// command comes due (the history before a recording starts is unknown).
    pub fn reset_commands(&mut self, u: &[f64; N_MUSCLES]) {
        self.cmds = VecDeque::from([(f64::NEG_INFINITY, *u)]);
    }

    pub fn substep_seconds(&self) -> f64 {
        self.par.h
    }

    fn measure(&mut self) {
        let par = &self.par;
        self.obs.t = self.s.t;
        for j in 0..N_JOINTS {
            let res = par.resolution[j];
            self.obs.q[j] = if res > 0.0 {
                (self.s.q[j] / res).round() * res
            } else {
                self.s.q[j]
            };
        }
        for m in 0..N_MUSCLES {
            // Always draw, so that the noise sequence does not depend on other switches.
            let n = self.noise.normal();
            self.obs.p[m] = self.s.p[m] + par.sigma * n;
        }
    }

    fn substep(&mut self) {
        let par = &self.par;
        let h = par.h;
        let s = &mut self.s;

        // Transport delay: the valve sees the newest command issued at least `delay` ago.
        // A command that falls due inside this substep counts for the part of the substep
        // after it is due (the lag sees the time average), so the response is continuous in
        // the delay rather than stepping on the substep grid; on the grid it is the plain
        // switch.
        let due = s.t - par.delay + 1e-9 * h;
        while self.cmds.len() > 1 && self.cmds[1].0 <= due {
            self.cmds.pop_front();
        }
        let mut u = self.cmds[0].1;
        if self.cmds.len() > 1 && self.cmds[1].0 < due + h {
            let mut avg = [0.0; N_MUSCLES];
            let mut from = 0.0;
            let mut cur = self.cmds[0].1;
            for k in 1..self.cmds.len() {
                let at = (self.cmds[k].0 - due).clamp(0.0, h);
                if at >= h {
                    break;
                }
                for m in 0..N_MUSCLES {
                    avg[m] += cur[m] * (at - from);
                }
                from = at;
                cur = self.cmds[k].1;
            }
            for m in 0..N_MUSCLES {
                u[m] = (avg[m] + cur[m] * (h - from)) / h;
            }
        }

        // Pneumatics: first-order lag (exact over the substep), valve flow-rate limit, and
        // supply cross-talk slowing every filling muscle by the total demanded inflow.
        let p_before = s.p;
        if let Some((p0, p1, k)) = self.forced.as_mut() {
            *k += 1;
            let f = *k as f64 / par.substeps as f64;
            for m in 0..N_MUSCLES {
                s.p[m] = (p0[m] + (p1[m] - p0[m]) * f).max(0.0);
            }
        } else if par.lag_on {
            let mut inflow = 0.0;
            let mut step = [0.0; N_MUSCLES];
            for m in 0..N_MUSCLES {
                let e = u[m] - s.p[m];
                let mut d = e * (1.0 - par.lag_decay[m]);
                let mut limit = par.max_rate * h;
                if par.air_on {
                    // The valve's flow scales the lag's rate and its limit alike; at most
                    // the whole way to the command in one substep.
                    let f = par.air_flow(s.p[m], e > 0.0);
                    d = e * (f * (1.0 - par.lag_decay[m])).min(1.0);
                    limit *= f;
                }
                step[m] = d.clamp(-limit, limit);
                inflow += step[m].max(0.0);
            }
            let fill = 1.0 / (1.0 + par.coupling * inflow / (par.max_rate * h));
            for m in 0..N_MUSCLES {
                let d = if step[m] > 0.0 {
                    step[m] * fill
                } else {
                    step[m]
                };
                s.p[m] = (s.p[m] + d).max(0.0);
            }
            if par.polytropic > 0.0 {
                // The muscle's volume follows its geometric contraction.
                for m in 0..N_MUSCLES {
                    let (j, sgn) = (m / 2, if m % 2 == 0 { 1.0 } else { -1.0 });
                    let len = par.length[m];
                    let k = par.k0[m] + sgn * par.lever[j] * s.q[j] / len;
                    let dk = sgn * par.lever[j] * s.dq[j] * h / len;
                    let pa = s.p[m] + P_ATM;
                    s.p[m] = (s.p[m] + pa * par.air_compression(m, k, dk)).max(0.0);
                }
            }
        } else {
            s.p = u;
        }
        if self.pressures_only {
            // Nothing above read the motion (the volume change is off).
            self.substep_count += 1;
            s.t = self.substep_count as f64 * h;
            return;
        }
        // Encoder latency: the mechanics see the pressures of `encoder_delay` ago (linear
        // between substeps, so continuous in the latency; before the history, its oldest).
        let p_mech = if par.encoder_delay > 0.0 {
            let now = s.t + h;
            self.lagged.push_back((now, s.p));
            let at = now - par.encoder_delay;
            while self.lagged.len() > 1 && self.lagged[1].0 <= at {
                self.lagged.pop_front();
            }
            lagged_at(&self.lagged, at)
        } else {
            s.p
        };

        let mut torque = [0.0; N_JOINTS];
        for j in 0..N_JOINTS {
            for (m, sgn) in [(2 * j, 1.0), (2 * j + 1, -1.0)] {
                let len = par.length[m];
                let xg = len * par.k0[m] + sgn * par.lever[j] * s.q[j];
                let vg = sgn * par.lever[j] * s.dq[j];
                let pa = p_mech[m] * BAR * par.area;
                // Warm rubber: epsilon falls by thermal_contraction per kelvin.
                let warm = (1.0 - par.thermal_contraction * s.temp[m]).max(0.0);
                // Cable slack: the tendon is taut once the muscle has shortened `slack` beyond
                // the geometric shortening (it cannot shorten further). While slack, the
                // unloaded muscle moves towards its free length at most at `free_speed`.
                let (x, v) = if par.slack_on {
                    let taut_at = xg + par.slack;
                    let x = if s.x[m] >= taut_at
                        || par.static_force_warm(pa, taut_at / len, m, warm) > 0.0
                            && s.x[m] + par.free_speed * h >= taut_at
                    {
                        taut_at
                    } else {
                        let free = par.free_shortening(pa, len, m, warm).min(taut_at);
                        let step = par.free_speed * h;
                        s.x[m] + (free - s.x[m]).clamp(-step, step)
                    };
                    let v = if x >= taut_at { vg } else { (x - s.x[m]) / h };
                    (x, v)
                } else {
                    (xg, vg)
                };
                let taut = if x >= xg + par.slack { 1.0 } else { 0.0 };
                s.x[m] = x;
                let mut f = par.static_force_warm(pa, x / len, m, warm);
                f *= (1.0 - par.thermal_coeff * s.temp[m]).max(0.0);
                f *= par.force_velocity(v);
                if par.hyst > 0.0 {
                    // Along the (shortening) length change of this substep, in units of the
                    // characteristic length.
                    s.z[m] = braid_state(s.z[m], -v * h / par.hyst_len, par.hyst_beta, par.hyst_n);
                    f += par.hyst * pa * s.z[m];
                }
                let tension = f.max(0.0) * taut;
                s.tension[m] = tension;
                torque[j] += sgn * par.lever[j] * tension;
                if par.thermal_on {
                    // Heated by pneumatic work and by the air flowing through the port.
                    let power = tension * v.abs();
                    let flow = (s.p[m] - p_before[m]).abs() / h;
                    s.temp[m] += (par.heating * power + par.flow_heating * flow
                        - par.cooling * s.temp[m])
                        * h;
                }
            }
        }

        // Rigid bodies: each joint alone, or joints 1-2 as a planar two-link arm (Params::mass).
        let (mass, bias) = par.mass(&s.q, &s.dq);
        for j in 0..N_JOINTS {
            // Gravity about the upright pose (the forearm's at q1 + q2 when linked), viscous
            // friction and quadratic drag, and an end stop 10 deg beyond the nominal joint
            // range (critically damped spring, one-sided).
            let (q, w) = (s.q[j], s.dq[j]);
            torque[j] += par.gravity(j, &s.q);
            torque[j] -= bias[j];
            torque[j] -= par.damping_torque(j, w);
            let stop = par.limit[j] + 10f64.to_radians();
            if q.abs() > stop {
                let k = 500.0;
                torque[j] -= k * (q - stop.copysign(q)) + 2.0 * (k * mass[j][j]).sqrt() * w;
            }
        }
        let w_new = if par.two_link {
            let mut w = [0.0; N_JOINTS];
            for j in [0, 3] {
                w[j] = par.advance(j, s.dq[j], torque[j], mass[j][j]);
            }
            let pair = par.advance_pair(
                [s.dq[1], s.dq[2]],
                [torque[1], torque[2]],
                [[mass[1][1], mass[1][2]], [mass[2][1], mass[2][2]]],
            );
            (w[1], w[2]) = (pair[0], pair[1]);
            w
        } else {
            std::array::from_fn(|j| par.advance(j, s.dq[j], torque[j], mass[j][j]))
        };
        for (q, w) in s.q.iter_mut().zip(&w_new) {
            *q += w * h;
        }
        s.dq = w_new;
        self.substep_count += 1;
        s.t = self.substep_count as f64 * h;
    }
}

impl Plant for SimArm {
    fn control_period(&self) -> f64 {
        self.par.period
    }

    fn pressure_range(&self) -> ([f64; N_MUSCLES], [f64; N_MUSCLES]) {
        (self.par.p_min, self.par.p_max)
    }

    fn observe(&self) -> &Observation {
        &self.obs
    }

    fn step(&mut self, p_des: &[f64; N_MUSCLES]) -> [f64; N_MUSCLES] {
        // The FPGA bounds desired pressures (thesis 3.3.1): commands are clipped per muscle.
        let applied: [f64; N_MUSCLES] = std::array::from_fn(|m| {
            let x = if p_des[m].is_finite() {
                p_des[m]
            } else {
                self.par.p_min[m]
            };
            x.clamp(self.par.p_min[m], self.par.p_max[m])
        });
        self.cmds.push_back((self.s.t, applied));
        for _ in 0..self.par.substeps {
            self.substep();
        }
        if !self.unobserved {
            self.measure();
        }
        applied
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bouc_wen_integration_matches_closed_forms() {
        // As the plant calls it: a length change in many small pieces.
        let path = |z0: f64, dl: f64, beta: f64, n: f64, pieces: usize| {
            (0..pieces).fold(z0, |z, _| {
                bouc_wen_exponential(z, dl / pieces as f64, beta, n)
            })
        };
        // beta = 1, n = 1 is Dahl's model (G = 1): exact in one call for any length change.
        for &(z0, dl) in &[
            (-0.9, 0.3),
            (0.2, 2.0),
            (-1.0, 5.0),
            (0.7, -0.4),
            (0.0, -30.0),
        ] {
            let exact = braid_state(z0, dl, 1.0, 1.0);
            let bw = bouc_wen_exponential(z0, dl, 1.0, 1.0);
            assert!(
                (bw - exact).abs() < 1e-14,
                "z0 {z0} dl {dl}: {bw} vs {exact}"
            );
        }
        // beta = 1, n = 2 while loading from z0 >= 0: dz/dl = 1 - z^2, z = tanh(l + atanh z0),
        // second order in the piece's length.
        for &(z0, dl) in &[(0.0, 0.5), (0.3, 1.7), (0.9, 0.2), (0.999, 3.0)] {
            let exact = (dl + f64::atanh(z0)).tanh();
            let coarse = (path(z0, dl, 1.0, 2.0, 10) - exact).abs();
            let fine = (path(z0, dl, 1.0, 2.0, 100) - exact).abs();
            assert!(fine < 1e-6, "z0 {z0} dl {dl}: error {fine}");
            assert!(
                fine < coarse / 50.0 || coarse < 1e-12,
                "{coarse} -> {fine}: not second order"
            );
            // And the mirror image (shortening from -z0).
            assert!((path(-z0, -dl, 1.0, 2.0, 100) + exact).abs() < 1e-6);
        }
        // beta = 0.5, n = 1: unloading has gamma - beta = 0, so z moves linearly (dz/dl = 1)
        // until it crosses zero, then loads as 1 - z: from -0.8 over 1.5, 0.8 to zero and
        // then z = 1 - e^-0.7.
        let bw = path(-0.8, 1.5, 0.5, 1.0, 200);
        assert!((bw - (1.0 - (-0.7f64).exp())).abs() < 1e-5, "{bw}");
        // From saturation, a reversal of 0.1: at beta = 0.5 z falls linearly to 0.9, Dahl's
        // twice as fast at first, to -1 + 2 e^-0.1.
        assert!((path(1.0, -0.1, 0.5, 1.0, 10) - 0.9).abs() < 1e-6);
        assert!((braid_state(1.0, -0.1, 1.0, 1.0) - (2.0 * (-0.1f64).exp() - 1.0)).abs() < 1e-12);
        // Any length change in one call: z stays in [-1, 1] and moves with the motion.
        for &n in &[0.5, 1.0, 2.5, 4.0] {
            for &beta in &[0.5, 0.8, 1.0] {
                for &(z0, dl) in &[(0.99, 50.0), (-0.99, -50.0), (1.0, -7.0), (-0.3, 0.01)] {
                    let z = bouc_wen_exponential(z0, dl, beta, n);
                    assert!((-1.0..=1.0).contains(&z), "n {n} beta {beta}: {z}");
                    assert!(
                        (z - z0) * dl >= 0.0,
                        "n {n} beta {beta} z0 {z0} dl {dl}: {z}"
                    );
                }
            }
        }
    }

    #[test]
    fn exp_neg_matches_exp() {
        for i in 0..2000 {
            let x = i as f64 * 1e-4 * (1.0 + i as f64 * 0.05);
            let e = (-x).exp();
            assert!(
                (exp_neg(x) - e).abs() <= 1e-12 * e.max(1e-300) + 1e-17,
                "x = {x}"
            );
        }
    }

    #[test]
    fn the_threshold_holds_back_its_tension_and_a_weak_muscle_pulls_nothing() {
        let mut c = PlantConfig::preset("ideal").unwrap();
        let plain = Params::new(&c);
        // Each muscle's rubber tube holds back its own tension.
        let threshold = [40.0, 0.0, 10.0, 25.0, 60.0, 5.0, 33.0, 1.0];
        let mck = c.effects.get_mut("mckibben").unwrap();
        mck.params.insert("threshold".into(), threshold.to_vec());
        let (eps, rubber) = (mck.params["epsilon"][0], mck.params["rubber_stiffness"][0]);
        let held = Params::new(&c);
        // Chou-Hannaford with the Tondu-Lopez correction, written apart: a = 3 / tan^2(a0),
        // b = 1 / sin^2(a0) at the braid angle a0 = 27.5 deg, less the rubber and threshold.
        let a0 = 27.5f64.to_radians();
        let (a, b) = (3.0 / a0.tan().powi(2), 1.0 / a0.sin().powi(2));
        for (m, &th) in threshold.iter().enumerate() {
            let k0 = c.arm["rest_contraction"][m];
            for p in [0.05, 0.2, 0.5, 1.0, 2.5] {
                let pa = p * BAR * plain.area;
                for k in [0.0, 0.05, 0.1, 0.15] {
                    let law = pa * (a * (1.0 - eps * k).powi(2) - b) - rubber * (k - k0);
                    let want = (law - th).max(0.0);
                    let got = held.static_force(pa, k, m);
                    assert!(
                        (got - want).abs() < 1e-9 * want.max(1.0),
                        "m {m}, p {p}, k {k}"
                    );
                    // Off, the force is the plain law.
                    assert!(
                        (plain.static_force(pa, k, m) - law.max(0.0)).abs()
                            < 1e-9 * law.abs().max(1.0)
                    );
                }
            }
            // At the rest contraction the muscle pulls only above its threshold pressure.
            if th > 0.0 {
                let p_th = th / (BAR * plain.area * (a * (1.0 - eps * k0).powi(2) - b));
                let at = |p: f64| held.static_force(p * BAR * plain.area, k0, m);
                assert_eq!(at(0.99 * p_th), 0.0, "m {m}");
                assert!(at(1.01 * p_th) > 0.0, "m {m}");
            }
        }
    }

    fn air_params() -> Params {
        let mut c = PlantConfig::preset("ideal").unwrap();
        c.set_enabled("air", true).unwrap();
        Params::new(&c)
    }

    #[test]
    fn orifice_flow_is_the_nozzle_equation_choked_below_the_critical_ratio() {
        let k = KAPPA_AIR;
        assert!((R_CHOKED - (2.0 / (k + 1.0)).powf(k / (k - 1.0))).abs() < 1e-15);
        // The isentropic nozzle's mass flow r^(1/k) sqrt(1 - r^((k-1)/k)), written apart and
        // normalised at the critical ratio, where it is largest.
        let nozzle = |r: f64| r.powf(1.0 / k) * (1.0 - r.powf((k - 1.0) / k)).sqrt();
        for i in 1..100 {
            let r = R_CHOKED + (1.0 - R_CHOKED) * i as f64 / 100.0;
            let want = nozzle(r) / nozzle(R_CHOKED);
            assert!((orifice_flow(r) - want).abs() < 1e-12, "r = {r}");
            assert!(
                nozzle(r) < nozzle(R_CHOKED)
                    && nozzle(R_CHOKED - 0.01 * i as f64 / 100.0) < nozzle(R_CHOKED) + 1e-15
            );
        }
        assert_eq!(orifice_flow(0.1), 1.0);
        assert!((orifice_flow(R_CHOKED + 1e-9) - 1.0).abs() < 1e-6);
        assert_eq!(orifice_flow(1.0), 0.0);
    }

    #[test]
    fn air_flow_is_one_at_the_reference_and_venting_slows_towards_atmosphere() {
        let par = air_params();
        assert!((par.air_flow(1.5, true) - 1.0).abs() < 1e-12);
        assert!((par.air_flow(1.5, false) - 1.0).abs() < 1e-12);
        // Venting at 0.3 bar: the mass flow scales with the absolute pressure, and the
        // outflow to atmosphere is subsonic (1.013 / 1.313 above the critical ratio).
        let pa = 0.3 + P_ATM;
        let r: f64 = P_ATM / pa;
        let k = KAPPA_AIR;
        let nozzle = |r: f64| r.powf(1.0 / k) * (1.0 - r.powf((k - 1.0) / k)).sqrt();
        let want = pa / (1.5 + P_ATM) * nozzle(r) / nozzle(R_CHOKED);
        assert!((par.air_flow(0.3, false) - want).abs() < 1e-12);
        assert!(want < 0.5);
        // Filling from 6 bar stays nearly choked below 3 bar.
        assert!(par.air_flow(3.0, true) > 0.99 && par.air_flow(3.0, true) < 1.0);
        assert_eq!(par.air_flow(6.0, true), 0.0);
    }

    #[test]
    fn air_volume_is_the_mckibben_geometry_and_its_slope() {
        let par = air_params();
        let cos0 = par.cos2_braid.sqrt();
        for i in 0..20 {
            let kc = 0.01 * i as f64;
            // V = b^3 sin^2(theta) cos(theta) / (4 pi n^2), cos(theta) = cos(alpha0) (1 - k).
            let theta = (cos0 * (1.0 - kc)).acos();
            let v = theta.sin().powi(2) * theta.cos() / cos0;
            assert!((air_volume(par.cos2_braid, kc) - v).abs() < 1e-12);
            let e = 1e-6;
            let fd = (air_volume(par.cos2_braid, kc + e) - air_volume(par.cos2_braid, kc - e))
                / (2.0 * e);
            assert!((air_volume_slope(par.cos2_braid, kc) - fd).abs() < 1e-8);
        }
        // The muscle grows as it contracts (from rest to 20 % at 27.5 deg).
        assert!(air_volume_slope(par.cos2_braid, 0.2) > 0.0);
    }

    #[test]
    fn air_compression_integrates_to_the_polytropic_law() {
        let par = air_params();
        let (k1, k2, n) = (0.05, 0.15, 20_000);
        let mut pa = 2.0 + P_ATM;
        for i in 0..n {
            let k = k1 + (k2 - k1) * (i as f64 + 0.5) / n as f64;
            pa += pa * par.air_compression(2, k, (k2 - k1) / n as f64);
        }
        // p (V + V_dead)^n = const; the step is Euler in ln p, off by about (ln ratio)^2 / 2n.
        let vol = |k| air_volume(par.cos2_braid, k) + par.dead[2];
        let want = (2.0 + P_ATM) * (vol(k1) / vol(k2)).powf(par.polytropic);
        assert!((pa - want).abs() < 1e-5 * want, "{pa} vs {want}");
        assert!(want < 2.0 + P_ATM);
    }

    #[test]
    fn air_off_is_the_identity_and_on_slows_venting_in_the_plant() {
        let run = |air: bool| {
            let mut c = PlantConfig::preset("ideal").unwrap();
            c.set_enabled("air", air).unwrap();
            let mut arm = SimArm::new(&c, 0);
            let hi = [1.0; N_MUSCLES];
            for _ in 0..100 {
                arm.step(&hi);
            }
            // Vent every muscle to 0.3 bar; the time to fall below 0.4 bar.
            let lo = [0.3; N_MUSCLES];
            (0..200).position(|_| {
                arm.step(&lo);
                arm.true_state().p[2] < 0.4
            })
        };
        let off = run(false).unwrap();
        let on = run(true).unwrap();
        // At 1 bar the vent flow is 0.8 of the reference's, at 0.4 bar about 0.5 (subsonic).
        assert!(on as f64 > 1.4 * off as f64, "venting {on} vs {off} steps");
        // Off, its parameters change nothing.
        let c = PlantConfig::preset("ideal").unwrap();
        let mut c2 = c.clone();
        let air = c2.effects.get_mut("air").unwrap();
        air.params.insert("vent_ratio".into(), vec![5.0]);
        air.params.insert("dead_volume".into(), vec![0.0]);
        let (mut a, mut b) = (SimArm::new(&c, 0), SimArm::new(&c2, 0));
        for i in 0..50 {
            let u = [1.0 + (i % 7) as f64 * 0.3; N_MUSCLES];
            a.step(&u);
            b.step(&u);
        }
        assert_eq!(a.true_state(), b.true_state());
    }

    #[test]
    fn an_unobserved_arm_moves_as_the_observed_one_and_measures_nothing() {
        let mut c = PlantConfig::preset("realistic").unwrap();
        c.set_enabled("pressure_noise", true).unwrap();
        c.set_enabled("quantization", true).unwrap();
        let (mut a, mut b) = (SimArm::new(&c, 4), SimArm::new(&c, 4).unobserved());
        let rest = b.observe().clone();
        for i in 0..80 {
            let u: [f64; N_MUSCLES] = std::array::from_fn(|m| 0.5 + ((i + m) % 5) as f64 * 0.4);
            a.step(&u);
            b.step(&u);
            assert_eq!(a.true_state(), b.true_state());
        }
        // The observed arm's measurement moved with it; the unobserved one kept its first.
        assert_eq!(b.observe(), &rest);
        assert_ne!(a.observe(), &rest);
    }

    #[test]
    fn encoder_latency_shifts_the_angles_and_leaves_the_pressures() {
        // Without `air` the pressures do not depend on the motion, so the arm whose mechanics
        // see them 30 ms late (three control steps) moves as the arm without latency did
        // three steps before, and its pressures are those of the other bit for bit.
        let c = PlantConfig::preset("ideal").unwrap();
        let with = |ms: f64| {
            let mut c = c.clone();
            c.set_enabled("encoder_delay", true).unwrap();
            c.effects
                .get_mut("encoder_delay")
                .unwrap()
                .params
                .insert("delay_ms".into(), vec![ms]);
            SimArm::new(&c, 3)
        };
        let u = |i: usize| -> [f64; N_MUSCLES] {
            std::array::from_fn(|m| 1.5 + 1.2 * ((0.13 * i as f64 + m as f64).sin()))
        };
        // Both held at their start for 10 s: under constant pressures the latency changes
        // nothing, and the arms come to rest (the shift holds from rest).
        let hold = |mut arm: SimArm| {
            let p = arm.true_state().p;
            for _ in 0..1000 {
                arm.step(&p);
            }
            arm
        };
        let (mut a, mut b) = (hold(SimArm::new(&c, 3)), hold(with(30.0)));
        assert_eq!(a.true_state().q, b.true_state().q);
        let (mut qa, mut qb) = (Vec::new(), Vec::new());
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for i in 0..300 {
            a.step(&u(i));
            b.step(&u(i));
            assert_eq!(a.true_state().p, b.true_state().p, "step {i}");
            qa.push(a.true_state().q);
            qb.push(b.true_state().q);
            lo = lo.min(qa[i][1]);
            hi = hi.max(qa[i][1]);
        }
        assert!(hi - lo > 0.1, "the arm moves: {lo}..{hi}");
        for i in 0..297 {
            for j in 0..N_JOINTS {
                let d = (qb[i + 3][j] - qa[i][j]).abs();
                assert!(d < 1e-6, "step {i} joint {j}: {d}");
            }
        }
        // Off the substep grid the motion is continuous in the latency: 0.1 ms more moves the
        // angles by about a hundredth of what a control step (10 ms) does, and not by
        // snapping to the 0.2 ms substeps (where 30.1 would equal 30.0 or 30.2 ms).
        let step_move = (0..299)
            .flat_map(|i| (0..N_JOINTS).map(move |j| (i, j)))
            .map(|(i, j)| (qa[i + 1][j] - qa[i][j]).abs())
            .fold(0.0, f64::max);
        let (mut x0, mut x1, mut x2) = (hold(with(30.0)), hold(with(30.1)), hold(with(30.2)));
        let (mut moved, mut off_grid) = (0.0f64, false);
        for i in 0..300 {
            for arm in [&mut x0, &mut x1, &mut x2] {
                arm.step(&u(i));
            }
            for j in 0..N_JOINTS {
                let (a, b, c) = (
                    x0.true_state().q[j],
                    x1.true_state().q[j],
                    x2.true_state().q[j],
                );
                moved = moved.max((b - a).abs()).max((c - b).abs());
                off_grid |= b != a && b != c;
            }
        }
        assert!(off_grid);
        assert!(
            moved < 0.03 * step_move,
            "{moved} against {step_move} per step"
        );
    }

    #[test]
    fn warm_rubber_contracts_further_as_its_closed_form() {
        // With epsilon times `warm`, the law's change is p A0 a ((1 - eps w k)^2 - (1 - eps k)^2):
        // a contracted muscle pulls more, a stretched one less.
        let par = Params::new(&PlantConfig::preset("ideal").unwrap());
        assert_eq!(par.mck_scale, 1.0);
        let (pa, w) = (2.0 * BAR * par.area, 0.9);
        for (k, more) in [(0.15, true), (-0.02, false)] {
            let (cold, warm) = (
                par.static_force(pa, k, 0),
                par.static_force_warm(pa, k, 0, w),
            );
            let want = pa * par.a * ((1.0 - par.eps * w * k).powi(2) - (1.0 - par.eps * k).powi(2));
            assert!(
                (warm - cold - want).abs() < 1e-9 * cold,
                "k {k}: {cold} -> {warm}"
            );
            assert_eq!(warm > cold, more, "k {k}");
        }
    }

    #[test]
    fn flow_heating_integrates_the_pressure_change() {
        // No work heating, no cooling to speak of: each muscle's temperature is flow_heating
        // times the total variation of its pressure (the lag is monotone within a step).
        let run = |flow: f64| {
            let mut c = PlantConfig::preset("ideal").unwrap();
            c.set_enabled("thermal", true).unwrap();
            let th = c.effects.get_mut("thermal").unwrap();
            th.params.insert("heating".into(), vec![0.0]);
            th.params.insert("flow_heating".into(), vec![flow]);
            th.params.insert("time_constant".into(), vec![1e5]);
            let mut arm = SimArm::new(&c, 0);
            let mut tv = [0.0; N_MUSCLES];
            let mut p = arm.true_state().p;
            for i in 0..600 {
                let u = [if (i / 30) % 2 == 0 { 2.5 } else { 0.5 }; N_MUSCLES];
                arm.step(&u);
                let now = arm.true_state().p;
                for m in 0..N_MUSCLES {
                    tv[m] += (now[m] - p[m]).abs();
                }
                p = now;
            }
            (arm.true_state().temp, tv)
        };
        let (temp, tv) = run(2.0);
        for m in 0..N_MUSCLES {
            assert!(tv[m] > 10.0, "the pressure moves ({} bar)", tv[m]);
            let want = 2.0 * tv[m];
            assert!(
                (temp[m] - want).abs() < 1e-3 * want,
                "muscle {m}: {} K vs {want}",
                temp[m]
            );
        }
        assert_eq!(run(0.0).0, [0.0; N_MUSCLES]);
    }

    fn two_link_params(friction: bool) -> Params {
        let mut c = PlantConfig::preset("ideal").unwrap();
        c.set_enabled("two_link", true).unwrap();
        c.set_enabled("friction", friction).unwrap();
        c.arm.insert("substep_ms".into(), vec![0.05]);
        Params::new(&c)
    }

    /// Kinetic energy 1/2 dq' M dq of the pair, with `Params::mass`.
    fn kinetic(par: &Params, q: &[f64; 4], dq: &[f64; 4]) -> f64 {
        let (m, _) = par.mass(q, dq);
        let mut e = 0.0;
        for a in 1..3 {
            for b in 1..3 {
                e += 0.5 * dq[a] * m[a][b] * dq[b];
            }
        }
        e
    }

    #[test]
    fn two_link_bias_is_the_christoffel_form_of_its_mass_matrix() {
        // h = dM/dt dq - d/dq (1/2 dq' M dq), both by central differences of M alone.
        let par = two_link_params(false);
        let mut rng = Rng::stream(7, 1);
        for _ in 0..20 {
            let mut q = [0.0; 4];
            let mut dq = [0.0; 4];
            for j in 1..3 {
                q[j] = rng.uniform() * 3.0 - 1.5;
                dq[j] = rng.uniform() * 8.0 - 4.0;
            }
            let (_, h) = par.mass(&q, &dq);
            let eps = 1e-6;
            for i in 1..3 {
                // d/dt (M dq)_i at fixed dq, minus the gradient of the kinetic energy.
                let mut qp = q;
                let mut qm = q;
                for j in 1..3 {
                    qp[j] += eps * dq[j];
                    qm[j] -= eps * dq[j];
                }
                let (mp, _) = par.mass(&qp, &dq);
                let (mm, _) = par.mass(&qm, &dq);
                let mdot: f64 = (1..3)
                    .map(|b| (mp[i][b] - mm[i][b]) / (2.0 * eps) * dq[b])
                    .sum();
                let (mut qa, mut qb) = (q, q);
                qa[i] += eps;
                qb[i] -= eps;
                let grad = (kinetic(&par, &qa, &dq) - kinetic(&par, &qb, &dq)) / (2.0 * eps);
                let want = mdot - grad;
                assert!(
                    (h[i] - want).abs() < 1e-6 * (1.0 + want.abs()),
                    "h{i} {} vs {want}",
                    h[i]
                );
            }
            assert_eq!((h[0], h[3]), (0.0, 0.0));
        }
    }

    #[test]
    fn drag_decelerates_as_its_closed_form_and_opposes_either_direction() {
        // I dw/dt = -c w |w| alone: w(t) = w0 / (1 + c |w0| t / I).
        let mut par = two_link_params(false);
        par.damping = [0.0; N_JOINTS];
        par.drag = [0.0, 0.0, 0.0, 0.004];
        let inertia = 0.008;
        for w0 in [6.0, -6.0] {
            let mut w = w0;
            let steps = (1.0 / par.h).round() as usize;
            for _ in 0..steps {
                w = par.advance(3, w, -par.damping_torque(3, w), inertia);
            }
            let t = steps as f64 * par.h;
            let want = w0 / (1.0 + par.drag[3] * w0.abs() * t / inertia);
            assert!(
                (w - want).abs() < 1e-3 * w0.abs(),
                "w0 {w0}: {w} rad/s after {t} s, closed form {want}"
            );
            assert!(
                w.abs() < 0.5 * w0.abs() && w * w0 > 0.0,
                "it slows without reversing"
            );
        }
    }

    #[test]
    fn two_link_swing_under_gravity_conserves_energy() {
        // No muscles, no damping: E = T + mgl1 cos q1 + mgl2 cos(q1 + q2) (q = 0 upright).
        let par = two_link_params(false);
        let mut q = [0.0, 0.4, -0.9, 0.0];
        let mut dq = [0.0, 1.0, -2.0, 0.0];
        let energy = |q: &[f64; 4], dq: &[f64; 4]| {
            kinetic(&par, q, dq) + par.mgl[1] * q[1].cos() + par.mgl[2] * (q[1] + q[2]).cos()
        };
        let e0 = energy(&q, &dq);
        let mut moved = 0.0f64;
        for _ in 0..(1.0 / par.h) as usize {
            let (m, bias) = par.mass(&q, &dq);
            let tau = [par.gravity(1, &q) - bias[1], par.gravity(2, &q) - bias[2]];
            let w = par.advance_pair(
                [dq[1], dq[2]],
                tau,
                [[m[1][1], m[1][2]], [m[2][1], m[2][2]]],
            );
            (dq[1], dq[2]) = (w[0], w[1]);
            q[1] += dq[1] * par.h;
            q[2] += dq[2] * par.h;
            moved = moved.max((q[1] - 0.4).abs());
        }
        let e1 = energy(&q, &dq);
        assert!(moved > 0.5, "the arm swings ({moved} rad)");
        assert!((e1 - e0).abs() < 2e-3 * par.mgl[1], "energy {e0} -> {e1}");
    }

    #[test]
    fn two_link_friction_holds_below_breakaway_and_slides_above() {
        let par = two_link_params(true);
        let m = {
            let (m, _) = par.mass(&[0.0; 4], &[0.0; 4]);
            [[m[1][1], m[1][2]], [m[2][1], m[2][2]]]
        };
        let (s1, s2) = (par.stiction[1], par.stiction[2]);
        // Both at rest under torques below breakaway: both stay.
        assert_eq!(
            par.advance_pair([0.0, 0.0], [0.5 * s1, -0.5 * s2], m),
            [0.0, 0.0]
        );
        // A large shoulder torque breaks the shoulder away; the elbow, held by its
        // stiction against the coupling, stays if the holding torque is small enough.
        let w = par.advance_pair([0.0, 0.0], [s1 + 0.01, 0.0], m);
        assert!(w[0] > 0.0);
        let hold = m[1][0] * (0.01 / m[0][0]);
        assert!(hold < s2);
        assert_eq!(w[1], 0.0);
        // Free of friction, the same torques give the unconstrained solution.
        let free = two_link_params(false);
        let w = free.advance_pair([0.0, 0.0], [0.3, 0.0], m);
        let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
        assert!((w[0] - m[1][1] * 0.3 / det * free.h).abs() < 1e-15);
        assert!((w[1] + m[0][1] * 0.3 / det * free.h).abs() < 1e-15);
        // A sliding joint decelerated by friction stops instead of reversing.
        let w = par.advance_pair([1e-6, 0.0], [0.0, 0.0], m);
        assert_eq!(w[0], 0.0);
    }
}
