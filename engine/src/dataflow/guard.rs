//! Calls into plugin cores with panics turned into errors, so a faulty plugin ends the run
//! with a message naming its node instead of a backtrace.

use crate::OpError;
use std::panic::{AssertUnwindSafe, catch_unwind};

pub(crate) fn guarded<R>(f: impl FnOnce() -> Result<R, OpError>) -> Result<R, OpError> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(result) => result,
        Err(panic) => {
            let message = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".to_owned());
            Err(OpError::new(format!("internal error (panic): {message}")))
        }
    }
}
