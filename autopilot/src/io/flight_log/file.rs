//! The log files: PX4's layout (`<log dir>/YYYY-MM-DD/HH_MM_SS.ulg`, UTC), written by a thread
//! of their own so a slow or failing disk never stalls the control loop: the shell hands over
//! chunks without waiting, and a failure comes back as a message for a warning STATUSTEXT.

use std::fs::{self, File};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, Receiver, SyncSender, TrySendError};
use std::thread::JoinHandle;

/// Chunks that may wait for the disk before new ones are dropped (each up to ~16 KiB).
const QUEUE: usize = 256;

/// (date folder, file stem) of a log started at `unix_s` (UTC), as PX4 names them.
pub fn names(unix_s: u64) -> (String, String) {
    let days = (unix_s / 86_400) as i64;
    let secs = unix_s % 86_400;
    let (y, m, d) = civil_from_days(days);
    (
        format!("{y:04}-{m:02}-{d:02}"),
        format!("{:02}_{:02}_{:02}", secs / 3600, secs / 60 % 60, secs % 60),
    )
}

/// Gregorian date of a day count since 1970-01-01 (H. Hinnant's `civil_from_days`).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let y = yoe + era * 400 + (m <= 2) as i64;
    (y, m, d)
}

enum Cmd {
    Write(Vec<u8>),
    Close,
}

/// A log file being written.
pub struct LogFile {
    path: PathBuf,
    tx: SyncSender<Cmd>,
    errors: Receiver<String>,
    thread: Option<JoinHandle<()>>,
    dropped_bytes: u64,
}

impl LogFile {
    /// Create the file for a log started at `unix_s` under `dir` (a second log in the same
    /// second gets a `_1`, `_2`, ... suffix rather than overwrite the first).
    pub fn create(dir: &Path, unix_s: u64) -> std::io::Result<Self> {
        let (day, stem) = names(unix_s);
        let day_dir = dir.join(day);
        fs::create_dir_all(&day_dir)?;
        let (path, file) = (0..100)
            .find_map(|k| {
                let name = match k {
                    0 => format!("{stem}.ulg"),
                    k => format!("{stem}_{k}.ulg"),
                };
                let p = day_dir.join(name);
                match File::options().write(true).create_new(true).open(&p) {
                    Ok(f) => Some(Ok((p, f))),
                    Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => None,
                    Err(e) => Some(Err(e)),
                }
            })
            .unwrap_or_else(|| Err(std::io::ErrorKind::AlreadyExists.into()))?;
        let (tx, rx) = mpsc::sync_channel(QUEUE);
        let (etx, errors) = mpsc::channel();
        let shown = path.display().to_string();
        let thread = std::thread::Builder::new()
            .name("ulog-writer".into())
            .spawn(move || write_loop(file, rx, etx, shown))?;
        Ok(LogFile {
            path,
            tx,
            errors,
            thread: Some(thread),
            dropped_bytes: 0,
        })
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Hand `bytes` to the writer without waiting; if the disk is that far behind they are
    /// dropped (counted, and reported by [`LogFile::errors`]).
    pub fn write(&mut self, bytes: Vec<u8>) {
        let n = bytes.len() as u64;
        match self.tx.try_send(Cmd::Write(bytes)) {
            Ok(()) => {}
            Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => {
                self.dropped_bytes += n;
            }
        }
    }

    /// Failures since the last call, as texts for the ground station.
    pub fn errors(&mut self) -> Vec<String> {
        let mut out: Vec<String> = self.errors.try_iter().collect();
        if self.dropped_bytes > 0 {
            out.push(format!(
                "log: {} bytes dropped, the disk is behind",
                self.dropped_bytes
            ));
            self.dropped_bytes = 0;
        }
        out
    }

    /// Write what is queued, close the file and wait for the writer (the final chunk of a log
    /// is small, so this is quick); returns the failures not reported yet.
    pub fn close(mut self) -> Vec<String> {
        let _ = self.tx.send(Cmd::Close);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        self.errors()
    }
}

fn write_loop(mut file: File, rx: Receiver<Cmd>, errors: mpsc::Sender<String>, shown: String) {
    let mut failed = false;
    while let Ok(cmd) = rx.recv() {
        match cmd {
            Cmd::Write(b) if !failed => {
                if let Err(e) = file.write_all(&b) {
                    // Reported once; the flight goes on without its log.
                    failed = true;
                    let _ = errors.send(format!("log: writing {shown} failed: {e}"));
                }
            }
            Cmd::Write(_) => {}
            Cmd::Close => break,
        }
    }
    if !failed {
        if let Err(e) = file.sync_all() {
            let _ = errors.send(format!("log: closing {shown} failed: {e}"));
        }
    }
}

/// One log on disk, in the order the log protocol numbers them.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    /// Path.
    pub path: PathBuf,
    /// Size now, bytes.
    pub size: u32,
    /// Modification time, s since the Unix epoch (PX4 reports the file's time).
    pub time_utc: u32,
}

/// Every `*.ulg` in the date folders under `dir`, oldest first (folder, then file name: the
/// names are the start times), as PX4's log handler lists them.
pub fn scan(dir: &Path) -> Vec<Entry> {
    let mut out = vec![];
    let Ok(days) = fs::read_dir(dir) else {
        return out;
    };
    let mut days: Vec<PathBuf> = days
        .flatten()
        .filter(|d| d.file_type().is_ok_and(|t| t.is_dir()))
        .map(|d| d.path())
        .collect();
    days.sort();
    for day in days {
        let Ok(files) = fs::read_dir(&day) else {
            continue;
        };
        let mut files: Vec<(PathBuf, fs::Metadata)> = files
            .flatten()
            .filter(|f| f.path().extension().is_some_and(|e| e == "ulg"))
            .filter_map(|f| Some((f.path(), f.metadata().ok()?)))
            .filter(|(_, m)| m.is_file())
            .collect();
        files.sort_by(|a, b| a.0.cmp(&b.0));
        for (path, m) in files {
            let time_utc = m
                .modified()
                .ok()
                .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
                .map_or(0, |d| d.as_secs() as u32);
            out.push(Entry {
                path,
                size: m.len().min(u32::MAX as u64) as u32,
                time_utc,
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_px4s_utc_date_folder_and_time() {
        assert_eq!(names(0), ("1970-01-01".into(), "00_00_00".into()));
        // 2026-12-17 08:05:34 UTC.
        assert_eq!(
            names(1_797_494_734),
            ("2026-12-17".into(), "08_05_34".into())
        );
        // A leap day.
        assert_eq!(names(951_782_400).0, "2000-02-29");
    }

    #[test]
    fn a_log_is_written_closed_and_listed_and_a_second_in_the_same_second_kept() {
        let dir = std::env::temp_dir().join(format!("mpc-sitl-logfile-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        let mut a = LogFile::create(&dir, 86_400 + 61).unwrap();
        a.write(b"ULog".to_vec());
        a.write(vec![7u8; 1000]);
        assert!(a.close().is_empty());
        let b = LogFile::create(&dir, 86_400 + 61).unwrap();
        assert!(b.path().ends_with("1970-01-02/00_01_01_1.ulg"));
        assert!(b.close().is_empty());
        let list = scan(&dir);
        assert_eq!(list.len(), 2);
        assert!(list[0].path.ends_with("1970-01-02/00_01_01.ulg"));
        assert_eq!((list[0].size, list[1].size), (1004, 0));
        assert!(list[0].time_utc > 1_700_000_000);
        assert!(scan(&dir.join("missing")).is_empty());
        fs::remove_dir_all(&dir).unwrap();
    }
}
