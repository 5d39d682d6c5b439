//! `pam eval-nrmse`: one-step-ahead and free-run NRMSE (Eq. 3.15) of a model on a recording.
//!
//! ```text
//! pam eval-nrmse [INPUT] --model M [--against raw|filtered] [--suffix _f] [--free-run]
//!                [--threshold 0.05] [--format md|csv|json] [-o FILE]
//! ```

use std::fmt::Write as _;

use anyhow::{anyhow, Context};

use crate::cmd::args::{LimitArgs, TableFormat};
use crate::cmd::io::input_name;
use pam::data::read_series;
use pam::model::dynamics::{free_run, one_step, DynamicsModel, JointScore};

/// Evaluate a model file on a (held-out) recording: NRMSE per joint.
///
/// NRMSE = RMSE of the predicted next angle / (max - min of that angle over the evaluated
/// rows): the standard form of Eq. 3.15 (the thesis's print drops the square inside the sum
/// and puts the range inside the root). One step: the change predicted from each measured
/// row versus the measured change, raw (q_j) or filtered (q_j<suffix>, e.g. after pam filter
/// --suffix _f). --free-run also rolls the model out from the first row, feeding predicted
/// angles back (pressures and commands from the data), and reports the horizon: the time
/// until the error first exceeds --threshold.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Example:\n  pam eval-nrmse test.parquet --model s4.json --against filtered --free-run --format csv"
)]
pub struct Args {
    /// Test recording; `-` or omitted reads stdin.
    pub input: Option<std::path::PathBuf>,
    /// Model file from pam fit-gp.
    #[arg(long, short)]
    pub model: std::path::PathBuf,
    /// Compare with the raw angles or with the filtered ones (q_j<suffix>).
    #[arg(long, value_enum, default_value_t = Against::Raw)]
    pub against: Against,
    /// Suffix of the filtered angle columns.
    #[arg(long, default_value = "_f")]
    pub suffix: String,
    /// Also evaluate a free-run rollout.
    #[arg(long)]
    pub free_run: bool,
    /// Free-run error (rad) that ends the prediction horizon.
    #[arg(long, default_value_t = 0.05, value_parser = crate::cmd::args::positive)]
    pub threshold: f64,
    /// Table format: md (Markdown), csv or json.
    #[arg(long, value_enum, default_value_t = TableOut::Md)]
    pub format: TableOut,
    /// Write the table here instead of stdout.
    #[arg(short, long)]
    pub output: Option<std::path::PathBuf>,
    /// Input format (default: from the extension, else sniffed).
    #[arg(long, value_enum)]
    pub input_format: Option<TableFormat>,
    #[command(flatten)]
    pub limits: LimitArgs,
}

/// What the predictions are compared with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Against {
    /// The measured angles q_j.
    Raw,
    /// The filtered angles q_j<suffix>.
    Filtered,
}

/// The format of the score table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum TableOut {
    /// A Markdown table.
    Md,
    Csv,
    Json,
}

fn render(rows: &[(&str, &JointScore)], format: TableOut) -> anyhow::Result<String> {
    let mut s = String::new();
    let opt = |x: Option<f64>, p: usize| x.map_or(String::new(), |v| format!("{v:.p$e}"));
    match format {
        TableOut::Md => {
            s += "| joint | mode | against | rows | NRMSE | RMSE (rad) | mean sigma (rad) | horizon (s) |\n";
            s += "| ---: | --- | --- | ---: | ---: | ---: | ---: | ---: |\n";
            for (mode, r) in rows {
                writeln!(
                    s,
                    "| {} | {mode} | {} | {} | {:.3e} | {:.3e} | {} | {} |",
                    r.joint,
                    r.truth,
                    r.rows,
                    r.nrmse,
                    r.rmse,
                    opt(r.mean_std, 3),
                    r.horizon_s.map_or(String::new(), |h| format!("{h:.2}"))
                )?;
            }
        }
        TableOut::Csv => {
            s += "joint,mode,against,rows,nrmse,rmse,mean_std,horizon_s\n";
            for (mode, r) in rows {
                let o = |x: Option<f64>| x.map_or(String::new(), |v| v.to_string());
                writeln!(
                    s,
                    "{},{mode},{},{},{},{},{},{}",
                    r.joint,
                    r.truth,
                    r.rows,
                    r.nrmse,
                    r.rmse,
                    o(r.mean_std),
                    o(r.horizon_s)
                )?;
            }
        }
        TableOut::Json => {
            let v: Vec<serde_json::Value> = rows
                .iter()
                .map(|(mode, r)| {
                    let mut j = serde_json::to_value(r).expect("serialisable");
                    j["mode"] = serde_json::Value::from(*mode);
                    j
                })
                .collect();
            s = serde_json::to_string_pretty(&v)? + "\n";
        }
    }
    Ok(s)
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let name = input_name(&args.input);
    let mpath = args.model.display().to_string();
    crate::cmd::io::check_outputs(
        &[args.input.as_deref(), Some(args.model.as_path())],
        &[args.output.as_deref()],
    )?;
    let text =
        std::fs::read_to_string(&args.model).with_context(|| format!("{mpath}: cannot read"))?;
    let model = DynamicsModel::from_json(&text).map_err(|e| anyhow!("{mpath}: {e}"))?;
    let suffix = match args.against {
        Against::Raw => "",
        Against::Filtered => args.suffix.as_str(),
    };
    let table = read_series(
        args.input.as_deref(),
        args.input_format.map(Into::into),
        &args.limits.limits(),
    )?;
    table
        .validate_contract()
        .map_err(|e| anyhow!("{name}: {e}"))?;
    let one = one_step(&model, &table, suffix).map_err(|e| anyhow!("{name}: {e}"))?;
    let mut rows: Vec<(&str, &JointScore)> = one.iter().map(|r| ("one-step", r)).collect();
    let free;
    if args.free_run {
        free = free_run(&model, &table, suffix, args.threshold)
            .map_err(|e| anyhow!("{name}: {e}"))?
            .0;
        rows.extend(free.iter().map(|r| ("free-run", r)));
    }
    let out = render(&rows, args.format)?;
    crate::cmd::io::write_text(&args.output, &out)
}
