//! `pam sweep`: run one shard of a list of jobs and write its part, for `pam merge`.
//!
//! ```text
//! pam sweep LIST --name NAME [--shard I/N] [--jobs P] [--header H] -o PART -- CMD [ARG..]
//! ```

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Instant, SystemTime, UNIX_EPOCH};

use anyhow::{anyhow, bail, Context};

use crate::cmd::io::{check_outputs, command_line, write_text};
use pam::sweep::{JobList, JobResult, Part, Shard};

/// Run one shard of a sweep: the jobs of LIST that are this shard's, each as CMD with the
/// job's line appended (split at white space, no quoting), and write their output as a part.
///
/// LIST has one job per line (empty lines and `#` comments are skipped); job k (from 1)
/// belongs to shard I of N when (k - 1) mod N = I - 1. The shard is --shard, else the Slurm
/// array task's (SLURM_ARRAY_TASK_ID among SLURM_ARRAY_TASK_MIN and SLURM_ARRAY_TASK_COUNT
/// contiguous tasks), else 1/1: the whole list. What a job prints on stdout is its rows
/// (its stderr passes through); a job sees PAM_SWEEP_JOB (its number) and PAM_SWEEP_SHARD.
/// The part keeps the rows, each job's line and seconds, and the provenance (list's CRC,
/// pam's version, shard, host, start, command line). A job that fails stops the sweep with
/// its number and exit status, and no part is written. `pam merge` combines the parts of all
/// shards into exactly the bytes of the unsharded run.
#[derive(Debug, clap::Args)]
#[command(after_help = "Examples:
  seq 1 20 > seeds.txt
  pam sweep seeds.txt --name demo --header seed,rmse -o all.part -- ./one-seed.sh
  pam sweep seeds.txt --name demo --header seed,rmse --shard 2/4 -o part-2.part -- ./one-seed.sh
  sbatch --array=1-4 --wrap 'pam sweep seeds.txt --name demo -o part-$SLURM_ARRAY_TASK_ID.part -- ./one-seed.sh'
  pam merge part-*.part -o runs.csv")]
pub struct Args {
    /// The list of jobs, one per line.
    pub list: PathBuf,
    /// The sweep's name (parts of other sweeps do not merge with its parts).
    #[arg(long)]
    pub name: String,
    /// This shard, I of N (default: the Slurm array task's, else 1/1).
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// Jobs run at once.
    #[arg(long, value_name = "P", default_value_t = 1, value_parser = crate::cmd::args::count)]
    pub jobs: usize,
    /// The first line of the merged output (e.g. a CSV header).
    #[arg(long, value_name = "H")]
    pub header: Option<String>,
    /// The part file.
    #[arg(long, short)]
    pub output: PathBuf,
    /// The command each job runs, its line appended.
    #[arg(last = true, required = true, value_name = "CMD")]
    pub command: Vec<String>,
}

fn host() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .map(|h| h.trim().to_string())
        .filter(|h| !h.is_empty())
        .unwrap_or_else(|| "?".into())
}

pub fn run(args: Args, quiet: bool) -> anyhow::Result<()> {
    check_outputs(&[Some(args.list.as_path())], &[Some(args.output.as_path())])?;
    let list_name = args.list.display().to_string();
    let text =
        std::fs::read_to_string(&args.list).with_context(|| format!("{list_name}: cannot read"))?;
    let list = JobList::parse(&text).map_err(|e| anyhow!("{list_name}: {e}"))?;
    let shard = match &args.shard {
        Some(s) => s.parse::<Shard>().map_err(|e| anyhow!("--shard: {e}"))?,
        None => Shard::from_slurm(|k| std::env::var(k).ok())
            .map_err(|e| anyhow!("{e}"))?
            .unwrap_or(Shard::ALL),
    };
    if args.name.trim().is_empty() || args.name.contains(['\n', '\r']) {
        bail!("--name: a sweep needs a one-line name");
    }
    let started = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let t0 = Instant::now();
    let mine = list.shard(shard);
    let failed = AtomicBool::new(false);
    let (program, fixed) = args.command.split_first().expect("clap requires CMD");
    let results = pam::par::map(mine, args.jobs, |_, (k, line)| {
        if failed.load(Ordering::Relaxed) {
            return Err(None);
        }
        let t = Instant::now();
        let out = Command::new(program)
            .args(fixed)
            .args(line.split_whitespace())
            .env("PAM_SWEEP_JOB", k.to_string())
            .env("PAM_SWEEP_SHARD", shard.to_string())
            .stdin(Stdio::null())
            .stderr(Stdio::inherit())
            .output();
        let fail = |what: String| {
            failed.store(true, Ordering::Relaxed);
            Err(Some(format!("{list_name}: job {k} (`{line}`) {what}")))
        };
        match out {
            Err(e) => fail(format!("could not start `{program}`: {e}")),
            Ok(o) if !o.status.success() => fail(format!("failed: {}", o.status)),
            Ok(o) => match String::from_utf8(o.stdout) {
                Err(_) => fail("printed bytes that are not UTF-8".into()),
                Ok(s) => Ok(JobResult {
                    job: k,
                    line: line.to_string(),
                    seconds: t.elapsed().as_secs_f64(),
                    rows: s.lines().map(str::to_string).collect(),
                }),
            },
        }
    });
    let mut done = Vec::with_capacity(results.len());
    for r in results {
        match r {
            Ok(j) => done.push(j),
            Err(Some(e)) => bail!("{e}; no part written"),
            Err(None) => {}
        }
    }
    let n_done = done.len();
    let part = Part {
        sweep: args.name.clone(),
        jobs: list.jobs.len(),
        list_crc: list.crc,
        pam: env!("CARGO_PKG_VERSION").to_string(),
        shard,
        header: args.header.clone(),
        provenance: BTreeMap::from([
            ("host".to_string(), host()),
            ("started_unix".to_string(), started.to_string()),
            ("command".to_string(), command_line()),
            ("list_file".to_string(), list_name.clone()),
        ]),
        results: done,
    };
    write_text(&Some(args.output.clone()), &part.to_text())?;
    if !quiet {
        eprintln!(
            "{}: shard {shard} of `{}`: {n_done} of {} jobs in {:.1} s",
            args.output.display(),
            args.name,
            list.jobs.len(),
            t0.elapsed().as_secs_f64()
        );
    }
    Ok(())
}
