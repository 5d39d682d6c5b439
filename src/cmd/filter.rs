//! `pam filter`: zero-phase Butterworth low-pass of chosen columns, and derivatives.
//!
//! ```text
//! pam filter [INPUT] [--columns q_*,p_*] [--order 4] [--cutoff 5] [--suffix S]
//!            [--derivatives] [-o FILE] [--format F]
//! ```

use anyhow::{anyhow, bail};

use crate::cmd::args::IoArgs;
use crate::cmd::io::command_line;
use pam::data::filter::{butter_lowpass_sos, filter_table, TableFilter};

/// Zero-phase low-pass filter columns of a time series, optionally adding derivatives.
///
/// Forward-backward (filtfilt) Butterworth in second-order sections: no phase lag, squared
/// magnitude response. Edges as scipy's sosfiltfilt: the signal is extended at both ends by
/// its odd reflection (3 x (2 x sections + 1) samples), and each pass starts from the filter's
/// steady state for the first sample, so a constant stays constant up to the edges. The
/// sampling rate is taken from the median step of `t`. Each segment is filtered on its own:
/// a gap in `t` (a step above 1.5 periods) or a change of `episode` ends one, so nothing is
/// smoothed or differenced across it; a segment too short for the edge padding keeps its raw
/// values (with a warning).
///
/// Filtered values replace their columns unless --suffix is given, in which case they are
/// added as <column><suffix> next to the raw ones (e.g. to evaluate against filtered targets
/// while keeping the raw). --derivatives adds d<column> by central differences over t
/// (one-sided at the ends): dq_0 from q_0. Other columns pass through untouched.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Examples:\n  pam filter slow.parquet --order 10 --cutoff 4 -o slow-f.parquet\n  pam record --excite fast --format csv | pam filter --columns q_* --suffix _f --derivatives --format csv"
)]
pub struct Args {
    #[command(flatten)]
    pub io: IoArgs,
    /// Columns to filter (comma-separated; `*` stands for a number: q_*, p_des_*, dq_*_f).
    #[arg(long, value_delimiter = ',', default_value = "q_*,p_*")]
    pub columns: Vec<String>,
    /// Butterworth order (1-20; the thesis filters targets with order 10).
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(1..=20))]
    pub order: u32,
    /// Cut-off frequency in Hz (below half the sampling rate).
    #[arg(long, default_value_t = 5.0, value_parser = crate::cmd::args::positive,
          allow_negative_numbers = true)]
    pub cutoff: f64,
    /// Keep the raw columns and add the filtered ones with this suffix.
    #[arg(long)]
    pub suffix: Option<String>,
    /// Add d<column> derivative columns of the (filtered) columns.
    #[arg(long)]
    pub derivatives: bool,
    /// Do not filter: only add d<column> derivatives of the raw columns (the noisy finite
    /// differences of the thesis's s^noisy state, Eq. 3.12).
    #[arg(long, conflicts_with = "suffix")]
    pub derivatives_only: bool,
}

pub fn run(args: Args, quiet: bool) -> anyhow::Result<()> {
    let name = args.io.name();
    let mut table = args.io.read()?;
    table
        .validate_contract()
        .map_err(|e| anyhow!("{name}: {e}"))?;
    let columns = table.expand_columns(&args.columns);
    if columns.is_empty() {
        bail!("{name}: --columns matches no column");
    }
    if columns.iter().any(|c| c == "t") {
        bail!("--columns names `t`: the time axis is what the filter runs along, not a signal");
    }
    table
        .check_finite_f64(&columns)
        .map_err(|e| anyhow!("{name}: {e}"))?;
    let dt = table
        .dt()
        .ok_or_else(|| anyhow!("{name}: needs at least 2 rows to filter"))?;
    let fs = 1.0 / dt;
    let sos = butter_lowpass_sos(args.order as usize, args.cutoff, fs)
        .map_err(|e| anyhow!("{name}: {e}"))?;
    let done = filter_table(
        &mut table,
        &columns,
        &TableFilter {
            sos: (!args.derivatives_only).then_some(sos.as_slice()),
            suffix: args.suffix.as_deref(),
            derivatives: args.derivatives || args.derivatives_only,
        },
    )
    .map_err(|e| anyhow!("{name}: {e}"))?;
    table.push_provenance(&command_line());
    args.io.write(&table)?;
    if !quiet && done.left_raw > 0 {
        eprintln!(
            "pam: warning: {name}: {} of {} segments are too short for the filter and keep \
             their raw values",
            done.left_raw, done.segments
        );
    }
    if !quiet && done.single_rows > 0 && (args.derivatives || args.derivatives_only) {
        eprintln!(
            "pam: warning: {name}: {} segments of one row have no derivative (NaN)",
            done.single_rows
        );
    }
    if !quiet {
        eprintln!(
            "pam: filtered {} columns of {} rows (order {}, {} Hz at {:.4} Hz sampling) to {}",
            columns.len(),
            table.nrows(),
            args.order,
            args.cutoff,
            fs,
            args.io.output_name()
        );
    }
    Ok(())
}
