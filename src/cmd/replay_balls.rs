//! `pam replay-balls`: recorded ball flights read (JSON folders or ball tables), their
//! variability reported as the thesis's Fig. 4.2, the drag fitted, a launcher model fitted
//! and new flights drawn from it, compared with the recorded ones where the robot hits.
//!
//! ```text
//! pam replay-balls FLIGHTS.. [--hitting-plane Y] [--fit-drag | --drag-coefficient CD]
//!                  [--simulate N [--seed S] [--permutations P]] [--format text|json]
//!                  [-o FLIGHTS.parquet|.mcap|.csv] [--plot FIG.svg|FIG.png]
//! ```

use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail};
use serde::Serialize;

use crate::cmd::args::{PlantArgs, ReportFormat, TableFormat, TaskArg};
use crate::cmd::io::{check_outputs, command_line, plot_is_png, write_plot};
use pam::data::ColumnData;
use pam::plant::{Plant, SimArm};
use pam::report::svg::PALETTE;
use pam::report::{Figure, Marker, Panel, Points, Series};
use pam::rng::Rng;
use pam::world::ball::{BallState, Flight, World, RECORDED_DRAG_COEFFICIENT};
use pam::world::episode::{Episode, EpisodeConfig};
use pam::world::fit::{fit_bounce, fit_flights, fit_start, START_SAMPLE};
use pam::world::flights::{flights_to_table, RecordedFlight, FLIGHT_PERIOD};
use pam::world::kinematics::Arm;
use pam::world::spread::{
    crossing, crossing_points, energy_test, launch_at, simulate, spread, time_profile, Launch,
    Launcher, Spread, TwoSample,
};
use pam::world::trace::Trace;

/// Replay recorded table-tennis ball flights: their spread (Fig. 4.2), drag and launcher.
///
/// FLIGHTS are folders of JSON flights in the layout of the group's recordings
/// (`{"ob": [[x, y, z, vx, vy, vz], ...]}`, 100 Hz; pam ships 20 in datasets/ball-flights),
/// single JSON flights, or ball tables (.parquet, .mcap, .csv with t, ball_x, ball_y,
/// ball_z, ball_vx, ball_vy, ball_vz and optionally a flight label: datasets/README.md). The
/// tail of a flight where tracking was lost (zero velocities) is dropped.
///
/// The report gives the spread of the launch states (each flight's state where it crosses
/// the launch plane, a plane of constant y in front of the launcher, on its path fitted to
/// its positions up to the bounce with the drag in force), of the first bounces and of where the balls cross the robot's hitting plane (a plane of
/// constant y, by default through the arm's base), and the mean and spread of the
/// positions against time (Fig. 4.2 a-c).
///
/// --fit-drag fits each flight's drag to its positions before the bounce and reports their
/// random-effects mean; the launcher then also draws each ball's drag and its first
/// bounce's restitution and tangential factor, fitted per flight (they differ from ball to
/// ball, as the spins that the flight model lacks do). --simulate N fits a launcher model
/// (a Gaussian over the launch states), draws N launches with --seed, flies them in the world of the episode (drag, table bounce with
/// restitution, net, floor) and reports their spread beside the recorded one, with an
/// energy-distance two-sample test of the crossings (x, z, time) at the hitting plane and
/// its permutation p-value. -o writes the simulated flights (or, without --simulate, the
/// recorded ones as read) as a ball table.
#[derive(Debug, clap::Args)]
#[command(after_help = "Examples:
  pam replay-balls datasets/ball-flights
  pam replay-balls datasets/ball-flights --fit-drag --format json | jq .drag
  pam replay-balls datasets/ball-flights --simulate 200 --seed 1 -o simulated.parquet --plot fig-4-2.svg
  pam replay-balls datasets/ball-flights -o flights.mcap     # the JSON flights as one ball table")]
