//! `pam track-vrc`: variance-regularised control of the simulated arm with a GP forward
//! model (thesis 3.2.3, Eq. 3.19).
//!
//! ```text
//! pam track-vrc --model gp.json --reference REF [--preset P | --plant FILE] [--with E,..]
//!               [--q-weights W0,W1,W2,W3] [--no-variance] [--horizon H] [--max-iter N]
//!               [--duration S] [--seed N] [-o FILE] [--format parquet|mcap|csv]
//!               [--plot FIG.svg|FIG.png [--compare LABEL=RUN ...]]
//! ```

use anyhow::{anyhow, bail, Context};

use crate::cmd::args::{reference_names, Offered, OutArgs, PlantArgs};
use crate::cmd::io::command_line;
use pam::control::vrc::{Vrc, VrcOptions};
use pam::control::{Driver, Reference};
use pam::data::N_JOINTS;
use pam::model::dynamics::DynamicsModel;
use pam::plant::{Plant, SimArm};
use pam::report::{Figure, Panel, Series};

/// Track a reference with variance-regularised control (VRC) and a GP forward model.
///
/// At every 10 ms step the 8 desired pressures minimise the expected squared tracking error
/// of the next joint angles under the model of `pam fit-gp` (Eq. 3.19): the squared error
/// of the predicted mean plus the predicted variance, weighted per joint by --q-weights.
/// The variance term keeps the arm near the model's training data; --no-variance drops it
/// (Eq. 3.17 alone), the ablation. Each joint's problem is solved within the muscles'
/// pressure ranges by a bounded quasi-Newton method with the GP's analytic gradients,
/// started from the last step's pressures.
///
/// One step ahead is the thesis's whole horizon, so a command must show in the next angle:
/// on an arm whose valve delay exceeds the 10 ms control period (the realistic preset's 12
/// ms) it cannot, and VRC loses the arm. --horizon H (beyond the thesis) holds the command
/// for H steps and rolls the model out, the pressures following the command by a
/// first-order lag fitted online; it costs more than H times the solve time (a 6-step
/// horizon took 8.6 ms per step at the median here and 12.7 ms at the 99th percentile,
/// against 0.4 and 0.7 ms for one step; the robot's budget is 10 ms). The model's data should come from
/// PID tracking near the reference (`pam record --excite pid:REF`, `--dither` to show what
/// a command does).
///
/// Output: the contract's time series with q_ref_*, and per step the predicted angle at
/// t+1 (q_pred_*), its variance (q_pred_var_*, rad^2) and the solver's iterations
/// (vrc_iterations_*). The tracking error per joint goes to stderr.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Pipeline (PID data near the reference, a GP of it, its ablation, the data's PID, then VRC and the plot):\n  \
    pam record --without delay --excite pid:sine0.1 --duration 120 --seed 1 -o pid.parquet\n  \
    pam filter pid.parquet --suffix _f -o pid-f.parquet\n  \
    pam fit-gp pid-f.parquet --features s4 --select kmeans -n 300 --target-suffix _f --seed 1 -o gp.json\n  \
    pam track-vrc --without delay --model gp.json --reference sine0.1 --no-variance --duration 30 --seed 2 -o ablation.parquet\n  \
    pam record --without delay --excite pid:sine0.1 --duration 30 --seed 2 -o pid30.parquet\n  \
    pam track-vrc --without delay --model gp.json --reference sine0.1 --duration 30 --seed 2 -o vrc.parquet \\\n      \
    --plot fig-3-4.svg --compare PID=pid30.parquet --compare 'without variance=ablation.parquet'\n\n\
    In pam's repository, scripts/fig-3-4.sh runs this over seeds and tabulates it (Fig. 3.4 of the thesis)."
)]
pub struct Args {
    /// GP dynamics model of all four joints (`pam fit-gp`; its inputs must be the arm's
    /// q, dq, p, dp and p_des at any lags).
    #[arg(long, value_name = "FILE")]
    pub model: std::path::PathBuf,
    /// Reference: a name or a file with t and q_ref_0..q_ref_3 (rad).
    #[arg(long, value_name = "REF", value_parser = Offered(reference_names))]
    pub reference: String,
    #[command(flatten)]
    pub plant: PlantArgs,
    /// Diagonal of Q (Eq. 3.16), one weight per joint.
    #[arg(long, value_name = "W0,W1,W2,W3", value_delimiter = ',', num_args = 4, default_values_t = [1.0, 1.0, 1.0, 1.0])]
    pub q_weights: Vec<f64>,
    /// Drop the variance term tr(Q Sigma): minimise Eq. 3.17 alone (the ablation).
    #[arg(long)]
    pub no_variance: bool,
    /// Steps ahead the cost looks. 1 is the thesis's one-step control. With H > 1 the
    /// pressures are held for H steps and the model is rolled out, the muscle pressures
    /// following the command by a first-order lag estimated online; the cost sums Eq.
    /// 3.19 over t+1..t+H (beyond the thesis, its "multi-step" future work).
    #[arg(long, value_name = "H", default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=50))]
    pub horizon: u64,
    /// Solver iterations per joint and control step.
    #[arg(long, value_name = "N", default_value_t = 50, value_parser = crate::cmd::args::count)]
    pub max_iter: usize,
    /// Seconds of control (default: the reference's own length, or 30).
    #[arg(long, value_name = "S", value_parser = crate::cmd::args::positive)]
    pub duration: Option<f64>,
    /// Seed of the plant's noise: same seed, same bytes.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[command(flatten)]
    pub out: OutArgs,
    /// Plot (.svg or .png): per joint the reference, this run and every --compare run, and
    /// their errors against the +-1 deg band (Fig. 3.4), with a table of RMSE and time
    /// within the band.
    #[arg(long, value_name = "FILE")]
    pub plot: Option<std::path::PathBuf>,
    /// Another tracking run to draw beside this one (any table with t, q_0..q_3 and
    /// q_ref_0..q_ref_3: `pam record --excite pid:REF`, another `pam track-vrc`), as
    /// LABEL=FILE; repeatable. Needs --plot.
    #[arg(long, value_name = "LABEL=FILE", requires = "plot")]
    pub compare: Vec<String>,
}

