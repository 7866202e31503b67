//! Graph to dataflow: nodes in topological order, each input port fed by the stream of the
//! output port it names, sinks probed. A feedback input is a timely loop variable whose
//! summary is the edge's delay, connected to its producer once that is built.

use super::device_node::{DeviceInfo, device_node};
use super::operator_node::{NodeInfo, operator_node};
use super::source_node::source_as_device;
use super::stats::{Monitor, WorkerRun};
use super::{PortStream, Tagged, TaggedStream};
use crate::graph::ValidatedGraph;
use crate::output::Outputs;
use crate::payload::Payload;
use crate::plugin::BuildContext;
use crate::registry::Registry;
use crate::spec::{Constructor, Exchange, OperatorSpec};
use std::rc::Rc;
use std::sync::Arc;
use timely::container::CapacityContainerBuilder;
use timely::dataflow::operators::core::feedback::Handle;
use timely::dataflow::operators::core::{
    Concatenate, ConnectLoop, Feedback, Map, Partition, Probe,
};
use timely::dataflow::operators::generic::operator::empty;
use timely::dataflow::{ProbeHandle, Scope};

/// Builds the graph's dataflow in `scope`. Cores are constructed only where they run:
/// sources and `Exchange::Single` nodes on worker 0, the others on every worker. A
/// constructor error fails its node (recorded in `run`) and the dataflow still has the same
/// shape on every worker, so the run ends cleanly.
pub fn build<'s>(
    scope: Scope<'s, u64>,
    graph: &ValidatedGraph,
    registry: &Registry,
    run: &Rc<WorkerRun>,
    monitor: &Arc<Monitor>,
    probe: &ProbeHandle<u64>,
    outputs: &Outputs,
) {
    let mut streams: Vec<Vec<PortStream<'s>>> = Vec::with_capacity(graph.nodes.len());
    let mut loops = Loops::default();
    for (index, node) in graph.nodes.iter().enumerate() {
        let Some(spec) = registry.get(node.op) else {
            run.fail(
                &node.id,
                format!("operator '{}' is not registered", node.op),
                monitor,
            );
            streams.push(Vec::new());
            loops.connect(index, &streams);
            continue;
        };
        let runs_here = scope.index() == 0
            || !(spec.is_source() || spec.is_device() || spec.exchange == Exchange::Single);
        let mut ctx = BuildContext {
            node: node.id.clone(),
            params: node.params.clone(),
            worker: scope.index(),
            peers: scope.peers(),
            base_dir: graph.base_dir.clone(),
            graph_hash: graph.hash,
            results: run.results_for(index, &node.id, scope.index()),
            outputs: outputs.clone(),
        };
        let outputs = node.output_kinds.len();
        let device = |input, core| {
            let info = DeviceInfo {
                id: node.id.clone(),
                index,
                input_kinds: spec.inputs.iter().map(|p| p.kind).collect(),
                outputs,
            };
            device_node(
                input,
                info,
                core,
                probe.clone(),
                run.clone(),
                monitor.clone(),
            )
        };
        let tagged: TaggedStream<'s> = match &spec.constructor {
            // A source is a device that never gets input.
            Constructor::Source(construct) => {
                let core = runs_here
                    .then(|| {
                        let construct = || construct(&mut ctx).map(source_as_device);
                        construct_or_fail(construct, &node.id, run, monitor)
                    })
                    .flatten();
                device(empty(scope), core)
            }
            Constructor::Device(construct) => {
                let core = runs_here
                    .then(|| construct_or_fail(|| construct(&mut ctx), &node.id, run, monitor))
                    .flatten();
                device(
                    merge_inputs(scope, input_streams(scope, node, &streams, &mut loops)),
                    core,
                )
            }
            Constructor::Operator(construct) => {
                let core = runs_here
                    .then(|| construct_or_fail(|| construct(&mut ctx), &node.id, run, monitor))
                    .flatten();
                let input = merge_inputs(scope, input_streams(scope, node, &streams, &mut loops));
                let mut info = node_info(&node.id, index, spec, outputs);
                info.worker = scope.index();
                operator_node(input, info, core, run.clone(), monitor.clone())
            }
        };
        if spec.is_sink() {
            tagged.clone().probe_with(probe);
        }
        streams.push(split_outputs(tagged, outputs));
        loops.connect(index, &streams);
    }
}

