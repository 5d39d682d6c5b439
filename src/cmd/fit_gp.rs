//! `pam fit-gp`: fit one exact GP per joint that predicts the next change of the joint
//! angle from a state composition, and write the model file.
//!
//! ```text
//! pam fit-gp [INPUT] [--features s4] [--kernel se|matern52] [--select kmeans] [-n 100]
//!            [--restarts 2] [--seed 0] [--target-suffix _f] [--joints 0,1,2,3] -o model.json
//! ```

use anyhow::{anyhow, bail};

use crate::cmd::args::{LimitArgs, TableFormat};
use crate::cmd::io::{check_outputs, command_line, input_name, output_name};
use pam::data::features::FeatureSpec;
use pam::data::subsample::Selection;
use pam::data::{read_series, N_JOINTS};
use pam::gp::{FitOptions, Kernel};
use pam::model::dynamics::{DynamicsModel, FitSpec, PROV_FIT_RESTARTS, PROV_FIT_SEED};

/// Fit GP forward-dynamics models (thesis ch. 3) on a recording.
///
/// For each joint j the GP input is the state composition plus the joint's action p_des[t]
/// (Eq. 3.7), standardised; the target is q_j<suffix>[t+1] - q_j<suffix>[t]. Training points
/// are chosen by --select among all rows whose lag window is contiguous (give fit-gp the
/// whole recording: it selects, as pam subsample would, but over the GP inputs).
/// Hyperparameters maximise the log marginal likelihood (L-BFGS-B in log space, seeded
/// restarts), with sklearn's semantics (constant x SE-ARD or Matérn-5/2-ARD + white noise,
/// normalize_y).
///
/// State compositions: s1 = q[t]; s2 = q[t..t-2]; s3 = q[t..t-2], p[t];
/// s4 = q[t..t-2], p[t], p_des[t-1]; s5 = q[t], dq[t], p[t] (Table 3.1), or your own:
/// terms NAME[LAGS] with NAME a joint-local group (q, dq, p, dp, p_des) or any column.
/// A recording without dq_j columns (not from pam filter --derivatives) gets dq_j as the
/// backward difference (q_j[t] - q_j[t-1]) / dt, causal as in the free run.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Pipeline (Table 3.1, one cell):\n  pam record --excite mixed --duration 60 --seed 1 -o mixed.parquet\n  pam filter mixed.parquet --columns 'q_*' --order 10 --cutoff 4 --suffix _f -o mixed-f.parquet\n  pam fit-gp mixed-f.parquet --features s4 --select kmeans -n 100 --target-suffix _f --seed 1 -o s4.json\n  pam record --excite mixed --duration 60 --seed 2 | pam filter --columns 'q_*' --order 10 --cutoff 4 --suffix _f -o test.parquet\n  pam eval-nrmse test.parquet --model s4.json --against filtered"
)]
pub struct Args {
    /// Training recording (.parquet, .mcap, .csv); `-` or omitted reads stdin.
    pub input: Option<std::path::PathBuf>,
    /// Model file to write (JSON); `-` or omitted writes stdout.
    #[arg(short, long)]
    pub output: Option<std::path::PathBuf>,
    /// State composition: s1..s5 or a spec like 'q[t..t-2], p[t], p_des[t-1]'.
    #[arg(long, default_value = "s4", value_parser = crate::cmd::args::Offered(crate::cmd::args::feature_presets))]
    pub features: String,
    /// Covariance function: se (squared exponential ARD, Eq. 3.8) or matern52 (Eq. 2.11).
    #[arg(long, value_enum, default_value_t = KernelName::Se)]
    pub kernel: KernelName,
    /// Training-point selection: kmeans, random, equidistant, or all usable rows.
    #[arg(long, value_enum, default_value_t = SelectionName::Kmeans)]
    pub select: SelectionName,
    /// Number of training points per joint.
    #[arg(short = 'n', long = "points", default_value_t = 100, value_parser = crate::cmd::args::count)]
    pub n: usize,
    /// Optimiser restarts beyond the first start (drawn where the likelihood is informative:
    /// lengthscales near each input's spread, variances near the standardised targets').
    #[arg(long, default_value_t = 2)]
    pub restarts: usize,
    /// Seed of the selection and the restarts.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Learn the change of q_j<SUFFIX> (e.g. _f after pam filter --suffix _f) instead of q_j.
    #[arg(long, default_value = "")]
    pub target_suffix: String,
    /// Joints to model.
    #[arg(long, value_delimiter = ',', default_value = "0,1,2,3", value_parser = crate::cmd::args::joint)]
    pub joints: Vec<usize>,
    /// Input format (default: from the extension, else sniffed).
    #[arg(long, value_enum)]
    pub input_format: Option<TableFormat>,
    #[command(flatten)]
    pub limits: LimitArgs,
}

