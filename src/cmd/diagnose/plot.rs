//! The figure of `pam diagnose --plot`: the ranked missing effects as the text report gives
//! them, then per joint the measured against the predicted angle (anchored every horizon
//! rows, or one-step for a GP, and free run) with the worst windows shaded, and under it that
//! prediction's error; last the ladder's held-out error after each step. No numerics: it
//! arranges the report's series and numbers for `pam::report`.

use pam::data::N_JOINTS;
use pam::diagnose::{LadderStep, Report};
use pam::report::svg::PALETTE;
use pam::report::{Band, Bar, Figure, Panel, Series};

/// Slot height of a joint's error panel, shorter than the angle panel above it.
const ERROR_PANEL_HEIGHT: f64 = 150.0;

/// The flagged effects with their rank in the report, or "nothing flagged".
fn effects_panel(rep: &Report) -> Panel {
    let refit = rep.decided_by == "refit";
    let mut p = Panel::new(
        if refit {
            "missing effects, each judged by refitting it (p: Holm-corrected Diebold-Mariano)"
        } else {
            "missing effects, ranked by evidence (p against a circular-shift null)"
        },
        "",
        "",
    );
    for (k, ef) in rep
        .effects
        .iter()
        .enumerate()
        .filter(|(_, e)| e.significant)
    {
        p.table.push(vec![
            format!("{}.", k + 1),
            ef.name.clone(),
            ef.p_value.map_or("-".into(), |v| format!("{v:.3}")),
            ef.size_text(),
            format!("{:.3}", ef.score),
        ]);
    }
    if let Some(r) = rep.significant().first().and_then(|e| e.remedy.as_ref()) {
        p.table
            .push(vec![format!("add the first: {}", super::command_line(r))]);
    }
    if p.table.is_empty() {
        let more = rep.effects.len();
        p.table.push(vec![format!(
            "nothing flagged (none of the {more} candidates is significant; the text report lists them)"
        )]);
    } else {
        p.table_header = [
            "rank",
            "effect",
            "p",
            "size",
            if refit {
                "gain (fall of the validation error)"
            } else {
                "score (held-out variance explained)"
            },
        ]
        .map(String::from)
        .to_vec();
    }
    p
}

pub fn figure(rep: &Report, ladder: &[LadderStep], name: &str) -> Figure {
    let mut fig = Figure::new(&format!("pam diagnose: {} model on {name}", rep.model_kind));
    fig.width = 1000.0;
    fig.panels.push(effects_panel(rep));
    let s = &rep.series;
    // A GP model's anchored prediction is its one-step prediction (src/diagnose.rs).
    let pred = match rep.model_kind.as_str() {
        "physics" => format!("{}-step", rep.horizon),
        _ => "one-step".to_string(),
    };
    let worst = |labelled: bool| -> Vec<Band> {
        let label = |k: usize| {
            if labelled {
                format!("#{}", k + 1)
            } else {
                String::new()
            }
        };
        let w = rep.worst_windows.iter().enumerate();
        w.map(|(k, w)| Band::new(w.t_start, w.t_end, &label(k)))
            .collect()
    };
    for j in 0..N_JOINTS {
        // The NRMSE the text report gives (a GP's anchored prediction is its one-step one).
        let horizon = match rep.model_kind.as_str() {
            "physics" => format!(", {pred} {:.2e}", rep.nrmse_horizon[j]),
            _ => String::new(),
        };
        let mut p = Panel::new(
            &format!(
                "joint {j}: NRMSE one-step {:.2e}{horizon}, free run {:.2e}",
                rep.nrmse_one_step[j], rep.nrmse_free_run[j]
            ),
            "",
            &format!("q_{j} (rad)"),
        );
        let col = |v: &[[f64; N_JOINTS]]| v.iter().map(|r| r[j]).collect::<Vec<f64>>();
        let t = s.t.clone();
        let mut measured = Series::new("measured", t.clone(), col(&s.measured));
        measured.width = Some(3.0);
        p.series.push(measured);
        p.series.push(Series::new(
            &format!("predicted ({pred})"),
            t.clone(),
            col(&s.horizon),
        ));
        p.series
            .push(Series::new("free run", t.clone(), col(&s.free_run)));
        p.bands = worst(true);
        p.bands_name = "worst windows (#1 worst)".into();
        fig.panels.push(p);
        // The error of the anchored prediction, on its own scale: on the angle's scale the
        // curves above lie on top of each other.
        let mut e = Panel::new(
            &format!("joint {j}: {pred} prediction error (rad)"),
            "t (s)",
            "error (rad)",
        );
        e.height = Some(ERROR_PANEL_HEIGHT);
        let err: Vec<f64> = s
            .measured
            .iter()
            .zip(&s.horizon)
            .map(|(m, h)| m[j] - h[j])
            .collect();
        let mut es = Series::new("measured − predicted", t, err);
        es.colour = Some(PALETTE[1].to_string());
        e.series.push(es);
        e.bands = worst(false);
        fig.panels.push(e);
    }
    if !ladder.is_empty() {
        let mut p = Panel::new(
            &format!("ladder: held-out {pred} NRMSE after each step (mean over joints)"),
            "step",
            "NRMSE",
        );
        for st in ladder {
            let rejected = st.added.is_some() && !st.accepted;
            let label = format!(
                "{}{}",
                st.label(""),
                if rejected { " (rejected)" } else { "" }
            );
            p.bars.push(Bar::new(&label, st.mean_nrmse));
        }
        fig.panels.push(p);
    }
    fig
}
