//! `pam track-vrc`: variance-regularised control of the simulated arm with a GP forward
//! model (thesis 3.2.3, Eq. 3.19).
//!
//! ```text
//! pam track-vrc --model gp.json --reference REF [--preset P | --plant FILE] [--with E,..]
//!               [--q-weights W0,W1,W2,W3] [--no-variance] [--max-iter N]
//!               [--duration S] [--seed N] [-o FILE] [--format parquet|mcap|csv]
//! ```

use anyhow::{anyhow, bail, Context};

use crate::cmd::args::{reference_names, Offered, OutArgs, PlantArgs};
use crate::cmd::io::command_line;
use pam::control::vrc::{Vrc, VrcOptions};
use pam::control::{Driver, Reference};
use pam::data::N_JOINTS;
use pam::model::dynamics::DynamicsModel;
use pam::plant::{Plant, SimArm};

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
/// One step ahead is the whole horizon, so a command must show in the next angle: on an arm
/// whose valve delay exceeds the 10 ms control period (the realistic preset's 12 ms) it
/// cannot, and VRC loses the arm. The model's data should come from PID tracking near the
/// reference (`pam record --excite pid:REF`, `--dither` to show what a command does).
///
/// Output: the contract's time series with q_ref_*, and per step the predicted angle at
/// t+1 (q_pred_*), its variance (q_pred_var_*, rad^2) and the solver's iterations
/// (vrc_iterations_*). The tracking error per joint goes to stderr.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Pipeline (PID data near the reference, a GP of it, then VRC and its ablation):\n  \
    pam record --without delay --excite pid:sine0.1 --duration 120 --seed 1 -o pid.parquet\n  \
    pam filter pid.parquet --suffix _f -o pid-f.parquet\n  \
    pam fit-gp pid-f.parquet --features s4 --select kmeans -n 300 --target-suffix _f --seed 1 -o gp.json\n  \
    pam track-vrc --without delay --model gp.json --reference sine0.1 --duration 30 --seed 2 -o vrc.parquet\n  \
    pam track-vrc --without delay --model gp.json --reference sine0.1 --no-variance --duration 30 --seed 2 -o ablation.parquet"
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
}

pub fn run(args: Args, quiet: bool) -> anyhow::Result<()> {
    let reference_file = Reference::named(&args.reference)
        .is_none()
        .then(|| std::path::Path::new(&args.reference));
    crate::cmd::io::check_outputs(
        &[
            Some(args.model.as_path()),
            reference_file,
            args.plant.plant.as_deref(),
        ],
        &[args.out.output.as_deref()],
    )?;
    args.out.output_format()?;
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
    let q_weights: [f64; N_JOINTS] = std::array::from_fn(|j| args.q_weights[j]);
    let opts = VrcOptions {
        q_weights,
        variance: !args.no_variance,
        max_iter: args.max_iter,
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
