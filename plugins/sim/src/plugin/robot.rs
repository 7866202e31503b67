//! `sim.robot`: the sink that hands arm and gripper commands to the simulated cell. It runs on
//! worker 0 (`Exchange::Single`) with ordered delivery, so the commands reach the world in
//! timestamp order whatever the worker count; refusals are reported by `sim.cell` on its
//! `metrics` port, where the world checks them against the arm's current state.

use super::link::{LINK_KEY, SimLink};
use flowgrasp_engine::spec::{Exchange, OperatorSpec, PortSpec};
use flowgrasp_engine::{BuildContext, OpError, Operator, Output, Payload, PortKind};
use std::rc::Rc;

pub struct RobotSink {
    link: Rc<SimLink>,
}

impl RobotSink {
    pub fn new(link: Rc<SimLink>) -> Self {
        RobotSink { link }
    }
}

impl Operator for RobotSink {
    fn on_data(
        &mut self,
        _input: usize,
        _time: u64,
        data: Payload,
        _out: &mut Output,
    ) -> Result<(), OpError> {
        match data {
            Payload::Commands(commands) => {
                self.link.push(commands);
                Ok(())
            }
            other => Err(OpError::new(format!(
                "sim.robot: input 'commands' got a '{}' payload",
                other.kind()
            ))),
        }
    }
}

fn build(ctx: &mut BuildContext) -> Result<Box<dyn Operator>, OpError> {
    let link = ctx.shared.get_or_init(LINK_KEY, SimLink::default)?;
    Ok(Box::new(RobotSink::new(link)))
}

pub fn robot_spec() -> OperatorSpec {
    OperatorSpec::operator(
        "sim.robot",
        "simulated UR10 arm and Barrett hand: applies commands to sim.cell's world",
        build,
    )
    .input(PortSpec::new(
        "commands",
        PortKind::Commands,
        "arm and gripper commands",
    ))
    .exchange(Exchange::Single)
    .ordered()
}
