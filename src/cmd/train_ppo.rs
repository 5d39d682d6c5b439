//! `pam train-ppo`: PPO (ppo2's semantics, Table 4.1's settings) learns the table-tennis
//! task of thesis 4.3 on the simulated arm with replayed balls (Algorithm 2).
//!
//! ```text
//! pam train-ppo --balls SET.. [--task return|smash] [--steps N] [--seed S] -o policy.json
//!               [--log LOG.parquet] [--plot CURVE.svg] [--checkpoint-every U] [--resume]
//!               [--threads N] [PPO flags] [--preset P | --plant FILE]
//! ```

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::{anyhow, bail, Context};

use crate::cmd::args::{PlantArgs, TaskArg};
use crate::cmd::io::{
    check_outputs, command_line, plot_is_png, read_ball_set, write_plot, write_text,
};
use pam::data::{ColumnData, Table};
use pam::report::{Figure, Panel, Series};
use pam::rl::envs::{Pendulum, TableTennis};
use pam::rl::policy::{LogRow, PolicyFile};
use pam::rl::train::{Env, Ppo, PpoConfig};
use pam::world::episode::EpisodeConfig;

/// Learn to return (or smash) table-tennis balls with PPO on the simulated arm.
///
/// Each episode replays a ball drawn uniformly from --balls (folders of JSON flights or
/// ball tables, as `pam replay-balls` reads them) against the arm until the racket touches
/// it, then simulates the rebound (Eq. 4.5) and the rest of the flight; the reward comes at
/// the end (Eq. 4.3 without a hit, Eq. 4.4 with one). The actions are changes of the 8
/// desired pressures, the state the ball's position and velocity, q, dq and p (Sec. 4.2.2).
///
/// The learner is PPO with OpenAI baselines' ppo2 semantics and, by default, the thesis's
/// Table 4.1: separate 1 x 512 tanh policy and value networks, orthogonal initialisation,
/// a state-independent log standard deviation, 4096 steps per update, 8 minibatches, 32
/// epochs, clip range 0.4 for the ratio and the value, vf_coef 0.66023, ent_coef 0.001,
/// gamma 0.9999, lambda 0.98438, Adam (eps 1e-5) at 1e-3 falling linearly to 0, gradients
/// clipped to a global norm of 0.05, advantages normalised per minibatch, observations by
/// running statistics saved with the policy. Each update's rollout starts a new episode
/// (see `pam::rl::train`).
///
/// -o is the policy file and the checkpoint: written every --checkpoint-every updates and
/// at the end; --resume goes on from it to the same bytes as a run that was never stopped.
#[derive(Debug, clap::Args)]
#[command(after_help = "Examples:
  pam train-ppo --balls datasets/ball-flights --task return --seed 1 -o return.json --log return-log.parquet --plot fig-4-3.svg
  pam train-ppo --balls datasets/ball-flights --steps 40960 --hidden 64 --nsteps 1024 -o quick.json
  pam train-ppo --balls datasets/ball-flights --seed 1 -o return.json --resume   # after a kill")]
