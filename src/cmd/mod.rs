//! One module per subcommand: parse its flags, call the library, write the result.
//! No numerics here.

pub mod calibrate;
pub mod check;
pub mod convert;
pub mod diagnose;
pub mod diagnose_plot;
pub mod eval_nrmse;
pub mod filter;
pub mod fit_gp;
pub mod generate;
pub mod pareto;
pub mod plant;
pub mod record;
pub mod subsample;
pub mod tune_bo;

use anyhow::{anyhow, bail, Context};

use crate::cli::{Cli, Command, PlantArgs};
use pam::plant::PlantConfig;

pub fn dispatch(cli: Cli) -> anyhow::Result<()> {
    let quiet = cli.quiet;
    match cli.command {
        Command::Record(a) => record::run(a, quiet),
        Command::Filter(a) => filter::run(a, quiet),
        Command::Subsample(a) => subsample::run(a, quiet),
        Command::Plant(a) => plant::run(a),
        Command::Convert(a) => convert::run(a),
        Command::FitGp(a) => fit_gp::run(a, quiet),
        Command::EvalNrmse(a) => eval_nrmse::run(a),
        Command::Calibrate(a) => calibrate::run(a, quiet),
        Command::Diagnose(a) => diagnose::run(a, quiet),
        Command::TuneBo(a) => tune_bo::run(a, quiet),
        Command::Pareto(a) => pareto::run(a),
        Command::Check(a) => check::run(a),
    }
}

impl PlantArgs {
    /// The plant configuration these flags describe (default: the `realistic` preset).
    pub fn load(&self) -> anyhow::Result<PlantConfig> {
        let mut cfg = match (&self.plant, &self.preset) {
            (Some(path), _) => {
                let text = std::fs::read_to_string(path)
                    .with_context(|| format!("{}: cannot read", path.display()))?;
                PlantConfig::from_toml(&text).map_err(|e| anyhow!("{}: {e}", path.display()))?
            }
            (None, Some(name)) => PlantConfig::preset(name)?,
            (None, None) => PlantConfig::preset("realistic")?,
        };
        for item in &self.with {
            switch_on(&mut cfg, item)?;
        }
        for name in &self.without {
            cfg.set_enabled(name, false).context("--without")?;
        }
        cfg.perturbed(self.perturb_arm, self.arm_seed)
            .context("--perturb-arm")
    }
}

/// Refuses, before any work, outputs that would destroy an input or each other (the same
/// file), read-only outputs and directories (see `pam::data::output`). `None` and `-` are
/// the standard streams.
pub fn check_outputs(
    inputs: &[Option<&std::path::Path>],
    outputs: &[Option<&std::path::Path>],
) -> anyhow::Result<()> {
    let inputs: Vec<_> = inputs.iter().flatten().copied().collect();
    let outputs: Vec<_> = outputs.iter().flatten().copied().collect();
    pam::data::check_outputs(&inputs, &outputs).map_err(|e| anyhow!(e))
}

/// The format of a table output, refused before any work when it cannot be told or when it
/// is binary and stdout is a terminal.
pub fn table_output(
    path: &Option<std::path::PathBuf>,
    flag: Option<pam::data::Format>,
) -> anyhow::Result<pam::data::Format> {
    use std::io::IsTerminal;
    let Some(format) = out_format(path, flag) else {
        bail!(
            "cannot tell the output format of {}; use --format",
            output_name(path)
        );
    };
    let to_stdout = path.as_ref().is_none_or(|p| p.as_os_str() == "-");
    if to_stdout && format.is_binary() && std::io::stdout().is_terminal() {
        bail!(
            "refusing to write binary {format} to a terminal; redirect stdout or use --format csv"
        );
    }
    Ok(format)
}

impl crate::cli::IoArgs {
    /// The start of every table-to-table command, before any work: outputs that would
    /// destroy the input refused, the output format told (and binary refused on a terminal),
    /// then the input read as a time series with its plausibility checks.
    pub fn open(&self) -> anyhow::Result<(pam::data::Table, pam::data::Format)> {
        check_outputs(&[self.input.as_deref()], &[self.output.as_deref()])?;
        let format = table_output(&self.output, self.format)?;
        let table = pam::data::read_series(
            self.input.as_deref(),
            self.input_format,
            &self.limits.limits(),
        )?;
        Ok((table, format))
    }
}

/// Whether `--plot FILE` asks for PNG (else SVG); any other extension is refused up front.
pub fn plot_is_png(plot: &Option<std::path::PathBuf>) -> anyhow::Result<bool> {
    match plot {
        None => Ok(false),
        Some(p) => match p.extension().and_then(|e| e.to_str()) {
            Some(e) if e.eq_ignore_ascii_case("svg") => Ok(false),
            Some(e) if e.eq_ignore_ascii_case("png") => Ok(true),
            _ => bail!("--plot {}: the name must end in .svg or .png", p.display()),
        },
    }
}