pub struct Args {
    /// Folders of JSON flights, JSON flights, or ball tables.
    #[arg(required = true, value_name = "FLIGHTS")]
    pub inputs: Vec<PathBuf>,
    /// y of the robot's hitting plane (m, table frame; default: the arm's base, 0.1175).
    #[arg(long, value_name = "Y", allow_negative_numbers = true)]
    pub hitting_plane: Option<f64>,
    /// y of the launch plane, where the launch states are taken (m; default: the median of
    /// the flights' third samples, about 10 cm in front of the launcher).
    #[arg(long, value_name = "Y", allow_negative_numbers = true)]
    pub launch_plane: Option<f64>,
    /// Fit the drag to each flight (by Levenberg-Marquardt on its positions before the first
    /// bounce); the simulated balls fly with drags and bounce with restitutions drawn with
    /// their launches.
    #[arg(long, conflicts_with = "drag_coefficient")]
    pub fit_drag: bool,
    /// The drag coefficient of the simulated balls (the ITTF ball: 40 mm, 2.7 g). The
    /// default was fitted to the 20 shipped flights (0.384 +- 0.007).
    #[arg(long, value_name = "CD", value_parser = crate::cmd::args::non_negative)]
    pub drag_coefficient: Option<f64>,
    /// Draw N flights from the launcher model fitted to the flights read.
    #[arg(long, value_name = "N", value_parser = crate::cmd::args::count)]
    pub simulate: Option<usize>,
    /// Seed of the launches, of the test's permutations and of the arm's sensor noise in
    /// --episodes: same seed, same bytes.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Permutations of the two-sample test.
    #[arg(long, value_name = "P", default_value_t = 999, value_parser = crate::cmd::args::count)]
    pub permutations: usize,
    /// The report's format (on stdout).
    #[arg(long = "report-format", value_enum, default_value_t = ReportFormat::Text)]
    pub report_format: ReportFormat,
    /// Write the flights as a ball table (.parquet, .mcap, .csv): the simulated ones with
    /// --simulate, else the recorded ones as read.
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// The format of -o and --episodes (default: from the extension).
    #[arg(long, value_enum)]
    pub format: Option<TableFormat>,
    /// Figure (.svg or .png): top and side views of the flights with the table, the
    /// bounces and the crossings of the hitting plane; the mean and spread against time.
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,
    /// Input format of ball tables (default: from the extension, else sniffed).
    #[arg(long, value_enum)]
    pub input_format: Option<TableFormat>,
    /// Replay each flight (the simulated ones with --simulate) in the episode of the
    /// thesis's Algorithm 2 against the simulated arm at rest (its desired pressures held)
    /// and write the episodes as one time series (.parquet, .mcap, .csv): the contract's
    /// columns, the ball's and the racket's (`/pam/ball` and `/pam/racket` in MCAP, for
    /// Foxglove), hit, reward, episode.
    #[arg(long, value_name = "FILE", help_heading = "Episodes")]
    pub episodes: Option<PathBuf>,
    /// With --episodes: top and side views of the ball's and the racket's paths of the
    /// first 10 episodes (.svg or .png).
    #[arg(
        long,
        value_name = "FILE",
        requires = "episodes",
        help_heading = "Episodes"
    )]
    pub episode_plot: Option<PathBuf>,
    /// With --episodes: the task whose reward the episodes get (Eqs. 4.3 and 4.4).
    #[arg(long, value_enum, default_value_t = TaskArg::Return, help_heading = "Episodes")]
    pub task: TaskArg,
    #[command(flatten, next_help_heading = "Episodes: the arm")]
    pub plant: PlantArgs,
}

/// A set of flights in a figure: its label, the flights and their launches.
type FlightSet<'a> = (&'a str, &'a [RecordedFlight], &'a [Option<Launch>]);

/// Flights of one input, each with its name.
type Named = Vec<(String, RecordedFlight)>;

/// Reads one input: a folder of JSON flights, a JSON flight, or a ball table.
fn read_input(path: &Path, format: Option<TableFormat>) -> anyhow::Result<Named> {
    Ok(pam::world::flights::read_flight_set(
        path,
        format.map(Into::into),
    )?)
}