pub struct Args {
    /// The ball set: folders of JSON flights, JSON flights or ball tables.
    #[arg(long, required_unless_present = "pendulum", num_args = 1.., value_name = "SET")]
    pub balls: Vec<PathBuf>,
    /// Learn gymnasium's Pendulum-v1 instead (its dynamics in Rust): the learner checked
    /// against stable-baselines3 on a task both know (`scripts/ppo-vs-sb3.sh`).
    #[arg(long, conflicts_with_all = ["balls", "task", "action_scale"])]
    pub pendulum: bool,
    /// The task of thesis 4.3.
    #[arg(long, value_enum, default_value_t = TaskArg::Return)]
    pub task: TaskArg,
    /// Environment steps of 10 ms to learn for (rounded up to whole updates).
    #[arg(long, value_name = "N", default_value_t = 1_500_000, value_parser = crate::cmd::args::count)]
    pub steps: usize,
    /// Seed of the initial weights, the balls drawn, the actions and the arm's noise: same
    /// seed, same bytes (whatever --threads).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The policy file (and checkpoint).
    #[arg(short, long, value_name = "FILE")]
    pub output: PathBuf,
    /// The learning log, one row per update (.parquet, .mcap, .csv).
    #[arg(long, value_name = "FILE")]
    pub log: Option<PathBuf>,
    /// The learning curve (Fig. 4.3): the episodes' reward and the hit rate against the
    /// steps (.svg or .png).
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,
    /// Write the policy file every U updates.
    #[arg(long, value_name = "U", default_value_t = 10, value_parser = crate::cmd::args::count)]
    pub checkpoint_every: usize,
    /// Go on from the policy file of -o (its settings, ball set and arm must be this
    /// command's).
    #[arg(long)]
    pub resume: bool,
    /// Bar per unit of action: the policy's action times S is the change of a desired
    /// pressure (then clipped to 0.3 bar). 1 is the thesis's action in bar; 0.3 makes the
    /// clip the unit, so the first policy's noise (a standard deviation of 1) is the largest
    /// step rather than three times it. Kept in the policy file for `pam eval-policy`.
    #[arg(long, value_name = "S", default_value_t = 1.0, value_parser = crate::cmd::args::positive)]
    pub action_scale: f64,
    /// After the racket touched the ball, the arm holds its pressures to the episode's end
    /// in one step of the agent (the steps that change neither the ball nor the reward are
    /// not the agent's, as in the group's later code). By default the policy acts to the end.
    #[arg(long, conflicts_with = "pendulum")]
    pub hold_after_hit: bool,
    /// Stop after U updates of this invocation, with a checkpoint (for batch jobs with a
    /// time limit: `--resume` goes on).
    #[arg(long, value_name = "U", value_parser = crate::cmd::args::count)]
    pub max_updates: Option<usize>,
    /// Threads: with 2 or more the policy's and the value's network learn side by side (so 2
    /// is all it uses); the bytes are those of 1.
    #[arg(long, value_name = "N", default_value_t = 1, value_parser = crate::cmd::args::count)]
    pub threads: usize,
    #[command(flatten)]
    pub ppo: PpoArgs,
    #[command(flatten, next_help_heading = "The arm")]
    pub plant: PlantArgs,
}

/// Whose defaults the PPO flags start from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Defaults {
    /// The thesis's Table 4.1 (ppo2).
    #[value(name = "table-4.1")]
    Table41,
    /// stable-baselines3 2.9's PPO defaults, in ppo2's terms (`pam::rl::train::PpoConfig::sb3`).
    Sb3,
}

/// PPO's settings: Table 4.1's unless --ppo-defaults says otherwise; each flag overrides.
#[derive(Debug, clap::Args)]
#[command(next_help_heading = "PPO (Table 4.1)")]
pub struct PpoArgs {
    /// The defaults of the flags below: table-4.1 (the values shown) or sb3 (2 x 64 units,
    /// 2048 steps, 32 minibatches, 10 epochs, clip 0.2 without the value's, vf-coef 1,
    /// ent-coef 0, gamma 0.99, lam 0.95, a constant lr 3e-4, max-grad-norm 0.5, no
    /// observation normalisation, time limits bootstrapped).
    #[arg(long, value_enum, default_value_t = Defaults::Table41)]
    pub ppo_defaults: Defaults,
    /// Hidden layers of each network [default: 512].
    #[arg(long, value_name = "N,..", value_delimiter = ',', value_parser = crate::cmd::args::count)]
    pub hidden: Option<Vec<usize>>,
    /// Steps per update [default: 4096].
    #[arg(long, value_parser = crate::cmd::args::count)]
    pub nsteps: Option<usize>,
    /// [default: 8]
    #[arg(long, value_parser = crate::cmd::args::count)]
    pub nminibatches: Option<usize>,
    /// [default: 32]
    #[arg(long, value_parser = crate::cmd::args::count)]
    pub noptepochs: Option<usize>,
    /// Clip range of the ratio and of the value [default: 0.4].
    #[arg(long, value_parser = crate::cmd::args::positive)]
    pub cliprange: Option<f64>,
    /// Do not clip the value (stable-baselines3's default).
    #[arg(long)]
    pub no_clip_value: bool,
    /// The value loss's weight; ppo2's value loss is half the mean squared error
    /// [default: 0.66023].
    #[arg(long, value_parser = crate::cmd::args::non_negative)]
    pub vf_coef: Option<f64>,
    /// [default: 0.001]
    #[arg(long, value_parser = crate::cmd::args::non_negative)]
    pub ent_coef: Option<f64>,
    /// [default: 0.9999]
    #[arg(long, value_parser = crate::cmd::args::non_negative)]
    pub gamma: Option<f64>,
    /// [default: 0.98438]
    #[arg(long, value_parser = crate::cmd::args::non_negative)]
    pub lam: Option<f64>,
    /// Adam's learning rate at the start; it falls linearly to 0 [default: 1e-3].
    #[arg(long, value_parser = crate::cmd::args::positive)]
    pub lr: Option<f64>,
    /// Keep the learning rate constant.
    #[arg(long)]
    pub constant_lr: bool,
    /// The largest global norm of a gradient step [default: 0.05].
    #[arg(long, value_parser = crate::cmd::args::positive)]
    pub max_grad_norm: Option<f64>,
    /// [default: 1e-5]
    #[arg(long, value_parser = crate::cmd::args::positive)]
    pub adam_eps: Option<f64>,
    /// Do not normalise the observations.
    #[arg(long)]
    pub no_normalize_obs: bool,
}

