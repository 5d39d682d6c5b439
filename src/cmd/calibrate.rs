//! `pam calibrate`: fit the free parameters of a physics model (the plant's own equations
//! with a chosen set of effects) to a recording.
//!
//! ```text
//! pam calibrate DATA (--preset P | --plant FILE | --model M) [--with E,..] [--without E,..]
//!               [--free P,..] [--fix P,..] [--horizon 25] [--cutoff 10] [--max-iter 40]
//!               [--no-robust] [--one-stage] [--prior-std 0.5 | --no-prior]
//!               [--format text|json] -o model.json
//! ```

use std::fmt::Write as _;

use anyhow::{anyhow, Context};

use crate::cmd::args::{LimitArgs, PlantArgs, ReportFormat, TableFormat};
use crate::cmd::io::{check_outputs, command_line, fmt4, input_name};
use pam::data::read_series;
use pam::model::physics::{
    calibrate_from_starts, calibrate_starts, choose_free, default_free, free_with,
    CalibrateOptions, FreeParam, PhysicsModel, Prepared,
};

/// Calibrate a physics model to measured data.
///
/// The model is the simulated arm's own physics with the effects you choose (a preset or
/// plant file with --with/--without, or a previous model file with --model, e.g. to add one
/// effect). By default it learns what a lab cannot read off a datasheet: the inertia, lever
/// arm and rest contraction of every joint and muscle, each muscle's pressure-lag time
/// constant and the valve's flow limit, the force law's epsilon and rubber stiffness,
/// force-velocity's v_max, viscous damping and gravity per joint, and the parameters of every
/// extra effect switched on (see `pam plant` for each effect's list, --free to choose); and,
/// once those have converged, the force law's refinements: the tension threshold below which
/// a muscle does not pull, and the braid angle.
///
/// The fit is robust Levenberg-Marquardt on the prediction error, in three stages: the
/// pneumatic parameters (delay, pressure_lag, crosstalk, air) on the pressure error, from `p`
/// against `p_des` (and, with air, the predicted motion); the mechanical ones on the angle
/// error with the measured pressures driving the arm; then all of them on the angle error.
/// Refinements (mckibben.threshold, mckibben.braid_angle) are held through these and join in
/// a fourth stage from the third's optimum, so a model with them never fits worse than one
/// without. The first two stages run from --starts starting points (the given values and
/// draws around them within ±30 %); the start that then predicts the recording best runs
/// the last ones, and so does the given start, for one start can stop in a minimum far from
/// the best; the better end is kept. Effects that --with adds to a --model are fitted from
/// their default strengths and from a fifth of them (near the model without them, which
/// they nest), each both staged and, as `pam diagnose` refits a candidate, in one stage
/// from the model's own values, and the fit of the lowest cost is kept: a strength
/// far from the robot's cannot strand the fit where it starts, and the stages cannot end
/// in a worse minimum than the refit whose gain the diagnosis reported (EFFECT=S starts
/// from S alone).
/// The model is anchored to the measured state (filtered angles and velocities, measured
/// pressures) every --horizon rows and steps with the recorded commands; --horizon 1 fits the
/// one-step error. Every free parameter has a weak Gaussian prior around its starting value
/// (standard deviation --prior-std of the value, weighted as one average residual), which
/// settles only what the data leave undetermined.
/// Each parameter is reported with one standard deviation (Gauss-Newton covariance with the
/// prior, inflated for autocorrelated residuals) and the model file records the fit reached
/// (NRMSE one-step and at the horizon).
///
/// Works on any recording in the time-series contract, not only the simulator's: the model
/// steps once per row, at the recording's own rate (any uniform rate from 20 to 1000 Hz;
/// steps may jitter by 10 % of the median period, a step above 1.5 periods starts a new
/// segment, and anything else is refused as non-uniform sampling).
#[derive(Debug, clap::Args)]
#[command(after_help = "Examples:
  pam record --preset ideal --with hysteresis --excite random --duration 40 --seed 1 -o train.parquet
  pam calibrate train.parquet --preset ideal -o model.json
  pam diagnose test.parquet --model model.json          # names the missing effect
  pam calibrate train.parquet --model model.json --with hysteresis -o model+hysteresis.json")]
