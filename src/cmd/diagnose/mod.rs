//! `pam diagnose`: compare a model with measurements, show where it fails, name the missing
//! physical effect, and (with --ladder) add effects one at a time and watch the error fall.
//!
//! ```text
//! pam diagnose DATA --model M [--horizon 25] [--format text|json] [-o REPORT] [--plot F.svg|F.png]
//!              [--train TRAIN] [--no-refit] [--ladder [--max-steps 4] [--save-model OUT.json]]
//!              [--alpha 0.05 | 0.01] [--min-gain 0.05] [--permutations 199] [--min-score 0.05] [--seed 0]
//! ```

use std::fmt::Write as _;

use anyhow::{anyhow, Context};

use crate::cmd::args::{LimitArgs, ReportFormat, TableFormat};
use crate::cmd::io::{check_outputs, fmt4, input_name};
use pam::data::{read_series, write_file};
use pam::diagnose::ladder::{by_refit, by_screen};
use pam::diagnose::refit::{decide, refit_check, undecided, RefitReport, REFIT_ALPHA};
use pam::diagnose::{diagnose, LadderStep, Model, Options, Refit, Remedy, Report, SCREEN_ALPHA};

/// Diagnose a model on held-out data: where it fails and which physical effect is missing.
///
/// The model is a physics model from pam calibrate or a GP from pam fit-gp. The report gives
/// the NRMSE (one-step, anchored every --horizon rows, free run), the error by regime (speed,
/// direction, rising/falling pressure, near-zero velocity, angle, co-contraction, elapsed
/// time, cumulative pneumatic work, excitation segment), the worst one-second windows, a
/// check of what the excitation can reveal, and which effect is missing.
///
/// For a physics model each candidate effect (delay, hysteresis, slack, viscous, drag,
/// friction, thermal, two_link) is judged by refitting it: the base model and base + effect
/// (its shape parameters free) are calibrated on the first 70 % of the training recording
/// (--train, by default the one the model was calibrated on) with the same budget, from the
/// same converged base fit, and their horizon errors compared on the remaining 30 % by a
/// Diebold-Mariano test with a HAC variance, Holm-corrected over the candidates. An effect is
/// SIGNIFICANT when the corrected p-value of "it lowers the validation error by more than
/// --min-gain" is at most --alpha; its fitted parameters are its size, with a 95 % interval.
/// Every candidate but two_link nests the base (at zero strength it is the base; checked on
/// each recording), so a candidate whose fit stops above the base's fitting error from both
/// starts and predicts the validation rows worse than the base is reported as not fitted, not
/// judged. When two are significant, the first is tested against the second on the same rows:
/// if it is not better, the report says the data do not tell the two apart; and when the
/// first's fit ended where its form is the second's (braid hysteresis with no length scale is a
/// Coulomb friction), the second is named, and the report says why. The test recording only
/// reports. When nothing is significant but the residual is still structured, the report says
/// the base model misfits and what would help. A fast screen (the held-out variance of the
/// residual each effect's signature explains, against a circular-shift null) orders the
/// candidates and is shown beside; it decides nothing for a physics model, and --no-refit shows
/// the screen alone. For a GP the screen decides (p <= --alpha, explained fraction >=
/// --min-score).
///
/// --ladder adds effects one at a time by selection on the training recording (physics:
/// the refit check at each step, and after each addition every effect it added before is
/// tested again as if added back, a step removing the weakest one that no longer passes
/// and whose gain is below --min-gain;
/// GP: refitted with the features that carry it), printing the held-out error after each
/// step, and stops when nothing significant is left.
#[derive(Debug, clap::Args)]
#[command(after_help = "Examples:
  pam diagnose test.parquet --model model.json --plot diagnosis.svg
  pam diagnose test.parquet --model model.json --format json | jq '.effects[0].name'
  pam diagnose test.parquet --model model.json --ladder --train train.parquet --save-model final.json")]
