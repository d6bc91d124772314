//! Odometry as JSON lines, for `run --live --odom FILE|-`: how a robot
//! without ROS gives the live particle filter its wheel odometry.
//!
//! One object a line: `{"t": UNIX_S, "x": M, "y": M, "theta": RAD}`, the
//! cumulative pose in the odometry frame (as `odom.csv` and nav_msgs/Odometry
//! give it), `t` in Unix seconds like the advertisements' reception times.
//! Other keys are ignored. A line that is not such an object, has a
//! non-finite value, a coordinate beyond [`beaconloc::MAX_COORD_M`], a `t`
//! more than [`MAX_CLOCK_OFFSET_S`] from this machine's clock, or more than
//! [`MAX_LINE_BYTES`] bytes is skipped and counted, the first few reported
//! with their line number; it never stops the run.
//!
//! `-` reads standard input (a pipe: its end ends the odometry, not the
//! run). A regular file is followed as it grows (`tail -f`), so a process
//! appending to it feeds the run; a FIFO is read like standard input.
//! Reading runs on a thread of its own: a blocking read never holds up the
//! scanner.

use std::io::{BufRead, BufReader, Read};
use std::path::Path;
use std::time::Duration;

use anyhow::{Context, Result};
use serde::Deserialize;
use tokio::sync::mpsc;

/// The longest line read, bytes (an odometry line is under 200).
pub const MAX_LINE_BYTES: usize = 64 << 10;

/// How far a line's `t` may be from this machine's clock, s: further, it
/// is not Unix seconds (or the robot's clock is not synchronized).
pub const MAX_CLOCK_OFFSET_S: f64 = 3600.0;

/// How long a followed file is left before looking for more, at its end.
const FOLLOW_POLL: Duration = Duration::from_millis(20);

/// One odometry line, read.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdomLine {
    /// Unix time, s.
    pub unix_s: f64,
    /// Pose in the odometry frame.
    pub x_m: f64,
    /// Pose in the odometry frame.
    pub y_m: f64,
    /// Heading, rad.
    pub theta_rad: f64,
}

/// What the reader sends: a pose, or a line skipped (line number, why).
#[derive(Debug, Clone, PartialEq)]
pub enum OdomMsg {
    /// A usable line.
    Pose(OdomLine),
    /// A line skipped.
    Skipped(u64, String),
}

#[derive(Deserialize)]
struct Json {
    t: f64,
    x: f64,
    y: f64,
    theta: f64,
}

/// One line (without its newline) checked against `now_unix_s`.
pub fn parse_line(line: &[u8], now_unix_s: f64) -> std::result::Result<OdomLine, String> {
    let text = std::str::from_utf8(line).map_err(|_| "not UTF-8".to_string())?;
    let j: Json = serde_json::from_str(text.trim()).map_err(|e| format!("not an odometry object {{\"t\",\"x\",\"y\",\"theta\"}}: {e}"))?;
    for (name, v) in [("t", j.t), ("x", j.x), ("y", j.y), ("theta", j.theta)] {
        if !v.is_finite() {
            return Err(format!("{name} = {v} is not finite"));
        }
    }
    for (name, v) in [("x", j.x), ("y", j.y)] {
        if !beaconloc::is_coordinate(v) {
            return Err(format!("{name} = {v:e} is beyond {} m", beaconloc::MAX_COORD_M));
        }
    }
    if (j.t - now_unix_s).abs() > MAX_CLOCK_OFFSET_S {
        return Err(format!(
            "t = {:e} is {:.0} s from this machine's clock: odometry times are Unix seconds, like the advertisements'",
            j.t,
            j.t - now_unix_s
        ));
    }
    Ok(OdomLine { unix_s: j.t, x_m: j.x, y_m: j.y, theta_rad: j.theta })
}

/// Starts reading `spec` (`-` or a path) on its own thread; lines arrive on
/// the receiver, which closes at the input's end (not for a followed
/// regular file). Errors opening the file are immediate.
pub fn spawn(spec: &Path) -> Result<mpsc::Receiver<OdomMsg>> {
    let (reader, follow): (Box<dyn Read + Send>, bool) = if spec == Path::new("-") {
        (Box::new(std::io::stdin()), false)
    } else {
        let f = std::fs::File::open(spec).with_context(|| format!("opening --odom {}", spec.display()))?;
        let regular = f.metadata().map(|m| m.is_file()).unwrap_or(false);
        (Box::new(f), regular)
    };
    let (tx, rx) = mpsc::channel(1024);
    std::thread::Builder::new()
        .name("odom-lines".into())
        .spawn(move || read_lines(BufReader::new(reader), follow, &tx, crate::live::unix_now))
        .context("starting the odometry reader")?;
    Ok(rx)
}

