//! The latest lines of the run folder's logs (`controller.log`, `hardware.log`,
//! `monitor.log`), read as they grow, for the live view's log pane.

use std::collections::VecDeque;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

/// Lines kept for the pane.
pub const KEEP: usize = 200;

/// At most this much of one file is read per poll (bytes); a burst beyond it is skipped.
const READ_MAX: u64 = 64 * 1024;

/// One log line with the process it came from (`controller`, `hardware`, `monitor`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LogLine {
    /// The process.
    pub source: &'static str,
    /// The line, without its end.
    pub text: String,
}

/// One file followed from where it was when the view started (earlier lines included).
struct Tail {
    path: PathBuf,
    source: &'static str,
    offset: u64,
    partial: String,
}

/// The logs of a run folder, followed; the newest [`KEEP`] lines in arrival order.
pub struct Logs {
    tails: Vec<Tail>,
    /// The lines, oldest first.
    pub lines: VecDeque<LogLine>,
}

impl Logs {
    /// Follow the three logs of `run_dir` (those that do not exist yet are looked for
    /// at every poll).
    pub fn of_run_dir(run_dir: &Path) -> Logs {
        let tail = |name: &str, source| Tail { path: run_dir.join(name), source, offset: 0, partial: String::new() };
        Logs {
            tails: vec![
                tail("controller.log", "controller"),
                tail("hardware.log", "hardware"),
                tail("monitor.log", "monitor"),
            ],
            lines: VecDeque::with_capacity(KEEP),
        }
    }

    /// No files: only lines pushed with [`Logs::push`] (tests).
    pub fn empty() -> Logs {
        Logs { tails: Vec::new(), lines: VecDeque::new() }
    }

    /// Add a line.
    pub fn push(&mut self, source: &'static str, text: &str) {
        if self.lines.len() >= KEEP {
            self.lines.pop_front();
        }
        self.lines.push_back(LogLine { source, text: text.trim_end().to_string() });
    }

    /// Read what the files gained since the last poll.
    pub fn poll(&mut self) {
        let mut new = Vec::new();
        for t in &mut self.tails {
            t.read(&mut new);
        }
        for (source, text) in new {
            self.push(source, &text);
        }
    }

    /// The newest `n` lines, oldest first.
    pub fn newest(&self, n: usize) -> impl Iterator<Item = &LogLine> {
        self.lines.iter().skip(self.lines.len().saturating_sub(n))
    }
}

impl Tail {
    fn read(&mut self, out: &mut Vec<(&'static str, String)>) {
        let Ok(mut f) = std::fs::File::open(&self.path) else { return };
        let len = f.metadata().map_or(0, |m| m.len());
        if len < self.offset {
            // Truncated or replaced: start again.
            self.offset = 0;
            self.partial.clear();
        }
        if len == self.offset {
            return;
        }
        let from = self.offset.max(len.saturating_sub(READ_MAX));
        let mut buf = Vec::with_capacity((len - from) as usize);
        if f.seek(SeekFrom::Start(from)).is_err() || f.take(len - from).read_to_end(&mut buf).is_err() {
            return;
        }
        self.offset = from + buf.len() as u64;
        self.partial.push_str(&String::from_utf8_lossy(&buf));
        while let Some(i) = self.partial.find('\n') {
            let line: String = self.partial.drain(..=i).collect();
            out.push((self.source, line));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    #[test]
    fn lines_are_read_as_the_files_grow_and_a_partial_line_waits_for_its_end() {
        let dir = tempfile::tempdir().unwrap();
        let mut logs = Logs::of_run_dir(dir.path());
        logs.poll();
        assert!(logs.lines.is_empty());
        let mut c = std::fs::File::create(dir.path().join("controller.log")).unwrap();
        write!(c, "controller: core 1, SCHED_FIFO 80\nhalf").unwrap();
        logs.poll();
        assert_eq!(logs.lines.len(), 1);
        assert_eq!(logs.lines[0], LogLine { source: "controller", text: "controller: core 1, SCHED_FIFO 80".into() });
        writeln!(c, " a line").unwrap();
        std::fs::write(dir.path().join("hardware.log"), "hw one\nhw two\n").unwrap();
        logs.poll();
        let texts: Vec<&str> = logs.lines.iter().map(|l| l.text.as_str()).collect();
        assert_eq!(texts, ["controller: core 1, SCHED_FIFO 80", "half a line", "hw one", "hw two"]);
        assert_eq!(logs.newest(2).map(|l| l.source).collect::<Vec<_>>(), ["hardware", "hardware"]);
        for i in 0..KEEP + 5 {
            logs.push("monitor", &format!("n{i}"));
        }
        assert_eq!(logs.lines.len(), KEEP);
        assert_eq!(logs.lines.back().unwrap().text, format!("n{}", KEEP + 4));
    }
}
