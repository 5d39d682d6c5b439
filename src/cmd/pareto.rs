//! `pam pareto`: the non-dominated trials (Eq. 2.19) of a tune-bo trial log, per joint,
//! over chosen loss columns; a table, and a scatter of two of them coloured by p0 (Fig. 2.11).
//!
//! pam pareto LOG [--objectives l_pos,l_vel] [--format text|csv|json] [-o OUT] [--plot F.svg|F.png]

use std::path::PathBuf;

use anyhow::{anyhow, bail};
use serde::Serialize;

use crate::cmd::args::TableFormat;
use crate::cmd::io::{input_name, write_text};
use pam::data::{read_table, Table};
use pam::report::{Figure, Marker, Panel, Points};

/// The non-dominated trials of a tune-bo log (Eq. 2.19), per joint.
///
/// A trial dominates another when it is no worse in every objective and strictly better in
/// one; the front is the set of trials no other trial of the same joint dominates. The table
/// lists, per joint, the front's trials with their objectives and p0, and the range of p0 on
/// the front (the thesis's Fig. 2.11 finds similar co-contraction near the front). --plot
/// draws log10 of the first two objectives of every trial coloured by p0, the front's trials
/// as outlined diamonds in their own p0 colour.
#[derive(Debug, clap::Args)]
#[command(after_help = "Examples:
  pam pareto trials.parquet
  pam pareto trials.parquet --objectives l_pos,l_vel,l_act --format json | jq '.[0].p0_range'
  pam pareto trials.parquet --plot fig-2-11.svg")]
pub struct Args {
    /// Trial log of pam tune-bo; `-` or omitted reads stdin.
    pub input: Option<PathBuf>,
    /// Loss columns to minimise together (at least two).
    #[arg(long, value_delimiter = ',', default_value = "l_pos,l_vel")]
    pub objectives: Vec<String>,
    /// The report's format.
    #[arg(long, value_enum, default_value_t = FrontFormat::Text)]
    pub format: FrontFormat,
    /// Write the report here instead of stdout.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Also write the scatter plot (SVG, or PNG for a .png name).
    #[arg(long, value_name = "FILE.svg|FILE.png")]
    pub plot: Option<PathBuf>,
    /// Input format (default: from the extension, else sniffed).
    #[arg(long, value_enum)]
    pub input_format: Option<TableFormat>,
}

#[derive(Debug, Serialize)]
struct JointFront {
    joint: usize,
    trials: usize,
    objectives: Vec<String>,
    /// Rows of the log on the front, in log order.
    front: Vec<FrontTrial>,
    /// min and max of p0 on the front, and over all trials.
    p0_range: [f64; 2],
    p0_range_all: [f64; 2],
}

#[derive(Debug, Serialize)]
struct FrontTrial {
    /// Row of the log (for the plot).
    #[serde(skip)]
    row: usize,
    iteration: usize,
    values: Vec<f64>,
    p0: f64,
    unstable: bool,
}

fn range(v: impl Iterator<Item = f64>) -> [f64; 2] {
    v.fold([f64::INFINITY, f64::NEG_INFINITY], |[lo, hi], x| {
        [lo.min(x), hi.max(x)]
    })
}

fn fronts(t: &Table, name: &str, objectives: &[String]) -> anyhow::Result<Vec<JointFront>> {
    let num = |c: &str| {
        t.numeric(c)
            .ok_or_else(|| anyhow!("{name}: no numeric column `{c}` (is it a pam tune-bo log?)"))
    };
    let joint = num("joint")?;
    let iteration = num("iteration")?;
    let p0 = num("p0")?;
    let unstable: Vec<bool> = match t.column("unstable").map(|c| &c.data) {
        Some(pam::data::ColumnData::Bool(v)) => v.clone(),
        _ => vec![false; t.nrows()],
    };
    let cols: Vec<Vec<f64>> = objectives
        .iter()
        .map(|c| num(c))
        .collect::<Result<_, _>>()?;
    let mut joints: Vec<usize> = joint.iter().map(|&j| j as usize).collect();
    joints.sort_unstable();
    joints.dedup();
    Ok(joints
        .into_iter()
        .map(|j| {
            let rows: Vec<usize> = (0..t.nrows()).filter(|&i| joint[i] as usize == j).collect();
            let obj: Vec<Vec<f64>> = rows
                .iter()
                .map(|&i| cols.iter().map(|c| c[i]).collect())
                .collect();
            let front: Vec<FrontTrial> = pam::tune::pareto::front(&obj)
                .into_iter()
                .map(|k| {
                    let i = rows[k];
                    FrontTrial {
                        row: i,
                        iteration: iteration[i] as usize,
                        values: obj[k].clone(),
                        p0: p0[i],
                        unstable: unstable[i],
                    }
                })
                .collect();
            JointFront {
                joint: j,
                trials: rows.len(),
                objectives: objectives.to_vec(),
                p0_range: range(front.iter().map(|f| f.p0)),
                p0_range_all: range(rows.iter().map(|&i| p0[i])),
                front,
            }
        })
        .collect())
}

