//! flowgrasp's Universal Robots plugin: `ur.rtde`, an arm over the wire as a device node
//! (state over RTDE, commands as URScript), speaking through the protocol crate
//! `flowgrasp-ur-protocol` as the served controller of `flowgrasp sim serve` does.

mod device;
mod limits;
mod params;
mod rtde_link;
mod sample;
mod script;
mod script_link;

pub use device::RtdeDevice;
pub use limits::Limits;
pub use params::RtdeParams;

use flowgrasp_engine::param_rules::refuse;
use flowgrasp_engine::spec::{OperatorSpec, PortSpec};
use flowgrasp_engine::{BuildContext, Device, OpError, PortKind, Registry};

fn build(ctx: &mut BuildContext) -> Result<Box<dyn Device>, OpError> {
    let p: RtdeParams = ctx.params()?;
    refuse(params::problems(&p))?;
    let device = RtdeDevice::connect(&p).map_err(OpError::new)?;
    Ok(Box::new(device))
}

pub fn rtde_spec() -> OperatorSpec {
    OperatorSpec::device("ur.rtde", "a Universal Robots arm over the wire (real, URSim or `flowgrasp sim serve`): state over RTDE at the robot's rate, commands as URScript within the node's limits; a safety stop, a refused command, a stall or a lost connection stops the arm and fails the run", build)
        .input(PortSpec::new("commands", PortKind::Commands, "arm commands, fed back from the controller (feedback: true); the newest of each batch is sent, gripper commands are ignored").optional())
        .output(PortSpec::new("robot_state", PortKind::RobotState, "joints, TCP pose and speed, robot and safety mode, controller time, at the RTDE frequency"))
        .output(PortSpec::new("metrics", PortKind::Records, "the connection, a fault's reason, and a summary at the end (samples, commands sent)"))
        .params(params::params())
        .validate(|p: &RtdeParams, _| params::problems(p))
}

pub fn register(registry: &mut Registry) {
    registry.register(rtde_spec());
}
