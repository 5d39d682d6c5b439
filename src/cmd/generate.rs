//! `pam generate` (for developers): writes the shell completions and man pages committed
//! under `completions/` and `man/`, so they always come from the real CLI definition. It is
//! not a subcommand of [`Cli`], so that neither the completions nor the man pages offer it:
//! `main` hands it the command line when the first argument is `generate`.

use std::path::PathBuf;

use anyhow::Context;

use clap::CommandFactory;

use crate::cmd::Cli;

/// What `pam generate` writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum What {
    /// bash, zsh and fish completions.
    Completions,
    /// Man pages, one per subcommand.
    Man,
}

#[derive(Debug, clap::Parser)]
#[command(name = "pam generate")]
pub struct Args {
    /// What to write.
    #[arg(value_enum)]
    pub what: What,
    /// Directory to write into.
    pub dir: PathBuf,
}

/// Whether the command line asks for `pam generate`.
pub fn requested() -> bool {
    std::env::args_os().nth(1).is_some_and(|a| a == "generate")
}

/// Parses `pam generate ...` (clap exits on a usage error) and runs it.
pub fn main() -> anyhow::Result<()> {
    use clap::Parser;
    run(Args::parse_from(std::env::args_os().skip(1)))
}

pub fn run(args: Args) -> anyhow::Result<()> {
    std::fs::create_dir_all(&args.dir)
        .with_context(|| format!("{}: cannot create", args.dir.display()))?;
    let mut cmd = Cli::command();
    if args.what == What::Completions {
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
