//! The command-line surface: one `Command` enum, shared flag groups flattened into each
//! subcommand. Each subcommand's own flags and help live in `cmd/<name>.rs`.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

use crate::cmd;
use pam::data::Format;

#[derive(Debug, Parser)]
#[command(
    name = "pam",
    version,
    about = "Robot learning for pneumatic-muscle robots: a simulated 4-joint, 8-muscle arm and a pipeline of composable subcommands over Parquet, MCAP and CSV time series",
    after_help = "Pipeline on the built-in simulated arm:\n  pam record --excite mixed --duration 60 --seed 1 -o mixed.parquet\n  pam filter mixed.parquet --cutoff 5 --derivatives -o mixed-f.parquet\n  pam subsample mixed-f.parquet --method kmeans -n 100 --seed 1 -o train.parquet\n\nExit codes: 0 ok, 1 failure, 2 usage error.",
    propagate_version = true
)]
pub struct Cli {
    /// Print nothing on stderr but errors (no progress bars, no summaries).
    #[arg(long, short, global = true)]
    pub quiet: bool,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    Record(cmd::record::Args),
    Filter(cmd::filter::Args),
    Subsample(cmd::subsample::Args),
    Plant(cmd::plant::Args),
    Convert(cmd::convert::Args),
    FitGp(cmd::fit_gp::Args),
    EvalNrmse(cmd::eval_nrmse::Args),
    Calibrate(cmd::calibrate::Args),
    Diagnose(cmd::diagnose::Args),
    TuneBo(cmd::tune_bo::Args),
    Pareto(cmd::pareto::Args),
    #[command(hide = true)]
    Generate(cmd::generate::Args),
}

/// Input and output of a table-to-table subcommand.
#[derive(Debug, Args)]
pub struct IoArgs {
    /// Input time series (.parquet, .mcap, .csv); `-` or omitted reads stdin.
    pub input: Option<PathBuf>,
    /// Output file; `-` or omitted writes stdout (then --format is needed for binary formats
    /// and defaults to csv).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Output format (default: from the output's extension, csv on stdout).
    #[arg(long, value_name = "parquet|mcap|csv")]
    pub format: Option<Format>,
    /// Input format (default: from the input's extension, else sniffed from its content).
    #[arg(long, value_name = "parquet|mcap|csv")]
    pub input_format: Option<Format>,
}

/// Output of a subcommand that makes a table.
#[derive(Debug, Args)]
pub struct OutArgs {
    /// Output file; `-` or omitted writes stdout (csv unless --format says otherwise).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Output format (default: from the output's extension, csv on stdout).
    #[arg(long, value_name = "parquet|mcap|csv")]
    pub format: Option<Format>,
}

/// Which plant: a preset or a plant file, with effects switched on or off.
#[derive(Debug, Args)]
pub struct PlantArgs {
    /// Plant file (TOML; see `pam plant --format toml` for every field).
    #[arg(long, value_name = "FILE", conflicts_with = "preset")]
    pub plant: Option<PathBuf>,
    /// Built-in plant: `realistic` (every effect) or `ideal` (no unobserved effect).
    #[arg(long, value_name = "ideal|realistic")]
    pub preset: Option<String>,
    /// Switch effects on (comma-separated names, after the file or preset); `EFFECT=S`
    /// also sets its strength `scale` to S (`hysteresis=2`: twice the default).
    #[arg(long, value_name = "EFFECT[=S],..", value_delimiter = ',')]
    pub with: Vec<String>,
    /// Switch effects off (comma-separated names).
    #[arg(long, value_name = "EFFECT,..", value_delimiter = ',')]
    pub without: Vec<String>,
}

/// The command line as one string, shell-quoted where needed (for provenance).
pub fn command_line() -> String {
    std::env::args()
        .map(|a| {
            if !a.is_empty()
                && a.chars()
                    .all(|c| c.is_ascii_alphanumeric() || "-_./=:,@+".contains(c))
            {
                a
            } else {
                format!("'{}'", a.replace('\'', r"'\''"))
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}

#[cfg(test)]
mod tests {
    #[test]
    fn cli_definition_is_consistent() {
        use clap::CommandFactory;
        super::Cli::command().debug_assert();
    }
}
