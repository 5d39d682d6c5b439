//! Where a model fails: the horizon error by the regimes a roboticist thinks in (speed,
//! direction, pressure difference, angle, co-contraction, elapsed time, pneumatic work,
//! excitation segment), the worst one-second windows, and what the data can reveal (velocity
//! reversals, the encoder's resolution).

use serde::Serialize;

use super::mean_of;
use crate::data::{Table, N_JOINTS};
use crate::model::physics::Prepared;

#[derive(Debug, Clone, Serialize)]
pub struct RegimeBin {
    pub label: String,
    pub rows: usize,
    /// Per joint: RMS and mean of the horizon angle error (rad).
    pub rms: [f64; N_JOINTS],
    pub mean: [f64; N_JOINTS],
}

#[derive(Debug, Clone, Serialize)]
pub struct Regime {
    pub name: String,
    pub bins: Vec<RegimeBin>,
    /// Largest over joints of (largest bin RMS / smallest bin RMS).
    pub contrast: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct Window {
    pub t_start: f64,
    pub t_end: f64,
    /// RMS of the horizon error in the window over the overall RMS (mean over joints).
    pub ratio: f64,
    pub worst_joint: usize,
}

/// Encoder resolution of one angle series: the smallest common step, if the values sit on
/// its grid (0 when they do not).
pub(super) fn resolution(q: &[f64]) -> f64 {
    let mut d: Vec<f64> = q
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .filter(|&x| x > 1e-12)
        .collect();
    if d.len() < 20 {
        return 0.0;
    }
    d.sort_by(|a, b| a.total_cmp(b));
    let small = d[d.len() / 100];
    let step = {
        let near: Vec<f64> = d.iter().copied().filter(|&x| x < 1.5 * small).collect();
        near[near.len() / 2]
    };
    let on_grid = q
        .iter()
        .filter(|&&x| ((x / step) - (x / step).round()).abs() < 0.02)
        .count();
    if on_grid as f64 >= 0.98 * q.len() as f64 {
        step
    } else {
        0.0
    }
}

/// Zero-crossings of a velocity with at least `thr` on either side.
pub(super) fn reversals(v: &[f64], thr: f64) -> usize {
    let mut last = 0.0f64;
    let mut n = 0;
    for &x in v {
        if x.abs() < thr {
            continue;
        }
        if last != 0.0 && x.signum() != last.signum() {
            n += 1;
        }
        last = x;
    }
    n
}

pub(super) fn quantile_edges(v: &[f64], k: usize) -> Vec<f64> {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    s.sort_by(|a, b| a.total_cmp(b));
    if s.is_empty() {
        return vec![];
    }
    (1..k).map(|i| s[i * s.len() / k]).collect()
}

/// Error statistics per bin of a regime; `bin_of(i, j)` is the bin of row `i` for joint `j`
/// (`None`: the row is in no bin for that joint). The contrast is the largest over joints of
/// (largest / smallest bin RMS), over bins with at least 20 rows.
pub(super) fn regime(
    name: &str,
    labels: &[String],
    bin_of: &dyn Fn(usize, usize) -> Option<usize>,
    err: &[[f64; N_JOINTS]],
) -> Regime {
    let nb = labels.len();
    let mut sum2 = vec![[0.0; N_JOINTS]; nb];
    let mut sum = vec![[0.0; N_JOINTS]; nb];
    let mut cnt = vec![[0usize; N_JOINTS]; nb];
    for (i, e) in err.iter().enumerate() {
        for j in 0..N_JOINTS {
            let Some(b) = bin_of(i, j) else { continue };
            if e[j].is_finite() {
                cnt[b][j] += 1;
                sum2[b][j] += e[j] * e[j];
                sum[b][j] += e[j];
            }
        }
    }
    let bins: Vec<RegimeBin> = (0..nb)
        .map(|b| RegimeBin {
            label: labels[b].clone(),
            rows: cnt[b].iter().sum::<usize>() / N_JOINTS,
            rms: std::array::from_fn(|j| (sum2[b][j] / cnt[b][j].max(1) as f64).sqrt()),
            mean: std::array::from_fn(|j| sum[b][j] / cnt[b][j].max(1) as f64),
        })
        .collect();
    let contrast = (0..N_JOINTS)
        .map(|j| {
            let vals: Vec<f64> = (0..nb)
                .filter(|&b| cnt[b][j] >= 20)
                .map(|b| bins[b].rms[j])
                .collect();
            let hi = vals.iter().copied().fold(0.0, f64::max);
            let lo = vals.iter().copied().fold(f64::MAX, f64::min);
            if lo > 0.0 && lo < f64::MAX {
                hi / lo
            } else {
                1.0
            }
        })
        .fold(1.0, f64::max);
    Regime {
        name: name.into(),
        bins,
        contrast,
    }
}

pub(super) fn regimes(table: &Table, data: &Prepared, err: &[[f64; N_JOINTS]]) -> Vec<Regime> {
    let n = data.n;
    let mut out = Vec::new();
    // Quantile bins of one quantity: each joint's rows by its own value of it (its own
    // quantiles), so that every column of the table is binned by its own joint. The label
    // gives each joint's interval, in column order, or one interval when they agree (a
    // quantity shared by the joints, such as the elapsed time).
    let quantile_bins = |name: &str, value: &dyn Fn(usize, usize) -> f64, k: usize| {
        let vals: Vec<Vec<f64>> = (0..N_JOINTS)
            .map(|j| (0..n).map(|i| value(i, j)).collect())
            .collect();
        let edges: Vec<Vec<f64>> = vals.iter().map(|v| quantile_edges(v, k)).collect();
        let bins: Vec<Vec<Option<usize>>> = (0..N_JOINTS)
            .map(|j| {
                vals[j]
                    .iter()
                    .map(|x| {
                        (x.is_finite() && edges[j].len() + 1 == k)
                            .then(|| edges[j].iter().filter(|&&e| *x >= e).count())
                    })
                    .collect()
            })
            .collect();
        let interval = |j: usize, b: usize| -> String {
            let e = &edges[j];
            if e.len() + 1 != k {
                return "-".into();
            }
            let lo = if b == 0 { f64::NEG_INFINITY } else { e[b - 1] };
            let hi = if b + 1 == k { f64::INFINITY } else { e[b] };
            format!("[{lo:.3}, {hi:.3})")
        };
        let shared = edges.windows(2).all(|w| w[0] == w[1]);
        let labels: Vec<String> = (0..k)
            .map(|b| {
                if shared {
                    interval(0, b)
                } else {
                    let per: Vec<String> = (0..N_JOINTS).map(|j| interval(j, b)).collect();
                    format!("{}/{k}: {}", b + 1, per.join(" "))
                }
            })
            .collect();
        regime(name, &labels, &|i, j| bins[j][i], err)
    };
    out.push(quantile_bins(
        "speed |dq| (rad/s)",
        &|i, j| data.dqf[i][j].abs(),
        4,
    ));
    out.push(quantile_bins(
        "joint angle q (rad)",
        &|i, j| data.qf[i][j],
        4,
    ));
    out.push(quantile_bins(
        "co-contraction (p_a + p_b) / 2 (bar)",
        &|i, j| 0.5 * (data.p[i][2 * j] + data.p[i][2 * j + 1]),
        3,
    ));
    out.push(quantile_bins(
        "elapsed time t (s)",
        &|i, _| data.t[i] - data.t[0],
        4,
    ));
    // Cumulative pneumatic work proxy: sum of (p_a + p_b) |dq| dt over all joints (bar rad).
    let mut work = vec![0.0; n];
    for i in 1..n {
        let w: f64 = (0..N_JOINTS)
            .map(|j| {
                (data.p[i][2 * j] + data.p[i][2 * j + 1]) * (data.q[i][j] - data.q[i - 1][j]).abs()
            })
            .sum();
        work[i] = work[i - 1] + w;
    }
    out.push(quantile_bins(
        "cumulative pneumatic work (bar rad)",
        &|i, _| work[i],
        4,
    ));
    // Two-sided regimes: each joint classified by its own state.
    let two = |name: &str, a: &str, b: &str, f: &dyn Fn(usize, usize) -> Option<bool>| {
        let labels = [a.to_string(), b.to_string()];
        regime(name, &labels, &|i, j| f(i, j).map(|s| usize::from(!s)), err)
    };
    out.push(two("direction of motion", "dq > 0", "dq < 0", &|i, j| {
        (data.dqf[i][j].abs() > 0.05).then_some(data.dqf[i][j] > 0.0)
    }));
    out.push(two(
        "pressure difference p_a - p_b",
        "rising",
        "falling",
        &|i, j| {
            (i > 0).then(|| {
                let d = |k: usize| data.p[k][2 * j] - data.p[k][2 * j + 1];
                d(i) > d(i - 1)
            })
        },
    ));
    out.push(two(
        "near-zero velocity",
        "|dq| < 0.05 rad/s",
        "moving",
        &|i, j| Some(data.dqf[i][j].abs() < 0.05),
    ));
    // Excitation segment: `episode` or `segment` columns when present.
    for col in ["segment", "episode"] {
        let Some(vals) = table.numeric(col) else {
            continue;
        };
        let mut uniq: Vec<f64> = vals.clone();
        uniq.sort_by(|a, b| a.total_cmp(b));
        uniq.dedup();
        if uniq.len() > 1 && uniq.len() <= 50 {
            let labels: Vec<String> = uniq.iter().map(|u| format!("{col} {u}")).collect();
            let bin: Vec<Option<usize>> = vals
                .iter()
                .map(|v| uniq.iter().position(|u| u == v))
                .collect();
            out.push(regime(
                &format!("excitation {col}"),
                &labels,
                &|i, _| bin[i],
                err,
            ));
        }
    }
    out.sort_by(|a, b| b.contrast.total_cmp(&a.contrast));
    out
}

pub(super) fn worst_windows(data: &Prepared, err: &[[f64; N_JOINTS]], win: usize) -> Vec<Window> {
    // A window holds one row at least (a second of a recording slower than 1 Hz is none).
    let win = win.max(1);
    let n = data.n;
    let overall: [f64; N_JOINTS] = std::array::from_fn(|j| {
        let v: Vec<f64> = err.iter().map(|e| e[j]).filter(|x| x.is_finite()).collect();
        (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64)
            .sqrt()
            .max(1e-300)
    });
    let mut cands = Vec::new();
    let hop = (win / 2).max(1);
    let mut s = 0;
    while s + win <= n {
        let mut ratio = [0.0; N_JOINTS];
        for j in 0..N_JOINTS {
            let v: Vec<f64> = err[s..s + win]
                .iter()
                .map(|e| e[j])
                .filter(|x| x.is_finite())
                .collect();
            if !v.is_empty() {
                ratio[j] =
                    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt() / overall[j];
            }
        }
        let worst = (0..N_JOINTS)
            .max_by(|&a, &b| ratio[a].total_cmp(&ratio[b]))
            .unwrap_or(0);
        cands.push(Window {
            t_start: data.t[s],
            t_end: data.t[s + win - 1],
            ratio: mean_of(&ratio),
            worst_joint: worst,
        });
        s += hop;
    }
    cands.sort_by(|a, b| b.ratio.total_cmp(&a.ratio));
    let mut out: Vec<Window> = Vec::new();
    for c in cands {
        if out
            .iter()
            .all(|o| c.t_end < o.t_start || c.t_start > o.t_end)
        {
            out.push(c);
        }
        if out.len() == 5 {
            break;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn worst_windows_of_a_slow_recording_hold_a_row_each() {
        // At 0.25 Hz a second holds no row: windows of one row, no underflow.
        // (A physics model refuses such a recording; the windows must not underflow all the
        // same: made at 100 Hz, then spaced 4 s apart.)
        let mut t = crate::data::Table::new();
        let n = 30;
        t.set_f64("t", (0..n).map(|i| i as f64 * 0.01).collect());
        for j in 0..N_JOINTS {
            t.set_f64(
                &format!("q_{j}"),
                (0..n).map(|i| (i as f64 * 0.3).sin()).collect(),
            );
        }
        for m in 0..crate::data::N_MUSCLES {
            t.set_f64(&format!("p_{m}"), vec![1.5; n]);
            t.set_f64(&format!("p_des_{m}"), vec![1.5; n]);
        }
        let mut data = Prepared::from_table(&t, 10.0).unwrap();
        data.t = (0..n).map(|i| i as f64 * 4.0).collect();
        data.dt = 4.0;
        let err: Vec<[f64; N_JOINTS]> = (0..n).map(|i| [i as f64; N_JOINTS]).collect();
        let w = worst_windows(&data, &err, (1.0f64 / 4.0).round() as usize);
        assert!(!w.is_empty());
        assert_eq!(w[0].t_start, w[0].t_end);
        assert_eq!(
            w[0].t_start,
            4.0 * (n - 1) as f64,
            "the largest error is the last row"
        );
    }

    #[test]
    fn each_joint_is_binned_by_its_own_value() {
        // q_0 rises, q_1 falls over the recording; the error of each joint is its angle. The
        // lowest quarter of each joint's own angle holds its smallest errors.
        let n = 400;
        let mut t = crate::data::Table::new();
        t.set_f64("t", (0..n).map(|i| i as f64 * 0.01).collect());
        let q0: Vec<f64> = (0..n).map(|i| i as f64 / n as f64).collect();
        let q1: Vec<f64> = (0..n).map(|i| 3.0 - i as f64 / n as f64).collect();
        t.set_f64("q_0", q0.clone());
        t.set_f64("q_1", q1.clone());
        t.set_f64("q_2", vec![0.0; n]);
        t.set_f64("q_3", vec![0.0; n]);
        for m in 0..crate::data::N_MUSCLES {
            t.set_f64(&format!("p_{m}"), vec![1.5; n]);
            t.set_f64(&format!("p_des_{m}"), vec![1.5; n]);
        }
        let data = Prepared::from_table(&t, 10.0).unwrap();
        let err: Vec<[f64; N_JOINTS]> = (0..n).map(|i| [q0[i], q1[i], 0.0, 0.0]).collect();
        let regs = regimes(&t, &data, &err);
        let angle = regs
            .iter()
            .find(|r| r.name.starts_with("joint angle"))
            .unwrap();
        let low = &angle.bins[0];
        assert!(low.rms[0] < 0.2 && low.rms[1] < 2.3, "{:?}", low.rms);
        let high = &angle.bins[3];
        assert!(high.rms[0] > 0.8 && high.rms[1] > 2.8, "{:?}", high.rms);
        // The label gives each joint's own interval.
        assert!(low.label.starts_with("1/4: [-inf, "), "{}", low.label);
        assert_eq!(low.label.matches('[').count(), N_JOINTS, "{}", low.label);
        // A quantity the joints share (elapsed time) gets one interval.
        let time = regs.iter().find(|r| r.name.starts_with("elapsed")).unwrap();
        assert_eq!(
            time.bins[0].label.matches('[').count(),
            1,
            "{}",
            time.bins[0].label
        );
    }
}
