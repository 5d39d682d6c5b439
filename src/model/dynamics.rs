//! Learned forward-dynamics models of the arm (thesis ch. 3): one exact GP per joint that
//! predicts the next change of the joint angle from a state composition (Eq. 3.7, Table
//! 3.1); the versioned model file; one-step and free-run predictions and their NRMSE
//! (Eq. 3.15).
//!
//! NRMSE (Eq. 3.15): the thesis's typesetting puts the range inside the root and drops the
//! square of the error; we use the standard form, the root mean squared error of the
//! predicted next state divided by the range of that state component over the evaluated
//! data: `sqrt(mean((q^_{t+1} - q_{t+1})^2)) / (max q - min q)`. For a one-step prediction
//! `q^_{t+1} = q_t + dq^_t`, so the error is that of the predicted change.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::data::features::FeatureError;
use crate::data::features::{contiguous_rows, design, FeatureSpec};
use crate::data::subsample::{self, Selection, SubsampleError};
use crate::data::{Table, N_JOINTS};
use crate::gp::{FitOptions, Gp, GpError};

pub const MODEL_FORMAT: &str = "pam-model";
pub const MODEL_VERSION: u32 = 1;

/// The GP of one joint, with its input normalisation.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointModel {
    pub joint: usize,
    /// Input names in order, e.g. `q_0[t-1]`.
    pub inputs: Vec<String>,
    /// The column whose next change is predicted.
    pub target_column: String,
    pub x_mean: Vec<f64>,
    pub x_std: Vec<f64>,
    /// Table rows (time steps t) of the training points.
    pub train_rows: Vec<usize>,
    pub gp: Gp,
}

/// A model file: what `pam fit-gp` writes and every later subcommand reads.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DynamicsModel {
    pub format: String,
    pub version: u32,
    pub kind: String,
    /// The state composition, canonical text.
    pub features: String,
    /// Suffix of the target column (`""` raw, `"_f"` filtered).
    pub target_suffix: String,
    pub selection: Selection,
    pub joints: Vec<JointModel>,
    pub provenance: BTreeMap<String, String>,
}

#[derive(Debug, Clone)]
pub struct FitSpec {
    pub features: FeatureSpec,
    pub target_suffix: String,
    pub joints: Vec<usize>,
    pub selection: Selection,
    pub points: usize,
    pub seed: u64,
    pub gp: FitOptions,
}

impl FitSpec {
    /// The GP fit options of joint `j`: `gp` with its own seed, `gp.seed + j`.
    pub fn gp_options(&self, j: usize) -> FitOptions {
        FitOptions {
            seed: self.gp.seed.wrapping_add(j as u64),
            ..self.gp.clone()
        }
    }
}

