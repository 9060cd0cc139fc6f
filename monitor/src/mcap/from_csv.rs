//! The samples of an older run folder read back from its `samples.csv` and `states.csv`
//! (for `rtbot export mcap`): every field the CSV has, by column name; what the CSV
//! does not hold stays 0 (`overruns_total`, the state's counters) or is rebuilt
//! (`deadline_misses_total`, counted from the flags). Pure: text in, samples out; a bad
//! row is an error naming the file, the line and the column.

use contract::wire::{MAX_JOINTS, StateSample, Status, TelemetryFlags, TelemetrySample};
use std::collections::HashMap;

/// A CSV that cannot be read back, with where and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}:{line}: {message}")]
pub struct CsvError {
    /// File name.
    pub file: String,
    /// 1-based line.
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

struct Table<'a> {
    file: &'a str,
    cols: HashMap<&'a str, usize>,
    width: usize,
}

struct Row<'a, 't> {
    t: &'t Table<'a>,
    line: usize,
    fields: Vec<&'a str>,
}

impl<'a> Row<'a, '_> {
    fn err(&self, message: String) -> CsvError {
        CsvError { file: self.t.file.into(), line: self.line, message }
    }
    fn raw(&self, col: &str) -> Result<&'a str, CsvError> {
        let i = *self.t.cols.get(col).ok_or_else(|| self.err(format!("the header has no column `{col}`")))?;
        Ok(self.fields[i])
    }
    fn f(&self, col: &str) -> Result<f64, CsvError> {
        let s = self.raw(col)?;
        s.parse().map_err(|e| self.err(format!("column `{col}`: `{s}` is not a number ({e})")))
    }
    /// An empty field is `None` (unknown).
    fn opt(&self, col: &str) -> Result<Option<f64>, CsvError> {
        if self.raw(col)?.is_empty() { Ok(None) } else { self.f(col).map(Some) }
    }
    fn u(&self, col: &str) -> Result<u64, CsvError> {
        let s = self.raw(col)?;
        s.parse().map_err(|e| self.err(format!("column `{col}`: `{s}` is not a whole number ({e})")))
    }
    /// An empty field is 0 (what the sample carries when nothing was measured).
    fn u_or_0(&self, col: &str) -> Result<u64, CsvError> {
        if self.raw(col)?.is_empty() { Ok(0) } else { self.u(col) }
    }
    fn fill(&self, out: &mut [f64], cols: &[String]) -> Result<(), CsvError> {
        for (o, c) in out.iter_mut().zip(cols) {
            *o = self.f(c)?;
        }
        Ok(())
    }
    /// [`Row::fill`] where empty fields are 0.
    fn fill_or_0(&self, out: &mut [f64], cols: &[String]) -> Result<(), CsvError> {
        for (o, c) in out.iter_mut().zip(cols) {
            *o = self.opt(c)?.unwrap_or(0.0);
        }
        Ok(())
    }
}

fn names(stem: &str, suffixes: &[&str]) -> Vec<String> {
    suffixes.iter().map(|s| format!("{stem}{s}")).collect()
}

fn joints(stem: &str, n: usize) -> Vec<String> {
    (1..=n).map(|i| format!("{stem}{i}")).collect()
}

/// Parse a whole CSV: its table and, per data row, `f(row)`.
fn parse<T>(
    text: &str,
    file: &str,
    stem: &str,
    mut f: impl FnMut(&Row, usize) -> Result<T, CsvError>,
) -> Result<Vec<T>, CsvError> {
    let mut lines = text.split('\n').enumerate();
    let header = lines.next().map(|(_, l)| l).unwrap_or("");
    if header.trim().is_empty() {
        return Err(CsvError { file: file.into(), line: 1, message: "no header".into() });
    }
    let cols: HashMap<&str, usize> = header.split(',').enumerate().map(|(i, c)| (c, i)).collect();
    let t = Table { file, width: cols.len(), cols };
    let n = (1..=MAX_JOINTS).take_while(|i| t.cols.contains_key(format!("{stem}{i}").as_str())).count();
    let mut out = Vec::new();
    let ends_with_newline = text.ends_with('\n');
    let total = text.split('\n').count();
    for (i, l) in lines {
        let line = i + 1;
        if l.is_empty() && line == total && ends_with_newline {
            break;
        }
        let fields: Vec<&str> = l.split(',').collect();
        let row = Row { t: &t, line, fields };
        if row.fields.len() != t.width {
            return Err(row.err(format!(
                "{} fields, the header has {} (a truncated or damaged row)",
                row.fields.len(),
                t.width
            )));
        }
        if line == total && !ends_with_newline {
            return Err(row.err("the last row has no newline: the file was cut while it was written".into()));
        }
        out.push(f(&row, n)?);
    }
    Ok(out)
}

