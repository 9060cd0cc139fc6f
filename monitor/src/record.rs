//! The recorded samples of a run as CSV: `samples.csv` (one row per accepted telemetry
//! sample of a tick: the controller's closing `FINAL` sample is not a tick and has no
//! row) and `states.csv` (one row per accepted state sample). Rows are appended as
//! samples arrive; the caller flushes at least every 250 ms, so memory stays bounded and
//! a crash loses at most the last quarter second.
//!
//! Numbers are written in their shortest form that reads back to the same `f64`, with
//! an exponent where that is shorter (`4.63746800191441e-17`, `0.25`). A value that is
//! unknown is an empty field, never 0.

use contract::wire::{StateSample, TelemetryFlags, TelemetrySample};
use std::fmt::Write as _;
use std::io::{self, Write};

fn push_joint_cols(h: &mut String, stem: &str, n: usize) {
    for i in 1..=n {
        let _ = write!(h, ",{stem}{i}");
    }
}

fn push_cols(h: &mut String, stem: &str, suffixes: &[&str]) {
    for s in suffixes {
        let _ = write!(h, ",{stem}{s}");
    }
}

/// Append `,x` in the shorter of the plain and the exponent form (both round-trip).
pub fn push_num(line: &mut String, scratch: &mut String, x: f64) {
    scratch.clear();
    let _ = write!(scratch, "{x:e}");
    let start = line.len();
    let _ = write!(line, ",{x}");
    if scratch.len() < line.len() - start - 1 {
        line.truncate(start + 1);
        line.push_str(scratch);
    }
}

fn push_vals(line: &mut String, scratch: &mut String, v: &[f64]) {
    for &x in v {
        push_num(line, scratch, x);
    }
}

/// Header of `samples.csv` for `n` joints (no trailing newline).
///
/// `t_s` (run time, s), `t_traj_s` (trajectory time, s), `tick`, `phase`, `flags`,
/// `wake_latency_ns`, `compute_ns`, `state_age_ns`, `round_trip_ns`,
/// `command_delivery_ns`, `q_d1..q_dn` (rad), `q1..qn` (rad), `tau1..taun` (N m),
/// `ee_ref_x,y,z` (the tick's reference, m), `ee_ref_qx,qy,qz,qw`, `ee_x,y,z` (measured
/// tip, m), `ee_qx,qy,qz,qw`, `ee_ref_at_ee_x,y,z` (the reference at the instant the tip
/// was measured, m), `force_x,y,z` (N), `tracking_error_m` (`|ee_ref_at_ee - ee|`, m),
/// `orientation_error_rad`, `joint_error_rad` (these three empty when unknown),
/// `publish_ns` and `measured_at_ns` (CLOCK_MONOTONIC ns of the telemetry sample and of
/// the measurement it used; 0 for none).
pub fn samples_header(n: usize) -> String {
    let mut h = String::from(
        "t_s,t_traj_s,tick,phase,flags,wake_latency_ns,compute_ns,state_age_ns,round_trip_ns,command_delivery_ns",
    );
    push_joint_cols(&mut h, "q_d", n);
    push_joint_cols(&mut h, "q", n);
    push_joint_cols(&mut h, "tau", n);
    let (xyz, quat) = (["_x", "_y", "_z"], ["_qx", "_qy", "_qz", "_qw"]);
    push_cols(&mut h, "ee_ref", &xyz);
    push_cols(&mut h, "ee_ref", &quat);
    push_cols(&mut h, "ee", &xyz);
    push_cols(&mut h, "ee", &quat);
    push_cols(&mut h, "ee_ref_at_ee", &xyz);
    push_cols(&mut h, "force", &xyz);
    h.push_str(",tracking_error_m,orientation_error_rad,joint_error_rad,publish_ns,measured_at_ns");
    h
}

