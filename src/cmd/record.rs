//! `pam record`: drive the simulated arm and record the time series of the contract.
//!
//! ```text
//! pam record [--preset ideal|realistic | --plant FILE] [--with E,..] [--without E,..]
//!            --excite slow|fast|mixed|steps|chirp|random|ballistic|sweep|pid:REF
//!            [--dither BAR] [--duration S] [--seed N] [-o FILE] [--format parquet|mcap|csv]
//! ```

use anyhow::{anyhow, bail};

use crate::cmd::args::{OutArgs, PlantArgs};
use crate::cmd::io::command_line;
use pam::control::excite::Kind;
use pam::control::{pid, Driver, Excitation, Pid, Reference, ReferenceError};
use pam::plant::{Plant, SimArm};

/// Record a time series from the simulated arm.
///
/// Open-loop excitations (desired pressures mapped to each antagonistic pair by Eq. 2.6):
/// slow and fast periodic pressure trajectories and mixed (slow, then fast) as the data sets
/// of Fig. 3.2; steps (random holds), chirp (0.05 -> 3 Hz), random (broadband), ballistic
/// (min/max pressure switching, Fig. 2.8), sweep (slow 0.05 Hz up and down). Closed loop: pid:REF tracks REF with PID +
/// feedforward (Eqs. 2.2-2.4) and hand-tuned gains; REF is sine0.05, sine0.1, triangle,
/// triangle-fast, hit (Fig. 2.10), or a file with t and q_ref_0..q_ref_3.
///
/// One row per control step (100 Hz): t, q_0..q_3, p_0..p_7, p_des_0..p_des_7, and q_ref_*
/// when tracking. The plant configuration, seed and command go into the file's metadata.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Examples:\n  pam record --excite slow --duration 60 --seed 1 -o slow.parquet\n  pam record --preset ideal --with delay --excite steps -o steps.mcap\n  pam record --excite pid:hit --format csv | head"
)]
pub struct Args {
    #[command(flatten)]
    pub plant: PlantArgs,
    /// What drives the arm (see above).
    #[arg(long, default_value = "slow", value_name = "KIND", value_parser = ExciteParser)]
    pub excite: Excite,
    /// Length of the recording in seconds (default 60, or the reference's own length).
    #[arg(long, value_name = "S", allow_negative_numbers = true, value_parser = duration)]
    pub duration: Option<f64>,
    /// PID gains for pid:REF (TOML: joint_0 = [kP, kD, kI, kpos, kvel, kacc, p0], ...;
    /// joints not named keep the hand-tuned gains).
    #[arg(long, value_name = "FILE")]
    pub gains: Option<std::path::PathBuf>,
    /// With pid:REF: exploration added to the PID's commands, the standard deviation in bar
    /// of a random offset per joint, held 50-300 ms, added to one muscle of the pair and
    /// taken from the other. Data for a model that will choose commands (`pam track-vrc`)
    /// need it: without it a PID's command is nearly a function of what it measured.
    #[arg(long, value_name = "BAR", default_value_t = 0.0, value_parser = crate::cmd::args::non_negative)]
    pub dither: f64,
    /// Seed of every random choice (excitation, sensor noise): same seed, same bytes.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[command(flatten)]
    pub out: OutArgs,
}

/// What `--excite` names: an open-loop excitation, or tracking a reference (a name of
/// [`Reference::NAMES`] or a file, checked when it is read).
#[derive(Debug, Clone)]
pub enum Excite {
    Open(Kind),
    Track(String),
}

impl std::fmt::Display for Excite {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Excite::Open(k) => f.write_str(k.name()),
            Excite::Track(r) => write!(f, "pid:{r}"),
        }
    }
}

/// `--excite`'s parser: the kinds and `pid:NAME` for the named references are its possible
/// values (help and completions offer them); `pid:FILE` is accepted too.
#[derive(Clone)]
struct ExciteParser;

impl clap::builder::TypedValueParser for ExciteParser {
    type Value = Excite;

