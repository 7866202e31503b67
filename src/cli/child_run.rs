//! Runs a graph as a `flowgrasp run` subprocess of this binary, with `--set` overrides and an
//! optional `--report`, its stdout and stderr going to files (experiments, calibration).

use std::path::Path;
use std::process::{Command, Stdio};

/// Runs `flowgrasp run graph --set ... [--report report]`; an error says how it ended and
/// the last line it logged.
pub fn run_graph(
    graph: &Path,
    sets: &[String],
    report: Option<&Path>,
    stdout: &Path,
    stderr: &Path,
) -> Result<(), String> {
    let exe = std::env::current_exe().map_err(|e| format!("cannot find this program: {e}"))?;
    let create = |p: &Path| {
        std::fs::File::create(p).map_err(|e| format!("{}: cannot create: {e}", p.display()))
    };
    let (out, log) = (create(stdout)?, create(stderr)?);
    let mut command = Command::new(exe);
    command.arg("run").arg(graph);
    for s in sets {
        command.arg("--set").arg(s);
    }
    if let Some(report) = report {
        command.arg("--report").arg(report);
    }
    let status = command
        .stdin(Stdio::null())
        .stdout(out)
        .stderr(log)
        .status()
        .map_err(|e| format!("cannot start: {e}"))?;
    if status.success() {
        return Ok(());
    }
    let last_line = std::fs::read_to_string(stderr)
        .ok()
        .and_then(|t| {
            t.lines()
                .rev()
                .find(|l| !l.trim().is_empty())
                .map(String::from)
        })
        .unwrap_or_default();
    Err(format!(
        "exit {}: {last_line}",
        status.code().map_or("signal".into(), |c| c.to_string())
    ))
}