/// Header of `states.csv` for `n` joints (no trailing newline).
///
/// `t_s` (publish time since the run's first sample, s), `publish_ns`, `measured_at_ns`,
/// `sequence`, `tick`, `status`, `q1..qn` (rad), `qd1..qdn` (rad/s), `tau_applied1..n`
/// (N m), `wrench_fx,fy,fz` (N), `wrench_mx,my,mz` (N m), `ee_x,y,z` (m),
/// `command_sequence`, `command_delivery_ns` (receive minus publish of the applied
/// command; empty if unknown).
pub fn states_header(n: usize) -> String {
    let mut h = String::from("t_s,publish_ns,measured_at_ns,sequence,tick,status");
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
    scratch: String,
}

impl<W: Write> CsvRecorder<W> {
    fn with_header(mut out: W, n: usize, header: &str) -> io::Result<Self> {
        out.write_all(header.as_bytes())?;
        out.write_all(b"\n")?;
        let n = n.min(contract::wire::MAX_JOINTS);
        Ok(CsvRecorder { out, n, rows: 0, line: String::with_capacity(2048), scratch: String::with_capacity(32) })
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

    /// Append a telemetry row (to a [`CsvRecorder::samples`] recorder). The closing
    /// `FINAL` sample is not a tick: it gets no row.
    pub fn telemetry(&mut self, s: &TelemetrySample) -> io::Result<()> {
        if s.flags.contains(TelemetryFlags::FINAL) {
            return Ok(());
        }
        let (n, l, sc) = (self.n, &mut self.line, &mut self.scratch);
        l.clear();
        push_num(l, sc, s.t_s);
        l.remove(0);
        push_num(l, sc, s.t_traj_s);
        let _ = write!(
            l,
            ",{},{},{},{},{},{},{},{}",
            s.header.tick,
            s.phase,
            s.flags.bits(),
            s.wake_latency_ns,
            s.compute_ns,
            s.state_age_ns,
            s.round_trip_ns,
            s.command_delivery_ns
        );
        for v in [&s.q_d[..n], &s.q[..n], &s.tau[..n], &s.ee_ref, &s.ee_ref_quat, &s.ee, &s.ee_quat] {
            push_vals(l, sc, v);
        }
        if s.flags.contains(TelemetryFlags::TRACKING_UNKNOWN) {
            l.push_str(",,,");
        } else {
            push_vals(l, sc, &s.ee_ref_at_ee);
        }
        push_vals(l, sc, &s.force);
        if s.flags.contains(TelemetryFlags::TRACKING_UNKNOWN) {
            l.push_str(",,,");
        } else {
            push_vals(l, sc, &[s.tracking_error_m, s.orientation_error_rad, s.joint_error_rad]);
        }
        let _ = write!(l, ",{},{}", s.header.publish_time_ns, s.measured_at_ns);
        self.emit()
    }

    /// Append a state row (to a [`CsvRecorder::states`] recorder); `t0_ns` is the run's
    /// time zero.
    pub fn state(&mut self, s: &StateSample, t0_ns: u64) -> io::Result<()> {
        let (n, l, sc) = (self.n, &mut self.line, &mut self.scratch);
        l.clear();
        push_num(l, sc, s.header.publish_time_ns.saturating_sub(t0_ns) as f64 * 1e-9);
        l.remove(0);
        let h = &s.header;
        let _ = write!(l, ",{},{},{},{},{}", h.publish_time_ns, s.measured_at_ns, h.sequence, h.tick, s.status.bits());
        for v in [&s.q[..n], &s.qd[..n], &s.tau_applied[..n], &s.wrench, &s.ee_position] {
            push_vals(l, sc, v);
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_the_shortest_that_round_trip() {
        let (mut l, mut sc) = (String::new(), String::new());
        for (x, want) in [
            (4.63746800191441e-17, ",4.63746800191441e-17"),
            (0.25, ",0.25"),
            (0.0, ",0"),
            (1e21, ",1e21"),
            (123456.0, ",123456"),
            (-1.5e-9, ",-1.5e-9"),
        ] {
            l.clear();
            push_num(&mut l, &mut sc, x);
            assert_eq!(l, want);
            assert_eq!(l[1..].parse::<f64>().unwrap().to_bits(), x.to_bits(), "{want} round-trips");
        }
    }
}
