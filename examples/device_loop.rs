//! Writing a device: a toy plant in a closed loop.
//!
//! A point mass (1 kg, viscous damping) on a line is the device `toy.point_mass`: it owns
//! its world, advances its own time one step at a time and takes a force on its `force`
//! input. A P controller `toy.p_controller` reads the plant's state and answers with a
//! force towards a set point. The force goes back to the plant over a feedback edge
//! (`examples/device_loop.yaml`): at step T the plant applies every force computed before T,
//! so the loop runs in lock-step and gives the same trajectory on any number of workers.
//!
//! Run: `cargo run --release --example device_loop`

use flowgrasp::engine::operator::{Device, Operator, Output, SourceOutput, SourceStatus};
use flowgrasp::engine::payload::Record;
use flowgrasp::engine::runtime::{RunOptions, RunSummary};
use flowgrasp::engine::spec::{OperatorSpec, ParamSpec, PortSpec};
use flowgrasp::engine::{OpError, Payload, PortKind, Results};
use serde::Deserialize;
use serde_json::json;

const GRAPH: &str = include_str!("device_loop.yaml");

#[derive(Deserialize)]
struct PlantParams {
    step_us: u64,
    damping: f64,
    steps: u64,
}

/// The device's core: state, the force in effect, and the forces delivered since the
/// last step.
struct PointMass {
    params: PlantParams,
    x: f64,
    v: f64,
    force: f64,
    delivered: Vec<(u64, f64)>,
    steps: u64,
    results: Results,
}

impl Device for PointMass {
    fn on_data(&mut self, _input: usize, time: u64, data: Payload) -> Result<(), OpError> {
        let Payload::Records(records) = data else {
            return Err(OpError::new("toy.point_mass: 'force' takes records"));
        };
        for r in records {
            let f = r.0["force"]
                .as_f64()
                .ok_or_else(|| OpError::new(format!("toy.point_mass: no 'force' in {}", r.0)))?;
            self.delivered.push((time, f));
        }
        Ok(())
    }

    fn poll(
        &mut self,
        _inputs: Option<u64>,
        out: &mut SourceOutput,
    ) -> Result<SourceStatus, OpError> {
        let now = out.frontier();
        // The latest force computed before this step wins (inputs come in time order).
        if let Some(&(_, f)) = self.delivered.last() {
            self.force = f;
        }
        self.delivered.clear();
        if self.steps >= self.params.steps {
            self.results.section(
                "plant",
                json!({ "steps": self.steps, "x": self.x, "v": self.v }),
            );
            return Ok(SourceStatus::Done);
        }
        // Semi-implicit Euler over one step: m dv/dt = force - damping v, m = 1 kg.
        let dt = self.params.step_us as f64 * 1e-6;
        self.v += (self.force - self.params.damping * self.v) * dt;
        self.x += self.v * dt;
        self.steps += 1;
        out.emit(
            0,
            now,
            Payload::Records(vec![Record(json!({ "x": self.x, "v": self.v }))]),
        );
        out.advance_to(now + self.params.step_us);
        Ok(SourceStatus::WaitForInputs)
    }
}

#[derive(Deserialize)]
struct ControllerParams {
    set_point: f64,
    kp: f64,
    tolerance: f64,
}

/// The controller: force = kp (set point - x), at the time of the state it answers. It
/// reports when the plant entered the tolerance band around the set point for good.
struct PController {
    params: ControllerParams,
    /// The time of the first state of the current run inside the band.
    inside_since: Option<u64>,
    results: Results,
}

impl Operator for PController {
    fn on_data(
        &mut self,
        _: usize,
        time: u64,
        data: Payload,
        out: &mut Output,
    ) -> Result<(), OpError> {
        let Payload::Records(states) = data else {
            return Ok(());
        };
        let mut forces = Vec::new();
        for x in states.iter().filter_map(|s| s.0["x"].as_f64()) {
            let error = self.params.set_point - x;
            if error.abs() > self.params.tolerance {
                self.inside_since = None;
            } else {
                self.inside_since.get_or_insert(time);
            }
            forces.push(Record(json!({ "force": self.params.kp * error })));
        }
        out.emit(0, time, Payload::Records(forces));
        Ok(())
    }

