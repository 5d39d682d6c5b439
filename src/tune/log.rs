//! The trial log of a tuning run: one row per trial (joint, iteration, the seven parameters,
//! the three losses, the weighted loss, the best so far, the RMSE, the plant's seed, whether
//! the motion went unstable) and, as table metadata, the settings a resumed run must share.
//! Versioned: `format = pam-trials`, `format_version = 1`. `pam tune-bo` writes and resumes
//! it, `pam pareto` reads it.

use std::collections::BTreeMap;

use super::{best_so_far, Losses, Spec, Trial, PARAMS};
use crate::data::{ColumnData, Table};

/// The format tag of a trial log (the table's `format` metadata).
pub const FORMAT: &str = "pam-trials";
/// The version this pam writes and reads.
pub const VERSION: &str = "1";

/// Keys of [`settings`] that a resumed run must match (all but the trial count, which may
/// grow).
pub const MATCHED: [&str; 10] = [
    "plant",
    "reference",
    "duration",
    "joints",
    "initial",
    "bounds_lo",
    "bounds_hi",
    "weights",
    "initial_gains",
    "seed",
];

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum LogError {
    #[error("not a pam tune-bo trial log")]
    NotALog,
    #[error("trial log version {0} is not supported (this pam writes {VERSION})")]
    Version(String),
    #[error("made with another `{0}` setting than this run; cannot resume it")]
    Mismatch(&'static str),
    #[error("the trial log lacks column `{0}`")]
    MissingColumn(String),
    #[error("column `{0}` holds a value that is not a whole number")]
    NotWhole(String),
}

/// Whether a table is a trial log (of any version).
pub fn is_log(t: &Table) -> bool {
    t.meta.get("format").map(String::as_str) == Some(FORMAT)
}

/// The settings of a run as metadata strings (f64 in Rust's shortest round-trip form);
/// `reference` as the user named it (a reference's name or a file).
pub fn settings(spec: &Spec, reference: &str) -> BTreeMap<String, String> {
    let f = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:?}"))
            .collect::<Vec<_>>()
            .join(",")
    };
    let mut m = BTreeMap::new();
    m.insert("format".into(), FORMAT.into());
    m.insert("format_version".into(), VERSION.into());
    m.insert("plant".into(), spec.plant.to_toml());
    m.insert("reference".into(), reference.to_string());
    m.insert("duration".into(), format!("{:?}", spec.duration));
    m.insert(
        "joints".into(),
        spec.joints
            .iter()
            .map(|j| j.to_string())
            .collect::<Vec<_>>()
            .join(","),
    );
    m.insert("trials".into(), spec.trials.to_string());
    m.insert("initial".into(), spec.initial.to_string());
    let (lo, hi): (Vec<f64>, Vec<f64>) = spec.bounds.iter().copied().unzip();
    m.insert("bounds_lo".into(), f(&lo));
    m.insert("bounds_hi".into(), f(&hi));
    let w = &spec.weights;
    m.insert("weights".into(), f(&[w.pos, w.vel, w.act]));
    let g: Vec<f64> = spec
        .initial_gains
        .iter()
        .flat_map(|g| g.to_array())
        .collect();
    m.insert("initial_gains".into(), f(&g));
    m.insert("seed".into(), spec.seed.to_string());
    m
}

/// The log of `trials`, with `meta` as its metadata.
pub fn to_table(trials: &[Trial], meta: &BTreeMap<String, String>) -> Table {
    let mut t = Table::new();
    let col = |f: &dyn Fn(&Trial) -> f64| trials.iter().map(f).collect::<Vec<f64>>();
    t.set(
        "joint",
        ColumnData::U32(trials.iter().map(|x| x.joint as u32).collect()),
    );
    t.set(
        "iteration",
        ColumnData::U32(trials.iter().map(|x| x.iteration as u32).collect()),
    );
    for (k, name) in PARAMS.iter().enumerate() {
        t.set_f64(name, col(&|x| x.theta[k]));
    }
    t.set_f64("l_pos", col(&|x| x.losses.pos));
    t.set_f64("l_vel", col(&|x| x.losses.vel));
    t.set_f64("l_act", col(&|x| x.losses.act));
    t.set_f64("loss", col(&|x| x.loss));
    t.set_f64("best_loss", best_so_far(trials));
    t.set_f64("rmse", col(&|x| x.losses.rmse()));
    t.set(
        "steps",
        ColumnData::U32(trials.iter().map(|x| x.losses.steps as u32).collect()),
    );
    t.set(
        "seed",
        ColumnData::Str(trials.iter().map(|x| x.seed.to_string()).collect()),
    );
    t.set(
        "unstable",
        ColumnData::Bool(trials.iter().map(|x| x.losses.unstable).collect()),
    );
    t.meta = meta.clone();
    t
}

