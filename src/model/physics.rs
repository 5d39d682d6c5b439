//! Physics models of the arm that a user calibrates to measured data: the simulated plant's
//! own equations (`plant::SimArm`) with a chosen set of effects, whose free parameters are
//! fitted by robust Levenberg-Marquardt to the prediction error on a recording.
//!
//! Prediction from measurements ("anchored rollout"): at every `horizon`-th row the model's
//! observable state is set to the measured one (angles and velocities from the zero-phase
//! filtered angles, measured pressures); then it steps with the recorded commands. Its
//! unobserved states (braid hysteresis, rubber temperature, tendon slack, the delay line)
//! run on along the whole segment. `horizon = 1` is one-step-ahead prediction, a large
//! horizon a free run. Sensor effects (quantisation, pressure noise) are never part of a
//! model: it predicts the true state, which the measurement then differs from.
//!
//! NRMSE as in Eq. 3.15 (standard form, see `dynamics`): RMSE of the predicted angle over the
//! predicted rows divided by the range of the measured angle.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::data::filter::{butter_lowpass_sos, central_difference, filtfilt, FilterError};
use crate::data::table::ContractError;
use crate::data::{Table, N_JOINTS, N_MUSCLES};
use crate::linalg::{solve_spd, spd_inverse};
use crate::plant::config::{effect_spec, ConfigError, Diagnosis, Per, ARM, EFFECTS};
use crate::plant::{Plant, PlantConfig, SimArm};

pub const PHYSICS_FORMAT: &str = "pam-physics";
/// Version 2: `free` names the parameters and their uncertainty only; every value lives once,
/// in `plant` (version 1 also kept a copy of each value, which nothing read).
pub const PHYSICS_VERSION: u32 = 2;

/// Fewest predicted rows per free parameter that `calibrate` accepts.
pub const MIN_ROWS_PER_PARAM: usize = 10;

/// Effects a physics model never includes: they act on the sensors, not the arm.
pub fn sensor_effects() -> impl Iterator<Item = &'static str> {
    EFFECTS
        .iter()
        .filter(|e| e.diagnosis == Diagnosis::Sensor)
        .map(|e| e.name)
}

/// Sample rates a physics model runs at (Hz): the recording's own rate is the model's step.
pub const RATE_RANGE_HZ: (f64, f64) = (20.0, 1000.0);

/// Largest deviation of a step of `t` from the median period, as a fraction of it, that
/// still counts as uniform sampling (timestamp jitter); a step above 1.5 periods is a gap
/// between segments instead.
pub const JITTER: f64 = 0.1;

/// Why a recording cannot be prepared for a physics model, a free set cannot be chosen, or
/// a calibration ends without a model. The commands add the file name in front.
#[derive(Debug, thiserror::Error)]
pub enum PhysicsError {
    #[error(transparent)]
    Contract(#[from] ContractError),
    #[error("missing column `{0}` (f64)")]
    MissingColumn(String),
    #[error("missing column `t`")]
    NoTime,
    #[error("cannot tell the sample interval from column `t`")]
    NoInterval,
    #[error(
        "sampled at {rate:.4} Hz (median step {dt} s): physics models run at the recording's \
         rate, which must lie in {} to {} Hz",
        RATE_RANGE_HZ.0,
        RATE_RANGE_HZ.1
    )]
    Rate { rate: f64, dt: f64 },
    #[error(
        "not uniformly sampled: row {row} is {step} s after the row before, the median period \
         is {dt} s (a model steps once per row; resample the recording to a uniform rate)"
    )]
    NotUniform { row: usize, step: f64, dt: f64 },
    #[error("no segment of at least 2 contiguous rows")]
    NoSegment,
    #[error("cut-off {cutoff_hz} Hz must lie between 0 and the Nyquist frequency {nyquist} Hz")]
    Cutoff { cutoff_hz: f64, nyquist: f64 },
    #[error(transparent)]
    Filter(#[from] FilterError),
    /// `--free` or `--fix` names no parameter.
    #[error("--{flag}: {error}")]
    FreeFlag {
        flag: &'static str,
        error: FreeNameError,
    },
    #[error("--fix {fix} and --free {free} name the same parameter: free it or fix it")]
    FreeAndFixed { fix: String, free: String },
    #[error(
        "free parameter {name} belongs to effect `{effect}`, which the model does not include \
         (add --with {effect})"
    )]
    EffectOff { name: String, effect: String },
    #[error(
        "too few rows to calibrate: {rows} predicted rows for {np} free parameters (need at \
         least {need}: a longer recording, or fewer --free)"
    )]
    TooFewRows { rows: usize, np: usize, need: usize },
    #[error(
        "the longest contiguous stretch has {longest} rows, not more than --horizon {horizon}: \
         a shorter --horizon, or a recording without gaps"
    )]
    TooShort { longest: usize, horizon: usize },
    #[error("the starting parameters are not a valid plant")]
    InvalidStart,
    #[error("the drawn start is not a valid plant: {0}")]
    DrawnStart(ConfigError),
    #[error(
        "the fit ended with a non-finite parameter or prediction error; no model written \
         (check the recording with `pam check`)"
    )]
    NonFinite,
    #[error("no start ended in a model with a finite prediction error")]
    NoFiniteStart,
    #[error("no start ended in a model")]
    NoModel,
    #[error("no start to calibrate from")]
    NoStart,
    #[error(transparent)]
    ModelFile(#[from] ModelFileError),
}

/// A free parameter's name that names none (`text`, as given, and why).
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("`{text}`: {why}")]
pub struct FreeNameError {
    pub text: String,
    pub why: FreeNameWhy,
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum FreeNameWhy {
    #[error("expected NAME[INDEX]")]
    Index,
    #[error("expected EFFECT.PARAM (e.g. viscous.damping[2])")]
    NoEffect,
    #[error("unknown effect `{0}`")]
    UnknownEffect(String),
    #[error("`{effect}` has no parameter `{param}`")]
    NoParam { effect: String, param: String },
    #[error("index {index} out of range (0..{len})")]
    OutOfRange { index: usize, len: usize },
    #[error("a scalar takes no index")]
    ScalarIndex,
}

/// Why a physics model file cannot be read; every field is checked.
#[derive(Debug, thiserror::Error)]
pub enum ModelFileError {
    #[error("not a model file (JSON: {0})")]
    NotJson(String),
    #[error("format `{0}` is not `{PHYSICS_FORMAT}`")]
    Format(String),
    #[error("not a pam model file (no `format` field)")]
    NoFormat,
    #[error(
        "model version {} is not supported (this pam reads version {PHYSICS_VERSION})",
        .0.map_or("missing".to_string(), |v| v.to_string())
    )]
    Version(Option<u64>),
    #[error("corrupt model file: {0}")]
    Corrupt(String),
    #[error("its plant configuration: {0}")]
    Plant(ConfigError),
    #[error("free[{k}]: {error}")]
    FreeName { k: usize, error: FreeNameError },
    #[error("free[{k}]: `{name}` names {n} parameters; a model file names each with its index")]
    FreeMany { k: usize, name: String, n: usize },
    #[error("free[{k}]: `{name}` belongs to effect `{effect}`, which the plant has switched off")]
    FreeOff {
        k: usize,
        name: String,
        effect: String,
    },
    #[error("free[{k}]: std {std} is not a finite number >= 0")]
    FreeStd { k: usize, std: f64 },
    #[error("free[{k}]: `{name}` is named twice")]
    FreeTwice { k: usize, name: String },
    #[error("cutoff_hz {0} must be a positive number")]
    CutoffHz(f64),
    #[error("horizon must be at least 1")]
    Horizon,
    #[error("fit: its horizon or cost does not match a calibration")]
    Fit,
}

/// A recording prepared for physics models: raw and filtered angles, velocities of the
/// filtered angles, pressures and commands, and its contiguous segments.
#[derive(Debug, Clone)]
pub struct Prepared {
    pub n: usize,
    pub dt: f64,
    pub t: Vec<f64>,
    pub q: Vec<[f64; N_JOINTS]>,
    pub qf: Vec<[f64; N_JOINTS]>,
    pub dqf: Vec<[f64; N_JOINTS]>,
    pub p: Vec<[f64; N_MUSCLES]>,
    pub p_des: Vec<[f64; N_MUSCLES]>,
    /// `[start, end)` row ranges without a time gap or an episode change.
    pub segments: Vec<(usize, usize)>,
    /// Low-pass cut-off used for `qf` and `dqf` (Hz).
    pub cutoff_hz: f64,
}

fn rows_of<const K: usize>(table: &Table, prefix: &str) -> Result<Vec<[f64; K]>, PhysicsError> {
    let cols: Vec<&[f64]> = (0..K)
        .map(|i| {
            let name = format!("{prefix}{i}");
            table.f64(&name).ok_or(PhysicsError::MissingColumn(name))
        })
        .collect::<Result<_, _>>()?;
    Ok((0..table.nrows())
        .map(|r| std::array::from_fn(|i| cols[i][r]))
        .collect())
}

impl Prepared {
    /// Reads the contract columns and filters the angles (4th-order zero-phase Butterworth at
    /// `cutoff_hz`, per segment) for the velocities the model is anchored with.
    pub fn from_table(table: &Table, cutoff_hz: f64) -> Result<Prepared, PhysicsError> {
        table.validate_contract()?;
        let n = table.nrows();
        let t = table.f64("t").ok_or(PhysicsError::NoTime)?.to_vec();
        let dt = table.dt().ok_or(PhysicsError::NoInterval)?;
        let rate = 1.0 / dt;
        if !(RATE_RANGE_HZ.0..=RATE_RANGE_HZ.1).contains(&rate) {
            return Err(PhysicsError::Rate { rate, dt });
        }
        let q: Vec<[f64; N_JOINTS]> = rows_of(table, "q_")?;
        let p = rows_of(table, "p_")?;
        let p_des = rows_of(table, "p_des_")?;
        // The model steps once per row, so the rows must be evenly spaced (gaps aside).
        if let Some(i) = (1..n).find(|&i| {
            let step = t[i] - t[i - 1];
            step <= 1.5 * dt && (step - dt).abs() > JITTER * dt
        }) {
            return Err(PhysicsError::NotUniform {
                row: i,
                step: t[i] - t[i - 1],
                dt,
            });
        }
        let segments: Vec<(usize, usize)> = table
            .segments()
            .into_iter()
            .filter(|s| s.len() >= 2)
            .map(|s| (s.start, s.end))
            .collect();
        if segments.is_empty() {
            return Err(PhysicsError::NoSegment);
        }
        let fs = 1.0 / dt;
        if !(cutoff_hz > 0.0 && cutoff_hz < 0.5 * fs) {
            return Err(PhysicsError::Cutoff {
                cutoff_hz,
                nyquist: 0.5 * fs,
            });
        }
        let sos = butter_lowpass_sos(4, cutoff_hz, fs)?;
        let mut qf = q.clone();
        let mut dqf = vec![[0.0; N_JOINTS]; n];
        for &(s, e) in &segments {
            for j in 0..N_JOINTS {
                let raw: Vec<f64> = (s..e).map(|i| q[i][j]).collect();
                // Too short for the filter's edge handling: use the raw angles.
                let f = filtfilt(&sos, &raw).unwrap_or(raw);
                let d = central_difference(&f, &t[s..e])?;
                for (k, i) in (s..e).enumerate() {
                    qf[i][j] = f[k];
                    dqf[i][j] = d[k];
                }
            }
        }
        Ok(Prepared {
            n,
            dt,
            t,
            q,
            qf,
            dqf,
            p,
            p_des,
            segments,
            cutoff_hz,
        })
    }

