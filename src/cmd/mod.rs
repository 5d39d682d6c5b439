//! The command line: the `Command` enum and its dispatch, one module per subcommand (parse
//! its flags, call the library, write the result; no numerics, no formats), the shared flag
//! groups (`args`) and what every command does at its edges (`io`). A command module
//! imports `args` and `io`, never another command.

pub mod args;
pub mod io;

pub mod calibrate;
pub mod check;
pub mod convert;
pub mod diagnose;
pub mod eval_nrmse;
pub mod eval_policy;
pub mod filter;
pub mod fit_gp;
pub mod generate;
pub mod merge;
pub mod pareto;
pub mod plant;
pub mod record;
pub mod replay_balls;
pub mod subsample;
pub mod sweep;
pub mod track_vrc;
pub mod train_ppo;
pub mod tune_bo;

use clap::{Parser, Subcommand};

#[derive(Debug, Parser)]
#[command(
    name = "pam",
    version,
    about = "Robot learning for pneumatic-muscle robots: a simulated 4-joint, 8-muscle arm and a pipeline of composable subcommands over Parquet, MCAP and CSV time series",
    after_help = "Pipeline on the built-in simulated arm:\n  pam record --excite mixed --duration 60 --seed 1 -o mixed.parquet\n  pam filter mixed.parquet --cutoff 5 --derivatives -o mixed-f.parquet\n  pam subsample mixed-f.parquet --method kmeans -n 100 --seed 1 -o train.parquet\n\nExit codes: 0 ok, 1 failure, 2 usage error.",
    propagate_version = true
)]
pub struct Cli {
    /// Print nothing on stderr but errors (no progress bars, no summaries).
    #[arg(long, short, global = true)]
    pub quiet: bool,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    Record(record::Args),
    Filter(filter::Args),
    Subsample(subsample::Args),
    Plant(plant::Args),
    Convert(convert::Args),
    FitGp(fit_gp::Args),
    EvalNrmse(eval_nrmse::Args),
    Calibrate(calibrate::Args),
    Diagnose(diagnose::Args),
    TuneBo(tune_bo::Args),
    Pareto(pareto::Args),
    TrackVrc(track_vrc::Args),
    ReplayBalls(replay_balls::Args),
    TrainPpo(train_ppo::Args),
    EvalPolicy(eval_policy::Args),
    Sweep(sweep::Args),
    Merge(merge::Args),
    Check(check::Args),
}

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
        Command::TrackVrc(a) => track_vrc::run(a, quiet),
        Command::ReplayBalls(a) => replay_balls::run(a, quiet),
        Command::TrainPpo(a) => train_ppo::run(a, quiet),
        Command::EvalPolicy(a) => eval_policy::run(a, quiet),
        Command::Sweep(a) => sweep::run(a, quiet),
        Command::Merge(a) => merge::run(a, quiet),
        Command::Check(a) => check::run(a),
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn cli_definition_is_consistent() {
        use clap::CommandFactory;
        super::Cli::command().debug_assert();
    }

    /// ARCHITECTURE.md's "adding a subcommand": every subcommand has its module file, its
    /// row in README.md's table of commands and its man page.
    #[test]
    fn every_subcommand_has_its_file_page_and_row() {
        use clap::CommandFactory;
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
        let cli = super::Cli::command();
        let names: Vec<&str> = cli.get_subcommands().map(|c| c.get_name()).collect();
        assert!(names.len() >= 12, "{names:?}");
        for name in names {
            let module = name.replace('-', "_");
            let file = root.join(format!("src/cmd/{module}.rs"));
            let folder = root.join(format!("src/cmd/{module}/mod.rs"));
            assert!(
                file.exists() || folder.exists(),
                "`pam {name}` has no src/cmd/{module}.rs"
            );
            assert!(
                readme.contains(&format!("| `pam {name}` |")),
                "README.md's table of commands lacks `pam {name}`"
            );
            assert!(
                root.join(format!("man/pam-{name}.1")).exists(),
                "no man/pam-{name}.1: run `pam generate man man`"
            );
        }
    }

    /// A command module imports the shared `args` and `io` (and `Cli` for `generate`), never
    /// another command: every `crate::cmd::NAME` in a command's files names one of those.
    fn files(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                files(&p, out);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p);
            }
        }
    }

    #[test]
    fn no_command_imports_another() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src/cmd");
        let mut all = Vec::new();
        files(&dir, &mut all);
        assert!(all.len() > 10, "{}: the command modules", dir.display());
        let mut bad = Vec::new();
        for p in all.iter().filter(|p| !p.ends_with("cmd/mod.rs")) {
            let text = std::fs::read_to_string(p).unwrap();
            for (i, _) in text.match_indices("crate::cmd::") {
                let name: String = text[i + 12..]
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                if !["args", "io", "Cli"].contains(&name.as_str()) {
                    bad.push(format!("{}: crate::cmd::{name}", p.display()));
                }
            }
        }
        assert!(bad.is_empty(), "imports between commands: {bad:?}");
    }

    /// One error style: outside the binary (`cmd/`, `main.rs`) no function returns a
    /// `String` error and nothing uses anyhow, tests aside (from a file's `#[cfg(test)]` on).
    #[test]
    fn the_library_returns_typed_errors_only() {
        let src = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
        let mut all = Vec::new();
        files(&src, &mut all);
        let mut bad = Vec::new();
        for p in all
            .iter()
            .filter(|p| !p.starts_with(src.join("cmd")) && !p.ends_with("src/main.rs"))
        {
            let text = std::fs::read_to_string(p).unwrap();
            let code = text.split("#[cfg(test)]").next().unwrap_or("");
            for (k, line) in code.lines().enumerate() {
                // A map of strings is not an error.
                let line = line.replace("<String, String>", "<..>");
                let string_error = line.contains("Result<") && line.contains(", String>");
                if string_error || line.contains("anyhow") {
                    bad.push(format!("{}:{}: {}", p.display(), k + 1, line.trim()));
                }
            }
        }
        assert!(all.len() > 40, "{}: the library's files", src.display());
        assert!(bad.is_empty(), "untyped errors in the library: {bad:#?}");
    }

    /// No circle between the library's top-level modules: `crate::X` in one module's code
    /// (comments and tests aside) is an edge, and the graph must be acyclic.
    #[test]
    fn the_library_modules_import_no_circle() {
        use std::collections::{BTreeMap, BTreeSet};
        let src = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
        let mut edges: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
        for e in std::fs::read_dir(&src).unwrap() {
            let p = e.unwrap().path();
            let name = p.file_stem().unwrap().to_string_lossy().to_string();
            if ["lib", "main", "cmd"].contains(&name.as_str()) {
                continue;
            }
            let mut all = Vec::new();
            if p.is_dir() {
                files(&p, &mut all);
            } else {
                all.push(p.clone());
            }
            let out = edges.entry(name.clone()).or_default();
            for f in all {
                let text = std::fs::read_to_string(f).unwrap();
                let code = text.split("#[cfg(test)]").next().unwrap_or("");
                for line in code.lines().filter(|l| !l.trim_start().starts_with("//")) {
                    for (i, _) in line.match_indices("crate::") {
                        let m: String = line[i + 7..]
                            .chars()
                            .take_while(|c| c.is_alphanumeric() || *c == '_')
                            .collect();
                        if m != name {
                            out.insert(m);
                        }
                    }
                }
            }
        }
        assert!(edges.len() > 10, "the library's modules: {edges:?}");
        // Depth-first search for a back edge.
        fn visit(
            m: &str,
            edges: &BTreeMap<String, BTreeSet<String>>,
            path: &mut Vec<String>,
            done: &mut BTreeSet<String>,
        ) {
            if done.contains(m) {
                return;
            }
            if let Some(i) = path.iter().position(|p| p == m) {
                panic!("import circle: {} -> {m}", path[i..].join(" -> "));
            }
            path.push(m.to_string());
            for n in edges.get(m).into_iter().flatten() {
                visit(n, edges, path, done);
            }
            path.pop();
            done.insert(m.to_string());
        }
        let mut done = BTreeSet::new();
        for m in edges.keys() {
            visit(m, &edges, &mut Vec::new(), &mut done);
        }
    }
}
