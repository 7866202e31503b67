//! Runs a checked graph on timely workers: threads in this process, and optionally several
//! processes on a cluster (timely's `Config::Cluster`, built here so that the CLI keeps
//! `-h` for help).

use crate::dataflow::{self, Monitor, NodeStats, WorkerRun};
use crate::graph::ValidatedGraph;
use crate::output::Outputs;
use crate::registry::Registry;
use crate::results::{self, Section, TextBlock};
use std::rc::Rc;
use std::sync::Arc;
use std::time::{Duration, Instant};
use timely::dataflow::ProbeHandle;

/// Where and how to run.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Worker threads per process.
    pub workers: usize,
    /// Cluster mode: this process's index and every process's `host:port`, in order.
    pub cluster: Option<Cluster>,
    /// Progress counters (read by the CLI's progress bar).
    pub monitor: Arc<Monitor>,
}

#[derive(Clone, Debug)]
pub struct Cluster {
    pub process: usize,
    pub hosts: Vec<String>,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            workers: 1,
            cluster: None,
            monitor: Arc::new(Monitor::new()),
        }
    }
}

impl RunOptions {
    pub fn workers(workers: usize) -> Self {
        RunOptions {
            workers,
            ..RunOptions::default()
        }
    }
}

/// Per-node figures summed over this process's workers.
#[derive(Clone, Debug)]
pub struct NodeSummary {
    pub id: String,
    pub op: String,
    pub stats: NodeStats,
}

/// What a run did.
#[derive(Clone, Debug)]
pub struct RunSummary {
    pub nodes: Vec<NodeSummary>,
    /// Events emitted by the sources of this process.
    pub events: u64,
    /// Latest event time emitted (µs).
    pub event_time: u64,
    pub wall: Duration,
    /// Node errors, in worker order; the run failed when this is not empty.
    pub errors: Vec<String>,
    /// Named JSON sections and text blocks the nodes published (merged as `results`
    /// describes: graph order, then worker, first publisher of a section name wins).
    pub sections: Vec<Section>,
    pub texts: Vec<TextBlock>,
}

impl RunSummary {
    pub fn ok(&self) -> bool {
        self.errors.is_empty()
    }

    /// The section `name`, if a node published it.
    pub fn section(&self, name: &str) -> Option<&serde_json::Value> {
        self.sections
            .iter()
            .find(|s| s.name == name)
            .map(|s| &s.value)
    }
}

/// Runs `graph` to completion. Returns `Err` when the workers cannot be started (cluster
/// connection, a worker thread that died); node failures are in `RunSummary::errors`.
pub fn run(
    graph: &ValidatedGraph,
    registry: Arc<Registry>,
    options: &RunOptions,
) -> Result<RunSummary, String> {
    let config = timely::Config {
        communication: match &options.cluster {
            None if options.workers <= 1 => timely::CommunicationConfig::Thread,
            None => timely::CommunicationConfig::Process(options.workers),
            Some(cluster) => timely::CommunicationConfig::Cluster {
                threads: options.workers.max(1),
                process: cluster.process,
                addresses: cluster.hosts.clone(),
                report: false,
                zerocopy: false,
            },
        },
        worker: timely::WorkerConfig::default(),
    };
    let started = Instant::now();
    tracing::info!(
        "running graph '{}' ({} nodes) on {} worker(s) per process{}",
        graph.name,
        graph.nodes.len(),
        options.workers.max(1),
        options.cluster.as_ref().map_or(String::new(), |c| format!(
            ", process {} of {}",
            c.process,
            c.hosts.len()
        ))
    );
    let shared_graph = Arc::new(graph.clone());
    let monitor = options.monitor.clone();
    let outputs = Outputs::deferred();
    let run_outputs = outputs.clone();
    let guards = timely::execute(config, move |worker| {
        let run = Rc::new(WorkerRun::new(shared_graph.nodes.len()));
        let probe = ProbeHandle::new();
        worker.dataflow::<u64, _, _>(|scope| {
            dataflow::build(
                scope,
                &shared_graph,
                &registry,
                &run,
                &monitor,
                &probe,
                &run_outputs,
            );
        });
        while worker.step_or_park(None) {}
        run.take_parts()
    })?;
    let mut errors = Vec::new();
    let mut stats = vec![NodeStats::default(); graph.nodes.len()];
    let mut contributions = Vec::new();
    for result in guards.join() {
        match result {
            Ok(parts) => {
                errors.extend(parts.errors);
                for (total, s) in stats.iter_mut().zip(&parts.stats) {
                    total.merge(s);
                }
                contributions.extend(parts.results);
            }
            Err(e) => errors.push(format!("a worker stopped: {e}")),
        }
    }
    // Every worker (and so every writer) has ended: output files replace their targets
    // only if the whole run succeeded.
    let ok = errors.is_empty();
    errors.extend(outputs.conclude(ok));
    tracing::info!(
        "graph '{}' finished in {:.3} s with {} error(s)",
        graph.name,
        started.elapsed().as_secs_f64(),
        errors.len()
    );
    let (sections, texts) = results::merge(contributions);
    Ok(RunSummary {
        nodes: graph
            .nodes
            .iter()
            .zip(stats)
            .map(|(node, stats)| NodeSummary {
                id: node.id.clone(),
                op: node.op.to_owned(),
                stats,
            })
            .collect(),
        events: options.monitor.events(),
        event_time: options.monitor.event_time(),
        wall: started.elapsed(),
        errors,
        sections,
        texts,
    })
}