    /// Range (max - min) of joint `j`'s measured angle, the NRMSE denominator (1 if constant).
    pub fn range_of_joint(&self, j: usize) -> f64 {
        let (lo, hi) = self
            .q
            .iter()
            .fold((f64::MAX, f64::MIN), |(l, h), r| (l.min(r[j]), h.max(r[j])));
        if hi > lo {
            hi - lo
        } else {
            1.0
        }
    }
}

/// Predicted angles and velocities per row (made from earlier rows); `valid[i]` is false
/// where no prediction exists (the first row of each segment). Every valid row is scored:
/// the prediction at an anchored row was made before the anchoring (it is the one that ran
/// the longest since the last anchor), so it is a prediction like any other.
#[derive(Debug, Clone)]
pub struct Rollout {
    pub q: Vec<[f64; N_JOINTS]>,
    pub dq: Vec<[f64; N_JOINTS]>,
    /// Predicted pressures (bar).
    pub p: Vec<[f64; N_MUSCLES]>,
    pub valid: Vec<bool>,
    /// Rows where the model's state was then set to the measurement.
    pub anchored: Vec<bool>,
}

/// The configuration a model simulates: sensor effects off.
pub fn model_config(cfg: &PlantConfig) -> PlantConfig {
    let mut c = cfg.clone();
    for e in sensor_effects() {
        if let Some(x) = c.effects.get_mut(e) {
            x.enabled = false;
        }
    }
    c
}

/// Anchored rollout of `cfg` over `data`, re-anchoring every `horizon` rows (`None`: only at
/// the start of each segment, a free run). `horizon = Some(1)` is the one-step prediction of
/// the whole model; its `p` is the one-step prediction of the pneumatics.
pub fn rollout(cfg: &PlantConfig, data: &Prepared, horizon: Option<usize>) -> Rollout {
    run_anchored(
        cfg,
        data,
        horizon.unwrap_or(usize::MAX).max(1),
        Stepping::Whole,
    )
}

/// One-step predictions of the mechanics alone: anchored at every row, with the pressures
/// forced along the measured ones over the step (the pneumatics play no part).
pub fn rollout_mechanics(cfg: &PlantConfig, data: &Prepared) -> Rollout {
    run_anchored(cfg, data, 1, Stepping::Forced)
}

/// Anchored rollout of the mechanics alone over `horizon` rows: the pressures forced along the
/// measured ones, so that the pneumatics play no part (the mechanics stage of
/// [`calibrate_staged`]).
pub fn rollout_forced(cfg: &PlantConfig, data: &Prepared, horizon: usize) -> Rollout {
    run_anchored(cfg, data, horizon.max(1), Stepping::Forced)
}

/// [`rollout`]'s pressures alone (the pneumatics stage of [`calibrate_staged`]): `p` is the
/// same bit for bit, at a fraction of the cost where the pneumatics do not depend on the
/// motion ([`SimArm::pressures_only`]); `q` and `dq` are not predicted (NaN).
pub fn rollout_pressures(cfg: &PlantConfig, data: &Prepared, horizon: usize) -> Rollout {
    run_anchored(cfg, data, horizon.max(1), Stepping::Pressures)
}

/// What [`run_anchored`] steps.
#[derive(Clone, Copy, PartialEq)]
enum Stepping {
    /// The whole model with the recorded commands.
    Whole,
    /// The mechanics, with the measured pressures forced.
    Forced,
    /// The pneumatics, with the recorded commands; the angles are not predicted.
    Pressures,
}

/// The loop behind them: per segment a fresh model, anchored every `every` rows, stepped
/// with the recorded commands (and, if forced, the measured pressures).
fn run_anchored(cfg: &PlantConfig, data: &Prepared, every: usize, stepping: Stepping) -> Rollout {
    let mut cfg = model_config(cfg);
    // One model step per row: the recording's period, whatever rate the file was made at
    // (kept as configured when it agrees to rounding: a median of differences of float
    // times is 100 Hz to 1e-13, not exactly).
    if let Some(hz) = cfg.arm.get_mut("control_hz") {
        let rate = 1.0 / data.dt;
        if (rate - hz[0]).abs() > 1e-6 * hz[0] {
            hz[0] = rate;
        }
    }
    let n = data.n;
    let mut out = Rollout {
        q: vec![[f64::NAN; N_JOINTS]; n],
        dq: vec![[f64::NAN; N_JOINTS]; n],
        p: vec![[f64::NAN; N_MUSCLES]; n],
        valid: vec![false; n],
        anchored: vec![false; n],
    };
    for &(s, e) in &data.segments {
        let mut sim = SimArm::new(&cfg, 0).unobserved();
        if stepping == Stepping::Pressures {
            sim = sim.pressures_only();
        }
        // With the volume change on, the pneumatics step the whole arm and its angles are
        // a prediction like any other.
        let angles = !sim.steps_pressures_only();
        sim.reset_commands(&data.p_des[s]);
        for i in s..e - 1 {
            if (i - s) % every == 0 {
                sim.anchor(&data.qf[i], &data.dqf[i], &data.p[i]);
                out.anchored[i] = true;
            }
            if stepping == Stepping::Forced {
                sim.step_with_pressures(&data.p_des[i], &data.p[i], &data.p[i + 1]);
            } else {
                sim.step(&data.p_des[i]);
            }
            let st = sim.true_state();
            if angles {
                out.q[i + 1] = st.q;
                out.dq[i + 1] = st.dq;
            }
            out.p[i + 1] = st.p;
            out.valid[i + 1] = true;
        }
    }
    out
}

/// NRMSE per joint of a rollout's angles against the measured (raw) angles.
pub fn nrmse(data: &Prepared, r: &Rollout) -> [f64; N_JOINTS] {
    nrmse_from(data, r, 0)
}

/// [`nrmse`] on the rows from `from` on, over the ranges of the whole recording: the finite
/// errors of the rows the rollout predicted (Eq. 3.15).
pub fn nrmse_from(data: &Prepared, r: &Rollout, from: usize) -> [f64; N_JOINTS] {
    std::array::from_fn(|j| {
        let errors = (from..data.n)
            .filter(|&i| r.valid[i])
            .map(|i| data.q[i][j] - r.q[i][j])
            .filter(|e| e.is_finite());
        crate::stats::nrmse(errors, data.range_of_joint(j))
    })
}

/// One free parameter: `effect.param[index]`, or `effect.scale`, or `arm.param[index]`. Its
/// value, bounds and unit come from the plant configuration and the effect table; a model
/// file stores only its name and uncertainty.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FreeParam {
    pub effect: String,
    pub param: String,
    pub index: Option<usize>,
    pub value: f64,
    /// One standard deviation from the calibration (None before it).
    pub std: Option<f64>,
    pub min: f64,
    pub max: f64,
    pub unit: String,
    /// The effect table's typical size for a value of 0 (0: a thousandth of the range).
    #[serde(skip)]
    pub typical: f64,
}

impl FreeParam {
    pub fn name(&self) -> String {
        match self.index {
            Some(i) => format!("{}.{}[{i}]", self.effect, self.param),
            None => format!("{}.{}", self.effect, self.param),
        }
    }

    fn typical(&self) -> f64 {
        let span = if self.max.is_finite() {
            self.max - self.min
        } else {
            1.0
        };
        let floor = if self.typical > 0.0 {
            self.typical
        } else {
            1e-3 * span
        };
        self.value.abs().max(floor).max(1e-12)
    }
}

/// Reads the current value of a parameter from a configuration.
pub fn get_param(cfg: &PlantConfig, fp: &FreeParam) -> f64 {
    if fp.effect == "arm" {
        return cfg.arm[&fp.param][fp.index.unwrap_or(0)];
    }
    let e = &cfg.effects[&fp.effect];
    if fp.param == "scale" {
        e.scale
    } else {
        e.params[&fp.param][fp.index.unwrap_or(0)]
    }
}

/// Writes a parameter value into a configuration (a scalar parameter without index).
pub fn set_param(cfg: &mut PlantConfig, fp: &FreeParam, v: f64) {
    if fp.effect == "arm" {
        cfg.arm.get_mut(&fp.param).expect("checked")[fp.index.unwrap_or(0)] = v;
        return;
    }
    let e = cfg.effects.get_mut(&fp.effect).expect("checked");
    if fp.param == "scale" {
        e.scale = v;
    } else {
        let vals = e.params.get_mut(&fp.param).expect("checked");
        match fp.index {
            Some(i) => vals[i] = v,
            None => vals.iter_mut().for_each(|x| *x = v),
        }
    }
}

/// Parses `effect.param`, `effect.param[i]`, `effect.scale` or `arm.param[i]`; a per-joint
/// or per-muscle parameter without an index expands to all of its elements.
pub fn parse_free(cfg: &PlantConfig, text: &str) -> Result<Vec<FreeParam>, FreeNameError> {
    let bad = |why| FreeNameError {
        text: text.to_string(),
        why,
    };
    let (head, index) = match text.split_once('[') {
        Some((h, rest)) => {
            let i = rest
                .strip_suffix(']')
                .and_then(|s| s.parse::<usize>().ok())
                .ok_or_else(|| bad(FreeNameWhy::Index))?;
            (h, Some(i))
        }
        None => (text, None),
    };
    let (effect, param) = head
        .split_once('.')
        .ok_or_else(|| bad(FreeNameWhy::NoEffect))?;
    let spec = if effect == "arm" {
        ARM.iter().find(|s| s.name == param)
    } else {
        let es =
            effect_spec(effect).ok_or_else(|| bad(FreeNameWhy::UnknownEffect(effect.into())))?;
        if param == "scale" {
            return Ok(vec![FreeParam {
                effect: effect.into(),
                param: "scale".into(),
                index: None,
                value: cfg.effects[effect].scale,
                std: None,
                min: 0.0,
                max: 100.0,
                unit: "1".into(),
                typical: 0.0,
            }]);
        }
        es.params.iter().find(|s| s.name == param)
    }
    .ok_or_else(|| {
        bad(FreeNameWhy::NoParam {
            effect: effect.into(),
            param: param.into(),
        })
    })?;
    let len = spec.per.len();
    let idx: Vec<Option<usize>> = match (index, spec.per) {
        (Some(i), _) if i >= len => {
            return Err(bad(FreeNameWhy::OutOfRange { index: i, len }));
        }
        (Some(_), Per::Scalar) => return Err(bad(FreeNameWhy::ScalarIndex)),
        (Some(i), _) => vec![Some(i)],
        (None, Per::Scalar) => vec![None],
        (None, _) => (0..len).map(Some).collect(),
    };
    let mut out = Vec::new();
    for index in idx {
        let mut fp = FreeParam {
            effect: effect.into(),
            param: param.into(),
            index,
            value: 0.0,
            std: None,
            min: spec.min,
            max: spec.max,
            unit: spec.unit.into(),
            typical: spec.typical,
        };
        fp.value = get_param(cfg, &fp);
        out.push(fp);
    }
    Ok(out)
}

