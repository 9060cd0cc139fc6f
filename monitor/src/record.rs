//! The recorded samples of a run as CSV: `samples.csv` (one row per accepted telemetry
//! sample) and `states.csv` (one row per accepted state sample). Rows are appended as
//! samples arrive; the caller flushes at least once per second, so memory stays bounded
//! and a crash loses at most the last second.

use contract::wire::{StateSample, TelemetrySample};
use std::fmt::Write as _;
use std::io::{self, Write};

fn push_joint_cols(h: &mut String, stem: &str, n: usize) {
    for i in 1..=n {
        let _ = write!(h, ",{stem}{i}");
    }
}

fn push_vals(line: &mut String, v: &[f64]) {
    for x in v {
        let _ = write!(line, ",{x}");
    }
}

/// Header of `samples.csv` for `n` joints (no trailing newline).
///
/// `t_s` (trajectory time, s), `tick`, `phase`, `flags`, `wake_latency_ns`, `compute_ns`,
/// `state_age_ns`, `round_trip_ns`, `command_delivery_ns`, `q_d1..q_dn` (rad), `q1..qn`
/// (rad), `tau1..taun` (N m), `ee_ref_x,y,z` (m), `ee_x,y,z` (m), `force_x,y,z` (N),
/// `tracking_error_m` (m), and `publish_ns` (CLOCK_MONOTONIC ns of the telemetry sample).
pub fn samples_header(n: usize) -> String {
    let mut h =
        String::from("t_s,tick,phase,flags,wake_latency_ns,compute_ns,state_age_ns,round_trip_ns,command_delivery_ns");
    push_joint_cols(&mut h, "q_d", n);
    push_joint_cols(&mut h, "q", n);
    push_joint_cols(&mut h, "tau", n);
    h.push_str(",ee_ref_x,ee_ref_y,ee_ref_z,ee_x,ee_y,ee_z,force_x,force_y,force_z,tracking_error_m,publish_ns");
    h
}

/// Header of `states.csv` for `n` joints (no trailing newline).
///
/// `t_s` (publish time since the run's first sample, s), `publish_ns`, `sequence`, `tick`,
/// `status`, `q1..qn` (rad), `qd1..qdn` (rad/s), `tau_applied1..n` (N m),
/// `wrench_fx,fy,fz` (N), `wrench_mx,my,mz` (N m), `ee_x,y,z` (m), `command_sequence`,
/// `command_delivery_ns` (receive minus publish of the applied command; empty if unknown).
pub fn states_header(n: usize) -> String {
    let mut h = String::from("t_s,publish_ns,sequence,tick,status");
    push_joint_cols(&mut h, "q", n);
    push_joint_cols(&mut h, "qd", n);
    push_joint_cols(&mut h, "tau_applied", n);
    h.push_str(
        ",wrench_fx,wrench_fy,wrench_fz,wrench_mx,wrench_my,wrench_mz,ee_x,ee_y,ee_z,command_sequence,command_delivery_ns",
    );
    h
}

/// Appends rows to a CSV stream.
pub struct CsvRecorder<W: Write> {
    out: W,
    n: usize,
    rows: u64,
    line: String,
}

impl<W: Write> CsvRecorder<W> {
    fn with_header(mut out: W, n: usize, header: &str) -> io::Result<Self> {
        out.write_all(header.as_bytes())?;
        out.write_all(b"\n")?;
        Ok(CsvRecorder { out, n: n.min(contract::wire::MAX_JOINTS), rows: 0, line: String::with_capacity(1024) })
    }

    /// A `samples.csv` recorder for `n` joints (writes the header).
    pub fn samples(out: W, n: usize) -> io::Result<Self> {
        Self::with_header(out, n, &samples_header(n.min(contract::wire::MAX_JOINTS)))
    }

    /// A `states.csv` recorder for `n` joints (writes the header).
    pub fn states(out: W, n: usize) -> io::Result<Self> {
        Self::with_header(out, n, &states_header(n.min(contract::wire::MAX_JOINTS)))
    }

    fn emit(&mut self) -> io::Result<()> {
        self.line.push('\n');
        self.out.write_all(self.line.as_bytes())?;
        self.rows += 1;
        Ok(())
    }

    /// Append a telemetry row (to a [`CsvRecorder::samples`] recorder).
    pub fn telemetry(&mut self, s: &TelemetrySample) -> io::Result<()> {
        let n = self.n;
        let l = &mut self.line;
        l.clear();
        let _ = write!(
            l,
            "{},{},{},{},{},{},{},{},{}",
            s.t_s,
            s.header.tick,
            s.phase,
            s.flags,
            s.wake_latency_ns,
            s.compute_ns,
            s.state_age_ns,
            s.round_trip_ns,
            s.command_delivery_ns
        );
        push_vals(l, &s.q_d[..n]);
        push_vals(l, &s.q[..n]);
        push_vals(l, &s.tau[..n]);
        push_vals(l, &s.ee_ref);
        push_vals(l, &s.ee);
        push_vals(l, &s.force);
        let _ = write!(l, ",{},{}", s.tracking_error_m, s.header.publish_time_ns);
        self.emit()
    }

    /// Append a state row (to a [`CsvRecorder::states`] recorder); `t0_ns` is the run's
    /// time zero.
    pub fn state(&mut self, s: &StateSample, t0_ns: u64) -> io::Result<()> {
        let n = self.n;
        let l = &mut self.line;
        l.clear();
        let t = s.header.publish_time_ns.saturating_sub(t0_ns) as f64 * 1e-9;
        let _ = write!(l, "{t},{},{},{},{}", s.header.publish_time_ns, s.header.sequence, s.header.tick, s.status);
        push_vals(l, &s.q[..n]);
        push_vals(l, &s.qd[..n]);
        push_vals(l, &s.tau_applied[..n]);
        push_vals(l, &s.wrench);
        push_vals(l, &s.ee_position);
        let _ = write!(l, ",{},", s.command_sequence);
        if s.command_sequence != 0 && s.command_publish_ns != 0 && s.command_receive_ns >= s.command_publish_ns {
            let _ = write!(l, "{}", s.command_receive_ns - s.command_publish_ns);
        }
        self.emit()
    }

    /// Rows written (without the header).
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// Flush to the underlying writer.
    pub fn flush(&mut self) -> io::Result<()> {
        self.out.flush()
    }

    /// The underlying writer.
    pub fn into_inner(self) -> W {
        self.out
    }
}
