//! `pam eval-policy`: a policy of `pam train-ppo` judged on the table-tennis task of thesis
//! 4.3: hitting and returning rates (Table 4.2), landing points against b_des (Fig. 4.7),
//! the ball's largest speed after the hit (Fig. 4.6).
//!
//! ```text
//! pam eval-policy POLICY.json.. --balls SET.. [--episodes N] [--sampled] [--seed S]
//!                 [--report-format text|json] [--plot FIG.svg] [-o EPISODES.parquet|.mcap]
//!                 [--preset P | --plant FILE]
//! ```

use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context};

use crate::cmd::args::{PlantArgs, ReportFormat, TableFormat};
use crate::cmd::io::{check_outputs, command_line, plot_is_png, read_ball_set, write_plot};
use pam::data::ColumnData;
use pam::plant::{Plant, PlantConfig};
use pam::report::svg::PALETTE;
use pam::report::{Figure, Marker, Panel, Points, Series};
use pam::rl::eval::{evaluate, histogram, Actions, EpisodeResult, Summary};
use pam::rl::policy::PolicyFile;
use pam::world::episode::{EpisodeConfig, Task, ACTION_DIM, STATE_DIM};
use pam::world::trace::Trace;

/// Evaluate PPO policies on the table-tennis task: hit and return rates, landings, speeds.
///
/// Each policy plays --episodes episodes (default: one per flight) of the task it was
/// trained for, episode i replaying flight i mod n of --balls against the simulated arm
/// (Algorithm 2), with the policy's mean action or, with --sampled, actions drawn from it as
/// in training. The report gives per policy the hitting rate and the rate of returning to
/// the opponent's half with 95 % Wilson intervals beside the thesis's Table 4.2, the reward,
/// the ball's largest speed after the hit (Fig. 4.6) and the returned balls' landings against
/// b_des (Fig. 4.7); --plot draws the landings and the speed histograms; -o writes every
/// episode as one time series (the contract's columns with the ball's and the racket's,
/// `hit`, `reward`, `episode`, `policy`: the policy's place on the command line).
///
/// The arm is the one each policy was trained on (the plant in its file) unless --preset
/// or --plant is given.
#[derive(Debug, clap::Args)]
#[command(after_help = "Examples:
  pam eval-policy return.json --balls held-out/ --episodes 100 --seed 1
  pam eval-policy return.json smash.json --balls held-out/ --plot fig-4-6-4-7.svg --report-format json
  pam eval-policy return.json --balls held-out/ --episodes 10 -o episodes.mcap   # for Foxglove")]
pub struct Args {
    /// Policy files of `pam train-ppo`.
    #[arg(required = true, value_name = "POLICY")]
    pub policies: Vec<PathBuf>,
    /// The ball set: folders of JSON flights, JSON flights or ball tables.
    #[arg(long, required = true, num_args = 1.., value_name = "SET")]
    pub balls: Vec<PathBuf>,
    /// Episodes per policy (default: one per flight of the set).
    #[arg(long, value_name = "N", value_parser = crate::cmd::args::count)]
    pub episodes: Option<usize>,
    /// Draw the actions from the policy's Gaussian (default: its mean).
    #[arg(long)]
    pub sampled: bool,
    /// Seed of the arm's noise and of the sampled actions: same seed, same bytes.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The report's format (on stdout).
    #[arg(long = "report-format", value_enum, default_value_t = ReportFormat::Text)]
    pub report_format: ReportFormat,
    /// Figure (.svg or .png): the landing points against b_des (Fig. 4.7) and histograms of
    /// the ball's largest speed after the hit (Fig. 4.6), one colour per policy.
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,
    /// Write the episodes as one time series (.parquet, .mcap, .csv).
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// The format of -o (default: from the extension).
    #[arg(long, value_enum)]
    pub format: Option<TableFormat>,
    #[command(flatten, next_help_heading = "The arm (default: each policy's own)")]
    pub plant: PlantArgs,
}

/// The thesis's Table 4.2 (the real arm, real balls): trials, hitting rate, return rate.
fn thesis(task: Task) -> (usize, f64, f64) {
    match task {
        Task::Return => (107, 0.96, 0.75),
        Task::Smash => (128, 0.77, 0.29),
    }
}

/// One policy's evaluation.
struct Evaluated {
    name: String,
    task: Task,
    file: PolicyFile,
    arm: &'static str,
    results: Vec<EpisodeResult>,
    summary: Summary,
}

