//! `pam tune-bo`: Algorithm 1 of the thesis, controller tuning by Bayesian optimisation on
//! the simulated arm, with a trial log a killed run resumes from.
//!
//! pam tune-bo -o trials.parquet [--preset P | --plant F] [--reference hit|NAME|FILE]
//!             [--joints 0,1,2,3] [--trials 200] [--initial 10] [--bounds F.toml]
//!             [--weights 1,0.01,1] [--gains F.toml] [--seed 0] [--resume] [--gains-out F.toml]

use std::path::PathBuf;

use anyhow::{anyhow, bail, Context};

use crate::cmd::args::PlantArgs;
use crate::cmd::io::command_line;
use pam::control::{pid, Reference, ReferenceError};
use pam::data::{encode, read_table, write_file, FileError, Format, N_JOINTS};
use pam::report::{Figure, Panel, Series};
use pam::tune::{self, Spec, Trial, TuneError, Weights, DEFAULT_BOUNDS};

/// Tune the PID + feedforward + co-contraction gains of each joint by Bayesian optimisation
/// (thesis Algorithm 1).
///
/// For each joint in turn, BO (Matérn-5/2 GP surrogate, expected improvement) chooses the
/// seven parameters theta = [kP, kD, kI, kpos, kvel, kacc, p0] (Eq. 2.20) within --bounds;
/// joints not yet tuned keep --gains (default: hand-tuned), tuned ones their best gains. Each
/// trial tracks the reference on a fresh simulated arm and scores the tuned joint's position,
/// velocity and action losses (Eqs. 2.15-2.17), combined with --weights (Eq. 2.18). The trial
/// log (Parquet, one row per trial: joint, iteration, parameters, the three losses, the
/// weighted loss, the best so far, the RMSE, the plant seed, whether the motion went
/// unstable) is rewritten after every trial; --resume continues a killed run from it exactly
/// as the uninterrupted run would have gone. The bounds file is TOML, one `NAME = [lo, hi]`
/// per parameter to change (kp, kd, ki, kpos, kvel, kacc, p0).
#[derive(Debug, clap::Args)]
#[command(after_help = "Examples:
  pam tune-bo --trials 200 -o trials.parquet --gains-out tuned.toml
  pam tune-bo --trials 200 -o trials.parquet --resume      # after an interruption
  pam record --excite pid:hit --gains tuned.toml -o tuned-hit.parquet")]
pub struct Args {
    /// The trial log to write (Parquet).
    #[arg(short, long)]
    pub output: PathBuf,
    #[command(flatten)]
    pub plant: PlantArgs,
    /// Reference to track: a name (the possible values) or a file with t and
    /// q_ref_0..q_ref_3.
    #[arg(long, default_value = "hit", value_parser = crate::cmd::args::Offered(crate::cmd::args::reference_names))]
    pub reference: String,
    /// Seconds tracked per trial (default: the reference's own duration, else 10).
    #[arg(long, allow_negative_numbers = true, value_parser = crate::cmd::args::positive)]
    pub duration: Option<f64>,
    /// Joints to tune, in order.
    #[arg(long, value_delimiter = ',', default_value = "0,1,2,3", value_parser = crate::cmd::args::joint)]
    pub joints: Vec<usize>,
    /// Trials per joint.
    #[arg(long, default_value_t = 200, value_parser = crate::cmd::args::count)]
    pub trials: usize,
    /// Random trials before BO takes over, per joint.
    #[arg(long, default_value_t = 10)]
    pub initial: usize,
    /// Parameter bounds (TOML: kp = [0.0, 4.0], ...; unnamed ones keep their defaults).
    #[arg(long, value_name = "FILE")]
    pub bounds: Option<PathBuf>,
    /// Weights of the position, velocity and action losses (Eq. 2.18).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "1,0.01,1",
        value_name = "POS,VEL,ACT"
    )]
    pub weights: Vec<f64>,
    /// Gains of the joints not yet tuned (TOML as for pam record --gains; default:
    /// hand-tuned).
    #[arg(long, value_name = "FILE")]
    pub gains: Option<PathBuf>,
    /// Seed of the optimisers and of the plant's sensor noise.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Continue from the trials already in --output (made with the same settings).
    #[arg(long)]
    pub resume: bool,
    /// Write the tuned gains here (TOML for pam record --gains).
    #[arg(long, value_name = "FILE")]
    pub gains_out: Option<PathBuf>,
    /// Plot the best loss so far against the trial, per joint (Fig. 2.12); SVG, or PNG for
    /// a .png name.
    #[arg(long, value_name = "FILE.svg|FILE.png")]
    pub plot: Option<PathBuf>,
}