pub struct Args {
    /// Held-out recording; `-` or omitted reads stdin.
    pub input: Option<std::path::PathBuf>,
    /// Model file (pam calibrate or pam fit-gp).
    #[arg(long, short)]
    pub model: std::path::PathBuf,
    /// Rows between re-anchoring for the horizon error (default: the model's).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    pub horizon: Option<u32>,
    /// Report format: text or json (in json each effect carries its `remedy`: what adds it,
    /// structured, and `command`: the command line that carries it out).
    #[arg(long, value_enum, default_value_t = ReportFormat::Text)]
    pub format: ReportFormat,
    /// Write the report here instead of stdout.
    #[arg(short, long)]
    pub output: Option<std::path::PathBuf>,
    /// Also write a plot: the ranked missing effects, measured against predicted per joint
    /// with worst windows shaded, the prediction error under each joint (and the ladder's
    /// error after each step); SVG, or PNG for a name ending in .png.
    #[arg(long, value_name = "FILE.svg|FILE.png")]
    pub plot: Option<std::path::PathBuf>,
    /// Add significant effects one at a time, refitting on the training recording.
    #[arg(long)]
    pub ladder: bool,
    /// Training recording for the refits and the ladder (default: the recording the model
    /// was calibrated or fitted on, if it is still there).
    #[arg(long)]
    pub train: Option<std::path::PathBuf>,
    /// The screen alone (fast): candidates ordered by their signatures, none decided.
    #[arg(long, conflicts_with = "ladder")]
    pub no_refit: bool,
    /// Effects the ladder adds at most (a removal follows the addition it answers).
    #[arg(long, default_value_t = 4)]
    pub max_steps: usize,
    /// Write the ladder's final model here.
    #[arg(long, value_name = "FILE.json", requires = "ladder")]
    pub save_model: Option<std::path::PathBuf>,
    /// Shifts of the null distribution per effect.
    #[arg(long, default_value_t = 199, value_parser = clap::value_parser!(u32).range(19..))]
    pub permutations: u32,
    /// Significance level, in (0, 1) [default: 0.05 for a physics model's refit check, 0.01
    /// for the screen]
    ///
    /// The refit check is Holm-corrected over the candidates, so 0.05 bounds the chance that a
    /// recording with nothing missing gets any effect flagged at 5 %. The screen's tests (a
    /// GP's decision, and the missing state behind a base misfit) are per effect and not
    /// corrected, hence the lower level. Given, the level is used for both.
    #[arg(long, value_name = "P", value_parser = crate::cmd::args::probability)]
    pub alpha: Option<f64>,
    /// Physics models: the smallest relative fall of the validation error worth adding an
    /// effect for; a candidate is significant when the Holm-corrected p-value of "it lowers
    /// the error by more than this" is at most --alpha.
    #[arg(long, default_value_t = 0.05, value_parser = crate::cmd::args::probability)]
    pub min_gain: f64,
    /// GP models: smallest held-out fraction of residual variance an effect's signature
    /// must explain to be flagged.
    #[arg(long, default_value_t = 0.05)]
    pub min_score: f64,
    /// Seed of the null distributions.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Input format (default: from the extension, else sniffed).
    #[arg(long, value_enum)]
    pub input_format: Option<TableFormat>,
    #[command(flatten)]
    pub limits: LimitArgs,
}