fn task_of(file: &PolicyFile, name: &str) -> anyhow::Result<Task> {
    match file.task.as_str() {
        "return" => Ok(Task::Return),
        "smash" => Ok(Task::Smash),
        other => bail!(
            "{name}: a policy for `{other}`; eval-policy plays the table-tennis tasks (return, smash)"
        ),
    }
}

/// The `--action-scale` the policy was trained with (1 when its file names none).
fn action_scale(file: &PolicyFile, path: &Path) -> anyhow::Result<f64> {
    match file.meta.get("action_scale") {
        None => Ok(1.0),
        Some(v) => v
            .parse::<f64>()
            .ok()
            .filter(|s| s.is_finite() && *s > 0.0)
            .ok_or_else(|| {
                anyhow!(
                    "{}: action_scale `{v}` is not a positive number",
                    path.display()
                )
            }),
    }
}

fn read_policy(path: &Path) -> anyhow::Result<(PolicyFile, Task, f64)> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).with_context(|| format!("{name}: cannot read"))?;
    let file = PolicyFile::parse(&text).map_err(|e| anyhow!("{name}: {e}"))?;
    file.check_space(STATE_DIM, ACTION_DIM)
        .map_err(|e| anyhow!("{name}: {e} (the table-tennis task's)"))?;
    let task = task_of(&file, &name)?;
    let scale = action_scale(&file, path)?;
    Ok((file, task, scale))
}

fn rate_line(what: &str, k: usize, n: usize, rate: f64, ci: (f64, f64), thesis: f64) -> String {
    format!(
        "  {what:<16} {rate:.3} ({k} of {n}; 95 % CI {:.3}-{:.3})   thesis {thesis:.2}\n",
        ci.0, ci.1
    )
}

fn text_report(
    evals: &[Evaluated],
    target: [f64; 2],
    actions: Actions,
    n_flights: usize,
) -> String {
    let mut out = String::new();
    let mode = match actions {
        Actions::Mean => "mean actions",
        Actions::Sampled => "sampled actions",
    };
    for e in evals {
        let s = &e.summary;
        let (trials, hit, ret) = thesis(e.task);
        out += &format!(
            "{}: {} task, {} updates ({} steps, seed {}); {} episodes over {n_flights} flights, {mode}, arm: {}\n",
            e.name,
            e.file.task,
            e.file.updates,
            e.file.updates * e.file.config.nsteps,
            e.file.seed,
            s.episodes,
            e.arm
        );
        out += &format!("  (thesis: Table 4.2, the real arm, {trials} real balls)\n");
        out += &rate_line(
            "hitting rate",
            s.hits,
            s.episodes,
            s.hit_rate,
            s.hit_rate_ci,
            hit,
        );
        out += &rate_line(
            "returned",
            s.returns,
            s.episodes,
            s.return_rate,
            s.return_rate_ci,
            ret,
        );
        if let Some(r) = s.reward {
            out += &format!(
                "  {:<16} mean {:.3} +- {:.3}, median {:.3}\n",
                "reward", r.mean, r.std, r.median
            );
        }
        match s.speed_after_hit {
            Some(v) => {
                out += &format!(
                    "  {:<16} mean {:.2} +- {:.2} m/s, median {:.2}, max {:.2} (the largest after the hit, Fig. 4.6)\n",
                    "ball speed", v.mean, v.std, v.median, v.max
                )
            }
            None => out += "  ball speed       no hit\n",
        }
        match (s.landing_mean, s.landing_std, s.miss_returned) {
            (Some(m), Some(sd), Some(miss)) => {
                out += &format!(
                    "  {:<16} x {:.3} +- {:.3} m, y {:.3} +- {:.3} m; distance to b_des ({}, {}) mean {:.3} m, median {:.3} (Fig. 4.7)\n",
                    "landings", m[0], sd[0], m[1], sd[1], target[0], target[1], miss.mean, miss.median
                )
            }
            _ => out += "  landings         no ball returned\n",
        }
    }
    out
}

#[derive(serde::Serialize)]
struct JsonEpisode {
    flight: usize,
    end: String,
    reward: f64,
    steps: usize,
    hit: bool,
    returned: bool,
    landing: Option<[f64; 3]>,
    speed_after_hit: Option<f64>,
}