/// Fig. 2.12: the best weighted loss so far against the trial, one line per joint.
fn trace_figure(trials: &[Trial], joints: &[usize]) -> Figure {
    let mut fig = Figure::new("pam tune-bo: best loss so far (Fig. 2.12)");
    let mut p = Panel::new(
        "best weighted loss so far, per joint",
        "trial",
        "loss (Eq. 2.18)",
    );
    p.log_y = true;
    let best = tune::best_so_far(trials);
    for &j in joints {
        let rows: Vec<usize> = (0..trials.len())
            .filter(|&i| trials[i].joint == j)
            .collect();
        let x = rows
            .iter()
            .map(|&i| trials[i].iteration as f64 + 1.0)
            .collect();
        let y = rows.iter().map(|&i| best[i]).collect();
        p.series.push(Series::new(&format!("joint {j}"), x, y));
    }
    fig.panels.push(p);
    fig
}

pub fn run(args: Args, quiet: bool) -> anyhow::Result<()> {
    let out = args.output.display().to_string();
    let reference_file = std::path::Path::new(&args.reference);
    crate::cmd::io::check_outputs(
        &[
            Reference::named(&args.reference)
                .is_none()
                .then_some(reference_file),
            args.bounds.as_deref(),
            args.gains.as_deref(),
        ],
        &[
            Some(args.output.as_path()),
            args.plot.as_deref(),
            args.gains_out.as_deref(),
        ],
    )?;
    let png = crate::cmd::io::plot_is_png(&args.plot)?;
    if args.output.extension().and_then(|e| e.to_str()) != Some("parquet") {
        bail!("{out}: the trial log is Parquet: give it a .parquet name");
    }
    if let Some(j) = args.joints.iter().find(|&&j| j >= N_JOINTS) {
        bail!("--joints: no joint {j} (0 to {})", N_JOINTS - 1);
    }
    if (1..args.joints.len()).any(|i| args.joints[..i].contains(&args.joints[i])) {
        bail!("--joints: each joint once");
    }
    if args.joints.is_empty() || args.trials == 0 {
        bail!("--joints and --trials must name at least one joint and one trial");
    }
    let w = match args.weights.as_slice() {
        [p, v, a] if [p, v, a].iter().all(|x| x.is_finite() && **x >= 0.0) => Weights {
            pos: *p,
            vel: *v,
            act: *a,
        },
        _ => bail!("--weights: three non-negative numbers POS,VEL,ACT"),
    };
    let plant = args.plant.load()?;
    let reference = Reference::resolve(&args.reference).map_err(|e| match e {
        ReferenceError::Unknown(_) => anyhow!("--reference {}: {e}", args.reference),
        e => anyhow!(e),
    })?;
    let duration = args.duration.or(reference.duration()).unwrap_or(10.0);
    if !(duration.is_finite() && duration > 0.0 && duration <= 1e4) {
        bail!("--duration must be a number of seconds in (0, 10000], got {duration}");
    }
    let bounds = match &args.bounds {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("{}: cannot read", p.display()))?;
            tune::bounds::parse(&text).map_err(|e| anyhow!("{}: {e}", p.display()))?
        }
        None => DEFAULT_BOUNDS,
    };
    let initial_gains = match &args.gains {
        Some(path) => pid::read_gains(path)?,
        None => pid::hand_tuned(),
    };
    let spec = Spec {
        plant,
        reference,
        duration,
        joints: args.joints.clone(),
        trials: args.trials,
        initial: args.initial.max(1),
        bounds,
        weights: w,
        initial_gains,
        seed: args.seed,
    };
    let mut meta = tune::log::settings(&spec, &args.reference);
    let logged = if args.resume && args.output.exists() {
        let t = read_table(Some(&args.output), None)?;
        tune::log::from_table(&t, &meta).map_err(|e| anyhow!("{out}: {e}"))?
    } else {
        Vec::new()
    };
    meta.insert("command".into(), command_line());
    meta.insert("pam_version".into(), env!("CARGO_PKG_VERSION").into());
    let total = spec.joints.len() * spec.trials;
    let bar = crate::progress::bar(total as u64, quiet, "tune-bo");
    bar.set_position(logged.len().min(total) as u64);
    let (trials, gains) = tune::run(&spec, &logged, |done| {
        let log = tune::log::to_table(done, &meta);
        let best = log.f64("best_loss").and_then(|b| b.last()).copied();
        bar.set_position(done.len() as u64);
        bar.set_message(format!(
            "tune-bo joint {} best {:.4}",
            done.last().map_or(0, |t| t.joint),
            best.unwrap_or(f64::NAN)
        ));
        let file = || out.clone();
        let bytes = encode(&log, Format::Parquet).map_err(|error| FileError::Encode {
            file: file(),
            error,
        })?;
        write_file(&args.output, &bytes).map_err(|source| FileError::Write {
            file: file(),
            source,
        })
    })
    .map_err(|e| match e {
        TuneError::Log(e) => anyhow!(e),
        e => anyhow!("{out}: {e}"),
    })?;
    bar.finish_and_clear();
    if trials.len() == logged.len() {
        // Nothing new (a resumed, finished run): the log stays as it is.
        if !quiet {
            eprintln!("{out}: all {} trials are already in the log", trials.len());
        }
    }
    if let Some(p) = &args.plot {
        crate::cmd::io::write_plot(p, &trace_figure(&trials, &spec.joints), png)?;
    }
    if let Some(p) = &args.gains_out {
        write_file(p, pid::gains_to_toml(&gains).as_bytes())
            .with_context(|| format!("{}: cannot write", p.display()))?;
    }
    if !quiet {
        // Table 2.2: every joint tracked at once, with the hand-tuned (or --gains) and the
        // tuned gains, on the same plant and sensor noise.
        let seed = tune::trial_seed(spec.seed, N_JOINTS, 0);
        let before = tune::track_all(
            &spec.plant,
            &spec.initial_gains,
            &spec.reference,
            duration,
            seed,
        );
        let after = tune::track_all(&spec.plant, &gains, &spec.reference, duration, seed);
        eprintln!(
            "tracking RMSE (deg) of {} on all joints at once:",
            args.reference
        );
        eprintln!("  joint  initial gains  tuned gains");
        for j in 0..N_JOINTS {
            eprintln!(
                "  {j:>5}  {:>13.3}  {:>11.3}",
                before[j].rmse().to_degrees(),
                after[j].rmse().to_degrees()
            );
        }
        for &j in &spec.joints {
            let best = trials
                .iter()
                .filter(|t| t.joint == j)
                .min_by(|a, b| a.loss.total_cmp(&b.loss))
                .expect("trials");
            eprintln!(
                "joint {j}: best loss {:.4} (RMSE {:.2} deg) at trial {}; theta {:?}",
                best.loss,
                best.losses.rmse().to_degrees(),
                best.iteration,
                best.theta
            );
        }
    }
    Ok(())
}