/// The telemetry samples of `samples.csv` (`file` labels errors); also returns the
/// joint count its columns have.
pub fn samples(text: &str, file: &str) -> Result<(Vec<TelemetrySample>, usize), CsvError> {
    let mut misses = 0;
    let mut n_seen = 0;
    let v = parse(text, file, "q_d", |r, n| {
        n_seen = n;
        let s = telemetry_row(r, n, misses)?;
        misses = s.deadline_misses_total;
        Ok(s)
    })?;
    Ok((v, n_seen))
}

fn telemetry_row(r: &Row, n: usize, misses_before: u64) -> Result<TelemetrySample, CsvError> {
    let mut s = TelemetrySample {
        t_s: r.f("t_s")?,
        t_traj_s: r.f("t_traj_s")?,
        phase: r.u("phase")? as u32,
        flags: TelemetryFlags::from_bits_retain(r.u("flags")? as u32),
        wake_latency_ns: r.u("wake_latency_ns")?,
        compute_ns: r.u("compute_ns")?,
        state_age_ns: r.u_or_0("state_age_ns")?,
        round_trip_ns: r.u_or_0("round_trip_ns")?,
        command_delivery_ns: r.u("command_delivery_ns")?,
        measured_at_ns: r.u_or_0("measured_at_ns")?,
        ..Default::default()
    };
    s.header.tick = r.u("tick")?;
    r.fill(&mut s.q_d[..n], &joints("q_d", n))?;
    // A tick without a state (`HARDWARE_LOST`) has its measured fields empty: 0 here,
    // as the telemetry sample carried them.
    r.fill_or_0(&mut s.q[..n], &joints("q", n))?;
    r.fill_or_0(&mut s.tau[..n], &joints("tau", n))?;
    let (xyz, quat) = (["_x", "_y", "_z"], ["_qx", "_qy", "_qz", "_qw"]);
    r.fill(&mut s.ee_ref, &names("ee_ref", &xyz))?;
    r.fill(&mut s.ee_ref_quat, &names("ee_ref", &quat))?;
    r.fill_or_0(&mut s.ee, &names("ee", &xyz))?;
    r.fill_or_0(&mut s.ee_quat, &names("ee", &quat))?;
    r.fill_or_0(&mut s.force, &names("force", &xyz))?;
    match (r.opt("tracking_error_m")?, r.opt("orientation_error_rad")?, r.opt("joint_error_rad")?) {
        (Some(a), Some(b), Some(c)) => {
            s.tracking_error_m = a;
            s.orientation_error_rad = b;
            s.joint_error_rad = c;
        }
        _ => s.flags |= TelemetryFlags::TRACKING_UNKNOWN,
    }
    s.header.publish_time_ns = r.u("publish_ns")?;
    s.deadline_misses_total = misses_before + u64::from(s.flags.contains(TelemetryFlags::DEADLINE_MISS));
    Ok(s)
}

