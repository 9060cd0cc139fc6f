//! The terminal around a monitor that owns it: `rtbot run` saves the terminal's
//! settings before it starts the monitor's live view, and puts the terminal back itself
//! when the monitor was killed by a signal (SIGKILL, an abort, the OOM killer), which
//! gave it no chance to restore the screen: the alternate screen is left, the cursor
//! shown, the saved settings (echo, line buffering) restored. A monitor that ended
//! otherwise restored the terminal itself, and nothing more is written.

use std::io::{IsTerminal, Write};
use std::os::unix::process::ExitStatusExt;
use std::process::ExitStatus;

/// Leave the alternate screen, show the cursor.
const LEAVE_VIEW: &[u8] = b"\x1b[?1049l\x1b[?25h";

/// The terminal's settings as they were before the live view started.
pub struct Saved {
    termios: Option<libc::termios>,
}

impl Saved {
    /// The settings of the terminal on stdin now (none when stdin is not a terminal).
    pub fn now() -> Saved {
        if !std::io::stdin().is_terminal() {
            return Saved { termios: None };
        }
        // SAFETY: termios is plain data; tcgetattr fills it for a valid descriptor.
        let mut t: libc::termios = unsafe { std::mem::zeroed() };
        // SAFETY: stdin is a terminal; `t` outlives the call.
        let ok = unsafe { libc::tcgetattr(libc::STDIN_FILENO, &mut t) } == 0;
        Saved { termios: ok.then_some(t) }
    }

    /// After the monitor ended with `status`: when a signal killed it, restore the
    /// terminal (returns whether it did).
    pub fn restore_after(&self, status: Option<ExitStatus>) -> bool {
        if status.and_then(|s| s.signal()).is_none() {
            return false;
        }
        if let Some(t) = &self.termios {
            // SAFETY: restoring attributes read from the same descriptor.
            unsafe { libc::tcsetattr(libc::STDIN_FILENO, libc::TCSANOW, t) };
        }
        if std::io::stdout().is_terminal() {
            let mut out = std::io::stdout().lock();
            let _ = out.write_all(LEAVE_VIEW);
            let _ = out.flush();
        }
        true
    }
}
