//! The diagnosis loop: compare a model with measurements, show where it fails, name the
//! physical effect that is missing, add it and watch the error fall.
//!
//! 1. **Residuals** ([`diagnose`]). A physics model (`physics`) is rolled out anchored to the
//!    measurement: every row (one step), every `horizon` rows, and free. Its *signature
//!    residual* is the one-step error of the joint velocity, `dq_f[t+1] - dq^[t+1]`: the
//!    missing torque of one control step, which the angle error only shows twice integrated.
//!    A GP model (`dynamics`, through [`model`]) gives its one-step error of the angle change.
//! 2. **Where it fails** ([`regimes`]). The horizon angle error by regimes a roboticist thinks
//!    in, and the worst one-second windows.
//! 3. **Which effect is missing.** The screen ([`mod@candidates`]) orders the candidate effects
//!    the model lacks by how much of the residual each one's signature explains on held-out
//!    blocks. For a physics model the refit ([`refit`]) decides: each candidate is calibrated
//!    on the training recording with the base and compared with the base on its validation
//!    split (Diebold-Mariano with a HAC variance, Holm-corrected). For a GP the screen decides.
//!    `missing-state` is the residual's own predictability from its past beyond what the
//!    significant effects explain; `quantization` is the encoder noise floor, reported, never
//!    "added". What to do about a finding is a [`Remedy`], which the binary writes as a
//!    command line.
//! 4. **Ladder** ([`ladder`]): add the missing effects one at a time, refitting after each,
//!    and show the held-out error falling step by step.

use serde::Serialize;

pub mod candidates;
pub mod ladder;
pub mod model;
pub mod refit;
pub mod regimes;

pub use candidates::{candidates, gp_features, gp_terms};
pub use ladder::LadderStep;
pub use model::Model;
pub use regimes::{Regime, RegimeBin, Window};

use crate::data::features::FeatureError;
use crate::data::{Table, N_JOINTS};
use crate::model::dynamics::ModelError;
use crate::model::physics::{
    nrmse, rollout, rollout_mechanics, ModelFileError, PhysicsError, Prepared,
};
use crate::plant::PlantConfig;
use crate::rng::Rng;
use candidates::*;
use model::{gp_one_step, nrmse_of, GP_CUTOFF_HZ};
use regimes::{regimes, resolution, reversals, worst_windows};

