//! `pam tune-bo`: Algorithm 1 of the thesis, controller tuning by Bayesian optimisation on
//! the simulated arm, with a trial log a killed run resumes from.
//!
//! pam tune-bo -o trials.parquet [--preset P | --plant F] [--reference hit|NAME|FILE]
//!             [--joints 0,1,2,3] [--trials 200] [--initial 10] [--bounds F.toml]
//!             [--weights 1,0.01,1] [--gains F.toml] [--seed 0] [--resume] [--gains-out F.toml]

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::{anyhow, bail, Context};

use crate::cli::{command_line, PlantArgs};
use pam::control::{pid, JointGains, Reference};
use pam::data::{
    encode, read_series, read_table, write_file, ColumnData, Format, Limits, Table, N_JOINTS,
};
use pam::report::{Figure, Panel, Series};
use pam::tune::{self, Losses, Spec, Trial, Weights, DEFAULT_BOUNDS, PARAMS};

/// The trial log's format tag and version (Parquet key-value metadata).
const LOG_FORMAT: &str = "pam-trials";
const LOG_VERSION: &str = "1";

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
    /// Reference to track: a name (hit, sine0.05, sine0.1, triangle, triangle-fast) or a
    /// file with t and q_ref_0..q_ref_3.
    #[arg(long, default_value = "hit")]
    pub reference: String,
    /// Seconds tracked per trial (default: the reference's own duration, else 10).
    #[arg(long, allow_negative_numbers = true, value_parser = crate::cli::positive)]
    pub duration: Option<f64>,
    /// Joints to tune, in order.
    #[arg(long, value_delimiter = ',', default_value = "0,1,2,3", value_parser = crate::cli::joint)]
    pub joints: Vec<usize>,
    /// Trials per joint.
    #[arg(long, default_value_t = 200, value_parser = crate::cli::count)]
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

/// The settings a log must share to be resumed, as metadata strings.
fn settings(args: &Args, spec: &Spec) -> BTreeMap<String, String> {
    let f = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:?}"))
            .collect::<Vec<_>>()
            .join(",")
    };
    let mut m = BTreeMap::new();
    m.insert("format".into(), LOG_FORMAT.into());
    m.insert("format_version".into(), LOG_VERSION.into());
    m.insert("plant".into(), spec.plant.to_toml());
    m.insert("reference".into(), args.reference.clone());
    m.insert("duration".into(), format!("{:?}", spec.duration));
    m.insert(
        "joints".into(),
        spec.joints
            .iter()
            .map(|j| j.to_string())
            .collect::<Vec<_>>()
            .join(","),
    );
    m.insert("trials".into(), spec.trials.to_string());
    m.insert("initial".into(), spec.initial.to_string());
    let (lo, hi): (Vec<f64>, Vec<f64>) = spec.bounds.iter().copied().unzip();
    m.insert("bounds_lo".into(), f(&lo));
    m.insert("bounds_hi".into(), f(&hi));
    let w = &spec.weights;
    m.insert("weights".into(), f(&[w.pos, w.vel, w.act]));
    let g: Vec<f64> = spec
        .initial_gains
        .iter()
        .flat_map(|g| g.to_array())
        .collect();
    m.insert("initial_gains".into(), f(&g));
    m.insert("seed".into(), spec.seed.to_string());
    m
}

/// Keys of `settings` that a resumed run must match (all but the trial count, which may grow).
const MATCHED: [&str; 10] = [
    "plant",
    "reference",
    "duration",
    "joints",
    "initial",
    "bounds_lo",
    "bounds_hi",
    "weights",
    "initial_gains",
    "seed",
];