#[derive(serde::Serialize)]
struct JsonPolicy<'a> {
    policy: &'a str,
    task: &'a str,
    updates: usize,
    steps: usize,
    seed: u64,
    arm: &'a str,
    summary: &'a Summary,
    thesis: serde_json::Value,
    episodes: Vec<JsonEpisode>,
}

fn json_report(
    evals: &[Evaluated],
    target: [f64; 2],
    actions: Actions,
    seed: u64,
    n_flights: usize,
) -> String {
    let policies: Vec<JsonPolicy> = evals
        .iter()
        .map(|e| {
            let (trials, hit, ret) = thesis(e.task);
            JsonPolicy {
                policy: &e.name,
                task: &e.file.task,
                updates: e.file.updates,
                steps: e.file.updates * e.file.config.nsteps,
                seed: e.file.seed,
                arm: e.arm,
                summary: &e.summary,
                thesis: serde_json::json!({
                    "trials": trials, "hit_rate": hit, "return_rate": ret
                }),
                episodes: e
                    .results
                    .iter()
                    .map(|r| JsonEpisode {
                        flight: r.flight,
                        end: format!("{:?}", r.end).to_lowercase(),
                        reward: r.reward,
                        steps: r.steps,
                        hit: r.hit.is_some(),
                        returned: r.returned,
                        landing: r.landing,
                        speed_after_hit: r.speed_after,
                    })
                    .collect(),
            }
        })
        .collect();
    let v = serde_json::json!({
        "command": command_line(),
        "actions": match actions { Actions::Mean => "mean", Actions::Sampled => "sampled" },
        "seed": seed,
        "flights": n_flights,
        "target": target,
        "policies": policies,
    });
    serde_json::to_string_pretty(&v).expect("plain data") + "\n"
}

/// Fig. 4.7 (the landings of the hit balls from above, with the table and b_des) and
/// Fig. 4.6 (histograms of the ball's largest speed after the hit), one colour per policy.
fn figure(evals: &[Evaluated], cfg: &EpisodeConfig) -> Figure {
    let mut fig =
        Figure::new("pam eval-policy: landings (Fig. 4.7) and speeds after the hit (Fig. 4.6)");
    let (table, _, _, net) = pam::report::table_lines(&cfg.world);
    let mut top = Panel::new(
        "landing points of the hit balls, from above",
        "y (m)",
        "x (m)",
    );
    top.series.push(table);
    top.series.push(net);
    // The points take the palette after the panel's series: the histograms match them.
    let colour = |k: usize| PALETTE[(top.series.len() + k) % PALETTE.len()].to_string();
    let colours: Vec<String> = (0..evals.len()).map(colour).collect();
    for e in evals {
        let land: Vec<[f64; 3]> = e.results.iter().filter_map(|r| r.landing).collect();
        top.points.push(Points {
            name: format!("{} ({})", e.name, e.file.task),
            x: land.iter().map(|p| p[1]).collect(),
            y: land.iter().map(|p| p[0]).collect(),
            ..Points::default()
        });
    }
    top.points.push(Points {
        name: "b_des".into(),
        x: vec![cfg.target[1]],
        y: vec![cfg.target[0]],
        marker: Marker::Diamond,
        ..Points::default()
    });
    let speeds: Vec<Vec<f64>> = evals
        .iter()
        .map(|e| e.results.iter().filter_map(|r| r.speed_after).collect())
        .collect();
    let top_speed = speeds.iter().flatten().copied().fold(0.0, f64::max);
    let width = 0.25;
    let bins = ((top_speed / width).ceil() as usize).max(1);
    let edges: Vec<f64> = (0..=bins).map(|k| k as f64 * width).collect();
    let mut hist = Panel::new(
        "largest ball speed after the hit",
        "speed (m/s)",
        "hits per bin of 0.25 m/s",
    );
    for (k, (e, v)) in evals.iter().zip(&speeds).enumerate() {
        let counts = histogram(v, &edges);
        let (mut x, mut y) = (vec![0.0], vec![0.0]);
        for (b, c) in counts.iter().enumerate() {
            x.extend([edges[b], edges[b + 1]]);
            y.extend([*c as f64; 2]);
        }
        x.push(edges[bins]);
        y.push(0.0);
        let mut s = Series::new(&format!("{} ({})", e.name, e.file.task), x, y);
        s.colour = Some(colours[k].clone());
        hist.series.push(s);
    }
    fig.panels.push(top);
    fig.panels.push(hist);
    fig
}