fn figure(t: &Table, fr: &[JointFront], objectives: &[String], name: &str) -> Figure {
    let mut fig = Figure::new(&format!("pam pareto: {name}"));
    let (xo, yo) = (&objectives[0], &objectives[1]);
    let (joint, p0) = (t.numeric("joint").unwrap(), t.numeric("p0").unwrap());
    let (x, y) = (t.numeric(xo).unwrap(), t.numeric(yo).unwrap());
    for f in fr {
        let rows: Vec<usize> = (0..t.nrows())
            .filter(|&i| joint[i] as usize == f.joint)
            .collect();
        let mut p = Panel::new(
            &format!(
                "joint {}: {} trials, {} on the front, p0 on the front {:.2}-{:.2}",
                f.joint,
                f.trials,
                f.front.len(),
                f.p0_range[0],
                f.p0_range[1]
            ),
            &format!("log10 {xo}"),
            &format!("log10 {yo}"),
        );
        // Front trials are drawn once, as diamonds on top, coloured by p0 like the rest.
        let on_front = |i: &usize| f.front.iter().any(|t| t.row == *i);
        let (front, rest): (Vec<usize>, Vec<usize>) = rows.iter().copied().partition(on_front);
        for (name, set, marker) in [
            ("trials", rest, Marker::Circle),
            ("Pareto front", front, Marker::Diamond),
        ] {
            p.points.push(Points {
                name: name.into(),
                x: set.iter().map(|&i| x[i].log10()).collect(),
                y: set.iter().map(|&i| y[i].log10()).collect(),
                value: Some(set.iter().map(|&i| p0[i]).collect()),
                value_label: "p0".into(),
                marker,
            });
        }
        fig.panels.push(p);
    }
    fig
}

/// Per joint a summary line, then the front's trials under column headers (each column as
/// wide as its header or its numbers, right-aligned).
fn text_table(fr: &[JointFront]) -> String {
    let mut s = String::new();
    for f in fr {
        s += &format!(
            "joint {}: {} trials, {} on the Pareto front of {}; p0 on the front \
             {:.3}-{:.3} (all trials {:.3}-{:.3})\n",
            f.joint,
            f.trials,
            f.front.len(),
            f.objectives.join(", "),
            f.p0_range[0],
            f.p0_range[1],
            f.p0_range_all[0],
            f.p0_range_all[1]
        );
        let widths: Vec<usize> = f.objectives.iter().map(|o| o.len().max(10)).collect();
        s += "  trial";
        for (o, w) in f.objectives.iter().zip(&widths) {
            s += &format!("  {o:>w$}");
        }
        s += "     p0  unstable\n";
        for t in &f.front {
            s += &format!("  {:>5}", t.iteration);
            for (v, w) in t.values.iter().zip(&widths) {
                s += &format!("  {v:>w$.4e}");
            }
            let unstable = if t.unstable { "yes" } else { "no" };
            s += &format!("  {:>5.3}  {unstable:>8}\n", t.p0);
        }
    }
    s
}

/// How `pam pareto` reports the fronts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FrontFormat {
    /// A table per joint.
    Text,
    /// The fronts' rows.
    Csv,
    Json,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let name = input_name(&args.input);
    if args.objectives.len() < 2 {
        bail!("--objectives: name at least two loss columns");
    }
    let png = crate::cmd::io::plot_is_png(&args.plot)?;
    let t = read_table(args.input.as_deref(), args.input_format.map(Into::into))?;
    if !pam::tune::log::is_log(&t) {
        bail!("{name}: not a pam tune-bo trial log");
    }
    let fr = fronts(&t, &name, &args.objectives)?;
    let out = match args.format {
        FrontFormat::Json => serde_json::to_string_pretty(&fr)? + "\n",
        FrontFormat::Csv => {
            let mut s = format!(
                "joint,iteration,{},p0,unstable\n",
                args.objectives.join(",")
            );
            for f in &fr {
                for t in &f.front {
                    let v: Vec<String> = t.values.iter().map(|x| format!("{x:?}")).collect();
                    s += &format!(
                        "{},{},{},{:?},{}\n",
                        f.joint,
                        t.iteration,
                        v.join(","),
                        t.p0,
                        t.unstable
                    );
                }
            }
            s
        }
        FrontFormat::Text => text_table(&fr),
    };
    if let Some(p) = &args.plot {
        crate::cmd::io::write_plot(p, &figure(&t, &fr, &args.objectives, &name), png)?;
    }
    write_text(&args.output, &out)
}
