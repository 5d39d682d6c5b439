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
    Check(cmd::check::Args),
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
    #[arg(long, value_name = "FORMAT", value_parser = formats())]
    pub format: Option<Format>,
    /// Input format (default: from the input's extension, else sniffed from its content).
    #[arg(long, value_name = "FORMAT", value_parser = formats())]
    pub input_format: Option<Format>,
    #[command(flatten)]
    pub limits: LimitArgs,
}

/// How plausible the input's values must be (see `pam::data::check`): readers refuse a file
/// whose contract columns break these rules, naming the row and column.
#[derive(Debug, Clone, Args)]
#[command(next_help_heading = "Input checks")]
pub struct LimitArgs {
    /// Plausible pressures in bar, measured and commanded (`p_*`, `p_des_*`), as MIN,MAX.
    #[arg(long, value_name = "MIN,MAX", default_value = "-0.5,10", value_parser = parse_range,
          allow_hyphen_values = true)]
    pub pressure_range: (f64, f64),
    /// Largest plausible |angle| in rad (`q_*`, `q_ref_*`); the default is one turn (2 pi).
    #[arg(long, value_name = "RAD", default_value_t = std::f64::consts::TAU, value_parser = positive)]
    pub max_angle: f64,
    /// Largest step of `t`, in median sample periods, within an episode (a longer one is a
    /// gap: dropped data or a spliced file).
    #[arg(long, value_name = "PERIODS", default_value_t = 10.0, value_parser = positive)]
    pub max_gap: f64,
}

impl LimitArgs {
    pub fn limits(&self) -> pam::data::Limits {
        pam::data::Limits {
            pressure_bar: self.pressure_range,
            angle_rad: self.max_angle,
            max_gap: self.max_gap,
        }
    }
}

fn parse_range(s: &str) -> Result<(f64, f64), String> {
    let (a, b) = s
        .split_once(',')
        .ok_or_else(|| format!("`{s}`: expected MIN,MAX (e.g. -0.5,10)"))?;
    let (a, b): (f64, f64) = (
        a.trim()
            .parse()
            .map_err(|_| format!("`{a}` is not a number"))?,
        b.trim()
            .parse()
            .map_err(|_| format!("`{b}` is not a number"))?,
    );
    if !(a.is_finite() && b.is_finite() && a < b) {
        return Err(format!("`{s}`: needs finite MIN < MAX"));
    }
    Ok((a, b))
}

/// The values of an enumerated flag whose type parses from its name: completions and
/// `--help` list `names`, and anything else is a usage error (exit 2).
pub fn choice<T>(names: &'static [&'static str]) -> impl clap::builder::TypedValueParser<Value = T>
where
    T: std::str::FromStr + Clone + Send + Sync + 'static,
    T::Err: Into<Box<dyn std::error::Error + Send + Sync + 'static>>,
{
    use clap::builder::TypedValueParser;
    clap::builder::PossibleValuesParser::new(names).try_map(|s| s.parse::<T>())
}

/// The table formats of `--format` and `--input-format`.
pub fn formats() -> impl clap::builder::TypedValueParser<Value = Format> {
    choice(&["parquet", "mcap", "csv", "pq"])
}

/// A joint index, 0 to 3 (a value parser).
pub fn joint(s: &str) -> Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(j) if j < pam::data::N_JOINTS => Ok(j),
        _ => Err(format!(
            "`{s}` is no joint (0 to {})",
            pam::data::N_JOINTS - 1
        )),
    }
}

/// A count of at least 1 (a value parser).
pub fn count(s: &str) -> Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(n) if n >= 1 => Ok(n),
        _ => Err(format!("`{s}` is not a whole number of at least 1")),
    }
}

/// A number strictly between 0 and 1 (a value parser).
pub fn probability(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v > 0.0 && v < 1.0 => Ok(v),
        Ok(v) => Err(format!("must lie strictly between 0 and 1, got {v}")),
        Err(_) => Err(format!("`{s}` is not a number")),
    }
}

/// A finite number above zero (a value parser: a bad one is a usage error, exit 2).
pub fn positive(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        Ok(v) => Err(format!("must be a finite number above 0, got {v}")),
        Err(_) => Err(format!("`{s}` is not a number")),
    }
}

/// Output of a subcommand that makes a table.
#[derive(Debug, Args)]
pub struct OutArgs {
    /// Output file; `-` or omitted writes stdout (csv unless --format says otherwise).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Output format (default: from the output's extension, csv on stdout).
    #[arg(long, value_name = "FORMAT", value_parser = formats())]
    pub format: Option<Format>,
}

/// Which plant: a preset or a plant file, with effects switched on or off.
#[derive(Debug, Args)]
pub struct PlantArgs {
    /// Plant file (TOML; see `pam plant --format toml` for every field).
    #[arg(long, value_name = "FILE", conflicts_with = "preset")]
    pub plant: Option<PathBuf>,
    /// Built-in plant: `realistic` (every effect) or `ideal` (no unobserved effect).
    #[arg(long, value_parser = ["ideal", "realistic"])]
    pub preset: Option<String>,
    /// Switch effects on (comma-separated names, after the file or preset); `EFFECT=S`
    /// also sets its strength `scale` to S (`hysteresis=2`: twice the default).
    #[arg(long, value_name = "EFFECT[=S],..", value_delimiter = ',')]
    pub with: Vec<String>,
    /// Switch effects off (comma-separated names).
    #[arg(long, value_name = "EFFECT,..", value_delimiter = ',')]
    pub without: Vec<String>,
    /// Another robot of the same design: multiply each arm parameter a lab cannot read off a
    /// datasheet (inertia, lever arms, rest contraction, valve time constants and flow limit,
    /// the force law's epsilon and rubber stiffness, force-velocity, damping, gravity: what
    /// `pam calibrate` learns by default, but the force law's refinements, which stay at
    /// their defaults) by its own factor drawn in [1 - F, 1 + F], e.g. 0.3 for +-30 %.
    #[arg(long, value_name = "F", default_value_t = 0.0, value_parser = fraction)]
    pub perturb_arm: f64,
    /// Seed of the --perturb-arm draw (one robot per seed).
    #[arg(long, value_name = "N", default_value_t = 0, requires = "perturb_arm")]
    pub arm_seed: u64,
}

/// A fraction in [0, 1) (a value parser).
fn fraction(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if (0.0..1.0).contains(&v) => Ok(v),
        _ => Err(format!("`{s}` is not a fraction in [0, 1)")),
    }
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