#[derive(Debug, Serialize)]
struct DragReport {
    /// Mean drag coefficient over the flights fitted and its standard error.
    coefficient: f64,
    standard_error: f64,
    flights: usize,
    /// RMS distance of the fitted paths from the recorded positions (m): smallest, largest.
    path_rms: [f64; 2],
    per_flight: Vec<FlightDrag>,
}

/// One flight's drag fit.
#[derive(Debug, Serialize)]
struct FlightDrag {
    flight: String,
    coefficient: f64,
    /// Within the flight, from the fit's curvature.
    standard_error: f64,
    /// Samples fitted and the fitted path's RMS distance from them (m).
    samples: usize,
    path_rms: f64,
}

#[derive(Debug, Serialize)]
struct Report {
    inputs: Vec<String>,
    flights: usize,
    /// Samples dropped where tracking was lost, and around jumps of the position (samples
    /// missing), over all flights.
    dropped_samples: usize,
    skipped_samples: usize,
    /// The drag coefficient the launches were fitted and the balls flown with.
    drag_coefficient: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    drag_fit: Option<DragReport>,
    hitting_plane: f64,
    recorded: Spread,
    #[serde(skip_serializing_if = "Option::is_none")]
    simulated: Option<Simulated>,
}

#[derive(Debug, Serialize)]
struct Simulated {
    seed: u64,
    launcher: Launcher,
    spread: Spread,
    /// Recorded against simulated crossings of the hitting plane: x, z, t (scaled).
    test: TwoSample,
}

fn summary_line(label: &str, unit: &str, s: &pam::world::spread::Summary, scale: f64) -> String {
    format!(
        "  {label:<6} {:>8.3} +- {:.3} {unit}  [{:.3}, {:.3}]\n",
        s.mean * scale,
        s.std * scale,
        s.min * scale,
        s.max * scale
    )
}

fn spread_text(s: &Spread, launch_note: &str) -> String {
    let mut out = format!(
        "launch states at y = {:.3} m ({} flights{launch_note}): mean +- std [min, max]\n",
        s.launch_plane, s.launch[0].n
    );
    for (i, name) in ["x", "y", "z", "vx", "vy", "vz"].iter().enumerate() {
        let unit = if i < 3 { "m" } else { "m/s" };
        out += &summary_line(name, unit, &s.launch[i], 1.0);
    }
    out += &format!(
        "first bounce ({} flights): spread along y {:.2} m (max - min)\n",
        s.bounce[0].n,
        s.bounce[1].max - s.bounce[1].min
    );
    out += &summary_line("x", "m", &s.bounce[0], 1.0);
    out += &summary_line("y", "m", &s.bounce[1], 1.0);
    out += &format!(
        "hitting plane y = {:.4} m ({} of {} flights reach it after a launch): spread {:.2} m in x, {:.2} m in z, {:.0} ms in time (max - min)\n",
        s.plane,
        s.crossing[0].n,
        s.flights,
        s.crossing[0].max - s.crossing[0].min,
        s.crossing[1].max - s.crossing[1].min,
        1e3 * (s.crossing[2].max - s.crossing[2].min),
    );
    out += &summary_line("x", "m", &s.crossing[0], 1.0);
    out += &summary_line("z", "m", &s.crossing[1], 1.0);
    out += &summary_line("t", "s", &s.crossing[2], 1.0);
    out
}