fn render_text(
    rep: &Report,
    refit: Option<&RefitReport>,
    name: &str,
    ladder: &[LadderStep],
) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "diagnosis of a {} model ({}) on {name}: {} rows",
        rep.model_kind,
        if rep.model_effects.is_empty() {
            "learned".to_string()
        } else {
            rep.model_effects.join(", ")
        },
        rep.rows
    );
    let _ = writeln!(s, "\nNRMSE per joint");
    let _ = writeln!(s, "  one-step       {}", fmt4(&rep.nrmse_one_step));
    if rep.model_kind == "physics" {
        let _ = writeln!(
            s,
            "  {:>3}-step       {}",
            rep.horizon,
            fmt4(&rep.nrmse_horizon)
        );
    }
    let _ = writeln!(s, "  free run       {}", fmt4(&rep.nrmse_free_run));
    let e = &rep.excitation;
    let _ = writeln!(
        s,
        "\nexcitation: {:.1} s, velocity reversals {:?}, fastest {:.2} rad/s, largest command step {:.3} bar",
        e.duration_s,
        e.reversals,
        e.max_speed.iter().copied().fold(0.0, f64::max),
        e.max_command_step
    );
    match refit {
        Some(r) => s += &render_refit(rep, r),
        None => s += &render_screen(rep),
    }
    if let Some(m) = &rep.base_misfit {
        let _ = writeln!(s, "\nbase misfit: {m}");
    }
    let _ = writeln!(
        s,
        "\nwhere it fails (RMS of the horizon angle error by regime, rad; most contrasting first)"
    );
    for r in rep.regimes.iter().take(5) {
        let _ = writeln!(s, "  {} (contrast {:.2})", r.name, r.contrast);
        for b in &r.bins {
            let _ = writeln!(
                s,
                "    {:<36} rows {:>6}  rms {}",
                b.label,
                b.rows,
                b.rms
                    .iter()
                    .map(|x| format!("{x:.2e}"))
                    .collect::<Vec<_>>()
                    .join(" ")
            );
        }
    }
    let _ = writeln!(s, "\nworst windows");
    for w in &rep.worst_windows {
        let _ = writeln!(
            s,
            "  t {:>8.2} - {:>8.2} s  error {:.2}x the overall RMS, worst joint {}",
            w.t_start, w.t_end, w.ratio, w.worst_joint
        );
    }
    if !ladder.is_empty() {
        let _ = writeln!(
            s,
            "\nladder (held-out {}-step NRMSE after each step)",
            rep.horizon
        );
        for st in ladder {
            let _ = writeln!(
                s,
                "  {}. {:<22} mean NRMSE {:.4e}  {}{}",
                st.step,
                st.label(" "),
                st.mean_nrmse,
                step_evidence(st),
                if st.accepted { "" } else { "rejected" }
            );
        }
    }
    s
}

/// A ladder step's evidence after its error: an addition's corrected p; for a removal the
/// gain and p of adding the effect back (below the margin, and no longer significant; a
/// refit that failed gained nothing).
fn step_evidence(st: &LadderStep) -> String {
    match (st.p_value, &st.removed) {
        (Some(p), Some(_)) => match st.gain_back.filter(|g| g.is_finite()) {
            Some(g) => format!("back: gain {:.1} %, p {p:.2}  ", 100.0 * g),
            None => format!("back: no fit, p {p:.2}  "),
        },
        (Some(p), None) => format!("p {p:.1e}  "),
        (None, _) => String::new(),
    }
}

/// The screen: every effect's signature evidence (it decides for a GP model only).
fn render_screen(rep: &Report) -> String {
    let mut s = String::new();
    let decides = rep.decided_by == "screen";
    let _ = writeln!(
        s,
        "\n{} (evidence: held-out variance explained, p against a circular-shift null)",
        if decides {
            "which effect is missing"
        } else {
            "screen only: it orders the candidates and decides nothing (give --train, or drop \
             --no-refit, to refit each one)"
        }
    );
    for (k, ef) in rep.effects.iter().enumerate() {
        let _ = writeln!(
            s,
            "  {}. {:<14} score {:>6.3}  p {:<6} {}{}",
            k + 1,
            ef.name,
            ef.score,
            ef.p_value.map_or("-".into(), |p| format!("{p:.3}")),
            if ef.significant { "SIGNIFICANT " } else { "" },
            ef.size_text()
        );
        if let Some(n) = &ef.note {
            if !ef.significant && ef.p_value.is_some() && ef.name == "missing-state" {
                continue;
            }
            let _ = writeln!(s, "       {n}");
        }
        if ef.significant {
            if let Some(r) = &ef.remedy {
                let _ = writeln!(s, "       add it: {}", command_line(r));
            }
        }
    }
    if decides && rep.significant().is_empty() {
        let _ = writeln!(s, "  nothing significant is missing");
    }
    s
}

/// The command line that carries out a remedy: its output file is the model's name with
/// `+EFFECT` (`model.json` -> `model+delay.json`), its training data `TRAIN.parquet` when the
/// diagnosis was given none.
pub fn command_line(r: &Remedy) -> String {
    let train = r.train.as_deref().unwrap_or("TRAIN.parquet");
    let (model, e) = (&r.model, &r.adds);
    let out = model
        .strip_suffix(".json")
        .map_or(format!("{model}+{e}"), |s| format!("{s}+{e}.json"));
    match &r.refit {
        Refit::Calibrate => format!("pam calibrate {train} --model {model} --with {e} -o {out}"),
        Refit::FitGp { features, flags } => {
            format!("pam fit-gp {train} --features '{features}' {flags} -o {out}")
        }
    }
}