pub struct Args {
    /// Recording to calibrate on; `-` or omitted reads stdin.
    pub input: Option<std::path::PathBuf>,
    #[command(flatten)]
    pub plant: PlantArgs,
    /// Start from this physics model file (its effects and calibrated values); --with adds
    /// effects to it.
    #[arg(long, conflicts_with_all = ["plant", "preset"])]
    pub model: Option<std::path::PathBuf>,
    /// Free parameters instead of the defaults: EFFECT.PARAM, EFFECT.PARAM[i], EFFECT.scale or
    /// arm.PARAM[i] (a per-joint parameter without index frees all of its elements).
    #[arg(long, value_delimiter = ',', value_name = "P,..")]
    pub free: Vec<String>,
    /// Parameters to hold at their values (removed from the free set).
    #[arg(long, value_delimiter = ',', value_name = "P,..")]
    pub fix: Vec<String>,
    /// Rows between re-anchoring to the measurement (1 = one-step error).
    #[arg(long, default_value_t = 25, value_parser = clap::value_parser!(u32).range(1..))]
    pub horizon: u32,
    /// Low-pass cut-off (Hz) of the angles the anchoring velocities come from.
    #[arg(long, default_value_t = 10.0, value_parser = crate::cmd::args::positive)]
    pub cutoff: f64,
    /// Levenberg-Marquardt iterations at most, per stage (half of them in the pneumatic and
    /// mechanical stages). A stage also ends when its cost fell by less than 0.1 % over five
    /// iterations.
    #[arg(long, default_value_t = 40, value_parser = crate::cmd::args::count)]
    pub max_iter: usize,
    /// Starting points: the given values, and each further one with every free parameter
    /// (but the refinements) times its own factor in [0.7, 1.3], drawn with --seed. Every
    /// start runs the pneumatic and mechanical stages; the one that then predicts the
    /// recording best at the horizon runs the last stages, as does the given start, and the
    /// better end is kept, so more starts never fit worse than one (with --one-stage, every
    /// start is fitted whole and the best end kept). The model file lists every start
    /// (`fit.starts`). A fit can stop in a minimum far from the best (an inertia at its
    /// bound, force-velocity doing the damping's work); 1 fits once. The starts run side by
    /// side (as many at once as there are cores, at least three), each fitting as it would
    /// alone, so they fill the cores one fit leaves idle.
    #[arg(long, default_value_t = pam::model::physics::DEFAULT_STARTS as u32, value_parser = clap::value_parser!(u32).range(1..=64))]
    pub starts: u32,
    /// Seed of the further starts' draw.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Plain least squares instead of Huber-weighted.
    #[arg(long)]
    pub no_robust: bool,
    /// Fit every free parameter at once on the angle error, without the pneumatic and
    /// mechanical stages.
    #[arg(long)]
    pub one_stage: bool,
    /// The prior's standard deviation, relative to each parameter's starting value.
    #[arg(long, value_name = "F", default_value_t = pam::model::physics::PRIOR_STD, value_parser = crate::cmd::args::positive)]
    pub prior_std: f64,
    /// No prior: plain (robust) least squares.
    #[arg(long, conflicts_with = "prior_std")]
    pub no_prior: bool,
    /// Report on stderr as text (default) or json on stdout.
    #[arg(long, value_enum, default_value_t = ReportFormat::Text)]
    pub format: ReportFormat,
    /// Model file to write (JSON); `-` or omitted writes stdout.
    #[arg(short, long)]
    pub output: Option<std::path::PathBuf>,
    /// Input format (default: from the extension, else sniffed).
    #[arg(long, value_enum)]
    pub input_format: Option<TableFormat>,
    #[command(flatten)]
    pub limits: LimitArgs,
}