fn text_report(r: &Report, profile: &pam::world::spread::TimeProfile) -> String {
    let mut out = format!(
        "{} flights from {} (samples dropped: {} where tracking was lost at the end, {} around jumps)\n",
        r.flights,
        r.inputs.join(", "),
        r.dropped_samples,
        r.skipped_samples
    );
    match &r.drag_fit {
        Some(d) => {
            let cds = d.per_flight.iter().map(|f| f.coefficient);
            let (lo, hi) = (
                cds.clone().fold(f64::INFINITY, f64::min),
                cds.fold(f64::NEG_INFINITY, f64::max),
            );
            out += &format!(
                "drag coefficient per flight {lo:.3}-{hi:.3} (the report's JSON lists each with its standard error)\n"
            );
            out += &format!(
                "drag coefficient {:.4} +- {:.4} (standard error; fitted to {} flights before their bounce, paths {:.1}-{:.1} cm RMS)\n",
                d.coefficient,
                d.standard_error,
                d.flights,
                1e2 * d.path_rms[0],
                1e2 * d.path_rms[1]
            )
        }
        None => out += &format!("drag coefficient {} (given)\n", r.drag_coefficient),
    }
    out += &spread_text(
        &r.recorded,
        ", each path fitted to its positions before the bounce",
    );
    out += "positions against time since the launch (Fig. 4.2 a-c): t (s), flights, mean +- std of x, y, z (m)\n";
    for k in (0..profile.t.len()).step_by(10) {
        out += &format!(
            "  {:>4.2} {:>4}  x {:>6.3} +- {:.3}  y {:>6.3} +- {:.3}  z {:>6.3} +- {:.3}\n",
            profile.t[k],
            profile.n[k],
            profile.mean[k][0],
            profile.std[k][0],
            profile.mean[k][1],
            profile.std[k][1],
            profile.mean[k][2],
            profile.std[k][2]
        );
    }
    if let Some(s) = &r.simulated {
        out += &format!(
            "\nsimulated: {} flights drawn from the launcher (a Gaussian over the {} launches' {}, seed {})\n",
            s.spread.flights,
            s.launcher.flights,
            s.launcher.dims.join(" "),
            s.seed
        );
        out += &spread_text(&s.spread, "");
        let verdict = if s.test.p_value < 0.05 {
            "the crossings differ (p < 0.05)"
        } else {
            "no difference detected at the 5 % level"
        };
        out += &format!(
            "two-sample test at the hitting plane (x, z, t; energy distance, {} recorded against {} simulated): statistic {:.3}, p = {:.3} ({} permutations): {verdict}\n",
            s.test.n[0], s.test.n[1], s.test.statistic, s.test.p_value, s.test.permutations
        );
    }
    out
}

fn figure(
    world: &World,
    plane: f64,
    sets: &[FlightSet],
    profile: &pam::world::spread::TimeProfile,
) -> Figure {
    let mut fig = Figure::new("pam replay-balls: ball flights (Fig. 4.2)");
    let (table_top, table_side, net, _) = pam::report::table_lines(world);
    let mut top = Panel::new("top view", "y (m)", "x (m)");
    let mut side = Panel::new("side view", "y (m)", "z (m)");
    top.series.push(table_top);
    side.series.push(table_side);
    side.series.push(net);
    side.series.last_mut().expect("pushed").dash = Some(0);
    for (si, (label, flights, launches)) in sets.iter().enumerate() {
        let colour = Some(PALETTE[si % PALETTE.len()].to_string());
        // At most 60 paths a set: more only darken the figure.
        for (k, f) in flights.iter().take(60).enumerate() {
            let name = if k == 0 {
                label.to_string()
            } else {
                String::new()
            };
            let y: Vec<f64> = f.states.iter().map(|s| s.p[1]).collect();
            for (panel, c) in [(&mut top, 0), (&mut side, 2)] {
                let mut s =
                    Series::new(&name, y.clone(), f.states.iter().map(|s| s.p[c]).collect());
                s.colour = colour.clone();
                s.width = Some(0.6);
                s.dash = Some(0);
                panel.series.push(s);
            }
        }
        let bounces: Vec<[f64; 3]> = flights
            .iter()
            .filter_map(|f| f.first_bounce().map(|k| f.states[k].p))
            .collect();
        let cross = crossing_points(flights, launches, plane);
        let marker = if si == 0 {
            Marker::Circle
        } else {
            Marker::Diamond
        };
        top.points.push(Points {
            name: format!("{label}: first bounces"),
            x: bounces.iter().map(|p| p[1]).collect(),
            y: bounces.iter().map(|p| p[0]).collect(),
            marker,
            ..Points::default()
        });
        side.points.push(Points {
            name: format!("{label}: at the hitting plane"),
            x: cross.iter().map(|_| plane).collect(),
            y: cross.iter().map(|c| c[1]).collect(),
            marker,
            ..Points::default()
        });
    }
    let (lo, hi) = (world.table.x[0] - 0.3, world.table.x[1] + 0.3);
    let mut p = Series::new("hitting plane", vec![plane, plane], vec![lo, hi]);
    p.dash = Some(1);
    p.colour = Some("#000000".into());
    top.series.push(p);
    fig.panels.push(top);
    fig.panels.push(side);
    for (c, name) in ["x", "y", "z"].iter().enumerate() {
        let mut panel = Panel::new(
            &format!("{name} against time: mean +- std over the recorded flights (Fig. 4.2)"),
            "t since the launch (s)",
            &format!("{name} (m)"),
        );
        let m: Vec<f64> = profile.mean.iter().map(|v| v[c]).collect();
        let s: Vec<f64> = profile.std.iter().map(|v| v[c]).collect();
        panel
            .series
            .push(Series::new("mean", profile.t.clone(), m.clone()));
        for (label, sign) in [("mean +- std", 1.0), ("", -1.0)] {
            let mut band = Series::new(
                label,
                profile.t.clone(),
                m.iter().zip(&s).map(|(a, b)| a + sign * b).collect(),
            );
            band.colour = Some(PALETTE[0].to_string());
            band.dash = Some(1);
            panel.series.push(band);
        }
        fig.panels.push(panel);
    }
    fig
}

