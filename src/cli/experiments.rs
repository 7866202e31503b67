//! `flowgrasp experiments`: runs an experiment set (graphs/experiments.yaml: each experiment
//! a graph plus `--set` overrides) for seeds 1..=N (or A..=B), each run a `flowgrasp run` subprocess of
//! this binary with `--report`, then summarises the reports (`summary`) as DIR/summary.md and
//! DIR/summary.csv. A run that fails is recorded in the summary; the others go on.

use super::experiment_progress::Board;
use super::summary_table::{self, RunOutcome};
use super::{Failure, child_run};
use clap::Args;
use serde::Deserialize;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

#[derive(Args)]
pub struct ExperimentsArgs {
    /// Experiment set file (YAML; see graphs/experiments.yaml).
    #[arg(default_value = "graphs/experiments.yaml")]
    set_file: PathBuf,
    /// Seeds per experiment, through the set's seed parameter: N runs seeds 1..=N, A-B runs
    /// seeds A..=B (1-10 are the tuning seeds; judge on others, e.g. 11-15).
    #[arg(long, default_value = "5", value_parser = parse_seeds)]
    seeds: std::ops::RangeInclusive<u32>,
    /// Output directory: summary.md, summary.csv, runs.csv and runs/ (reports and logs).
    #[arg(long, default_value = "out/experiments")]
    out: PathBuf,
    /// Runs at a time.
    #[arg(short = 'j', long, default_value_t = 1, value_parser = clap::value_parser!(u16).range(1..))]
    jobs: u16,
    /// Run only this experiment (repeatable).
    #[arg(long, value_name = "NAME")]
    only: Vec<String>,
    /// An override for every run, NODE.PARAM=VALUE (repeatable; after the experiment's own).
    #[arg(long = "set", value_name = "NODE.PARAM=VALUE")]
    set: Vec<String>,
}

/// `N` (seeds 1..=N) or `A-B` (seeds A..=B), seeds from 1.
fn parse_seeds(text: &str) -> Result<std::ops::RangeInclusive<u32>, String> {
    let number = |t: &str| {
        t.trim()
            .parse::<u32>()
            .ok()
            .filter(|&n| n >= 1)
            .ok_or_else(|| format!("`{t}` is not a seed (a whole number from 1)"))
    };
    let (first, last) = match text.split_once('-') {
        Some((a, b)) => (number(a)?, number(b)?),
        None => (1, number(text)?),
    };
    if first > last {
        return Err(format!("the range {first}-{last} holds no seed"));
    }
    Ok(first..=last)
}

/// An experiment set file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SetFile {
    version: u32,
    /// The parameter that takes the seed, NODE.PARAM.
    #[serde(default = "default_seed_param")]
    seed_param: String,
    experiments: Vec<Experiment>,
}

fn default_seed_param() -> String {
    "cell.seed".into()
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Experiment {
    pub name: String,
    /// Graph file, relative to the set file.
    pub graph: PathBuf,
    #[serde(default)]
    pub set: Vec<String>,
}

fn read_set(path: &Path) -> Result<SetFile, Failure> {
    let bad = |e: String| Failure::usage(format!("error: {}: {e}", path.display()));
    let text = flowgrasp_engine::graph::read_yaml_file(path)
        .map_err(|e| bad(format!("cannot read: {e}")))?;
    let json = flowgrasp_engine::graph::yaml_to_json(&text).map_err(bad)?;
    let mut set: SetFile = serde_json::from_value(json).map_err(|e| bad(e.to_string()))?;
    if set.version != 1 {
        return Err(bad(format!("version {} (expected 1)", set.version)));
    }
    let base = path.parent().unwrap_or(Path::new(""));
    let mut names = std::collections::BTreeSet::new();
    for e in &mut set.experiments {
        if e.name.is_empty()
            || e.name
                .contains(|c: char| !(c.is_alphanumeric() || "_-.".contains(c)))
        {
            return Err(bad(format!(
                "experiment name '{}': use letters, digits, _ - . (it names files)",
                e.name
            )));
        }
        if !names.insert(e.name.clone()) {
            return Err(bad(format!("experiment '{}' appears twice", e.name)));
        }
        e.graph = base.join(&e.graph);
    }
    Ok(set)
}

/// Whether `path` holds an experiment set (a mapping with `experiments`) rather than a graph.
pub fn is_set_file(path: &Path) -> bool {
    flowgrasp_engine::graph::read_yaml_file(path)
        .ok()
        .and_then(|t| flowgrasp_engine::graph::yaml_to_json(&t).ok())
        .is_some_and(|v| v.get("experiments").is_some() && v.get("nodes").is_none())
}

/// Checks every experiment's graph with its overrides (and `extra`, and the seed parameter);
/// returns the number of experiments.
pub fn check_set(
    path: &Path,
    registry: &flowgrasp_engine::Registry,
    extra: &[String],
) -> Result<usize, Failure> {
    let set = read_set(path)?;
    let mut problems = String::new();
    for e in &set.experiments {
        let mut overrides = e.set.clone();
        overrides.extend(extra.iter().cloned());
        overrides.push(format!("{}=1", set.seed_param));
        if let Err(diags) = flowgrasp_engine::graph::load(&e.graph, registry, &overrides) {
            problems.push_str(&format!(
                "{}: experiment '{}':\n{diags}",
                path.display(),
                e.name
            ));
        }
    }
    if problems.is_empty() {
        Ok(set.experiments.len())
    } else {
        Err(Failure::usage(problems))
    }
}

/// One run of one experiment.
struct Job<'a> {
    experiment: &'a Experiment,
    seed: u32,
}

