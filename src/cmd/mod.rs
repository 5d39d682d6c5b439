//! One module per subcommand: parse its flags, call the library, write the result.
//! No numerics here.

pub mod convert;
pub mod filter;
pub mod generate;
pub mod plant;
pub mod record;
pub mod subsample;

use anyhow::{anyhow, Context};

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
        Command::Generate(a) => generate::run(a),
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
        for name in &self.with {
            cfg.set_enabled(name, true).context("--with")?;
        }
        for name in &self.without {
            cfg.set_enabled(name, false).context("--without")?;
        }
        Ok(cfg)
    }
}

/// Column names from a comma-separated list where `q_*`, `p_*`, `p_des_*`, `dq_*` stand for
/// their contract groups.
pub fn expand_columns(list: &[String]) -> Vec<String> {
    use pam::data::{N_JOINTS, N_MUSCLES};
    let mut out = Vec::new();
    for item in list {
        let group =
            |prefix: &str, n: usize| (0..n).map(|i| format!("{prefix}_{i}")).collect::<Vec<_>>();
        match item.as_str() {
            "q_*" => out.extend(group("q", N_JOINTS)),
            "dq_*" => out.extend(group("dq", N_JOINTS)),
            "p_*" => out.extend(group("p", N_MUSCLES)),
            "p_des_*" => out.extend(group("p_des", N_MUSCLES)),
            s => out.push(s.to_string()),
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
