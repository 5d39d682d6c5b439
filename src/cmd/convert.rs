//! `pam convert`: rewrite a time series in another format (Parquet, MCAP, CSV), every column
//! and the provenance carried over.
//!
//! ```text
//! pam convert [INPUT] -o OUTPUT [--format F] [--input-format F]
//! ```

use anyhow::anyhow;

use crate::cmd::args::IoArgs;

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
    let table = args.io.read()?;
    if table.columns.is_empty() {
        return Err(anyhow!("{}: no columns", args.io.name()));
    }
    args.io.write(&table)
}
