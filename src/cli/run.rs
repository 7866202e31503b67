//! `flowgrasp run` and `flowgrasp check`.

use super::{Failure, experiments, html, progress, report};
use clap::Args;
use flowgrasp_engine::runtime::{self, Cluster, RunError, RunOptions};
use flowgrasp_engine::{Registry, graph};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

#[derive(Args)]
pub struct RunArgs {
    /// Graph file (YAML).
    graph: PathBuf,
    /// Worker threads per process.
    #[arg(short = 'w', long, default_value_t = 1, value_parser = clap::value_parser!(u16).range(1..))]
    workers: u16,
    /// Override a parameter: NODE.PARAM=VALUE (repeatable).
    #[arg(long = "set", value_name = "NODE.PARAM=VALUE")]
    set: Vec<String>,
    /// Write a JSON report of the run.
    #[arg(long, value_name = "FILE.json")]
    report: Option<PathBuf>,
    /// With --report FILE.json: also write the report page FILE.html (docs/report.md).
    #[arg(long, requires = "report")]
    html: bool,
    /// Print per-node statistics at the end.
    #[arg(long)]
    stats: bool,
    /// Number of processes in a cluster run.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u16).range(1..))]
    processes: u16,
    /// Index of this process in the cluster (0-based).
    #[arg(long, default_value_t = 0)]
    process: usize,
    /// File with one host:port per line, one line per process.
    #[arg(long, value_name = "FILE")]
    hosts: Option<PathBuf>,
    /// Seconds to wait for every process of the cluster to connect.
    #[arg(long, value_name = "SECONDS", default_value = "30", value_parser = positive_seconds)]
    connect_timeout: Duration,
}

fn positive_seconds(text: &str) -> Result<Duration, String> {
    text.parse::<f64>()
        .ok()
        .filter(|s| s.is_finite() && *s > 0.0)
        .and_then(|s| Duration::try_from_secs_f64(s).ok())
        .ok_or_else(|| format!("expected a number of seconds above 0, got '{text}'"))
}

fn load(
    path: &Path,
    set: &[String],
    registry: &Registry,
) -> Result<graph::ValidatedGraph, Failure> {
    graph::load(path, registry, set).map_err(|diags| Failure::usage(diags.to_string()))
}

/// Checks graph files, and experiment sets (every experiment's graph with its overrides).
pub fn check(graphs: &[PathBuf], set: &[String], registry: &Registry) -> Result<(), Failure> {
    let mut problems = String::new();
    for path in graphs {
        if experiments::is_set_file(path) {
            match experiments::check_set(path, registry, set) {
                Ok(n) => println!("{}: ok ({n} experiments)", path.display()),
                Err(e) => problems.push_str(&e.message),
            }
            continue;
        }
        match graph::load(path, registry, set) {
            Ok(g) => println!("{}: ok ({} nodes)", path.display(), g.nodes.len()),
            Err(diags) => problems.push_str(&diags.to_string()),
        }
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(Failure::usage(problems))
    }
}

fn cluster(args: &RunArgs) -> Result<Option<Cluster>, Failure> {
    let processes = usize::from(args.processes);
    if processes == 1 {
        return Ok(None);
    }
    let Some(hosts_file) = &args.hosts else {
        return Err(Failure::usage("error: --processes > 1 needs --hosts FILE"));
    };
    let text = std::fs::read_to_string(hosts_file).map_err(|e| {
        Failure::usage(format!("error: {}: cannot read: {e}", hosts_file.display()))
    })?;
    let hosts: Vec<String> = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(String::from)
        .collect();
    if hosts.len() != processes {
        return Err(Failure::usage(format!(
            "error: {}: {} hosts for --processes {processes}",
            hosts_file.display(),
            hosts.len(),
        )));
    }
    if args.process >= processes {
        return Err(Failure::usage(format!(
            "error: --process {} is not below --processes {processes}",
            args.process
        )));
    }
    Ok(Some(Cluster {
        process: args.process,
        hosts,
        connect_timeout: args.connect_timeout,
    }))
}

pub fn run(args: RunArgs, registry: Registry) -> Result<(), Failure> {
    let graph = load(&args.graph, &args.set, &registry)?;
    let options = RunOptions {
        workers: args.workers as usize,
        cluster: cluster(&args)?,
        ..RunOptions::default()
    };
    let bar = progress::start(options.monitor.clone());
    let result = runtime::run(&graph, Arc::new(registry), &options);
    bar.finish();
    let summary = result.map_err(|e| match e {
        RunError::Mismatch(m) => Failure::usage(format!("error: {m}")),
        RunError::Failed(m) => Failure::runtime(format!("error: {m}")),
    })?;
    eprintln!("{}", report::summary_line(&summary));
    eprint!("{}", report::text_blocks(&summary));
    if args.stats {
        eprint!("{}", report::stats_table(&summary));
    }
    if let Some(path) = &args.report {
        let json = report::json(&graph, &summary, args.workers as usize);
        let text = serde_json::to_string_pretty(&json).unwrap_or_default();
        let text = text + "\n";
        flowgrasp_engine::output::write_file(path, text.as_bytes())
            .map_err(|e| Failure::runtime(format!("error: cannot write the report: {e}")))?;
        if args.html {
            html::write(&html::run_page_path(path), &html::run_page(&json)).map_err(|e| {
                Failure::runtime(format!("error: cannot write the report page: {e}"))
            })?;
        }
    }
    if summary.ok() {
        Ok(())
    } else {
        Err(Failure::runtime(
            summary
                .errors
                .iter()
                .map(|e| format!("error: {e}"))
                .collect::<Vec<_>>()
                .join("\n"),
        ))
    }
}