/// Default free parameters of one effect (the effect table's `default_free`, then its
/// `refine_free`).
pub fn default_free_of(cfg: &PlantConfig, effect: &str) -> Vec<FreeParam> {
    effect_spec(effect)
        .into_iter()
        .flat_map(|e| e.default_free.iter().chain(e.refine_free))
        .flat_map(|n| parse_free(cfg, n).expect("the default list is valid"))
        .collect()
}

/// The free set of a model once `effect` is added to it: whatever of the effect's parameters
/// was free gives way to its defaults ([`default_free_of`], at their values in `cfg`). The
/// one rule behind `pam calibrate --model M --with E`, a ladder's step and a candidate's
/// refit.
pub fn free_with(cfg: &PlantConfig, free: &[FreeParam], effect: &str) -> Vec<FreeParam> {
    let mut out: Vec<FreeParam> = free
        .iter()
        .filter(|f| f.effect != effect)
        .cloned()
        .collect();
    out.extend(default_free_of(cfg, effect));
    out
}

/// The free set as `pam calibrate --free` and `--fix` change it: `free` (names as
/// [`parse_free`] reads them) replaces `default` when given, then `fix` removes parameters;
/// one named by both is refused, and so is a free parameter of an effect `cfg` leaves off
/// (it has no influence and no defined uncertainty).
pub fn choose_free(
    cfg: &PlantConfig,
    default: Vec<FreeParam>,
    free: &[String],
    fix: &[String],
) -> Result<Vec<FreeParam>, PhysicsError> {
    let flag = |flag| move |error| PhysicsError::FreeFlag { flag, error };
    let mut out = default;
    if !free.is_empty() {
        out = Vec::new();
        for f in free {
            out.extend(parse_free(cfg, f).map_err(flag("free"))?);
        }
    }
    for f in fix {
        let fixed = parse_free(cfg, f).map_err(flag("fix"))?;
        if let Some(both) = free.iter().find(|x| {
            parse_free(cfg, x).is_ok_and(|xs| {
                xs.iter()
                    .any(|a| fixed.iter().any(|b| a.name() == b.name()))
            })
        }) {
            return Err(PhysicsError::FreeAndFixed {
                fix: f.clone(),
                free: both.clone(),
            });
        }
        out.retain(|x| !fixed.iter().any(|y| y.name() == x.name()));
    }
    if let Some(f) = out
        .iter()
        .find(|f| f.effect != "arm" && !cfg.enabled(&f.effect))
    {
        return Err(PhysicsError::EffectOff {
            name: f.name(),
            effect: f.effect.clone(),
        });
    }
    Ok(out)
}

/// A refinement of its effect's law (the effect table's `refine_free`): [`calibrate_staged`]
/// frees it only once the other parameters have converged.
pub fn is_refinement(fp: &FreeParam) -> bool {
    let name = format!("{}.{}", fp.effect, fp.param);
    effect_spec(&fp.effect).is_some_and(|e| e.refine_free.contains(&name.as_str()))
}

/// Default free parameters of a model: what a lab cannot read off a datasheet
/// ([`crate::plant::config::ARM_UNKNOWN`]: inertia, lever arms, rest contraction) and the
/// `default_free` and `refine_free` of every enabled effect, in the effect table's order.
pub fn default_free(cfg: &PlantConfig) -> Vec<FreeParam> {
    crate::plant::config::ARM_UNKNOWN
        .iter()
        .flat_map(|n| parse_free(cfg, n).expect("the arm's list is valid"))
        .chain(
            EFFECTS
                .iter()
                .filter(|e| cfg.enabled(e.name))
                .flat_map(|e| default_free_of(cfg, e.name)),
        )
        .collect()
}

/// How to calibrate.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CalibrateOptions {
    /// Rows between re-anchoring in the objective (1: one-step prediction error).
    pub horizon: usize,
    pub max_iter: usize,
    /// Huber weights on the residuals (robust to outliers).
    pub robust: bool,
    /// Weak Gaussian prior on every free parameter around its starting value, with this
    /// standard deviation relative to the value (0.5: 50 %); `None`: no prior.
    #[serde(default)]
    pub prior: Option<f64>,
}

/// The prior's default relative standard deviation (`CalibrateOptions::prior`).
pub const PRIOR_STD: f64 = 0.5;

impl Default for CalibrateOptions {
    fn default() -> Self {
        CalibrateOptions {
            horizon: 25,
            max_iter: 40,
            robust: true,
            prior: Some(PRIOR_STD),
        }
    }
}

/// What a calibration reached.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FitReport {
    pub iterations: usize,
    pub simulations: usize,
    /// Cost (sum of squared range-normalised angle errors, Huber-weighted) before and after.
    pub cost_start: f64,
    pub cost: f64,
    /// Per joint on the calibration data: one-step and `horizon`-step NRMSE.
    pub nrmse_one_step: [f64; N_JOINTS],
    pub nrmse_horizon: [f64; N_JOINTS],
    pub horizon: usize,
    pub rows: usize,
    pub converged: bool,
    /// Every start of [`calibrate_starts`] and where it got, the chosen one marked; empty for
    /// a single start (and in model files from before).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub starts: Vec<StartFit>,
}

/// Where one start of [`calibrate_starts`] ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StartFit {
    /// 0: the given start; k > 0: the k-th drawn one.
    pub start: usize,
    /// Staged: per joint, the horizon NRMSE after the first two stages, which chooses the
    /// start that runs the last ones (`None` in one stage).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub screen: Option<[f64; N_JOINTS]>,
    /// Per joint on the calibration data at the horizon, where the fit ended: for the start
    /// that ran every stage (all of them in one stage; `None` for the others, and when a
    /// start ended without a model, `error` saying why).
    pub nrmse_horizon: Option<[f64; N_JOINTS]>,
    pub iterations: usize,
    pub converged: bool,
    /// The start kept.
    pub chosen: bool,
    /// Why it ended without a model (a plant the draw made invalid, a non-finite fit).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// A calibrated physics model: the plant configuration it simulates, which parameters were
/// free (with their values and uncertainty) and the fit reached. Serialised as versioned JSON
/// (`PhysicsFile`), validated whole on reading.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(try_from = "PhysicsFile", into = "PhysicsFile")]
pub struct PhysicsModel {
    pub format: String,
    pub version: u32,
    /// The plant configuration as a plant file (TOML text, readable by `--plant`).
    pub plant: String,
    pub free: Vec<FreeParam>,
    pub fit: Option<FitReport>,
    /// Low-pass cut-off for anchoring velocities (Hz).
    pub cutoff_hz: f64,
    pub horizon: usize,
    /// The recording it was calibrated on (for the commands the diagnosis suggests).
    pub data: Option<String>,
    #[serde(default)]
    pub provenance: BTreeMap<String, String>,
}

/// The model file as written: every value once (see [`PHYSICS_VERSION`]); unknown fields are
/// refused, so a misspelt or stale field never silently does nothing.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PhysicsFile {
    format: String,
    version: u32,
    plant: String,
    free: Vec<FreeEntry>,
    fit: Option<FitReport>,
    cutoff_hz: f64,
    horizon: usize,
    data: Option<String>,
    #[serde(default)]
    provenance: BTreeMap<String, String>,
}

/// A free parameter in a model file: its name (`viscous.damping[2]`) and one standard
/// deviation from the calibration; its value is the plant configuration's.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct FreeEntry {
    name: String,
    std: Option<f64>,
}

impl From<PhysicsModel> for PhysicsFile {
    fn from(m: PhysicsModel) -> Self {
        PhysicsFile {
            format: m.format,
            version: m.version,
            plant: m.plant,
            free: m
                .free
                .iter()
                .map(|f| FreeEntry {
                    name: f.name(),
                    std: f.std,
                })
                .collect(),
            fit: m.fit,
            cutoff_hz: m.cutoff_hz,
            horizon: m.horizon,
            data: m.data,
            provenance: m.provenance,
        }
    }
}

impl TryFrom<PhysicsFile> for PhysicsModel {
    type Error = ModelFileError;

    /// Every field read is checked: the plant file as `--plant` would be, each free name
    /// against the effect table and the plant's enabled effects, the numbers for range.
    fn try_from(f: PhysicsFile) -> Result<Self, ModelFileError> {
        let cfg = PlantConfig::from_toml(&f.plant).map_err(ModelFileError::Plant)?;
        let mut free: Vec<FreeParam> = Vec::with_capacity(f.free.len());
        for (k, entry) in f.free.iter().enumerate() {
            let mut ps = parse_free(&cfg, &entry.name)
                .map_err(|error| ModelFileError::FreeName { k, error })?;
            if ps.len() != 1 {
                return Err(ModelFileError::FreeMany {
                    k,
                    name: entry.name.clone(),
                    n: ps.len(),
                });
            }
            let mut p = ps.remove(0);
            if p.effect != "arm" && !cfg.enabled(&p.effect) {
                return Err(ModelFileError::FreeOff {
                    k,
                    name: entry.name.clone(),
                    effect: p.effect,
                });
            }
            if let Some(s) = entry.std {
                if !(s.is_finite() && s >= 0.0) {
                    return Err(ModelFileError::FreeStd { k, std: s });
                }
            }
            if free.iter().any(|q| q.name() == p.name()) {
                return Err(ModelFileError::FreeTwice {
                    k,
                    name: entry.name.clone(),
                });
            }
            p.std = entry.std;
            free.push(p);
        }
        if !(f.cutoff_hz.is_finite() && f.cutoff_hz > 0.0) {
            return Err(ModelFileError::CutoffHz(f.cutoff_hz));
        }
        if f.horizon == 0 {
            return Err(ModelFileError::Horizon);
        }
        if let Some(fit) = &f.fit {
            if fit.horizon != f.horizon || !fit.cost.is_finite() || !fit.cost_start.is_finite() {
                return Err(ModelFileError::Fit);
            }
        }
        Ok(PhysicsModel {
            format: f.format,
            version: f.version,
            plant: f.plant,
            free,
            fit: f.fit,
            cutoff_hz: f.cutoff_hz,
            horizon: f.horizon,
            data: f.data,
            provenance: f.provenance,
        })
    }
}

impl PhysicsModel {
    pub fn new(cfg: &PlantConfig, free: Vec<FreeParam>, cutoff_hz: f64, horizon: usize) -> Self {
        PhysicsModel {
            format: PHYSICS_FORMAT.into(),
            version: PHYSICS_VERSION,
            plant: model_config(cfg).to_toml(),
            free,
            fit: None,
            cutoff_hz,
            horizon,
            data: None,
            provenance: BTreeMap::new(),
        }
    }