    fn on_frontier(&mut self, frontier: Option<u64>, _: &mut Output) -> Result<(), OpError> {
        if frontier.is_none() {
            self.results
                .section("control", json!({ "settled_at_us": self.inside_since }));
        }
        Ok(())
    }
}

fn plant_spec() -> OperatorSpec {
    OperatorSpec::device(
        "toy.point_mass",
        "a 1 kg point mass with viscous damping",
        |ctx| {
            Ok(Box::new(PointMass {
                params: ctx.params()?,
                x: 0.0,
                v: 0.0,
                force: 0.0,
                delivered: Vec::new(),
                steps: 0,
                results: ctx.results.clone(),
            }) as Box<dyn Device>)
        },
    )
    .input(PortSpec::new(
        "force",
        PortKind::Records,
        "{force: N}, fed back from a controller",
    ))
    .output(PortSpec::new(
        "state",
        PortKind::Records,
        "{x: m, v: m/s} after each step",
    ))
    .param(ParamSpec::int("step_us", 1000, "integration step, µs").range(1.0, 1e9))
    .param(ParamSpec::float("damping", 6.0, "viscous damping, N s/m").min(0.0))
    .param(ParamSpec::int("steps", 3000, "steps to simulate").range(1.0, 1e9))
}

fn controller_spec() -> OperatorSpec {
    OperatorSpec::operator("toy.p_controller", "force = kp (set_point - x)", |ctx| {
        Ok(Box::new(PController {
            params: ctx.params()?,
            inside_since: None,
            results: ctx.results.clone(),
        }) as Box<dyn Operator>)
    })
    .input(PortSpec::new("state", PortKind::Records, "{x, v}"))
    .output(PortSpec::new("force", PortKind::Records, "{force}"))
    .param(ParamSpec::float("set_point", 1.0, "target position, m"))
    .param(ParamSpec::float("kp", 25.0, "proportional gain, N/m").min(0.0))
    .param(ParamSpec::float("tolerance", 0.001, "band around the set point, m").min(0.0))
    .exchange(flowgrasp::engine::Exchange::Single)
    .ordered()
}

fn run(workers: usize) -> Result<RunSummary, String> {
    let mut registry = flowgrasp::registry();
    registry.register(plant_spec()).register(controller_spec());
    flowgrasp::run_graph_str(GRAPH, registry, &[], &RunOptions::workers(workers))
        .map_err(|e| e.to_string())
}

fn main() {
    match run(1) {
        Ok(summary) if summary.ok() => {
            for name in ["plant", "control"] {
                println!(
                    "{name}: {}",
                    summary.section(name).cloned().unwrap_or_default()
                );
            }
        }
        Ok(summary) => {
            eprintln!("{}", summary.errors.join("\n"));
            std::process::exit(1);
        }
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_p_controller_drives_the_plant_to_the_set_point_through_the_feedback_edge() {
        let one = run(1).unwrap();
        assert!(one.ok(), "{:?}", one.errors);
        let plant = one.section("plant").unwrap().clone();
        assert_eq!(plant["steps"], 3000);
        // The same semi-implicit Euler stepped outside the engine, each force applied one
        // step after the state it answers (as the feedback edge delivers it), ends here after
        // 3 s (nine decay time constants of the damped loop: within 0.1 mm of the set point).
        let (x, v) = (plant["x"].as_f64().unwrap(), plant["v"].as_f64().unwrap());
        assert!((x - 0.9999461856862842).abs() < 1e-12, "x = {x}");
        assert!((v + 0.00040248149930612807).abs() < 1e-12, "v = {v}");
        // It entered the 1 mm band for good at this step (lock-step: the same every run).
        let control = one.section("control").unwrap().clone();
        assert_eq!(control["settled_at_us"], 2_031_000);
        // Two workers: the same trajectory, so the same figures.
        let two = run(2).unwrap();
        assert_eq!(two.section("plant"), Some(&plant));
        assert_eq!(two.section("control"), Some(&control));
    }
}
