//! The candidates and their screen. Every effect the effect table marks
//! `Diagnosis::Candidate` is a candidate; the screen switches each on in the reference physics
//! and measures how much of the model's one-step residual its signature explains on held-out
//! blocks (`Scoring`), against a circular-shift null. The screen orders the candidates; for a
//! physics model the refit (`super::refit`) decides.

use crate::data::features::{FeatureError, FeatureSpec};
use crate::data::N_JOINTS;
use crate::model::physics::{rollout, rollout_mechanics, Prepared};
use crate::plant::config::{effect_spec, Diagnosis, EFFECTS};
use crate::plant::PlantConfig;
use crate::rng::Rng;

/// The physical candidates, in the effect table's order: every effect it marks
/// `Diagnosis::Candidate`.
pub fn candidates() -> impl Iterator<Item = &'static str> {
    EFFECTS
        .iter()
        .filter(|e| matches!(e.diagnosis, Diagnosis::Candidate { .. }))
        .map(|e| e.name)
}

/// GP feature terms that carry an effect (`pam fit-gp --features`): the effect table's, and
/// lagged angles for a missing state.
pub fn gp_terms(effect: &str) -> &'static str {
    match effect_spec(effect).map(|e| e.diagnosis) {
        Some(Diagnosis::Candidate { gp_terms, .. }) => gp_terms,
        _ => "q[t-1..t-3]",
    }
}

/// The GP features `base` with the terms that carry `effect` added, each input once.
pub fn gp_features(base: &str, effect: &str) -> Result<String, FeatureError> {
    Ok(FeatureSpec::parse(base)
        .and_then(|s| s.extended(gp_terms(effect)))?
        .to_text())
}

/// Residual and its candidate signature families on the scored rows.
pub(super) struct Scoring {
    pub(super) rows: Vec<usize>,
    /// Per channel (joint or muscle), the residual on `rows`.
    pub(super) y: Vec<Vec<f64>>,
    pub(super) block: usize,
    /// Per channel, nuisance features fitted alongside every family: the directions in which
    /// the model's own free parameters move the prediction (so that an effect only scores
    /// what recalibrating the model could not absorb).
    pub(super) nuisance: Vec<Vec<Vec<f64>>>,
    /// The two folds: alternating blocks, and their complement.
    pub(super) folds: [Vec<bool>; 2],
    /// Cross-fitted SSE of the nuisance alone (the baseline every family is judged against).
    pub(super) sse0: f64,
}

/// Least-squares coefficients of `y` on `[1, cols...]` over the rows with `mask[i]`
/// (a 1e-9 relative ridge keeps near-collinear columns solvable); intercept only if the
/// normal equations are singular.
pub(super) fn lstsq(y: &[f64], cols: &[&[f64]], mask: &[bool]) -> Vec<f64> {
    let k = cols.len() + 1;
    let mut a = vec![0.0; k * k];
    let mut b = vec![0.0; k];
    let mut row = vec![0.0; k];
    for i in 0..y.len() {
        if !mask[i] {
            continue;
        }
        row[0] = 1.0;
        for (c, f) in cols.iter().enumerate() {
            row[c + 1] = f[i];
        }
        for p in 0..k {
            b[p] += row[p] * y[i];
            for q in 0..k {
                a[p * k + q] += row[p] * row[q];
            }
        }
    }
    let tr: f64 = (0..k).map(|p| a[p * k + p]).sum::<f64>() / k as f64;
    for p in 0..k {
        a[p * k + p] += 1e-9 * tr + 1e-300;
    }
    crate::linalg::solve(&a, &b, k).unwrap_or_else(|| {
        let mut z = vec![0.0; k];
        z[0] = b[0] / a[0].max(1e-300);
        z
    })
}

/// The fitted value at row `i`.
pub(super) fn fitted(beta: &[f64], cols: &[&[f64]], i: usize) -> f64 {
    beta[0]
        + cols
            .iter()
            .zip(&beta[1..])
            .map(|(f, b)| b * f[i])
            .sum::<f64>()
}

/// Least squares fitted on rows with `train[i]`, its SSE on the others.
pub(super) fn heldout_sse(y: &[f64], cols: &[&[f64]], train: &[bool]) -> f64 {
    let beta = lstsq(y, cols, train);
    (0..y.len())
        .filter(|&i| !train[i])
        .map(|i| (y[i] - fitted(&beta, cols, i)).powi(2))
        .sum()
}