    pub fn config(&self) -> Result<PlantConfig, ModelFileError> {
        PlantConfig::from_toml(&self.plant).map_err(ModelFileError::Plant)
    }

    /// Effects the model simulates.
    pub fn effects(&self) -> Vec<String> {
        self.config()
            .map(|c| {
                c.effects
                    .iter()
                    .filter(|(_, e)| e.enabled)
                    .map(|(k, _)| k.clone())
                    .collect()
            })
            .unwrap_or_default()
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("serialisable") + "\n"
    }

    pub fn from_json(text: &str) -> Result<PhysicsModel, ModelFileError> {
        let v: serde_json::Value =
            serde_json::from_str(text).map_err(|e| ModelFileError::NotJson(e.to_string()))?;
        match v.get("format").and_then(|f| f.as_str()) {
            Some(PHYSICS_FORMAT) => {}
            Some(other) => return Err(ModelFileError::Format(other.into())),
            None => return Err(ModelFileError::NoFormat),
        }
        let version = v.get("version").and_then(|x| x.as_u64());
        if version != Some(PHYSICS_VERSION as u64) {
            return Err(ModelFileError::Version(version));
        }
        serde_json::from_value(v).map_err(|e| ModelFileError::Corrupt(e.to_string()))
    }
}

/// Range-normalised angle residuals of a rollout (measured minus predicted), stacked
/// joint-major over the valid rows.
fn residuals(data: &Prepared, r: &Rollout, ranges: &[f64; N_JOINTS]) -> Vec<f64> {
    let mut out = Vec::with_capacity(data.n * N_JOINTS);
    for j in 0..N_JOINTS {
        for i in 0..data.n {
            if r.valid[i] {
                let e = (data.q[i][j] - r.q[i][j]) / ranges[j];
                out.push(if e.is_finite() { e } else { 10.0 });
            }
        }
    }
    out
}

fn config_at(base: &PlantConfig, free: &[FreeParam], u: &[f64]) -> PlantConfig {
    let mut c = base.clone();
    for (fp, &x) in free.iter().zip(u) {
        set_param(&mut c, fp, x);
    }
    c
}

/// Huber weights with the scale from the median absolute deviation.
fn huber_weights(r: &[f64]) -> Vec<f64> {
    let mut a: Vec<f64> = r.iter().map(|x| x.abs()).collect();
    a.sort_by(|x, y| x.total_cmp(y));
    let mad = a[a.len() / 2].max(1e-12);
    let c = 1.345 * 1.4826 * mad;
    r.iter()
        .map(|x| if x.abs() <= c { 1.0 } else { c / x.abs() })
        .collect()
}

/// `J^T W J` (np x np, row-major) of a Jacobian stored as one column per parameter.
fn normal_matrix(jac: &[Vec<f64>], w: &[f64]) -> Vec<f64> {
    let np = jac.len();
    let mut m = vec![0.0; np * np];
    for a in 0..np {
        for b in 0..=a {
            let s: f64 = (0..w.len()).map(|i| w[i] * jac[a][i] * jac[b][i]).sum();
            m[a * np + b] = s;
            m[b * np + a] = s;
        }
    }
    m
}

/// Where a Levenberg-Marquardt run ended.
struct Lm {
    u: Vec<f64>,
    r: Vec<f64>,
    w: Vec<f64>,
    cost: f64,
    cost_start: f64,
    iterations: usize,
    sims: usize,
    converged: bool,
    /// Scaled Jacobian of the last iteration, one column per parameter.
    jac: Vec<Vec<f64>>,
}

/// A Levenberg-Marquardt run has converged when its cost fell by less than `STALL_TOL`
/// (relative) over the last `STALL_WINDOW` iterations, or by less than 1e-6 in one step.
pub const STALL_TOL: f64 = 1e-3;
/// See [`STALL_TOL`].
pub const STALL_WINDOW: usize = 5;

/// Whether a cost history (one entry per iteration, the start first) has stalled: the
/// lowest of the last [`STALL_WINDOW`] entries is less than [`STALL_TOL`] (relative) below
/// the entry before them.
fn stalled(history: &[f64]) -> bool {
    let Some(&before) = history.iter().rev().nth(STALL_WINDOW) else {
        return false;
    };
    let recent = history[history.len() - STALL_WINDOW..]
        .iter()
        .fold(f64::INFINITY, |a, &b| a.min(b));
    before - recent < STALL_TOL * before
}

/// Robust Levenberg-Marquardt over the parameters `free` (their bounds and typical sizes)
/// from `u0`, minimising the (Huber-)weighted squares of the residuals `eval(u)` (`None`: not
/// a valid plant). Forward-difference Jacobian, columns evaluated in parallel, box bounds by
/// projection.
fn levenberg_marquardt(
    free: &[FreeParam],
    u0: Vec<f64>,
    eval: &(dyn Fn(&[f64]) -> Option<Vec<f64>> + Sync),
    opts: &CalibrateOptions,
    progress: &mut dyn FnMut(usize, f64),
) -> Result<Lm, PhysicsError> {
    let np = free.len();
    let typ: Vec<f64> = free.iter().map(|f| f.typical()).collect();
    let mut sims = 1;
    let r0 = eval(&u0).ok_or(PhysicsError::InvalidStart)?;
    // The weak prior (MAP with the noise variance taken from the start): one residual per
    // parameter, s0 (u_k - m_k) / (sigma typ_k), with m the start and s0 the residuals' RMS
    // there, so a parameter one prior sigma from its start costs as much as one average
    // residual. It decides only directions the data leave flat.
    let s0 = (r0.iter().map(|x| x * x).sum::<f64>() / r0.len().max(1) as f64)
        .sqrt()
        .max(1e-9);
    let centre = u0.clone();
    let prior = |u: &[f64], mut r: Vec<f64>| -> Vec<f64> {
        if let Some(sig) = opts.prior {
            r.extend((0..np).map(|k| s0 * (u[k] - centre[k]) / (sig * typ[k])));
        }
        r
    };
    let eval = |u: &[f64]| eval(u).map(|r| prior(u, r));
    let mut u = u0;
    let mut r = prior(&u, r0);
    let mut w = if opts.robust {
        huber_weights(&r)
    } else {
        vec![1.0; r.len()]
    };
    let cost_of = |r: &[f64], w: &[f64]| r.iter().zip(w).map(|(e, w)| w * e * e).sum::<f64>();
    let mut cost = cost_of(&r, &w);
    let cost_start = cost;
    let mut lambda = 1e-3;
    let mut converged = np == 0;
    let mut iterations = 0;
    let threads = crate::par::cores();
    let mut jac: Vec<Vec<f64>> = Vec::new();
    let mut history = vec![cost];
    while iterations < opts.max_iter && np > 0 {
        iterations += 1;
        progress(iterations, cost);
        // Forward differences, 1% of each parameter's typical size (the plant's friction
        // and stop laws are only piecewise smooth), stepping inwards at an upper bound.
        let steps: Vec<f64> = (0..np)
            .map(|k| {
                let s = 1e-2 * typ[k];
                if u[k] + s > free[k].max {
                    -s
                } else {
                    s
                }
            })
            .collect();
        // One column a rollout, taken in turn by the next free core.
        let cols: Vec<Option<Vec<f64>>> = crate::par::map((0..np).collect(), threads, |_, k| {
            let mut v = u.clone();
            v[k] += steps[k];
            eval(&v)
        });
        sims += np;
        jac = cols
            .into_iter()
            .enumerate()
            .map(|(k, c)| match c {
                // Scaled columns: d r / d (u_k / typ_k).
                Some(c) => c
                    .iter()
                    .zip(&r)
                    .map(|(a, b)| (a - b) / steps[k] * typ[k])
                    .collect(),
                None => vec![0.0; r.len()],
            })
            .collect();
        let jtj = normal_matrix(&jac, &w);
        let jtr: Vec<f64> = jac
            .iter()
            .map(|col| (0..r.len()).map(|i| w[i] * col[i] * r[i]).sum())
            .collect();
        let mut improved = false;
        for _ in 0..12 {
            let mut m = jtj.clone();
            for k in 0..np {
                m[k * np + k] += lambda * jtj[k * np + k].max(1e-12) + 1e-12;
            }
            // r = measured - predicted, so J = -d pred: the step solves (J^T W J) d = J^T W r
            // with J = d r / d u, minimising |r + J d|^2: d = -(..)^-1 J^T W r.
            let Some(d) = solve_spd(&m, &jtr, np) else {
                lambda *= 10.0;
                continue;
            };
            let cand: Vec<f64> = (0..np)
                .map(|k| (u[k] - d[k] * typ[k]).clamp(free[k].min, free[k].max))
                .collect();
            sims += 1;
            if let Some(rc) = eval(&cand) {
                let c = cost_of(&rc, &w);
                if c < cost {
                    let rel = (cost - c) / cost.max(1e-300);
                    u = cand;
                    r = rc;
                    cost = c;
                    lambda = (lambda / 3.0).max(1e-9);
                    improved = true;
                    if rel < 1e-6 {
                        converged = true;
                    }
                    break;
                }
            }
            lambda *= 4.0;
        }
        if !improved {
            converged = true;
        }
        if opts.robust {
            w = huber_weights(&r);
            cost = cost_of(&r, &w);
        }
        // Stalled: the Huber weights move with the residuals, so near the optimum the
        // reweighted cost wanders by a few 1e-4 while single steps still improve it; what
        // the last STALL_WINDOW iterations gained together decides.
        history.push(cost);
        if stalled(&history) {
            converged = true;
        }
        if converged {
            break;
        }
    }
    Ok(Lm {
        u,
        r,
        w,
        cost,
        cost_start,
        iterations,
        sims,
        converged,
        jac,
    })
}

/// Effects whose parameters act on the pneumatics (in the plant, the pressures do not depend
/// on the mechanics, except through `air`'s volume change): the first stage of
/// [`calibrate_staged`] fits them to the measured pressures.
pub const PNEUMATIC_EFFECTS: [&str; 4] = ["delay", "pressure_lag", "crosstalk", "air"];

/// Range-normalised pressure residuals of a rollout, muscle-major over the valid rows.
fn pressure_residuals(data: &Prepared, r: &Rollout) -> Vec<f64> {
    let mut out = Vec::with_capacity(data.n * N_MUSCLES);
    for m in 0..N_MUSCLES {
        let (lo, hi) = data
            .p
            .iter()
            .fold((f64::MAX, f64::MIN), |(l, h), p| (l.min(p[m]), h.max(p[m])));
        let range = if hi > lo { hi - lo } else { 1.0 };
        for i in 0..data.n {
            if r.valid[i] {
                let e = (data.p[i][m] - r.p[i][m]) / range;
                out.push(if e.is_finite() { e } else { 10.0 });
            }
        }
    }
    out
}