pub fn run(args: Args, quiet: bool) -> anyhow::Result<()> {
    let inputs: Vec<Option<&Path>> = args
        .policies
        .iter()
        .chain(&args.balls)
        .map(|p| Some(p.as_path()))
        .collect();
    check_outputs(&inputs, &[args.output.as_deref(), args.plot.as_deref()])?;
    let png = plot_is_png(&args.plot)?;
    if args.output.as_ref().is_some_and(|p| p.as_os_str() == "-") {
        bail!("-o -: the report goes to stdout; write the episodes to a file");
    }
    let out_format = match &args.output {
        Some(p) => Some(pam::data::output_format(
            Some(p),
            args.format.map(pam::data::Format::from),
        )?),
        None => None,
    };
    let mut policies = Vec::new();
    for p in &args.policies {
        policies.push(read_policy(p)?);
    }
    let flag_plant = if args.plant.unset() {
        None
    } else {
        Some(args.plant.load()?)
    };
    let arms: Vec<(PlantConfig, &'static str)> = policies
        .iter()
        .zip(&args.policies)
        .map(
            |((file, _, _), path)| match (&flag_plant, file.meta.get("plant")) {
                (Some(c), _) => Ok((c.clone(), "as the flags say")),
                (None, Some(toml)) => PlantConfig::from_toml(toml)
                    .map(|c| (c, "the policy's own"))
                    .map_err(|e| anyhow!("{}: its plant: {e}", path.display())),
                (None, None) => Ok((
                    PlantConfig::preset("realistic")?,
                    "realistic (the policy names none)",
                )),
            },
        )
        .collect::<anyhow::Result<_>>()?;
    // The episodes' arm, when every policy plays on the same.
    let arm_of_all = arms
        .iter()
        .all(|a| a.0 == arms[0].0)
        .then(|| arms[0].0.clone());
    let probe = EpisodeConfig::recorded(Task::Return);
    let (flights, _) = read_ball_set(&args.balls, probe.arm.base[1])?;
    let episodes = args.episodes.unwrap_or(flights.len());
    let actions = if args.sampled {
        Actions::Sampled
    } else {
        Actions::Mean
    };

    let mut trace = Trace::new();
    let mut policy_col: Vec<u32> = Vec::new();
    let mut evals = Vec::new();
    let bar = crate::progress::bar(policies.len() as u64, quiet, "eval-policy");
    for (k, ((file, task, scale), (arm, arm_name))) in policies.into_iter().zip(arms).enumerate() {
        let mut cfg = EpisodeConfig::recorded(task);
        cfg.action_scale = scale;
        let learner = file.learner();
        let rows_before = trace.nrows();
        let results = evaluate(
            &learner,
            &cfg,
            &arm,
            &flights,
            episodes,
            actions,
            args.seed,
            args.output.is_some().then_some(&mut trace),
        );
        policy_col.resize(policy_col.len() + trace.nrows() - rows_before, k as u32);
        let summary = Summary::of(&results, cfg.target);
        evals.push(Evaluated {
            name: args.policies[k].display().to_string(),
            task,
            file,
            arm: arm_name,
            results,
            summary,
        });
        bar.inc(1);
    }
    bar.finish_and_clear();
    let target = probe.target;
    let report = match args.report_format {
        ReportFormat::Text => text_report(&evals, target, actions, flights.len()),
        ReportFormat::Json => json_report(&evals, target, actions, args.seed, flights.len()),
    };
    if let (Some(path), Some(format)) = (&args.output, out_format) {
        let mut table = trace.to_table();
        table.set("policy", ColumnData::U32(policy_col));
        match arm_of_all {
            Some(arm) => {
                let dt = pam::plant::SimArm::new(&arm, 0).control_period();
                crate::cmd::io::stamp_plant_run(&mut table, &arm, dt, args.seed);
            }
            None => {
                table.meta.insert(
                    pam::data::table::meta_keys::SEED.into(),
                    args.seed.to_string(),
                );
            }
        }
        table.push_provenance(&command_line());
        pam::data::write_table(&table, Some(path), Some(format))?;
        if !quiet {
            eprintln!(
                "pam: wrote {} episodes ({} rows) to {}",
                evals.len() * episodes,
                table.nrows(),
                path.display()
            );
        }
    }
    if let Some(p) = &args.plot {
        write_plot(p, &figure(&evals, &probe), png)?;
    }
    crate::cmd::io::write_text(&None, &report)
}
