//! The arm's parameters: their nominal values, the per-seed draw within ±30 % (or the stated
//! narrower spread), the parameters of the hidden effects, and their listing in the CSV's
//! comment lines. Every value and its source is in the module doc of `main.rs`.

use crate::rng::Rng;

/// The hidden effects, in the order of their strengths everywhere (`Strengths`).
pub const EFFECTS: [&str; 8] = [
    "delay",
    "sensor_delay",
    "hysteresis",
    "friction",
    "thermal",
    "slack",
    "crosstalk",
    "viscous_extra",
];
pub const DELAY: usize = 0;
pub const SENSOR_DELAY: usize = 1;
pub const HYSTERESIS: usize = 2;
pub const FRICTION: usize = 3;
pub const THERMAL: usize = 4;
pub const SLACK: usize = 5;
pub const CROSSTALK: usize = 6;
pub const VISCOUS_EXTRA: usize = 7;

/// Strength multiplier of each hidden effect (0 = off, the exact identity).
pub type Strengths = [f64; 8];

/// One arm: every drawn parameter (SI units unless the name says otherwise).
#[derive(Clone, Debug)]
pub struct Arm {
    // Mechanics.
    pub radius: [f64; 4],
    pub damping: [f64; 4],
    pub inertia0: f64,
    pub inertia3: f64,
    pub l1: f64,
    pub m1: f64,
    pub d1: f64,
    pub m2: f64,
    pub d2: f64,
    pub m_end: f64,
    pub l_end: f64,
    // Muscles.
    pub length: [f64; 8],
    pub pretension: [f64; 8],
    pub area: [f64; 8],
    pub kappa_inf: [f64; 8],
    pub p_kappa: [f64; 8],
    pub lock: [f64; 8],
    pub fv_c: [f64; 8],
    pub fv_v0: [f64; 8],
    // Pneumatics.
    pub fill: [f64; 8],
    pub vent: [f64; 8],
    pub gain: [f64; 8],
    // Sensors.
    pub enc_phase: [f64; 4],
    // Hidden effects (used only when switched on).
    pub delay_ms: f64,
    pub sensor_delay_ms: f64,
    pub bw_h: [f64; 8],
    pub bw_x0: [f64; 8],
    pub bw_beta: [f64; 8],
    pub bw_n: [f64; 8],
    pub coulomb: [f64; 4],
    pub stiction: [f64; 4],
    pub v_stribeck: [f64; 4],
    pub heat: [f64; 8],
    pub tau_thermal: [f64; 8],
    pub c_temp: [f64; 8],
    pub play: [f64; 8],
    pub c_rubber: [f64; 8],
    pub k_supply: f64,
    pub tau_supply: f64,
    pub quad: [f64; 4],
}

/// Draws around nominal values; with `nominal` every draw returns its centre.
struct Draw {
    rng: Rng,
    nominal: bool,
}

impl Draw {
    /// `nominal * (1 + spread * U(-1, 1))`.
    fn f(&mut self, nominal: f64, spread: f64) -> f64 {
        let u = self.rng.range(-1.0, 1.0);
        if self.nominal {
            nominal
        } else {
            nominal * (1.0 + spread * u)
        }
    }
    /// Uniform in [a, b); the midpoint when nominal.
    fn between(&mut self, a: f64, b: f64) -> f64 {
        let u = self.rng.range(a, b);
        if self.nominal {
            0.5 * (a + b)
        } else {
            u
        }
    }
    fn each<const N: usize>(&mut self, nominal: [f64; N], spread: f64) -> [f64; N] {
        nominal.map(|v| self.f(v, spread))
    }
}

const SHORT: f64 = 0.6; // m, joints 1-3 (thesis 2.2.3)
const LONG: f64 = 1.0; // m, joint 0

