//! `pam convert`: rewrite a time series in another format (Parquet, MCAP, CSV), every column
//! and the provenance carried over.
//!
//! ```text
//! pam convert [INPUT] -o OUTPUT [--format F] [--input-format F]
//! ```

use anyhow::anyhow;

use crate::cli::IoArgs;
use crate::cmd::input_name;
use pam::data::write_table;

/// Convert a time series between Parquet, MCAP and CSV.
///
/// Columns, their types and the metadata (Parquet key-value metadata, the MCAP metadata
/// record `pam`) carry over; CSV holds no metadata. f64 values round-trip exactly.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Examples:\n  pam convert robot.csv -o robot.parquet\n  pam convert slow.parquet -o slow.mcap\n  pam convert slow.mcap --format csv | head"
)]
pub struct Args {
    #[command(flatten)]
    pub io: IoArgs,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let name = input_name(&args.io.input);
    let (table, format) = args.io.open()?;
    if table.columns.is_empty() {
        return Err(anyhow!("{name}: no columns"));
    }
    write_table(&table, args.io.output.as_deref(), Some(format))
}