/// `--kernel`: the library's `Kernel` by its name in the model file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum KernelName {
    Se,
    Matern52,
}

impl From<KernelName> for Kernel {
    fn from(k: KernelName) -> Kernel {
        match k {
            KernelName::Se => Kernel::SquaredExp,
            KernelName::Matern52 => Kernel::Matern52,
        }
    }
}

/// `--select`: the library's `Selection`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SelectionName {
    Kmeans,
    Random,
    Equidistant,
    All,
}

impl From<SelectionName> for Selection {
    fn from(s: SelectionName) -> Selection {
        match s {
            SelectionName::Kmeans => Selection::Kmeans,
            SelectionName::Random => Selection::Random,
            SelectionName::Equidistant => Selection::Equidistant,
            SelectionName::All => Selection::All,
        }
    }
}

pub fn run(args: Args, quiet: bool) -> anyhow::Result<()> {
    let name = input_name(&args.input);
    check_outputs(&[args.input.as_deref()], &[args.output.as_deref()])?;
    let features = FeatureSpec::parse(&args.features).map_err(|e| anyhow!("--features: {e}"))?;
    if let Some(j) = args.joints.iter().find(|&&j| j >= N_JOINTS) {
        bail!("--joints: no joint {j} (0 to {})", N_JOINTS - 1);
    }
    let table = read_series(
        args.input.as_deref(),
        args.input_format.map(Into::into),
        &args.limits.limits(),
    )?;
    table
        .validate_contract()
        .map_err(|e| anyhow!("{name}: {e}"))?;
    let spec = FitSpec {
        features,
        target_suffix: args.target_suffix.clone(),
        joints: args.joints.clone(),
        selection: args.select.into(),
        points: args.n,
        seed: args.seed,
        gp: FitOptions {
            kernel: args.kernel.into(),
            restarts: args.restarts,
            seed: args.seed,
            ..FitOptions::default()
        },
    };
    let spin = crate::progress::spinner(quiet, "fitting GPs");
    let mut model = DynamicsModel::fit(&table, &spec).map_err(|e| anyhow!("{name}: {e}"))?;
    spin.finish_and_clear();
    model.provenance = table.meta.clone();
    model.provenance.remove("plant");
    model
        .provenance
        .insert("training_data".into(), name.clone());
    model.provenance.insert("command".into(), command_line());
    model
        .provenance
        .insert(PROV_FIT_SEED.into(), args.seed.to_string());
    model
        .provenance
        .insert(PROV_FIT_RESTARTS.into(), args.restarts.to_string());
    model
        .provenance
        .insert("pam_version".into(), env!("CARGO_PKG_VERSION").into());
    let json = model.to_json();
    crate::cmd::io::write_text(&args.output, &json)?;
    if !quiet {
        for jm in &model.joints {
            for w in &jm.gp.warnings {
                eprintln!("pam: warning: joint {}: {w}", jm.joint);
            }
            eprintln!(
                "pam: joint {}: {} points, {} inputs, log marginal likelihood {:.2}",
                jm.joint, jm.gp.n, jm.gp.d, jm.gp.lml
            );
        }
        eprintln!(
            "pam: model ({}) written to {}",
            model.features,
            output_name(&args.output)
        );
    }
    Ok(())
}