impl PpoArgs {
    fn config(&self) -> anyhow::Result<PpoConfig> {
        let mut c = match self.ppo_defaults {
            Defaults::Table41 => PpoConfig::default(),
            Defaults::Sb3 => PpoConfig::sb3(),
        };
        fn set<T: Clone>(to: &mut T, from: &Option<T>) {
            if let Some(v) = from {
                *to = v.clone();
            }
        }
        set(&mut c.hidden, &self.hidden);
        set(&mut c.nsteps, &self.nsteps);
        set(&mut c.nminibatches, &self.nminibatches);
        set(&mut c.noptepochs, &self.noptepochs);
        set(&mut c.cliprange, &self.cliprange);
        set(&mut c.vf_coef, &self.vf_coef);
        set(&mut c.ent_coef, &self.ent_coef);
        set(&mut c.gamma, &self.gamma);
        set(&mut c.lam, &self.lam);
        set(&mut c.lr, &self.lr);
        set(&mut c.max_grad_norm, &self.max_grad_norm);
        set(&mut c.adam_eps, &self.adam_eps);
        c.clip_value &= !self.no_clip_value;
        c.lr_decay &= !self.constant_lr;
        c.normalize_obs &= !self.no_normalize_obs;
        if c.nminibatches > c.nsteps {
            bail!(
                "--nminibatches {} exceeds --nsteps {}",
                c.nminibatches,
                c.nsteps
            );
        }
        if c.gamma > 1.0 || c.lam > 1.0 {
            bail!("--gamma and --lam must be at most 1");
        }
        Ok(c)
    }
}

