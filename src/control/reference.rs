//! Reference trajectories for closed-loop tracking: the sinusoids (0.05 and 0.1 Hz) and
//! truncated triangles of Fig. 2.7, the fast hitting motion of Fig. 2.10, and references read
//! from a user's table (`t`, `q_ref_0..q_ref_3`). Each gives q, dq and ddq at any time.

use std::f64::consts::TAU;

use crate::data::{Table, N_JOINTS};

#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RefPoint {
    pub q: [f64; N_JOINTS],
    pub dq: [f64; N_JOINTS],
    pub ddq: [f64; N_JOINTS],
}

/// Why [`Reference::resolve`] found no reference.
#[derive(Debug, thiserror::Error)]
pub enum ReferenceError {
    #[error("no such reference (named: {}) and no such file", Reference::NAMES.join(", "))]
    Unknown(String),
    /// The file's reader failed (its message names the file).
    #[error(transparent)]
    Read(#[from] crate::data::FileError),
    #[error("{file}: {error}")]
    Invalid {
        file: String,
        error: ReferenceTableError,
    },
}

/// Why a table is no reference.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReferenceTableError {
    #[error("reference needs a column `t`")]
    NoTime,
    #[error("reference needs a column `q_ref_{0}` (or `q_{0}`)")]
    NoAngle(usize),
    #[error("reference needs at least 2 rows")]
    TooShort,
    #[error("reference `t` is not strictly increasing at row {0}")]
    NotIncreasing(usize),
    #[error("reference has non-finite values")]
    NonFinite,
}

#[derive(Debug, Clone)]
pub enum Reference {
    /// q_j = A_j sin(2 pi f t) (Fig. 2.7b, d).
    Sine { freq: f64, amp: [f64; N_JOINTS] },
    /// Triangle of the given period clipped at 70% of its amplitude, and a rectangle for the
    /// last joint (Fig. 2.7a, c), smoothed over 0.2 s so that dq and ddq exist.
    Triangle { period: f64, amp: [f64; N_JOINTS] },
    /// Fig. 2.10: rest 0-1 s, slow to the start pose 1-3 s, fast hit 3-3.6 s, hold, back to
    /// zero 4-5 s, rest. Minimum-jerk segments.
    Hit,
    /// A user's reference, linearly interpolated; derivatives by central differences.
    Table {
        t: Vec<f64>,
        q: Vec<[f64; N_JOINTS]>,
    },
}

/// Joint poses of the hitting motion (rad).
pub const HIT_START_DEG: [f64; N_JOINTS] = [-20.0, 25.0, -35.0, 15.0];
pub const HIT_END_DEG: [f64; N_JOINTS] = [35.0, -15.0, 45.0, -25.0];

/// Minimum-jerk blend s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 and its first two derivatives.
fn min_jerk(tau: f64) -> (f64, f64, f64) {
    let t = tau.clamp(0.0, 1.0);
    let (t2, t3) = (t * t, t * t * t);
    (
        10.0 * t3 - 15.0 * t3 * t + 6.0 * t3 * t2,
        30.0 * t2 - 60.0 * t3 + 30.0 * t3 * t,
        60.0 * t - 180.0 * t2 + 120.0 * t3,
    )
}

impl Reference {
    /// Named references: `sine0.05`, `sine0.1`, `triangle`, `triangle-fast`, `hit`.
    pub fn named(name: &str) -> Option<Reference> {
        let amp = [30f64, 20.0, 30.0, 20.0].map(f64::to_radians);
        Some(match name {
            "sine0.05" => Reference::Sine { freq: 0.05, amp },
            "sine0.1" => Reference::Sine { freq: 0.1, amp },
            "triangle" => Reference::Triangle { period: 10.0, amp },
            "triangle-fast" => Reference::Triangle { period: 5.0, amp },
            "hit" => Reference::Hit,
            _ => return None,
        })
    }

