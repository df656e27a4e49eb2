//! The kiosk's log: one line per event (start, input source changes,
//! tracking lost and regained, device recovery, exit) and frame-time
//! percentiles at an interval (a minute by default), appended to a small
//! text file and flushed line by line so a crash keeps what came before.
//! It records no patient data: no dataset names, paths or values, only
//! the scene file's name and what the kiosk did.

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// Frame times collected between two reports.
#[derive(Clone, Debug, Default)]
pub struct FrameTimes {
    ms: Vec<f64>,
}

/// Percentiles of a set of frame times, in milliseconds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Percentiles {
    pub frames: usize,
    pub p50: f64,
    pub p90: f64,
    pub p99: f64,
    pub max: f64,
}

impl Percentiles {
    pub fn line(&self) -> String {
        format!(
            "frames {} p50 {:.1} ms p90 {:.1} ms p99 {:.1} ms max {:.1} ms",
            self.frames, self.p50, self.p90, self.p99, self.max
        )
    }
}

impl FrameTimes {
    pub fn push(&mut self, ms: f64) {
        if ms.is_finite() && ms >= 0.0 {
            self.ms.push(ms);
        }
    }

    pub fn len(&self) -> usize {
        self.ms.len()
    }

    pub fn is_empty(&self) -> bool {
        self.ms.is_empty()
    }

    /// Nearest-rank percentiles; `None` without frames.
    pub fn percentiles(&self) -> Option<Percentiles> {
        if self.ms.is_empty() {
            return None;
        }
        let mut v = self.ms.clone();
        v.sort_by(f64::total_cmp);
        let rank = |p: f64| v[((p / 100.0 * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1];
        Some(Percentiles { frames: v.len(), p50: rank(50.0), p90: rank(90.0), p99: rank(99.0), max: v[v.len() - 1] })
    }

    /// The percentiles so far, and a fresh start.
    pub fn take(&mut self) -> Option<Percentiles> {
        let p = self.percentiles();
        self.ms.clear();
        p
    }
}

/// A UTC timestamp as `YYYY-MM-DDTHH:MM:SS.mmmZ`.
pub fn utc_timestamp(t: SystemTime) -> String {
    let d = t.duration_since(UNIX_EPOCH).unwrap_or_default();
    let secs = d.as_secs() as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Civil date from days since 1970-01-01 (H. Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + (month <= 2) as i64;
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}.{:03}Z",
        rem / 3600,
        rem / 60 % 60,
        rem % 60,
        d.subsec_millis()
    )
}

/// The log file and the frame-time report interval.
pub struct KioskLog {
    path: PathBuf,
    file: File,
    interval: Duration,
    since: Instant,
    times: FrameTimes,
}

impl KioskLog {
    /// Opens `path` for appending (creating it and its folder).
    pub fn open(path: &Path, interval: Duration) -> std::io::Result<KioskLog> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)?;
        }
        let file = OpenOptions::new().create(true).append(true).open(path)?;
        Ok(KioskLog { path: path.to_path_buf(), file, interval, since: Instant::now(), times: FrameTimes::default() })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Appends one event line. A log that cannot be written must not stop
    /// the display: the error is reported on stderr instead.
    pub fn event(&mut self, what: &str) {
        let line = format!("{} {}\n", utc_timestamp(SystemTime::now()), what.replace('\n', " "));
        if let Err(e) = self.file.write_all(line.as_bytes()).and_then(|_| self.file.flush()) {
            eprintln!("loupe kiosk: cannot write the log {}: {e}", self.path.display());
        }
    }

    /// Counts a frame; writes the percentiles when the interval has passed.
    pub fn frame(&mut self, ms: f64) {
        self.times.push(ms);
        if self.since.elapsed() >= self.interval {
            self.flush_times();
        }
    }

    /// Writes the percentiles of the frames since the last report, if any.
    pub fn flush_times(&mut self) {
        let secs = self.since.elapsed().as_secs_f64();
        self.since = Instant::now();
        if let Some(p) = self.times.take() {
            self.event(&format!("frame times over {secs:.0} s: {}", p.line()));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank_percentiles() {
        let mut t = FrameTimes::default();
        assert!(t.percentiles().is_none());
        for i in 1..=100 {
            t.push(i as f64);
        }
        t.push(f64::NAN);
        let p = t.take().unwrap();
        assert_eq!((p.frames, p.p50, p.p90, p.p99, p.max), (100, 50.0, 90.0, 99.0, 100.0));
        assert!(t.is_empty(), "take starts afresh");
    }

    #[test]
    fn utc_timestamps_of_known_instants() {
        assert_eq!(utc_timestamp(UNIX_EPOCH), "1970-01-01T00:00:00.000Z");
        let t = UNIX_EPOCH + Duration::from_millis(1_709_210_096_789); // a leap day
        assert_eq!(utc_timestamp(t), "2024-02-29T12:34:56.789Z");
    }

    #[test]
    fn events_and_percentiles_reach_the_file() {
        let dir = std::env::temp_dir().join(format!("loupe-kiosk-log-{}", std::process::id()));
        let path = dir.join("kiosk.log");
        let _ = std::fs::remove_file(&path);
        let mut log = KioskLog::open(&path, Duration::ZERO).unwrap();
        log.event("start");
        log.frame(12.0);
        let text = std::fs::read_to_string(&path).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 2, "{text}");
        assert!(lines[0].ends_with(" start"));
        assert!(lines[1].contains("frames 1 p50 12.0 ms"), "{}", lines[1]);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
