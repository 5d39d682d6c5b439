//! The in-memory time-series table: named, typed columns of equal length plus provenance
//! metadata. Every reader produces one and every writer consumes one; subcommands that do not
//! consume a column carry it through untouched.
//!
//! The column contract (DESIGN.md): `t`, `q_0..q_3`, `p_0..p_7`, `p_des_0..p_des_7` (all f64),
//! optional `dq_i`, `q_ref_i`, `episode` and anything else.

use std::collections::BTreeMap;

/// Number of joints and muscles of the contract.
pub const N_JOINTS: usize = 4;
pub const N_MUSCLES: usize = 8;

/// The values of one column. f64 is the contract's type; the others exist so that users'
/// extra columns (an `episode` counter, a label) survive a round trip.
#[derive(Debug, Clone, PartialEq)]
pub enum ColumnData {
    F64(Vec<f64>),
    I64(Vec<i64>),
    U32(Vec<u32>),
    Bool(Vec<bool>),
    Str(Vec<String>),
}

impl ColumnData {
    pub fn len(&self) -> usize {
        match self {
            ColumnData::F64(v) => v.len(),
            ColumnData::I64(v) => v.len(),
            ColumnData::U32(v) => v.len(),
            ColumnData::Bool(v) => v.len(),
            ColumnData::Str(v) => v.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The rows at `idx`, in that order.
    pub fn take(&self, idx: &[usize]) -> ColumnData {
        fn pick<T: Clone>(v: &[T], idx: &[usize]) -> Vec<T> {
            idx.iter().map(|&i| v[i].clone()).collect()
        }
        match self {
            ColumnData::F64(v) => ColumnData::F64(pick(v, idx)),
            ColumnData::I64(v) => ColumnData::I64(pick(v, idx)),
            ColumnData::U32(v) => ColumnData::U32(pick(v, idx)),
            ColumnData::Bool(v) => ColumnData::Bool(pick(v, idx)),
            ColumnData::Str(v) => ColumnData::Str(pick(v, idx)),
        }
    }

    pub fn type_name(&self) -> &'static str {
        match self {
            ColumnData::F64(_) => "f64",
            ColumnData::I64(_) => "i64",
            ColumnData::U32(_) => "u32",
            ColumnData::Bool(_) => "bool",
            ColumnData::Str(_) => "string",
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Column {
    pub name: String,
    pub data: ColumnData,
}

/// Provenance keys written by pam (Parquet key-value metadata, MCAP metadata record `pam`).
pub mod meta_keys {
    pub const FORMAT_VERSION: &str = "format_version";
    pub const DT: &str = "dt";
    pub const PLANT: &str = "plant";
    pub const SEED: &str = "seed";
    pub const COMMAND: &str = "command";
    pub const PAM_VERSION: &str = "pam_version";
    /// Earlier commands of a pipeline, one per line, oldest first.
    pub const HISTORY: &str = "history";
    /// Set by `pam subsample`: the rows are a selection, not a time series (gaps in `t` are
    /// expected).
    pub const SUBSET: &str = "subset";
}

/// Version of the time-series contract written into every file.
pub const FORMAT_VERSION: &str = "1";

#[derive(Debug, Clone, Default, PartialEq)]
pub struct Table {
    pub columns: Vec<Column>,
    pub meta: BTreeMap<String, String>,
}

/// Why a table breaks the contract. The reader adds the file name in front.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ContractError {
    #[error("the table is empty (no rows)")]
    Empty,
    #[error("missing required column `{0}`")]
    Missing(String),
    #[error("column `{0}` must be f64, found {1}")]
    WrongType(String, &'static str),
    #[error("column `{name}` has a non-finite value ({value}) at row {row}")]
    NonFinite {
        name: String,
        row: usize,
        value: f64,
    },
    #[error("column `t` is not strictly increasing at row {row} ({prev} then {next})")]
    NonIncreasingTime { row: usize, prev: f64, next: f64 },
    #[error("columns have different lengths (`{0}` has {1} rows, `{2}` has {3})")]
    Ragged(String, usize, String, usize),
    #[error("duplicate column `{0}`")]
    Duplicate(String),
}

impl Table {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn nrows(&self) -> usize {
        self.columns.first().map_or(0, |c| c.data.len())
    }

    pub fn names(&self) -> Vec<&str> {
        self.columns.iter().map(|c| c.name.as_str()).collect()
    }

    /// Column names from patterns (as `--columns` gives them): `*` matches a number (a run of
    /// digits) against the table's columns (`q_*`, `dq_*_f`; `p_*` is not `p_des_0`), in
    /// table order; a name without `*` is kept as given (a missing one is reported by the
    /// contract check). No name twice.
    pub fn expand_columns(&self, patterns: &[String]) -> Vec<String> {
        fn matches(pat: &str, name: &str) -> bool {
            match pat.split_once('*') {
                None => pat == name,
                Some((head, rest)) => {
                    let Some(tail) = name.strip_prefix(head) else {
                        return false;
                    };
                    let digits = tail.bytes().take_while(u8::is_ascii_digit).count();
                    (1..=digits).any(|i| matches(rest, &tail[i..]))
                }
            }
        }
        let mut out = Vec::new();
        for item in patterns {
            if item.contains('*') {
                out.extend(
                    self.names()
                        .into_iter()
                        .filter(|n| matches(item, n))
                        .map(String::from),
                );
            } else {
                out.push(item.clone());
            }
        }
        let mut seen = std::collections::HashSet::new();
        out.retain(|c| seen.insert(c.clone()));
        out
    }

    pub fn column(&self, name: &str) -> Option<&Column> {
        self.columns.iter().find(|c| c.name == name)
    }

    /// The f64 values of a column, if it exists and is f64.
    pub fn f64(&self, name: &str) -> Option<&[f64]> {
        match self.column(name).map(|c| &c.data) {
            Some(ColumnData::F64(v)) => Some(v),
            _ => None,
        }
    }

    /// The values of a numeric column (f64, i64 or u32) as f64, if it exists and is numeric
    /// (e.g. `episode` or `segment` labels).
    pub fn numeric(&self, name: &str) -> Option<Vec<f64>> {
        match &self.column(name)?.data {
            ColumnData::F64(v) => Some(v.clone()),
            ColumnData::I64(v) => Some(v.iter().map(|&x| x as f64).collect()),
            ColumnData::U32(v) => Some(v.iter().map(|&x| x as f64).collect()),
            _ => None,
        }
    }

    /// Adds a column, or replaces the one of the same name in place (keeping column order).
    pub fn set(&mut self, name: &str, data: ColumnData) {
        if let Some(c) = self.columns.iter_mut().find(|c| c.name == name) {
            c.data = data;
        } else {
            self.columns.push(Column {
                name: name.to_string(),
                data,
            });
        }
    }

    pub fn set_f64(&mut self, name: &str, v: Vec<f64>) {
        self.set(name, ColumnData::F64(v));
    }

    /// A table of the rows at `idx` (in that order), with the same metadata.
    pub fn take_rows(&self, idx: &[usize]) -> Table {
        Table {
            columns: self
                .columns
                .iter()
                .map(|c| Column {
                    name: c.name.clone(),
                    data: c.data.take(idx),
                })
                .collect(),
            meta: self.meta.clone(),
        }
    }

    /// The contract's required column names, in canonical order.
    pub fn required_columns() -> Vec<String> {
        let mut v = vec!["t".to_string()];
        v.extend((0..N_JOINTS).map(|i| format!("q_{i}")));
        v.extend((0..N_MUSCLES).map(|i| format!("p_{i}")));
        v.extend((0..N_MUSCLES).map(|i| format!("p_des_{i}")));
        v
    }

    /// Structural checks that hold for any table: equal lengths and unique names.
    pub fn check_shape(&self) -> Result<(), ContractError> {
        let mut seen = std::collections::HashSet::new();
        for c in &self.columns {
            if !seen.insert(c.name.as_str()) {
                return Err(ContractError::Duplicate(c.name.clone()));
            }
        }
        if let Some(first) = self.columns.first() {
            for c in &self.columns[1..] {
                if c.data.len() != first.data.len() {
                    return Err(ContractError::Ragged(
                        first.name.clone(),
                        first.data.len(),
                        c.name.clone(),
                        c.data.len(),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Checks that `names` exist, are f64 and finite.
    pub fn check_finite_f64(&self, names: &[String]) -> Result<(), ContractError> {
        for name in names {
            let col = self
                .column(name)
                .ok_or_else(|| ContractError::Missing(name.clone()))?;
            let ColumnData::F64(v) = &col.data else {
                return Err(ContractError::WrongType(name.clone(), col.data.type_name()));
            };
            if let Some((row, &value)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
                return Err(ContractError::NonFinite {
                    name: name.clone(),
                    row,
                    value,
                });
            }
        }
        Ok(())
    }

    /// The f64 columns `names` as one row-major matrix (`nrows x names.len()`), refused
    /// where a column is missing, not f64 or holds a non-finite value (as
    /// [`Table::check_finite_f64`]).
    pub fn row_major(&self, names: &[String]) -> Result<Vec<f64>, ContractError> {
        self.check_finite_f64(names)?;
        let cols: Vec<&[f64]> = names
            .iter()
            .map(|c| self.f64(c).expect("checked above"))
            .collect();
        let mut x = Vec::with_capacity(self.nrows() * cols.len());
        for i in 0..self.nrows() {
            x.extend(cols.iter().map(|c| c[i]));
        }
        Ok(x)
    }

    /// The full time-series contract: shape, non-empty, required columns f64 and finite,
    /// `t` strictly increasing.
    pub fn validate_contract(&self) -> Result<(), ContractError> {
        self.check_shape()?;
        if self.nrows() == 0 {
            // Name a missing column first if there is one: it is the more useful message.
            for name in Self::required_columns() {
                if self.column(&name).is_none() {
                    return Err(ContractError::Missing(name));
                }
            }
            return Err(ContractError::Empty);
        }
        self.check_finite_f64(&Self::required_columns())?;
        let t = self.f64("t").expect("checked above");
        for i in 1..t.len() {
            if t[i] <= t[i - 1] {
                return Err(ContractError::NonIncreasingTime {
                    row: i,
                    prev: t[i - 1],
                    next: t[i],
                });
            }
        }
        Ok(())
    }

    /// Median sampling period of `t` (robust to a dropped sample in users' recordings).
    pub fn dt(&self) -> Option<f64> {
        let t = self.f64("t")?;
        if t.len() < 2 {
            return None;
        }
        let mut d: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
        d.sort_by(|a, b| a.total_cmp(b));
        Some(d[d.len() / 2])
    }

    /// The table's contiguous stretches, `[start, end)` row ranges covering every row in
    /// order: a new one starts where a step of `t` is not above 0 or is above 1.5 median
    /// periods (a gap: dropped data, a spliced file, rows `pam subsample` left out), or
    /// where a numeric `episode` column changes. The one rule for gaps and episodes: the
    /// physics models roll out per segment, the GP's lag windows stay inside one, `pam
    /// filter` filters each on its own. Without `t` only episodes split; an empty table has
    /// none.
    pub fn segments(&self) -> Vec<std::ops::Range<usize>> {
        let n = self.nrows();
        let t = self.f64("t").filter(|t| t.len() == n);
        let dt = self.dt().unwrap_or(f64::INFINITY);
        // A non-numeric `episode` column cannot mark changes: treated as one episode.
        let episode = self.numeric("episode");
        let mut out = Vec::new();
        let mut start = 0;
        for i in 1..=n {
            let split = i == n
                || t.is_some_and(|t| !(t[i] - t[i - 1] > 0.0 && t[i] - t[i - 1] <= 1.5 * dt))
                || episode.as_ref().is_some_and(|e| e[i] != e[i - 1]);
            if split {
                out.push(start..i);
                start = i;
            }
        }
        out
    }

    /// Records this step of a pipeline in the provenance: the previous command moves into
    /// `history`, `command` and `pam_version` become this run's.
    pub fn push_provenance(&mut self, command: &str) {
        if let Some(prev) = self.meta.remove(meta_keys::COMMAND) {
            let h = self.meta.entry(meta_keys::HISTORY.to_string()).or_default();
            if !h.is_empty() {
                h.push('\n');
            }
            h.push_str(&prev);
        }
        self.meta
            .insert(meta_keys::COMMAND.to_string(), command.to_string());
        self.meta.insert(
            meta_keys::PAM_VERSION.to_string(),
            env!("CARGO_PKG_VERSION").to_string(),
        );
        self.meta.insert(
            meta_keys::FORMAT_VERSION.to_string(),
            FORMAT_VERSION.to_string(),
        );
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    #[test]
    fn row_major_interleaves_the_columns_and_refuses_a_bad_one() {
        let mut t = Table::new();
        t.set_f64("a", vec![1.0, 2.0, 3.0]);
        t.set_f64("b", vec![10.0, 20.0, 30.0]);
        t.set("n", ColumnData::U32(vec![1, 2, 3]));
        let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
        assert_eq!(
            t.row_major(&s(&["b", "a"])).unwrap(),
            [10.0, 1.0, 20.0, 2.0, 30.0, 3.0]
        );
        assert!(matches!(
            t.row_major(&s(&["a", "n"])),
            Err(ContractError::WrongType(..))
        ));
        assert!(matches!(
            t.row_major(&s(&["z"])),
            Err(ContractError::Missing(_))
        ));
        t.set_f64("a", vec![1.0, f64::NAN, 3.0]);
        assert!(matches!(
            t.row_major(&s(&["a"])),
            Err(ContractError::NonFinite { row: 1, .. })
        ));
    }

    /// Gaps (over 1.5 median periods), steps back or standing still, and episode changes
    /// each start a segment; every row is in exactly one.
    #[test]
    fn segments_split_at_gaps_steps_back_and_episodes() {
        let mut t = Table::new();
        t.set_f64("t", vec![0.0, 0.1, 0.2, 0.5, 0.6, 0.6, 0.7, 0.1, 0.2, 0.3]);
        assert_eq!(t.segments(), [0..3, 3..5, 5..7, 7..10]);
        t.set(
            "episode",
            ColumnData::U32(vec![0, 0, 1, 1, 1, 1, 1, 1, 1, 2]),
        );
        assert_eq!(t.segments(), [0..2, 2..3, 3..5, 5..7, 7..9, 9..10]);
        let mut no_t = Table::new();
        no_t.set("episode", ColumnData::U32(vec![3, 3, 4]));
        assert_eq!(no_t.segments(), [0..2, 2..3]);
        assert!(Table::new().segments().is_empty());
    }

    #[test]
    fn star_stands_for_a_number() {
        let mut t = Table::new();
        for c in ["t", "q_0", "q_1", "p_0", "p_des_0", "dq_0_f", "q_10_f"] {
            t.set_f64(c, vec![0.0]);
        }
        let e = |s: &str| t.expand_columns(&s.split(',').map(String::from).collect::<Vec<_>>());
        assert_eq!(e("q_*"), ["q_0", "q_1"]);
        assert_eq!(e("p_*"), ["p_0"]);
        assert_eq!(e("dq_*_f,q_*_f,q_0"), ["dq_0_f", "q_10_f", "q_0"]);
        assert_eq!(e("p_des_*,x"), ["p_des_0", "x"]);
    }

    /// A small valid contract table for unit tests.
    pub fn sample(n: usize) -> Table {
        let mut t = Table::new();
        t.set_f64("t", (0..n).map(|i| i as f64 * 0.01).collect());
        for i in 0..N_JOINTS {
            t.set_f64(
                &format!("q_{i}"),
                (0..n).map(|k| (k as f64 * 0.1 + i as f64).sin()).collect(),
            );
        }
        for i in 0..N_MUSCLES {
            t.set_f64(
                &format!("p_{i}"),
                (0..n).map(|k| 1.0 + 0.01 * k as f64).collect(),
            );
            t.set_f64(&format!("p_des_{i}"), vec![1.5; n]);
        }
        t
    }

    #[test]
    fn contract_accepts_valid_and_names_problems() {
        let t = sample(5);
        assert_eq!(t.validate_contract(), Ok(()));

        let mut bad = t.clone();
        bad.columns.retain(|c| c.name != "p_3");
        assert_eq!(
            bad.validate_contract(),
            Err(ContractError::Missing("p_3".into()))
        );

        let mut nan = t.clone();
        if let ColumnData::F64(v) = &mut nan.columns[2].data {
            v[3] = f64::NAN;
        }
        assert!(matches!(
            nan.validate_contract(),
            Err(ContractError::NonFinite { row: 3, .. })
        ));

        let mut back = t.clone();
        if let ColumnData::F64(v) = &mut back.columns[0].data {
            v[2] = v[1];
        }
        assert!(matches!(
            back.validate_contract(),
            Err(ContractError::NonIncreasingTime { row: 2, .. })
        ));

        assert_eq!(
            t.take_rows(&[]).validate_contract(),
            Err(ContractError::Empty)
        );
    }

    #[test]
    fn take_rows_and_provenance() {
        let mut t = sample(4);
        t.set("episode", ColumnData::U32(vec![0, 0, 1, 1]));
        let s = t.take_rows(&[3, 1]);
        assert_eq!(s.f64("t").unwrap(), &[0.03, 0.01]);
        assert_eq!(
            s.column("episode").unwrap().data,
            ColumnData::U32(vec![1, 0])
        );

        t.push_provenance("pam record");
        t.push_provenance("pam filter");
        assert_eq!(t.meta["command"], "pam filter");
        assert_eq!(t.meta["history"], "pam record");
    }
}
