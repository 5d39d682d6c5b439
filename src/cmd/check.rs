//! `pam check`: is a file a plausible recording of the time-series contract? In the spirit of
//! `mcap doctor`: the format, the columns, the sample rate and its gaps, the value ranges,
//! the provenance, and every violation of the readers' rules, with a non-zero exit on any.
//!
//! ```text
//! pam check FILE.. [--format text|json] [--pressure-range MIN,MAX] [--max-angle RAD] [--max-gap K]
//! ```

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{anyhow, bail};

use crate::cmd::args::{LimitArgs, ReportFormat, TableFormat};
use crate::cmd::io::input_name;
use pam::data::check::{summarise, Summary};
use pam::data::{read_table, Format};

/// Check recordings against the time-series contract and the readers' plausibility rules.
///
/// For each file: its format, rows and columns, the contract's missing columns, the sample
/// period and rate (median step of t), the smallest and largest step, the gaps (steps above
/// 1.5 periods), the range of angles, pressures and commands, the provenance, and every row
/// that breaks a rule (pressures within --pressure-range, angles within --max-angle, t
/// strictly increasing without a step above --max-gap periods inside an episode), up to
/// --list per column. A file that cannot be decoded (a corrupt Parquet page, a bad MCAP
/// CRC, a ragged CSV) is reported with the reader's error. Exits 1 if any file breaks the
/// contract, 0 if all pass.
#[derive(Debug, clap::Args)]
#[command(after_help = "Examples:
  pam check robot.csv
  pam check *.parquet --format json | jq '.[] | select(.ok | not) | .file'
  pam check slow-robot.mcap --max-gap 50 --pressure-range -1,8")]
pub struct Args {
    /// Files to check (.parquet, .mcap, .csv); `-` reads stdin.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// Report as text (default) or json (one array of reports).
    #[arg(long, value_enum, default_value_t = ReportFormat::Text)]
    pub format: ReportFormat,
    /// Violations listed per column (the rest are counted).
    #[arg(long, default_value_t = 5, value_name = "N")]
    pub list: usize,
    /// Input format (default: from the extension, else sniffed).
    #[arg(long, value_enum)]
    pub input_format: Option<TableFormat>,
    #[command(flatten)]
    pub limits: LimitArgs,
}

fn format_of(path: &std::path::Path, flag: Option<Format>) -> String {
    if let Some(f) = flag.or_else(|| Format::from_path(path)) {
        return f.to_string();
    }
    std::fs::read(path)
        .map(|b| Format::sniff(&b).to_string())
        .unwrap_or_else(|_| "?".into())
}

/// The page-checksum line of a Parquet file (None for other formats or an unreadable file).
fn checksums(path: &std::path::Path, format: &str) -> Option<(usize, usize)> {
    if format != Format::Parquet.to_string() || path.as_os_str() == "-" {
        return None;
    }
    pam::data::parquet::page_checksums(&std::fs::read(path).ok()?).ok()
}

fn render(
    name: &str,
    format: &str,
    s: &Summary,
    meta: &[(String, String)],
    crcs: Option<(usize, usize)>,
) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "{name}: {format}, {} rows, {} columns — {}",
        s.rows,
        s.columns.len(),
        if s.ok { "ok" } else { "FAILS the contract" }
    );
    if let Some((pages, with)) = crcs {
        let _ = writeln!(
            o,
            "  page checksums: {with} of {pages} pages carry a CRC, every one verified"
        );
    }
    if s.missing.is_empty() {
        let _ = writeln!(o, "  contract: every required column present");
    } else {
        let _ = writeln!(o, "  contract: missing {}", s.missing.join(", "));
    }
    let extra: Vec<String> = s
        .columns
        .iter()
        .filter(|c| !pam::data::Table::required_columns().contains(&c.name))
        .map(|c| format!("{} ({})", c.name, c.dtype))
        .collect();
    if !extra.is_empty() {
        let _ = writeln!(o, "  other columns: {}", extra.join(", "));
    }
    if let (Some(p), Some(r), Some(lo), Some(hi)) =
        (s.period_s, s.rate_hz, s.min_step_s, s.max_step_s)
    {
        let _ = writeln!(
            o,
            "  sampling: period {:.6} s ({r:.2} Hz), steps from {lo:.6} to {hi:.6} s",
            p
        );
        if s.gaps == 0 {
            let _ = writeln!(o, "  gaps: none (no step above 1.5 periods)");
        } else {
            let largest: Vec<String> = s
                .largest_gaps
                .iter()
                .map(|(row, g)| format!("{g:.4} s at row {row}"))
                .collect();
            let _ = writeln!(
                o,
                "  gaps: {} steps above 1.5 periods; largest {}",
                s.gaps,
                largest.join(", ")
            );
        }
    }
    for (g, lo, hi) in &s.ranges {
        let unit = if g == "q" { "rad" } else { "bar" };
        let _ = writeln!(o, "  {g}: {lo:.4} to {hi:.4} {unit}");
    }
    if meta.is_empty() {
        let _ = writeln!(o, "  provenance: none");
    } else {
        for (k, v) in meta {
            let first = v.lines().next().unwrap_or("");
            let more = if v.lines().count() > 1 { " ..." } else { "" };
            let _ = writeln!(o, "  provenance {k}: {first}{more}");
        }
    }
    for v in &s.violations {
        let _ = writeln!(o, "  violation: {v}");
    }
    for (c, n) in &s.more {
        let _ = writeln!(o, "  violation: {n} more in column `{c}`");
    }
    o
}

pub fn run(args: Args) -> anyhow::Result<()> {
    if args.files.iter().filter(|p| p.as_os_str() == "-").count() > 1 {
        bail!("at most one file may be `-` (stdin)");
    }
    let limits = args.limits.limits();
    let mut text = String::new();
    let mut json = Vec::new();
    let mut failed = 0;
    for path in &args.files {
        let name = input_name(&Some(path.clone()));
        let flag = args.input_format.map(Into::into);
        let format = format_of(path, flag);
        match read_table(Some(path), flag) {
            Err(e) => {
                failed += 1;
                let why = format!("{e:#}");
                let _ = writeln!(text, "{why}");
                json.push(serde_json::json!({"file": name, "ok": false, "error": why}));
            }
            Ok(table) => {
                let s = summarise(&table, &limits, args.list);
                failed += usize::from(!s.ok);
                let meta: Vec<(String, String)> = table
                    .meta
                    .iter()
                    .filter(|(k, _)| k.as_str() != "plant")
                    .map(|(k, v)| (k.clone(), v.clone()))
                    .collect();
                let crcs = checksums(path, &format);
                text += &render(&name, &format, &s, &meta, crcs);
                let mut v = serde_json::to_value(&s)?;
                if let Some((pages, with)) = crcs {
                    v["pages"] = pages.into();
                    v["pages_with_crc"] = with.into();
                }
                v["file"] = name.into();
                v["format"] = format.into();
                v["provenance"] = serde_json::to_value(&table.meta)?;
                json.push(v);
            }
        }
    }
    let out = if args.format == ReportFormat::Json {
        serde_json::to_string_pretty(&json)? + "\n"
    } else {
        text
    };
    crate::cmd::io::write_text(&None, &out)?;
    if failed > 0 {
        return Err(anyhow!(
            "{failed} of {} files break the contract",
            args.files.len()
        ));
    }
    Ok(())
}
