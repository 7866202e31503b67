//! Runs a checked graph on timely workers: threads in this process, and optionally several
//! processes on a cluster. A cluster's processes connect and check each other first
//! (`handshake`), then timely gets the sockets (`network`); a peer lost during the run is
//! told apart from other failures (`peer_loss`).

mod handshake;
mod network;
mod peer_loss;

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
    /// How long the start-up may take: every other process connected and checked
    /// (`flowgrasp run --connect-timeout`, 30 s by default).
    pub connect_timeout: Duration,
}

/// Why a run did not start, or was cut short by its cluster; a node's failure is not one
/// (it is in `RunSummary::errors`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RunError {
    /// The processes of a cluster were started differently (graph, `-w`, process count,
    /// hosts): bad usage, nothing ran.
    Mismatch(String),
    /// The workers could not start (a peer did not connect in time, a socket error), or a
    /// peer was lost during the run.
    Failed(String),
}

impl std::fmt::Display for RunError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunError::Mismatch(m) | RunError::Failed(m) => f.write_str(m),
        }
    }
}

impl std::error::Error for RunError {}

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
/// connection or mismatch) or a cluster peer is lost; node failures are in
/// `RunSummary::errors`.
pub fn run(
    graph: &ValidatedGraph,
    registry: Arc<Registry>,
    options: &RunOptions,
) -> Result<RunSummary, RunError> {
    let workers = options.workers.max(1);
    let (builders, network) = match &options.cluster {
        None => {
            let config = if workers == 1 {
                timely::CommunicationConfig::Thread
            } else {
                timely::CommunicationConfig::Process(workers)
            };
            (config.try_build().map_err(RunError::Failed)?.0, None)
        }
        Some(cluster) => {
            let me = handshake::Hello {
                process: cluster.process,
                processes: cluster.hosts.len(),
                workers,
                graph_hash: graph.hash,
            };
            let sockets = handshake::connect(cluster, me)?;
            let (builders, network) = network::hand_over(sockets, cluster, workers)?;
            (builders, Some(network))
        }
    };
    let started = Instant::now();
    tracing::info!(
        "running graph '{}' ({} nodes) on {} worker(s) per process{}",
        graph.name,
        graph.nodes.len(),
        workers,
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
    let guards = timely::execute::execute_from(
        builders,
        Box::new(()),
        timely::WorkerConfig::default(),
        move |worker| {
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
        },
    )
    .map_err(RunError::Failed)?;
    let results = guards.join();
    if let Some(network) = network {
        network.shut_down()?;
    }
    let mut errors = Vec::new();
    let mut stats = vec![NodeStats::default(); graph.nodes.len()];
    let mut contributions = Vec::new();
    for result in results {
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
