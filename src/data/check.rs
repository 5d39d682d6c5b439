//! Physical plausibility of the contract's columns: what a reader refuses as corrupt or
//! mislabelled data, and what `pam check` reports.
//!
//! The rules, each relaxable by a flag (`LimitArgs` in the CLI) for unusual robots:
//! - pressures `p_i` and `p_des_i` within [`Limits::pressure_bar`] (default -0.5 to 10 bar
//!   gauge: the thesis's muscles run at 0-3 bar and are rated to 6; a sensor's offset gives
//!   small negative readings);
//! - angles `q_i` and `q_ref_i` within ±[`Limits::angle_rad`] (default 2π: one turn; more
//!   is an encoder in counts or degrees, or a corrupt value);
//! - `t` finite and strictly increasing, with no step above [`Limits::max_gap`] times the
//!   median period (default 10), except where `episode` changes, or in a table that is a
//!   subset of rows by construction (`pam subsample` marks it with the `subset` key).
//!
//! Only columns that are present are checked, so the rules apply to any table a reader
//! returns (a reference file with `t` and `q_ref_*`, a user's partial recording).

use super::table::{meta_keys, ColumnData, Table, N_JOINTS, N_MUSCLES};

/// The plausible ranges (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Lowest and highest plausible pressure, bar.
    pub pressure_bar: (f64, f64),
    /// Largest plausible |angle|, rad.
    pub angle_rad: f64,
    /// Largest step of `t` as a multiple of the median period.
    pub max_gap: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            pressure_bar: (-0.5, 10.0),
            angle_rad: std::f64::consts::TAU,
            max_gap: 10.0,
        }
    }
}

/// One value that breaks a rule.
#[derive(Debug, Clone, PartialEq)]
pub struct Violation {
    pub row: usize,
    pub column: String,
    pub problem: String,
    /// The flag that relaxes the rule, if one does.
    pub relax: Option<&'static str>,
}

impl std::fmt::Display for Violation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "row {}, column `{}`: {}",
            self.row, self.column, self.problem
        )?;
        if let Some(flag) = self.relax {
            write!(f, " (relax with {flag})")?;
        }
        Ok(())
    }
}

/// Every violation in `table`, in column order then row order, at most `cap` per column
/// (with the number of the rest in `more`).
#[derive(Debug, Default)]
pub struct Findings {
    pub violations: Vec<Violation>,
    /// Per column, violations beyond the cap.
    pub more: Vec<(String, usize)>,
}

/// Checks every contract column present in `table` against `limits`.
pub fn check(table: &Table, limits: &Limits, cap: usize) -> Findings {
    let mut out = Findings::default();
    let mut push = |col: &str, found: Vec<Violation>| {
        if found.len() > cap {
            out.more.push((col.to_string(), found.len() - cap));
        }
        out.violations.extend(found.into_iter().take(cap));
    };
    if table.column("t").is_some() {
        push("t", check_time(table, limits));
    }
    let (lo, hi) = limits.pressure_bar;
    let pressures = (0..N_MUSCLES).flat_map(|i| [format!("p_{i}"), format!("p_des_{i}")]);
    for name in pressures {
        let v = check_values(table, &name, "--pressure-range", |x| {
            (x < lo || x > hi).then(|| {
                format!(
                    "{} bar is outside the plausible range {lo} to {hi} bar",
                    num(x)
                )
            })
        });
        push(&name, v);
    }
    let a = limits.angle_rad;
    let angles = (0..N_JOINTS).flat_map(|i| [format!("q_{i}"), format!("q_ref_{i}")]);
    for name in angles {
        let v = check_values(table, &name, "--max-angle", |x| {
            (x.abs() > a).then(|| {
                format!(
                    "{} rad is beyond the plausible ±{} rad (an angle in degrees or counts?)",
                    num(x),
                    num(a)
                )
            })
        });
        push(&name, v);
    }
    out
}

/// The first violation, for readers that refuse a file at the first problem.
pub fn first(table: &Table, limits: &Limits) -> Option<Violation> {
    check(table, limits, 1)
        .violations
        .into_iter()
        .min_by_key(|v| v.row)
}

/// Values printed in messages: short, but never rounded to a plausible-looking one.
fn num(x: f64) -> String {
    if x != 0.0 && (x.abs() >= 1e6 || x.abs() < 1e-3) {
        format!("{x:e}")
    } else {
        format!("{}", (x * 1e4).round() / 1e4)
    }
}

