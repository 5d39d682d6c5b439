//! The flag groups that several subcommands share, resolved once into what the library
//! takes (`IoArgs::read`, `PlantArgs::load`, `LimitArgs::limits`), the enumerated values of
//! shared flags, and the value parsers. A subcommand's own flags live in `cmd/<name>.rs`.

use std::path::PathBuf;

use anyhow::{anyhow, bail, Context};
use clap::{Args, ValueEnum};

use pam::data::{Format, Table};
use pam::plant::PlantConfig;

/// A table format, as `--format` and `--input-format` name it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TableFormat {
    #[value(alias = "pq")]
    Parquet,
    Mcap,
    Csv,
}

impl From<TableFormat> for Format {
    fn from(f: TableFormat) -> Format {
        match f {
            TableFormat::Parquet => Format::Parquet,
            TableFormat::Mcap => Format::Mcap,
            TableFormat::Csv => Format::Csv,
        }
    }
}

/// The format of a report: text for a person, JSON for a program.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ReportFormat {
    Text,
    Json,
}

/// The task of thesis 4.3.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TaskArg {
    /// Return the ball to b_des (Eq. 4.4).
    Return,
    /// Return it there fast: Eq. 4.4 times the ball's largest speed after the hit.
    Smash,
}

impl TaskArg {
    pub fn name(self) -> &'static str {
        match self {
            TaskArg::Return => "return",
            TaskArg::Smash => "smash",
        }
    }

    pub fn task(self) -> pam::world::episode::Task {
        match self {
            TaskArg::Return => pam::world::episode::Task::Return,
            TaskArg::Smash => pam::world::episode::Task::Smash,
        }
    }
}

/// A built-in plant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Preset {
    /// No unobserved effect.
    Ideal,
    /// Every effect of the arm.
    Realistic,
}

impl Preset {
    pub fn name(self) -> &'static str {
        match self {
            Preset::Ideal => "ideal",
            Preset::Realistic => "realistic",
        }
    }
}

/// Input and output of a table-to-table subcommand.
#[derive(Debug, Args)]
pub struct IoArgs {
    /// Input time series (.parquet, .mcap, .csv); `-` or omitted reads stdin.
    pub input: Option<PathBuf>,
    #[command(flatten)]
    pub out: OutArgs,
    /// Input format (default: from the input's extension, else sniffed from its content).
    #[arg(long, value_enum)]
    pub input_format: Option<TableFormat>,
    #[command(flatten)]
    pub limits: LimitArgs,
}

/// How plausible the input's values must be (see `pam::data::check`): readers refuse a file
/// whose contract columns break these rules, naming the row and column.
#[derive(Debug, Clone, Args)]
#[command(next_help_heading = "Input checks")]
pub struct LimitArgs {
    /// Plausible pressures in bar, measured and commanded (`p_*`, `p_des_*`), as MIN,MAX.
    #[arg(long, value_name = "MIN,MAX", default_value = "-0.5,10", value_parser = parse_range,
          allow_hyphen_values = true)]
    pub pressure_range: (f64, f64),
    /// Largest plausible |angle| in rad (`q_*`, `q_ref_*`); the default is one turn (2 pi).
    #[arg(long, value_name = "RAD", default_value_t = std::f64::consts::TAU, value_parser = positive)]
    pub max_angle: f64,
    /// Largest step of `t`, in median sample periods, within an episode (a longer one is a
    /// gap: dropped data or a spliced file).
    #[arg(long, value_name = "PERIODS", default_value_t = 10.0, value_parser = positive)]
    pub max_gap: f64,
}

impl LimitArgs {
    pub fn limits(&self) -> pam::data::Limits {
        pam::data::Limits {
            pressure_bar: self.pressure_range,
            angle_rad: self.max_angle,
            max_gap: self.max_gap,
        }
    }
}