/// The trials of a log written by [`to_table`], refused unless its version is this pam's and
/// every [`MATCHED`] setting equals `meta`'s.
pub fn from_table(t: &Table, meta: &BTreeMap<String, String>) -> Result<Vec<Trial>, LogError> {
    if !is_log(t) {
        return Err(LogError::NotALog);
    }
    match t.meta.get("format_version").map(String::as_str) {
        Some(VERSION) => {}
        v => return Err(LogError::Version(v.unwrap_or("?").to_string())),
    }
    if let Some(k) = MATCHED.into_iter().find(|k| t.meta.get(*k) != meta.get(*k)) {
        return Err(LogError::Mismatch(k));
    }
    let num = |c: &str| -> Result<Vec<f64>, LogError> {
        t.numeric(c)
            .ok_or_else(|| LogError::MissingColumn(c.to_string()))
    };
    let (joint, it) = (num("joint")?, num("iteration")?);
    let theta: Vec<Vec<f64>> = PARAMS.iter().map(|p| num(p)).collect::<Result<_, _>>()?;
    let (lp, lv, la, loss, steps) = (
        num("l_pos")?,
        num("l_vel")?,
        num("l_act")?,
        num("loss")?,
        num("steps")?,
    );
    let seeds: Vec<u64> = match t.column("seed").map(|c| &c.data) {
        Some(ColumnData::Str(v)) => v
            .iter()
            .map(|s| s.parse::<u64>())
            .collect::<Result<_, _>>()
            .map_err(|_| LogError::NotWhole("seed".into()))?,
        _ => return Err(LogError::MissingColumn("seed".into())),
    };
    let unstable: Vec<bool> = match t.column("unstable").map(|c| &c.data) {
        Some(ColumnData::Bool(v)) => v.clone(),
        _ => return Err(LogError::MissingColumn("unstable".into())),
    };
    Ok((0..t.nrows())
        .map(|i| Trial {
            joint: joint[i] as usize,
            iteration: it[i] as usize,
            theta: std::array::from_fn(|k| theta[k][i]),
            losses: Losses {
                pos: lp[i],
                vel: lv[i],
                act: la[i],
                steps: steps[i] as usize,
                unstable: unstable[i],
            },
            loss: loss[i],
            seed: seeds[i],
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::{decode, encode, Format};

    fn trials() -> Vec<Trial> {
        (0..5)
            .map(|i| Trial {
                joint: usize::from(i >= 3),
                iteration: i % 3,
                theta: std::array::from_fn(|k| 0.1 * (k + i) as f64 + 1.0 / 3.0),
                losses: Losses {
                    pos: 1.5 + i as f64,
                    vel: 0.25 / (1 + i) as f64,
                    act: if i == 2 { 0.0 } else { 1e-9 },
                    steps: 1000 + i,
                    unstable: i == 4,
                },
                loss: [3.0, 1.0, 2.0, 0.5, 0.7][i],
                seed: u64::MAX - i as u64,
            })
            .collect()
    }

    fn meta() -> BTreeMap<String, String> {
        let mut m: BTreeMap<String, String> = MATCHED
            .iter()
            .map(|k| (k.to_string(), format!("{k}-value")))
            .collect();
        m.insert("format".into(), FORMAT.into());
        m.insert("format_version".into(), VERSION.into());
        m
    }

    /// Written to Parquet and read back, a log gives the very trials (every f64 bit and the
    /// 64-bit seeds), its best-so-far column restarts per joint, and a log of another run's
    /// settings, another version or no log at all is refused with its reason.
    #[test]
    fn a_log_reads_back_its_trials_and_refuses_another_runs() {
        let (tr, m) = (trials(), meta());
        let table = to_table(&tr, &m);
        assert_eq!(table.f64("best_loss").unwrap(), [3.0, 1.0, 1.0, 0.5, 0.5]);
        let bytes = encode(&table, Format::Parquet).unwrap();
        let back = decode(&bytes, Format::Parquet).unwrap();
        assert_eq!(from_table(&back, &m).unwrap(), tr);

        let mut other = m.clone();
        other.insert("seed".into(), "7".into());
        assert_eq!(from_table(&back, &other), Err(LogError::Mismatch("seed")));
        let mut v2 = back.clone();
        v2.meta.insert("format_version".into(), "2".into());
        assert_eq!(from_table(&v2, &m), Err(LogError::Version("2".into())));
        let mut plain = back.clone();
        plain.meta.remove("format");
        assert!(!is_log(&plain));
        assert_eq!(from_table(&plain, &m), Err(LogError::NotALog));
        let mut short = back;
        short.columns.retain(|c| c.name != "l_vel");
        assert_eq!(
            from_table(&short, &m),
            Err(LogError::MissingColumn("l_vel".into()))
        );
    }
}