/// The decision of a physics model: every candidate refitted, then the screen beside it.
fn render_refit(rep: &Report, r: &RefitReport) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\nwhich effect is missing (each candidate refitted on {} training rows and judged on \
         the next {}: does it lower the error by more than {:.0} %? Diebold-Mariano with a HAC \
         variance, Holm-corrected, alpha {})",
        r.fit_rows,
        r.validation_rows,
        100.0 * r.min_gain,
        r.alpha
    );
    let mean = |v: &Option<[f64; 4]>| v.map_or(f64::NAN, |v| v.iter().sum::<f64>() / 4.0);
    let base = mean(&r.base_test_nrmse);
    let _ = writeln!(
        s,
        "  {:<17} {:>7} {:>9}  {:<12} {:<10} size (95 % interval)",
        "effect", "gain", "p Holm", "", "test NRMSE"
    );
    for (k, c) in r.candidates.iter().enumerate() {
        let _ = writeln!(
            s,
            "  {}. {:<14} {:>6.1}% {:>9.2e}  {:<12} {:<10.3e} {}",
            k + 1,
            c.effect,
            100.0 * c.gain,
            c.p_holm,
            match (c.significant, k) {
                (true, 0) => "SIGNIFICANT",
                (true, _) => "also alone",
                _ => "",
            },
            mean(&c.test_nrmse),
            c.params
                .iter()
                .map(|f| f.text())
                .collect::<Vec<_>>()
                .join(", ")
        );
        if c.significant && k == 0 {
            if let Some(cmd) = rep
                .effects
                .iter()
                .find(|e| e.name == c.effect)
                .and_then(|e| e.remedy.as_ref())
            {
                let _ = writeln!(s, "       add it: {}", command_line(cmd));
            }
        }
    }
    for (e, why) in &r.failed {
        let _ = writeln!(s, "  -. {e:<14} could not be fitted: {why}");
    }
    let _ = writeln!(
        s,
        "  base (refitted with the same budget): test {}-step NRMSE {base:.3e}{}",
        rep.horizon,
        if r.base_converged {
            String::new()
        } else {
            format!(" (not converged after {} fits)", r.base_fits)
        }
    );
    if r.base_starts == 1 {
        let _ = writeln!(
            s,
            "  base calibrated from one start: had it stopped far from its best fit, a \
             candidate would gain by finishing it; `pam calibrate --starts {}` (the default) \
             guards against that",
            pam::model::physics::DEFAULT_STARTS
        );
    }
    if r.significant().nth(1).is_some() {
        let _ = writeln!(
            s,
            "  also alone: significant on its own too, perhaps the same misfit seen through \
             another effect; diagnose again after adding {} (or use --ladder) to tell",
            r.candidates[0].effect
        );
    }
    if let Some(u) = &r.runner_up {
        let (first, p) = (&r.candidates[0].effect, u.test.p);
        let _ = if !u.told_apart {
            writeln!(
                s,
                "  not told apart: {first} does not predict the validation rows better than {} \
                 (p {p:.2}); these data do not say which of the two is missing",
                u.effect
            )
            .and_then(|_| match &u.named_instead {
                Some(why) => writeln!(s, "  {why}"),
                None => Ok(()),
            })
        } else {
            writeln!(
                s,
                "  {first} predicts the validation rows better than {} (p {p:.1e})",
                u.effect
            )
        };
    }
    if r.significant().next().is_none() {
        let _ = writeln!(s, "  nothing significant is missing");
    }
    let screen: Vec<String> = rep
        .effects
        .iter()
        .filter_map(|e| {
            let (score, p) = e.screen.unwrap_or((e.score, e.p_value));
            p.map(|p| format!("{} {score:.3} (p {p:.3})", e.name))
        })
        .collect();
    let _ = writeln!(
        s,
        "  screen (signature variance explained; orders, does not decide): {}",
        screen.join(", ")
    );
    if let Some(q) = rep.effects.iter().find(|e| e.name == "quantization") {
        if let Some(n) = &q.note {
            let _ = writeln!(s, "  {n}");
        }
    }
    s
}

