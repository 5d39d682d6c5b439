//! The policy file of `pam train-ppo` (JSON, `format` `pam-ppo-policy`, version 1): the
//! networks, the log standard deviations and the observation statistics a policy acts
//! with, and everything a killed run needs to go on to the same result (the settings, the
//! seed, the updates done, Adam's moments, the learning log so far).

use super::net::Mlp;
use super::optim::{Adam, RunningMeanStd};
use super::ppo::ActorCritic;
use super::train::{Ppo, PpoConfig, UpdateLog};

pub const FORMAT: &str = "pam-ppo-policy";
pub const VERSION: u32 = 1;

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Net {
    pub sizes: Vec<usize>,
    pub params: Vec<f32>,
}

/// The file's contents.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PolicyFile {
    pub format: String,
    pub version: u32,
    /// What the policy was trained for (`return`, `smash`, `pendulum`, ...).
    pub task: String,
    pub obs_dim: usize,
    pub act_dim: usize,
    pub config: PpoConfig,
    pub seed: u64,
    pub total_updates: usize,
    pub updates: usize,
    pub pi: Net,
    pub vf: Net,
    pub log_std: Vec<f32>,
    pub obs_rms: RunningMeanStd,
    pub adam_t: u64,
    pub adam_m: Vec<f64>,
    pub adam_v: Vec<f64>,
    /// One row per update done: the learning log.
    pub log: Vec<LogRow>,
    /// Free provenance: the command line, the ball set, the plant.
    pub meta: std::collections::BTreeMap<String, String>,
}

/// One update's line of the learning log.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LogRow {
    pub update: usize,
    pub steps: usize,
    pub lr: f64,
    pub episodes: usize,
    pub reward_mean: Option<f64>,
    pub reward_std: Option<f64>,
    pub hit_rate: Option<f64>,
    pub loss: f64,
    pub pg_loss: f64,
    pub vf_loss: f64,
    pub entropy: f64,
    pub approx_kl: f64,
    pub clip_frac: f64,
    pub explained_variance: Option<f64>,
}

fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

impl From<&UpdateLog> for LogRow {
    fn from(u: &UpdateLog) -> LogRow {
        LogRow {
            update: u.update,
            steps: u.steps,
            lr: u.lr,
            episodes: u.episodes,
            reward_mean: finite(u.episode_reward_mean),
            reward_std: finite(u.episode_reward_std),
            hit_rate: finite(u.success_rate),
            loss: u.loss.loss,
            pg_loss: u.loss.pg_loss,
            vf_loss: u.loss.vf_loss,
            entropy: u.loss.entropy,
            approx_kl: u.loss.approx_kl,
            clip_frac: u.loss.clip_frac,
            explained_variance: finite(u.explained_variance),
        }
    }
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum PolicyError {
    #[error("not a pam-ppo-policy file: {0}")]
    Json(String),
    #[error("a `{0}` file, not a pam-ppo-policy")]
    Format(String),
    #[error("policy file version {0}; this pam reads version {VERSION}")]
    Version(u32),
    #[error("{what}: {got}, but {expected} here")]
    Mismatch {
        what: &'static str,
        got: String,
        expected: String,
    },
    #[error("damaged: {0}")]
    Damaged(String),
}

impl PolicyFile {
    pub fn of(
        ppo: &Ppo<f32>,
        task: &str,
        log: &[LogRow],
        meta: &std::collections::BTreeMap<String, String>,
    ) -> PolicyFile {
        let net = |m: &Mlp<f32>| Net {
            sizes: m.sizes.clone(),
            params: m.params.clone(),
        };
        PolicyFile {
            format: FORMAT.into(),
            version: VERSION,
            task: task.into(),
            obs_dim: ppo.ac.pi.inputs(),
            act_dim: ppo.ac.pi.outputs(),
            config: ppo.cfg.clone(),
            seed: ppo.seed,
            total_updates: ppo.total_updates,
            updates: ppo.updates,
            pi: net(&ppo.ac.pi),
            vf: net(&ppo.ac.vf),
            log_std: ppo.ac.log_std.clone(),
            obs_rms: ppo.obs_rms.clone(),
            adam_t: ppo.adam.t,
            adam_m: ppo.adam.m.clone(),
            adam_v: ppo.adam.v.clone(),
            log: log.to_vec(),
            meta: meta.clone(),
        }
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("plain data") + "\n"
    }

