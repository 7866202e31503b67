//! The embedded interpreter and the host module (host.py) that the core calls.

use flowgrasp_engine::OpError;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::PyModule;

static HOST: PyOnceLock<Py<PyModule>> = PyOnceLock::new();

/// Runs `f` holding the interpreter (started on first use).
pub fn attach<R>(f: impl for<'py> FnOnce(Python<'py>) -> R) -> R {
    Python::initialize();
    Python::attach(f)
}

/// The host module, loaded once per process (it puts `$VIRTUAL_ENV`'s site-packages on the
/// path and imports NumPy).
pub fn host(py: Python<'_>) -> Result<&Bound<'_, PyModule>, OpError> {
    HOST.get_or_try_init(py, || {
        PyModule::from_code(
            py,
            c_str(include_str!("host.py")).as_c_str(),
            c"flowgrasp/host.py",
            c"flowgrasp_host",
        )
        .map(Bound::unbind)
    })
    .map(|m| m.bind(py))
    .map_err(|e| {
        OpError::new(format!(
            "cannot start Python {}: {} (set VIRTUAL_ENV to a virtual environment with numpy, or PYTHONPATH)",
            Python::version_str().split_whitespace().next().unwrap_or(""),
            message(py, &e)
        ))
    })
}

fn c_str(text: &str) -> std::ffi::CString {
    // host.py holds no NUL byte; a test loads it.
    std::ffi::CString::new(text).unwrap_or_default()
}

/// A Python exception as one line, `TYPE: MESSAGE`.
pub fn message(py: Python<'_>, e: &PyErr) -> String {
    let kind = e
        .get_type(py)
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "Exception".into());
    format!("{kind}: {}", e.value(py))
}
