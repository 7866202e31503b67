//! The Python virtual environment of the third-party clients (.ci/python-env) and scripts
//! of tests/python run in it in the background. Tests fail, never skip, without it.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

pub fn python() -> PathBuf {
    let python = std::env::var_os("FLOWGRASP_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python"));
    assert!(
        python.exists(),
        "{} not found: run .ci/python-env to create the virtual environment (or set FLOWGRASP_PYTHON)",
        python.display()
    );
    python
}

/// The virtual environment `python()` belongs to (VIRTUAL_ENV for the embedded interpreter).
pub fn venv() -> PathBuf {
    let python = python();
    python
        .parent()
        .and_then(Path::parent)
        .map(Path::to_path_buf)
        .unwrap_or_else(|| panic!("{}: not inside a venv's bin/", python.display()))
}

/// A script of tests/python running in the background; its output goes to files, so a
/// full pipe never blocks it.
pub struct Script {
    name: String,
    child: Child,
    stdout: PathBuf,
    stderr: PathBuf,
}

impl Script {
    pub fn start(script: &str, args: &[&str], scratch: &std::path::Path) -> Script {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("tests/python")
            .join(script);
        let stdout = scratch.join(format!("{script}.stdout"));
        let stderr = scratch.join(format!("{script}.stderr"));
        let child = Command::new(python())
            .arg(&path)
            .args(args)
            .stdin(Stdio::null())
            .stdout(std::fs::File::create(&stdout).expect("stdout file"))
            .stderr(std::fs::File::create(&stderr).expect("stderr file"))
            .spawn()
            .expect("start python");
        Script {
            name: format!("{script} {args:?}"),
            child,
            stdout,
            stderr,
        }
    }

    /// Waits for the script at most `limit` and parses the last line of its output as
    /// JSON; it must succeed.
    pub fn finish(mut self, limit: Duration) -> Value {
        let end = Instant::now() + limit;
        let status = loop {
            if let Some(status) = self.child.try_wait().expect("wait for python") {
                break status;
            }
            if Instant::now() > end {
                let _ = self.child.kill();
                let _ = self.child.wait();
                panic!("{} ran past {limit:?}: {}", self.name, self.log());
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        let out = std::fs::read_to_string(&self.stdout).unwrap_or_default();
        assert!(
            status.success(),
            "{} failed ({status:?}); if dv_processing is missing run .ci/python-env\n{out}\n{}",
            self.name,
            self.log()
        );
        serde_json::from_str(out.lines().last().unwrap_or(""))
            .unwrap_or_else(|e| panic!("{}: {e}: {out}\n{}", self.name, self.log()))
    }

    /// Waits until the script has printed a line starting with `text` on stderr.
    pub fn wait_for(&mut self, text: &str, limit: Duration) {
        let end = Instant::now() + limit;
        while !self.log().lines().any(|l| l.starts_with(text)) {
            if Instant::now() > end || matches!(self.child.try_wait(), Ok(Some(_))) {
                panic!("{} did not print {text:?}: {}", self.name, self.log());
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    fn log(&self) -> String {
        std::fs::read_to_string(&self.stderr).unwrap_or_default()
    }
}

impl Drop for Script {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}
