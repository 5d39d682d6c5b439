//! The time-series layer: the table type, the file formats of the contract (Parquet, MCAP,
//! CSV), and the signal processing that `pam filter` and `pam subsample` expose.

pub mod csvio;
pub mod features;
pub mod filter;
pub mod format;
#[cfg(test)]
mod fuzz;
pub mod mcapio;
pub mod parquet;
pub mod subsample;
pub mod table;
pub mod thrift;

pub use format::{decode, encode, read_table, write_atomic, write_table, DataError, Format};
pub use table::{Column, ColumnData, ContractError, Table, N_JOINTS, N_MUSCLES};
