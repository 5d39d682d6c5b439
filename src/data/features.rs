//! State compositions: which columns at which lags form a model's input, and what it
//! predicts (thesis 3.2.1, Eqs. 3.12-3.14, Table 3.1).
//!
//! A spec is a comma-separated list of terms `NAME[LAGS]`:
//! - `NAME` is a joint-local group — `q`, `dq`, `p`, `dp`, `p_des` — meaning, for the model
//!   of joint j, `q_j` (`dq_j`) or the pair `p_{2j}, p_{2j+1}` (likewise `dp`, `p_des`), or
//!   any column name of the table (`q_1`, `temp`). A table without `dq_j` (a raw
//!   recording) gets it as the backward difference of `q_j` ([`derived_velocity`]).
//! - `LAGS` is `t`, `t-1`, or a range `t..t-2` (newest first).
//!
//! The input of the GP is `[s_t, a_t]` (Eq. 3.7): the state composition plus the action
//! `p_des[t]` of the joint, added unless the spec already names it. The target is the next
//! change of the joint angle, `q_j[t+1] - q_j[t]` (optionally of another column, e.g. a
//! filtered `q_j_f`).
//!
//! Presets (Table 3.1): s1 = `q[t]`; s2 = `q[t..t-2]`; s3 = `q[t..t-2], p[t]`;
//! s4 = `q[t..t-2], p[t], p_des[t-1]`; s5 = `q[t], dq[t], p[t]`.

use std::borrow::Cow;

use serde::{Deserialize, Serialize};

use super::table::Table;

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Term {
    /// A group (`q`, `dq`, `p`, `dp`, `p_des`) or a column name.
    pub name: String,
    /// Lags, newest first: 0 is t, 1 is t-1.
    pub lags: Vec<usize>,
}

/// A parsed state composition.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FeatureSpec {
    pub terms: Vec<Term>,
}

pub const PRESETS: &[(&str, &str)] = &[
    ("s1", "q[t]"),
    ("s2", "q[t..t-2]"),
    ("s3", "q[t..t-2], p[t]"),
    ("s4", "q[t..t-2], p[t], p_des[t-1]"),
    ("s5", "q[t], dq[t], p[t]"),
];

const GROUPS: &[&str] = &["q", "dq", "p", "dp", "p_des"];

/// Why a state composition or a design matrix could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FeatureError {
    #[error("bad lag `{0}` (expected t, t-1, t-2, ...)")]
    BadLag(String),
    #[error("lag range `{0}` must go from newer to older, e.g. t..t-2")]
    LagOrder(String),
    #[error("term `{0}` lacks its lags, e.g. q[t..t-2]")]
    NoLags(String),
    #[error("unclosed `[` in `{0}`")]
    Unclosed(String),
    #[error("a term without a name in `{0}`")]
    NoName(String),
    #[error("empty state composition")]
    Empty,
    #[error("the model needs column `{name}` (state composition `{spec}`)")]
    MissingColumn { name: String, spec: String },
    #[error("the model needs the target column `{0}`")]
    MissingTarget(String),
    #[error("{n} rows are too few for lags up to t-{lag}: need at least {need}")]
    TooFewRows { n: usize, lag: usize, need: usize },
    #[error(
        "no {0} consecutive rows (gaps in `t` or `episode` changes everywhere): models need the \
         full recording, they select training points themselves"
    )]
    NoWindow(usize),
    #[error("non-finite input or target value (design entry {0})")]
    NonFinite(usize),
}

fn parse_lags(s: &str) -> Result<Vec<usize>, FeatureError> {
    let one = |x: &str| -> Result<usize, FeatureError> {
        let x = x.trim();
        if x == "t" {
            return Ok(0);
        }
        x.strip_prefix("t-")
            .and_then(|k| k.trim().parse::<usize>().ok())
            .filter(|&k| k <= 1000)
            .ok_or_else(|| FeatureError::BadLag(x.to_string()))
    };
    if let Some((a, b)) = s.split_once("..") {
        let (a, b) = (one(a)?, one(b)?);
        if b < a {
            return Err(FeatureError::LagOrder(s.to_string()));
        }
        Ok((a..=b).collect())
    } else {
        Ok(vec![one(s)?])
    }
}