/// The ball's and the racket's paths of the first 10 episodes, from above and from the
/// side, with the table, the hits and the target b_des.
fn episode_figure(
    cfg: &EpisodeConfig,
    table: &pam::data::Table,
    episodes: &[std::ops::Range<usize>],
) -> Figure {
    let mut fig = Figure::new("pam replay-balls: episodes, the ball and the racket");
    let (table_top, table_side, net, _) = pam::report::table_lines(&cfg.world);
    let mut top = Panel::new("top view", "y (m)", "x (m)");
    let mut side = Panel::new("side view", "y (m)", "z (m)");
    top.series.push(table_top);
    side.series.push(table_side);
    side.series.push(net);
    side.series.last_mut().expect("pushed").dash = Some(0);
    let col = |c: &str| table.f64(c).expect("an episode table");
    let hit = match table.column("hit").map(|c| &c.data) {
        Some(ColumnData::Bool(h)) => h.clone(),
        _ => vec![false; table.nrows()],
    };
    let mut hits = Vec::new();
    for (k, r) in episodes.iter().take(10).enumerate() {
        for (who, colour) in [("ball", PALETTE[0]), ("racket", PALETTE[1])] {
            let name = if k == 0 {
                who.to_string()
            } else {
                String::new()
            };
            let y = col(&format!("{who}_y"))[r.clone()].to_vec();
            for (panel, c) in [(&mut top, "x"), (&mut side, "z")] {
                let mut s = Series::new(
                    &name,
                    y.clone(),
                    col(&format!("{who}_{c}"))[r.clone()].to_vec(),
                );
                s.colour = Some(colour.to_string());
                s.width = Some(0.8);
                s.dash = Some(0);
                panel.series.push(s);
            }
        }
        if let Some(i) = r.clone().find(|&i| hit[i]) {
            hits.push(i);
        }
    }
    for (panel, c) in [(&mut top, "ball_x"), (&mut side, "ball_z")] {
        if hits.is_empty() {
            break;
        }
        panel.points.push(Points {
            name: "hits".into(),
            x: hits.iter().map(|&i| col("ball_y")[i]).collect(),
            y: hits.iter().map(|&i| col(c)[i]).collect(),
            marker: Marker::Diamond,
            ..Points::default()
        });
    }
    top.points.push(Points {
        name: "b_des".into(),
        x: vec![cfg.target[1]],
        y: vec![cfg.target[0]],
        marker: Marker::Circle,
        ..Points::default()
    });
    fig.panels.push(top);
    fig.panels.push(side);
    fig
}

