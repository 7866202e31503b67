//! The served hand's serial line as a pseudo-terminal: a client opens the slave's path
//! (printed at start and in the report) as it would open /dev/ttyS0 or a USB adapter.
//! The server keeps a slave descriptor of its own, so that the line outlives each client
//! (a master whose slave is closed reads EIO), and puts the line in raw mode, so that the
//! terminal driver neither echoes the hand's replies back to it nor turns CR into LF.

use super::controller::ToWorld;
use super::hand_conn;
use nix::pty::openpty;
use nix::sys::termios::{SetArg, cfmakeraw, tcgetattr, tcsetattr};
use nix::unistd::ttyname;
use std::fs::File;
use std::os::fd::{AsRawFd, FromRawFd};
use std::path::PathBuf;
use std::sync::mpsc::Sender;
use std::time::Duration;

pub struct HandPty {
    pub path: PathBuf,
    master: File,
    slave: File,
}

impl HandPty {
    pub fn open() -> Result<HandPty, String> {
        let why = |e: nix::Error| format!("cannot open a pseudo-terminal for the hand: {e}");
        let pty = openpty(None, None).map_err(why)?;
        // SAFETY: openpty has just created both descriptors; nothing else owns them.
        let (master, slave) =
            unsafe { (File::from_raw_fd(pty.master), File::from_raw_fd(pty.slave)) };
        let mut termios = tcgetattr(slave.as_raw_fd()).map_err(why)?;
        cfmakeraw(&mut termios);
        tcsetattr(slave.as_raw_fd(), SetArg::TCSANOW, &termios).map_err(why)?;
        let path = ttyname(slave.as_raw_fd()).map_err(why)?;
        Ok(HandPty {
            path,
            master,
            slave,
        })
    }

    /// Serves the line on its own thread for as long as the process runs.
    pub fn serve(self, to_world: Sender<ToWorld>) {
        std::thread::spawn(move || {
            let _slave = self.slave;
            loop {
                hand_conn::session(&self.master, &self.master, to_world.clone());
                // The world has gone (shutdown), or the line failed: do not spin.
                std::thread::sleep(Duration::from_millis(50));
            }
        });
    }
}
