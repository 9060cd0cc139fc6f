//! Child processes of a run, as the launcher, `rtbot chaos` and the end-to-end tests
//! start them: each gets a death signal (it ends when the process that started it
//! dies: no orphan keeps a robot powered), is signalled and waited for with a timeout,
//! and is ended when dropped (SIGTERM, then SIGKILL after a grace period).

use std::fs::File;
use std::io;
use std::os::unix::process::CommandExt;
use std::path::PathBuf;
use std::process::{Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// Where a child's stdout and stderr go.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Output {
    /// Discarded.
    Null,
    /// This process's own (the terminal).
    Inherit,
    /// Both appended to this file (created if missing).
    File(PathBuf),
    /// Stdout discarded, stderr this process's own (as tests want it).
    Stderr,
    /// Both piped to this process ([`ChildProc::take_stderr`], [`ChildProc::take_stdout`]).
    Piped,
}

/// A started child; see the module docs.
#[derive(Debug)]
pub struct ChildProc {
    child: std::process::Child,
    name: String,
    status: Option<ExitStatus>,
    /// Time to wait after SIGTERM before SIGKILL when dropped.
    pub grace: Duration,
}

impl ChildProc {
    /// Start `cmd` (stdin closed, output as given) as `name`, with SIGTERM as its death
    /// signal: if this process dies, the child gets SIGTERM (and ends as on Ctrl-C).
    pub fn spawn(name: &str, mut cmd: Command, output: &Output) -> io::Result<ChildProc> {
        cmd.stdin(Stdio::null());
        match output {
            Output::Null => {
                cmd.stdout(Stdio::null()).stderr(Stdio::null());
            }
            Output::Inherit => {
                cmd.stdout(Stdio::inherit()).stderr(Stdio::inherit());
            }
            Output::File(p) => {
                let f = File::options().create(true).append(true).open(p)?;
                cmd.stdout(f.try_clone()?).stderr(f);
            }
            Output::Stderr => {
                cmd.stdout(Stdio::null()).stderr(Stdio::inherit());
            }
            Output::Piped => {
                cmd.stdout(Stdio::piped()).stderr(Stdio::piped());
            }
        }
        let parent = std::process::id() as libc::pid_t;
        // SAFETY: prctl and getppid are async-signal-safe; nothing is allocated.
        unsafe {
            cmd.pre_exec(move || {
                if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) != 0 {
                    return Err(io::Error::last_os_error());
                }
                // The parent may have died before the prctl: then end at once.
                if libc::getppid() != parent {
                    libc::raise(libc::SIGTERM);
                }
                Ok(())
            });
        }
        let child = cmd.spawn()?;
        Ok(ChildProc { child, name: name.to_string(), status: None, grace: Duration::from_secs(2) })
    }

    /// Its name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Its piped stdout ([`Output::Piped`]), once.
    pub fn take_stdout(&mut self) -> Option<std::process::ChildStdout> {
        self.child.stdout.take()
    }

    /// Its piped stderr ([`Output::Piped`]), once.
    pub fn take_stderr(&mut self) -> Option<std::process::ChildStderr> {
        self.child.stderr.take()
    }

    /// Its process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Send `sig` (not after it ended).
    pub fn signal(&mut self, sig: i32) {
        if self.try_status().is_none() {
            // SAFETY: kill(2) on our own child, which has not been reaped.
            unsafe { libc::kill(self.child.id() as libc::pid_t, sig) };
        }
    }

    /// Its exit status, if it ended.
    pub fn try_status(&mut self) -> Option<ExitStatus> {
        if self.status.is_none()
            && let Ok(Some(s)) = self.child.try_wait()
        {
            self.status = Some(s);
        }
        self.status
    }

    /// Wait up to `timeout` for it to end.
    pub fn wait_timeout(&mut self, timeout: Duration) -> Option<ExitStatus> {
        let t0 = Instant::now();
        loop {
            if let Some(s) = self.try_status() {
                return Some(s);
            }
            if t0.elapsed() >= timeout {
                return None;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// End it: SIGCONT (a stopped child cannot act on SIGTERM), SIGTERM, and SIGKILL
    /// after `grace`. Returns its exit status and whether it had to be killed.
    pub fn stop(&mut self, grace: Duration) -> (Option<ExitStatus>, bool) {
        if let Some(s) = self.try_status() {
            return (Some(s), false);
        }
        self.signal(libc::SIGCONT);
        self.signal(libc::SIGTERM);
        if let Some(s) = self.wait_timeout(grace) {
            return (Some(s), false);
        }
        self.signal(libc::SIGKILL);
        (self.child.wait().ok().inspect(|s| self.status = Some(*s)), true)
    }

    /// SIGKILL and reap it.
    pub fn kill(&mut self) -> Option<ExitStatus> {
        self.signal(libc::SIGKILL);
        let s = self.child.wait().ok();
        self.status = self.status.or(s);
        self.status
    }
}

impl Drop for ChildProc {
    fn drop(&mut self) {
        let grace = self.grace;
        self.stop(grace);
    }
}

/// A plain description of how a child ended: `exit status 0`, `killed by signal 9`.
pub fn describe(status: Option<ExitStatus>) -> String {
    use std::os::unix::process::ExitStatusExt;
    match status {
        None => "still running".into(),
        Some(s) => match (s.code(), s.signal()) {
            (Some(c), _) => format!("exit status {c}"),
            (None, Some(sig)) => format!("killed by signal {sig} ({})", signal_name(sig)),
            _ => s.to_string(),
        },
    }
}

fn signal_name(sig: i32) -> &'static str {
    match sig {
        libc::SIGINT => "SIGINT",
        libc::SIGTERM => "SIGTERM",
        libc::SIGKILL => "SIGKILL",
        libc::SIGSEGV => "SIGSEGV",
        libc::SIGABRT => "SIGABRT",
        libc::SIGBUS => "SIGBUS",
        _ => "a signal",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_child_is_waited_for_stopped_and_described() {
        let mut sleep = Command::new("sleep");
        sleep.arg("30");
        let mut c = ChildProc::spawn("sleep", sleep, &Output::Null).unwrap();
        assert!(c.wait_timeout(Duration::from_millis(50)).is_none());
        let (status, killed) = c.stop(Duration::from_secs(5));
        assert!(!killed);
        assert_eq!(describe(status), "killed by signal 15 (SIGTERM)");
        let mut ok = ChildProc::spawn("true", Command::new("true"), &Output::Null).unwrap();
        assert_eq!(describe(ok.wait_timeout(Duration::from_secs(5))), "exit status 0");
        // The death signal itself is checked end to end: tests/ownership.rs kills a
        // launcher and finds none of its children left.
    }
}
