//! The model adapter: a physics model or a GP, read from its file by its `format`, and what
//! the diagnosis needs of a GP (its one-step residual and its held-out errors).

use super::DiagnoseError;
use crate::data::{Table, N_JOINTS};
use crate::model::dynamics::{one_step_rows, DynamicsModel, ModelError};
use crate::model::physics::{PhysicsModel, Prepared};

/// A model to diagnose.
#[derive(Debug, Clone)]
pub enum Model {
    Physics(PhysicsModel),
    Gp(DynamicsModel),
}

impl Model {
    /// Reads a model file of either kind (by its `format` field).
    pub fn from_json(text: &str) -> Result<Model, DiagnoseError> {
        let v: serde_json::Value =
            serde_json::from_str(text).map_err(|e| DiagnoseError::NotJson(e.to_string()))?;
        match v.get("format").and_then(|f| f.as_str()) {
            Some(crate::model::physics::PHYSICS_FORMAT) => {
                Ok(Model::Physics(PhysicsModel::from_json(text)?))
            }
            Some(crate::model::dynamics::MODEL_FORMAT) => {
                Ok(Model::Gp(DynamicsModel::from_json(text)?))
            }
            Some(other) => Err(DiagnoseError::UnknownFormat(other.into())),
            None => Err(DiagnoseError::NoFormat),
        }
    }

    /// The model file's text.
    pub fn to_json(&self) -> String {
        match self {
            Model::Physics(m) => m.to_json(),
            Model::Gp(m) => m.to_json(),
        }
    }

    pub fn kind(&self) -> &'static str {
        match self {
            Model::Physics(_) => "physics",
            Model::Gp(_) => "gp",
        }
    }
}

/// Low-pass cut-off (Hz) of the velocities the reference physics of a GP is anchored to (a
/// physics model carries its own, `pam calibrate --cutoff`, default 10).
pub(super) const GP_CUTOFF_HZ: f64 = 10.0;

/// A GP's one-step residual `q[t+1] - q[t] - dq^_t` and prediction `q[t] + dq^_t`, stored at
/// row `t + 1` (NaN where the GP predicts nothing, e.g. a joint it does not model).
#[allow(clippy::type_complexity)]
pub(super) fn gp_one_step(
    g: &DynamicsModel,
    table: &Table,
    data: &Prepared,
) -> Result<(Vec<[f64; N_JOINTS]>, Vec<[f64; N_JOINTS]>), ModelError> {
    let n = data.n;
    let mut res = vec![[f64::NAN; N_JOINTS]; n];
    let mut pred = vec![[f64::NAN; N_JOINTS]; n];
    for (j, rows, mean, _) in one_step_rows(g, table)? {
        for (k, &t) in rows.iter().enumerate() {
            if t + 1 < n {
                res[t + 1][j] = (data.q[t + 1][j] - data.q[t][j]) - mean[k];
                pred[t + 1][j] = data.q[t][j] + mean[k];
            }
        }
    }
    Ok((res, pred))
}

/// Per joint, the RMS of the finite errors divided by the joint's range (Eq. 3.15); NaN for
/// a joint without any.
pub(super) fn nrmse_of(err: &[[f64; N_JOINTS]], data: &Prepared) -> [f64; N_JOINTS] {
    std::array::from_fn(|j| {
        let errors = err.iter().map(|e| e[j]).filter(|x| x.is_finite());
        crate::stats::nrmse(errors, data.range_of_joint(j))
    })
}

/// A GP's held-out one-step NRMSE per joint and its mean squared range-normalised error per
/// block of rows (the ladder's measure for a GP).
pub(super) fn gp_errors(
    g: &DynamicsModel,
    test: &Table,
    data: &Prepared,
    block: usize,
) -> Result<([f64; N_JOINTS], Vec<f64>), ModelError> {
    let (res, _) = gp_one_step(g, test, data)?;
    let ranges: [f64; N_JOINTS] = std::array::from_fn(|j| data.range_of_joint(j));
    let mut blocks = Vec::new();
    for chunk in res.chunks_exact(block) {
        let (s, k) = chunk
            .iter()
            .flat_map(|e| e.iter().zip(&ranges).map(|(x, r)| x / r))
            .filter(|x| x.is_finite())
            .fold((0.0, 0usize), |(s, k), x| (s + x * x, k + 1));
        if k > 0 {
            blocks.push(s / k as f64);
        }
    }
    Ok((nrmse_of(&res, data), blocks))
}
