//! HdrHistogram output formats: the interval log (`.hlog`, one compressed histogram
//! per interval, as `HistogramLogProcessor` and HistogramLogAnalyzer read) and the
//! percentile distribution (`.hgrm`, the classic table the online HdrHistogram plotter
//! loads), both as the Java reference implementation writes them.

use hdrhistogram::serialization::interval_log::IntervalLogWriterBuilder;
use hdrhistogram::serialization::{Serializer, V2SerializeError, V2Serializer};
use hdrhistogram::{Counter, Histogram};
use std::io::{self, Write};
use std::time::{Duration, SystemTime};

/// Write `h` as a percentile distribution, values divided by `unit_ratio` (1000 turns
/// ns into us), with `ticks_per_half` percentile steps per halving distance (Java uses
/// 5). Columns: `Value Percentile TotalCount 1/(1-Percentile)`, then the footer with
/// mean, standard deviation, max, total count, buckets and sub-buckets.
pub fn write_percentile_distribution<W: Write>(
    h: &Histogram<u64>,
    unit_ratio: f64,
    ticks_per_half: u32,
    w: &mut W,
) -> io::Result<()> {
    let p = h.sigfig() as usize;
    writeln!(w, "{:>12} {:>14} {:>10} {:>14}\n", "Value", "Percentile", "TotalCount", "1/(1-Percentile)")?;
    let mut total = 0u64;
    if !h.is_empty() {
        for v in h.iter_quantiles(ticks_per_half.max(1)) {
            total += v.count_since_last_iteration();
            let value = v.value_iterated_to() as f64 / unit_ratio;
            let q = v.quantile_iterated_to();
            if q < 1.0 {
                writeln!(w, "{value:12.p$} {q:2.12} {total:10} {:14.2}", 1.0 / (1.0 - q))?;
            } else {
                writeln!(w, "{value:12.p$} {q:2.12} {total:10}")?;
            }
        }
    }
    let (mean, std) = if h.is_empty() { (0.0, 0.0) } else { (h.mean() / unit_ratio, h.stdev() / unit_ratio) };
    writeln!(w, "#[Mean    = {mean:12.p$}, StdDeviation   = {std:12.p$}]")?;
    writeln!(w, "#[Max     = {:12.p$}, Total count    = {:12}]", h.max() as f64 / unit_ratio, h.len())?;
    let sub_buckets = (2 * 10u64.pow(h.sigfig() as u32)).next_power_of_two();
    writeln!(w, "#[Buckets = {:12}, SubBuckets     = {:12}]", h.buckets(), sub_buckets)?;
    Ok(())
}

/// One parsed line of a percentile distribution.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PercentileLine {
    /// Value (in the file's unit).
    pub value: f64,
    /// Percentile as a fraction, 0..=1.
    pub percentile: f64,
    /// Values at or below `value`.
    pub total_count: u64,
}

/// Parse the data lines of a percentile distribution (header and `#` lines skipped);
/// `None` if a data line is malformed.
pub fn parse_percentile_distribution(text: &str) -> Option<Vec<PercentileLine>> {
    let mut out = Vec::new();
    for line in text.lines() {
        let l = line.trim();
        if l.is_empty() || l.starts_with('#') || l.starts_with("Value") {
            continue;
        }
        let mut it = l.split_whitespace();
        let value = it.next()?.parse().ok()?;
        let percentile = it.next()?.parse().ok()?;
        let total_count = it.next()?.parse().ok()?;
        out.push(PercentileLine { value, percentile, total_count });
    }
    Some(out)
}

/// The V2 compressed histogram encoding (cookie, length, zlib stream of the V2 bytes),
/// as hdrhistogram's `V2DeflateSerializer` writes it, but with its buffers and zlib
/// compressor kept from one histogram to the next: that one makes a new compressor (a
/// state of about 300 kB) for every histogram, five times a second in the monitor.
pub struct KeptDeflateSerializer {
    v2: V2Serializer,
    plain: Vec<u8>,
    packed: Vec<u8>,
    zlib: flate2::Compress,
}

/// Why a histogram could not be encoded.
#[derive(Debug, thiserror::Error)]
pub enum KeptDeflateError {
    /// The V2 encoding failed.
    #[error("V2 encoding: {0:?}")]
    V2(V2SerializeError),
    /// The zlib stream failed.
    #[error("zlib: {0}")]
    Zlib(flate2::CompressError),
    /// The zlib stream did not end (it cannot, with room for the whole input and more).
    #[error("zlib stream did not end")]
    Unfinished,
    /// Writing the encoded histogram.
    #[error("write: {0}")]
    Io(io::Error),
}