/// Writes a figure to `path` as SVG, or as PNG (rendered in-process, `report::svg_to_png`)
/// when `png`.
pub fn write_plot(
    path: &std::path::Path,
    fig: &pam::report::Figure,
    png: bool,
) -> anyhow::Result<()> {
    let svg = fig.to_svg();
    let bytes = if png {
        pam::report::svg_to_png(&svg).map_err(|e| anyhow!("{}: {e}", path.display()))?
    } else {
        svg.into_bytes()
    };
    pam::data::write_file(path, &bytes).with_context(|| format!("{}: cannot write", path.display()))
}

/// Switch on the effect an item of `--with` names: `NAME` or `NAME=SCALE` (which also sets
/// its strength). Returns the effect's name.
pub fn switch_on<'a>(cfg: &mut PlantConfig, item: &'a str) -> anyhow::Result<&'a str> {
    let (name, scale) = match item.split_once('=') {
        None => (item, None),
        Some((name, s)) => match s.trim().parse::<f64>() {
            Ok(v) => (name, Some(v)),
            Err(_) => bail!("--with {item}: the scale after '=' must be a number"),
        },
    };
    cfg.set_enabled(name, true).context("--with")?;
    if let Some(s) = scale {
        cfg.set_scale(name, s).context("--with")?;
    }
    Ok(name)
}

/// Column names from a comma-separated list: `*` matches a number (a run of digits) against
/// the table's columns (`q_*`, `dq_*_f`; `p_*` is not `p_des_0`), in table order; a name
/// without `*` is kept as given (a missing one is reported by the contract check).
pub fn expand_columns(list: &[String], table: &pam::data::Table) -> Vec<String> {
    fn matches(pat: &str, name: &str) -> bool {
        match pat.split_once('*') {
            None => pat == name,
            Some((head, rest)) => {
                let Some(tail) = name.strip_prefix(head) else {
                    return false;
                };
                let digits = tail.bytes().take_while(u8::is_ascii_digit).count();
                (1..=digits).any(|i| matches(rest, &tail[i..]))
            }
        }
    }
    let mut out = Vec::new();
    for item in list {
        if item.contains('*') {
            out.extend(
                table
                    .names()
                    .into_iter()
                    .filter(|n| matches(item, n))
                    .map(String::from),
            );
        } else {
            out.push(item.clone());
        }
    }
    let mut seen = std::collections::HashSet::new();
    out.retain(|c| seen.insert(c.clone()));
    out
}

/// The input's display name for messages.
pub fn input_name(p: &Option<std::path::PathBuf>) -> String {
    match p {
        Some(p) if p.as_os_str() != "-" => p.display().to_string(),
        _ => "<stdin>".to_string(),
    }
}

/// The output's display name for messages.
pub fn output_name(p: &Option<std::path::PathBuf>) -> String {
    match p {
        Some(p) if p.as_os_str() != "-" => p.display().to_string(),
        _ => "<stdout>".to_string(),
    }
}

/// Writes a text output (a model file, a report) whole to `path` (atomically), or to stdout
/// when it is `None` or `-`.
pub fn write_text(path: &Option<std::path::PathBuf>, text: &str) -> anyhow::Result<()> {
    match path {
        Some(p) if p.as_os_str() != "-" => pam::data::write_file(p, text.as_bytes())
            .with_context(|| format!("{}: cannot write", p.display())),
        _ => {
            use std::io::Write;
            let mut o = std::io::stdout().lock();
            o.write_all(text.as_bytes())
                .and_then(|()| o.flush())
                .context("<stdout>: cannot write")
        }
    }
}

/// Output format: the flag, else the extension, else CSV on stdout.
pub fn out_format(
    path: &Option<std::path::PathBuf>,
    flag: Option<pam::data::Format>,
) -> Option<pam::data::Format> {
    flag.or_else(|| match path {
        Some(p) if p.as_os_str() != "-" => pam::data::Format::from_path(p),
        _ => Some(pam::data::Format::Csv),
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn star_stands_for_a_number() {
        let mut t = pam::data::Table::new();
        for c in ["t", "q_0", "q_1", "p_0", "p_des_0", "dq_0_f", "q_10_f"] {
            t.set_f64(c, vec![0.0]);
        }
        let e = |s: &str| {
            super::expand_columns(&s.split(',').map(String::from).collect::<Vec<_>>(), &t)
        };
        assert_eq!(e("q_*"), ["q_0", "q_1"]);
        assert_eq!(e("p_*"), ["p_0"]);
        assert_eq!(e("dq_*_f,q_*_f,q_0"), ["dq_0_f", "q_10_f", "q_0"]);
        assert_eq!(e("p_des_*,x"), ["p_des_0", "x"]);
    }
}