    pub const NAMES: &'static [&'static str] =
        &["sine0.05", "sine0.1", "triangle", "triangle-fast", "hit"];

    /// The reference a user names: one of [`Reference::NAMES`], else a file (a time series
    /// in any format, its `t` and angles checked as every recording's are, then read by
    /// [`Reference::from_table`]).
    pub fn resolve(name_or_file: &str) -> Result<Reference, ReferenceError> {
        if let Some(r) = Reference::named(name_or_file) {
            return Ok(r);
        }
        let path = std::path::Path::new(name_or_file);
        if !path.exists() {
            return Err(ReferenceError::Unknown(name_or_file.to_string()));
        }
        let table = crate::data::read_series(Some(path), None, &crate::data::Limits::default())?;
        Reference::from_table(&table).map_err(|error| ReferenceError::Invalid {
            file: name_or_file.to_string(),
            error,
        })
    }

    /// A reference from a table with `t` and `q_ref_0..q_ref_3` (or `q_0..q_3`).
    pub fn from_table(table: &Table) -> Result<Reference, ReferenceTableError> {
        let t = table.f64("t").ok_or(ReferenceTableError::NoTime)?.to_vec();
        let mut cols = Vec::new();
        for j in 0..N_JOINTS {
            let c = table
                .f64(&format!("q_ref_{j}"))
                .or_else(|| table.f64(&format!("q_{j}")))
                .ok_or(ReferenceTableError::NoAngle(j))?;
            cols.push(c);
        }
        if t.len() < 2 {
            return Err(ReferenceTableError::TooShort);
        }
        if let Some(i) = (1..t.len()).find(|&i| t[i] <= t[i - 1] || t[i].is_nan()) {
            return Err(ReferenceTableError::NotIncreasing(i));
        }
        let q: Vec<[f64; N_JOINTS]> = (0..t.len())
            .map(|i| std::array::from_fn(|j| cols[j][i]))
            .collect();
        if q.iter().flatten().chain(&t).any(|x| !x.is_finite()) {
            return Err(ReferenceTableError::NonFinite);
        }
        Ok(Reference::Table { t, q })
    }

    /// Natural length of the reference (s), if it has one.
    /// The first control time `k dt` (k = 0..=steps) at which a joint's reference angle is
    /// beyond `+-limit_deg[j]`: (joint, time in s, angle in deg), or `None` if it stays within.
    pub fn first_beyond(
        &self,
        limit_deg: &[f64; N_JOINTS],
        steps: usize,
        dt: f64,
    ) -> Option<(usize, f64, f64)> {
        (0..=steps).find_map(|k| {
            let t = k as f64 * dt;
            let q = self.at(t).q;
            (0..N_JOINTS)
                .find(|&j| q[j].to_degrees().abs() > limit_deg[j])
                .map(|j| (j, t, q[j].to_degrees()))
        })
    }

    /// For a user's table: the longest step between its samples and its last time (s).
    /// Between samples the reference is linear, so a table coarser than the control period
    /// asks for a kink at every sample; `None` for the built-in references.
    pub fn sampling(&self) -> Option<(f64, f64)> {
        match self {
            Reference::Table { t, .. } => {
                let longest = t.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
                Some((longest, t[t.len() - 1]))
            }
            _ => None,
        }
    }

    pub fn duration(&self) -> Option<f64> {
        match self {
            Reference::Hit => Some(6.0),
            Reference::Table { t, .. } => Some(t[t.len() - 1] - t[0]),
            _ => None,
        }
    }

    pub fn at(&self, t: f64) -> RefPoint {
        let mut r = RefPoint::default();
        match self {
            Reference::Sine { freq, amp } => {
                let w = TAU * freq;
                for j in 0..N_JOINTS {
                    r.q[j] = amp[j] * (w * t).sin();
                    r.dq[j] = amp[j] * w * (w * t).cos();
                    r.ddq[j] = -amp[j] * w * w * (w * t).sin();
                }
            }
            Reference::Triangle { period, amp } => {
                // Smooth by averaging over a short window (box filter applied analytically
                // would be exact; three-point sampling is enough for a reference).
                let raw = |t: f64, j: usize| -> f64 {
                    let ph = (t / period).rem_euclid(1.0);
                    if j == N_JOINTS - 1 {
                        if ph < 0.5 {
                            0.7 * amp[j]
                        } else {
                            -0.7 * amp[j]
                        }
                    } else {
                        let tri = 1.0 - 4.0 * (ph - 0.5).abs(); // -1..1
                        (tri * amp[j]).clamp(-0.7 * amp[j], 0.7 * amp[j])
                    }
                };
                let smooth = |t: f64, j: usize| -> f64 {
                    let n = 20;
                    (0..=n)
                        .map(|k| raw(t - 0.1 + 0.2 * k as f64 / n as f64, j))
                        .sum::<f64>()
                        / (n + 1) as f64
                };
                let e = 1e-3;
                for j in 0..N_JOINTS {
                    let (a, b, c) = (smooth(t - e, j), smooth(t, j), smooth(t + e, j));
                    r.q[j] = b;
                    r.dq[j] = (c - a) / (2.0 * e);
                    r.ddq[j] = (c - 2.0 * b + a) / (e * e);
                }
            }
            Reference::Hit => {
                let start = HIT_START_DEG.map(f64::to_radians);
                let end = HIT_END_DEG.map(f64::to_radians);
                let zero = [0.0; N_JOINTS];
                // (segment start, duration, from, to)
                let segs = [
                    (1.0, 2.0, zero, start),
                    (3.0, 0.6, start, end),
                    (4.0, 1.0, end, zero),
                ];
                let mut pose = zero;
                for &(t0, d, from, to) in &segs {
                    if t >= t0 {
                        pose = to;
                        if t < t0 + d {
                            let (s, ds, dds) = min_jerk((t - t0) / d);
                            for j in 0..N_JOINTS {
                                let span = to[j] - from[j];
                                r.q[j] = from[j] + span * s;
                                r.dq[j] = span * ds / d;
                                r.ddq[j] = span * dds / (d * d);
                            }
                            return r;
                        }
                    }
                }
                r.q = pose;
            }
            Reference::Table { t: ts, q } => {
                let n = ts.len();
                let interp = |t: f64| -> [f64; N_JOINTS] {
                    if t <= ts[0] {
                        return q[0];
                    }
                    if t >= ts[n - 1] {
                        return q[n - 1];
                    }
                    let i = ts.partition_point(|&x| x <= t) - 1;
                    let w = (t - ts[i]) / (ts[i + 1] - ts[i]);
                    std::array::from_fn(|j| q[i][j] + w * (q[i + 1][j] - q[i][j]))
                };
                let e = 1e-3;
                let (a, b, c) = (interp(t - e), interp(t), interp(t + e));
                for j in 0..N_JOINTS {
                    r.q[j] = b[j];
                    r.dq[j] = (c[j] - a[j]) / (2.0 * e);
                    r.ddq[j] = 0.0; // piecewise linear: no usable second derivative
                }
            }
        }
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sine's joint 0 peaks at 30 deg a quarter period (2.5 s) in: a 29 deg limit is
    /// first passed just before, a 31 deg one never.
    #[test]
    fn first_beyond_finds_the_first_step_past_a_limit() {
        let r = Reference::named("sine0.1").unwrap();
        let (j, t, q) = r
            .first_beyond(&[29.0, 90.0, 90.0, 90.0], 1000, 0.01)
            .unwrap();
        // 30 sin(2 pi 0.1 t) > 29 first at t = asin(29/30) / (0.2 pi) = 2.083 s.
        assert_eq!(j, 0);
        assert!((t - 2.09).abs() < 1e-9, "{t}");
        assert!(q > 29.0 && q < 29.1, "{q}");
        assert_eq!(r.first_beyond(&[31.0, 90.0, 90.0, 90.0], 1000, 0.01), None);
    }

    #[test]
    fn derivatives_match_finite_differences() {
        for name in Reference::NAMES {
            let r = Reference::named(name).unwrap();
            for &t in &[0.37, 1.9, 3.2, 4.5, 7.3] {
                let h = 1e-5;
                let (a, b) = (r.at(t - h), r.at(t + h));
                let m = r.at(t);
                for j in 0..N_JOINTS {
                    let fd = (b.q[j] - a.q[j]) / (2.0 * h);
                    assert!(
                        (fd - m.dq[j]).abs() < 1e-3 * (1.0 + fd.abs()),
                        "{name} t={t} j={j}"
                    );
                }
            }
        }
    }

    #[test]
    fn hit_reaches_its_poses() {
        let r = Reference::Hit;
        assert_eq!(r.at(0.5).q, [0.0; 4]);
        let s = r.at(2.99);
        assert!((s.q[2] - HIT_START_DEG[2].to_radians()).abs() < 1e-3);
        let e = r.at(3.8);
        assert!((e.q[0] - HIT_END_DEG[0].to_radians()).abs() < 1e-12);
        assert_eq!(r.at(5.5).q, [0.0; 4]);
    }
}