fn check_values(
    table: &Table,
    name: &str,
    flag: &'static str,
    rule: impl Fn(f64) -> Option<String>,
) -> Vec<Violation> {
    let Some(col) = table.column(name) else {
        return Vec::new();
    };
    let ColumnData::F64(v) = &col.data else {
        return vec![Violation {
            row: 0,
            column: name.to_string(),
            problem: format!("must be f64, found {}", col.data.type_name()),
            relax: None,
        }];
    };
    v.iter()
        .enumerate()
        .filter_map(|(row, &x)| {
            let (problem, relax) = if !x.is_finite() {
                (format!("non-finite value ({x})"), None)
            } else {
                (rule(x)?, Some(flag))
            };
            Some(Violation {
                row,
                column: name.to_string(),
                problem,
                relax,
            })
        })
        .collect()
}

fn check_time(table: &Table, limits: &Limits) -> Vec<Violation> {
    let mut out = check_values(table, "t", "", |_| None);
    if !out.is_empty() {
        return out;
    }
    let t = table.f64("t").expect("checked f64 above");
    let Some(dt) = table.dt() else {
        return out;
    };
    let subset = table.meta.contains_key(meta_keys::SUBSET);
    let episode = table.numeric("episode");
    for i in 1..t.len() {
        let step = t[i] - t[i - 1];
        let violation = |problem: String, relax| Violation {
            row: i,
            column: "t".into(),
            problem,
            relax,
        };
        if step <= 0.0 {
            out.push(violation(
                format!("not strictly increasing ({} then {})", t[i - 1], t[i]),
                None,
            ));
        } else if !subset
            && dt > 0.0
            && step > limits.max_gap * dt
            && !episode.as_ref().is_some_and(|e| e[i] != e[i - 1])
        {
            out.push(violation(
                format!(
                    "a gap of {} s ({:.0} sample periods of {} s) without an episode change",
                    num(step),
                    step / dt,
                    num(dt)
                ),
                Some("--max-gap"),
            ));
        }
    }
    out
}

/// Sample-rate facts of `t` for reports: median period, smallest and largest step, and the
/// steps above 1.5 periods (row, length in s).
#[derive(Debug, Clone, PartialEq)]
pub struct Timing {
    pub period: f64,
    pub min_step: f64,
    pub max_step: f64,
    pub gaps: Vec<(usize, f64)>,
}

pub fn timing(table: &Table) -> Option<Timing> {
    let t = table.f64("t")?;
    let period = table.dt()?;
    let steps = t.windows(2).map(|w| w[1] - w[0]);
    let (min_step, max_step) = steps
        .clone()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), s| {
            (a.min(s), b.max(s))
        });
    let gaps = steps
        .enumerate()
        .filter(|(_, s)| *s > 1.5 * period)
        .map(|(i, s)| (i + 1, s))
        .collect();
    Some(Timing {
        period,
        min_step,
        max_step,
        gaps,
    })
}

/// A column's name and type.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ColumnInfo {
    pub name: String,
    #[serde(rename = "type")]
    pub dtype: &'static str,
}

/// Everything `pam check` reports about one table.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Summary {
    pub rows: usize,
    /// Every column in order.
    pub columns: Vec<ColumnInfo>,
    /// Required columns of the contract that are absent.
    pub missing: Vec<String>,
    /// Median sample period (s), its rate (Hz), the smallest and largest step of `t`.
    pub period_s: Option<f64>,
    pub rate_hz: Option<f64>,
    pub min_step_s: Option<f64>,
    pub max_step_s: Option<f64>,
    /// Steps above 1.5 periods: how many, and the largest few as (row, seconds).
    pub gaps: usize,
    pub largest_gaps: Vec<(usize, f64)>,
    /// Smallest and largest value of the angles, pressures and commands present.
    pub ranges: Vec<(String, f64, f64)>,
    pub violations: Vec<String>,
    /// Violations beyond the listed ones, per column.
    pub more: Vec<(String, usize)>,
    pub ok: bool,
}