impl Scoring {
    pub(super) fn new(
        rows: Vec<usize>,
        y: Vec<Vec<f64>>,
        block: usize,
        nuisance: Vec<Vec<Vec<f64>>>,
    ) -> Self {
        let a: Vec<bool> = (0..rows.len()).map(|i| (i / block) % 2 == 0).collect();
        let b = a.iter().map(|v| !v).collect();
        let mut sc = Scoring {
            rows,
            y,
            block,
            nuisance,
            folds: [a, b],
            sse0: 0.0,
        };
        sc.sse0 = (0..sc.y.len())
            .map(|j| {
                let nu = sc.nuisance_of(j);
                sc.folds
                    .iter()
                    .map(|f| heldout_sse(&sc.y[j], &nu, f))
                    .sum::<f64>()
            })
            .sum();
        sc
    }

    pub(super) fn nuisance_of(&self, j: usize) -> Vec<&[f64]> {
        self.nuisance
            .get(j)
            .map_or(Vec::new(), |v| v.iter().map(|c| c.as_slice()).collect())
    }

    /// Held-out fraction of variance explained by `family` (per channel: features on `rows`)
    /// beyond the nuisance, pooled over channels; `shift` rotates the family in time (the
    /// null).
    pub(super) fn score(&self, family: &[Vec<Vec<f64>>], shift: usize) -> f64 {
        let n = self.rows.len();
        let mut sse = 0.0;
        for j in 0..self.y.len() {
            let shifted: Vec<Vec<f64>> = family[j]
                .iter()
                .map(|f| (0..n).map(|i| f[(i + shift) % n]).collect())
                .collect();
            let mut cols = self.nuisance_of(j);
            cols.extend(shifted.iter().map(|c| c.as_slice()));
            sse += self
                .folds
                .iter()
                .map(|f| heldout_sse(&self.y[j], &cols, f))
                .sum::<f64>();
        }
        if self.sse0 > 0.0 {
            1.0 - sse / self.sse0
        } else {
            0.0
        }
    }

    /// Score and its p-value against `b` circular shifts of at least two blocks.
    pub(super) fn test(&self, family: &[Vec<Vec<f64>>], b: usize, rng: &mut Rng) -> (f64, f64) {
        let obs = self.score(family, 0);
        let n = self.rows.len();
        let lo = 2 * self.block;
        // A score that is not a number (a simulation that blew up on extreme data) is no
        // evidence: it must not win against every shift by never comparing.
        if n <= 2 * lo || !obs.is_finite() {
            return (obs, 1.0);
        }
        let mut ge = 0;
        for _ in 0..b {
            let s = lo + rng.below(n - 2 * lo);
            if self.score(family, s) >= obs {
                ge += 1;
            }
        }
        (obs, (1 + ge) as f64 / (1 + b) as f64)
    }

    /// The effect's size in units of its reference signature: per channel, least squares of
    /// the residual on the nuisance and the whole family together; the family's fitted part
    /// `sum_k beta_k f_k` is projected on the reference signature `f_1`, pooled over
    /// channels by energy. 1 means "as strong as the reference", 0 "absent"; a negative
    /// size is the effect running backwards (not physical).
    pub(super) fn coefficient(&self, family: &[Vec<Vec<f64>>]) -> f64 {
        if family.len() < self.y.len() || family.iter().any(|f| f.is_empty()) {
            return f64::NAN;
        }
        let (mut num, mut den) = (0.0, 0.0);
        let all = vec![true; self.rows.len()];
        for j in 0..self.y.len() {
            let mut cols = self.nuisance_of(j);
            let k0 = cols.len() + 1;
            cols.extend(family[j].iter().map(|c| c.as_slice()));
            let beta = lstsq(&self.y[j], &cols, &all);
            let f1 = &family[j][0];
            let m1 = f1.iter().sum::<f64>() / f1.len() as f64;
            for i in 0..f1.len() {
                let part: f64 = family[j]
                    .iter()
                    .zip(&beta[k0..])
                    .map(|(f, b)| b * f[i])
                    .sum();
                num += part * (f1[i] - m1);
                den += (f1[i] - m1).powi(2);
            }
        }
        if den > 0.0 {
            num / den
        } else {
            0.0
        }
    }
}

/// Rows where every series is finite.
pub(super) fn scored_rows(valid: &[bool]) -> Vec<usize> {
    (0..valid.len()).filter(|&i| valid[i]).collect()
}

/// Rows a pressure prediction runs before it is anchored again (at the simulator's 100 Hz,
/// 100 ms: about twice the valves' time constant, and twice the longest dead time scanned).
pub(super) const PNEUMATIC_HORIZON: usize = 10;

/// What a one-step prediction is compared on.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) enum Channels {
    /// Joint velocities of the mechanics alone (pressures forced to the measured ones).
    Mechanics,
    /// Muscle pressures of the pneumatics, up to [`PNEUMATIC_HORIZON`] steps after anchoring
    /// to the measured state: a dead time's effect builds up over the steps, while the
    /// pressure sensor's noise does not, so the signature stands out of the noise.
    Pressures,
    /// Joint velocities of the whole model (a GP's residual mixes pneumatics and mechanics).
    Full,
}

