//! The time-series layer: the table type, the file formats of the contract (Parquet, MCAP,
//! CSV), and the signal processing that `pam filter` and `pam subsample` expose.

pub mod check;
pub mod codec;
pub mod csvio;
pub mod features;
pub mod filter;
pub mod format;
#[cfg(test)]
mod fuzz;
pub mod mcapio;
pub mod output;
pub mod parquet;
pub mod subsample;
pub mod table;
pub mod thrift;

pub use check::Limits;
pub use codec::{DataError, Format};
pub use format::{decode, encode, output_format, read_series, read_table, write_table, FileError};
pub use output::{check_outputs, write_file};
pub use table::{Column, ColumnData, ContractError, Table, N_JOINTS, N_MUSCLES};
