//! Timestamps as users really write them: seconds from the start of a
//! run, seconds since the Unix epoch, or epoch milliseconds, microseconds
//! or nanoseconds (what a ROS bag, a phone log or `date +%s%N` gives).
//!
//! Each time column's unit is recognized from the magnitude of its median
//! value and converted to seconds, with a note in the
//! [`LoadReport`](crate::LoadReport). A row far from the rest of its file
//! (further than [`MAX_SPAN_S`]: one timestamp in nanoseconds among
//! seconds) is refused with its line and the unit it looks like: taken as
//! seconds it would make a run of a billion years, and a localizer that
//! ticks every 100 ms would never finish it.

use std::path::Path;

use crate::error::IoError;
use crate::read::Col;
type Result<T> = std::result::Result<T, IoError>;

/// The longest span of time one scenario may cover, s (about 116 days;
/// a week-long recording fits many times over).
pub const MAX_SPAN_S: f64 = 1e7;

/// A unit a time column can be in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TimeUnit {
    /// Seconds (from a run's start, or since the epoch).
    Seconds,
    /// Milliseconds since the epoch.
    Milliseconds,
    /// Microseconds since the epoch.
    Microseconds,
    /// Nanoseconds since the epoch.
    Nanoseconds,
}

impl TimeUnit {
    /// The unit a timestamp of magnitude `v` is in: below 1e11 seconds
    /// (until the year 5138), below 1e14 milliseconds, below 1e17
    /// microseconds, else nanoseconds. The epoch now is about 1.8e9 s,
    /// 1.8e12 ms, 1.8e15 us and 1.8e18 ns, each about three decades from
    /// the next boundary.
    pub fn of(v: f64) -> Self {
        match v.abs() {
            a if a < 1e11 => TimeUnit::Seconds,
            a if a < 1e14 => TimeUnit::Milliseconds,
            a if a < 1e17 => TimeUnit::Microseconds,
            _ => TimeUnit::Nanoseconds,
        }
    }

    /// How many of the unit make a second.
    pub fn per_second(self) -> f64 {
        match self {
            TimeUnit::Seconds => 1.0,
            TimeUnit::Milliseconds => 1e3,
            TimeUnit::Microseconds => 1e6,
            TimeUnit::Nanoseconds => 1e9,
        }
    }

    /// Its name, plural.
    pub fn name(self) -> &'static str {
        match self {
            TimeUnit::Seconds => "seconds",
            TimeUnit::Milliseconds => "milliseconds since the epoch",
            TimeUnit::Microseconds => "microseconds since the epoch",
            TimeUnit::Nanoseconds => "nanoseconds since the epoch",
        }
    }
}

/// A time column being read: each row's line and value, settled once the
/// file is read.
#[derive(Debug, Default)]
pub(crate) struct Times {
    lines: Vec<u64>,
    values: Vec<f64>,
}

impl Times {
    pub(crate) fn push(&mut self, line: u64, t: f64) {
        self.lines.push(line);
        self.values.push(t);
    }

    /// The column's unit, every value checked against it: a value further
    /// than [`MAX_SPAN_S`] from the column's median (in seconds) is an
    /// error naming its line. Returns the unit; divide by its
    /// [`TimeUnit::per_second`] to get seconds.
    pub(crate) fn settle(&self, path: &Path, col: Col) -> Result<TimeUnit> {
        if self.values.is_empty() {
            return Ok(TimeUnit::Seconds);
        }
        let mut sorted = self.values.clone();
        let mid = sorted.len() / 2;
        // Every value was checked finite by the reader: total_cmp is the
        // numeric order here.
        let (_, &mut median, _) = sorted.select_nth_unstable_by(mid, f64::total_cmp);
        let unit = TimeUnit::of(median);
        let k = unit.per_second();
        let centre = median / k;
        for (&line, &v) in self.lines.iter().zip(&self.values) {
            let s = v / k;
            if (s - centre).abs() > MAX_SPAN_S {
                let looks = TimeUnit::of(v);
                let hint = if looks != unit { format!("; it looks like {}", looks.name()) } else { String::new() };
                return Err(IoError::Parse {
                    path: path.to_path_buf(),
                    line,
                    column: Some(col.name.to_string()),
                    field_index: Some(col.idx),
                    value: format!("{v}"),
                    why: format!(
                        "is {:.3e} s from the file's other times (around {centre:.6e} s, read as {}), more than a scenario may span ({MAX_SPAN_S:e} s){hint}",
                        (s - centre).abs(),
                        unit.name()
                    ),
                });
            }
        }
        Ok(unit)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn col() -> Col {
        Col { name: "t", idx: 0 }
    }

    #[test]
    fn units_are_recognized_by_magnitude() {
        assert_eq!(TimeUnit::of(12.5), TimeUnit::Seconds);
        assert_eq!(TimeUnit::of(1.766e9), TimeUnit::Seconds);
        assert_eq!(TimeUnit::of(1.766e12), TimeUnit::Milliseconds);
        assert_eq!(TimeUnit::of(1.766e15), TimeUnit::Microseconds);
        assert_eq!(TimeUnit::of(1.766e18), TimeUnit::Nanoseconds);
    }

    #[test]
    fn a_column_in_nanoseconds_is_converted_and_an_outlier_is_refused_by_line() {
        let mut t = Times::default();
        for k in 0..10 {
            t.push(k + 2, 1.766e18 + k as f64 * 1e8);
        }
        assert_eq!(t.settle(Path::new("rssi.csv"), col()).unwrap(), TimeUnit::Nanoseconds);
        let mut t = Times::default();
        for k in 0..10 {
            t.push(k + 2, k as f64 * 0.1);
        }
        t.push(100, 1e16);
        let e = t.settle(Path::new("rssi.csv"), col()).unwrap_err().to_string();
        assert!(e.contains("rssi.csv line 100, column `t`: `10000000000000000`"), "{e}");
        assert!(e.contains("looks like microseconds since the epoch"), "{e}");
        // Epoch seconds are seconds, and a day-long run is fine.
        let mut t = Times::default();
        t.push(2, 1.766e9);
        t.push(3, 1.766e9 + 86_400.0);
        assert_eq!(t.settle(Path::new("odom.csv"), col()).unwrap(), TimeUnit::Seconds);
    }
}