/// [`calibrate`] in three stages, each a Levenberg-Marquardt run warm-started from the
/// last: the pneumatic parameters (of [`PNEUMATIC_EFFECTS`]) on the pressure error of the
/// rollout; the mechanical ones on the angle error with the measured pressures forced (so
/// a pneumatic misfit cannot leak into the arm's parameters); then all of them together on
/// the angle error, which gives the values, uncertainties and report. Refinements of a law
/// ([`is_refinement`]) stay at their values through the three stages and join in a fourth,
/// all parameters on the angle error from the third's optimum: a model with them then ends
/// at most at the error of the model without them (the fit is monotone), where freeing them
/// from the start can end in a worse minimum. `opts.max_iter` bounds each of the last stages,
/// half of it each of the first two: they only bring the start near the optimum, which the
/// third reaches with every parameter free (on 2 min of a perturbed arm, the mechanics stage
/// creeps on for 40 iterations at under 1 % per five, and the third ends at the same error
/// from where 20 leave it).
pub fn calibrate_staged(
    base: &PlantConfig,
    data: &Prepared,
    free: &mut [FreeParam],
    opts: &CalibrateOptions,
    mut progress: impl FnMut(usize, f64),
) -> Result<(PlantConfig, FitReport), PhysicsError> {
    enough_data(data, free.len(), opts.horizon)?;
    let warm = warm_stages(base, data, free, opts, &mut progress)?;
    finish_stages(warm, data, free, opts, progress)
}

/// Which of `free` the first three stages fit: all but the refinements (all of them when
/// every one or none is a refinement).
fn early_params(free: &[FreeParam]) -> Vec<bool> {
    let late: Vec<bool> = free.iter().map(is_refinement).collect();
    if !late.iter().any(|&l| l) || late.iter().all(|&l| l) {
        vec![true; free.len()]
    } else {
        late.iter().map(|l| !l).collect()
    }
}

/// Where the first two stages of [`calibrate_staged`] ended.
struct Warm {
    cfg: PlantConfig,
    iterations: usize,
    sims: usize,
}

/// The first two stages of [`calibrate_staged`] (pneumatics on the pressures, then the
/// mechanics with the pressures forced) over the early parameters, whose values `free`
/// then holds.
fn warm_stages(
    base: &PlantConfig,
    data: &Prepared,
    free: &mut [FreeParam],
    opts: &CalibrateOptions,
    progress: &mut dyn FnMut(usize, f64),
) -> Result<Warm, PhysicsError> {
    let mut base = model_config(base);
    let early = early_params(free);
    let h = opts.horizon.max(1);
    let warm_opts = CalibrateOptions {
        max_iter: opts.max_iter.div_ceil(2),
        ..opts.clone()
    };
    let ranges: [f64; N_JOINTS] = std::array::from_fn(|j| data.range_of_joint(j));
    let mut sims = 0;
    let mut done = 0;
    for pneumatic in [true, false] {
        let idx: Vec<usize> = (0..free.len())
            .filter(|&k| {
                early[k] && PNEUMATIC_EFFECTS.contains(&free[k].effect.as_str()) == pneumatic
            })
            .collect();
        if idx.is_empty() {
            continue;
        }
        let sub: Vec<FreeParam> = idx.iter().map(|&k| free[k].clone()).collect();
        let current = base.clone();
        let cfg_of = |u: &[f64]| {
            let c = config_at(&current, &sub, u);
            c.validate().ok().map(|()| c)
        };
        let eval = |u: &[f64]| -> Option<Vec<f64>> {
            let c = cfg_of(u)?;
            Some(if pneumatic {
                pressure_residuals(data, &rollout_pressures(&c, data, h))
            } else {
                residuals(data, &rollout_forced(&c, data, h), &ranges)
            })
        };
        let u0: Vec<f64> = sub.iter().map(|f| f.value.clamp(f.min, f.max)).collect();
        let lm = levenberg_marquardt(&sub, u0, &eval, &warm_opts, &mut |it, c| {
            progress(done + it, c)
        })?;
        sims += lm.sims;
        done += lm.iterations;
        for (&k, &x) in idx.iter().zip(&lm.u) {
            free[k].value = x;
        }
        // The next stage starts from this one's values.
        set_all(&mut base, free);
    }
    Ok(Warm {
        cfg: base,
        iterations: done,
        sims,
    })
}

/// The last stages of [`calibrate_staged`] from where [`warm_stages`] ended: the early
/// parameters together on the angle error, then, with refinements, all of them.
fn finish_stages(
    warm: Warm,
    data: &Prepared,
    free: &mut [FreeParam],
    opts: &CalibrateOptions,
    mut progress: impl FnMut(usize, f64),
) -> Result<(PlantConfig, FitReport), PhysicsError> {
    let early = early_params(free);
    let done = warm.iterations;
    let mut sub: Vec<FreeParam> = free
        .iter()
        .zip(&early)
        .filter(|(_, &e)| e)
        .map(|(f, _)| f.clone())
        .collect();
    let (cfg, mut rep) = calibrate(&warm.cfg, data, &mut sub, opts, |it, c| {
        progress(done + it, c)
    })?;
    let mut fitted = sub.into_iter();
    for (f, _) in free.iter_mut().zip(&early).filter(|(_, &e)| e) {
        *f = fitted.next().expect("one per early parameter");
    }
    rep.iterations += done;
    rep.simulations += warm.sims;
    if early.iter().all(|&e| e) {
        return Ok((cfg, rep));
    }
    let done = rep.iterations;
    let (cfg, mut last) = calibrate(&cfg, data, free, opts, |it, c| progress(done + it, c))?;
    last.iterations += done;
    last.simulations += rep.simulations;
    Ok((cfg, last))
}

/// How far [`calibrate_starts`] draws its other starts from the given one: each free
/// parameter times its own factor in `[1 - START_SPREAD, 1 + START_SPREAD]`, the spread of
/// robots of one design that `--perturb-arm 0.3` draws.
pub const START_SPREAD: f64 = 0.3;

/// How many starts `pam calibrate` runs by default ([`calibrate_starts`]).
pub const DEFAULT_STARTS: usize = 3;