/// The facts of `table` and every violation (at most `cap` listed per column).
pub fn summarise(table: &Table, limits: &Limits, cap: usize) -> Summary {
    let missing: Vec<String> = Table::required_columns()
        .into_iter()
        .filter(|c| table.column(c).is_none())
        .collect();
    let tm = timing(table);
    let mut largest = tm.as_ref().map_or(Vec::new(), |t| t.gaps.clone());
    largest.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    let gaps = largest.len();
    largest.truncate(3);
    let mut ranges = Vec::new();
    for (group, prefix) in [("q", "q_"), ("p", "p_"), ("p_des", "p_des_")] {
        let n = if group == "q" { N_JOINTS } else { N_MUSCLES };
        let vals = (0..n)
            .filter_map(|i| table.f64(&format!("{prefix}{i}")))
            .flatten()
            .filter(|x| x.is_finite());
        let (lo, hi) = vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
        if lo <= hi {
            ranges.push((group.to_string(), lo, hi));
        }
    }
    let f = check(table, limits, cap);
    let ok = missing.is_empty() && f.violations.is_empty() && table.nrows() > 0;
    Summary {
        rows: table.nrows(),
        columns: table
            .columns
            .iter()
            .map(|c| ColumnInfo {
                name: c.name.clone(),
                dtype: c.data.type_name(),
            })
            .collect(),
        missing,
        period_s: tm.as_ref().map(|t| t.period),
        rate_hz: tm
            .as_ref()
            .filter(|t| t.period > 0.0)
            .map(|t| 1.0 / t.period),
        min_step_s: tm.as_ref().map(|t| t.min_step),
        max_step_s: tm.as_ref().map(|t| t.max_step),
        gaps,
        largest_gaps: largest,
        ranges,
        violations: f.violations.iter().map(|v| v.to_string()).collect(),
        more: f.more,
        ok,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::table::tests::sample;

    fn set(t: &mut Table, name: &str, row: usize, v: f64) {
        if let Some(ColumnData::F64(x)) = t
            .columns
            .iter_mut()
            .find(|c| c.name == name)
            .map(|c| &mut c.data)
        {
            x[row] = v;
        }
    }

    #[test]
    fn plausible_tables_pass_and_each_rule_names_row_and_column() {
        let l = Limits::default();
        let t = sample(50);
        assert!(check(&t, &l, 10).violations.is_empty());

        let mut bad = t.clone();
        set(&mut bad, "p_3", 7, 73875.0);
        let v = first(&bad, &l).unwrap();
        assert_eq!((v.row, v.column.as_str()), (7, "p_3"));
        assert!(v.to_string().contains("73875 bar is outside"), "{v}");
        assert!(v.to_string().contains("--pressure-range"), "{v}");
        // Relaxed, it passes.
        let wide = Limits {
            pressure_bar: (-1.0, 1e5),
            ..l
        };
        assert!(first(&bad, &wide).is_none());

        let mut neg = t.clone();
        for i in 0..50 {
            set(&mut neg, "p_des_0", i, -5.0);
        }
        let f = check(&neg, &l, 3);
        assert_eq!(f.violations.len(), 3);
        assert_eq!(f.more, vec![("p_des_0".to_string(), 47)]);

        let mut q = t.clone();
        set(&mut q, "q_2", 4, -1.3e11);
        assert_eq!(first(&q, &l).unwrap().column, "q_2");
        set(&mut q, "q_2", 4, f64::NAN);
        assert!(first(&q, &l).unwrap().problem.contains("non-finite"));
    }

    #[test]
    fn gaps_are_refused_except_at_episode_changes_and_in_subsets() {
        let l = Limits::default();
        let mut t = sample(40);
        let mut times: Vec<f64> = (0..40).map(|i| i as f64 * 0.01).collect();
        for x in &mut times[20..] {
            *x += 1000.0;
        }
        t.set_f64("t", times);
        let v = first(&t, &l).unwrap();
        assert_eq!((v.row, v.column.as_str()), (20, "t"));
        assert!(v.problem.contains("gap of 1000"), "{v}");
        // An episode boundary there is no gap.
        let mut e = t.clone();
        e.set(
            "episode",
            ColumnData::U32((0..40).map(|i| (i >= 20) as u32).collect()),
        );
        assert!(first(&e, &l).is_none());
        // A subset of rows is gappy by construction.
        let mut s = t.clone();
        s.meta.insert(meta_keys::SUBSET.into(), "kmeans".into());
        assert!(first(&s, &l).is_none());
        // A gap of 5 periods passes the default and not a tighter limit.
        let mut g = sample(40);
        let mut times: Vec<f64> = (0..40).map(|i| i as f64 * 0.01).collect();
        for x in &mut times[10..] {
            *x += 0.04;
        }
        g.set_f64("t", times);
        assert!(first(&g, &l).is_none());
        let tight = Limits { max_gap: 3.0, ..l };
        assert_eq!(first(&g, &tight).unwrap().row, 10);
        let tm = timing(&g).unwrap();
        assert_eq!(tm.gaps.len(), 1);
        assert_eq!(tm.gaps[0].0, 10);
        assert!((tm.gaps[0].1 - 0.05).abs() < 1e-12);
    }
}