/// A `--compare LABEL=FILE` read and checked: its label and table.
fn read_compare(spec: &str) -> anyhow::Result<(String, pam::data::Table)> {
    let Some((label, file)) = spec
        .split_once('=')
        .filter(|(l, f)| !l.is_empty() && !f.is_empty())
    else {
        bail!("--compare {spec}: expected LABEL=FILE");
    };
    let table = pam::data::read_series(
        Some(std::path::Path::new(file)),
        None,
        &pam::data::Limits::default(),
    )?;
    for j in 0..N_JOINTS {
        for c in [format!("q_{j}"), format!("q_ref_{j}")] {
            if table.f64(&c).is_none() {
                bail!("{file}: no column `{c}`: --compare needs a tracking run (t, q_j, q_ref_j)");
            }
        }
    }
    Ok((label.to_string(), table))
}

/// Largest error drawn in the error panels (deg): larger ones are clipped to it, so that a
/// run that loses the arm does not flatten the others.
const ERROR_CLIP_DEG: f64 = 5.0;

/// Fig. 3.4: per joint, the angles of the reference and of each run, then their errors
/// (clipped at +-[`ERROR_CLIP_DEG`]) against the +-1 deg band; last, a table of RMSE and
/// time within the band per run and joint.
fn tracking_figure(reference: &str, runs: &[(String, &pam::data::Table)]) -> Figure {
    let mut fig = Figure::new(&format!("pam track-vrc: tracking `{reference}` (Fig. 3.4)"));
    fig.panel_height = 190.0;
    let grey = Some("#888888".to_string());
    let col = |t: &pam::data::Table, c: &str| t.f64(c).map(<[f64]>::to_vec).unwrap_or_default();
    for j in 0..N_JOINTS {
        let mut angle = Panel::new(&format!("joint {j}"), "t (s)", "angle (deg)");
        let mut error = Panel::new(
            &format!("joint {j}: error, clipped at +-{ERROR_CLIP_DEG} deg"),
            "t (s)",
            "q - q_ref (deg)",
        );
        let (t0, r0) = (col(runs[0].1, "t"), col(runs[0].1, &format!("q_ref_{j}")));
        let mut r = Series::new(
            "reference",
            t0.clone(),
            r0.iter().map(|v| v.to_degrees()).collect(),
        );
        (r.colour, r.width) = (grey.clone(), Some(4.0));
        angle.series.push(r);
        // Both edges of the band as one series (a NaN leaves the gap), so that every run
        // has the same index, hence colour and dash, in both panels.
        let (a, b) = (
            t0.first().copied().unwrap_or(0.0),
            t0.last().copied().unwrap_or(0.0),
        );
        let mut band = Series::new(
            "+-1 deg",
            vec![a, b, f64::NAN, a, b],
            vec![1.0, 1.0, f64::NAN, -1.0, -1.0],
        );
        band.colour = grey.clone();
        error.series.push(band);
        for (label, t) in runs {
            let (ts, q, qr) = (
                col(t, "t"),
                col(t, &format!("q_{j}")),
                col(t, &format!("q_ref_{j}")),
            );
            angle.series.push(Series::new(
                label,
                ts.clone(),
                q.iter().map(|v| v.to_degrees()).collect(),
            ));
            let e = q
                .iter()
                .zip(&qr)
                .map(|(a, b)| (a - b).to_degrees().clamp(-ERROR_CLIP_DEG, ERROR_CLIP_DEG))
                .collect();
            error.series.push(Series::new(label, ts, e));
        }
        fig.panels.push(angle);
        fig.panels.push(error);
    }
    let mut table = Panel::new("RMSE (deg) and time within +-1 deg, per joint", "", "");
    table.table_header = std::iter::once("run".to_string())
        .chain((0..N_JOINTS).map(|j| format!("joint {j}")))
        .collect();
    for (label, t) in runs {
        let s = pam::control::tracking_summary(t);
        table.table.push(
            std::iter::once(label.clone())
                .chain(
                    s.iter()
                        .map(|s| format!("{:.2} ({:.0} %)", s.rmse_deg, 100.0 * s.within_1deg)),
                )
                .collect(),
        );
    }
    fig.panels.push(table);
    fig
}