/// [`calibrate_staged`] (or [`calibrate`] in one stage, `staged` false) from `starts`
/// starting points: the given values, and `starts - 1` more with every free parameter that
/// is not a refinement multiplied by its own factor in `[1 - START_SPREAD, 1 +
/// START_SPREAD]` (seeded by `seed`, clamped to its bounds; a parameter at zero stays
/// there). A staged fit can stop in a minimum far from the best one (on sim2 with tendon
/// play, the mechanics stage from the nominal arm stops after a few iterations at a hundred
/// times the cost another start reaches, with an inertia at its bound); another start of a
/// plausible size finds the better one.
///
/// Staged, every start runs the first two stages, and the one whose model then predicts the
/// data best at the horizon (mean NRMSE of the anchored rollout) runs the last ones, as does
/// the given start if that is another; the better end is kept, so that more starts never
/// end worse than one, and the draws cost the cheap stages only. In one stage, every start
/// is fitted whole and the best end kept. Each start centres its prior on its own values, so
/// starts are compared on the data's error alone. The starts (and the finishes) run side by
/// side, each the fit it would be alone, bit for bit. The report lists every start's screen
/// and end. `progress` gets the start, the iteration and the cost, from the starts' threads.
#[allow(clippy::too_many_arguments)]
pub fn calibrate_starts(
    base: &PlantConfig,
    data: &Prepared,
    free: &mut [FreeParam],
    opts: &CalibrateOptions,
    starts: usize,
    seed: u64,
    staged: bool,
    progress: impl Fn(usize, usize, f64) + Sync,
) -> Result<(PlantConfig, FitReport), PhysicsError> {
    // Not enough data fails every start alike.
    enough_data(data, free.len(), opts.horizon)?;
    let starts = starts.max(1);
    let h = Some(opts.horizon.max(1));
    let mut rng = crate::rng::Rng::stream(seed, 0x57a7);
    let mut ends: Vec<StartFit> = Vec::with_capacity(starts);
    let mut warm_sims = vec![0; starts];
    enum Stage {
        Warm(Warm),
        Done(PlantConfig, FitReport),
    }
    // The starts, drawn in order.
    let mut drawn: Vec<(Vec<FreeParam>, PlantConfig)> = Vec::with_capacity(starts);
    for k in 0..starts {
        let mut trial = free.to_vec();
        let mut start = model_config(base);
        if k > 0 {
            for f in trial.iter_mut().filter(|f| !is_refinement(f)) {
                let factor = 1.0 + START_SPREAD * (2.0 * rng.uniform() - 1.0);
                f.value = (f.value * factor).clamp(f.min, f.max);
            }
            set_all(&mut start, &trial);
        }
        drawn.push((trial, start));
    }
    let progress = &progress;
    let run = |k: usize, trial: &mut Vec<FreeParam>, start: &PlantConfig| {
        let mut show = |it: usize, c: f64| progress(k, it, c);
        match start.validate() {
            Err(e) => Err(PhysicsError::DrawnStart(e)),
            Ok(()) if staged && starts > 1 => {
                warm_stages(start, data, trial, opts, &mut show).map(Stage::Warm)
            }
            Ok(()) if staged => {
                calibrate_staged(start, data, trial, opts, show).map(|(c, r)| Stage::Done(c, r))
            }
            Ok(()) => calibrate(start, data, trial, opts, show).map(|(c, r)| Stage::Done(c, r)),
        }
    };
    // Side by side, as many at once as the machine has cores (at least the default number
    // of starts): each start's fit is the one it makes alone, bit for bit (its Jacobian's
    // threads share the cores with the other starts', which fills what each leaves idle),
    // and many starts take the memory of a few.
    let workers = crate::par::cores().max(DEFAULT_STARTS).min(starts);
    let gots = crate::par::map(drawn.iter_mut().collect(), workers, |k, slot| {
        let (trial, start) = slot;
        run(k, trial, start)
    });
    // Per start: its parameters and where it got (warm stages or a whole fit).
    let mut tried: Vec<(Vec<FreeParam>, Result<Stage, PhysicsError>)> = Vec::with_capacity(starts);
    for (k, ((trial, _), got)) in drawn.into_iter().zip(gots).enumerate() {
        let (screen, nrmse_horizon, iterations, converged, error) = match &got {
            Ok(Stage::Warm(w)) => {
                warm_sims[k] = w.sims + 1;
                let v = nrmse(data, &rollout(&w.cfg, data, h));
                (
                    v.iter().all(|x| x.is_finite()).then_some(v),
                    None,
                    w.iterations,
                    false,
                    None,
                )
            }
            Ok(Stage::Done(_, r)) => (None, Some(r.nrmse_horizon), r.iterations, r.converged, None),
            Err(e) => (None, None, 0, false, Some(e.to_string())),
        };
        ends.push(StartFit {
            start: k,
            screen,
            nrmse_horizon,
            iterations,
            converged,
            chosen: false,
            error,
        });
        tried.push((trial, got));
    }
    let score = |e: &StartFit| e.nrmse_horizon.or(e.screen).map(|v| mean_nrmse(&v));
    let best = ends
        .iter()
        .filter_map(|e| score(e).map(|m| (e.start, m)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(k, _)| k);
    let Some(best) = best else {
        // The first start's error (the order of `ends`).
        let why = tried.into_iter().find_map(|(_, got)| got.err());
        return Err(why.unwrap_or(PhysicsError::NoFiniteStart));
    };
    // Staged, the given start runs the last stages too (when its warm model is scored), so
    // that more starts never end worse than one: the screen orders close starts only
    // roughly.
    let mut finish: Vec<usize> = vec![best];
    if best != 0 && ends[0].screen.is_some() {
        finish.insert(0, 0);
    }
    // The finishes side by side too, each the same as alone.
    let picked: Vec<(usize, Vec<FreeParam>, Stage)> = finish
        .iter()
        .map(|&k| {
            let (fitted, got) =
                std::mem::replace(&mut tried[k], (Vec::new(), Err(PhysicsError::NoModel)));
            (k, fitted, got.expect("a start to finish has a score"))
        })
        .collect();
    let finished = crate::par::map(picked, finish.len(), |_, (k, mut fitted, got)| match got {
        Stage::Done(c, r) => (k, Ok((c, r, false)), fitted),
        Stage::Warm(w) => {
            let end = finish_stages(w, data, &mut fitted, opts, |it, c| progress(k, it, c));
            (k, end.map(|(c, r)| (c, r, true)), fitted)
        }
    });
    let mut done: Vec<(usize, PlantConfig, FitReport, Vec<FreeParam>)> = Vec::new();
    let mut last_err = None;
    for (k, end, fitted) in finished {
        match end {
            Ok((c, r, warm)) => {
                if warm {
                    warm_sims[k] = r.simulations + 1;
                    ends[k].nrmse_horizon = Some(r.nrmse_horizon);
                    ends[k].iterations = r.iterations;
                    ends[k].converged = r.converged;
                }
                done.push((k, c, r, fitted));
            }
            Err(e) => {
                ends[k].error = Some(e.to_string());
                last_err = Some(e);
            }
        }
    }
    let Some(kept) = done
        .iter()
        .enumerate()
        .min_by(|a, b| {
            mean_nrmse(&a.1 .2.nrmse_horizon).total_cmp(&mean_nrmse(&b.1 .2.nrmse_horizon))
        })
        .map(|(i, _)| i)
    else {
        return Err(last_err.unwrap_or(PhysicsError::NoModel));
    };
    let (k, cfg, mut rep, fitted) = done.swap_remove(kept);
    if staged && starts > 1 {
        // Every start's work counts: the warm stages of those not finished, the whole fit
        // of the other finished one.
        let others =
            |f: &dyn Fn(usize) -> usize| (0..starts).filter(|&i| i != k).map(f).sum::<usize>();
        rep.iterations += others(&|i| ends[i].iterations);
        rep.simulations += others(&|i| warm_sims[i]);
    }
    free.clone_from_slice(&fitted);
    if starts > 1 {
        ends[k].chosen = true;
        rep.starts = ends;
    }
    Ok((cfg, rep))
}

fn mean_nrmse(v: &[f64; N_JOINTS]) -> f64 {
    v.iter().sum::<f64>() / N_JOINTS as f64
}

/// Enough data for `np` free parameters and the horizon, or no model at all: the number of
/// predicted rows.
fn enough_data(data: &Prepared, np: usize, horizon: usize) -> Result<usize, PhysicsError> {
    let rows = data.segments.iter().map(|(s, e)| e - s - 1).sum::<usize>();
    let need = (MIN_ROWS_PER_PARAM * np).max(2 * MIN_ROWS_PER_PARAM);
    if rows < need {
        return Err(PhysicsError::TooFewRows { rows, np, need });
    }
    let longest = data.segments.iter().map(|(s, e)| e - s).max().unwrap_or(0);
    if longest <= horizon {
        return Err(PhysicsError::TooShort { longest, horizon });
    }
    Ok(rows)
}

/// Where to calibrate a model with effects `added` switched on (in `cfg`) from: the effects
/// at their default strengths, and at [`WEAK_START`] of them (close to the base, which every
/// effect nests). Which one ends better cannot be told before fitting (a rollout of each
/// start misjudges it: on a friction the arm does not have at its default strength, the weak
/// start predicts better and strands the fit at a fifth of the real Coulomb force), so
/// [`calibrate_from_starts`] fits both. One start where the weak one is the same (effects
/// without a diagnosis strength, such as `encoder_delay` or `air`).
pub fn effect_starts(cfg: &PlantConfig, added: &[&str]) -> Vec<PlantConfig> {
    let weak = added.iter().fold(cfg.clone(), |c, e| weak_start(&c, e));
    if weak == *cfg {
        vec![weak]
    } else {
        vec![cfg.clone(), weak]
    }
}

/// What [`calibrate_from_starts`] did: per start, the cost its fit ended at (`None` where it
/// failed), and the start kept.
#[derive(Debug, Clone, PartialEq)]
pub struct StartsKept {
    pub costs: Vec<Option<f64>>,
    pub kept: usize,
}

/// Calibrates `free` from each configuration of `starts` (the parameters' values read from
/// it) with `fit`, and keeps the fit of the lowest cost: the Huber-weighted error on the
/// same data with the same free parameters, plus each fit's weak prior around its own start
/// (one residual per parameter, small next to the data's thousands, but not the same for
/// both). `free` gets the kept fit's values. Fails with the first start's error when every
/// start fails.
pub fn calibrate_from_starts(
    starts: &[PlantConfig],
    free: &mut [FreeParam],
    mut fit: impl FnMut(
        &PlantConfig,
        &mut [FreeParam],
    ) -> Result<(PlantConfig, FitReport), PhysicsError>,
) -> Result<(PlantConfig, FitReport, StartsKept), PhysicsError> {
    let mut best: Option<(PlantConfig, FitReport, Vec<FreeParam>, usize)> = None;
    let mut costs = Vec::with_capacity(starts.len());
    let mut first_err = None;
    for (k, start) in starts.iter().enumerate() {
        let mut fr = free.to_vec();
        for f in &mut fr {
            f.value = get_param(start, f);
        }
        match fit(start, &mut fr) {
            Ok((c, r)) => {
                costs.push(Some(r.cost));
                if best.as_ref().is_none_or(|b| r.cost < b.1.cost) {
                    best = Some((c, r, fr, k));
                }
            }
            Err(e) => {
                costs.push(None);
                first_err.get_or_insert(e);
            }
        }
    }
    match best {
        Some((c, r, fr, kept)) => {
            free.clone_from_slice(&fr);
            Ok((c, r, StartsKept { costs, kept }))
        }
        None => Err(first_err.unwrap_or(PhysicsError::NoStart)),
    }
}

/// Part of the weak start: the effect's strength parameters at [`WEAK_START`] of their
/// values.
pub const WEAK_START: f64 = 0.2;

/// `cfg` with the strength parameters of effect `e` (its registry's `strength`) at
/// [`WEAK_START`] of their values.
fn weak_start(cfg: &PlantConfig, e: &str) -> PlantConfig {
    at_strength(cfg, e, WEAK_START)
}

/// `cfg` with the strength parameters of effect `e` (its registry's `strength`) multiplied
/// by `factor`: 0 switches the effect's size off while leaving it enabled. For most
/// candidates that is the model without it; not for `two_link` (at zero moment it still
/// couples the joints) nor for `slack` where a muscle shortens faster than its free speed
/// (the speed limit acts without play), which is why [`crate::diagnose`] checks it by a
/// rollout on the recording before it calls a candidate's fit stranded. An effect without
/// a diagnosis strength is left as it is.
pub fn at_strength(cfg: &PlantConfig, e: &str, factor: f64) -> PlantConfig {
    let mut c = cfg.clone();
    if let Some(Diagnosis::Candidate { strength, .. }) = effect_spec(e).map(|s| s.diagnosis) {
        if let Some(eff) = c.effects.get_mut(e) {
            for p in strength {
                if let Some(v) = eff.params.get_mut(*p) {
                    v.iter_mut().for_each(|x| *x *= factor);
                }
            }
        }
    }
    c
}

/// Writes every parameter's value into `cfg`.
fn set_all(cfg: &mut PlantConfig, free: &[FreeParam]) {
    for f in free {
        set_param(cfg, f, f.value);
    }
}

/// Calibrates `free` parameters of `base` to `data` by Levenberg-Marquardt on the angle
/// error of the anchored rollout ([`levenberg_marquardt`], Huber weights when `robust`).
/// Returns the calibrated configuration; the parameters get their values and standard
/// deviations (Gauss-Newton covariance `s^2 (J^T W J)^-1`, inflated for the autocorrelation
/// of the residuals).
pub fn calibrate(
    base: &PlantConfig,
    data: &Prepared,
    free: &mut [FreeParam],
    opts: &CalibrateOptions,
    mut progress: impl FnMut(usize, f64),
) -> Result<(PlantConfig, FitReport), PhysicsError> {
    let base = model_config(base);
    let ranges: [f64; N_JOINTS] = std::array::from_fn(|j| data.range_of_joint(j));
    let h = Some(opts.horizon.max(1));
    let np = free.len();
    let typ: Vec<f64> = free.iter().map(|f| f.typical()).collect();
    let u0: Vec<f64> = free.iter().map(|f| f.value.clamp(f.min, f.max)).collect();
    let fixed: &[FreeParam] = free;
    let eval = |u: &[f64]| -> Option<Vec<f64>> {
        let c = config_at(&base, fixed, u);
        c.validate().ok()?;
        Some(residuals(data, &rollout(&c, data, h), &ranges))
    };
    let rows = enough_data(data, np, opts.horizon)?;
    let Lm {
        u,
        r,
        w,
        cost,
        cost_start,
        iterations,
        sims,
        converged,
        jac,
    } = levenberg_marquardt(fixed, u0, &eval, opts, &mut progress)?;
    // Uncertainty at the optimum (Jacobian of the last iteration).
    if np > 0 && !jac.is_empty() {
        let nres = r.len();
        let jtj = normal_matrix(&jac, &w);
        let s2 = cost / (nres.saturating_sub(np)).max(1) as f64;
        let rho = {
            let (mut num, mut den) = (0.0, 0.0);
            for i in 1..nres {
                num += r[i] * r[i - 1];
                den += r[i] * r[i];
            }
            (num / den.max(1e-300)).clamp(0.0, 0.999)
        };
        let inflate = (1.0 + rho) / (1.0 - rho);
        let inv = spd_inverse(&jtj, np);
        for k in 0..np {
            free[k].std = inv
                .as_ref()
                .map(|m| (m[k * np + k] * s2 * inflate).max(0.0).sqrt() * typ[k])
                .filter(|v| v.is_finite());
        }
    }
    for (fp, &x) in free.iter_mut().zip(&u) {
        fp.value = x;
    }
    let cfg = config_at(&base, free, &u);
    let one = nrmse(data, &rollout(&cfg, data, Some(1)));
    let hor = nrmse(data, &rollout(&cfg, data, h));
    let finite = cost.is_finite()
        && u.iter().all(|x| x.is_finite())
        && one.iter().chain(&hor).all(|x| x.is_finite());
    if !finite {
        return Err(PhysicsError::NonFinite);
    }
    Ok((
        cfg,
        FitReport {
            iterations,
            simulations: sims,
            cost_start,
            cost,
            nrmse_one_step: one,
            nrmse_horizon: hor,
            horizon: opts.horizon,
            rows,
            converged,
            starts: Vec::new(),
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(cfg: &PlantConfig, secs: f64, seed: u64) -> Table {
        let mut t = crate::control::record_random(cfg, secs, seed);
        t.push_provenance("test");
        t
    }

    #[test]
    fn the_true_plant_predicts_its_own_data_and_calibration_recovers_a_parameter() {
        let cfg = PlantConfig::preset("ideal").unwrap();
        let data = Prepared::from_table(&record(&cfg, 12.0, 3), 10.0).unwrap();
        let truth = nrmse(&data, &rollout(&cfg, &data, Some(25)));
        // Wrong damping on joint 2: the error grows, and calibration brings it back.
        let mut wrong = cfg.clone();
        wrong
            .effects
            .get_mut("viscous")
            .unwrap()
            .params
            .get_mut("damping")
            .unwrap()[2] = 0.09;
        let bad = nrmse(&data, &rollout(&wrong, &data, Some(25)));
        assert!(bad[2] > 2.0 * truth[2], "{bad:?} vs {truth:?}");
        let mut free = parse_free(&wrong, "viscous.damping[2]").unwrap();
        let (fitted, rep) = calibrate(
            &wrong,
            &data,
            &mut free,
            &CalibrateOptions::default(),
            |_, _| {},
        )
        .unwrap();
        let b = fitted.effects["viscous"].params["damping"][2];
        assert!((b - 0.03).abs() < 0.006, "damping {b}, {:?}", free[0]);
        assert!(free[0].std.unwrap() > 0.0);
        assert!(rep.cost < rep.cost_start);
    }

    #[test]
    fn an_added_effect_is_fitted_from_both_starts_and_the_lower_cost_kept() {
        // The arm has friction; the model adds it to the ideal base.
        let mut truth = PlantConfig::preset("ideal").unwrap();
        truth.effects.get_mut("friction").unwrap().enabled = true;
        let data = Prepared::from_table(&record(&truth, 10.0, 5), 10.0).unwrap();
        let mut model = PlantConfig::preset("ideal").unwrap();
        model.effects.get_mut("friction").unwrap().enabled = true;
        let starts = effect_starts(&model, &["friction"]);
        let coulomb = |c: &PlantConfig| c.effects["friction"].params["coulomb"][1];
        assert_eq!(starts.len(), 2);
        assert!((coulomb(&starts[1]) - WEAK_START * coulomb(&starts[0])).abs() < 1e-12);
        // An effect without a diagnosis strength has one start: the same fit twice is waste.
        let mut lagged = model.clone();
        lagged.effects.get_mut("encoder_delay").unwrap().enabled = true;
        assert_eq!(
            effect_starts(&lagged, &["encoder_delay"]),
            vec![lagged.clone()]
        );
        let free0 = parse_free(&model, "friction.coulomb[1]").unwrap();
        let opts = CalibrateOptions {
            max_iter: 10,
            ..CalibrateOptions::default()
        };
        // Each start alone.
        let alone: Vec<f64> = starts
            .iter()
            .map(|c| {
                let mut f = free0.clone();
                f[0].value = get_param(c, &f[0]);
                calibrate(c, &data, &mut f, &opts, |_, _| {})
                    .unwrap()
                    .1
                    .cost
            })
            .collect();
        let mut free = free0.clone();
        let (fitted, rep, kept) = calibrate_from_starts(&starts, &mut free, |c, f| {
            calibrate(c, &data, f, &opts, |_, _| {})
        })
        .unwrap();
        assert_eq!(
            kept.costs,
            alone.iter().map(|&c| Some(c)).collect::<Vec<_>>()
        );
        let best = if alone[1] < alone[0] { 1 } else { 0 };
        assert_eq!(kept.kept, best);
        assert_eq!(rep.cost, alone[best]);
        // `free` carries the kept fit's values.
        assert_eq!(free[0].value, get_param(&fitted, &free[0]));
        // A start that fails leaves the other; all failing fails with the first error.
        let mut free = free0.clone();
        let (_, rep, kept) = calibrate_from_starts(&starts, &mut free, |c, f| {
            if get_param(c, &f[0]) == coulomb(&starts[0]) {
                Err(PhysicsError::NonFinite)
            } else {
                calibrate(c, &data, f, &opts, |_, _| {})
            }
        })
        .unwrap();
        assert_eq!((kept.kept, kept.costs[0]), (1, None));
        assert_eq!(rep.cost, alone[1]);
        let err = calibrate_from_starts(&starts, &mut free0.clone(), |c, f| {
            Err(if get_param(c, &f[0]) == coulomb(&starts[0]) {
                PhysicsError::NonFinite
            } else {
                PhysicsError::InvalidStart
            })
        });
        assert!(matches!(err, Err(PhysicsError::NonFinite)), "{err:?}");
    }

    #[test]
    fn staged_calibration_recovers_the_pneumatics_from_the_pressures_and_then_the_arm() {
        // The true arm: slower valves on two muscles, a heavier link 1.
        let mut truth = PlantConfig::preset("ideal").unwrap();
        {
            let tau = truth
                .effects
                .get_mut("pressure_lag")
                .unwrap()
                .params
                .get_mut("tau_ms")
                .unwrap();
            tau[2] *= 1.3;
            tau[5] *= 0.8;
        }
        truth.arm.get_mut("inertia").unwrap()[1] *= 1.2;
        let data = Prepared::from_table(&record(&truth, 10.0, 4), 10.0).unwrap();
        let start = PlantConfig::preset("ideal").unwrap();
        let mut free = parse_free(&start, "pressure_lag.tau_ms").unwrap();
        free.extend(parse_free(&start, "arm.inertia[1]").unwrap());
        let opts = CalibrateOptions::default();
        let (fitted, rep) = calibrate_staged(&start, &data, &mut free, &opts, |_, _| {}).unwrap();
        let want = &truth.effects["pressure_lag"].params["tau_ms"];
        let got = &fitted.effects["pressure_lag"].params["tau_ms"];
        // Each within 5 % (the perturbations were 30 % and 20 %).
        for m in 0..N_MUSCLES {
            assert!(
                (got[m] / want[m] - 1.0).abs() < 0.05,
                "tau {got:?} vs {want:?}"
            );
        }
        let inertia = fitted.arm["inertia"][1];
        let want_i = truth.arm["inertia"][1];
        assert!(
            (inertia / want_i - 1.0).abs() < 0.05,
            "inertia {inertia} vs {want_i}"
        );
        // The fit reports every stage's work and ends at the truth's accuracy.
        let exact = nrmse(&data, &rollout(&truth, &data, Some(25)));
        for j in 0..N_JOINTS {
            assert!(
                rep.nrmse_horizon[j] <= 1.5 * exact[j] + 1e-5,
                "{rep:?} vs {exact:?}"
            );
        }
        assert!(rep.iterations > 2 && rep.cost < rep.cost_start);
    }

    #[test]
    fn several_starts_keep_the_best_end_and_record_every_one() {
        // The true arm has heavier links; the fit may take two iterations a stage, so the
        // starts end at different places.
        let mut truth = PlantConfig::preset("ideal").unwrap();
        truth.arm.get_mut("inertia").unwrap()[1] *= 1.25;
        truth.arm.get_mut("inertia").unwrap()[2] *= 0.8;
        let data = Prepared::from_table(&record(&truth, 6.0, 5), 10.0).unwrap();
        let start = PlantConfig::preset("ideal").unwrap();
        let free0 = parse_free(&start, "arm.inertia").unwrap();
        let opts = CalibrateOptions {
            max_iter: 2,
            ..CalibrateOptions::default()
        };
        let fit = |starts: usize, seed: u64| {
            let mut free = free0.clone();
            let (_, rep) = calibrate_starts(
                &start,
                &data,
                &mut free,
                &opts,
                starts,
                seed,
                true,
                |_, _, _| {},
            )
            .unwrap();
            (free, rep)
        };
        // One start is the staged fit itself, with no list of starts.
        let (one, rep1) = fit(1, 7);
        let mut staged = free0.clone();
        let (_, rep_s) = calibrate_staged(&start, &data, &mut staged, &opts, |_, _| {}).unwrap();
        assert_eq!(rep1.nrmse_horizon, rep_s.nrmse_horizon);
        assert!(one.iter().zip(&staged).all(|(a, b)| a.value == b.value));
        assert!(rep1.starts.is_empty());
        // Four: the first two stages from every start; the draws get elsewhere; the start
        // whose warm model predicts best runs the last stages, and so does the first (then
        // ending where the single fit ends); the better end is kept, its report and values.
        let screen = |e: &StartFit| e.screen.unwrap().iter().sum::<f64>();
        let best_screen = |ends: &[StartFit]| {
            (0..ends.len())
                .min_by(|&a, &b| screen(&ends[a]).total_cmp(&screen(&ends[b])))
                .unwrap()
        };
        // A seed whose draws include one that screens better than the given start.
        let seed = (7..20)
            .find(|&s| best_screen(&fit(4, s).1.starts) != 0)
            .expect("a draw screens best for some seed");
        let (four, rep4) = fit(4, seed);
        let ends = &rep4.starts;
        assert_eq!(ends.len(), 4);
        assert!(ends[1..].iter().all(|e| screen(e) != screen(&ends[0])));
        let b = best_screen(ends);
        for (k, e) in ends.iter().enumerate() {
            assert_eq!(e.nrmse_horizon.is_some(), k == 0 || k == b, "{ends:?}");
        }
        assert_eq!(ends[0].nrmse_horizon, Some(rep1.nrmse_horizon));
        let end = |e: &StartFit| e.nrmse_horizon.map_or(f64::INFINITY, |v| v.iter().sum());
        let kept = if end(&ends[b]) < end(&ends[0]) { b } else { 0 };
        assert_eq!(ends.iter().filter(|e| e.chosen).count(), 1);
        assert!(ends[kept].chosen, "{ends:?}");
        assert_eq!(Some(rep4.nrmse_horizon), ends[kept].nrmse_horizon);
        // More starts never end worse than one.
        assert!(end(&ends[kept]) <= rep1.nrmse_horizon.iter().sum::<f64>());
        let chosen_fit = nrmse(
            &data,
            &rollout(
                &config_at(
                    &model_config(&start),
                    &four,
                    &four.iter().map(|f| f.value).collect::<Vec<_>>(),
                ),
                &data,
                Some(25),
            ),
        );
        assert_eq!(chosen_fit, rep4.nrmse_horizon);
        // In one stage every start is fitted whole and the best end kept.
        let mut whole = free0.clone();
        let (_, rep_w) =
            calibrate_starts(&start, &data, &mut whole, &opts, 3, 7, false, |_, _, _| {}).unwrap();
        let kept = rep_w
            .starts
            .iter()
            .min_by(|a, b| end(a).total_cmp(&end(b)))
            .unwrap();
        assert!(kept.chosen && rep_w.starts.iter().all(|e| e.screen.is_none()));
        assert_eq!(Some(rep_w.nrmse_horizon), kept.nrmse_horizon);
        // The work of every start counts.
        assert!(
            rep4.iterations
                > ends
                    .iter()
                    .filter(|e| !e.chosen)
                    .map(|e| e.iterations)
                    .sum::<usize>()
        );
        // Same seed, same ends; another seed draws other starts.
        assert_eq!(fit(4, seed).1.starts, rep4.starts);
        assert_ne!(fit(4, seed + 1).1.starts[1], rep4.starts[1]);
    }

    #[test]
    fn a_refinement_joins_last_finds_its_value_and_never_fits_worse_than_without_it() {
        // The true arm: a heavier link 1 and muscles that hold back 40 N.
        let mut truth = PlantConfig::preset("ideal").unwrap();
        truth.arm.get_mut("inertia").unwrap()[1] *= 1.2;
        let mck = truth.effects.get_mut("mckibben").unwrap();
        mck.params.insert("threshold".into(), vec![40.0; N_MUSCLES]);
        let start = PlantConfig::preset("ideal").unwrap();
        let opts = CalibrateOptions::default();
        let fit = |data: &Prepared, names: &str| {
            let mut free: Vec<FreeParam> = names
                .split(',')
                .flat_map(|n| parse_free(&start, n).unwrap())
                .collect();
            let (_, rep) = calibrate_staged(&start, data, &mut free, &opts, |_, _| {}).unwrap();
            (rep, free)
        };
        let both = "arm.inertia[1],mckibben.threshold";
        let data = Prepared::from_table(&record(&truth, 10.0, 4), 10.0).unwrap();
        let (_, free) = fit(&data, both);
        assert!(!is_refinement(&free[0]) && free[1..].iter().all(is_refinement));
        for th in &free[1..] {
            assert!((th.value - 40.0).abs() < 8.0, "{th:?}");
        }
        let inertia = free[0].value;
        let want = truth.arm["inertia"][1];
        assert!((inertia / want - 1.0).abs() < 0.05, "{inertia} vs {want}");
        // On an arm without a threshold the model with it fits as well as the one without
        // (it starts from that one's optimum), though the refinement is free to move.
        let clean = {
            let mut c = truth.clone();
            let mck = c.effects.get_mut("mckibben").unwrap();
            mck.params.insert("threshold".into(), vec![0.0; N_MUSCLES]);
            c
        };
        let data = Prepared::from_table(&record(&clean, 10.0, 5), 10.0).unwrap();
        let (without, _) = fit(&data, "arm.inertia[1]");
        let (with, _) = fit(&data, both);
        let sum = |r: &FitReport| r.nrmse_horizon.iter().sum::<f64>();
        assert!(
            sum(&with) <= sum(&without) * (1.0 + 1e-3),
            "with the threshold {:?}, without {:?}",
            with.nrmse_horizon,
            without.nrmse_horizon
        );
    }
    #[test]
    fn a_fit_has_stalled_when_five_iterations_gained_less_than_a_tenth_of_a_percent() {
        // Too short to tell.
        assert!(!stalled(&[1.0, 1.0, 1.0, 1.0, 1.0]));
        // Six entries: the five after the first gained 0.05 % (wandering up and down).
        assert!(stalled(&[1.0, 0.9999, 1.0002, 0.9995, 1.0001, 0.9998]));
        // 0.2 % in the last five: still improving.
        assert!(!stalled(&[1.0, 0.9996, 0.9992, 0.9988, 0.9984, 0.998]));
        // Only the last window counts: a large early fall does not keep it going.
        assert!(stalled(&[5.0, 2.0, 1.0, 1.0, 0.9999, 1.0, 1.0, 0.9998]));
        // A rise is no gain.
        assert!(stalled(&[1.0, 1.1, 1.2, 1.3, 1.4, 1.5]));
    }

    /// Adding an effect frees its defaults once, in place of any of its parameters that
    /// were free; --free replaces the set, --fix removes from it, and the contradictions are
    /// refused.
    #[test]
    fn the_free_set_follows_the_effects_and_the_flags() {
        let mut cfg = model_config(&PlantConfig::preset("ideal").unwrap());
        cfg.set_enabled("friction", true).unwrap();
        let names = |v: &[FreeParam]| v.iter().map(FreeParam::name).collect::<Vec<_>>();
        let only = parse_free(&cfg, "friction.coulomb").unwrap();
        let with = free_with(&cfg, &only, "friction");
        assert_eq!(names(&with), names(&default_free_of(&cfg, "friction")));
        let base = parse_free(&cfg, "arm.inertia").unwrap();
        let with = free_with(&cfg, &base, "friction");
        assert_eq!(
            with.len(),
            base.len() + default_free_of(&cfg, "friction").len()
        );
        assert_eq!(names(&with[..base.len()]), names(&base));

        let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
        let all = default_free(&cfg);
        assert_eq!(
            names(&choose_free(&cfg, all.clone(), &[], &[]).unwrap()),
            names(&all)
        );
        let fixed = choose_free(&cfg, all.clone(), &[], &s(&["arm.inertia"])).unwrap();
        assert_eq!(fixed.len() + 4, all.len());
        assert!(fixed.iter().all(|f| f.param != "inertia"));
        let chosen = choose_free(&cfg, all.clone(), &s(&["friction.coulomb"]), &[]).unwrap();
        assert_eq!(names(&chosen), names(&only));
        let both = choose_free(
            &cfg,
            all.clone(),
            &s(&["arm.inertia"]),
            &s(&["arm.inertia[1]"]),
        );
        assert!(
            matches!(&both, Err(PhysicsError::FreeAndFixed { fix, free })
                if fix == "arm.inertia[1]" && free == "arm.inertia"),
            "{both:?}"
        );
        let off = choose_free(&cfg, all, &s(&["hysteresis.shape"]), &[]);
        assert!(
            matches!(&off, Err(PhysicsError::EffectOff { effect, .. }) if effect == "hysteresis"),
            "{off:?}"
        );
    }

    #[test]
    fn every_predicted_row_counts_in_the_nrmse() {
        // One-step prediction scores all rows but each segment's first (it once scored only
        // the rows that were not anchored: one per segment at horizon 1).
        let mut cfg = PlantConfig::preset("ideal").unwrap();
        cfg.set_enabled("hysteresis", true).unwrap();
        let t = record(&cfg, 3.0, 5);
        let data = Prepared::from_table(&t, 10.0).unwrap();
        let model = PlantConfig::preset("ideal").unwrap();
        for h in [1, 7] {
            let r = rollout(&model, &data, Some(h));
            let got = nrmse(&data, &r);
            for j in 0..N_JOINTS {
                let e: Vec<f64> = (1..data.n).map(|i| data.q[i][j] - r.q[i][j]).collect();
                let want = (e.iter().map(|x| x * x).sum::<f64>() / e.len() as f64).sqrt()
                    / data.range_of_joint(j);
                assert!((got[j] - want).abs() <= 1e-12 * want, "h {h} joint {j}");
            }
        }
        // A model without the hysteresis: one step is far better than 25 and a free run.
        let one = nrmse(&data, &rollout(&model, &data, Some(1)));
        let h25 = nrmse(&data, &rollout(&model, &data, Some(25)));
        let free = nrmse(&data, &rollout(&model, &data, None));
        for j in 0..N_JOINTS {
            assert!(
                one[j] < h25[j] && h25[j] <= free[j] * 1.5,
                "{one:?} {h25:?} {free:?}"
            );
        }
    }

    #[test]
    fn the_pneumatics_alone_give_the_whole_models_pressures_bit_for_bit() {
        // A model with a delay and cross-talk (the delay line and the supply shared by the
        // muscles) and a mechanical state (the braid's hysteresis) that the pneumatics skip.
        let mut truth = PlantConfig::preset("ideal").unwrap();
        for e in ["delay", "crosstalk", "friction", "hysteresis"] {
            truth.set_enabled(e, true).unwrap();
        }
        let data = Prepared::from_table(&record(&truth, 3.0, 8), 10.0).unwrap();
        let mut model = PlantConfig::preset("ideal").unwrap();
        for e in ["delay", "crosstalk", "hysteresis"] {
            model.set_enabled(e, true).unwrap();
        }
        for h in [1, 25] {
            let whole = rollout(&model, &data, Some(h));
            let alone = rollout_pressures(&model, &data, h);
            assert_eq!(alone.valid, whole.valid);
            assert_eq!(alone.anchored, whole.anchored);
            for i in 1..data.n {
                assert_eq!(alone.p[i], whole.p[i], "h {h} row {i}");
                assert!(alone.q[i].iter().all(|x| x.is_nan()));
            }
            // The pressures move (the test would pass on a model that never steps them).
            assert!((1..data.n).any(|i| alone.p[i] != data.p[i - 1]));
        }
        // With the volume change the pressures follow the motion: the whole arm is stepped.
        model.set_enabled("air", true).unwrap();
        let whole = rollout(&model, &data, Some(25));
        let alone = rollout_pressures(&model, &data, 25);
        for i in 1..data.n {
            assert_eq!(alone.p[i], whole.p[i]);
            assert_eq!(alone.q[i], whole.q[i]);
        }
    }

    #[test]
    fn a_parameter_at_zero_takes_its_typical_size_from_the_effect_table() {
        let cfg = PlantConfig::preset("ideal").unwrap();
        let one = |name: &str| parse_free(&cfg, name).unwrap().remove(0);
        // The muscle's threshold is off (0) in pam's arm: its step and prior width are
        // fractions of the table's 50 N, not of a thousandth of its 0-1000 N range.
        let t = one("mckibben.threshold");
        assert_eq!((t.value, t.typical()), (0.0, 50.0));
        // Without a hint a value of 0 takes a thousandth of the range (gravity on the
        // horizontal joint 0: 0 to 100 N m), and a value away from 0 takes itself.
        let g = one("gravity.mgl[0]");
        assert_eq!(g.value, 0.0);
        assert!((g.typical() - 1e-3 * (g.max - g.min)).abs() < 1e-15);
        let r = one("mckibben.rubber_stiffness");
        assert_eq!(r.typical(), r.value);
    }

    #[test]
    fn parse_free_expands_and_rejects() {
        let cfg = PlantConfig::preset("realistic").unwrap();
        assert_eq!(parse_free(&cfg, "friction.coulomb").unwrap().len(), 4);
        assert_eq!(
            parse_free(&cfg, "friction.coulomb[3]").unwrap()[0].value,
            0.18
        );
        assert_eq!(parse_free(&cfg, "delay.delay_ms").unwrap()[0].value, 12.0);
        assert!(parse_free(&cfg, "delay.delay_ms[0]").is_err());
        assert!(parse_free(&cfg, "friction.coulomb[4]").is_err());
        assert!(parse_free(&cfg, "nothing.x").is_err());
        assert!(parse_free(&cfg, "friction.nothing").is_err());
    }
}