fn log_table(trials: &[Trial], meta: &BTreeMap<String, String>) -> Table {
    let mut t = Table::new();
    let col = |f: &dyn Fn(&Trial) -> f64| trials.iter().map(f).collect::<Vec<f64>>();
    t.set(
        "joint",
        ColumnData::U32(trials.iter().map(|x| x.joint as u32).collect()),
    );
    t.set(
        "iteration",
        ColumnData::U32(trials.iter().map(|x| x.iteration as u32).collect()),
    );
    for (k, name) in PARAMS.iter().enumerate() {
        t.set_f64(name, col(&|x| x.theta[k]));
    }
    t.set_f64("l_pos", col(&|x| x.losses.pos));
    t.set_f64("l_vel", col(&|x| x.losses.vel));
    t.set_f64("l_act", col(&|x| x.losses.act));
    t.set_f64("loss", col(&|x| x.loss));
    t.set_f64("best_loss", tune::best_so_far(trials));
    t.set_f64("rmse", col(&|x| x.losses.rmse()));
    t.set(
        "steps",
        ColumnData::U32(trials.iter().map(|x| x.losses.steps as u32).collect()),
    );
    t.set(
        "seed",
        ColumnData::Str(trials.iter().map(|x| x.seed.to_string()).collect()),
    );
    t.set(
        "unstable",
        ColumnData::Bool(trials.iter().map(|x| x.losses.unstable).collect()),
    );
    t.meta = meta.clone();
    t
}

/// Trials from a log written by `log_table`.
fn read_log(path: &std::path::Path, meta: &BTreeMap<String, String>) -> anyhow::Result<Vec<Trial>> {
    let name = path.display().to_string();
    let t = read_table(Some(path), None)?;
    if t.meta.get("format").map(String::as_str) != Some(LOG_FORMAT) {
        bail!("{name}: not a pam tune-bo trial log");
    }
    if t.meta.get("format_version").map(String::as_str) != Some(LOG_VERSION) {
        bail!(
            "{name}: trial log version {} is not supported (this pam writes {LOG_VERSION})",
            t.meta.get("format_version").map_or("?", String::as_str)
        );
    }
    for k in MATCHED {
        if t.meta.get(k) != meta.get(k) {
            bail!("{name}: made with another `{k}` setting than this run; cannot resume it");
        }
    }
    let num = |c: &str| -> anyhow::Result<Vec<f64>> {
        t.numeric(c)
            .ok_or_else(|| anyhow!("{name}: the trial log lacks column `{c}`"))
    };
    let (joint, it) = (num("joint")?, num("iteration")?);
    let theta: Vec<Vec<f64>> = PARAMS.iter().map(|p| num(p)).collect::<Result<_, _>>()?;
    let (lp, lv, la, loss, steps) = (
        num("l_pos")?,
        num("l_vel")?,
        num("l_act")?,
        num("loss")?,
        num("steps")?,
    );
    let seeds: Vec<u64> = match t.column("seed").map(|c| &c.data) {
        Some(ColumnData::Str(v)) => v
            .iter()
            .map(|s| s.parse::<u64>())
            .collect::<Result<_, _>>()
            .map_err(|_| anyhow!("{name}: column `seed` holds a non-integer"))?,
        _ => bail!("{name}: the trial log lacks column `seed`"),
    };
    let unstable: Vec<bool> = match t.column("unstable").map(|c| &c.data) {
        Some(ColumnData::Bool(v)) => v.clone(),
        _ => bail!("{name}: the trial log lacks column `unstable`"),
    };
    Ok((0..t.nrows())
        .map(|i| Trial {
            joint: joint[i] as usize,
            iteration: it[i] as usize,
            theta: std::array::from_fn(|k| theta[k][i]),
            losses: Losses {
                pos: lp[i],
                vel: lv[i],
                act: la[i],
                steps: steps[i] as usize,
                unstable: unstable[i],
            },
            loss: loss[i],
            seed: seeds[i],
        })
        .collect())
}

fn bounds_from_toml(path: &std::path::Path) -> anyhow::Result<[(f64, f64); 7]> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).with_context(|| format!("{name}: cannot read"))?;
    let table: toml::Table =
        toml::from_str(&text).map_err(|e| anyhow!("{name}: {}", e.message()))?;
    let mut b = DEFAULT_BOUNDS;
    for (k, v) in &table {
        let i = PARAMS.iter().position(|p| p == k).ok_or_else(|| {
            anyhow!(
                "{name}: unknown parameter `{k}` (known: {})",
                PARAMS.join(", ")
            )
        })?;
        let pair: Vec<f64> = v
            .as_array()
            .filter(|a| a.len() == 2)
            .map(|a| {
                a.iter()
                    .filter_map(|e| e.as_float().or_else(|| e.as_integer().map(|i| i as f64)))
                    .collect()
            })
            .filter(|p: &Vec<f64>| p.len() == 2 && p.iter().all(|x| x.is_finite()))
            .ok_or_else(|| anyhow!("{name}: `{k}` must be [lower, upper], two numbers"))?;
        if pair[0] >= pair[1] {
            bail!(
                "{name}: `{k}`: the lower bound {} is not below the upper bound {}",
                pair[0],
                pair[1]
            );
        }
        if k == "p0" && !(pair[0] >= 0.0 && pair[1] <= 1.0) {
            bail!("{name}: `p0` must stay within [0, 1]");
        }
        b[i] = (pair[0], pair[1]);
    }
    Ok(b)
}

