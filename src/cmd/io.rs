//! What every subcommand does at its edges: refuse outputs that would destroy an input
//! before any work, tell an output's format, write a text, table or figure whole, name
//! inputs and outputs in messages, and record the command line for provenance.

use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context};

use pam::data::Format;

/// Refuses, before any work, outputs that would destroy an input or each other (the same
/// file), read-only outputs and directories (see `pam::data::output`). `None` and `-` are
/// the standard streams.
pub fn check_outputs(inputs: &[Option<&Path>], outputs: &[Option<&Path>]) -> anyhow::Result<()> {
    let inputs: Vec<_> = inputs.iter().flatten().copied().collect();
    let outputs: Vec<_> = outputs.iter().flatten().copied().collect();
    Ok(pam::data::check_outputs(&inputs, &outputs)?)
}

/// The format of a table output (`pam::data::output_format`), refused before any work when
/// it cannot be told or when it is binary and stdout is a terminal.
pub fn table_output(path: &Option<PathBuf>, flag: Option<Format>) -> anyhow::Result<Format> {
    Ok(pam::data::output_format(path.as_deref(), flag)?)
}

/// Whether `--plot FILE` asks for PNG (else SVG); any other extension is refused up front.
pub fn plot_is_png(plot: &Option<PathBuf>) -> anyhow::Result<bool> {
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
pub fn write_plot(path: &Path, fig: &pam::report::Figure, png: bool) -> anyhow::Result<()> {
    let svg = fig.to_svg();
    let bytes = if png {
        pam::report::svg_to_png(&svg).map_err(|e| anyhow!("{}: {e}", path.display()))?
    } else {
        svg.into_bytes()
    };
    pam::data::write_file(path, &bytes).with_context(|| format!("{}: cannot write", path.display()))
}

/// The input's display name for messages.
pub fn input_name(p: &Option<PathBuf>) -> String {
    match p {
        Some(p) if p.as_os_str() != "-" => p.display().to_string(),
        _ => "<stdin>".to_string(),
    }
}

/// The output's display name for messages.
pub fn output_name(p: &Option<PathBuf>) -> String {
    match p {
        Some(p) if p.as_os_str() != "-" => p.display().to_string(),
        _ => "<stdout>".to_string(),
    }
}

/// Writes a text output (a model file, a report) whole to `path` (atomically), or to stdout
/// when it is `None` or `-`.
pub fn write_text(path: &Option<PathBuf>, text: &str) -> anyhow::Result<()> {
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

/// The command line as one string, shell-quoted where needed (for provenance).
pub fn command_line() -> String {
    std::env::args()
        .map(|a| {
            if !a.is_empty()
                && a.chars()
                    .all(|c| c.is_ascii_alphanumeric() || "-_./=:,@+".contains(c))
            {
                a
            } else {
                format!("'{}'", a.replace('\'', r"'\''"))
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// The ball set of `--balls` (folders of JSON flights, JSON flights or ball tables, as
/// `pam replay-balls` reads them), refused when no flight crosses y = `plane` (the arm's
/// base) towards the robot; with its CRC-32 over every state, bit for bit (what a resumed
/// run must see again).
pub fn read_ball_set(
    paths: &[PathBuf],
    plane: f64,
) -> anyhow::Result<(Vec<pam::world::flights::RecordedFlight>, String)> {
    let mut flights = Vec::new();
    for p in paths {
        flights.extend(
            pam::world::flights::read_flight_set(p, None)?
                .into_iter()
                .map(|(_, f)| f),
        );
    }
    if !flights
        .iter()
        .any(|f| pam::world::spread::crossing(&f.states, plane).is_some())
    {
        let names: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
        bail!(
            "{}: no flight reaches the robot (none crosses y = {plane} m, the arm's base, towards -y)",
            names.join(" ")
        );
    }
    let mut crc = crc32fast::Hasher::new();
    for f in &flights {
        for s in &f.states {
            for x in s.p.iter().chain(&s.v) {
                crc.update(&x.to_le_bytes());
            }
        }
        crc.update(b"|");
    }
    Ok((flights, format!("{:08x}", crc.finalize())))
}

/// Four per-joint values and their mean, as the reports print them.
/// What a table made on the simulated arm records of its making: the control period, the
/// plant configuration and the seed (`pam record`, `pam track-vrc`).
pub fn stamp_plant_run(
    table: &mut pam::data::Table,
    cfg: &pam::plant::PlantConfig,
    dt: f64,
    seed: u64,
) {
    use pam::data::table::meta_keys;
    table.meta.insert(meta_keys::DT.into(), format!("{dt}"));
    table.meta.insert(meta_keys::PLANT.into(), cfg.to_toml());
    table.meta.insert(meta_keys::SEED.into(), seed.to_string());
}

pub fn fmt4(v: &[f64; 4]) -> String {
    let mean = v.iter().sum::<f64>() / 4.0;
    format!(
        "{} (mean {mean:.4e})",
        v.iter()
            .map(|x| format!("{x:.4e}"))
            .collect::<Vec<_>>()
            .join(" ")
    )
}
