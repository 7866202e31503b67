//! `barrett.bh8`: the Barrett BH8 hand over its supervisory protocol. It takes the gripper
//! commands that `sim.cell`'s hand takes (the arm's commands on the same port are for the
//! arm's node and pass by) and, after each one the hand has completed, reads the finger
//! positions (`FGET P`) and emits them. Each command waits for the hand's prompt, which
//! comes when the motion is over; a hand error, a malformed reply, a reply without its
//! prompt or no answer within `timeout_s` stops the run with that error.

use crate::link::Link;
use flowgrasp_bh8_protocol::units::Scale;
use flowgrasp_bh8_protocol::{Command, Motors, Verb, units};
use flowgrasp_engine::param_rules::refusal;
use flowgrasp_engine::payload::{Command as CellCommand, GripperCommand, Record};
use flowgrasp_engine::spec::{OperatorSpec, ParamProblem, ParamSpec, PortSpec};
use flowgrasp_engine::{
    BuildContext, Device, OpError, Payload, PortKind, SourceOutput, SourceStatus,
};
use serde::Deserialize;
use std::path::Path;
use std::time::Duration;

pub const COMMANDS: usize = 0;
pub const STATE: usize = 0;

#[derive(Clone, Debug, Deserialize)]
pub struct Bh8Params {
    pub port: String,
    pub baud: u32,
    pub timeout_s: f64,
    pub initialize: bool,
    pub max_aperture_m: f64,
    pub finger_counts: i32,
    pub spread_counts: i32,
}

fn params() -> Vec<ParamSpec> {
    vec![
        ParamSpec::string("port", "", "the hand's serial device (/dev/ttyS0, /dev/ttyUSB0, a pty), or tcp:HOST:PORT for a serial-to-TCP bridge").required(),
        ParamSpec::int("baud", 9600, "serial baud rate (the hand's default is 9600)").range(300.0, 115_200.0),
        ParamSpec::float("timeout_s", 5.0, "longest wait for a reply's prompt (a command's motion included), seconds").range(0.01, 600.0),
        ParamSpec::bool("initialize", true, "send HI (find the limits, open) when connecting"),
        ParamSpec::float("max_aperture_m", 0.30, "opening of the open hand between the finger sides, metres: a preshape's opening maps onto finger counts with it").range(0.01, 1.0),
        ParamSpec::int("finger_counts", i64::from(units::FINGER_CLOSED), "encoder counts of a closed finger (BH8-262: 17500; BH8-280: about 195000)").range(1.0, 1e7),
        ParamSpec::int("spread_counts", i64::from(units::SPREAD_MAX), "encoder counts of the spread at pi rad (BH8-262: 3150; BH8-280: about 35950)").range(1.0, 1e7),
    ]
}

/// Where the hand is: a serial device, or a bridge's address after `tcp:`.
enum Place<'a> {
    Serial(&'a str),
    Tcp(&'a str),
}

fn place(port: &str) -> Result<Place<'_>, String> {
    let Some(addr) = port.strip_prefix(TCP_PREFIX) else {
        return if port.is_empty() {
            Err("is empty: give the hand's serial device or tcp:HOST:PORT".into())
        } else {
            Ok(Place::Serial(port))
        };
    };
    match addr.rsplit_once(':') {
        Some((host, n)) if !host.is_empty() && n.parse::<u16>().is_ok() => Ok(Place::Tcp(addr)),
        _ => Err(format!("'{port}' is not tcp:HOST:PORT")),
    }
}

/// The prefix of a serial-to-TCP bridge's address in `port`.
const TCP_PREFIX: &str = "tcp:";

fn problems(p: &Bh8Params, _: &Path) -> Vec<ParamProblem> {
    match place(&p.port) {
        Ok(_) => vec![],
        Err(e) => vec![ParamProblem::new("port", e)],
    }
}

/// What the hand is told for one gripper command.
fn bh8_command(command: &GripperCommand, p: &Bh8Params) -> Command {
    let fingers = Scale::new(p.finger_counts, 1.0);
    let spread = Scale::new(p.spread_counts, std::f64::consts::PI);
    let (motors, verb) = match command {
        GripperCommand::Open => (Motors::FINGERS, Verb::Open),
        GripperCommand::Close => (Motors::FINGERS, Verb::Close),
        GripperCommand::Spread(angle) => {
            (Motors::SPREAD, Verb::Move(Some(spread.to_counts(*angle))))
        }
        // The pre-grasp opening as the closure of all three fingers (the paper commands them
        // with the same joint value).
        GripperCommand::Preshape(aperture) => {
            let closure = (1.0 - aperture / p.max_aperture_m).clamp(0.0, 1.0);
            (
                Motors::FINGERS,
                Verb::Move(Some(fingers.to_counts(closure))),
            )
        }
    };
    Command::new(motors, verb)
}

pub struct Bh8Device {
    params: Bh8Params,
    link: Option<Link>,
    /// Gripper commands delivered since the last poll, with their stamps.
    pending: Vec<(u64, GripperCommand)>,
}

impl Bh8Device {
    pub fn new(params: Bh8Params) -> Bh8Device {
        Bh8Device {
            params,
            link: None,
            pending: Vec::new(),
        }
    }

    fn connect(&self) -> Result<Link, String> {
        let timeout = Duration::from_secs_f64(self.params.timeout_s);
        let mut link = match place(&self.params.port)? {
            Place::Serial(path) => Link::serial(path, self.params.baud, timeout)?,
            Place::Tcp(addr) => Link::tcp(addr, timeout)?,
        };
        link.sync()?;
        if self.params.initialize {
            link.exchange(&Command::new(Motors::ALL, Verb::Hi))?
                .nothing()
                .map_err(|e| format!("'HI': {e}"))?;
        }
        Ok(link)
    }

