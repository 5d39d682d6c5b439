//! `pam diagnose`: compare a model with measurements, show where it fails, name the missing
//! physical effect, and (with --ladder) add effects one at a time and watch the error fall.
//!
//! ```text
//! pam diagnose DATA --model M [--horizon 25] [--format text|json] [-o REPORT] [--plot F.svg|F.png]
//!              [--ladder --train TRAIN [--max-steps 4] [--save-model OUT.json]]
//!              [--permutations 199] [--alpha 0.01] [--min-score 0.05] [--min-scale 0.25] [--seed 0]
//! ```

use std::fmt::Write as _;

use anyhow::{anyhow, bail, Context};

use crate::cli::LimitArgs;
use crate::cmd::calibrate::fmt4;
use crate::cmd::{check_outputs, input_name};
use pam::data::{read_series, write_file, Format};
use pam::diagnose::refit::{refit_check, RefitReport};
use pam::diagnose::{diagnose, ladder, LadderStep, Model, Options, Report};

/// Diagnose a model on held-out data: where it fails and which physical effect is missing.
///
/// The model is a physics model from pam calibrate or a GP from pam fit-gp. The report gives
/// the NRMSE (one-step, anchored every --horizon rows, free run), the error by regime (speed,
/// direction, rising/falling pressure, near-zero velocity, angle, co-contraction, elapsed
/// time, cumulative pneumatic work, excitation segment), the worst one-second windows, a
/// check of what the excitation can reveal, and the candidate effects (delay, hysteresis,
/// friction, viscous, slack, thermal, missing-state, quantization) ranked by evidence: the
/// held-out fraction of the one-step residual's variance that the effect's signature
/// explains, with a p-value against a circular-shift null, an estimate of its size (in times
/// the plant's default strength; a delay also in ms) and the command that adds it. An effect
/// is flagged SIGNIFICANT when p <= --alpha, it explains at least --min-score and its size is
/// at least --min-scale. --ladder then adds the significant effects one at a time
/// (recalibrating on --train), printing the held-out error after each step, and stops when
/// the fall is no longer significant.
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
    /// Report format: text or json.
    #[arg(long, default_value = "text", value_parser = ["text", "json"])]
    pub format: String,
    /// Write the report here instead of stdout.
    #[arg(short, long)]
    pub output: Option<std::path::PathBuf>,
    /// Also write a plot: the ranked missing effects, measured against predicted per joint
    /// with worst windows shaded, the prediction error under each joint (and the ladder's
    /// error after each step); SVG, or PNG for a name ending in .png.
    #[arg(long, value_name = "FILE.svg|FILE.png")]
    pub plot: Option<std::path::PathBuf>,
    /// Add significant effects one at a time, recalibrating on --train.
    #[arg(long, requires = "train")]
    pub ladder: bool,
    /// Training recording for the ladder's recalibrations and the refit check.
    #[arg(long)]
    pub train: Option<std::path::PathBuf>,
    /// Also judge every candidate by refitting it (physics models): base and base + effect
    /// calibrated on the first 70 % of --train with the same budget, compared on the rest by
    /// a Diebold-Mariano test with a HAC variance, Holm-corrected over the candidates at
    /// --alpha; the held-out error on the test recording is reported beside.
    #[arg(long, requires = "train")]
    pub refit: bool,
    /// Ladder steps at most.
    #[arg(long, default_value_t = 4)]
    pub max_steps: usize,
    /// Write the ladder's final model here.
    #[arg(long, value_name = "FILE.json", requires = "ladder")]
    pub save_model: Option<std::path::PathBuf>,
    /// Shifts of the null distribution per effect.
    #[arg(long, default_value_t = 199, value_parser = clap::value_parser!(u32).range(19..))]
    pub permutations: u32,
    /// Significance level, in (0, 1).
    #[arg(long, default_value_t = 0.01, value_parser = crate::cli::probability)]
    pub alpha: f64,
    /// Smallest held-out fraction of residual variance an effect must explain.
    #[arg(long, default_value_t = 0.05)]
    pub min_score: f64,
    /// Smallest estimated size an effect must have to be flagged, in times its reference
    /// strength (the plant's default; for delay, 12 ms): weaker ones are listed, not flagged.
    #[arg(long, default_value_t = 0.25)]
    pub min_scale: f64,
    /// Seed of the null distributions.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Input format (default: from the extension, else sniffed).
    #[arg(long, value_name = "FORMAT", value_parser = crate::cli::formats())]
    pub input_format: Option<Format>,
    #[command(flatten)]
    pub limits: LimitArgs,
}

fn render_text(rep: &Report, name: &str, ladder: &[LadderStep]) -> String {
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
    let _ = writeln!(s, "\nwhich effect is missing (evidence: held-out variance explained, p against a circular-shift null)");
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
            if let Some(c) = &ef.command {
                let _ = writeln!(s, "       add it: {c}");
            }
        }
    }
    if rep.significant().is_empty() {
        let _ = writeln!(s, "  nothing significant is missing");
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
                st.added
                    .as_deref()
                    .map_or("start".to_string(), |a| format!("+ {a}")),
                st.mean_nrmse,
                st.p_value.map_or(String::new(), |p| format!("p {p:.3}  ")),
                if st.accepted { "" } else { "rejected" }
            );
        }
    }
    s
}