    fn parse_ref(
        &self,
        cmd: &clap::Command,
        arg: Option<&clap::Arg>,
        value: &std::ffi::OsStr,
    ) -> Result<Excite, clap::Error> {
        let s = value.to_string_lossy();
        if let Some(r) = s.strip_prefix("pid:") {
            return Ok(Excite::Track(r.to_string()));
        }
        Kind::from_name(&s).map(Excite::Open).ok_or_else(|| {
            use clap::error::{ContextKind, ContextValue, ErrorKind};
            let mut e = clap::Error::new(ErrorKind::InvalidValue).with_cmd(cmd);
            let arg = arg.map_or_else(|| "--excite".to_string(), |a| a.to_string());
            e.insert(ContextKind::InvalidArg, ContextValue::String(arg));
            e.insert(
                ContextKind::InvalidValue,
                ContextValue::String(s.to_string()),
            );
            let valid = Kind::ALL.iter().map(|k| k.name()).chain(["pid:REF"]);
            let valid = valid.map(str::to_string).collect();
            e.insert(ContextKind::ValidValue, ContextValue::Strings(valid));
            e
        })
    }

    fn possible_values(
        &self,
    ) -> Option<Box<dyn Iterator<Item = clap::builder::PossibleValue> + '_>> {
        // `pid:NAME` built once: clap's values are `&'static str`.
        static TRACK: std::sync::OnceLock<Vec<&'static str>> = std::sync::OnceLock::new();
        let track = TRACK.get_or_init(|| {
            Reference::NAMES
                .iter()
                .map(|n| &*Box::leak(format!("pid:{n}").into_boxed_str()))
                .collect()
        });
        Some(Box::new(
            Kind::ALL
                .iter()
                .map(|k| k.name())
                .chain(track.iter().copied())
                .map(clap::builder::PossibleValue::new),
        ))
    }
}

/// `--duration`: seconds in (0, 100000] (a value parser: anything else is a usage error).
fn duration(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 && v <= 1e5 => Ok(v),
        Ok(v) => Err(format!(
            "must be a number of seconds in (0, 100000], got {v}"
        )),
        Err(_) => Err(format!("`{s}` is not a number of seconds")),
    }
}

pub fn run(args: Args, quiet: bool) -> anyhow::Result<()> {
    let reference_file = match &args.excite {
        Excite::Track(r) if Reference::named(r).is_none() => Some(std::path::Path::new(r)),
        _ => None,
    };
    crate::cmd::io::check_outputs(
        &[
            reference_file,
            args.gains.as_deref(),
            args.plant.plant.as_deref(),
        ],
        &[args.out.output.as_deref()],
    )?;
    // Refused before any work when the format cannot be told.
    args.out.output_format()?;
    let cfg = args.plant.load()?;
    let mut plant = SimArm::new(&cfg, args.seed);
    let dt = plant.control_period();

    let (mut driver, natural) = match &args.excite {
        Excite::Track(r) => {
            let reference = Reference::resolve(r).map_err(|e| match e {
                ReferenceError::Unknown(_) => anyhow!("--excite pid:{r}: {e}"),
                e => anyhow!(e),
            })?;
            let natural = reference.duration();
            let gains = match &args.gains {
                Some(path) => pid::read_gains(path)?,
                None => pid::hand_tuned(),
            };
            let pid =
                Pid::new(gains, plant.pressure_range(), dt).with_dither(args.dither, args.seed);
            (
                Driver::Track {
                    pid: Box::new(pid),
                    reference,
                },
                natural,
            )
        }
        &Excite::Open(_) if args.dither > 0.0 => {
            bail!(
                "--dither needs a closed-loop excitation (pid:REF), got {}",
                args.excite
            )
        }
        &Excite::Open(kind) => {
            let d = args.duration.unwrap_or(60.0);
            let e = Excitation::new(kind, d, args.seed);
            (Driver::OpenLoop(e), None)
        }
    };
    let duration = args.duration.or(natural).unwrap_or(60.0);
    if !(duration.is_finite() && duration > 0.0 && duration <= 1e5) {
        bail!("--duration must be a number of seconds in (0, 100000], got {duration}");
    }
    let steps = (duration / dt).round().max(1.0) as usize;

    let bar = crate::progress::bar(steps as u64, quiet, "record");
    let mut table = pam::control::run(&mut plant, &mut driver, steps, |k| {
        bar.set_position(k as u64)
    });
    bar.finish_and_clear();

    crate::cmd::io::stamp_plant_run(&mut table, &cfg, dt, args.seed);
    table
        .meta
        .insert("excitation".into(), args.excite.to_string());
    table.push_provenance(&command_line());

    args.out.write(&table)?;
    if !quiet {
        eprintln!(
            "pam: recorded {} rows ({duration} s at {} Hz, excitation {}, plant {}) to {}",
            table.nrows(),
            1.0 / dt,
            args.excite,
            args.plant
                .plant
                .as_ref()
                .map_or(cfg.preset.clone(), |p| p.display().to_string()),
            args.out.name()
        );
    }
    Ok(())
}