fn parse_range(s: &str) -> Result<(f64, f64), String> {
    let (a, b) = s
        .split_once(',')
        .ok_or_else(|| format!("`{s}`: expected MIN,MAX (e.g. -0.5,10)"))?;
    let (a, b): (f64, f64) = (
        a.trim()
            .parse()
            .map_err(|_| format!("`{a}` is not a number"))?,
        b.trim()
            .parse()
            .map_err(|_| format!("`{b}` is not a number"))?,
    );
    if !(a.is_finite() && b.is_finite() && a < b) {
        return Err(format!("`{s}`: needs finite MIN < MAX"));
    }
    Ok((a, b))
}

/// A joint index, 0 to 3 (a value parser).
pub fn joint(s: &str) -> Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(j) if j < pam::data::N_JOINTS => Ok(j),
        _ => Err(format!(
            "`{s}` is no joint (0 to {})",
            pam::data::N_JOINTS - 1
        )),
    }
}

/// A count of at least 1 (a value parser).
pub fn count(s: &str) -> Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(n) if n >= 1 => Ok(n),
        _ => Err(format!("`{s}` is not a whole number of at least 1")),
    }
}

/// A number strictly between 0 and 1 (a value parser).
pub fn probability(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v > 0.0 && v < 1.0 => Ok(v),
        Ok(v) => Err(format!("must lie strictly between 0 and 1, got {v}")),
        Err(_) => Err(format!("`{s}` is not a number")),
    }
}

/// A finite number above zero (a value parser: a bad one is a usage error, exit 2).
pub fn positive(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        Ok(v) => Err(format!("must be a finite number above 0, got {v}")),
        Err(_) => Err(format!("`{s}` is not a number")),
    }
}

/// A finite number >= 0 (a value parser).
pub fn non_negative(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        Ok(v) => Err(format!("must be a finite number >= 0, got {v}")),
        Err(_) => Err(format!("`{s}` is not a number")),
    }
}

/// Output of a subcommand that makes a table.
#[derive(Debug, Args)]
pub struct OutArgs {
    /// Output file; `-` or omitted writes stdout (csv unless --format says otherwise).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Output format (default: from the output's extension, csv on stdout).
    #[arg(long, value_enum)]
    pub format: Option<TableFormat>,
}

/// Which plant: a preset or a plant file, with effects switched on or off.
#[derive(Debug, Args)]
pub struct PlantArgs {
    /// Plant file (TOML; see `pam plant --format toml` for every field).
    #[arg(long, value_name = "FILE", conflicts_with = "preset")]
    pub plant: Option<PathBuf>,
    /// Built-in plant (without --plant or --preset: realistic).
    #[arg(long, value_enum)]
    pub preset: Option<Preset>,
    /// Switch effects on (comma-separated names, after the file or preset); `EFFECT=S`
    /// also sets its strength `scale` to S (`hysteresis=2`: twice the default).
    #[arg(long, value_name = "EFFECT[=S],..", value_delimiter = ',', value_parser = Offered(effect_names))]
    pub with: Vec<String>,
    /// Switch effects off (comma-separated names).
    #[arg(long, value_name = "EFFECT,..", value_delimiter = ',', value_parser = Offered(effect_names))]
    pub without: Vec<String>,
    /// Another robot of the same design: multiply each arm parameter a lab cannot read off a
    /// datasheet (inertia, lever arms, rest contraction, valve time constants and flow limit,
    /// the force law's epsilon and rubber stiffness, force-velocity, damping, gravity: what
    /// `pam calibrate` learns by default, but the force law's refinements, which stay at
    /// their defaults) by its own factor drawn in [1 - F, 1 + F], e.g. 0.3 for +-30 %.
    #[arg(long, value_name = "F", default_value_t = 0.0, value_parser = fraction)]
    pub perturb_arm: f64,
    /// Seed of the --perturb-arm draw (one robot per seed).
    #[arg(long, value_name = "N", default_value_t = 0, requires = "perturb_arm")]
    pub arm_seed: u64,
}