impl Job<'_> {
    fn stem(&self) -> String {
        format!("{}_seed{}", self.experiment.name, self.seed)
    }

    /// The run's stderr: its phase lines, which the job's progress bar shows.
    fn log(&self, runs: &Path) -> PathBuf {
        runs.join(format!("{}.log", self.stem()))
    }
}

fn run_one(job: &Job, set: &SetFile, extra: &[String], runs: &Path) -> RunOutcome {
    let stem = job.stem();
    let report = runs.join(format!("{stem}.report.json"));
    let _ = std::fs::remove_file(&report);
    let started = Instant::now();
    let mut sets: Vec<String> = job.experiment.set.iter().chain(extra).cloned().collect();
    sets.push(format!("{}={}", set.seed_param, job.seed));
    let error = child_run::run_graph(
        &job.experiment.graph,
        &sets,
        Some(&report),
        &runs.join(format!("{stem}.out")),
        &job.log(runs),
    )
    .err();
    let report = std::fs::read_to_string(&report)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    RunOutcome {
        experiment: job.experiment.name.clone(),
        seed: job.seed,
        error,
        report,
        wall_s: started.elapsed().as_secs_f64(),
    }
}

pub fn run(args: ExperimentsArgs) -> Result<(), Failure> {
    let set = read_set(&args.set_file)?;
    for name in &args.only {
        if !set.experiments.iter().any(|e| &e.name == name) {
            let known: Vec<&str> = set.experiments.iter().map(|e| e.name.as_str()).collect();
            return Err(Failure::usage(format!(
                "error: --only {name}: no such experiment in {} (experiments: {})",
                args.set_file.display(),
                known.join(", ")
            )));
        }
    }
    let experiments: Vec<&Experiment> = set
        .experiments
        .iter()
        .filter(|e| args.only.is_empty() || args.only.contains(&e.name))
        .collect();
    let runs = args.out.join("runs");
    std::fs::create_dir_all(&runs)
        .map_err(|e| Failure::runtime(format!("error: {}: cannot create: {e}", runs.display())))?;
    let jobs: Vec<Job> = experiments
        .iter()
        .flat_map(|e| {
            args.seeds.clone().map(move |seed| Job {
                experiment: e,
                seed,
            })
        })
        .collect();
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let outcomes: Mutex<Vec<Option<RunOutcome>>> =
        Mutex::new((0..jobs.len()).map(|_| None).collect());
    let board = Board::new(jobs.len());
    std::thread::scope(|scope| {
        for _ in 0..(args.jobs as usize).min(jobs.len()) {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    let Some(job) = jobs.get(i) else { break };
                    let label = format!("{} seed {}", job.experiment.name, job.seed);
                    let bar = board.job(label, job.log(&runs));
                    let outcome = run_one(job, &set, &args.set, &runs);
                    drop(bar);
                    let n = done.fetch_add(1, Ordering::SeqCst) + 1;
                    board.finished(&format!("[{n}/{}] {}", jobs.len(), outcome.line()));
                    if let Ok(mut all) = outcomes.lock() {
                        all[i] = Some(outcome);
                    }
                }
            });
        }
    });
    board.finish();
    let outcomes: Vec<RunOutcome> = outcomes
        .into_inner()
        .unwrap_or_default()
        .into_iter()
        .flatten()
        .collect();
    let names: Vec<(String, String)> = experiments
        .iter()
        .map(|e| (e.name.clone(), e.graph.display().to_string()))
        .collect();
    let written = summary_table::write(&args.out, &names, &outcomes)?;
    eprintln!("wrote {written}");
    let failed = outcomes.iter().filter(|o| o.error.is_some()).count();
    if failed == 0 {
        Ok(())
    } else {
        Err(Failure::runtime(format!(
            "error: {failed} of {} run(s) failed (see {})",
            outcomes.len(),
            args.out.join("summary.md").display()
        )))
    }
}

#[cfg(test)]
mod tests {
    use super::parse_seeds;

    #[test]
    fn seeds_are_a_count_from_one_or_an_inclusive_range() {
        assert_eq!(parse_seeds("5"), Ok(1..=5));
        assert_eq!(parse_seeds("11-15"), Ok(11..=15));
        assert_eq!(parse_seeds("7-7"), Ok(7..=7));
        assert_eq!(
            parse_seeds("0"),
            Err("`0` is not a seed (a whole number from 1)".into())
        );
        assert_eq!(
            parse_seeds("15-11"),
            Err("the range 15-11 holds no seed".into())
        );
        assert_eq!(
            parse_seeds("a-3"),
            Err("`a` is not a seed (a whole number from 1)".into())
        );
    }
}