impl Default for KeptDeflateSerializer {
    fn default() -> Self {
        KeptDeflateSerializer {
            v2: V2Serializer::new(),
            plain: Vec::new(),
            packed: Vec::new(),
            zlib: flate2::Compress::new(flate2::Compression::default(), true),
        }
    }
}

/// `V2_COMPRESSED_COOKIE` of the HdrHistogram V2 format (word size 8).
const V2_COMPRESSED_COOKIE: u32 = 0x1c84_9304 | 0x10;

impl Serializer for KeptDeflateSerializer {
    type SerializeError = KeptDeflateError;

    fn serialize<T: Counter, W: Write>(&mut self, h: &Histogram<T>, writer: &mut W) -> Result<usize, KeptDeflateError> {
        self.plain.clear();
        self.v2.serialize(h, &mut self.plain).map_err(KeptDeflateError::V2)?;
        self.packed.clear();
        self.packed.extend_from_slice(&V2_COMPRESSED_COOKIE.to_be_bytes());
        self.packed.extend_from_slice(&[0; 4]);
        // Deflate never grows its input by more than 5 bytes per 16 kB block plus the
        // zlib header and trailer; with this much room one call ends the stream.
        self.packed.reserve(self.plain.len() + self.plain.len() / 1000 + 64);
        self.zlib.reset();
        let status = self.zlib.compress_vec(&self.plain, &mut self.packed, flate2::FlushCompress::Finish)?;
        if status != flate2::Status::StreamEnd {
            return Err(KeptDeflateError::Unfinished);
        }
        let len = (self.packed.len() - 8) as u32;
        self.packed[4..8].copy_from_slice(&len.to_be_bytes());
        writer.write_all(&self.packed)?;
        Ok(self.packed.len())
    }
}

/// An interval log being written: one histogram per interval, appended as it ends.
pub struct IntervalLog<W: Write> {
    out: W,
    serializer: KeptDeflateSerializer,
    started: bool,
    start: SystemTime,
    comment: String,
}

impl<W: Write> IntervalLog<W> {
    /// A log whose intervals count from `start` (its StartTime and BaseTime), with a
    /// comment line describing the histogram. Nothing is written until the first
    /// interval (or [`IntervalLog::begin`]).
    pub fn new(out: W, start: SystemTime, comment: &str) -> Self {
        IntervalLog {
            out,
            serializer: KeptDeflateSerializer::default(),
            started: false,
            start,
            comment: comment.to_string(),
        }
    }

    /// Write the header: comments, StartTime, BaseTime and the legend line. Values and
    /// the `Interval_Max` column are in ns.
    pub fn begin(&mut self) -> io::Result<()> {
        if self.started {
            return Ok(());
        }
        self.started = true;
        let mut b = IntervalLogWriterBuilder::new();
        b.add_comment("[Logged with rtbot monitor]")
            .add_comment("[Histogram log format version 1.3]")
            .add_comment(&self.comment)
            .add_comment("[values in ns]")
            .with_start_time(self.start)
            .with_base_time(self.start);
        b.begin_log_with(&mut self.out, &mut self.serializer)?;
        writeln!(self.out, "\"StartTimestamp\",\"Interval_Length\",\"Interval_Max\",\"Interval_Compressed_Histogram\"")
    }

    /// Append the histogram of the interval that started `offset` after the log's start
    /// and lasted `length` (the header first, if not yet written).
    pub fn write_interval(&mut self, h: &Histogram<u64>, offset: Duration, length: Duration) -> Result<(), String> {
        self.begin().map_err(|e| e.to_string())?;
        // A builder without comments or times writes no header: only the interval line.
        let mut w = IntervalLogWriterBuilder::new()
            .begin_log_with(&mut self.out, &mut self.serializer)
            .map_err(|e| e.to_string())?;
        w.write_histogram(h, offset, length, None).map_err(|e| e.to_string())
    }

    /// Flush the underlying writer.
    pub fn flush(&mut self) -> io::Result<()> {
        self.out.flush()
    }

    /// The underlying writer.
    pub fn into_inner(self) -> W {
        self.out
    }
}

// The message shows the cause, so it is not also a `source` (printed once in a chain).
impl From<flate2::CompressError> for KeptDeflateError {
    fn from(e: flate2::CompressError) -> Self {
        KeptDeflateError::Zlib(e)
    }
}

// The message shows the cause, so it is not also a `source` (printed once in a chain).
impl From<io::Error> for KeptDeflateError {
    fn from(e: io::Error) -> Self {
        KeptDeflateError::Io(e)
    }
}