/// A value parser for a flag whose value is one of a known list or something else (a file,
/// `EFFECT=S`, a feature spec): it takes any text, which the library then checks with its own
/// message, and offers the list in `--help` and the completions.
#[derive(Clone, Copy)]
pub struct Offered(pub fn() -> Vec<&'static str>);

impl clap::builder::TypedValueParser for Offered {
    type Value = String;

    fn parse_ref(
        &self,
        cmd: &clap::Command,
        arg: Option<&clap::Arg>,
        value: &std::ffi::OsStr,
    ) -> Result<String, clap::Error> {
        clap::builder::StringValueParser::new().parse_ref(cmd, arg, value)
    }

    fn possible_values(
        &self,
    ) -> Option<Box<dyn Iterator<Item = clap::builder::PossibleValue> + '_>> {
        Some(Box::new(
            (self.0)()
                .into_iter()
                .map(clap::builder::PossibleValue::new),
        ))
    }
}

/// The effects of the plant, by name (for `--with` and `--without`).
pub fn effect_names() -> Vec<&'static str> {
    pam::plant::EFFECTS.iter().map(|e| e.name).collect()
}

/// The named references (for a flag that takes a name or a file).
pub fn reference_names() -> Vec<&'static str> {
    pam::control::Reference::NAMES.to_vec()
}

/// The named state compositions of Table 3.1 (for `--features`, which also takes a spec).
pub fn feature_presets() -> Vec<&'static str> {
    pam::data::features::PRESETS
        .iter()
        .map(|(n, _)| *n)
        .collect()
}

/// A fraction in [0, 1) (a value parser).
fn fraction(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if (0.0..1.0).contains(&v) => Ok(v),
        _ => Err(format!("`{s}` is not a fraction in [0, 1)")),
    }
}

impl IoArgs {
    /// The start of every table-to-table command, before any work: outputs that would
    /// destroy the input refused, the output format told (and binary refused on a terminal),
    /// then the input read as a time series with its plausibility checks.
    pub fn read(&self) -> anyhow::Result<Table> {
        crate::cmd::io::check_outputs(&[self.input.as_deref()], &[self.out.output.as_deref()])?;
        self.out.output_format()?;
        Ok(pam::data::read_series(
            self.input.as_deref(),
            self.input_format.map(Format::from),
            &self.limits.limits(),
        )?)
    }

    /// Writes the table whole to the output (atomically) or to stdout.
    pub fn write(&self, table: &Table) -> anyhow::Result<()> {
        self.out.write(table)
    }

    /// The input's name in messages (`<stdin>` for the stream).
    pub fn name(&self) -> String {
        crate::cmd::io::input_name(&self.input)
    }

    /// The output's name in messages (`<stdout>` for the stream).
    pub fn output_name(&self) -> String {
        self.out.name()
    }
}

impl OutArgs {
    /// The output's format, refused before any work when it cannot be told or when it is
    /// binary and stdout is a terminal.
    pub fn output_format(&self) -> anyhow::Result<Format> {
        crate::cmd::io::table_output(&self.output, self.format.map(Format::from))
    }

    /// Writes the table whole to the output (atomically) or to stdout.
    pub fn write(&self, table: &Table) -> anyhow::Result<()> {
        let format = self.output_format()?;
        Ok(pam::data::write_table(
            table,
            self.output.as_deref(),
            Some(format),
        )?)
    }

    /// The output's name in messages (`<stdout>` for the stream).
    pub fn name(&self) -> String {
        crate::cmd::io::output_name(&self.output)
    }
}

impl PlantArgs {
    /// No flag of the group was given.
    pub fn unset(&self) -> bool {
        self.plant.is_none()
            && self.preset.is_none()
            && self.with.is_empty()
            && self.without.is_empty()
            && self.perturb_arm == 0.0
    }

    /// The plant configuration these flags describe (default: the `realistic` preset).
    pub fn load(&self) -> anyhow::Result<PlantConfig> {
        let mut cfg = match (&self.plant, self.preset) {
            (Some(path), _) => {
                let text = std::fs::read_to_string(path)
                    .with_context(|| format!("{}: cannot read", path.display()))?;
                PlantConfig::from_toml(&text).map_err(|e| anyhow!("{}: {e}", path.display()))?
            }
            (None, Some(preset)) => PlantConfig::preset(preset.name())?,
            (None, None) => PlantConfig::preset(Preset::Realistic.name())?,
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
