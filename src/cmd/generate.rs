//! `pam generate` (hidden): writes the shell completions and man pages committed under
//! `completions/` and `man/`, so they always come from the real CLI definition.

use std::path::PathBuf;

use anyhow::Context;
use clap::CommandFactory;

use crate::cli::Cli;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// completions or man
    #[arg(value_parser = ["completions", "man"])]
    pub what: String,
    /// Directory to write into.
    pub dir: PathBuf,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    std::fs::create_dir_all(&args.dir)
        .with_context(|| format!("{}: cannot create", args.dir.display()))?;
    let mut cmd = Cli::command();
    if args.what == "completions" {
        use clap_complete::{generate_to, Shell};
        for shell in [Shell::Bash, Shell::Zsh, Shell::Fish] {
            generate_to(shell, &mut cmd, "pam", &args.dir)
                .with_context(|| format!("{}: cannot write completions", args.dir.display()))?;
        }
    } else {
        clap_mangen::generate_to(cmd, &args.dir)
            .with_context(|| format!("{}: cannot write man pages", args.dir.display()))?;
    }
    Ok(())
}
