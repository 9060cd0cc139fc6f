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

/// [`push_vals`] when `known`, else as many empty fields.
fn push_known(line: &mut String, scratch: &mut String, known: bool, v: &[f64]) {
    if known {
        push_vals(line, scratch, v);
    } else {
        v.iter().for_each(|_| line.push(','));
    }
}

/// `,n` when `known`, else an empty field.
fn push_known_u(line: &mut String, known: bool, n: u64) {
    line.push(',');
    if known {
        let _ = write!(line, "{n}");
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
/// the measurement it used).
///
/// A tick without a fresh state (`HARDWARE_LOST`, flags bit 2) measured nothing: its
/// `state_age_ns`, `round_trip_ns`, `q*`, `tau*` (no torque was commanded: the
/// controller sent `HOLD`), `ee_*` (not `ee_ref*`), `force_*` and `measured_at_ns` are
/// empty, as are the tracking columns; `command_delivery_ns` stays the delivery of the
/// last command the hardware reported.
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

/// Whether the `samples.csv` column `name` holds what its tick measured (or, `tau*`,
/// commanded from a measurement): these are the cells left empty on a tick without a
/// fresh state (`HARDWARE_LOST`).
pub fn measured_column(name: &str) -> bool {
    let joint =
        |stem: &str| name.strip_prefix(stem).is_some_and(|i| !i.is_empty() && i.bytes().all(|b| b.is_ascii_digit()));
    let tip = name.starts_with("ee_") && !name.starts_with("ee_ref");
    joint("q")
        || joint("tau")
        || tip
        || name.starts_with("ee_ref_at_ee")
        || name.starts_with("force_")
        || matches!(
            name,
            "state_age_ns"
                | "round_trip_ns"
                | "measured_at_ns"
                | "tracking_error_m"
                | "orientation_error_rad"
                | "joint_error_rad"
        )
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
    bytes: u64,
    line: String,
    scratch: String,
}

impl<W: Write> CsvRecorder<W> {
    fn with_header(mut out: W, n: usize, header: &str) -> io::Result<Self> {
        out.write_all(header.as_bytes())?;
        out.write_all(b"\n")?;
        let n = n.min(contract::wire::MAX_JOINTS);
        let bytes = header.len() as u64 + 1;
        Ok(CsvRecorder {
            out,
            n,
            rows: 0,
            bytes,
            line: String::with_capacity(2048),
            scratch: String::with_capacity(32),
        })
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
        self.bytes += self.line.len() as u64;
        Ok(())
    }

    /// Append a telemetry row (to a [`CsvRecorder::samples`] recorder). The closing
    /// `FINAL` sample is not a tick: it gets no row.
    pub fn telemetry(&mut self, s: &TelemetrySample) -> io::Result<()> {
        if s.flags.contains(TelemetryFlags::FINAL) {
            return Ok(());
        }
        let (n, l, sc) = (self.n, &mut self.line, &mut self.scratch);
        let measured = !s.flags.contains(TelemetryFlags::HARDWARE_LOST);
        let tracked = measured && !s.flags.contains(TelemetryFlags::TRACKING_UNKNOWN);
        l.clear();
        push_num(l, sc, s.t_s);
        l.remove(0);
        push_num(l, sc, s.t_traj_s);
        let (h, f) = (&s.header, s.flags.bits());
        let _ = write!(l, ",{},{},{f},{},{}", h.tick, s.phase, s.wake_latency_ns, s.compute_ns);
        push_known_u(l, measured, s.state_age_ns);
        push_known_u(l, measured, s.round_trip_ns);
        let _ = write!(l, ",{}", s.command_delivery_ns);
        push_vals(l, sc, &s.q_d[..n]);
        push_known(l, sc, measured, &s.q[..n]);
        push_known(l, sc, measured, &s.tau[..n]);
        push_vals(l, sc, &s.ee_ref);
        push_vals(l, sc, &s.ee_ref_quat);
        push_known(l, sc, measured, &s.ee);
        push_known(l, sc, measured, &s.ee_quat);
        push_known(l, sc, tracked, &s.ee_ref_at_ee);
        push_known(l, sc, measured, &s.force);
        push_known(l, sc, tracked, &[s.tracking_error_m, s.orientation_error_rad, s.joint_error_rad]);
        let _ = write!(l, ",{}", h.publish_time_ns);
        push_known_u(l, measured, s.measured_at_ns);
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

    /// Bytes written, the header included.
    pub fn bytes(&self) -> u64 {
        self.bytes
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

    /// The cells of one `samples.csv` row of `s` (3 joints), by header name.
    fn cells(s: &TelemetrySample) -> Vec<(String, String)> {
        let mut rec = CsvRecorder::samples(Vec::new(), 3).unwrap();
        rec.telemetry(s).unwrap();
        let text = String::from_utf8(rec.into_inner()).unwrap();
        let mut lines = text.lines();
        let head: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
        let row: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
        assert_eq!(head.len(), row.len());
        head.into_iter().zip(row).collect()
    }

    #[test]
    fn a_tick_without_a_state_has_empty_measured_cells_and_its_reference() {
        let mut s = TelemetrySample::default();
        s.header.tick = 7;
        s.q_d[..3].copy_from_slice(&[0.1, 0.2, 0.3]);
        s.ee_ref = [0.5, 0.0, 0.25];
        s.ee_quat = [0.0, 0.0, 0.0, 1.0];
        s.flags = TelemetryFlags::HARDWARE_LOST | TelemetryFlags::TRACKING_UNKNOWN;
        let unmeasured = |k: &str| {
            let joint = |stem: &str| k.strip_prefix(stem).is_some_and(|i| i.parse::<u32>().is_ok());
            let lost = ["state_age_ns", "round_trip_ns", "measured_at_ns", "tracking_error_m"];
            let unknown = ["orientation_error_rad", "joint_error_rad"];
            joint("q")
                || joint("tau")
                || (k.starts_with("ee_") && !k.starts_with("ee_ref"))
                || k.starts_with("ee_ref_at_ee")
                || k.starts_with("force_")
                || lost.contains(&k)
                || unknown.contains(&k)
        };
        let row = cells(&s);
        assert_eq!(row.iter().filter(|(k, _)| unmeasured(k)).count(), 3 + 3 + 3 + 4 + 3 + 3 + 6);
        for (k, v) in &row {
            assert_eq!(v.is_empty(), unmeasured(k), "{k} = `{v}`");
            assert_eq!(measured_column(k), unmeasured(k), "{k}");
        }
        // With a state whose instant has no reference: measured, the errors unknown.
        s.flags = TelemetryFlags::TRACKING_UNKNOWN;
        let by = |s: &TelemetrySample, k: &str| cells(s).into_iter().find(|c| c.0 == k).unwrap().1;
        assert_eq!((by(&s, "q1"), by(&s, "tracking_error_m"), by(&s, "ee_qw")), ("0".into(), "".into(), "1".into()));
        // With a state and a reference: every cell a number.
        s.flags = TelemetryFlags::empty();
        assert!(cells(&s).iter().all(|(_, v)| v.parse::<f64>().is_ok()), "{:?}", cells(&s));
        assert_eq!((by(&s, "tick"), by(&s, "q_d2"), by(&s, "ee_ref_z")), ("7".into(), "0.2".into(), "0.25".into()));
    }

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