fn render_refit(r: &RefitReport) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\nrefit check (base and base + effect calibrated on {} training rows, judged on the \
         next {}: Diebold-Mariano with a HAC variance, Holm-corrected, alpha {})",
        r.fit_rows, r.validation_rows, r.alpha
    );
    let _ = writeln!(
        s,
        "  {:<14} {:>8} {:>8} {:>9} {:>9}  {:<12} held-out test NRMSE (mean)",
        "effect", "gain", "DM", "p", "p Holm", ""
    );
    let base = r
        .base_test_nrmse
        .map_or(f64::NAN, |v| v.iter().sum::<f64>() / 4.0);
    for c in &r.candidates {
        let t = c
            .test_nrmse
            .map_or(f64::NAN, |v| v.iter().sum::<f64>() / 4.0);
        let _ = writeln!(
            s,
            "  {:<14} {:>7.1}% {:>8.2} {:>9.2e} {:>9.2e}  {:<12} {base:.3e} -> {t:.3e}",
            c.effect,
            100.0 * c.gain,
            c.test.stat,
            c.test.p,
            c.p_holm,
            if c.significant { "SIGNIFICANT" } else { "" },
        );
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
    let png = crate::cmd::plot_is_png(&args.plot)?;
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
        alpha: args.alpha,
        min_score: args.min_score,
        min_scale: args.min_scale,
        seed: args.seed,
        ..Options::default()
    };
    let table = read_series(args.input.as_deref(), args.input_format, &limits)?;
    let train_path = match (&args.train, &model) {
        (Some(p), _) => Some(p.display().to_string()),
        (None, Model::Physics(m)) => m.data.clone(),
        (None, Model::Gp(m)) => m.provenance.get("training_data").cloned(),
    };
    let (rep, steps, final_model) = if args.ladder {
        let train_p = args.train.as_ref().expect("clap requires --train");
        let tname = train_p.display().to_string();
        let train = read_series(Some(train_p), None, &limits)?;
        let (steps, fin, reports) = ladder(
            &model,
            &train,
            &table,
            &opts,
            &tname,
            &mpath,
            args.max_steps,
            |m| {
                if !quiet {
                    eprintln!("{m}");
                }
            },
        )
        .map_err(|e| anyhow!("{name}: {e}"))?;
        let first = reports
            .into_iter()
            .next()
            .ok_or_else(|| anyhow!("{name}: the ladder made no diagnosis"))?;
        (first, steps, Some(fin))
    } else {
        let rep = diagnose(&model, &table, &opts, train_path.as_deref(), &mpath)
            .map_err(|e| anyhow!("{name}: {e}"))?;
        (rep, Vec::new(), None)
    };
    let refit = if args.refit {
        let Model::Physics(pm) = &model else {
            bail!("{mpath}: --refit needs a physics model (pam calibrate)");
        };
        let train_p = args.train.as_ref().expect("clap requires --train");
        let tname = train_p.display().to_string();
        let train = read_series(Some(train_p), None, &limits)?;
        let effects = pm.effects();
        let cands: Vec<&str> = pam::diagnose::candidates()
            .filter(|c| !effects.iter().any(|e| e == c))
            .collect();
        let spin = crate::progress::spinner(quiet, "refitting every candidate");
        let budget = pam::physics::CalibrateOptions {
            horizon: pm.horizon,
            ..Default::default()
        };
        let r = refit_check(pm, &train, Some(&table), &cands, args.alpha, &budget)
            .map_err(|e| anyhow!("{tname}: {e}"))?;
        spin.finish_and_clear();
        Some(r)
    } else {
        None
    };
    let out = match args.format.as_str() {
        "json" => {
            let mut v = serde_json::to_value(&rep)?;
            v["data"] = name.clone().into();
            v["model"] = mpath.clone().into();
            v["ladder"] = serde_json::to_value(&steps)?;
            v["refit"] = serde_json::to_value(&refit)?;
            serde_json::to_string_pretty(&v)? + "\n"
        }
        _ => {
            let mut t = render_text(&rep, &name, &steps);
            if let Some(r) = &refit {
                t += &render_refit(r);
            }
            t
        }
    };
    if let Some(p) = &args.plot {
        let fig = crate::cmd::diagnose_plot::figure(&rep, &steps, &name);
        crate::cmd::write_plot(p, &fig, png)?;
    }
    if let (Some(p), Some(m)) = (&args.save_model, &final_model) {
        write_file(p, m.to_json().as_bytes())
            .with_context(|| format!("{}: cannot write", p.display()))?;
    }
    crate::cmd::write_text(&args.output, &out)
}
