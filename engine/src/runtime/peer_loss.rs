//! A cluster peer lost during a run (killed, its machine gone).
//!
//! timely 0.32 has no error path for it: the thread that reads or writes that peer's socket
//! panics with "timely communication error: ...", the panic poisons the queues it shares
//! with the workers, so every worker and the other network threads panic in turn. This
//! panic hook records the first such panic with the peer it names (timely calls those
//! threads `timely:recv-N` and `timely:send-N`, N the peer's process index) and keeps that
//! panic and the cascade after it off stderr, so that the run ends with one line naming the
//! peer.

use std::panic::PanicHookInfo;
use std::sync::{Mutex, Once};

/// The peer that was lost and what timely said about it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Lost {
    pub process: usize,
    pub cause: String,
}

/// timely's prefix of its network panics; it keeps it stable for crates that sniff it.
const TIMELY_NETWORK_PANIC: &str = "timely communication error: ";

/// The loss seen in the current (or last) cluster run; one cluster run at a time per process.
static LOST: Mutex<Option<Lost>> = Mutex::new(None);
/// Whether a cluster run is going on: outside one, every panic goes to the previous hook.
static WATCHING: Mutex<bool> = Mutex::new(false);
static INSTALL: Once = Once::new();

/// Watches for a lost peer while it lives; reads what it saw with `lost`.
pub struct Watch(());

impl Watch {
    pub fn start() -> Watch {
        INSTALL.call_once(|| {
            let previous = std::panic::take_hook();
            std::panic::set_hook(Box::new(move |info| {
                if !absorbed(info) {
                    previous(info);
                }
            }));
        });
        *lock(&LOST) = None;
        *lock(&WATCHING) = true;
        Watch(())
    }

    pub fn lost(&self) -> Option<Lost> {
        lock(&LOST).clone()
    }
}

impl Drop for Watch {
    fn drop(&mut self) {
        *lock(&WATCHING) = false;
    }
}

/// A poisoned lock still holds a usable value here: a plain flag and a plain record.
fn lock<T>(mutex: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    mutex
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// Records a network panic and keeps quiet about it and about every panic after it: in the
/// same run, and in timely's threads even after the run returned (the last of them can end
/// after the workers). Any other panic is left to the previous hook.
fn absorbed(info: &PanicHookInfo<'_>) -> bool {
    let thread = std::thread::current();
    let watching = *lock(&WATCHING);
    let mut lost = lock(&LOST);
    if lost.is_some() && (watching || thread.name().is_some_and(|n| n.starts_with("timely:"))) {
        return true;
    }
    if !watching {
        return false;
    }
    let message = info.payload_as_str().unwrap_or_default();
    let Some(cause) = message.strip_prefix(TIMELY_NETWORK_PANIC) else {
        return false;
    };
    let Some(process) = thread.name().and_then(peer_of_thread) else {
        return false;
    };
    *lost = Some(Lost {
        process,
        cause: cause.to_owned(),
    });
    true
}

/// The peer a timely network thread serves, from its name.
fn peer_of_thread(name: &str) -> Option<usize> {
    name.strip_prefix("timely:recv-")
        .or_else(|| name.strip_prefix("timely:send-"))?
        .parse()
        .ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_peer_is_read_from_timelys_network_thread_names() {
        assert_eq!(peer_of_thread("timely:recv-1"), Some(1));
        assert_eq!(peer_of_thread("timely:send-12"), Some(12));
        assert_eq!(peer_of_thread("timely:work-0"), None);
        assert_eq!(peer_of_thread("main"), None);
    }
}