    /// Reads and checks a policy file: its format, version and that every array has the
    /// length its sizes say.
    pub fn parse(text: &str) -> Result<PolicyFile, PolicyError> {
        let v: serde_json::Value =
            serde_json::from_str(text).map_err(|e| PolicyError::Json(e.to_string()))?;
        match v.get("format").and_then(|f| f.as_str()) {
            Some(FORMAT) => {}
            Some(other) => return Err(PolicyError::Format(other.into())),
            None => return Err(PolicyError::Json("no `format` key".into())),
        }
        let version = v.get("version").and_then(|x| x.as_u64()).unwrap_or(0) as u32;
        if version != VERSION {
            return Err(PolicyError::Version(version));
        }
        let f: PolicyFile =
            serde_json::from_value(v).map_err(|e| PolicyError::Json(e.to_string()))?;
        let count =
            |sizes: &[usize]| -> usize { sizes.windows(2).map(|w| w[1] * (w[0] + 1)).sum() };
        let n_params = f.pi.params.len() + f.vf.params.len() + f.log_std.len();
        let ok = f.pi.sizes.len() >= 2
            && f.vf.sizes.len() >= 2
            && f.pi.sizes[0] == f.obs_dim
            && f.vf.sizes[0] == f.obs_dim
            && f.pi.sizes.last() == Some(&f.act_dim)
            && f.vf.sizes.last() == Some(&1)
            && count(&f.pi.sizes) == f.pi.params.len()
            && count(&f.vf.sizes) == f.vf.params.len()
            && f.log_std.len() == f.act_dim
            && f.obs_rms.mean.len() == f.obs_dim
            && f.obs_rms.var.len() == f.obs_dim
            && f.adam_m.len() == n_params
            && f.adam_v.len() == n_params;
        if !ok {
            return Err(PolicyError::Damaged(
                "the networks' sizes and arrays do not agree".into(),
            ));
        }
        let all_finite =
            f.pi.params
                .iter()
                .chain(&f.vf.params)
                .chain(&f.log_std)
                .all(|x| x.is_finite());
        if !all_finite {
            return Err(PolicyError::Damaged("a weight is not finite".into()));
        }
        Ok(f)
    }

    /// Checks that the policy acts in a space of `obs_dim` observations and `act_dim`
    /// actions.
    pub fn check_space(&self, obs_dim: usize, act_dim: usize) -> Result<(), PolicyError> {
        for (what, got, expected) in [
            ("observations", self.obs_dim, obs_dim),
            ("actions", self.act_dim, act_dim),
        ] {
            if got != expected {
                return Err(PolicyError::Mismatch {
                    what,
                    got: got.to_string(),
                    expected: expected.to_string(),
                });
            }
        }
        Ok(())
    }

    /// The learner to go on with.
    pub fn learner(&self) -> Ppo<f32> {
        let ac = ActorCritic {
            pi: Mlp {
                sizes: self.pi.sizes.clone(),
                params: self.pi.params.clone(),
            },
            vf: Mlp {
                sizes: self.vf.sizes.clone(),
                params: self.vf.params.clone(),
            },
            log_std: self.log_std.clone(),
        };
        let mut adam = Adam::new(ac.n_params(), self.config.adam_eps);
        adam.t = self.adam_t;
        adam.m = self.adam_m.clone();
        adam.v = self.adam_v.clone();
        Ppo {
            cfg: self.config.clone(),
            ac,
            adam,
            obs_rms: self.obs_rms.clone(),
            updates: self.updates,
            total_updates: self.total_updates,
            seed: self.seed,
            par: faer::Par::Seq,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rl::envs::Pendulum;

    /// A learner written and read back is the same learner, bit for bit; a file of another
    /// space, format or with damaged arrays is refused.
    #[test]
    fn a_policy_file_round_trips_and_bad_ones_are_refused() {
        let env = Pendulum::default();
        let cfg = PpoConfig {
            hidden: vec![8],
            nsteps: 64,
            nminibatches: 2,
            noptepochs: 2,
            ..PpoConfig::default()
        };
        let mut env2 = env.clone();
        let mut ppo: Ppo<f32> = Ppo::new(&env, cfg, 3, 7);
        let u = ppo.update(&mut env2).unwrap();
        let meta = std::collections::BTreeMap::new();
        let f = PolicyFile::of(&ppo, "pendulum", &[LogRow::from(&u)], &meta);
        let back = PolicyFile::parse(&f.to_json()).unwrap();
        assert_eq!(back, f);
        let l = back.learner();
        assert_eq!(l.ac, ppo.ac);
        assert_eq!(
            (l.adam.m.clone(), l.adam.t),
            (ppo.adam.m.clone(), ppo.adam.t)
        );
        assert_eq!(l.obs_rms, ppo.obs_rms);
        assert!(matches!(
            back.check_space(22, 8),
            Err(PolicyError::Mismatch {
                what: "observations",
                ..
            })
        ));
        let other = f.to_json().replace(FORMAT, "pam-gp");
        assert_eq!(
            PolicyFile::parse(&other),
            Err(PolicyError::Format("pam-gp".into()))
        );
        let mut short = f.clone();
        short.vf.params.pop();
        assert!(matches!(
            PolicyFile::parse(&short.to_json()),
            Err(PolicyError::Damaged(_))
        ));
    }
}