pub fn run(args: Args, quiet: bool) -> anyhow::Result<()> {
    let reference_file = Reference::named(&args.reference)
        .is_none()
        .then(|| std::path::Path::new(&args.reference));
    let compare_files: Vec<&std::path::Path> = args
        .compare
        .iter()
        .filter_map(|c| c.split_once('=').map(|(_, f)| std::path::Path::new(f)))
        .collect();
    let inputs: Vec<Option<&std::path::Path>> = [
        Some(args.model.as_path()),
        reference_file,
        args.plant.plant.as_deref(),
    ]
    .into_iter()
    .chain(compare_files.iter().map(|f| Some(*f)))
    .collect();
    crate::cmd::io::check_outputs(&inputs, &[args.out.output.as_deref(), args.plot.as_deref()])?;
    args.out.output_format()?;
    let png = crate::cmd::io::plot_is_png(&args.plot)?;
    let compared = args
        .compare
        .iter()
        .map(|c| read_compare(c))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let mpath = args.model.display().to_string();
    let text =
        std::fs::read_to_string(&args.model).with_context(|| format!("{mpath}: cannot read"))?;
    let model = DynamicsModel::from_json(&text).map_err(|e| anyhow!("{mpath}: {e}"))?;
    let reference = Reference::resolve(&args.reference)
        .map_err(|e| anyhow!("--reference {}: {e}", args.reference))?;
    let cfg = args.plant.load()?;
    let mut plant = SimArm::new(&cfg, args.seed);
    let dt = plant.control_period();
    let duration = args.duration.or(reference.duration()).unwrap_or(30.0);
    if duration > 1e5 {
        bail!("--duration must be at most 100000 s, got {duration}");
    }
    let steps = (duration / dt).round().max(1.0) as usize;
    let limits = &cfg.arm["joint_limit"];
    let limit_deg: [f64; N_JOINTS] = std::array::from_fn(|j| limits[j.min(limits.len() - 1)]);
    if let Some((j, t, q)) = reference.first_beyond(&limit_deg, steps, dt) {
        bail!(
            "--reference {}: joint {j} is asked for {q:.1} deg at t = {t:.2} s, beyond the arm's range of +-{} deg",
            args.reference,
            limit_deg[j]
        );
    }
    if let Some((step, end)) = reference.sampling() {
        // One-step control aims at the reference one period ahead: a table must give it at
        // least that finely and for the whole run (past its end it would be held).
        if step > dt * (1.0 + 1e-6) {
            bail!(
                "--reference {}: samples up to {:.1} ms apart, coarser than the {:.0} ms control period (resample it at {:.0} ms or finer)",
                args.reference,
                1e3 * step,
                1e3 * dt,
                1e3 * dt
            );
        }
        if duration > end + 0.5 * dt {
            bail!(
                "--reference {}: ends at t = {end:.2} s, before the {duration:.2} s of control asked for (--duration)",
                args.reference
            );
        }
    }
    let q_weights: [f64; N_JOINTS] = std::array::from_fn(|j| args.q_weights[j]);
    let opts = VrcOptions {
        q_weights,
        variance: !args.no_variance,
        max_iter: args.max_iter,
        horizon: args.horizon as usize,
    };
    let vrc =
        Vrc::new(model, plant.pressure_range(), dt, opts).map_err(|e| anyhow!("{mpath}: {e}"))?;
    let mut driver = Driver::Vrc {
        vrc: Box::new(vrc),
        reference,
    };

    let bar = crate::progress::bar(steps as u64, quiet, "track-vrc");
    let mut table = pam::control::run_with(&mut plant, &mut driver, steps, |k, rms| {
        if let Some(e) = rms {
            bar.set_message(format!("track-vrc, tracking error {e:.2} deg rms"));
        }
        bar.set_position(k as u64)
    });
    bar.finish_and_clear();

    crate::cmd::io::stamp_plant_run(&mut table, &cfg, dt, args.seed);
    table.meta.insert(
        "controller".into(),
        if args.no_variance {
            "vrc-no-variance"
        } else {
            "vrc"
        }
        .into(),
    );
    table.meta.insert("model".into(), mpath.clone());
    table
        .meta
        .insert("reference".into(), args.reference.clone());
    table.push_provenance(&command_line());
    args.out.write(&table)?;
    if let Some(p) = &args.plot {
        let label = if args.no_variance {
            "VRC without variance"
        } else {
            "VRC"
        };
        let runs: Vec<(String, &pam::data::Table)> = std::iter::once((label.to_string(), &table))
            .chain(compared.iter().map(|(l, t)| (l.clone(), t)))
            .collect();
        crate::cmd::io::write_plot(p, &tracking_figure(&args.reference, &runs), png)?;
    }
    if !quiet {
        let summary = pam::control::tracking_summary(&table);
        eprintln!(
            "pam: {} steps of VRC{} on `{}` written to {}",
            table.nrows(),
            if args.no_variance {
                " without the variance term"
            } else {
                ""
            },
            args.reference,
            args.out.name()
        );
        for (j, s) in summary.iter().enumerate() {
            eprintln!(
                "  joint {j}: RMSE {:.3} deg, within +-1 deg {:.1} % of the time, mean predicted sd {:.3} deg",
                s.rmse_deg,
                100.0 * s.within_1deg,
                s.mean_pred_sd_deg
            );
        }
    }
    Ok(())
}