impl Arm {
    /// The arm of `seed` (stream 1 of the generator); `nominal` switches the draw off.
    pub fn draw(seed: u64, nominal: bool) -> Arm {
        let mut d = Draw {
            rng: Rng::new(seed, 1),
            nominal,
        };
        let radius = d.each([0.037; 4], 0.2);
        let damping = d.each([0.02, 0.05, 0.03, 0.02], 0.3);
        let inertia0 = d.f(0.045, 0.3);
        let inertia3 = d.f(0.008, 0.3);
        let m1 = d.f(0.20, 0.3);
        let d1 = d.f(0.16, 0.2);
        let m2 = d.f(0.25, 0.3);
        let d2 = d.f(0.12, 0.2);
        let m_end = d.f(0.12, 0.3);
        let l_end = d.f(0.45, 0.2);
        let length = d.each([LONG, LONG, SHORT, SHORT, SHORT, SHORT, SHORT, SHORT], 0.1);
        let pretension = d.each([0.05; 8], 0.3);
        // The pair shares most of its force gain (same batch, same valve); the muscles of a
        // pair differ by at most 8 %, so the product stays within ±30 %.
        let pair = d.each([2.0e-3; 4], 0.2);
        let mut area = [0.0; 8];
        for (i, a) in area.iter_mut().enumerate() {
            *a = d.f(pair[i / 2], 0.08);
        }
        let kappa_inf = d.each([0.25; 8], 0.2);
        let p_kappa = d.each([1.0; 8], 0.3);
        let lock = d.each([3.0e5; 8], 0.3);
        let fv_c = d.each([0.3; 8], 0.3);
        let fv_v0 = d.each([0.5; 8], 0.3);
        // ±20 % each, so that venting (1.6 x nominal) is always faster than filling.
        let fill_nominal = [11.0, 11.0, 13.0, 13.0, 13.0, 13.0, 13.0, 13.0];
        let fill = d.each(fill_nominal, 0.2);
        let vent = d.each(fill_nominal.map(|f| 1.6 * f), 0.2);
        let gain = d.each([2.5; 8], 0.3);
        let mut enc_phase = [0.0; 4];
        for e in &mut enc_phase {
            *e = d.between(0.0, 1.0);
        }
        let delay_ms = d.between(15.0, 25.0);
        let sensor_delay_ms = d.between(4.0, 9.0);
        let bw_h = d.each([0.015; 8], 0.3);
        let bw_x0 = d.each([1.0e-3; 8], 0.3);
        let mut bw_beta = [0.0; 8];
        let mut bw_n = [0.0; 8];
        for i in 0..8 {
            bw_beta[i] = d.between(0.5, 0.9);
            bw_n[i] = d.between(1.0, 2.0);
        }
        let coulomb = d.each([0.03, 0.05, 0.18, 0.14], 0.3);
        let mut stiction = [0.0; 4];
        for (s, c) in stiction.iter_mut().zip(&coulomb) {
            *s = c * d.between(1.3, 1.7);
        }
        let v_stribeck = d.each([0.1; 4], 0.3);
        let heat = d.each([0.2; 8], 0.3);
        let tau_thermal = d.each([40.0; 8], 0.3);
        let c_temp = d.each([0.01; 8], 0.3);
        let play = d.each([1.5e-3; 8], 0.3);
        let c_rubber = d.each([40.0; 8], 0.3);
        let k_supply = d.f(1.0, 0.3);
        let tau_supply = d.f(0.15, 0.3);
        let quad = d.each([0.004, 0.006, 0.006, 0.003], 0.3);
        Arm {
            radius,
            damping,
            inertia0,
            inertia3,
            l1: 0.405,
            m1,
            d1,
            m2,
            d2,
            m_end,
            l_end,
            length,
            pretension,
            area,
            kappa_inf,
            p_kappa,
            lock,
            fv_c,
            fv_v0,
            fill,
            vent,
            gain,
            enc_phase,
            delay_ms,
            sensor_delay_ms,
            bw_h,
            bw_x0,
            bw_beta,
            bw_n,
            coulomb,
            stiction,
            v_stribeck,
            heat,
            tau_thermal,
            c_temp,
            play,
            c_rubber,
            k_supply,
            tau_supply,
            quad,
        }
    }