/// Why a GP dynamics model could not be fitted, read or evaluated.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error(transparent)]
    Features(#[from] FeatureError),
    #[error("cannot select {k} training points from {n_all} usable rows")]
    TooFewRows { k: usize, n_all: usize },
    #[error(transparent)]
    Select(#[from] SubsampleError),
    #[error("joint {joint}: {error}")]
    Gp { joint: usize, error: GpError },
    #[error("not a JSON model file: {0}")]
    NotJson(String),
    #[error("not a pam model file (no \"format\": \"pam-model\")")]
    NotAModel,
    #[error("a physics model (pam calibrate) where a GP model (pam fit-gp) is needed")]
    PhysicsModel,
    #[error("model file version {0} is not supported (this pam reads version {MODEL_VERSION})")]
    Version(u64),
    #[error("model file has no version")]
    NoVersion,
    /// The file parses but a field is wrong or disagrees with another.
    #[error("corrupt model file: {0}")]
    Corrupt(String),
    #[error("the evaluation needs column `{0}`")]
    NoTruth(String),
    #[error("the model needs column `{0}`")]
    NoInput(String),
    #[error("no contiguous rows to roll out from")]
    NoRows,
}

impl DynamicsModel {
    /// Fits one GP per joint on `points` rows chosen by `selection` over the GP inputs.
    pub fn fit(table: &Table, spec: &FitSpec) -> Result<DynamicsModel, ModelError> {
        let mut joints = Vec::new();
        for &j in &spec.joints {
            let target = format!("q_{j}{}", spec.target_suffix);
            let des = design(table, &spec.features, j, &target)?;
            let n_all = des.rows.len();
            let k = if spec.selection == Selection::All {
                n_all
            } else {
                spec.points
            };
            if k == 0 || k > n_all {
                return Err(ModelError::TooFewRows { k, n_all });
            }
            // k-means over the standardised GP inputs (thesis 3.2.2).
            let pick = subsample::select(
                spec.selection,
                &des.x,
                n_all,
                des.d,
                k,
                spec.seed,
                subsample::DEFAULT_MAX_ITER,
            )?;
            let d = des.d;
            let mut x: Vec<f64> = pick
                .iter()
                .flat_map(|&i| des.x[i * d..(i + 1) * d].iter().copied())
                .collect();
            let y: Vec<f64> = pick.iter().map(|&i| des.y[i]).collect();
            let (x_mean, x_std) = crate::stats::column_mean_std(&x, d);
            crate::stats::standardize_rows(&mut x, &x_mean, &x_std);
            let opts = spec.gp_options(j);
            let gp =
                Gp::fit(&x, k, d, &y, &opts).map_err(|error| ModelError::Gp { joint: j, error })?;
            joints.push(JointModel {
                joint: j,
                inputs: spec.features.input_names(j),
                target_column: target,
                x_mean,
                x_std,
                train_rows: pick.iter().map(|&i| des.rows[i]).collect(),
                gp,
            });
        }
        Ok(DynamicsModel {
            format: MODEL_FORMAT.into(),
            version: MODEL_VERSION,
            kind: "gp".into(),
            features: spec.features.to_text(),
            target_suffix: spec.target_suffix.clone(),
            selection: spec.selection,
            joints,
            provenance: BTreeMap::new(),
        })
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a model serialises") + "\n"
    }

    /// Reads a model file, checking its format and version first.
    pub fn from_json(text: &str) -> Result<DynamicsModel, ModelError> {
        let v: serde_json::Value =
            serde_json::from_str(text).map_err(|e| ModelError::NotJson(e.to_string()))?;
        match v.get("format").and_then(|f| f.as_str()) {
            Some(MODEL_FORMAT) => {}
            Some(crate::model::physics::PHYSICS_FORMAT) => return Err(ModelError::PhysicsModel),
            _ => return Err(ModelError::NotAModel),
        }
        match v.get("version").and_then(|f| f.as_u64()) {
            Some(x) if x == MODEL_VERSION as u64 => {}
            Some(x) => return Err(ModelError::Version(x)),
            None => return Err(ModelError::NoVersion),
        }
        let m: DynamicsModel =
            serde_json::from_value(v).map_err(|e| ModelError::Corrupt(e.to_string()))?;
        m.validate()?;
        Ok(m)
    }

    /// Every field that is read agrees with the others: the inputs and target are the ones
    /// the features and suffix define (they are stored for readers of the file, so they must
    /// not say something else), the normalisation is finite, each joint appears once.
    fn validate(&self) -> Result<(), ModelError> {
        let corrupt = ModelError::Corrupt;
        if self.kind != "gp" {
            return Err(corrupt(format!("kind `{}` is not `gp`", self.kind)));
        }
        let spec = FeatureSpec::parse(&self.features).map_err(|e| corrupt(e.to_string()))?;
        if self.joints.is_empty() {
            return Err(corrupt("no joints".into()));
        }
        let mut seen = [false; N_JOINTS];
        for jm in &self.joints {
            let j = jm.joint;
            if j >= N_JOINTS || std::mem::replace(&mut seen[j], true) {
                return Err(corrupt(format!("joint {j} is out of range or given twice")));
            }
            let inputs = spec.input_names(j);
            if jm.inputs != inputs {
                return Err(corrupt(format!(
                    "joint {j}: inputs {:?} are not those of features `{}` ({:?})",
                    jm.inputs, self.features, inputs
                )));
            }
            let target = format!("q_{j}{}", self.target_suffix);
            if jm.target_column != target {
                return Err(corrupt(format!(
                    "joint {j}: target `{}` is not `{target}` (target_suffix `{}`)",
                    jm.target_column, self.target_suffix
                )));
            }
            let d = jm.gp.d;
            if jm.x_mean.len() != d || jm.x_std.len() != d || inputs.len() != d {
                return Err(corrupt(format!("joint {j} has inconsistent sizes")));
            }
            if !jm.x_mean.iter().all(|v| v.is_finite())
                || !jm.x_std.iter().all(|v| v.is_finite() && *v > 0.0)
            {
                return Err(corrupt(format!(
                    "joint {j}: x_mean must be finite and x_std finite and positive"
                )));
            }
            if jm.train_rows.len() != jm.gp.n {
                return Err(corrupt(format!(
                    "joint {j}: {} train_rows for {} training points",
                    jm.train_rows.len(),
                    jm.gp.n
                )));
            }
        }
        Ok(())
    }

    pub fn spec(&self) -> FeatureSpec {
        FeatureSpec::parse(&self.features).expect("checked on load")
    }

    /// The fit settings of this model (`pam fit-gp` records its seed and restarts in the
    /// provenance; older files get fit-gp's defaults), with another state composition.
    pub fn fit_spec(&self, features: FeatureSpec) -> FitSpec {
        let prov = |k: &str, default: u64| {
            self.provenance
                .get(k)
                .and_then(|v| v.parse().ok())
                .unwrap_or(default)
        };
        let seed = prov(PROV_FIT_SEED, 0);
        FitSpec {
            features,
            target_suffix: self.target_suffix.clone(),
            joints: self.joints.iter().map(|j| j.joint).collect(),
            selection: self.selection,
            points: self.joints.first().map_or(100, |j| j.train_rows.len()),
            seed,
            gp: FitOptions {
                kernel: self.joints.first().map(|j| j.gp.kernel).unwrap_or_default(),
                restarts: prov(PROV_FIT_RESTARTS, 2) as usize,
                seed,
                ..FitOptions::default()
            },
        }
    }

    /// The `pam fit-gp` flags that reproduce this model's fit settings (all but the
    /// features).
    pub fn fit_flags(&self) -> String {
        let spec = self.fit_spec(self.spec());
        let select = spec.selection.name();
        let mut f = format!(
            "--select {select} -n {} --kernel {} --restarts {} --seed {}",
            spec.points,
            spec.gp.kernel.name(),
            spec.gp.restarts,
            spec.seed
        );
        if !spec.target_suffix.is_empty() {
            f += &format!(" --target-suffix {}", spec.target_suffix);
        }
        if spec.joints != [0, 1, 2, 3] {
            let j: Vec<String> = spec.joints.iter().map(|j| j.to_string()).collect();
            f += &format!(" --joints {}", j.join(","));
        }
        f
    }
}

/// Provenance keys of a GP model's fit settings.
pub const PROV_FIT_SEED: &str = "fit_seed";
pub const PROV_FIT_RESTARTS: &str = "fit_restarts";

/// Per-joint evaluation.
#[derive(Debug, Clone, Serialize)]
pub struct JointScore {
    pub joint: usize,
    /// Column the predictions are compared with.
    pub truth: String,
    pub rows: usize,
    pub nrmse: f64,
    pub rmse: f64,
    /// Mean predicted standard deviation of the change (one-step only).
    pub mean_std: Option<f64>,
    /// Free run: seconds until the absolute error first exceeds the threshold (the whole
    /// run if it never does).
    pub horizon_s: Option<f64>,
}

/// The GP input rows of `jm` for the design rows of `table`, normalised.
fn inputs_for(
    jm: &JointModel,
    table: &Table,
    spec: &FeatureSpec,
) -> Result<(Vec<f64>, Vec<usize>), ModelError> {
    let des = design(table, spec, jm.joint, &jm.target_column).or_else(|_| {
        // The target column itself is not needed for inputs: fall back to q_j.
        design(table, spec, jm.joint, &format!("q_{}", jm.joint))
    })?;
    let mut x = des.x;
    crate::stats::standardize_rows(&mut x, &jm.x_mean, &jm.x_std);
    Ok((x, des.rows))
}

/// NRMSE (Eq. 3.15, `stats::nrmse`) and RMSE of every error, a non-finite one included (a
/// free run that diverged scores NaN).
fn nrmse(err: &[f64], truth_range: f64) -> (f64, f64) {
    let e = || err.iter().copied();
    (
        crate::stats::nrmse(e(), truth_range),
        crate::stats::rms(e()),
    )
}

/// One joint's one-step predictions: joint, rows `t`, predicted change, its variance.
pub type JointPredictions = (usize, Vec<usize>, Vec<f64>, Vec<f64>);

/// Per joint, the rows `t` predicted one step ahead and the predicted change `q_{t+1} - q_t`
/// with its variance (for residual analysis: `pam diagnose`).
pub fn one_step_rows(
    model: &DynamicsModel,
    table: &Table,
) -> Result<Vec<JointPredictions>, ModelError> {
    let spec = model.spec();
    model
        .joints
        .iter()
        .map(|jm| {
            let (x, rows) = inputs_for(jm, table, &spec)?;
            let (mean, var) = jm.gp.predict(&x, rows.len());
            Ok((jm.joint, rows, mean, var))
        })
        .collect()
}

/// One-step-ahead NRMSE per joint against `truth_suffix` columns (`""` raw, `"_f"`
/// filtered): the predicted change from each row of the test data versus the true change.
pub fn one_step(
    model: &DynamicsModel,
    table: &Table,
    truth_suffix: &str,
) -> Result<Vec<JointScore>, ModelError> {
    let truths: Vec<(String, &[f64])> = model
        .joints
        .iter()
        .map(|jm| {
            let name = format!("q_{}{truth_suffix}", jm.joint);
            let col = table
                .f64(&name)
                .ok_or_else(|| ModelError::NoTruth(name.clone()))?;
            Ok((name, col))
        })
        .collect::<Result<_, ModelError>>()?;
    let mut out = Vec::new();
    for ((joint, rows, mean, var), (truth_name, truth)) in
        one_step_rows(model, table)?.into_iter().zip(truths)
    {
        let err: Vec<f64> = rows
            .iter()
            .zip(&mean)
            .map(|(&t, m)| m - (truth[t + 1] - truth[t]))
            .collect();
        let used: Vec<f64> = rows.iter().map(|&t| truth[t + 1]).collect();
        let range = used.iter().cloned().fold(f64::MIN, f64::max)
            - used.iter().cloned().fold(f64::MAX, f64::min);
        let (n, r) = nrmse(&err, range);
        out.push(JointScore {
            joint,
            truth: truth_name,
            rows: rows.len(),
            nrmse: n,
            rmse: r,
            mean_std: Some(var.iter().map(|v| v.sqrt()).sum::<f64>() / var.len() as f64),
            horizon_s: None,
        });
    }
    Ok(out)
}

/// Free-run rollout: from the first usable row, every joint's predicted angle is fed back
/// into the angle inputs of all models (`q_j` at any lag; `dq_j` as the backward difference
/// of the predicted angle), while pressures and commands come from the data. Stops at the
/// first gap or episode change. Returns scores and the predicted angles (NaN before start).
pub fn free_run(
    model: &DynamicsModel,
    table: &Table,
    truth_suffix: &str,
    threshold: f64,
) -> Result<(Vec<JointScore>, Vec<Vec<f64>>), ModelError> {
    let spec = model.spec();
    let n = table.nrows();
    let inputs: Vec<Vec<(String, usize)>> =
        model.joints.iter().map(|m| spec.inputs(m.joint)).collect();
    // A velocity the table lacks is the backward difference of the angle (of the data for
    // a joint not predicted): it reads one row further back.
    let derived: Vec<Vec<Option<Vec<f64>>>> = inputs
        .iter()
        .map(|inp| {
            inp.iter()
                .map(|(c, _)| {
                    table
                        .f64(c)
                        .is_none()
                        .then(|| crate::data::features::derived_velocity(table, c))
                        .flatten()
                })
                .collect()
        })
        .collect();
    let any_derived = derived.iter().flatten().any(|d| d.is_some());
    let lag = spec.max_lag().max(1) + usize::from(any_derived);
    let rows = contiguous_rows(table, lag);
    let start = *rows.first().ok_or(ModelError::NoRows)?;
    // The run lasts while rows stay contiguous.
    let mut end = start;
    while rows.binary_search(&(end + 1)).is_ok() {
        end += 1;
    }
    let t = table
        .f64("t")
        .ok_or_else(|| ModelError::NoTruth("t".into()))?;
    let dt = table.dt().unwrap_or(0.01);
    let nj = crate::data::N_JOINTS;
    // Predicted angle series per joint (data before `start`, predictions after).
    let mut qhat: Vec<Vec<f64>> = (0..nj)
        .map(|j| {
            table
                .f64(&format!("q_{j}"))
                .map(|c| c.to_vec())
                .unwrap_or_else(|| vec![f64::NAN; n])
        })
        .collect();
    let predicted: Vec<usize> = model.joints.iter().map(|m| m.joint).collect();
    let data_cols: Vec<Vec<Option<&[f64]>>> = inputs
        .iter()
        .zip(&derived)
        .map(|(inp, der)| {
            inp.iter()
                .zip(der)
                .map(|((c, _), d)| table.f64(c).or(d.as_deref()))
                .collect()
        })
        .collect();
    for (k, inp) in inputs.iter().enumerate() {
        for (i, (c, _)) in inp.iter().enumerate() {
            if data_cols[k][i].is_none() && !c.starts_with("q_") && !c.starts_with("dq_") {
                return Err(ModelError::NoInput(c.to_string()));
            }
        }
    }
    let value = |qhat: &Vec<Vec<f64>>, col: &str, data: Option<&[f64]>, r: usize| -> f64 {
        if let Some(j) = col.strip_prefix("q_").and_then(|s| s.parse::<usize>().ok()) {
            if predicted.contains(&j) {
                return qhat[j][r];
            }
        }
        if let Some(j) = col
            .strip_prefix("dq_")
            .and_then(|s| s.parse::<usize>().ok())
        {
            if predicted.contains(&j) && r > 0 {
                return (qhat[j][r] - qhat[j][r - 1]) / dt;
            }
        }
        data.map_or(f64::NAN, |c| c[r])
    };
    for r in start..=end {
        let mut next = Vec::with_capacity(model.joints.len());
        for (k, jm) in model.joints.iter().enumerate() {
            let mut x: Vec<f64> = inputs[k]
                .iter()
                .zip(&data_cols[k])
                .map(|((c, l), data)| value(&qhat, c, *data, r - l))
                .collect();
            crate::stats::standardize_rows(&mut x, &jm.x_mean, &jm.x_std);
            next.push(jm.gp.predict_mean(&x, 1)[0]);
        }
        for (k, jm) in model.joints.iter().enumerate() {
            qhat[jm.joint][r + 1] = qhat[jm.joint][r] + next[k];
        }
    }
    let mut scores = Vec::new();
    for jm in &model.joints {
        let truth_name = format!("q_{}{truth_suffix}", jm.joint);
        let truth = table
            .f64(&truth_name)
            .ok_or_else(|| ModelError::NoTruth(truth_name.clone()))?;
        let span = start + 1..end + 2;
        let err: Vec<f64> = span.clone().map(|r| qhat[jm.joint][r] - truth[r]).collect();
        let used = &truth[span.clone()];
        let range = used.iter().cloned().fold(f64::MIN, f64::max)
            - used.iter().cloned().fold(f64::MAX, f64::min);
        let (nr, rmse) = nrmse(&err, range);
        let first_bad = err.iter().position(|e| e.abs() > threshold);
        let horizon = match first_bad {
            Some(i) => t[start + 1 + i] - t[start],
            None => t[end + 1] - t[start],
        };
        scores.push(JointScore {
            joint: jm.joint,
            truth: truth_name,
            rows: err.len(),
            nrmse: nr,
            rmse,
            mean_std: None,
            horizon_s: Some(horizon),
        });
    }
    for (j, q) in qhat.iter_mut().enumerate() {
        if predicted.contains(&j) {
            for v in q.iter_mut().take(start + 1) {
                *v = f64::NAN;
            }
        }
    }
    Ok((scores, qhat))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nrmse_is_rmse_over_range() {
        let (n, r) = nrmse(&[3.0, -4.0], 10.0);
        assert!((r - (12.5f64).sqrt()).abs() < 1e-12);
        assert!((n - r / 10.0).abs() < 1e-12);
    }

    #[test]
    fn model_file_round_trip_keeps_predictions() {
        use crate::control::{run, Driver, Excitation};
        use crate::plant::{PlantConfig, SimArm};
        let cfg = PlantConfig::preset("ideal").unwrap();
        let mut arm = SimArm::new(&cfg, 1);
        let mut drv = Driver::OpenLoop(Excitation::new(crate::control::excite::Kind::Slow, 5.0, 1));
        let table = run(&mut arm, &mut drv, 500, |_| {});
        let spec = FitSpec {
            features: FeatureSpec::parse("s2").unwrap(),
            target_suffix: String::new(),
            joints: vec![0, 2],
            selection: Selection::Kmeans,
            points: 30,
            seed: 4,
            gp: FitOptions::default(),
        };
        let m = DynamicsModel::fit(&table, &spec).unwrap();
        let back = DynamicsModel::from_json(&m.to_json()).unwrap();
        let a = one_step(&m, &table, "").unwrap();
        let b = one_step(&back, &table, "").unwrap();
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(x.nrmse.to_bits(), y.nrmse.to_bits());
            assert_eq!(x.mean_std.unwrap().to_bits(), y.mean_std.unwrap().to_bits());
        }
        assert_eq!(back.joints[1].train_rows, m.joints[1].train_rows);
        assert_eq!(back.to_json(), m.to_json());
    }

    #[test]
    fn model_file_checks_format_and_version() {
        assert!(matches!(
            DynamicsModel::from_json("{}"),
            Err(ModelError::NotAModel)
        ));
        let e = DynamicsModel::from_json("{\"format\":\"pam-model\",\"version\":9}").unwrap_err();
        assert!(matches!(e, ModelError::Version(9)), "{e}");
        assert!(e.to_string().contains("version 9 is not supported"), "{e}");
        assert!(matches!(
            DynamicsModel::from_json("[1, 2"),
            Err(ModelError::NotJson(_))
        ));
    }
}