/// Writes a table of this command with the drag coefficient in force and its provenance.
fn write_stamped(
    table: &mut pam::data::Table,
    path: &Path,
    format: pam::data::Format,
    cd: f64,
) -> anyhow::Result<()> {
    table
        .meta
        .insert("drag_coefficient".into(), format!("{cd}"));
    table.push_provenance(&command_line());
    Ok(pam::data::write_table(table, Some(path), Some(format))?)
}

pub fn run(args: Args, quiet: bool) -> anyhow::Result<()> {
    let inputs: Vec<Option<&Path>> = args.inputs.iter().map(|p| Some(p.as_path())).collect();
    check_outputs(
        &inputs,
        &[
            args.output.as_deref(),
            args.plot.as_deref(),
            args.episodes.as_deref(),
            args.episode_plot.as_deref(),
        ],
    )?;
    let png = plot_is_png(&args.plot)?;
    let episode_png = plot_is_png(&args.episode_plot)
        .map_err(|e| anyhow!("{}", e.to_string().replace("--plot", "--episode-plot")))?;
    if args.episodes.as_ref().is_some_and(|p| p.as_os_str() == "-") {
        bail!("--episodes -: the report goes to stdout; write the episodes to a file");
    }
    if args.output.as_ref().is_some_and(|p| p.as_os_str() == "-") {
        bail!("-o -: the report goes to stdout; write the flights to a file");
    }
    let format = args.format.map(pam::data::Format::from);
    let episodes_format = match &args.episodes {
        Some(p) => Some(pam::data::output_format(Some(p), format)?),
        None => None,
    };
    let out_format = match &args.output {
        Some(p) => Some(pam::data::output_format(Some(p), format)?),
        None => None,
    };
    // Everything a later output needs is read before the first is written.
    let arm_cfg = match &args.episodes {
        Some(_) => Some(args.plant.load()?),
        None => None,
    };
    let plane = args.hitting_plane.unwrap_or(Arm::pamy1().base[1]);
    if !plane.is_finite() {
        bail!("--hitting-plane must be a finite y in metres, got {plane}");
    }

    let mut named: Named = Vec::new();
    for p in &args.inputs {
        named.extend(read_input(p, args.input_format)?);
    }
    let flights: Vec<RecordedFlight> = named.iter().map(|(_, f)| f.clone()).collect();
    let reaching = flights
        .iter()
        .filter(|f| crossing(&f.states, plane).is_some())
        .count();
    if reaching == 0 {
        bail!(
            "{}: no flight reaches the robot's hitting plane y = {plane} m (the balls must fly towards -y past it)",
            args.inputs[0].display()
        );
    }

    let mut world = World::recorded();
    // With --fit-drag, each flight's start (at START_SAMPLE) and drag k.
    let mut own: Vec<Option<(BallState, f64)>> = vec![None; flights.len()];
    let drag_fit = if args.fit_drag {
        let fit = fit_flights(&flights, false).ok_or_else(|| {
            anyhow!("--fit-drag: no flight has 12 samples or more before a bounce")
        })?;
        for (&i, f) in fit.fitted.iter().zip(&fit.flights) {
            own[i] = Some((f.start, f.drag));
        }
        let (cd, se) = fit.drag_coefficient();
        let rms = fit.flights.iter().map(|f| f.rms);
        let per_k = Flight::with_drag_coefficient(1.0).drag;
        let per_flight = fit
            .fitted
            .iter()
            .zip(&fit.flights)
            .map(|(&i, f)| FlightDrag {
                flight: named[i].0.clone(),
                coefficient: f.drag / per_k,
                standard_error: f.drag_se / per_k,
                samples: f.samples,
                path_rms: f.rms,
            })
            .collect();
        Some(DragReport {
            per_flight,
            coefficient: cd,
            standard_error: se,
            flights: fit.flights.len(),
            path_rms: [
                rms.clone().fold(f64::INFINITY, f64::min),
                rms.fold(0.0, f64::max),
            ],
        })
    } else {
        None
    };
    let cd = drag_fit.as_ref().map_or(
        args.drag_coefficient.unwrap_or(RECORDED_DRAG_COEFFICIENT),
        |d| d.coefficient,
    );
    world.flight = Flight::with_drag_coefficient(cd);

    // Each flight's start fitted to its positions (with its own drag under --fit-drag, else
    // the drag in force), then followed to the launch plane.
    let starts: Vec<Option<(BallState, f64)>> = if args.fit_drag {
        own
    } else {
        flights
            .iter()
            .map(|f| Some((fit_start(f, &world.flight)?, world.flight.drag)))
            .collect()
    };
    let launch_plane = match args.launch_plane {
        Some(y) => y,
        None => {
            let mut ys: Vec<f64> = starts.iter().flatten().map(|s| s.0.p[1]).collect();
            ys.sort_by(f64::total_cmp);
            if ys.is_empty() {
                bail!(
                    "{}: no flight has a bounce after 12 samples or more, so none can be fitted",
                    args.inputs[0].display()
                );
            }
            ys[ys.len() / 2]
        }
    };
    let t_start = START_SAMPLE as f64 * FLIGHT_PERIOD;
    let launches: Vec<Option<Launch>> = starts
        .iter()
        .map(|s| {
            let (start, k) = (*s)?;
            let flight = Flight {
                drag: k,
                ..world.flight
            };
            launch_at(&start, t_start, &flight, launch_plane)
        })
        .collect();
    // With --fit-drag the launcher also draws each ball's drag and its first bounce's
    // restitution and tangential factor (spin, which the flight model lacks, changes them
    // from ball to ball), where the bounce can be fitted.
    let mut launch_states: Vec<BallState> = Vec::new();
    let mut extras: Vec<(&'static str, Vec<f64>)> = if args.fit_drag {
        vec![("k", Vec::new()), ("e_n", Vec::new()), ("e_t", Vec::new())]
    } else {
        Vec::new()
    };
    for ((f, s), l) in flights.iter().zip(&starts).zip(&launches) {
        let (Some((_, k)), Some(l)) = (s, l) else {
            continue;
        };
        if args.fit_drag {
            let Some(b) = fit_bounce(f, &world.table) else {
                continue;
            };
            extras[0].1.push(*k);
            extras[1].1.push(b.restitution());
            extras[2].1.push(b.tangential());
        }
        launch_states.push(l.state);
    }
    let recorded = spread(&flights, &launches, launch_plane, plane);
    let profile = time_profile(&flights, &launches, 3);

    let simulated = match args.simulate {
        None => None,
        Some(n) => {
            let launcher = Launcher::fit(&launch_states, &extras).ok_or_else(|| {
                anyhow!(
                    "--simulate: {} flights could be fitted (a bounce after 12 samples or more); a launcher needs 2",
                    launch_states.len()
                )
            })?;
            let mut rng = Rng::stream(args.seed, 1);
            let until = plane - 0.6;
            let sims: Vec<RecordedFlight> = (0..n)
                .map(|_| {
                    let draw = launcher.sample(&mut rng);
                    let mut w = world;
                    if let [k, e_n, e_t] = draw.extra[..] {
                        w.flight.drag = k.max(0.0);
                        w.table.restitution = e_n.clamp(0.0, 1.0);
                        w.table.tangential = e_t.clamp(0.0, 1.0);
                    }
                    simulate(&w, draw.state, until, 400)
                })
                .collect();
            let sim_launches: Vec<Option<Launch>> = sims
                .iter()
                .map(|f| {
                    Some(Launch {
                        state: f.states[0],
                        t: 0.0,
                    })
                })
                .collect();
            let spread_sim = spread(&sims, &sim_launches, launch_plane, plane);
            let a = crossing_points(&flights, &launches, plane);
            let b = crossing_points(&sims, &sim_launches, plane);
            let test = energy_test(&a, &b, args.permutations, &mut Rng::stream(args.seed, 2))
                .ok_or_else(|| {
                    anyhow!(
                        "--simulate: {} recorded and {} simulated flights reach the hitting plane; the test needs 2 of each",
                        a.len(),
                        b.len()
                    )
                })?;
            Some((
                sims,
                sim_launches,
                Simulated {
                    seed: args.seed,
                    launcher,
                    spread: spread_sim,
                    test,
                },
            ))
        }
    };

    let report = Report {
        inputs: args
            .inputs
            .iter()
            .map(|p| p.display().to_string())
            .collect(),
        flights: flights.len(),
        dropped_samples: flights.iter().map(|f| f.dropped).sum(),
        skipped_samples: flights.iter().map(|f| f.skipped).sum(),
        drag_coefficient: cd,
        drag_fit,
        hitting_plane: plane,
        recorded,
        simulated: simulated.as_ref().map(|(_, _, s)| s).map(|s| Simulated {
            seed: s.seed,
            launcher: s.launcher.clone(),
            spread: s.spread.clone(),
            test: s.test,
        }),
    };
    let text = match args.report_format {
        ReportFormat::Json => serde_json::to_string_pretty(&report)? + "\n",
        ReportFormat::Text => text_report(&report, &profile),
    };

    if let (Some(path), Some(out_format)) = (&args.output, out_format) {
        let (set, what): (Vec<&[BallState]>, &str) = match &simulated {
            Some((sims, _, _)) => (
                sims.iter().map(|f| f.states.as_slice()).collect(),
                "simulated",
            ),
            None => (
                flights.iter().map(|f| f.states.as_slice()).collect(),
                "recorded",
            ),
        };
        let mut table = flights_to_table(&set);
        table.meta.insert("flights".into(), what.into());
        if simulated.is_some() {
            table.meta.insert(
                pam::data::table::meta_keys::SEED.into(),
                args.seed.to_string(),
            );
        }
        write_stamped(&mut table, path, out_format, cd)?;
        if !quiet {
            eprintln!(
                "pam: wrote {} {what} flights ({} rows) to {}",
                set.len(),
                table.nrows(),
                path.display()
            );
        }
    }
    if let (Some(path), Some(format)) = (&args.episodes, episodes_format) {
        let set: &[RecordedFlight] = match &simulated {
            Some((sims, _, _)) => sims,
            None => &flights,
        };
        let cfg = arm_cfg.as_ref().expect("loaded with --episodes");
        let mut episode = EpisodeConfig::recorded(args.task.task());
        episode.world = world;
        let mut trace = Trace::new();
        let mut paths = Vec::new();
        let mut hits = 0;
        for (i, f) in set.iter().enumerate() {
            let arm = SimArm::new(cfg, args.seed.wrapping_add(i as u64));
            let mut ep = Episode::with_flight(&episode, arm, f);
            let first = trace.nrows();
            trace.run(&mut ep, |_| [0.0; 8]);
            hits += usize::from(ep.hit().is_some());
            paths.push(first..trace.nrows());
        }
        let mut table = trace.to_table();
        let dt = SimArm::new(cfg, 0).control_period();
        crate::cmd::io::stamp_plant_run(&mut table, cfg, dt, args.seed);
        write_stamped(&mut table, path, format, cd)?;
        if !quiet {
            eprintln!(
                "pam: wrote {} episodes ({} rows, {hits} with a hit) of the arm at rest to {}",
                set.len(),
                table.nrows(),
                path.display()
            );
        }
        if let Some(p) = &args.episode_plot {
            write_plot(p, &episode_figure(&episode, &table, &paths), episode_png)?;
        }
    }
    if let Some(p) = &args.plot {
        let mut sets: Vec<FlightSet> = vec![("recorded", flights.as_slice(), launches.as_slice())];
        if let Some((sims, sim_launches, _)) = &simulated {
            sets.push(("simulated", sims.as_slice(), sim_launches.as_slice()));
        }
        write_plot(p, &figure(&world, plane, &sets, &profile), png)?;
    }
    crate::cmd::io::write_text(&None, &text)
}