pub fn run(args: Args, quiet: bool) -> anyhow::Result<()> {
    let name = input_name(&args.input);
    let mpath = args.model.display().to_string();
    check_outputs(
        &[
            args.input.as_deref(),
            Some(args.model.as_path()),
            args.train.as_deref(),
        ],
        &[
            args.output.as_deref(),
            args.plot.as_deref(),
            args.save_model.as_deref(),
        ],
    )?;
    let png = crate::cmd::io::plot_is_png(&args.plot)?;
    let limits = args.limits.limits();
    let text =
        std::fs::read_to_string(&args.model).with_context(|| format!("{mpath}: cannot read"))?;
    let model = Model::from_json(&text).map_err(|e| anyhow!("{mpath}: {e}"))?;
    let horizon = args.horizon.map_or(
        match &model {
            Model::Physics(m) => m.horizon,
            Model::Gp(_) => 1,
        },
        |h| h as usize,
    );
    let opts = Options {
        horizon,
        permutations: args.permutations as usize,
        alpha: args.alpha.unwrap_or(SCREEN_ALPHA),
        min_score: args.min_score,
        seed: args.seed,
        ..Options::default()
    };
    let refit_alpha = args.alpha.unwrap_or(REFIT_ALPHA);
    let table = read_series(
        args.input.as_deref(),
        args.input_format.map(Into::into),
        &limits,
    )?;
    // The training recording: --train, else the model's own if it is still there.
    let recorded = match &model {
        Model::Physics(m) => m.data.clone(),
        Model::Gp(m) => m.provenance.get("training_data").cloned(),
    };
    let train_path: Option<std::path::PathBuf> = args.train.clone().or_else(|| {
        recorded
            .as_ref()
            .map(std::path::PathBuf::from)
            .filter(|p| p.is_file())
    });
    let train_name = train_path.as_ref().map(|p| p.display().to_string());
    let read_train = || -> anyhow::Result<pam::data::Table> {
        let p = train_path.as_ref().ok_or_else(|| {
            anyhow!(
                "{mpath}: no training recording to refit on{}: give --train",
                recorded.as_ref().map_or(String::new(), |r| format!(
                    " (the model's {r} is not there)"
                ))
            )
        })?;
        Ok(read_series(Some(p), None, &limits)?)
    };
    let budget = match &model {
        Model::Physics(pm) => pam::model::physics::CalibrateOptions {
            horizon: pm.horizon,
            ..Default::default()
        },
        Model::Gp(_) => Default::default(),
    };
    // Candidates are refitted side by side: their progress comes from several threads.
    let bar = std::sync::Mutex::new(None::<indicatif::ProgressBar>);
    let mut progress = |done: usize, total: usize, what: &str| {
        let mut b = bar.lock().unwrap_or_else(|e| e.into_inner());
        let pb = b.get_or_insert_with(|| crate::progress::bar(total as u64, quiet, "refitting"));
        pb.set_length(total as u64);
        pb.set_position(done as u64);
        pb.set_message(format!("refitting {what}"));
    };
    let mut log = |m: &str| {
        if !quiet {
            match bar.lock().unwrap_or_else(|e| e.into_inner()).as_ref() {
                Some(pb) => pb.suspend(|| eprintln!("{m}")),
                None => eprintln!("{m}"),
            }
        }
    };
    let mut refit: Option<RefitReport> = None;
    let (rep, steps, final_model) = match (&model, args.ladder) {
        (Model::Physics(pm), true) => {
            let train = read_train()?;
            let tname = train_name.clone().unwrap_or_default();
            let mut rep = diagnose(&model, &table, &opts, train_name.as_deref(), &mpath)
                .map_err(|e| anyhow!("{name}: {e}"))?;
            let (steps, fin, checks) = by_refit(
                pm,
                &train,
                &table,
                refit_alpha,
                args.min_gain,
                &budget,
                args.max_steps,
                &mut progress,
                &mut log,
            )
            .map_err(|e| anyhow!("{tname}: {e}"))?;
            if let Some(first) = checks.into_iter().next() {
                decide(&mut rep, &first);
                refit = Some(first);
            }
            (rep, steps, Some(Model::Physics(fin)))
        }
        (Model::Gp(_), true) => {
            let train = read_train()?;
            let tname = train_name.clone().unwrap_or_default();
            let (steps, fin, reports) = by_screen(
                &model,
                &train,
                &table,
                &opts,
                &tname,
                &mpath,
                args.max_steps,
                |m| log(m),
            )
            .map_err(|e| anyhow!("{name}: {e}"))?;
            let first = reports
                .into_iter()
                .next()
                .ok_or_else(|| anyhow!("{name}: the ladder made no diagnosis"))?;
            (first, steps, Some(fin))
        }
        (_, false) => {
            let mut rep = diagnose(&model, &table, &opts, train_name.as_deref(), &mpath)
                .map_err(|e| anyhow!("{name}: {e}"))?;
            if let Model::Physics(pm) = &model {
                if args.no_refit {
                    undecided(&mut rep);
                } else {
                    let train = read_train()?;
                    let tname = train_name.clone().unwrap_or_default();
                    let cands = pam::diagnose::refit::missing(pm);
                    let r = refit_check(
                        pm,
                        &train,
                        Some(&table),
                        &cands,
                        refit_alpha,
                        args.min_gain,
                        &budget,
                        &mut progress,
                    )
                    .map_err(|e| anyhow!("{tname}: {e}"))?;
                    decide(&mut rep, &r);
                    refit = Some(r);
                }
            }
            (rep, Vec::new(), None)
        }
    };
    if let Some(pb) = bar.lock().unwrap_or_else(|e| e.into_inner()).as_ref() {
        pb.finish_and_clear();
    }
    let out = match args.format {
        ReportFormat::Json => {
            let mut v = serde_json::to_value(&rep)?;
            // Each remedy also as the command line the text report prints.
            for (e, ef) in rep
                .effects
                .iter()
                .zip(v["effects"].as_array_mut().into_iter().flatten())
            {
                ef["command"] = e.remedy.as_ref().map(command_line).into();
            }
            v["data"] = name.clone().into();
            v["model"] = mpath.clone().into();
            v["ladder"] = serde_json::to_value(&steps)?;
            v["refit"] = serde_json::to_value(&refit)?;
            serde_json::to_string_pretty(&v)? + "\n"
        }
        ReportFormat::Text => render_text(&rep, refit.as_ref(), &name, &steps),
    };
    if let Some(p) = &args.plot {
        let fig = plot::figure(&rep, &steps, &name);
        crate::cmd::io::write_plot(p, &fig, png)?;
    }
    if let (Some(p), Some(m)) = (&args.save_model, &final_model) {
        write_file(p, m.to_json().as_bytes())
            .with_context(|| format!("{}: cannot write", p.display()))?;
    }
    crate::cmd::io::write_text(&args.output, &out)
}

