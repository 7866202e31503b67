//! A [`Source`] runs as a device with no inputs: the device adapter holds its capability,
//! paces its polls and spreads its records over the workers.

use super::TaggedStream;
use super::device_node::{DeviceInfo, device_node};
use super::stats::{Monitor, WorkerRun};
use crate::OpError;
use crate::operator::{Device, Source, SourceOutput, SourceStatus};
use crate::payload::Payload;
use std::rc::Rc;
use std::sync::Arc;
use timely::dataflow::operators::generic::operator::empty;
use timely::dataflow::{ProbeHandle, Scope};

pub(crate) struct SourceInfo {
    pub id: String,
    pub index: usize,
    pub outputs: usize,
}

/// A source seen as a device that never gets input.
struct SourceDevice(Box<dyn Source>);

impl Device for SourceDevice {
    fn on_data(&mut self, input: usize, _time: u64, _data: Payload) -> Result<(), OpError> {
        Err(OpError::new(format!("a source has no input {input}")))
    }

    fn poll(
        &mut self,
        _inputs: Option<u64>,
        out: &mut SourceOutput,
    ) -> Result<SourceStatus, OpError> {
        self.0.poll(out)
    }
}

pub(crate) fn source_node<'s>(
    scope: Scope<'s, u64>,
    info: SourceInfo,
    core: Option<Box<dyn Source>>,
    probe: ProbeHandle<u64>,
    run: Rc<WorkerRun>,
    monitor: Arc<Monitor>,
) -> TaggedStream<'s> {
    let info = DeviceInfo {
        id: info.id,
        index: info.index,
        input_kinds: Vec::new(),
        outputs: info.outputs,
    };
    let core = core.map(|c| Box::new(SourceDevice(c)) as Box<dyn Device>);
    device_node(empty(scope), info, core, probe, run, monitor)
}