    /// The positions of the four motors, read with `FGET P`, as a state record.
    fn state(link: &mut Link, p: &Bh8Params, t: u64, after: &str) -> Result<Record, String> {
        let get = Command::new(Motors::ALL, Verb::Get(vec!["P".into()]));
        let positions = link
            .exchange(&get)?
            .integers(4)
            .map_err(|e| format!("'{get}': {e}"))?;
        let fingers = Scale::new(p.finger_counts, 1.0);
        let spread = Scale::new(p.spread_counts, std::f64::consts::PI);
        let closure = positions[..3]
            .iter()
            .map(|&c| fingers.from_counts(c))
            .sum::<f64>()
            / 3.0;
        Ok(Record::new(serde_json::json!({
            "type": "hand",
            "t": t,
            "after": after,
            "positions": positions,
            "closure": closure,
            "spread": spread.from_counts(positions[3]),
        })))
    }

    fn run(&mut self, out: &mut SourceOutput) -> Result<(), String> {
        let t = out.frontier();
        let mut records = Vec::new();
        if self.link.is_none() {
            let mut link = self.connect()?;
            records.push(Self::state(&mut link, &self.params, t, "connect")?);
            self.link = Some(link);
        }
        let Some(link) = self.link.as_mut() else {
            return Ok(());
        };
        let mut pending = std::mem::take(&mut self.pending);
        pending.sort_by_key(|(stamp, _)| *stamp);
        for (_, command) in pending {
            let bh8 = bh8_command(&command, &self.params);
            link.exchange(&bh8)?
                .nothing()
                .map_err(|e| format!("'{bh8}': {e}"))?;
            records.push(Self::state(link, &self.params, t, &bh8.to_string())?);
        }
        if !records.is_empty() {
            out.emit(STATE, t, Payload::Records(records));
        }
        Ok(())
    }
}

impl Device for Bh8Device {
    fn on_data(&mut self, input: usize, time: u64, data: Payload) -> Result<(), OpError> {
        match (input, data) {
            (COMMANDS, Payload::Commands(commands)) => {
                for command in commands {
                    if let CellCommand::Gripper { t, command } = command {
                        self.pending.push((t.max(time), command));
                    }
                }
                Ok(())
            }
            (_, other) => Err(OpError::new(format!(
                "input 'commands' got a '{}' payload",
                other.kind()
            ))),
        }
    }

    fn poll(
        &mut self,
        inputs: Option<u64>,
        out: &mut SourceOutput,
    ) -> Result<SourceStatus, OpError> {
        self.run(out).map_err(OpError::new)?;
        match inputs {
            Some(frontier) => {
                out.advance_to(frontier);
                Ok(SourceStatus::WaitForInputs)
            }
            None => Ok(SourceStatus::Done),
        }
    }
}

fn build(ctx: &mut BuildContext) -> Result<Box<dyn Device>, OpError> {
    let params: Bh8Params = ctx.params()?;
    let found = problems(&params, &ctx.base_dir);
    if !found.is_empty() {
        return Err(refusal(&found));
    }
    Ok(Box::new(Bh8Device::new(params)))
}

pub fn bh8_spec() -> OperatorSpec {
    OperatorSpec::device(
        "barrett.bh8",
        "Barrett BH8 hand over its RS-232 supervisory protocol (serial device or serial-to-TCP bridge): gripper commands in, finger positions out",
        build,
    )
    .input(PortSpec::new("commands", PortKind::Commands, "gripper commands (preshape = GM, close = GC, open = GO, spread = SM); arm commands pass by. Unconnected: the node connects, initialises, reads the positions once and ends").optional())
    .output(PortSpec::new("state", PortKind::Records, "after connecting and after each completed command: the four motors' encoder positions (FGET P), the closure and the spread"))
    .params(params())
    .validate(problems)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> Bh8Params {
        Bh8Params {
            port: "tcp:127.0.0.1:30005".into(),
            baud: 9600,
            timeout_s: 1.0,
            initialize: true,
            max_aperture_m: 0.3,
            finger_counts: 17_500,
            spread_counts: 3150,
        }
    }

    #[test]
    fn gripper_commands_become_bh8_lines() {
        let line = |c: GripperCommand| bh8_command(&c, &p()).to_string();
        assert_eq!(line(GripperCommand::Open), "GO");
        assert_eq!(line(GripperCommand::Close), "GC");
        assert_eq!(
            line(GripperCommand::Spread(std::f64::consts::FRAC_PI_2)),
            "SM 1575"
        );
        // 0.18 m of 0.30 m open: closure 0.4 = 7000 counts.
        assert_eq!(line(GripperCommand::Preshape(0.18)), "GM 7000");
    }

    #[test]
    fn the_hand_is_on_a_serial_device_or_behind_a_bridge() {
        let problem = |port: &str| {
            let p = Bh8Params {
                port: port.into(),
                ..p()
            };
            problems(&p, Path::new("."))
                .iter()
                .map(|p| p.to_string())
                .collect::<Vec<_>>()
        };
        assert!(problem("tcp:127.0.0.1:30005").is_empty());
        assert!(problem("/dev/ttyUSB0").is_empty());
        assert_eq!(
            problem("tcp:localhost"),
            ["parameter 'port' 'tcp:localhost' is not tcp:HOST:PORT"]
        );
        assert_eq!(
            problem("tcp::4001"),
            ["parameter 'port' 'tcp::4001' is not tcp:HOST:PORT"]
        );
        assert_eq!(
            problem(""),
            ["parameter 'port' is empty: give the hand's serial device or tcp:HOST:PORT"]
        );
    }
}
