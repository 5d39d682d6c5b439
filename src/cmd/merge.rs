//! `pam merge`: the parts of a sweep's shards into the output of the unsharded run.
//!
//! ```text
//! pam merge PART.. [-o OUT] [--timings CSV]
//! ```

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{anyhow, Context};

use crate::cmd::io::{check_outputs, output_name, write_text};
use pam::sweep::{merge, Part};

/// Merge the parts that `pam sweep` wrote for the shards of one sweep: the header and every
/// job's rows in the list's order, exactly the bytes of the unsharded run (`--shard 1/1`).
///
/// Refused, with nothing written, unless the parts are of one sweep, one list, one pam
/// version and one split, with every shard once and every job once in its own shard (a
/// shard whose task failed or was cut short has no part, or a part without the job). Hosts,
/// start times and the shard count stay in the parts; --timings writes each job's seconds
/// and where it ran.
#[derive(Debug, clap::Args)]
#[command(after_help = "Examples:
  pam merge parts/part-*.part -o runs.csv
  pam merge parts/*.part --timings timings.csv | sort -t, -k3 -g")]
pub struct Args {
    /// The parts (every shard's).
    #[arg(required = true)]
    pub parts: Vec<PathBuf>,
    /// The merged rows (default: stdout).
    #[arg(long, short)]
    pub output: Option<PathBuf>,
    /// Each job's number, line, seconds, shard and host as CSV.
    #[arg(long, value_name = "CSV")]
    pub timings: Option<PathBuf>,
}

pub fn run(args: Args, quiet: bool) -> anyhow::Result<()> {
    let inputs: Vec<Option<&std::path::Path>> =
        args.parts.iter().map(|p| Some(p.as_path())).collect();
    check_outputs(&inputs, &[args.output.as_deref(), args.timings.as_deref()])?;
    let mut parts = Vec::with_capacity(args.parts.len());
    for p in &args.parts {
        let name = p.display().to_string();
        let text = std::fs::read_to_string(p).with_context(|| format!("{name}: cannot read"))?;
        let part = Part::parse(&text).map_err(|e| anyhow!("{name}: {e}"))?;
        parts.push((name, part));
    }
    let m = merge(&parts).map_err(|e| anyhow!("{e}; nothing written"))?;
    if let Some(t) = &args.timings {
        let mut rows: Vec<(usize, String)> = Vec::new();
        for (_, p) in &parts {
            let host = p.provenance.get("host").map_or("?", String::as_str);
            for r in &p.results {
                let line = r.line.replace('"', "\"\"");
                rows.push((
                    r.job,
                    format!("{},\"{line}\",{:.3},{},{host}", r.job, r.seconds, p.shard),
                ));
            }
        }
        rows.sort_by_key(|r| r.0);
        let mut csv = String::from("job,line,seconds,shard,host\n");
        for (_, r) in rows {
            writeln!(csv, "{r}").expect("a String takes it");
        }
        write_text(&Some(t.clone()), &csv)?;
    }
    write_text(&args.output, &m.text)?;
    if !quiet {
        eprintln!(
            "{}: `{}`, {} jobs from {} shard{}; {:.1} s of jobs, the slowest job {} ({:.1} s)",
            output_name(&args.output),
            parts[0].1.sweep,
            m.jobs,
            m.shards,
            if m.shards == 1 { "" } else { "s" },
            m.seconds,
            m.slowest.0,
            m.slowest.1
        );
    }
    Ok(())
}
