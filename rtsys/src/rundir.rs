//! Run folders: every command writes into a fresh folder and never overwrites an
//! earlier run.

use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

/// Why a run folder cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum RunDirError {
    /// `--out` names something that is not a folder.
    #[error("--out {}: exists and is not a folder", .0.display())]
    NotAFolder(PathBuf),
    /// `--out` names a folder with files in it.
    #[error("--out {}: the folder exists and is not empty; refusing to overwrite an earlier run", .0.display())]
    NotEmpty(PathBuf),
    /// The file system refused.
    #[error("{}: {error}", path.display())]
    Io {
        /// The folder.
        path: PathBuf,
        /// Why.
        error: std::io::Error,
    },
    /// Every name of the day's second is taken.
    #[error("{}: too many runs with this name", .0.display())]
    NoFreeName(PathBuf),
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> RunDirError + '_ {
    move |error| RunDirError::Io { path: path.to_path_buf(), error }
}

/// The folder a command writes into.
///
/// With `base = Some(dir)`: `dir`, created if missing; an existing non-empty `dir` is
/// an error (an earlier run is never overwritten). With `None`:
/// `runs/<YYYYmmdd-HHMMSS>-<command>/` (UTC) in the current folder, with `-2`, `-3`, ...
/// appended when that name is taken.
pub fn create_run_dir(base: Option<&Path>, command: &str) -> Result<PathBuf, RunDirError> {
    let Some(dir) = base else { return new_run_dir(Path::new("runs"), command) };
    if dir.exists() {
        if !dir.is_dir() {
            return Err(RunDirError::NotAFolder(dir.to_path_buf()));
        }
        let mut entries = std::fs::read_dir(dir).map_err(io(dir))?;
        if entries.next().is_some() {
            return Err(RunDirError::NotEmpty(dir.to_path_buf()));
        }
        return Ok(dir.to_path_buf());
    }
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    Ok(dir.to_path_buf())
}

/// A new `<root>/<YYYYmmdd-HHMMSS>-<command>/` (UTC), with `-2`, `-3`, ... appended when
/// that name is taken (`create_dir` fails on an existing folder: no race with a
/// concurrent run).
pub fn new_run_dir(root: &Path, command: &str) -> Result<PathBuf, RunDirError> {
    std::fs::create_dir_all(root).map_err(io(root))?;
    let secs = SystemTime::now().duration_since(UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
    let stem = format!("{}-{}", timestamp(secs), sanitize(command));
    for k in 1..10_000 {
        let name = if k == 1 { stem.clone() } else { format!("{stem}-{k}") };
        let path = root.join(name);
        match std::fs::create_dir(&path) {
            Ok(()) => return Ok(path),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(RunDirError::Io { path, error: e }),
        }
    }
    Err(RunDirError::NoFreeName(root.join(stem)))
}

fn sanitize(command: &str) -> String {
    let s: String = command.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' { c } else { '_' }).collect();
    if s.is_empty() { "run".into() } else { s }
}

/// `YYYYmmdd-HHMMSS` (UTC) of seconds since the Unix epoch.
pub fn timestamp(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    let (y, m, d) = civil_from_days(days);
    format!("{y:04}{m:02}{d:02}-{:02}{:02}{:02}", rem / 3600, (rem / 60) % 60, rem % 60)
}

/// Proleptic Gregorian date of a day count since 1970-01-01 (H. Hinnant's algorithm).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let y = yoe + era * 400;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (if m <= 2 { y + 1 } else { y }, m, d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timestamps() {
        assert_eq!(timestamp(0), "19700101-000000");
        assert_eq!(timestamp(951_782_400), "20000229-000000");
        assert_eq!(timestamp(1_798_761_599), "20261231-235959");
    }

    #[test]
    fn out_dir_must_be_new_or_empty() {
        let base = std::env::temp_dir().join(format!("rtbot-rundir-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&base);
        let d = create_run_dir(Some(&base), "x").unwrap();
        assert_eq!(d, base);
        assert!(create_run_dir(Some(&base), "x").is_ok(), "an empty folder is fine");
        std::fs::write(base.join("f"), "1").unwrap();
        assert!(create_run_dir(Some(&base), "x").is_err());
        std::fs::remove_dir_all(&base).unwrap();
    }
}