/// One-step predictions per channel on `rows`.
pub(super) fn predict_channels(
    c: &PlantConfig,
    data: &Prepared,
    rows: &[usize],
    ch: Channels,
) -> Vec<Vec<f64>> {
    let r = match ch {
        Channels::Mechanics => rollout_mechanics(c, data),
        Channels::Pressures => rollout(c, data, Some(PNEUMATIC_HORIZON)),
        Channels::Full => rollout(c, data, Some(1)),
    };
    match ch {
        Channels::Pressures => (0..crate::data::N_MUSCLES)
            .map(|m| rows.iter().map(|&i| r.p[i][m]).collect())
            .collect(),
        _ => (0..N_JOINTS)
            .map(|j| rows.iter().map(|&i| r.dq[i][j]).collect())
            .collect(),
    }
}

/// Per channel, `c`'s one-step prediction minus the base's `r0`, non-finite as 0; the
/// mechanics' differences winsorised (stick-slip spikes).
pub(super) fn difference(
    c: &PlantConfig,
    r0: &[Vec<f64>],
    data: &Prepared,
    rows: &[usize],
    ch: Channels,
) -> Vec<Vec<f64>> {
    predict_channels(c, data, rows, ch)
        .iter()
        .zip(r0)
        .map(|(a, b)| {
            let mut d: Vec<f64> = a
                .iter()
                .zip(b)
                .map(|(x, y)| if (x - y).is_finite() { x - y } else { 0.0 })
                .collect();
            if ch != Channels::Full {
                winsorize(&mut d);
            }
            d
        })
        .collect()
}

/// The change an effect causes in the one-step prediction, per channel on `rows`.
pub(super) fn signature(
    base: &PlantConfig,
    r0: &[Vec<f64>],
    data: &Prepared,
    rows: &[usize],
    ch: Channels,
    edit: impl Fn(&mut PlantConfig),
) -> Vec<Vec<f64>> {
    let mut c = base.clone();
    edit(&mut c);
    difference(&c, r0, data, rows, ch)
}

/// Per channel, the change of the one-step prediction when each free parameter moves by 5%
/// of its typical size (columns without any effect dropped).
pub(super) fn nuisance(
    base: &PlantConfig,
    free: &[crate::model::physics::FreeParam],
    data: &Prepared,
    rows: &[usize],
    ch: Channels,
    r0: &[Vec<f64>],
) -> Vec<Vec<Vec<f64>>> {
    let mut out: Vec<Vec<Vec<f64>>> = vec![Vec::new(); r0.len()];
    for fp in free {
        let v = crate::model::physics::get_param(base, fp);
        let step = 0.05 * v.abs().max(1e-3 * (fp.max - fp.min)).max(1e-9);
        let v2 = if v + step <= fp.max {
            v + step
        } else {
            v - step
        };
        let mut c = base.clone();
        crate::model::physics::set_param(&mut c, fp, v2);
        if c.validate().is_err() {
            continue;
        }
        for (ch_out, d) in out.iter_mut().zip(difference(&c, r0, data, rows, ch)) {
            if d.iter().any(|x| x.abs() > 1e-12) {
                ch_out.push(d);
            }
        }
    }
    out
}

/// Clips a series to its 0.5% and 99.5% quantiles: stick-slip friction makes sensitivities
/// and residuals spike at a few rows, which would otherwise dominate the least squares.
pub(super) fn winsorize(v: &mut [f64]) {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if s.len() < 200 {
        return;
    }
    s.sort_by(|a, b| a.total_cmp(b));
    let (lo, hi) = (s[s.len() / 200], s[s.len() - 1 - s.len() / 200]);
    for x in v.iter_mut() {
        *x = x.clamp(lo, hi);
    }
}

pub(super) fn enable(c: &mut PlantConfig, e: &str) {
    c.effects.get_mut(e).expect("known effect").enabled = true;
    c.effects.get_mut(e).expect("known effect").scale = 1.0;
}

