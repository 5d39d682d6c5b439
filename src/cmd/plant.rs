//! `pam plant`: print the physical effects of a plant (preset or file) with their
//! parameters, units, defaults and sources.
//!
//! ```text
//! pam plant [--preset ideal|realistic | --plant FILE] [--with E,..] [--without E,..]
//!           [--format text|toml|json]
//! ```

use std::io::Write;

use crate::cmd::args::PlantArgs;
use pam::plant::config::{Diagnosis, ParamSpec, ARM, EFFECTS};

/// Print the plant's effects: what each does, whether it is on, its parameters.
///
/// `--format toml` prints a complete plant file (every field) to start your own from;
/// `--format json` the same for scripts.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Examples:\n  pam plant --preset ideal\n  pam plant --format toml > my-arm.toml   # edit, then: pam record --plant my-arm.toml"
)]
pub struct Args {
    #[command(flatten)]
    pub plant: PlantArgs,
    /// The listing's format.
    #[arg(long, value_enum, default_value_t = PlantFormat::Text)]
    pub format: PlantFormat,
}

/// How `pam plant` prints a plant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PlantFormat {
    /// For people: every effect with its parameters, units and sources.
    Text,
    /// A complete plant file, every field.
    Toml,
    /// The same for scripts.
    Json,
}

fn values(v: &[f64]) -> String {
    if v.windows(2).all(|w| w[0] == w[1]) {
        format!("{}", v[0])
    } else {
        format!(
            "[{}]",
            v.iter()
                .map(|x| x.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        )
    }
}

fn param_lines(
    out: &mut String,
    specs: &[ParamSpec],
    vals: &std::collections::BTreeMap<String, Vec<f64>>,
) {
    for s in specs {
        out.push_str(&format!(
            "    {:<18} {:>24} {:<10} {} (range {} to {})\n",
            s.name,
            values(&vals[s.name]),
            s.unit,
            s.doc,
            s.min,
            s.max
        ));
    }
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let cfg = args.plant.load()?;
    let text = match args.format {
        PlantFormat::Toml => cfg.to_toml(),
        PlantFormat::Json => serde_json::to_string_pretty(&cfg)? + "\n",
        PlantFormat::Text => {
            let mut s = format!("plant: {} preset", cfg.preset);
            if let Some(p) = &args.plant.plant {
                s += &format!(" as modified by {}", p.display());
            }
            s += &format!(
                "\n\narm (always on; calibrated by default: {}):\n",
                pam::plant::config::ARM_UNKNOWN.join(", ")
            );
            param_lines(&mut s, ARM, &cfg.arm);
            s += "\neffects:\n";
            for e in EFFECTS {
                let c = &cfg.effects[e.name];
                let role = match e.diagnosis {
                    Diagnosis::Candidate { .. } => "a candidate `pam diagnose` tests for".into(),
                    Diagnosis::Base => "part of every base model".into(),
                    Diagnosis::Sensor => "a sensor effect, never part of a model".into(),
                    Diagnosis::NotDiagnosable(why) => format!("not diagnosed: {why}"),
                };
                s += &format!(
                    "  [{}] {:<15} scale {} ({})\n      {}\n      source: {}\n      diagnosis: {role}; calibrated by default: {}\n",
                    if c.enabled { "on " } else { "off" },
                    e.name,
                    c.scale,
                    e.scale_doc,
                    e.summary,
                    e.source,
                    match (e.default_free.is_empty(), e.refine_free.is_empty()) {
                        (true, true) => "nothing".to_string(),
                        (_, true) => e.default_free.join(", "),
                        _ => format!(
                            "{}, then {}",
                            e.default_free.join(", "),
                            e.refine_free.join(", ")
                        ),
                    }
                );
                param_lines(&mut s, e.params, &c.params);
            }
            s
        }
    };
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())?;
    out.flush()?;
    Ok(())
}