/// The parameter table of a calibrated model.
pub fn parameter_table(free: &[FreeParam]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "{:<28} {:>12} {:>12}  unit", "parameter", "value", "std");
    for f in free {
        let _ = writeln!(
            s,
            "{:<28} {:>12.5} {:>12}  {}",
            f.name(),
            f.value,
            f.std.map_or("-".into(), |v| format!("{v:.2e}")),
            f.unit
        );
    }
    s
}

pub fn run(args: Args, quiet: bool) -> anyhow::Result<()> {
    let name = input_name(&args.input);
    check_outputs(
        &[args.input.as_deref(), args.model.as_deref()],
        &[args.output.as_deref()],
    )?;
    let horizon = args.horizon as usize;
    let (mut cfg, mut free, cutoff) = match &args.model {
        Some(path) => {
            let p = path.display().to_string();
            let text =
                std::fs::read_to_string(path).with_context(|| format!("{p}: cannot read"))?;
            let m = PhysicsModel::from_json(&text).map_err(|e| anyhow!("{p}: {e}"))?;
            let cfg = m.config().map_err(|e| anyhow!("{p}: {e}"))?;
            (cfg, m.free, m.cutoff_hz)
        }
        None => {
            let cfg = args.plant.load()?;
            let free = default_free(&pam::model::physics::model_config(&cfg));
            (cfg, free, args.cutoff)
        }
    };
    if args.model.is_some() {
        for item in &args.plant.with {
            let e = crate::cmd::args::switch_on(&mut cfg, item)?;
            free = free_with(&cfg, &free, e);
        }
        for e in &args.plant.without {
            cfg.set_enabled(e, false).context("--without")?;
            free.retain(|f| &f.effect != e);
        }
    }
    let cfg = pam::model::physics::model_config(&cfg);
    let mut free = choose_free(&cfg, free, &args.free, &args.fix).map_err(|e| anyhow!(e))?;
    let table = read_series(
        args.input.as_deref(),
        args.input_format.map(Into::into),
        &args.limits.limits(),
    )?;
    let data = Prepared::from_table(&table, cutoff).map_err(|e| anyhow!("{name}: {e}"))?;
    // Effects added to a calibrated model are fitted from their default strengths and from
    // weak ones, the better end kept (as `pam diagnose` refits a candidate). A strength given
    // as EFFECT=S is the user's start.
    let added: Vec<&str> = if args.model.is_some() {
        args.plant
            .with
            .iter()
            .filter(|w| !w.contains('='))
            .map(String::as_str)
            .collect()
    } else {
        Vec::new()
    };
    // One start when nothing is added (or nothing with a strength).
    let effect_starts = pam::model::physics::effect_starts(&cfg, &added);
    let n_effect = effect_starts.len();
    // Added to a calibrated model, each effect start is fitted twice: staged with drawn
    // starts, and as `pam diagnose` refits a candidate, in one stage from the model's own
    // values. The stages and draws are for a model far from the data; from a calibrated one
    // they can end in a worse minimum than the refit whose gain the diagnosis reported.
    let whole_too = args.model.is_some() && !added.is_empty() && !args.one_stage;
    let runs: Vec<_> = if whole_too {
        effect_starts
            .iter()
            .chain(&effect_starts)
            .cloned()
            .collect()
    } else {
        effect_starts
    };
    // Run k: the effect start k % n_effect, staged while k < n_effect.
    let label = |k: usize| {
        let strength = match (n_effect, k % n_effect) {
            (1, _) => None,
            (_, 0) => Some("at default strength"),
            _ => Some("weak"),
        };
        let stages = whole_too.then_some(if k < n_effect {
            "staged"
        } else {
            "in one stage"
        });
        [strength, stages]
            .into_iter()
            .flatten()
            .collect::<Vec<_>>()
            .join(", ")
    };
    let opts = CalibrateOptions {
        horizon,
        max_iter: args.max_iter,
        robust: !args.no_robust,
        prior: (!args.no_prior).then_some(args.prior_std),
    };
    let bar = crate::progress::spinner(quiet, "calibrating");
    let starts = args.starts as usize;
    let which = std::sync::atomic::AtomicUsize::new(0);
    let show = |k: usize, it: usize, cost: f64| {
        let mut m = String::from("calibrating: ");
        if runs.len() > 1 {
            let w = which.load(std::sync::atomic::Ordering::Relaxed);
            m += &format!("effects {}, ", label(w));
        }
        if starts > 1 {
            m += &format!("start {}/{starts}, ", k + 1);
        }
        m += &format!("iteration {it}, cost {cost:.4e}");
        bar.set_message(m);
    };
    let (fitted, report, kept) = calibrate_from_starts(&runs, &mut free, |c, f| {
        let w = which.load(std::sync::atomic::Ordering::Relaxed);
        let r = if w < n_effect {
            calibrate_starts(c, &data, f, &opts, starts, args.seed, !args.one_stage, show)
        } else {
            calibrate_starts(c, &data, f, &opts, 1, args.seed, false, show)
        };
        which.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        r
    })
    .map_err(|e| anyhow!("{name}: {e}"))?;
    bar.finish_and_clear();
    let mut model = PhysicsModel::new(&fitted, free, cutoff, horizon);
    model.fit = Some(report.clone());
    model.data = args.input.as_ref().map(|p| p.display().to_string());
    model.provenance.insert("command".into(), command_line());
    model
        .provenance
        .insert("pam_version".into(), env!("CARGO_PKG_VERSION").into());
    let json = model.to_json();
    crate::cmd::io::write_text(&args.output, &json)?;
    if args.format == ReportFormat::Json
        && args.output.as_ref().is_some_and(|p| p.as_os_str() != "-")
    {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else if !quiet {
        let mut s = format!(
            "calibrated {} parameters on {name} ({} rows, effects: {}) in {} iterations, {} simulations\n",
            model.free.len(),
            report.rows,
            model.effects().join(", "),
            report.iterations,
            report.simulations
        );
        s += &parameter_table(&model.free);
        let _ = writeln!(
            s,
            "NRMSE one-step {}\nNRMSE {}-step {}",
            fmt4(&report.nrmse_one_step),
            report.horizon,
            fmt4(&report.nrmse_horizon)
        );
        if !report.starts.is_empty() {
            let mean = |v: &[f64; 4]| format!("{:.4e}", v.iter().sum::<f64>() / 4.0);
            let staged = !args.one_stage;
            let ends: Vec<String> = report
                .starts
                .iter()
                .map(|e| {
                    let mut t = format!("{}: ", e.start + 1);
                    match (e.screen, e.nrmse_horizon) {
                        (Some(a), Some(b)) => t += &format!("{} -> {}", mean(&a), mean(&b)),
                        (Some(a), None) | (None, Some(a)) => t += &mean(&a),
                        (None, None) => {}
                    }
                    if let Some(err) = &e.error {
                        t += &format!(" failed ({err})");
                    }
                    if e.chosen {
                        t += " (kept)";
                    }
                    t
                })
                .collect();
            let _ = writeln!(
                s,
                "starts (mean {}-step NRMSE{}): {}",
                report.horizon,
                if staged {
                    " after the pneumatic and mechanical stages -> at the end"
                } else {
                    ""
                },
                ends.join(", ")
            );
        }
        if runs.len() > 1 {
            let cost =
                |k: usize| kept.costs[k].map_or("failed".to_string(), |c| format!("cost {c:.4e}"));
            let mut line = added.join(", ");
            if n_effect > 1 {
                let _ = write!(
                    line,
                    " started at default strength ({}) and at {} of it ({})",
                    cost(0),
                    pam::model::physics::WEAK_START,
                    cost(1),
                );
            } else {
                let _ = write!(line, " fitted ({})", cost(0));
            }
            if whole_too {
                let _ = write!(
                    line,
                    ", staged; in one stage from the model, as the diagnosis refits it ({})",
                    (n_effect..runs.len())
                        .map(cost)
                        .collect::<Vec<_>>()
                        .join(", ")
                );
            }
            let _ = writeln!(s, "{line}: kept {}", label(kept.kept));
        }
        eprint!("{s}");
    }
    Ok(())
}