/// Reads lines (at most [`MAX_LINE_BYTES`] each) until the end (or, when
/// `follow`, until the receiver closes), sending each as an [`OdomMsg`].
fn read_lines(mut r: impl BufRead, follow: bool, tx: &mpsc::Sender<OdomMsg>, now: fn() -> f64) {
    let mut line_no = 0u64;
    let mut buf = Vec::new();
    let mut too_long = false;
    loop {
        let room = (MAX_LINE_BYTES + 1).saturating_sub(buf.len()) as u64;
        let n = match r.by_ref().take(room).read_until(b'\n', &mut buf) {
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(_) => return,
        };
        let complete = buf.last() == Some(&b'\n');
        if n == 0 && !complete {
            if !follow || tx.is_closed() {
                break;
            }
            std::thread::sleep(FOLLOW_POLL);
            continue;
        }
        if !complete && buf.len() <= MAX_LINE_BYTES {
            continue;
        }
        if !complete {
            // Longer than a line may be: drop what is held, skip to its end.
            too_long = true;
            buf.clear();
            continue;
        }
        line_no += 1;
        let msg = if too_long {
            OdomMsg::Skipped(line_no, format!("longer than {MAX_LINE_BYTES} bytes"))
        } else {
            let body = &buf[..buf.len() - 1];
            if body.iter().all(u8::is_ascii_whitespace) {
                buf.clear();
                continue;
            }
            match parse_line(body, now()) {
                Ok(p) => OdomMsg::Pose(p),
                Err(why) => OdomMsg::Skipped(line_no, why),
            }
        };
        too_long = false;
        buf.clear();
        if tx.blocking_send(msg).is_err() {
            return;
        }
    }
    // A last line without a newline, at the end of a pipe.
    if !buf.is_empty() && !too_long {
        line_no += 1;
        let msg = match parse_line(&buf, now()) {
            Ok(p) => OdomMsg::Pose(p),
            Err(why) => OdomMsg::Skipped(line_no, why),
        };
        let _ = tx.blocking_send(msg);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const NOW: f64 = 1.766e9;

    fn now() -> f64 {
        NOW
    }

    fn read_all(input: &[u8]) -> Vec<OdomMsg> {
        let (tx, mut rx) = mpsc::channel(1 << 16);
        read_lines(BufReader::new(input), false, &tx, now);
        drop(tx);
        let mut out = Vec::new();
        while let Ok(m) = rx.try_recv() {
            out.push(m);
        }
        out
    }

    #[test]
    fn good_lines_are_poses_and_bad_ones_are_skipped_by_line() {
        let long = format!("{{\"t\":{NOW},\"x\":\"{}\"}}\n", "9".repeat(MAX_LINE_BYTES + 10));
        let text = format!(
            "{{\"t\":{NOW},\"x\":1,\"y\":2,\"theta\":0.5,\"extra\":[1]}}\n\nnot json\n{{\"t\":{NOW},\"x\":1e308,\"y\":0,\"theta\":0}}\n{long}{{\"t\":1766000,\"x\":0,\"y\":0,\"theta\":0}}\n{{\"t\":{NOW},\"x\":3,\"y\":4,\"theta\":-1}}"
        );
        let m = read_all(text.as_bytes());
        assert_eq!(m.len(), 6, "{m:?}");
        assert_eq!(m[0], OdomMsg::Pose(OdomLine { unix_s: NOW, x_m: 1.0, y_m: 2.0, theta_rad: 0.5 }));
        let skipped: Vec<u64> = m.iter().filter_map(|x| if let OdomMsg::Skipped(l, _) = x { Some(*l) } else { None }).collect();
        // Line 2 is blank (ignored): 3 not JSON, 4 beyond 1e5 m, 5 too long, 6 not Unix seconds.
        assert_eq!(skipped, [3, 4, 5, 6]);
        let why = |k: usize| if let OdomMsg::Skipped(_, w) = &m[k] { w.clone() } else { panic!() };
        assert!(why(2).contains("beyond") && why(3).contains("longer than") && why(4).contains("Unix seconds"), "{m:?}");
        assert_eq!(m[5], OdomMsg::Pose(OdomLine { unix_s: NOW, x_m: 3.0, y_m: 4.0, theta_rad: -1.0 }));
    }

    #[test]
    fn a_followed_file_is_read_as_it_grows() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("odom.jsonl");
        std::fs::write(&p, format!("{{\"t\":{},\"x\":0,\"y\":0,", crate::live::unix_now())).unwrap();
        let mut rx = spawn(&p).unwrap();
        std::thread::sleep(Duration::from_millis(100));
        assert!(rx.try_recv().is_err(), "half a line is not a line");
        use std::io::Write;
        let mut f = std::fs::OpenOptions::new().append(true).open(&p).unwrap();
        f.write_all(b"\"theta\":0}\n").unwrap();
        let got = rx.blocking_recv().unwrap();
        assert!(matches!(got, OdomMsg::Pose(OdomLine { x_m: 0.0, .. })), "{got:?}");
    }
}