impl FeatureSpec {
    /// Parses a spec or a preset name (`s1`..`s5`).
    pub fn parse(text: &str) -> Result<FeatureSpec, FeatureError> {
        let text = PRESETS
            .iter()
            .find(|(n, _)| *n == text.trim())
            .map_or(text, |(_, s)| s);
        let mut terms = Vec::new();
        let mut rest = text.trim();
        while !rest.is_empty() {
            let open = rest
                .find('[')
                .ok_or_else(|| FeatureError::NoLags(rest.to_string()))?;
            let close = rest[open..]
                .find(']')
                .map(|c| open + c)
                .ok_or_else(|| FeatureError::Unclosed(rest.to_string()))?;
            let name = rest[..open]
                .trim()
                .trim_start_matches(',')
                .trim()
                .to_string();
            if name.is_empty() {
                return Err(FeatureError::NoName(text.to_string()));
            }
            terms.push(Term {
                name,
                lags: parse_lags(&rest[open + 1..close])?,
            });
            rest = rest[close + 1..].trim_start();
            rest = rest.strip_prefix(',').unwrap_or(rest).trim_start();
        }
        if terms.is_empty() {
            return Err(FeatureError::Empty);
        }
        Ok(FeatureSpec { terms })
    }

    /// The spec in its canonical text form.
    pub fn to_text(&self) -> String {
        self.terms
            .iter()
            .map(|t| {
                let lag = |k: usize| {
                    if k == 0 {
                        "t".to_string()
                    } else {
                        format!("t-{k}")
                    }
                };
                let l = if t.lags.len() == 1 {
                    lag(t.lags[0])
                } else {
                    format!("{}..{}", lag(t.lags[0]), lag(*t.lags.last().unwrap()))
                };
                format!("{}[{l}]", t.name)
            })
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// The spec with the terms of `extra` added, each (name, lag) once: lags it already has
    /// are left out, and what remains of a term is split into runs of consecutive lags
    /// (`s4` plus `q[t-1..t-3]` adds `q[t-3]`).
    pub fn extended(&self, extra: &str) -> Result<FeatureSpec, FeatureError> {
        let mut out = self.clone();
        for t in FeatureSpec::parse(extra)?.terms {
            let has = |l: usize| {
                out.terms
                    .iter()
                    .any(|o| o.name == t.name && o.lags.contains(&l))
            };
            let new: Vec<usize> = t.lags.iter().copied().filter(|&l| !has(l)).collect();
            for run in new.chunk_by(|a, b| b == &(a + 1)) {
                out.terms.push(Term {
                    name: t.name.clone(),
                    lags: run.to_vec(),
                });
            }
        }
        Ok(out)
    }

    /// The largest lag used (including the action at lag 0).
    pub fn max_lag(&self) -> usize {
        self.terms
            .iter()
            .flat_map(|t| t.lags.iter().copied())
            .max()
            .unwrap_or(0)
    }

    /// Whether the spec already contains the joint's current action `p_des[t]`.
    fn has_action(&self) -> bool {
        self.terms
            .iter()
            .any(|t| t.name == "p_des" && t.lags.contains(&0))
    }

    /// The input columns of the model of `joint` as (column name, lag), in input order,
    /// with the action `p_des[t]` appended unless present.
    pub fn inputs(&self, joint: usize) -> Vec<(String, usize)> {
        let mut out = Vec::new();
        let cols = |name: &str| -> Vec<String> {
            match name {
                "q" | "dq" => vec![format!("{name}_{joint}")],
                "p" | "dp" | "p_des" => {
                    vec![
                        format!("{name}_{}", 2 * joint),
                        format!("{name}_{}", 2 * joint + 1),
                    ]
                }
                other => vec![other.to_string()],
            }
        };
        for t in &self.terms {
            for &lag in &t.lags {
                for c in cols(&t.name) {
                    out.push((c, lag));
                }
            }
        }
        if !self.has_action() {
            for c in cols("p_des") {
                out.push((c, 0));
            }
        }
        out
    }

    /// Human-readable input names (`q_0[t-1]`).
    pub fn input_names(&self, joint: usize) -> Vec<String> {
        self.inputs(joint)
            .into_iter()
            .map(|(c, l)| {
                if l == 0 {
                    format!("{c}[t]")
                } else {
                    format!("{c}[t-{l}]")
                }
            })
            .collect()
    }

    pub fn is_group(name: &str) -> bool {
        GROUPS.contains(&name)
    }
}

/// A design matrix for one joint: rows are the usable time steps `t = max_lag .. n-2`
/// (every lag and the next step exist), row-major `x` with `d` columns, targets `y`.
#[derive(Debug, Clone, PartialEq)]
pub struct Design {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub d: usize,
    /// The table row `t` of each design row.
    pub rows: Vec<usize>,
}

/// Rows `t` whose window `t - lag .. t + 1` lies inside one of the table's segments
/// ([`Table::segments`]: no gap in `t`, as after `pam subsample`, and no change of
/// `episode`).
pub fn contiguous_rows(table: &Table, lag: usize) -> Vec<usize> {
    table
        .segments()
        .into_iter()
        .flat_map(|s| (s.start + lag)..s.end.saturating_sub(1))
        .collect()
}

/// `dq_j` for a table without that column: the backward difference of `q_j` over the
/// median step, `(q_j[t] - q_j[t-1]) / dt` (NaN in the first row), as the free run feeds
/// back a predicted velocity. Causal, so a model with velocity inputs can run online, and
/// a raw recording needs no `pam filter --derivatives` first. `None` for any other column
/// or without `q_j`.
pub fn derived_velocity(table: &Table, name: &str) -> Option<Vec<f64>> {
    let j: usize = name.strip_prefix("dq_")?.parse().ok()?;
    let q = table.f64(&format!("q_{j}"))?;
    let dt = table.dt()?;
    Some(
        (0..q.len())
            .map(|i| {
                if i == 0 {
                    f64::NAN
                } else {
                    (q[i] - q[i - 1]) / dt
                }
            })
            .collect(),
    )
}

/// Builds the inputs and the target `target[t+1] - target[t]` for `joint`. `target` is the
/// column whose change is predicted (default `q_j`; e.g. `q_j_f` for filtered targets).
/// Only rows with a contiguous window are used (see [`contiguous_rows`]).
pub fn design(
    table: &Table,
    spec: &FeatureSpec,
    joint: usize,
    target: &str,
) -> Result<Design, FeatureError> {
    let inputs = spec.inputs(joint);
    let mut cols: Vec<(Cow<[f64]>, usize)> = Vec::with_capacity(inputs.len());
    let mut derived = false;
    for (name, lag) in &inputs {
        let c = match table.f64(name) {
            Some(c) => Cow::Borrowed(c),
            None => {
                derived = true;
                Cow::Owned(derived_velocity(table, name).ok_or_else(|| {
                    FeatureError::MissingColumn {
                        name: name.clone(),
                        spec: spec.to_text(),
                    }
                })?)
            }
        };
        cols.push((c, *lag));
    }
    let y_col = table
        .f64(target)
        .ok_or_else(|| FeatureError::MissingTarget(target.to_string()))?;
    let n = table.nrows();
    // A derived velocity at lag l reads the angle at t - l - 1 too.
    let lag = spec.max_lag() + usize::from(derived);
    if n < lag + 2 {
        return Err(FeatureError::TooFewRows {
            n,
            lag,
            need: lag + 2,
        });
    }
    let rows = contiguous_rows(table, lag);
    if rows.is_empty() {
        return Err(FeatureError::NoWindow(lag + 2));
    }
    let d = cols.len();
    let mut x = Vec::with_capacity(rows.len() * d);
    let mut y = Vec::with_capacity(rows.len());
    for &t in &rows {
        x.extend(cols.iter().map(|(c, l)| c[t - l]));
        y.push(y_col[t + 1] - y_col[t]);
    }
    if let Some(i) = x.iter().chain(&y).position(|v| !v.is_finite()) {
        return Err(FeatureError::NonFinite(i));
    }
    Ok(Design { x, y, d, rows })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::table::tests::sample;

    #[test]
    fn presets_expand_to_table_3_1() {
        let s4 = FeatureSpec::parse("s4").unwrap();
        assert_eq!(
            s4.input_names(1),
            [
                "q_1[t]",
                "q_1[t-1]",
                "q_1[t-2]",
                "p_2[t]",
                "p_3[t]",
                "p_des_2[t-1]",
                "p_des_3[t-1]",
                "p_des_2[t]",
                "p_des_3[t]"
            ]
        );
        assert_eq!(
            FeatureSpec::parse("s1").unwrap().input_names(0),
            ["q_0[t]", "p_des_0[t]", "p_des_1[t]"]
        );
        for (name, text) in PRESETS {
            let s = FeatureSpec::parse(name).unwrap();
            assert_eq!(s.to_text(), *text);
            assert_eq!(FeatureSpec::parse(&s.to_text()).unwrap(), s);
        }
        assert_eq!(FeatureSpec::parse("s2").unwrap().max_lag(), 2);
    }

    #[test]
    fn bad_specs_are_explained() {
        assert_eq!(
            FeatureSpec::parse("q"),
            Err(FeatureError::NoLags("q".into()))
        );
        assert_eq!(
            FeatureSpec::parse("q[t+1]"),
            Err(FeatureError::BadLag("t+1".into()))
        );
        let e = FeatureSpec::parse("q[t-2..t]").unwrap_err();
        assert!(e.to_string().contains("newer to older"), "{e}");
        assert!(FeatureSpec::parse("").is_err());
    }

    #[test]
    fn design_rows_and_targets() {
        let t = sample(10);
        let s = FeatureSpec::parse("q[t..t-1]").unwrap();
        let d = design(&t, &s, 2, "q_2").unwrap();
        assert_eq!(d.d, 4);
        assert_eq!(d.rows, (1..9).collect::<Vec<_>>());
        let q = t.f64("q_2").unwrap();
        assert_eq!(&d.x[0..2], &[q[1], q[0]]);
        assert_eq!(d.y[0], q[2] - q[1]);
        let err = design(
            &t.take_rows(&[0, 1]),
            &FeatureSpec::parse("s2").unwrap(),
            0,
            "q_0",
        )
        .unwrap_err();
        assert!(matches!(err, FeatureError::TooFewRows { .. }), "{err}");
        // A subsampled table has gaps: windows across them are left out.
        let gappy = t.take_rows(&[0, 1, 2, 5, 6, 7, 8]);
        assert_eq!(contiguous_rows(&gappy, 1), vec![1, 4, 5]);
        let mut ep = t.clone();
        ep.set(
            "episode",
            crate::data::ColumnData::U32(vec![0, 0, 0, 0, 1, 1, 1, 1, 1, 1]),
        );
        assert_eq!(contiguous_rows(&ep, 1), vec![1, 2, 5, 6, 7, 8]);
    }

    #[test]
    fn extending_a_spec_adds_each_input_once() {
        let s4 = FeatureSpec::parse("s4").unwrap();
        let x = s4.extended("q[t-1..t-3]").unwrap();
        assert_eq!(x.to_text(), "q[t..t-2], p[t], p_des[t-1], q[t-3]");
        let x = s4.extended("p_des[t-1..t-3], dq[t]").unwrap();
        assert_eq!(
            x.to_text(),
            "q[t..t-2], p[t], p_des[t-1], p_des[t-2..t-3], dq[t]"
        );
        // A gap in what is left splits the term into runs.
        let x = FeatureSpec::parse("q[t-2]")
            .unwrap()
            .extended("q[t..t-4]")
            .unwrap();
        assert_eq!(x.to_text(), "q[t-2], q[t..t-1], q[t-3..t-4]");
        assert_eq!(s4.extended("p[t]").unwrap(), s4);
        let names = x.input_names(0);
        let unique: std::collections::BTreeSet<_> = names.iter().collect();
        assert_eq!(unique.len(), names.len(), "{names:?}");
        assert!(s4.extended("q[").is_err());
    }

    #[test]
    fn a_missing_velocity_is_the_backward_difference_of_the_angle() {
        let t = sample(10);
        let q = t.f64("q_1").unwrap();
        // dq[t-1] reads q at t-1 and t-2: the first design row is t = 2.
        let s = FeatureSpec::parse("q[t], dq[t-1]").unwrap();
        let d = design(&t, &s, 1, "q_1").unwrap();
        assert_eq!(d.rows, (2..9).collect::<Vec<_>>());
        for (k, &r) in d.rows.iter().enumerate() {
            let dq = d.x[k * d.d + 1];
            assert!((dq - (q[r - 1] - q[r - 2]) / 0.01).abs() < 1e-9, "{dq}");
        }
        // A recording's own velocity column is used as it is.
        let mut own = t.clone();
        own.set_f64("dq_1", vec![7.0; 10]);
        let d = design(&own, &s, 1, "q_1").unwrap();
        assert_eq!(d.rows, (1..9).collect::<Vec<_>>());
        assert!(d.x.chunks(d.d).all(|row| row[1] == 7.0));
        // Nothing else is derived.
        let err = design(&t, &FeatureSpec::parse("dp[t]").unwrap(), 0, "q_0").unwrap_err();
        assert!(err.to_string().contains("`dp_0`"), "{err}");
    }
}
