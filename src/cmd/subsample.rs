//! `pam subsample`: pick N rows by random, equidistant or k-means selection (thesis 3.2.2).
//!
//! ```text
//! pam subsample [INPUT] --method random|equidistant|kmeans -n N [--columns q_*,p_*]
//!               [--seed S] [--max-iter 300] [-o FILE] [--format F]
//! ```

use anyhow::{anyhow, bail};

use crate::cmd::args::IoArgs;
use crate::cmd::io::command_line;
use pam::data::subsample::{self, Selection};
use pam::data::table::meta_keys;

/// `--method`: the library's `Selection` but `all`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Method {
    Random,
    Equidistant,
    Kmeans,
}

impl From<Method> for Selection {
    fn from(m: Method) -> Selection {
        match m {
            Method::Random => Selection::Random,
            Method::Equidistant => Selection::Equidistant,
            Method::Kmeans => Selection::Kmeans,
        }
    }
}

/// Select N rows of a time series as a training set.
///
/// random: N distinct rows, uniformly (the baseline). equidistant: N rows equally spaced in
/// time, first and last included. kmeans: k-means (k = N, greedy k-means++ initialisation,
/// Lloyd iterations) over the chosen columns standardised to zero mean and unit variance, then
/// the data row nearest each centre, no row twice. Rows keep their time order and all columns.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Example:\n  pam subsample mixed-f.parquet --method kmeans -n 100 --seed 3 -o train.parquet"
)]
pub struct Args {
    #[command(flatten)]
    pub io: IoArgs,
    /// Selection method.
    #[arg(long, value_enum, default_value = "kmeans")]
    pub method: Method,
    /// Number of rows to keep.
    #[arg(short = 'n', long = "count", value_name = "N", value_parser = crate::cmd::args::count)]
    pub n: usize,
    /// Columns that span the space k-means clusters in (`*` stands for a number: q_*, dq_*_f);
    /// every method checks that they name columns.
    #[arg(long, value_delimiter = ',', default_value = "q_*,p_*")]
    pub columns: Vec<String>,
    /// Seed of random and k-means selection.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Largest number of Lloyd iterations of k-means.
    #[arg(long, default_value_t = 300)]
    pub max_iter: usize,
}

pub fn run(args: Args, quiet: bool) -> anyhow::Result<()> {
    let name = args.io.name();
    let table = args.io.read()?;
    table
        .validate_contract()
        .map_err(|e| anyhow!("{name}: {e}"))?;
    let n_rows = table.nrows();
    if args.n == 0 || args.n > n_rows {
        bail!(
            "{name}: cannot select {} rows of {n_rows} (-n must be 1 to {n_rows})",
            args.n
        );
    }
    let columns = table.expand_columns(&args.columns);
    if columns.is_empty() {
        bail!("--columns names no column");
    }
    let x = table
        .row_major(&columns)
        .map_err(|e| anyhow!("{name}: {e}"))?;
    let selection = Selection::from(args.method);
    let spin = crate::progress::spinner(quiet || selection != Selection::Kmeans, "k-means");
    let idx = subsample::select(
        selection,
        &x,
        n_rows,
        columns.len(),
        args.n,
        args.seed,
        args.max_iter,
    );
    spin.finish_and_clear();
    let idx = idx.map_err(|e| anyhow!("{name}: {e}"))?;
    let mut out = table.take_rows(&idx);
    let method = selection.name();
    out.meta.insert(
        meta_keys::SUBSET.into(),
        format!("{method}, {} of {n_rows} rows", out.nrows()),
    );
    out.push_provenance(&command_line());
    args.io.write(&out)?;
    if !quiet {
        eprintln!(
            "pam: selected {} of {n_rows} rows ({method}) to {}",
            out.nrows(),
            args.io.output_name()
        );
    }
    Ok(())
}