fn gains_toml(g: &[JointGains; N_JOINTS]) -> String {
    let mut s = String::from("# theta = [kP, kD, kI, kpos, kvel, kacc, p0] per joint (Eq. 2.20)\n");
    for (j, g) in g.iter().enumerate() {
        let a = g.to_array().map(|x| format!("{x:?}"));
        s += &format!("joint_{j} = [{}]\n", a.join(", "));
    }
    s
}

pub fn run(args: Args, quiet: bool) -> anyhow::Result<()> {
    let out = args.output.display().to_string();
    let reference_file = std::path::Path::new(&args.reference);
    crate::cmd::check_outputs(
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
    let png = crate::cmd::plot_is_png(&args.plot)?;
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
    let reference = match Reference::named(&args.reference) {
        Some(r) => r,
        None => {
            let path = std::path::Path::new(&args.reference);
            if !path.exists() {
                bail!(
                    "--reference {}: no such reference (named: {}) and no such file",
                    args.reference,
                    Reference::NAMES.join(", ")
                );
            }
            let table = read_series(Some(path), None, &Limits::default())?;
            Reference::from_table(&table).map_err(|e| anyhow!("{}: {e}", args.reference))?
        }
    };
    let duration = args.duration.or(reference.duration()).unwrap_or(10.0);
    if !(duration.is_finite() && duration > 0.0 && duration <= 1e4) {
        bail!("--duration must be a number of seconds in (0, 10000], got {duration}");
    }
    let bounds = match &args.bounds {
        Some(p) => bounds_from_toml(p)?,
        None => DEFAULT_BOUNDS,
    };
    let initial_gains = match &args.gains {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("{}: cannot read", path.display()))?;
            pid::gains_from_toml(&text).map_err(|e| anyhow!("{}: {e}", path.display()))?
        }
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
    let mut meta = settings(&args, &spec);
    let logged = if args.resume && args.output.exists() {
        read_log(&args.output, &meta)?
    } else {
        Vec::new()
    };
    meta.insert("command".into(), command_line());
    meta.insert("pam_version".into(), env!("CARGO_PKG_VERSION").into());
    let total = spec.joints.len() * spec.trials;
    let bar = crate::progress::bar(total as u64, quiet, "tune-bo");
    bar.set_position(logged.len().min(total) as u64);
    let (trials, gains) = tune::run(&spec, &logged, |done| {
        let log = log_table(done, &meta);
        let best = log.f64("best_loss").and_then(|b| b.last()).copied();
        bar.set_position(done.len() as u64);
        bar.set_message(format!(
            "tune-bo joint {} best {:.4}",
            done.last().map_or(0, |t| t.joint),
            best.unwrap_or(f64::NAN)
        ));
        let bytes = encode(&log, Format::Parquet).map_err(|e| e.to_string())?;
        write_file(&args.output, &bytes).map_err(|e| format!("cannot write: {e}"))
    })
    .map_err(|e| anyhow!("{out}: {e}"))?;
    bar.finish_and_clear();
    if trials.len() == logged.len() {
        // Nothing new (a resumed, finished run): the log stays as it is.
        if !quiet {
            eprintln!("{out}: all {} trials are already in the log", trials.len());
        }
    }
    if let Some(p) = &args.plot {
        crate::cmd::write_plot(p, &trace_figure(&trials, &spec.joints), png)?;
    }
    if let Some(p) = &args.gains_out {
        write_file(p, gains_toml(&gains).as_bytes())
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
