//! PID with feedforward (Eqs. 2.2-2.4) and the adapted symmetrical co-contraction mapping
//! (Eq. 2.6), one independent controller per joint as in thesis 2.3.1.
//!
//! Sign convention: the thesis writes the feedback on q~ = q - q_des with gains that absorb
//! the sign; here the error is e = q_des - q and all gains are positive for a stable loop,
//! because joint j turns positive when its agonist (muscle 2j) is pressurised.

use serde::{Deserialize, Serialize};

use super::reference::RefPoint;
use crate::data::{N_JOINTS, N_MUSCLES};

/// theta_i = [kP, kD, kI, kpos, kvel, kacc, p0] of Eq. 2.20.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct JointGains {
    pub kp: f64,
    pub kd: f64,
    pub ki: f64,
    pub kpos: f64,
    pub kvel: f64,
    pub kacc: f64,
    pub p0: f64,
}

impl JointGains {
    pub fn to_array(self) -> [f64; 7] {
        [
            self.kp, self.kd, self.ki, self.kpos, self.kvel, self.kacc, self.p0,
        ]
    }

    pub fn from_array(a: [f64; 7]) -> Self {
        JointGains {
            kp: a[0],
            kd: a[1],
            ki: a[2],
            kpos: a[3],
            kvel: a[4],
            kacc: a[5],
            p0: a[6],
        }
    }
}

/// Hand-tuned parameters (theta_man of Algorithm 1) for the simulated arm's default plant:
/// stable on the sines, triangles and the hit with both presets (kP = 1.5 already makes the
/// triangle references oscillate on the realistic plant: bounded instabilities).
pub fn hand_tuned() -> [JointGains; N_JOINTS] {
    let g = |kp, kd, ki, kpos, p0| JointGains {
        kp,
        kd,
        ki,
        kpos,
        kvel: 0.03,
        kacc: 0.0,
        p0,
    };
    [
        g(1.0, 0.04, 1.0, 0.7, 0.5),
        g(1.0, 0.04, 1.0, 0.7, 0.5),
        g(1.0, 0.04, 1.0, 0.7, 0.5),
        g(1.0, 0.04, 1.0, 0.7, 0.5),
    ]
}

/// Gains from TOML: `joint_0 = [kP, kD, kI, kpos, kvel, kacc, p0]` ... `joint_3`; joints not
/// named keep their hand-tuned values.
pub fn gains_from_toml(text: &str) -> Result<[JointGains; N_JOINTS], GainsError> {
    let table: toml::Table =
        toml::from_str(text).map_err(|e| GainsError::Toml(e.message().to_string()))?;
    let mut g = hand_tuned();
    for (k, v) in &table {
        let j = k
            .strip_prefix("joint_")
            .and_then(|j| j.parse::<usize>().ok())
            .filter(|&j| j < N_JOINTS)
            .ok_or_else(|| GainsError::UnknownKey(k.clone()))?;
        let a = v
            .as_array()
            .filter(|a| a.len() == 7)
            .ok_or_else(|| GainsError::NotSeven(k.clone()))?;
        let mut x = [0.0; 7];
        for (i, e) in a.iter().enumerate() {
            x[i] = e
                .as_float()
                .or_else(|| e.as_integer().map(|i| i as f64))
                .filter(|x| x.is_finite())
                .ok_or_else(|| GainsError::NotNumbers(k.clone()))?;
        }
        if !(0.0..=1.0).contains(&x[6]) {
            return Err(GainsError::P0(k.clone()));
        }
        g[j] = JointGains::from_array(x);
    }
    Ok(g)
}

/// The gains file `gains_from_toml` reads: `joint_J = [kP, kD, kI, kpos, kvel, kacc, p0]`
/// per joint, each f64 in its shortest round-trip form.
pub fn gains_to_toml(g: &[JointGains; N_JOINTS]) -> String {
    let mut s = String::from("# theta = [kP, kD, kI, kpos, kvel, kacc, p0] per joint (Eq. 2.20)\n");
    for (j, g) in g.iter().enumerate() {
        let a = g.to_array().map(|x| format!("{x:?}"));
        s += &format!("joint_{j} = [{}]\n", a.join(", "));
    }
    s
}

/// The gains of a gains file (`pam record --gains`, `pam tune-bo --gains`), its path in
/// the error.
pub fn read_gains(path: &std::path::Path) -> Result<[JointGains; N_JOINTS], GainsError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| GainsError::Read {
        file: file.clone(),
        why: e.to_string(),
    })?;
    gains_from_toml(&text).map_err(|error| GainsError::InFile {
        file,
        error: Box::new(error),
    })
}

/// Why a gains file gave no gains.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum GainsError {
    #[error("{0}")]
    Toml(String),
    #[error("unknown key `{0}` (expected joint_0 .. joint_3)")]
    UnknownKey(String),
    #[error("`{0}` must be [kP, kD, kI, kpos, kvel, kacc, p0]")]
    NotSeven(String),
    #[error("`{0}` must hold numbers")]
    NotNumbers(String),
    #[error("`{0}`: p0 must be in [0, 1]")]
    P0(String),
    #[error("{file}: cannot read: {why}")]
    Read { file: String, why: String },
    #[error("{file}: {error}")]
    InFile {
        file: String,
        error: Box<GainsError>,
    },
}

