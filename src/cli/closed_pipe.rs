//! A reader of standard output that goes away (`flowgrasp info FILE | head -1`) ends the
//! program at once and quietly, with status 0, whatever was writing: a subcommand's
//! `println!`, a sink writing to `-` on a worker thread, the summary on stderr.
//!
//! Rust's runtime ignores SIGPIPE, so such a write fails with EPIPE instead, and `println!`
//! turns that into a panic (exit 101). Catching the signal here covers every command and
//! thread in one place. Sockets are not concerned: std sends on TCP with MSG_NOSIGNAL, so a
//! lost cluster peer stays an error that the run reports.

/// Installs the SIGPIPE handler; call once, first thing in `main`.
pub fn exit_quietly_on_broken_pipe() {
    #[cfg(unix)]
    {
        extern "C" fn on_broken_pipe(_: libc::c_int) {
            // Only async-signal-safe calls in a handler: `_exit` runs no destructors and
            // flushes nothing, and there is nobody left to read what a flush would write.
            // SAFETY: `_exit` is async-signal-safe and never returns.
            unsafe { libc::_exit(0) }
        }
        // SAFETY: the handler above only calls an async-signal-safe function.
        unsafe {
            libc::signal(
                libc::SIGPIPE,
                on_broken_pipe as *const () as libc::sighandler_t,
            );
        }
    }
}