    /// `# name = value(s) unit` lines for the CSV header.
    pub fn describe(&self) -> Vec<String> {
        fn l(name: &str, unit: &str, v: &[f64]) -> String {
            let vals: Vec<String> = v.iter().map(|x| format!("{x:.5}")).collect();
            if vals.len() == 1 {
                format!("# {name} = {} {unit}", vals[0])
            } else {
                format!("# {name} = [{}] {unit}", vals.join(", "))
            }
        }
        vec![
            l("arm.pulley_radius", "m", &self.radius),
            l("arm.damping", "N m s/rad", &self.damping),
            l("arm.inertia_joint0", "kg m^2", &[self.inertia0]),
            l("arm.inertia_joint3", "kg m^2", &[self.inertia3]),
            l("arm.upper_link_length", "m", &[self.l1]),
            l("arm.upper_link_mass", "kg", &[self.m1]),
            l("arm.upper_link_com", "m", &[self.d1]),
            l("arm.forearm_mass", "kg", &[self.m2]),
            l("arm.forearm_com", "m", &[self.d2]),
            l("arm.end_mass", "kg", &[self.m_end]),
            l("arm.end_distance", "m", &[self.l_end]),
            l("muscle.rest_length", "m", &self.length),
            l("muscle.pretension", "1", &self.pretension),
            l("muscle.force_area", "m^2", &self.area),
            l("muscle.kappa_inf", "1", &self.kappa_inf),
            l("muscle.p_kappa", "bar", &self.p_kappa),
            l("muscle.lock_stiffness", "N", &self.lock),
            l("muscle.fv_c", "1", &self.fv_c),
            l("muscle.fv_v0", "m/s", &self.fv_v0),
            l("valve.fill_rate", "bar/s", &self.fill),
            l("valve.vent_rate", "bar/s", &self.vent),
            l("valve.gain", "1/bar", &self.gain),
            l("encoder.phase", "counts", &self.enc_phase),
            l("delay.ms", "ms", &[self.delay_ms]),
            l("sensor_delay.ms", "ms", &[self.sensor_delay_ms]),
            l("hysteresis.h", "1", &self.bw_h),
            l("hysteresis.x0", "m", &self.bw_x0),
            l("hysteresis.beta", "1", &self.bw_beta),
            l("hysteresis.n", "1", &self.bw_n),
            l("friction.coulomb", "N m", &self.coulomb),
            l("friction.stiction", "N m", &self.stiction),
            l("friction.v_stribeck", "rad/s", &self.v_stribeck),
            l("thermal.heating", "K/bar", &self.heat),
            l("thermal.time_constant", "s", &self.tau_thermal),
            l("thermal.c_temp", "1/K", &self.c_temp),
            l("slack.play", "m", &self.play),
            l("slack.c_rubber", "N s/m", &self.c_rubber),
            l("crosstalk.k_supply", "1", &[self.k_supply]),
            l("crosstalk.tau_supply", "s", &[self.tau_supply]),
            l("viscous_extra.quad", "N m s^2/rad^2", &self.quad),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::Arm;

    #[test]
    fn draws_stay_within_30_percent_and_differ_by_seed() {
        let n = Arm::draw(0, true);
        for seed in 0..50 {
            let a = Arm::draw(seed, false);
            let pairs: Vec<(&[f64], &[f64])> = vec![
                (&a.radius, &n.radius),
                (&a.damping, &n.damping),
                (&a.length, &n.length),
                (&a.pretension, &n.pretension),
                (&a.area, &n.area),
                (&a.kappa_inf, &n.kappa_inf),
                (&a.fill, &n.fill),
                (&a.gain, &n.gain),
                (&a.coulomb, &n.coulomb),
                (&a.quad, &n.quad),
            ];
            for (x, y) in pairs {
                for (xi, yi) in x.iter().zip(y) {
                    assert!((xi / yi - 1.0).abs() <= 0.3 + 1e-12, "{xi} vs {yi}");
                }
            }
            for v in [a.inertia0 / n.inertia0, a.m1 / n.m1, a.m_end / n.m_end] {
                assert!((v - 1.0).abs() <= 0.3);
            }
            assert!((15.0..25.0).contains(&a.delay_ms));
        }
        assert_ne!(Arm::draw(1, false).area, Arm::draw(2, false).area);
        assert_ne!(Arm::draw(1, false).delay_ms, Arm::draw(2, false).delay_ms);
    }
}