/// sat(x, lo, hi) of Fig. 2.6.
pub fn sat(x: f64, lo: f64, hi: f64) -> f64 {
    x.clamp(lo, hi)
}

/// Eq. 2.6: the pressures of an antagonistic pair from a scalar control signal u and the
/// co-contraction p0, within each muscle's range. Returns (p_a, p_b).
pub fn co_contraction(u: f64, p0: f64, range_a: (f64, f64), range_b: (f64, f64)) -> (f64, f64) {
    let c = 0.5 - sat((p0 - 0.5).abs(), 0.0, 0.5);
    let s = sat(u, -1.0, 1.0);
    let pa = (range_a.1 - range_a.0) * (p0 + c * s) + range_a.0;
    let pb = (range_b.1 - range_b.0) * (p0 - c * s) + range_b.0;
    (pa, pb)
}

/// Per-joint PID + feedforward state.
#[derive(Debug, Clone)]
pub struct Pid {
    pub gains: [JointGains; N_JOINTS],
    p_min: [f64; N_MUSCLES],
    p_max: [f64; N_MUSCLES],
    dt: f64,
    integral: [f64; N_JOINTS],
    prev_q: Option<[f64; N_JOINTS]>,
    /// The scalar control signals u of the last step (before saturation), for L_act (Eq. 2.17).
    pub last_u: [f64; N_JOINTS],
    dither: Option<Dither>,
}

/// Exploration added to the commands (`Pid::with_dither`): per joint a random offset
/// `N(0, sigma)` bar, held for a random 50-300 ms, added to the agonist's command and
/// subtracted from the antagonist's (the sum, the co-contraction, unchanged), then clipped
/// to the pressure ranges. In data for a model of the arm this separates the effect of a
/// command from the feedback that chose it: without it a PID's command is nearly a function
/// of the state it saw, and a model cannot tell what the command itself does.
#[derive(Debug, Clone)]
struct Dither {
    sigma: f64,
    seed: u64,
    /// Offsets drawn so far (each draw has its own stream: the generator is not `Clone`).
    draws: u64,
    offset: [f64; N_JOINTS],
    /// Steps left before each joint draws a new offset.
    left: [usize; N_JOINTS],
}

impl Dither {
    fn next(&mut self, dt: f64) -> [f64; N_JOINTS] {
        for j in 0..N_JOINTS {
            if self.left[j] == 0 {
                let mut rng = crate::rng::Rng::stream(self.seed, 0xd17e_0000 + self.draws);
                self.draws += 1;
                self.offset[j] = self.sigma * rng.normal();
                let hold = 0.05 + 0.25 * rng.uniform();
                self.left[j] = ((hold / dt).round() as usize).max(1);
            }
            self.left[j] -= 1;
        }
        self.offset
    }
}

impl Pid {
    pub fn new(
        gains: [JointGains; N_JOINTS],
        range: ([f64; N_MUSCLES], [f64; N_MUSCLES]),
        dt: f64,
    ) -> Self {
        Pid {
            gains,
            p_min: range.0,
            p_max: range.1,
            dt,
            integral: [0.0; N_JOINTS],
            prev_q: None,
            last_u: [0.0; N_JOINTS],
            dither: None,
        }
    }

    /// The same controller with exploration of `sigma` bar added to its commands (see
    /// `Dither`), drawn from `seed`; `sigma` 0 adds none.
    pub fn with_dither(mut self, sigma: f64, seed: u64) -> Self {
        self.dither = (sigma > 0.0).then_some(Dither {
            sigma,
            seed,
            draws: 0,
            offset: [0.0; N_JOINTS],
            left: [0; N_JOINTS],
        });
        self
    }

