//! What a run measures: per-node counts and processing time, and the process-wide progress
//! counters the CLI's progress bar reads.

use crate::results::{Contribution, Results};
use std::cell::RefCell;
use std::collections::BTreeMap;
use std::rc::Rc;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::time::Duration;

/// Counters shared by every worker of a process (read by the progress bar, and by a
/// waiting device to tell a stall from slow work).
#[derive(Debug, Default)]
pub struct Monitor {
    events: AtomicU64,
    event_time: AtomicU64,
    failed: AtomicBool,
    /// Calls into operator cores so far, and those under way.
    activity: AtomicU64,
    in_core: AtomicUsize,
    /// The times operator cores hold (`Operator::hold`), per (node index, worker).
    holds: Mutex<BTreeMap<(usize, usize), (String, u64)>>,
}

impl Monitor {
    pub fn new() -> Self {
        Monitor::default()
    }
    /// Events emitted by the sources so far.
    pub fn events(&self) -> u64 {
        self.events.load(Ordering::Relaxed)
    }
    /// Latest event time (µs) emitted by a source.
    pub fn event_time(&self) -> u64 {
        self.event_time.load(Ordering::Relaxed)
    }
    /// Whether a node failed (sources then stop reading).
    pub fn failed(&self) -> bool {
        self.failed.load(Ordering::Relaxed)
    }
    pub(crate) fn add_events(&self, n: u64, time: u64) {
        self.events.fetch_add(n, Ordering::Relaxed);
        self.event_time.fetch_max(time, Ordering::Relaxed);
    }
    pub(crate) fn fail(&self) {
        self.failed.store(true, Ordering::Relaxed);
    }

    /// Runs `f`, a call into an operator core, counted as activity. Relaxed: a stalled
    /// device reads these over seconds, not to order anything.
    pub(crate) fn in_core_call<R>(&self, f: impl FnOnce() -> R) -> R {
        self.in_core.fetch_add(1, Ordering::Relaxed);
        let result = f();
        self.activity.fetch_add(1, Ordering::Relaxed);
        self.in_core.fetch_sub(1, Ordering::Relaxed);
        result
    }
    pub(crate) fn activity(&self) -> u64 {
        self.activity.load(Ordering::Relaxed)
    }
    /// Whether an operator core is running now (on any worker of the process).
    pub(crate) fn in_core(&self) -> bool {
        self.in_core.load(Ordering::Relaxed) > 0
    }
    /// Node `node` (index `index`) on `worker` holds `time`, or nothing.
    pub(crate) fn set_hold(&self, index: usize, worker: usize, node: &str, time: Option<u64>) {
        let mut holds = self.holds.lock().unwrap_or_else(|e| e.into_inner());
        match time {
            Some(t) => {
                holds.insert((index, worker), (node.to_owned(), t));
            }
            None => {
                holds.remove(&(index, worker));
            }
        }
    }
    /// The nodes that hold a time at or before `time`, each once with its earliest hold.
    pub(crate) fn holders_at_or_before(&self, time: u64) -> Vec<(String, u64)> {
        let holds = self.holds.lock().unwrap_or_else(|e| e.into_inner());
        let mut earliest: BTreeMap<usize, (String, u64)> = BTreeMap::new();
        for (&(index, _), (node, held)) in holds.iter() {
            if *held <= time && earliest.get(&index).is_none_or(|(_, t)| held < t) {
                earliest.insert(index, (node.clone(), *held));
            }
        }
        earliest.into_values().collect()
    }
}

/// Counts of one node on one worker.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct NodeStats {
    /// Records (batches) and items (events, poses, ...) received.
    pub records_in: u64,
    pub items_in: u64,
    /// Items emitted.
    pub items_out: u64,
    /// Time spent inside the node's core.
    pub busy: Duration,
}

impl NodeStats {
    pub fn merge(&mut self, other: &NodeStats) {
        self.records_in += other.records_in;
        self.items_in += other.items_in;
        self.items_out += other.items_out;
        self.busy += other.busy;
    }
}

/// State of one worker's run: node errors, node statistics and what nodes published.
#[derive(Debug, Default)]
pub struct WorkerRun {
    pub(crate) errors: RefCell<Vec<String>>,
    pub(crate) stats: RefCell<Vec<NodeStats>>,
    results: Rc<RefCell<Vec<Contribution>>>,
}

/// What one worker hands back at the end of a run.
#[derive(Debug, Default)]
pub struct WorkerParts {
    pub errors: Vec<String>,
    pub stats: Vec<NodeStats>,
    pub results: Vec<Contribution>,
}

impl WorkerRun {
    pub fn new(nodes: usize) -> Self {
        WorkerRun {
            errors: RefCell::new(Vec::new()),
            stats: RefCell::new(vec![NodeStats::default(); nodes]),
            results: Rc::default(),
        }
    }

    pub(crate) fn fail(&self, node: &str, message: impl std::fmt::Display, monitor: &Monitor) {
        self.errors
            .borrow_mut()
            .push(format!("node '{node}': {message}"));
        monitor.fail();
    }

    pub(crate) fn with_stats(&self, node: usize, f: impl FnOnce(&mut NodeStats)) {
        if let Some(stats) = self.stats.borrow_mut().get_mut(node) {
            f(stats);
        }
    }

    /// The handle node `index` (id `node`) publishes its results through on `worker`.
    pub(crate) fn results_for(&self, index: usize, node: &str, worker: usize) -> Results {
        Results::new(index, node, worker, self.results.clone())
    }

    /// Takes the errors, statistics and contributions (the nodes' handles may still be
    /// alive: what they published is taken, not copied).
    pub fn take_parts(&self) -> WorkerParts {
        WorkerParts {
            errors: self.errors.take(),
            stats: self.stats.take(),
            results: self.results.take(),
        }
    }
}