/// Feedback inputs whose producer is not built yet: (producer, output port, loop handle).
#[derive(Default)]
struct Loops<'s> {
    pending: Vec<(usize, usize, Handle<'s, u64, Vec<Payload>>)>,
}

impl<'s> Loops<'s> {
    /// Closes the loops whose producer is node `built`, now that its streams exist.
    fn connect(&mut self, built: usize, streams: &[Vec<PortStream<'s>>]) {
        let (ready, waiting) = std::mem::take(&mut self.pending)
            .into_iter()
            .partition(|(from, _, _)| *from <= built);
        self.pending = waiting;
        for (from, port, handle) in ready {
            // A producer that failed to register has no streams: its loop stays empty.
            if let Some(stream) = streams.get(from).and_then(|s| s.get(port)) {
                stream.clone().connect_loop(handle);
            }
        }
    }
}

/// The streams feeding each connected input port of `node`; a feedback input gets a loop
/// variable delayed by its edge's delay, closed when its producer is built.
fn input_streams<'s>(
    scope: Scope<'s, u64>,
    node: &crate::graph::ValidNode,
    streams: &[Vec<PortStream<'s>>],
    loops: &mut Loops<'s>,
) -> Vec<(usize, PortStream<'s>)> {
    node.inputs
        .iter()
        .enumerate()
        .filter_map(|(port, edge)| {
            let (from, out) = (*edge)?;
            match node.feedback.get(port).copied().flatten() {
                Some(delay) => {
                    let (handle, stream) = scope.feedback::<Vec<Payload>>(delay);
                    loops.pending.push((from, out, handle));
                    Some((port, stream))
                }
                None => Some((port, streams.get(from)?.get(out)?.clone())),
            }
        })
        .collect()
}

fn construct_or_fail<T>(
    construct: impl FnOnce() -> Result<T, crate::OpError>,
    node: &str,
    run: &WorkerRun,
    monitor: &Monitor,
) -> Option<T> {
    match super::guard::guarded(construct) {
        Ok(core) => Some(core),
        Err(e) => {
            run.fail(node, e, monitor);
            None
        }
    }
}

fn node_info(id: &str, index: usize, spec: &OperatorSpec, outputs: usize) -> NodeInfo {
    NodeInfo {
        id: id.to_owned(),
        index,
        input_kinds: spec.inputs.iter().map(|p| p.kind).collect(),
        outputs,
        exchange: spec.exchange,
        delivery: spec.delivery,
        worker: 0,
    }
}

/// One stream of the node's inputs, each record tagged with its input port.
fn merge_inputs<'s>(
    scope: Scope<'s, u64>,
    inputs: Vec<(usize, PortStream<'s>)>,
) -> TaggedStream<'s> {
    let tagged: Vec<TaggedStream<'s>> = inputs
        .into_iter()
        .map(|(port, stream)| {
            let port = port as u8;
            stream.map::<Vec<Tagged>, _, _>(move |payload| (port, payload))
        })
        .collect();
    match tagged.len() {
        0 => empty(scope),
        1 => tagged.into_iter().next().unwrap_or_else(|| empty(scope)),
        _ => scope.concatenate(tagged),
    }
}

/// The per-port streams of a node's tagged output.
fn split_outputs<'s>(tagged: TaggedStream<'s>, outputs: usize) -> Vec<PortStream<'s>> {
    match outputs {
        0 => Vec::new(),
        1 => vec![tagged.map::<Vec<Payload>, _, _>(|(_, payload)| payload)],
        n => tagged.partition::<CapacityContainerBuilder<Vec<Payload>>, _, _>(
            n as u64,
            |(port, payload)| (port as u64, payload),
        ),
    }
}
