//! The terminal while the live view owns it.
//!
//! [`Tui::start`] draws on a duplicate of the terminal's descriptor and points the
//! process's own stdout and stderr (descriptors 1 and 2) at `monitor.log` in the run
//! folder: whatever the monitor, its bridge or a library prints lands there (and in the
//! view's log pane), never between two frames. Dropping the [`Tui`] (at the end, on
//! Ctrl-C, on a panic's unwinding) leaves the alternate screen, shows the cursor, gives
//! back echo and the two descriptors, then prints what went to the log meanwhile.

use super::screen::{Screen, render};
use std::fs::File;
use std::io::{self, IsTerminal, Read, Seek, SeekFrom, Write};
use std::os::fd::{AsRawFd, FromRawFd, RawFd};
use std::path::{Path, PathBuf};

/// The log the process's stdout and stderr go to while the view is on (in the run folder).
pub const LOG_NAME: &str = "monitor.log";

/// The live screen (alternate screen, cursor hidden, echo off); restored on drop.
pub struct Tui {
    terminal: ratatui::Terminal<ratatui::backend::CrosstermBackend<File>>,
    saved_termios: Option<libc::termios>,
    /// The original stdout and stderr, and the log they point to meanwhile.
    redirected: Option<Redirect>,
}

struct Redirect {
    stdout: RawFd,
    stderr: RawFd,
    log: PathBuf,
    from: u64,
}

/// A duplicate of `fd` (close-on-exec).
fn dup(fd: RawFd) -> io::Result<RawFd> {
    // SAFETY: fcntl on a descriptor this process has; the result is checked.
    let d = unsafe { libc::fcntl(fd, libc::F_DUPFD_CLOEXEC, 3) };
    if d < 0 { Err(io::Error::last_os_error()) } else { Ok(d) }
}

fn dup2(from: RawFd, to: RawFd) -> io::Result<()> {
    // SAFETY: dup2 of descriptors this process has; the result is checked.
    if unsafe { libc::dup2(from, to) } < 0 { Err(io::Error::last_os_error()) } else { Ok(()) }
}

impl Tui {
    /// Take over the terminal on stdout; the process's stdout and stderr go to `log`
    /// (appended) until the view ends.
    pub fn start(log: &Path) -> io::Result<Tui> {
        use ratatui::crossterm::{cursor, execute, terminal};
        io::stdout().flush()?;
        let tty = dup(libc::STDOUT_FILENO)?;
        // SAFETY: `tty` was just duplicated and is owned by nobody else.
        let out = unsafe { File::from_raw_fd(tty) };
        let terminal = ratatui::Terminal::new(ratatui::backend::CrosstermBackend::new(out))?;
        let mut tui = Tui { terminal, saved_termios: disable_echo(), redirected: None };
        // From here on a failure restores the terminal (drop).
        let b = tui.terminal.backend_mut();
        execute!(b, terminal::EnterAlternateScreen, cursor::Hide, terminal::Clear(terminal::ClearType::All))?;
        tui.redirected = Some(redirect(log)?);
        Ok(tui)
    }

    /// Redraw (after a resize the whole screen is cleared and drawn again).
    pub fn draw(&mut self, screen: &Screen) -> io::Result<()> {
        self.terminal.draw(|f| render(f, screen)).map(|_| ())
    }
}

/// Point descriptors 1 and 2 at `log`; returns the originals.
fn redirect(log: &Path) -> io::Result<Redirect> {
    let f = File::options().create(true).append(true).open(log)?;
    let from = f.metadata()?.len();
    io::stderr().flush()?;
    let stdout = dup(libc::STDOUT_FILENO)?;
    let stderr = dup(libc::STDERR_FILENO)?;
    dup2(f.as_raw_fd(), libc::STDOUT_FILENO)?;
    dup2(f.as_raw_fd(), libc::STDERR_FILENO)?;
    Ok(Redirect { stdout, stderr, log: log.to_path_buf(), from })
}

impl Drop for Tui {
    fn drop(&mut self) {
        use ratatui::crossterm::{cursor, execute, terminal};
        let _ = execute!(self.terminal.backend_mut(), terminal::LeaveAlternateScreen, cursor::Show);
        let _ = self.terminal.backend_mut().flush();
        if let Some(t) = self.saved_termios {
            // SAFETY: restoring the attributes read from the same descriptor.
            unsafe { libc::tcsetattr(libc::STDIN_FILENO, libc::TCSANOW, &t) };
        }
        if let Some(r) = self.redirected.take() {
            let _ = io::stdout().flush();
            let _ = dup2(r.stdout, libc::STDOUT_FILENO);
            let _ = dup2(r.stderr, libc::STDERR_FILENO);
            // SAFETY: the duplicates made in `redirect`, closed once.
            unsafe {
                libc::close(r.stdout);
                libc::close(r.stderr);
            }
            print_since(&r.log, r.from);
        }
    }
}

/// The lines written to `log` from byte `from` on: what the view held back.
fn print_since(log: &Path, from: u64) {
    let Ok(mut f) = File::open(log) else { return };
    let mut text = String::new();
    if f.seek(SeekFrom::Start(from)).is_ok() && f.read_to_string(&mut text).is_ok() && !text.is_empty() {
        let mut out = io::stdout().lock();
        let _ = out.write_all(text.as_bytes());
        let _ = out.flush();
    }
}

/// Turn off echo and line buffering on stdin (keeping ISIG, so Ctrl-C still signals);
/// returns the previous settings, or `None` if stdin is not a terminal.
fn disable_echo() -> Option<libc::termios> {
    if !io::stdin().is_terminal() {
        return None;
    }
    // SAFETY: termios is plain data; tcgetattr fills it for a valid descriptor.
    unsafe {
        let mut t: libc::termios = std::mem::zeroed();
        if libc::tcgetattr(libc::STDIN_FILENO, &mut t) != 0 {
            return None;
        }
        let saved = t;
        t.c_lflag &= !(libc::ECHO | libc::ICANON);
        if libc::tcsetattr(libc::STDIN_FILENO, libc::TCSANOW, &t) != 0 {
            return None;
        }
        Some(saved)
    }
}
