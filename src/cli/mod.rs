//! Subcommands of `flowgrasp`. Exit status: 0 success, 1 runtime failure, 2 bad usage or a
//! bad graph.
//!
//! [`main_with`] is the whole command line as a library call: a program of its own that
//! registers its operators gets every subcommand with them (the `flowgrasp` binary is that
//! call with nothing added; examples/plugin-crate/ is a program that adds one).

mod calibrate;
mod catalogue;
mod child_run;
mod closed_pipe;
mod experiment_progress;
mod experiments;
mod files;
mod html;
mod logging;
mod progress;
mod report;
mod run;
mod sim;
mod summary_table;

use crate::engine::Registry;
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

/// Exit codes.
pub const RUNTIME_FAILURE: u8 = 1;
pub const BAD_USAGE: u8 = 2;

/// A failed command: what to print and the exit status.
pub struct Failure {
    pub code: u8,
    pub message: String,
}

impl Failure {
    pub fn runtime(message: impl Into<String>) -> Self {
        Failure {
            code: RUNTIME_FAILURE,
            message: message.into(),
        }
    }
    pub fn usage(message: impl Into<String>) -> Self {
        Failure {
            code: BAD_USAGE,
            message: message.into(),
        }
    }
}

#[derive(Parser)]
#[command(
    name = "flowgrasp",
    version,
    about = "Event-camera robotics engine: dataflow graphs of event operators, replay and a simulated grasping cell"
)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a graph file.
    Run(run::RunArgs),
    /// Run an experiment set (graphs + overrides) for several seeds and summarise the reports.
    Experiments(experiments::ExperimentsArgs),
    /// Hand-eye calibration: scan a fixture at a known place from several heights and fit
    /// the camera's mounting (writes the hand_eye_calibration parameter).
    Calibrate(calibrate::CalibrateArgs),
    /// Check graph files and report every problem.
    Check {
        /// Graph files (YAML).
        #[arg(required = true)]
        graphs: Vec<PathBuf>,
        /// Overrides NODE.PARAM=VALUE, as for `run`.
        #[arg(long = "set", value_name = "NODE.PARAM=VALUE")]
        set: Vec<String>,
    },
    /// List every operator, source and sink.
    Operators,
    /// Describe one operator: ports, parameters, exchange.
    Describe {
        /// Operator name, e.g. filter.roi.
        name: String,
    },
    /// Print a JSON description of an event file.
    Info {
        file: PathBuf,
        /// File format (default: detected).
        #[arg(long, default_value = "auto")]
        format: String,
        /// A reader option, as the replay source's parameter (on_error=skip, topic=/events, stream=0).
        #[arg(long = "opt", value_name = "KEY=VALUE")]
        options: Vec<String>,
    },
    /// List the attached USB event cameras (serial, model, geometry) as JSON: `[]` when none.
    Devices,
    /// The simulated work cell: render views, record streams.
    #[command(subcommand)]
    Sim(sim::SimCommand),
    /// Convert an event file to another format (by the output's extension).
    Convert {
        input: PathBuf,
        output: PathBuf,
        /// Input format (default: detected).
        #[arg(long, default_value = "auto")]
        format: String,
        /// A reader option, as the replay source's parameter (on_error=skip, topic=/events, stream=0).
        #[arg(long = "opt", value_name = "KEY=VALUE")]
        options: Vec<String>,
    },
}

/// Runs the `flowgrasp` command line on this process's arguments with every built-in
/// operator, source and sink plus those `register` adds (a name already taken replaces the
/// built-in one), and returns the exit status: `run`, `check`, `describe`, `operators`,
/// `experiments` and `calibrate` (which run graphs as subprocesses of this same program)
/// all know the added operators.
///
/// ```no_run
/// fn main() -> std::process::ExitCode {
///     flowgrasp::cli::main_with(|_registry| {
///         // registry.register(my_operator_spec());
///     })
/// }
/// ```
pub fn main_with(register: impl FnOnce(&mut Registry)) -> ExitCode {
    closed_pipe::exit_quietly_on_broken_pipe();
    logging::init();
    let args = Cli::parse();
    let mut registry = crate::registry();
    register(&mut registry);
    match dispatch(args, registry) {
        Ok(()) => ExitCode::SUCCESS,
        Err(failure) => {
            eprintln!("{}", failure.message.trim_end());
            ExitCode::from(failure.code)
        }
    }
}

/// Runs one parsed command line against `registry`.
pub fn dispatch(cli: Cli, registry: Registry) -> Result<(), Failure> {
    match cli.command {
        Command::Run(args) => run::run(args, registry),
        Command::Experiments(args) => experiments::run(args),
        Command::Calibrate(args) => calibrate::run(args),
        Command::Check { graphs, set } => run::check(&graphs, &set, &registry),
        Command::Operators => catalogue::list(&registry),
        Command::Describe { name } => catalogue::describe(&name, &registry),
        Command::Info {
            file,
            format,
            options,
        } => files::info(&file, &format, &options),
        Command::Convert {
            input,
            output,
            format,
            options,
        } => files::convert(&input, &output, &format, &options),
        Command::Sim(command) => sim::run(command),
        Command::Devices => devices(),
    }
}

/// `flowgrasp devices`: the cameras `camera.usb` can open.
fn devices() -> Result<(), Failure> {
    let cameras = flowgrasp_usbcam::list_cameras().map_err(Failure::runtime)?;
    if let Some(why) = flowgrasp_usbcam::no_usb_bus() {
        eprintln!("devices: {why}: no cameras");
    }
    let text =
        serde_json::to_string_pretty(&cameras).map_err(|e| Failure::runtime(e.to_string()))?;
    println!("{text}");
    Ok(())
}