/// The state samples of `states.csv` (`file` labels errors).
pub fn states(text: &str, file: &str) -> Result<Vec<StateSample>, CsvError> {
    parse(text, file, "qd", |r, n| {
        let mut s = StateSample {
            measured_at_ns: r.u("measured_at_ns")?,
            status: Status::from_bits_retain(r.u("status")? as u32),
            command_sequence: r.u("command_sequence")?,
            ..Default::default()
        };
        s.header.publish_time_ns = r.u("publish_ns")?;
        s.header.sequence = r.u("sequence")?;
        s.header.tick = r.u("tick")?;
        r.fill(&mut s.q[..n], &joints("q", n))?;
        r.fill(&mut s.qd[..n], &joints("qd", n))?;
        r.fill(&mut s.tau_applied[..n], &joints("tau_applied", n))?;
        let w = ["_fx", "_fy", "_fz", "_mx", "_my", "_mz"];
        r.fill(&mut s.wrench, &names("wrench", &w))?;
        r.fill(&mut s.ee_position, &names("ee", &["_x", "_y", "_z"]))?;
        Ok(s)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::CsvRecorder;

    #[test]
    fn rows_the_monitor_wrote_read_back_to_the_same_samples() {
        let mut t = TelemetrySample::default();
        t.header.tick = 5;
        t.header.publish_time_ns = 77;
        t.q[..3].copy_from_slice(&[0.1, 0.2, 1.0 / 3.0]);
        t.flags = TelemetryFlags::DEADLINE_MISS;
        t.tracking_error_m = 1.5e-4;
        t.force = [10.0, 0.0, -0.25];
        let mut rec = CsvRecorder::samples(Vec::new(), 3).unwrap();
        rec.telemetry(&t).unwrap();
        t.header.tick = 6;
        rec.telemetry(&t).unwrap();
        let text = String::from_utf8(rec.into_inner()).unwrap();
        let (back, n) = samples(&text, "samples.csv").unwrap();
        assert_eq!((back.len(), n), (2, 3));
        assert_eq!(back[0].q[..3], t.q[..3]);
        assert_eq!(back[1].header.tick, 6);
        assert_eq!(back[1].deadline_misses_total, 2, "counted from the flags");
        assert_eq!(back[0].force, t.force);
        assert_eq!(back[0].tracking_error_m, 1.5e-4);

        let mut s = StateSample::default();
        s.header.sequence = 9;
        s.q[..3].copy_from_slice(&[-0.5, 0.25, 2.0]);
        s.wrench[0] = 9.75;
        let mut rec = CsvRecorder::states(Vec::new(), 3).unwrap();
        rec.state(&s, 0).unwrap();
        let text = String::from_utf8(rec.into_inner()).unwrap();
        let back = states(&text, "states.csv").unwrap();
        assert_eq!(back[0].q[..3], s.q[..3]);
        assert_eq!((back[0].header.sequence, back[0].wrench[0]), (9, 9.75));
    }

    #[test]
    fn a_tick_without_a_state_reads_back_with_its_reference_and_nothing_measured() {
        let mut t = TelemetrySample { flags: TelemetryFlags::HARDWARE_LOST, ..Default::default() };
        t.header.tick = 3;
        t.q_d[..3].copy_from_slice(&[0.5, -0.5, 0.25]);
        t.ee_ref = [1.0, 0.0, 2.0];
        let mut rec = CsvRecorder::samples(Vec::new(), 3).unwrap();
        rec.telemetry(&t).unwrap();
        let text = String::from_utf8(rec.into_inner()).unwrap();
        assert!(text.lines().nth(1).unwrap().contains(",,,"), "{text}");
        let (back, _) = samples(&text, "samples.csv").unwrap();
        assert_eq!(
            (back[0].header.tick, back[0].q_d[..3].to_vec(), back[0].ee_ref),
            (3, t.q_d[..3].to_vec(), t.ee_ref)
        );
        assert!(back[0].flags.contains(TelemetryFlags::HARDWARE_LOST | TelemetryFlags::TRACKING_UNKNOWN));
        assert_eq!((back[0].q[..3].to_vec(), back[0].force, back[0].measured_at_ns), (vec![0.0; 3], [0.0; 3], 0));
    }

    #[test]
    fn a_truncated_file_names_its_line() {
        let mut rec = CsvRecorder::states(Vec::new(), 3).unwrap();
        for _ in 0..3 {
            rec.state(&StateSample::default(), 0).unwrap();
        }
        let text = String::from_utf8(rec.into_inner()).unwrap();
        let cut = &text[..text.len() - 10];
        let e = states(cut, "states.csv").unwrap_err();
        assert_eq!((e.file.as_str(), e.line), ("states.csv", 4), "{e}");
        let mut lines: Vec<String> = text.lines().map(String::from).collect();
        let mut f: Vec<&str> = lines[2].split(',').collect();
        f[1] = "x";
        lines[2] = f.join(",");
        let e = states(&(lines.join("\n") + "\n"), "states.csv").unwrap_err();
        assert_eq!(e.line, 3);
        assert!(e.to_string().contains("column `publish_ns`: `x` is not a whole number"), "{e}");
    }
}