/// The learning log as a table, one row per update.
fn log_table(log: &[LogRow]) -> Table {
    let mut t = Table::new();
    t.set(
        "update",
        ColumnData::I64(log.iter().map(|r| r.update as i64).collect()),
    );
    t.set(
        "steps",
        ColumnData::I64(log.iter().map(|r| r.steps as i64).collect()),
    );
    type Col = (&'static str, fn(&LogRow) -> f64);
    let cols: [Col; 12] = [
        ("lr", |r| r.lr),
        ("episodes", |r| r.episodes as f64),
        ("reward_mean", |r| r.reward_mean.unwrap_or(f64::NAN)),
        ("reward_std", |r| r.reward_std.unwrap_or(f64::NAN)),
        ("hit_rate", |r| r.hit_rate.unwrap_or(f64::NAN)),
        ("loss", |r| r.loss),
        ("pg_loss", |r| r.pg_loss),
        ("vf_loss", |r| r.vf_loss),
        ("entropy", |r| r.entropy),
        ("approx_kl", |r| r.approx_kl),
        ("clip_frac", |r| r.clip_frac),
        ("explained_variance", |r| {
            r.explained_variance.unwrap_or(f64::NAN)
        }),
    ];
    for (name, get) in cols {
        t.set(name, ColumnData::F64(log.iter().map(get).collect()));
    }
    t
}

/// Fig. 4.3: the mean episode reward with its spread, and the hit rate, against the steps.
fn curve(log: &[LogRow], task: &str) -> Figure {
    let mut fig = Figure::new(&format!(
        "pam train-ppo: learning curve, {task} task (Fig. 4.3)"
    ));
    let x: Vec<f64> = log.iter().map(|r| r.steps as f64).collect();
    let m: Vec<f64> = log
        .iter()
        .map(|r| r.reward_mean.unwrap_or(f64::NAN))
        .collect();
    let s: Vec<f64> = log
        .iter()
        .map(|r| r.reward_std.unwrap_or(f64::NAN))
        .collect();
    let mut reward = Panel::new("episode reward: mean +- std per update", "steps", "reward");
    reward
        .series
        .push(Series::new("mean", x.clone(), m.clone()));
    for (name, sign) in [("mean +- std", 1.0), ("", -1.0)] {
        let mut b = Series::new(
            name,
            x.clone(),
            m.iter().zip(&s).map(|(a, b)| a + sign * b).collect(),
        );
        b.dash = Some(1);
        b.colour = Some(pam::report::svg::PALETTE[0].to_string());
        reward.series.push(b);
    }
    let mut hits = Panel::new(
        "hit rate per update",
        "steps",
        "fraction of episodes with a hit",
    );
    hits.series.push(Series::new(
        "hit rate",
        x,
        log.iter().map(|r| r.hit_rate.unwrap_or(f64::NAN)).collect(),
    ));
    fig.panels.push(reward);
    fig.panels.push(hits);
    fig
}

pub fn run(args: Args, quiet: bool) -> anyhow::Result<()> {
    let balls: Vec<Option<&std::path::Path>> =
        args.balls.iter().map(|p| Some(p.as_path())).collect();
    check_outputs(
        &balls,
        &[
            Some(args.output.as_path()),
            args.log.as_deref(),
            args.plot.as_deref(),
        ],
    )?;
    let mut meta = BTreeMap::new();
    meta.insert("command".to_string(), command_line());
    meta.insert(
        "pam_version".to_string(),
        env!("CARGO_PKG_VERSION").to_string(),
    );
    if args.pendulum {
        let mut env = Pendulum::default();
        return learn(&args, &mut env, "pendulum", meta, "Pendulum-v1", quiet);
    }
    let plant = args.plant.load()?;
    let mut episode = EpisodeConfig::recorded(args.task.task());
    episode.action_scale = args.action_scale;
    let (flights, balls_crc) = read_ball_set(&args.balls, episode.arm.base[1])?;
    if args.action_scale != 1.0 {
        meta.insert("action_scale".to_string(), args.action_scale.to_string());
    }
    if args.hold_after_hit {
        meta.insert("after_hit".to_string(), "hold".to_string());
    }
    meta.insert(
        "balls".to_string(),
        args.balls
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(" "),
    );
    meta.insert("flights".to_string(), flights.len().to_string());
    meta.insert("balls_crc32".to_string(), balls_crc);
    meta.insert("plant".to_string(), plant.to_toml());
    let mut env = TableTennis::new(&episode, plant, &flights).hold_after_hit(args.hold_after_hit);
    let what = format!("{} flights", flights.len());
    learn(&args, &mut env, args.task.name(), meta, &what, quiet)
}

/// Trains (or resumes) in `env`; `meta` is the new run's provenance, whose ball set and arm
/// a resumed run must match; `what` names the environment in the summary.
fn learn<E: Env>(
    args: &Args,
    env: &mut E,
    task: &str,
    new_meta: BTreeMap<String, String>,
    what: &str,
    quiet: bool,
) -> anyhow::Result<()> {
    let png = plot_is_png(&args.plot)?;
    let log_format = match &args.log {
        Some(p) => Some(pam::data::output_format(Some(p), None)?),
        None => None,
    };
    let cfg = args.ppo.config()?;
    let total_updates = args.steps.div_ceil(cfg.nsteps);
    let name = args.output.display().to_string();
    let (mut ppo, mut log, meta) = if args.resume {
        let text = std::fs::read_to_string(&args.output)
            .with_context(|| format!("--resume: {name}: cannot read"))?;
        let file = PolicyFile::parse(&text).map_err(|e| anyhow!("{name}: {e}"))?;
        file.check_space(env.obs_dim(), env.act_dim())
            .map_err(|e| anyhow!("{name}: {e}"))?;
        if file.task != task {
            bail!("{name}: a {} policy, not {task}", file.task);
        }
        if ["balls_crc32", "plant", "action_scale", "after_hit"]
            .iter()
            .any(|k| file.meta.get(*k) != new_meta.get(*k))
        {
            bail!(
                "{name}: --resume needs the ball set, the arm, --action-scale and --hold-after-hit of its run ({})",
                file.meta.get("balls").map_or("?", String::as_str)
            );
        }
        if file.config != cfg || file.seed != args.seed || file.total_updates != total_updates {
            bail!(
                "{name}: --resume needs the settings of its run (PPO flags, --seed {}, --steps for {} updates)",
                file.seed,
                file.total_updates
            );
        }
        (file.learner(), file.log.clone(), file.meta.clone())
    } else {
        (
            Ppo::new(env, cfg, total_updates, args.seed),
            Vec::new(),
            new_meta,
        )
    };
    ppo.par = if args.threads > 1 {
        faer::Par::rayon(args.threads)
    } else {
        faer::Par::Seq
    };

    let bar = crate::progress::bar(total_updates as u64, quiet, "train-ppo");
    bar.set_position(ppo.updates as u64);
    let save = |ppo: &Ppo<f32>, log: &[LogRow]| -> anyhow::Result<()> {
        write_text(
            &Some(args.output.clone()),
            &PolicyFile::of(ppo, task, log, &meta).to_json(),
        )
    };
    let mut last_saved = ppo.updates;
    let stop = args
        .max_updates
        .map_or(total_updates, |u| (ppo.updates + u).min(total_updates));
    while ppo.updates < stop {
        match ppo.update(env) {
            Ok(u) => {
                log.push(LogRow::from(&u));
                bar.set_position(ppo.updates as u64);
                bar.set_message(format!(
                    "train-ppo: reward {:.3}, hits {:.2}",
                    u.episode_reward_mean, u.success_rate
                ));
            }
            Err(e) => {
                bar.finish_and_clear();
                let kept = if last_saved > 0 || args.resume {
                    format!("{name} holds update {last_saved}")
                } else {
                    format!("nothing was written to {name}")
                };
                bail!("{e}; {kept}");
            }
        }
        if ppo.updates % args.checkpoint_every == 0 || ppo.updates == stop {
            save(&ppo, &log)?;
            last_saved = ppo.updates;
        }
    }
    bar.finish_and_clear();
    if let (Some(p), Some(format)) = (&args.log, log_format) {
        let mut t = log_table(&log);
        t.meta.insert(
            pam::data::table::meta_keys::SEED.into(),
            args.seed.to_string(),
        );
        // The run's first command line: a resumed run writes the bytes of an unbroken one.
        t.push_provenance(meta.get("command").map_or("", String::as_str));
        pam::data::write_table(&t, Some(p), Some(format))?;
    }
    if let Some(p) = &args.plot {
        write_plot(p, &curve(&log, task), png)?;
    }
    if !quiet {
        let tail = &log[log.len().saturating_sub(5)..];
        let mean = |f: fn(&LogRow) -> Option<f64>| {
            let v: Vec<f64> = tail.iter().filter_map(f).collect();
            v.iter().sum::<f64>() / v.len() as f64
        };
        eprintln!(
            "pam: {} updates ({} steps) of the {task} task on {what}; the last 5 updates: reward {:.3}, hit rate {:.2}; policy in {name}",
            ppo.updates,
            ppo.updates * ppo.cfg.nsteps,
            mean(|r| r.reward_mean),
            mean(|r| r.hit_rate)
        );
    }
    Ok(())
}
