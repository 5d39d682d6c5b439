//! Integration tests: the real `pam` binary on real files in a temporary directory.

#[path = "it/common.rs"]
mod common;

#[path = "it/bad_input.rs"]
mod bad_input;
#[path = "it/balls.rs"]
mod balls;
#[path = "it/check.rs"]
mod check;
#[path = "it/cli.rs"]
mod cli;
#[path = "it/diagnose.rs"]
mod diagnose;
#[path = "it/filter.rs"]
mod filter;
#[path = "it/formats.rs"]
mod formats;
#[path = "it/gp.rs"]
mod gp;
#[path = "it/models.rs"]
mod models;
#[path = "it/outputs.rs"]
mod outputs;
#[path = "it/physics.rs"]
mod physics;
#[path = "it/ppo.rs"]
mod ppo;
#[path = "it/rates.rs"]
mod rates;
#[path = "it/record.rs"]
mod record;
#[path = "it/sim2.rs"]
mod sim2;
#[path = "it/subsample.rs"]
mod subsample;
#[path = "it/sweep.rs"]
mod sweep;
#[path = "it/tune.rs"]
mod tune;
#[path = "it/vrc.rs"]
mod vrc;