/// Why a diagnosis, a refit or a ladder cannot run. The commands add the file name in front.
#[derive(Debug, thiserror::Error)]
pub enum DiagnoseError {
    #[error(transparent)]
    Physics(#[from] PhysicsError),
    #[error(transparent)]
    ModelFile(#[from] ModelFileError),
    #[error(transparent)]
    Gp(#[from] ModelError),
    #[error(transparent)]
    Features(#[from] FeatureError),
    #[error("not a model file (JSON: {0})")]
    NotJson(String),
    #[error("unknown model format `{0}`")]
    UnknownFormat(String),
    #[error("not a pam model file (no `format` field)")]
    NoFormat,
    #[error("{rows} usable rows; the diagnosis needs at least {need} (4 blocks)")]
    TooFewRows { rows: usize, need: usize },
    /// A part of the training recording the refit splits off (`first` or `last`, its share).
    #[error("its {part} {percent:.0} %: {error}")]
    Split {
        part: &'static str,
        percent: f64,
        error: PhysicsError,
    },
    #[error(transparent)]
    Stranded(#[from] refit::Stranded),
}

/// What adds a missing effect: refit the model on the training recording with the effect
/// switched on (a physics model) or with the features that carry it (a GP).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Remedy {
    /// The effect it adds (or `missing-state`: lagged states for a GP).
    pub adds: String,
    /// The training recording to refit on (None: the user names one).
    pub train: Option<String>,
    /// The model file it starts from.
    pub model: String,
    pub refit: Refit,
}

/// How a [`Remedy`] refits.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "kebab-case", tag = "with")]
pub enum Refit {
    /// `pam calibrate --model MODEL --with EFFECT`: the physics model recalibrated with the
    /// effect's default free parameters added to its own.
    Calibrate,
    /// `pam fit-gp --features FEATURES` with the model's other fit settings (`flags`, as
    /// [`crate::model::dynamics::DynamicsModel::fit_flags`] writes them).
    FitGp { features: String, flags: String },
}

/// Options of a diagnosis.
#[derive(Debug, Clone)]
pub struct Options {
    /// Rows between re-anchoring for the horizon error (physics models).
    pub horizon: usize,
    /// Rows per block of the cross-fitting and the null.
    pub block: usize,
    pub permutations: usize,
    pub alpha: f64,
    /// Smallest held-out fraction of variance an effect must explain to be reported.
    pub min_score: f64,
    /// Smallest estimated size (times the reference strength) an effect must have to be
    /// flagged: weaker ones are reported, not flagged.
    pub min_scale: f64,
    pub seed: u64,
    /// The reference physics for the signatures of a GP model (physics models use their own).
    pub reference: PlantConfig,
}

/// The screen's significance level: its tests are per effect and not corrected for testing
/// several (a GP's decision, and the missing state behind a physics model's base misfit).
pub const SCREEN_ALPHA: f64 = 0.01;

impl Default for Options {
    fn default() -> Self {
        Options {
            horizon: 25,
            block: 100,
            permutations: 199,
            alpha: SCREEN_ALPHA,
            min_score: 0.05,
            min_scale: 0.25,
            seed: 0,
            reference: PlantConfig::preset("ideal").expect("preset"),
        }
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct Effect {
    pub name: String,
    /// Held-out fraction of the signature residual's variance the effect explains.
    pub score: f64,
    /// Circular-shift null; `None` where no test applies (quantization).
    pub p_value: Option<f64>,
    pub significant: bool,
    /// Size of the effect: `scale` (times the reference strength), `delay_ms`, ...
    pub estimate: std::collections::BTreeMap<String, f64>,
    /// Why the data cannot reveal it (then it is not scored), or a note.
    pub note: Option<String>,
    /// What adds it to the model (the binary writes it as a command line).
    pub remedy: Option<Remedy>,
    /// The screen's score and p when a refit decided (`score` and `p_value` are then the
    /// refit's gain and Holm-corrected p).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub screen: Option<(f64, Option<f64>)>,
}

impl Effect {
    /// Its size as the reports write it: every estimate but the explained fraction (the
    /// score says that), as `name value`.
    pub fn size_text(&self) -> String {
        let est: Vec<String> = self
            .estimate
            .iter()
            .filter(|(k, _)| k.as_str() != "explained_fraction")
            .map(|(k, v)| format!("{k} {v:.3}"))
            .collect();
        est.join(", ")
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct Excitation {
    pub duration_s: f64,
    pub reversals: [usize; N_JOINTS],
    pub max_speed: [f64; N_JOINTS],
    pub max_command_step: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct Report {
    pub model_kind: String,
    pub model_effects: Vec<String>,
    pub rows: usize,
    pub horizon: usize,
    pub nrmse_one_step: [f64; N_JOINTS],
    pub nrmse_horizon: [f64; N_JOINTS],
    pub nrmse_free_run: [f64; N_JOINTS],
    pub excitation: Excitation,
    /// Ordered: significant effects by score, then the rest by score, then untestable ones.
    pub effects: Vec<Effect>,
    pub regimes: Vec<Regime>,
    pub worst_windows: Vec<Window>,
    /// Encoder resolution found in the angles (rad, per joint; 0 when not quantised).
    pub resolution: [f64; N_JOINTS],
    /// The one-step NRMSE the encoder's rounding alone gives (resolution / sqrt(12) / range).
    pub noise_floor_nrmse: [f64; N_JOINTS],
    /// What decided `significant`: `refit` (each candidate refitted, `refit::decide`),
    /// `screen` (a GP model's signatures) or `none` (a physics model without a training
    /// recording: the screen orders, it does not decide).
    pub decided_by: String,
    /// The base model does not fit, and what would help (never reported as an effect).
    pub base_misfit: Option<String>,
    #[serde(skip)]
    pub series: Series,
}

/// What the plot shows.
#[derive(Debug, Clone, Default)]
pub struct Series {
    pub t: Vec<f64>,
    pub measured: Vec<[f64; N_JOINTS]>,
    pub horizon: Vec<[f64; N_JOINTS]>,
    pub free_run: Vec<[f64; N_JOINTS]>,
}

impl Report {
    pub fn significant(&self) -> Vec<&Effect> {
        self.effects.iter().filter(|e| e.significant).collect()
    }
}

pub(super) fn mean_of(v: &[f64; N_JOINTS]) -> f64 {
    v.iter().sum::<f64>() / N_JOINTS as f64
}

/// Diagnoses `model` on the recording `table` (held-out data).
pub fn diagnose(
    model: &Model,
    table: &Table,
    opts: &Options,
    train_path: Option<&str>,
    model_path: &str,
) -> Result<Report, DiagnoseError> {
    let cutoff = match model {
        Model::Physics(m) => m.cutoff_hz,
        Model::Gp(_) => GP_CUTOFF_HZ,
    };
    let data = Prepared::from_table(table, cutoff)?;
    let n = data.n;
    let (base, effects_in) = match model {
        Model::Physics(m) => (m.config()?, m.effects()),
        Model::Gp(_) => (opts.reference.clone(), Vec::new()),
    };
    let h = opts.horizon.max(1);
    // The physics reference's one-step rollouts: the full model, the mechanics alone
    // (measured pressures) and the pneumatics alone; signatures are differences from them.
    let r1 = rollout(&base, &data, Some(1));
    let rm = rollout_mechanics(&base, &data);
    let (sig_y, err_h, nrmse_one, nrmse_h, nrmse_free, series) = match model {
        Model::Physics(_) => {
            let rh = rollout(&base, &data, Some(h));
            let rf = rollout(&base, &data, None);
            let y: Vec<[f64; N_JOINTS]> = (0..n)
                .map(|i| std::array::from_fn(|j| data.dqf[i][j] - rm.dq[i][j]))
                .collect();
            let eh: Vec<[f64; N_JOINTS]> = (0..n)
                .map(|i| {
                    std::array::from_fn(|j| {
                        if rh.valid[i] {
                            data.q[i][j] - rh.q[i][j]
                        } else {
                            f64::NAN
                        }
                    })
                })
                .collect();
            let series = Series {
                t: data.t.clone(),
                measured: data.q.clone(),
                horizon: rh.q.clone(),
                free_run: rf.q.clone(),
            };
            (
                y,
                eh,
                nrmse(&data, &r1),
                nrmse(&data, &rh),
                nrmse(&data, &rf),
                series,
            )
        }
        Model::Gp(g) => {
            let (y, q1) = gp_one_step(g, table, &data)?;
            let one = nrmse_of(&y, &data);
            let (_, free) = crate::model::dynamics::free_run(g, table, "", 0.05)?;
            let fr: Vec<[f64; N_JOINTS]> = (0..n)
                .map(|i| std::array::from_fn(|j| free.get(j).map_or(f64::NAN, |f| f[i])))
                .collect();
            let free_err: Vec<[f64; N_JOINTS]> = (0..n)
                .map(|i| std::array::from_fn(|j| data.q[i][j] - fr[i][j]))
                .collect();
            let nf = nrmse_of(&free_err, &data);
            let series = Series {
                t: data.t.clone(),
                measured: data.q.clone(),
                horizon: q1,
                free_run: fr,
            };
            (y.clone(), y, one, one, nf, series)
        }
    };
    // Rows scored: every joint's residual and every prediction finite.
    let valid: Vec<bool> = (0..n)
        .map(|i| r1.valid[i] && sig_y[i].iter().all(|v| v.is_finite()))
        .collect();
    let rows = scored_rows(&valid);
    if rows.len() < 4 * opts.block {
        return Err(DiagnoseError::TooFewRows {
            rows: rows.len(),
            need: 4 * opts.block,
        });
    }
    let base_mech = predict_channels(&base, &data, &rows, Channels::Mechanics);
    let base_pneu = predict_channels(&base, &data, &rows, Channels::Pressures);
    let (nu_mech, nu_pneu) = match model {
        Model::Physics(m) => (
            nuisance(
                &base,
                &m.free,
                &data,
                &rows,
                Channels::Mechanics,
                &base_mech,
            ),
            nuisance(
                &base,
                &m.free,
                &data,
                &rows,
                Channels::Pressures,
                &base_pneu,
            ),
        ),
        Model::Gp(_) => (Vec::new(), Vec::new()),
    };
    let sc = Scoring::new(
        rows.clone(),
        (0..N_JOINTS)
            .map(|j| {
                let mut v: Vec<f64> = rows.iter().map(|&i| sig_y[i][j]).collect();
                winsorize(&mut v);
                v
            })
            .collect(),
        opts.block,
        nu_mech,
    );
    // Pneumatic residual: measured minus predicted pressure, up to PNEUMATIC_HORIZON steps
    // after anchoring.
    let sc_p = Scoring::new(
        rows.clone(),
        (0..crate::data::N_MUSCLES)
            .map(|m| {
                rows.iter()
                    .enumerate()
                    .map(|(k, &i)| data.p[i][m] - base_pneu[m][k])
                    .collect()
            })
            .collect(),
        opts.block,
        nu_pneu,
    );
    // The excitation: what the data can reveal.
    let dt = data.dt;
    let duration = n as f64 * dt;
    let exc = Excitation {
        duration_s: duration,
        reversals: std::array::from_fn(|j| {
            reversals(&data.dqf.iter().map(|r| r[j]).collect::<Vec<_>>(), 0.05)
        }),
        max_speed: std::array::from_fn(|j| data.dqf.iter().map(|r| r[j].abs()).fold(0.0, f64::max)),
        max_command_step: data
            .p_des
            .windows(2)
            .map(|w| {
                (0..w[0].len())
                    .map(|m| (w[1][m] - w[0][m]).abs())
                    .fold(0.0, f64::max)
            })
            .fold(0.0, f64::max),
    };
    let max_rev = *exc.reversals.iter().max().unwrap_or(&0);
    let max_speed = exc.max_speed.iter().copied().fold(0.0, f64::max);
    let cannot = |e: &str| -> Option<String> {
        match e {
            "hysteresis" | "friction" if max_rev < 4 => Some(format!(
                "the data has {max_rev} velocity reversals (at least 4 on one joint needed)"
            )),
            "viscous" | "drag" | "slack" if max_speed < 0.5 => Some(format!(
                "no fast segment: the fastest joint moves at {max_speed:.2} rad/s (0.5 needed)"
            )),
            "delay" if exc.max_command_step < 0.02 => Some(format!(
                "commands change by at most {:.3} bar per step: too smooth to reveal a delay",
                exc.max_command_step
            )),
            "thermal" if duration < 20.0 => Some(format!(
                "{duration:.1} s of data: too short for a thermal drift (20 s needed)"
            )),
            _ => None,
        }
    };
    let mut rng = Rng::stream(opts.seed, 0xd1a6);
    let remedy = |e: &str| -> Remedy {
        Remedy {
            adds: e.into(),
            train: train_path.map(str::to_string),
            model: model_path.into(),
            refit: match model {
                Model::Physics(_) => Refit::Calibrate,
                Model::Gp(g) => Refit::FitGp {
                    features: gp_features(&g.features, e)
                        .unwrap_or_else(|_| format!("{},{}", g.features, gp_terms(e))),
                    flags: g.fit_flags(),
                },
            },
        }
    };
    let physics = matches!(model, Model::Physics(_));
    // The reference dead time (the plant's default), the unit of the delay's `scale`.
    let reference_delay_ms = crate::plant::config::effect_spec("delay")
        .and_then(|e| e.params.iter().find(|p| p.name == "delay_ms"))
        .map_or(12.0, |p| p.default[0]);
    let mut effects = Vec::new();
    // The significant mechanical families, removed before the missing-state test.
    let mut families: Vec<Vec<Vec<Vec<f64>>>> = Vec::new();
    for e in candidates() {
        if effects_in.iter().any(|x| x == e) {
            continue;
        }
        let no_gp_form = (!physics && gp_terms(e).is_empty()).then(|| {
            "a GP of each joint apart has no term for it (name the other joints' columns, \
             e.g. q_2[t..t-1], in --features to let the GP learn it)"
                .to_string()
        });
        if let Some(why) = no_gp_form.or_else(|| cannot(e)) {
            effects.push(Effect {
                name: e.into(),
                score: 0.0,
                p_value: None,
                significant: false,
                estimate: Default::default(),
                note: Some(format!("not testable: {why}")),
                remedy: None,
                screen: None,
            });
            continue;
        }
        // Delay acts on the pneumatics: physics models are scored on the pressure residual.
        // A GP's residual mixes both, so its delay signature is the whole model's velocity.
        let base_full;
        let (ch, scr, r0) = match (e, model) {
            ("delay", Model::Physics(_)) => (Channels::Pressures, &sc_p, &base_pneu),
            ("delay", Model::Gp(_)) => {
                // The base's one-step velocities: `r1`, already simulated.
                base_full = (0..N_JOINTS)
                    .map(|j| rows.iter().map(|&i| r1.dq[i][j]).collect())
                    .collect::<Vec<Vec<f64>>>();
                (Channels::Full, &sc, &base_full)
            }
            _ => (Channels::Mechanics, &sc, &base_mech),
        };
        let sig = |edit: &dyn Fn(&mut PlantConfig)| signature(&base, r0, &data, &rows, ch, edit);
        let mut estimate = std::collections::BTreeMap::new();
        let family: Vec<Vec<Vec<f64>>> = match e {
            "delay" => {
                // Scan the dead time and keep the best-scoring signature. Short delays act
                // linearly (the signature of `k x ms` is about `k` times that of `ms`), so
                // the estimate is the scanned delay times the signature's fitted size.
                let mut best = (f64::NAN, 0.0, Vec::new());
                for ms in [4.0, 8.0, 12.0, 16.0, 24.0, 32.0, 48.0] {
                    let f = sig(&|c| {
                        enable(c, "delay");
                        set(c, "delay", "delay_ms", |_| ms);
                    });
                    let fam: Vec<Vec<Vec<f64>>> = f.into_iter().map(|x| vec![x]).collect();
                    let s = scr.score(&fam, 0);
                    // The first scanned delay stands until a finite score beats it.
                    if best.2.is_empty() || s > best.0 || (best.0.is_nan() && s.is_finite()) {
                        best = (s, ms, fam);
                    }
                }
                if physics {
                    let ms = best.1 * scr.coefficient(&best.2);
                    estimate.insert("delay_ms".into(), ms);
                    estimate.insert("scale".into(), ms / reference_delay_ms);
                } else {
                    estimate.insert("delay_ms".into(), best.1);
                }
                best.2
            }
            _ => {
                let f1 = sig(&|c| enable(c, e));
                let f2 = sig(&|c| {
                    enable(c, e);
                    match e {
                        "hysteresis" => set(c, e, "length_scale", |v| 4.0 * v),
                        "friction" => {
                            let cou = c.effects[e].params["coulomb"].clone();
                            c.effects
                                .get_mut(e)
                                .unwrap()
                                .params
                                .insert("stiction".into(), cou);
                        }
                        "slack" => set(c, e, "slack", |v| 2.0 * v),
                        "thermal" => set(c, e, "time_constant", |v| 0.25 * v),
                        _ => c.effects.get_mut(e).unwrap().scale = 2.0,
                    }
                });
                let fam: Vec<Vec<Vec<f64>>> = (0..f1.len())
                    .map(|j| {
                        if e == "viscous" || e == "drag" {
                            vec![f1[j].clone()]
                        } else {
                            vec![f1[j].clone(), f2[j].clone()]
                        }
                    })
                    .collect();
                if physics {
                    estimate.insert("scale".into(), scr.coefficient(&fam));
                }
                fam
            }
        };
        let (score, p) = scr.test(&family, opts.permutations, &mut rng);
        // A size is measured against a physics model's own prediction; a GP's residual is in
        // other units and has partly learned the effect, so there only the score counts.
        let size_ok = !physics || estimate.get("scale").is_some_and(|&v| v >= opts.min_scale);
        let significant = p <= opts.alpha && score >= opts.min_score && size_ok;
        estimate.insert("explained_fraction".into(), score);
        effects.push(Effect {
            name: e.into(),
            score,
            p_value: Some(p),
            significant,
            estimate,
            note: None,
            remedy: Some(remedy(e)),
            screen: None,
        });
        if significant && ch == Channels::Mechanics {
            families.push(family);
        }
    }
    // Missing state: the residual's predictability from its own past (10, 20, 40 rows back,
    // beyond the filter's memory) after the significant effects.
    {
        let nr = rows.len();
        let mut resid = sc.y.clone();
        if !families.is_empty() {
            for j in 0..N_JOINTS {
                // In-sample removal (the partial residual).
                let cols: Vec<&[f64]> = families
                    .iter()
                    .flat_map(|f| f[j].iter().map(|c| c.as_slice()))
                    .collect();
                let beta = lstsq(&resid[j], &cols, &vec![true; nr]);
                let fit: Vec<f64> = (0..nr).map(|i| fitted(&beta, &cols, i)).collect();
                for (r, f) in resid[j].iter_mut().zip(fit) {
                    *r -= f;
                }
            }
        }
        let lagged: Vec<Vec<Vec<f64>>> = (0..N_JOINTS)
            .map(|j| {
                [10usize, 20, 40]
                    .iter()
                    .map(|&l| {
                        (0..nr)
                            .map(|i| if i >= l { resid[j][i - l] } else { 0.0 })
                            .collect()
                    })
                    .collect()
            })
            .collect();
        let sc2 = Scoring::new(rows.clone(), resid, opts.block, sc.nuisance.clone());
        let (score, p) = sc2.test(&lagged, opts.permutations, &mut rng);
        let significant = p <= opts.alpha && score >= opts.min_score;
        effects.push(Effect {
            name: "missing-state".into(),
            score,
            p_value: Some(p),
            significant,
            estimate: [("explained_fraction".to_string(), score)]
                .into_iter()
                .collect(),
            note: Some(
                "the residual is predictable from its own past: an unobserved state no candidate \
                 effect explains (add lagged states, e.g. a GP with q[t..t-3])"
                    .into(),
            ),
            remedy: match model {
                Model::Gp(_) => Some(remedy("missing-state")),
                Model::Physics(_) => None,
            },
            screen: None,
        });
    }
    // Quantisation: the encoder floor.
    let res: [f64; N_JOINTS] =
        std::array::from_fn(|j| resolution(&data.q.iter().map(|r| r[j]).collect::<Vec<_>>()));
    let floor: [f64; N_JOINTS] =
        std::array::from_fn(|j| res[j] / 12f64.sqrt() / data.range_of_joint(j));
    if res.iter().any(|&r| r > 0.0) {
        // The model is at the floor when every quantised joint is: one joint predicted to
        // its encoder's resolution says nothing of the others.
        let ratio = (0..N_JOINTS)
            .filter(|&j| res[j] > 0.0)
            .map(|j| floor[j] / nrmse_one[j].max(1e-300))
            .fold(f64::INFINITY, f64::min);
        let mut est = std::collections::BTreeMap::new();
        est.insert(
            "resolution_deg".to_string(),
            res.iter().copied().fold(0.0, f64::max).to_degrees(),
        );
        est.insert("floor_over_one_step_nrmse".to_string(), ratio);
        effects.push(Effect {
            name: "quantization".into(),
            score: ratio.min(1.0).powi(2),
            p_value: None,
            significant: false,
            estimate: est,
            note: Some(format!(
                "encoder floor: rounding alone gives a one-step NRMSE of {:.2e}; {}",
                floor.iter().copied().fold(0.0, f64::max),
                if ratio > 0.67 {
                    "the model is at the noise floor: stop here"
                } else {
                    "the model is above it"
                }
            )),
            remedy: None,
            screen: None,
        });
    }
    effects.sort_by(|a, b| {
        let key = |e: &Effect| (e.significant, e.p_value.is_some(), e.score);
        let (ka, kb) = (key(a), key(b));
        kb.0.cmp(&ka.0)
            .then(kb.1.cmp(&ka.1))
            .then(kb.2.total_cmp(&ka.2))
    });
    Ok(Report {
        model_kind: model.kind().into(),
        model_effects: effects_in,
        rows: rows.len(),
        horizon: h,
        nrmse_one_step: nrmse_one,
        nrmse_horizon: nrmse_h,
        nrmse_free_run: nrmse_free,
        excitation: exc,
        effects,
        regimes: regimes(table, &data, &err_h),
        worst_windows: worst_windows(&data, &err_h, (1.0 / dt).round() as usize),
        resolution: res,
        noise_floor_nrmse: floor,
        decided_by: if physics { "none" } else { "screen" }.into(),
        base_misfit: None,
        series,
    })
}
