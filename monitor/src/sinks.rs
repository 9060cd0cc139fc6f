//! Where accepted samples go besides the aggregation, each a [`Sink`]: the CSV
//! recordings (`samples.csv`, `states.csv`), the HdrHistogram interval logs
//! (`<latency>.hlog`) and `run.mcap` with the live Foxglove view ([`crate::mcap`]). A sink that fails (a full disk) is closed and said once, naming
//! its file; the others and the report go on.

use crate::aggregate::{Aggregator, LatencyKind};
use crate::hdr::IntervalLog;
use crate::record::CsvRecorder;
use crate::report::create_new;
use contract::wire::{CommandSample, OperatorSample, StateSample, TelemetrySample};
use std::fs::File;
use std::io::{self, BufWriter};
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

/// One output of the monitor.
pub trait Sink {
    /// The file it writes (for messages).
    fn path(&self) -> &Path;
    /// An accepted telemetry sample.
    fn telemetry(&mut self, _s: &TelemetrySample) -> io::Result<()> {
        Ok(())
    }
    /// An accepted state sample; `t0_ns` is the run's time zero.
    fn state(&mut self, _s: &StateSample, _t0_ns: u64) -> io::Result<()> {
        Ok(())
    }
    /// An accepted command sample.
    fn command(&mut self, _s: &CommandSample) -> io::Result<()> {
        Ok(())
    }
    /// An operator request from `who` (node and pid), valid or not.
    fn operator(&mut self, _s: &OperatorSample, _who: &str, _valid: bool) -> io::Result<()> {
        Ok(())
    }
    /// The end of a one-second interval (offset and length from the run's start).
    fn interval(&mut self, _agg: &Aggregator, _offset: Duration, _length: Duration) -> io::Result<()> {
        Ok(())
    }
    /// Push buffered data to the file.
    fn flush(&mut self) -> io::Result<()>;
    /// Flush and sync to disk at the end.
    fn close(self: Box<Self>) -> io::Result<()>;
}

type Buffered = BufWriter<File>;

fn sync(w: Buffered) -> io::Result<()> {
    w.into_inner().map_err(|e| e.into_error())?.sync_all()
}

/// `samples.csv` or `states.csv`.
pub struct CsvSink {
    path: PathBuf,
    rec: CsvRecorder<Buffered>,
    states: bool,
    /// The file stops at this size (bytes).
    limit: u64,
}

impl CsvSink {
    /// Create `dir/name` (never over an existing file) with the header for `n` joints;
    /// it stops (a failure of its own) when it reaches `limit` bytes.
    pub fn create(dir: &Path, name: &str, n: usize, states: bool, limit: u64) -> Result<Self, crate::MonitorError> {
        let path = dir.join(name);
        let w = BufWriter::with_capacity(1 << 16, create_new(&path)?);
        let rec = if states { CsvRecorder::states(w, n) } else { CsvRecorder::samples(w, n) };
        let rec = rec.map_err(|e| crate::MonitorError::io(&path, e))?;
        Ok(CsvSink { path, rec, states, limit })
    }
}

impl CsvSink {
    fn within_limit(&self) -> io::Result<()> {
        if self.rec.bytes() < self.limit {
            return Ok(());
        }
        let mb = self.limit as f64 / 1e6;
        Err(io::Error::other(format!(
            "it reached its size limit of {mb} MB (--max-csv-mb); the rows after are not recorded"
        )))
    }
}

impl Sink for CsvSink {
    fn path(&self) -> &Path {
        &self.path
    }
    fn telemetry(&mut self, s: &TelemetrySample) -> io::Result<()> {
        if self.states { Ok(()) } else { self.rec.telemetry(s).and_then(|()| self.within_limit()) }
    }
    fn state(&mut self, s: &StateSample, t0_ns: u64) -> io::Result<()> {
        if self.states { self.rec.state(s, t0_ns).and_then(|()| self.within_limit()) } else { Ok(()) }
    }
    fn flush(&mut self) -> io::Result<()> {
        self.rec.flush()
    }
    fn close(self: Box<Self>) -> io::Result<()> {
        sync(self.rec.into_inner())
    }
}

/// `<latency>.hlog`: one compressed histogram of that latency per interval.
pub struct HlogSink {
    path: PathBuf,
    kind: LatencyKind,
    log: IntervalLog<Buffered>,
}

impl HlogSink {
    /// Create `dir/<kind>.hlog` and write its header (`start` is the run's wall-clock start).
    pub fn create(dir: &Path, kind: LatencyKind, start: SystemTime) -> Result<Self, crate::MonitorError> {
        let path = dir.join(format!("{}.hlog", kind.name()));
        let comment = format!("[{}: {} (rtbot monitor)]", kind.name(), kind.description());
        let mut log = IntervalLog::new(BufWriter::new(create_new(&path)?), start, &comment);
        log.begin().map_err(|e| crate::MonitorError::io(&path, e))?;
        Ok(HlogSink { path, kind, log })
    }
}

impl Sink for HlogSink {
    fn path(&self) -> &Path {
        &self.path
    }
    fn interval(&mut self, agg: &Aggregator, offset: Duration, length: Duration) -> io::Result<()> {
        self.log.write_interval(agg.interval_histogram(self.kind), offset, length).map_err(io::Error::other)?;
        self.log.flush()
    }
    fn flush(&mut self) -> io::Result<()> {
        self.log.flush()
    }
    fn close(self: Box<Self>) -> io::Result<()> {
        sync(self.log.into_inner())
    }
}

/// The open sinks, and the message of each one that failed.
#[derive(Default)]
pub struct Sinks {
    open: Vec<Box<dyn Sink>>,
    /// `cannot write <file>: <why>`, one per failed sink, in order.
    pub failures: Vec<String>,
}

impl Sinks {
    /// Add a sink.
    pub fn push(&mut self, s: Box<dyn Sink>) {
        self.open.push(s);
    }

    /// Run `f` on every open sink; one that fails is dropped, said once on stderr.
    pub fn each(&mut self, mut f: impl FnMut(&mut dyn Sink) -> io::Result<()>) {
        let failures = &mut self.failures;
        self.open.retain_mut(|s| match f(s.as_mut()) {
            Ok(()) => true,
            Err(e) => {
                let msg = format!("cannot write {}: {e}", s.path().display());
                eprintln!("monitor: {msg}; that file stops here (the report is still written)");
                failures.push(msg);
                false
            }
        });
    }

    /// Flush every sink.
    pub fn flush(&mut self) {
        self.each(|s| s.flush());
    }

    /// Close every sink (flush and sync); a failure is recorded as in [`Sinks::each`].
    pub fn close(&mut self) {
        for s in std::mem::take(&mut self.open) {
            let path = s.path().to_path_buf();
            if let Err(e) = s.close() {
                let msg = format!("cannot write {}: {e}", path.display());
                eprintln!("monitor: {msg}");
                self.failures.push(msg);
            }
        }
    }
}