    /// One control step from measured angles and the reference; returns desired pressures.
    pub fn step(&mut self, q: &[f64; N_JOINTS], r: &RefPoint) -> [f64; N_MUSCLES] {
        // Velocity from encoder angles by a backward difference: the robot measures no velocity.
        let dq: [f64; N_JOINTS] = match self.prev_q {
            Some(prev) => std::array::from_fn(|j| (q[j] - prev[j]) / self.dt),
            None => [0.0; N_JOINTS],
        };
        self.prev_q = Some(*q);
        let mut out = [0.0; N_MUSCLES];
        for j in 0..N_JOINTS {
            let g = &self.gains[j];
            let e = r.q[j] - q[j];
            self.integral[j] += e * self.dt;
            let u_fb = g.kp * e + g.kd * (r.dq[j] - dq[j]) + g.ki * self.integral[j]; // Eq. 2.3
            let u_ff = g.kpos * r.q[j] + g.kvel * r.dq[j] + g.kacc * r.ddq[j]; // Eq. 2.4
            let u = u_fb + u_ff; // Eq. 2.2
            self.last_u[j] = u;
            let (a, b) = (2 * j, 2 * j + 1);
            let (pa, pb) = co_contraction(
                u,
                g.p0,
                (self.p_min[a], self.p_max[a]),
                (self.p_min[b], self.p_max[b]),
            );
            out[a] = pa;
            out[b] = pb;
        }
        if let Some(d) = &mut self.dither {
            let off = d.next(self.dt);
            for j in 0..N_JOINTS {
                let (a, b) = (2 * j, 2 * j + 1);
                out[a] = (out[a] + off[j]).clamp(self.p_min[a], self.p_max[a]);
                out[b] = (out[b] - off[j]).clamp(self.p_min[b], self.p_max[b]);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The dither moves each pair's commands in opposite directions by held offsets of the
    /// asked size, and none without it.
    #[test]
    fn dither_is_held_antagonistic_and_of_its_size() {
        let range = ([0.0; N_MUSCLES], [3.0; N_MUSCLES]);
        let mut plain = Pid::new(hand_tuned(), range, 0.01);
        let mut dithered = Pid::new(hand_tuned(), range, 0.01).with_dither(0.2, 4);
        let r = RefPoint::default();
        let q = [0.0; N_JOINTS];
        let mut offsets = Vec::new();
        for _ in 0..20_000 {
            let (a, b) = (plain.step(&q, &r), dithered.step(&q, &r));
            let da = b[0] - a[0];
            assert!(
                (da + (b[1] - a[1])).abs() < 1e-12,
                "not antagonistic: {a:?} {b:?}"
            );
            offsets.push(da);
        }
        let changes = offsets.windows(2).filter(|w| w[0] != w[1]).count();
        // Held 50-300 ms (mean 175 ms = 17.5 steps): about 1140 changes in 20 000 steps.
        assert!((900..1400).contains(&changes), "{changes} changes");
        let sd = (offsets.iter().map(|x| x * x).sum::<f64>() / offsets.len() as f64).sqrt();
        assert!((sd - 0.2).abs() < 0.03, "sd {sd}");
        let mut none = Pid::new(hand_tuned(), range, 0.01).with_dither(0.0, 4);
        let mut plain = Pid::new(hand_tuned(), range, 0.01);
        assert_eq!(none.step(&q, &r), plain.step(&q, &r));
    }

    /// The gains file written is the one read: every f64 bit back, for every joint.
    #[test]
    fn gains_file_round_trips() {
        let mut g = hand_tuned();
        g[2] = JointGains::from_array([0.1 + 0.2, 1.0 / 3.0, 1e-300, 7.0, 0.0, 2.5e-7, 0.625]);
        let text = gains_to_toml(&g);
        let back = gains_from_toml(&text).unwrap();
        for j in 0..N_JOINTS {
            assert_eq!(
                back[j].to_array().map(f64::to_bits),
                g[j].to_array().map(f64::to_bits)
            );
        }
        assert_eq!(
            gains_from_toml("joint_4 = [1, 2, 3, 4, 5, 6, 0.5]"),
            Err(GainsError::UnknownKey("joint_4".into()))
        );
        assert_eq!(
            gains_from_toml("joint_1 = [1, 2, 3, 4, 5, 6, 1.5]"),
            Err(GainsError::P0("joint_1".into()))
        );
    }

    #[test]
    fn co_contraction_stays_in_range_and_matches_eq_2_6() {
        for &p0 in &[0.0, 0.2, 0.5, 0.8, 1.0] {
            for i in -30..=30 {
                let u = i as f64 / 10.0;
                let (pa, pb) = co_contraction(u, p0, (0.3, 3.0), (0.5, 2.5));
                assert!(
                    (0.3..=3.0).contains(&pa) && (0.5..=2.5).contains(&pb),
                    "{p0} {u}"
                );
            }
        }
        // p0 = 0.5 spans the full range: u = 1 gives (max, min).
        assert_eq!(co_contraction(1.0, 0.5, (0.3, 3.0), (0.3, 3.0)), (3.0, 0.3));
        // Hand computation: p0 = 0.7, c = 0.3, u = 0.5: pa = 2.7 (0.7 + 0.15) + 0.3 = 2.595.
        let (pa, pb) = co_contraction(0.5, 0.7, (0.3, 3.0), (0.3, 3.0));
        assert!((pa - 2.595).abs() < 1e-12 && (pb - 1.785).abs() < 1e-12);
    }

    #[test]
    fn pid_pushes_towards_the_reference() {
        let mut pid = Pid::new(hand_tuned(), ([0.3; 8], [3.0; 8]), 0.01);
        let r = RefPoint {
            q: [0.5, -0.5, 0.0, 0.0],
            dq: [0.0; 4],
            ddq: [0.0; 4],
        };
        let p = pid.step(&[0.0; 4], &r);
        assert!(p[0] > p[1], "joint 0 below target: agonist higher");
        assert!(p[2] < p[3], "joint 1 above target: antagonist higher");
    }
}