mod plot;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_remedy_is_written_as_the_command_that_carries_it_out() {
        let physics = Remedy {
            adds: "delay".into(),
            train: Some("runs/train.parquet".into()),
            model: "models/arm.json".into(),
            refit: Refit::Calibrate,
        };
        assert_eq!(
            command_line(&physics),
            "pam calibrate runs/train.parquet --model models/arm.json --with delay \
             -o models/arm+delay.json"
        );
        // Without a training recording the user names one; a model without `.json` keeps
        // its name and gets the effect appended.
        let gp = Remedy {
            adds: "missing-state".into(),
            train: None,
            model: "gp".into(),
            refit: Refit::FitGp {
                features: "s4,q[t-1..t-3]".into(),
                flags: "--select random -n 300".into(),
            },
        };
        assert_eq!(
            command_line(&gp),
            "pam fit-gp TRAIN.parquet --features 's4,q[t-1..t-3]' --select random -n 300 \
             -o gp+missing-state"
        );
    }

    #[test]
    fn a_removal_whose_refit_failed_reads_no_fit() {
        let mut st = LadderStep {
            step: 4,
            added: None,
            removed: Some("delay".into()),
            effects: vec!["friction".into()],
            nrmse: [0.0; pam::data::N_JOINTS],
            mean_nrmse: 0.0,
            p_value: Some(1.0),
            gain_back: Some(-0.008),
            accepted: true,
            fit: None,
        };
        assert_eq!(step_evidence(&st), "back: gain -0.8 %, p 1.00  ");
        st.gain_back = Some(f64::NEG_INFINITY);
        assert_eq!(step_evidence(&st), "back: no fit, p 1.00  ");
        st.removed = None;
        st.added = Some("friction".into());
        st.p_value = Some(0.0032);
        assert_eq!(step_evidence(&st), "p 3.2e-3  ");
    }
}