pub(super) fn set(c: &mut PlantConfig, e: &str, p: &str, f: impl Fn(f64) -> f64) {
    for v in c.effects.get_mut(e).unwrap().params.get_mut(p).unwrap() {
        *v = f(*v);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A residual made of a known multiple of a signature, a nuisance direction and noise.
    fn case(k: f64) -> (Scoring, Vec<Vec<Vec<f64>>>) {
        let n = 2000;
        let mut rng = Rng::new(7);
        let f1: Vec<f64> = (0..n)
            .map(|i| (i as f64 * 0.013).sin() + rng.normal())
            .collect();
        let f2: Vec<f64> = (0..n).map(|i| (i as f64 * 0.031).cos()).collect();
        let nu: Vec<f64> = (0..n)
            .map(|i| (i as f64 * 0.007).cos() + rng.normal())
            .collect();
        let y: Vec<f64> = (0..n)
            .map(|i| k * f1[i] + 0.5 * nu[i] + 0.1 * rng.normal())
            .collect();
        let sc = Scoring::new((0..n).collect(), vec![y], 100, vec![vec![nu]]);
        (sc, vec![vec![f1, f2]])
    }

    #[test]
    fn size_is_the_multiple_of_the_reference_signature() {
        for k in [0.3, 1.0, 2.5] {
            let (sc, fam) = case(k);
            let c = sc.coefficient(&fam);
            assert!((c - k).abs() < 0.02 * k, "k {k}: estimated {c}");
        }
    }

    #[test]
    fn score_is_the_held_out_fraction_explained_beyond_the_nuisance() {
        // y - 0.5 nu is k f1 + noise: with k = 1 the family explains about 1 / (1 + 0.01)
        // of the variance the nuisance leaves.
        let (sc, fam) = case(1.0);
        let s = sc.score(&fam, 0);
        assert!((s - 0.99).abs() < 0.01, "score {s}");
        // Shifted far in time the family explains (almost) nothing, and the test says so.
        let (sc0, fam0) = case(0.0);
        let mut rng = Rng::new(1);
        let (s0, p0) = sc0.test(&fam0, 99, &mut rng);
        assert!(s0 < 0.01, "score without the effect {s0}");
        assert!(p0 > 0.01, "p without the effect {p0}");
        let (_, p1) = sc.test(&fam, 99, &mut rng);
        assert!(p1 <= 0.01, "p with the effect {p1}");
    }

    #[test]
    fn a_nan_score_is_no_evidence_and_an_empty_family_has_no_size() {
        let (sc, fam) = case(1.0);
        let nan_fam: Vec<Vec<Vec<f64>>> = fam
            .iter()
            .map(|f| f.iter().map(|c| vec![f64::NAN; c.len()]).collect())
            .collect();
        let mut rng = Rng::new(2);
        let (s, p) = sc.test(&nan_fam, 99, &mut rng);
        assert!(s.is_nan() && p == 1.0, "score {s}, p {p}");
        assert!(sc.coefficient(&[vec![]]).is_nan());
        assert!(sc.coefficient(&[]).is_nan());
    }

    #[test]
    fn every_effect_has_one_role_and_candidates_can_be_added() {
        use crate::model::physics::{parse_free, sensor_effects};
        let mut cfg = PlantConfig::preset("realistic").unwrap();
        let mut seen = 0;
        for e in EFFECTS {
            // Each default free parameter names a parameter of its own effect.
            cfg.set_enabled(e.name, true).unwrap();
            for name in e.default_free.iter().chain(e.refine_free) {
                assert!(name.starts_with(&format!("{}.", e.name)), "{name}");
                assert!(parse_free(&cfg, name).is_ok(), "{name}");
            }
            match e.diagnosis {
                Diagnosis::Candidate {
                    gp_terms,
                    strength,
                    limit,
                } => {
                    seen += 1;
                    assert!(
                        !e.default_free.is_empty(),
                        "{}: nothing to calibrate",
                        e.name
                    );
                    // Its size is set by parameters the refit frees.
                    assert!(!strength.is_empty(), "{}", e.name);
                    for p in strength {
                        let full = format!("{}.{p}", e.name);
                        assert!(e.default_free.contains(&full.as_str()), "{full}");
                    }
                    // A limit is a bound of a parameter the refit frees, and names another
                    // candidate.
                    if let Some(l) = limit {
                        let full = format!("{}.{}", e.name, l.param);
                        assert!(e.default_free.contains(&full.as_str()), "{full}");
                        assert!(
                            candidates().any(|c| c == l.becomes && c != e.name),
                            "{full}"
                        );
                    }
                    if !gp_terms.is_empty() {
                        FeatureSpec::parse(&format!("s4,{gp_terms}"))
                            .unwrap_or_else(|err| panic!("{}: {gp_terms}: {err}", e.name));
                    }
                }
                Diagnosis::Sensor => assert!(e.default_free.is_empty(), "{}", e.name),
                Diagnosis::Base => assert!(e.in_ideal, "{} is in every base model", e.name),
                Diagnosis::NotDiagnosable(why) => assert!(!why.is_empty()),
            }
        }
        assert_eq!(candidates().count(), seen);
        assert_eq!(
            sensor_effects().collect::<Vec<_>>(),
            ["quantization", "pressure_noise"]
        );
    }
}
