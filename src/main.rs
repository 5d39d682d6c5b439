//! The `pam` binary: parse the command line, dispatch, print an error once.
//! Exit codes: 0 ok, 1 failure, 2 usage. A closed stdout (`pam ... | head`) ends quietly with 0.

mod cmd;
mod progress;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    if cmd::generate::requested() {
        return finish(cmd::generate::main());
    }
    let cli = match cmd::Cli::try_parse() {
        Ok(c) => c,
        // clap prints help/version to stdout (exit 0) and usage errors to stderr (exit 2).
        Err(e) => e.exit(),
    };
    finish(cmd::dispatch(cli))
}

fn finish(result: anyhow::Result<()>) -> ExitCode {
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("pam: error: {e:#}");
            ExitCode::from(1)
        }
    }
}

fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}
