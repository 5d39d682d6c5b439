//! The figure of `pam diagnose --plot`: measured against predicted angle per joint (anchored
//! every horizon rows and free run) with the worst windows shaded, the prediction error of
//! every joint over time, and the ladder's held-out error after each step.

use pam::data::N_JOINTS;
use pam::diagnose::{LadderStep, Report};
use pam::report::{Band, Bar, Figure, Panel, Series};

pub fn figure(rep: &Report, ladder: &[LadderStep], name: &str) -> Figure {
    let mut fig = Figure::new(&format!("pam diagnose: {} model on {name}", rep.model_kind));
    let s = &rep.series;
    for j in 0..N_JOINTS {
        let mut p = Panel::new(
            &format!(
                "joint {j}: NRMSE one-step {:.2e}, {}-step {:.2e}, free run {:.2e}",
                rep.nrmse_one_step[j], rep.horizon, rep.nrmse_horizon[j], rep.nrmse_free_run[j]
            ),
            "t (s)",
            &format!("q_{j} (rad)"),
        );
        p.series.push(Series::new(
            "measured",
            s.t.clone(),
            s.measured.iter().map(|r| r[j]).collect(),
        ));
        let label = if rep.model_kind == "physics" {
            format!("predicted ({}-step)", rep.horizon)
        } else {
            "predicted (one-step)".to_string()
        };
        p.series.push(Series::new(
            &label,
            s.t.clone(),
            s.horizon.iter().map(|r| r[j]).collect(),
        ));
        let mut free = Series::new(
            "free run",
            s.t.clone(),
            s.free_run.iter().map(|r| r[j]).collect(),
        );
        free.dashed = true;
        p.series.push(free);
        for (k, w) in rep.worst_windows.iter().enumerate() {
            p.bands
                .push(Band::new(w.t_start, w.t_end, &format!("#{}", k + 1)));
        }
        fig.panels.push(p);
    }
    // Where it fails: the (anchored) prediction error of every joint on one axis.
    let mut e = Panel::new(
        "prediction error: measured minus predicted",
        "t (s)",
        "error (rad)",
    );
    for j in 0..N_JOINTS {
        e.series.push(Series::new(
            &format!("q_{j}"),
            s.t.clone(),
            s.measured
                .iter()
                .zip(&s.horizon)
                .map(|(m, h)| m[j] - h[j])
                .collect(),
        ));
    }
    for (k, w) in rep.worst_windows.iter().enumerate() {
        e.bands
            .push(Band::new(w.t_start, w.t_end, &format!("#{}", k + 1)));
    }
    fig.panels.push(e);
    if !ladder.is_empty() {
        let mut p = Panel::new(
            &format!(
                "ladder: held-out {}-step NRMSE (mean over joints)",
                rep.horizon
            ),
            "step",
            "NRMSE",
        );
        for st in ladder {
            let label = st.added.as_deref().map_or("start".to_string(), |a| {
                format!("+{a}{}", if st.accepted { "" } else { " (rejected)" })
            });
            p.bars.push(Bar::new(&label, st.mean_nrmse));
        }
        fig.panels.push(p);
    }
    fig
}
