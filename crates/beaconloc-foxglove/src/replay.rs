//! Replaying a scenario in time order: the order of the samples, and the
//! pacing against the wall clock.
//!
//! Requires: a scenario whose series are sorted by time (as
//! `beaconloc_io::read_scenario` returns them).
//!
//! Order: the localizer's inputs in [`beaconloc::pipeline::merge`] order (every RSSI
//! sample at or before an odometry sample goes in before it), as
//! [`beaconloc::pipeline::locate`] feeds the
//! [`beaconloc::pipeline::online::OnlineLocator`], so the replay gives the poses the
//! offline pipeline gives. Truth samples go in at their time; they do not
//! reach the localizer.
//!
//! # Example
//! ```
//! use beaconloc_foxglove::replay::Speed;
//! assert_eq!("max".parse::<Speed>().unwrap(), Speed::Max);
//! assert_eq!("2".parse::<Speed>().unwrap(), Speed::Factor(2.0));
//! assert!("0".parse::<Speed>().is_err());
//! ```

use std::time::{Duration, Instant};

use beaconloc::pipeline::merge::{self, merge};
use beaconloc::{OdomSample, RssiSample, Scenario, TruthSample};

use crate::Error;

/// One sample of the scenario, by value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Event {
    /// An RSSI sample, for the localizer.
    Rssi(RssiSample),
    /// An odometry sample, for the localizer.
    Odom(OdomSample),
    /// A truth sample, for the view only.
    Truth(TruthSample),
}

impl Event {
    /// The sample's time, s.
    pub fn t_s(&self) -> f64 {
        match self {
            Event::Rssi(r) => r.t_s,
            Event::Odom(o) => o.t_s,
            Event::Truth(t) => t.t_s,
        }
    }
}

/// Every sample of `s` in replay order (see the module docs): the
/// localizer's inputs in [`beaconloc::pipeline::merge`] order, truth merged in.
pub fn events(s: &Scenario) -> Vec<Event> {
    let mut out = Vec::with_capacity(s.rssi.len() + s.odom.len() + s.truth.len());
    let mut truth = s.truth.iter().peekable();
    for e in merge(&s.rssi, &s.odom) {
        let e = match e {
            merge::Event::Rssi(r) => Event::Rssi(r),
            merge::Event::Odom(o) => Event::Odom(o),
        };
        // Truth goes in before the first localizer sample later than it.
        while let Some(t) = truth.next_if(|t| t.t_s <= e.t_s()) {
            out.push(Event::Truth(*t));
        }
        out.push(e);
    }
    out.extend(truth.map(|t| Event::Truth(*t)));
    out
}

/// How fast to replay.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Speed {
    /// This many times the recorded speed (1 = as recorded).
    Factor(f64),
    /// As fast as possible, no sleeping.
    Max,
}

impl std::str::FromStr for Speed {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self, Error> {
        let t = s.trim();
        if t.eq_ignore_ascii_case("max") {
            return Ok(Speed::Max);
        }
        match t.parse::<f64>() {
            Ok(f) if f.is_finite() && f > 0.0 => Ok(Speed::Factor(f)),
            _ => Err(Error::InvalidSpeed(s.to_string())),
        }
    }
}

/// Sleeps until a sample's time comes at the chosen speed: sample time
/// `t` is due at wall time `start + (t - t0) / speed`.
#[derive(Debug, Clone)]
pub struct Pacer {
    speed: Speed,
    t0_s: f64,
    wall0: Instant,
}

impl Pacer {
    /// Starts the clock now, with scenario time `t0_s` at this instant.
    pub fn start(speed: Speed, t0_s: f64) -> Self {
        Pacer { speed, t0_s, wall0: Instant::now() }
    }

    /// How long to wait from `now` until `t_s` is due (zero when due, at
    /// `Speed::Max`, or for a non-finite time).
    pub fn delay(&self, t_s: f64, now: Instant) -> Duration {
        let Speed::Factor(f) = self.speed else { return Duration::ZERO };
        let ahead_s = (t_s - self.t0_s) / f;
        let Ok(due) = Duration::try_from_secs_f64(ahead_s.max(0.0)) else { return Duration::ZERO };
        (self.wall0 + due).saturating_duration_since(now)
    }

    /// Sleeps until `t_s` is due.
    pub fn wait_until(&self, t_s: f64) {
        let d = self.delay(t_s, Instant::now());
        if !d.is_zero() {
            std::thread::sleep(d);
        }
    }
}

/// The offset added to scenario times to make them valid Foxglove log
/// times (u64 nanoseconds since the epoch): zero, unless the scenario
/// starts before 0 s, when it moves the first sample to 0.
pub fn time_offset_s(s: &Scenario) -> f64 {
    let first = [s.rssi.first().map(|r| r.t_s), s.odom.first().map(|o| o.t_s), s.truth.first().map(|t| t.t_s)]
        .into_iter()
        .flatten()
        .filter(|t| t.is_finite())
        .fold(f64::INFINITY, f64::min);
    if first.is_finite() && first < 0.0 {
        -first
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use beaconloc::{Beacon, Pose2};

    fn scenario(rssi: &[f64], odom: &[f64], truth: &[f64]) -> Scenario {
        Scenario {
            beacons: vec![Beacon::new("A", 0.0, 0.0)],
            rssi: rssi.iter().map(|&t_s| RssiSample { t_s, beacon: 0, rssi_dbm: -60.0 }).collect(),
            odom: odom.iter().map(|&t_s| OdomSample { t_s, pose_in_odom: Pose2::new(0.0, 0.0, 0.0) }).collect(),
            truth: truth.iter().map(|&t_s| TruthSample { t_s, x_m: 0.0, y_m: 0.0, theta_rad: None }).collect(),
            ..Scenario::default()
        }
    }

    #[test]
    fn rssi_at_an_odometry_time_goes_first() {
        let s = scenario(&[0.0, 0.5, 1.0, 1.5], &[0.5, 1.2], &[]);
        use Event::*;
        let (r, o) = (&s.rssi, &s.odom);
        assert_eq!(events(&s), [Rssi(r[0]), Rssi(r[1]), Odom(o[0]), Rssi(r[2]), Odom(o[1]), Rssi(r[3])]);
    }

    #[test]
    fn truth_is_merged_by_time_and_every_sample_appears_once() {
        let s = scenario(&[0.1, 0.2, 0.9], &[0.2, 0.5], &[0.0, 0.2, 0.6, 2.0]);
        let ev = events(&s);
        assert_eq!(ev.len(), 3 + 2 + 4);
        let times: Vec<f64> = ev.iter().map(Event::t_s).collect();
        assert!(times.windows(2).all(|w| w[0] <= w[1]), "{times:?}");
        assert_eq!(ev.last(), Some(&Event::Truth(s.truth[3])));
        // Truth at a localizer sample's time goes before it.
        assert_eq!(ev[..2], [Event::Truth(s.truth[0]), Event::Rssi(s.rssi[0])]);
        assert_eq!(ev[2..4], [Event::Truth(s.truth[1]), Event::Rssi(s.rssi[1])]);
    }

    #[test]
    fn speed_parses_factors_and_max() {
        assert_eq!("1".parse::<Speed>().unwrap(), Speed::Factor(1.0));
        assert_eq!(" MAX ".parse::<Speed>().unwrap(), Speed::Max);
        for bad in ["-1", "0", "nan", "inf", "fast", ""] {
            assert!(bad.parse::<Speed>().is_err(), "{bad}");
        }
    }

    #[test]
    fn pacer_scales_time_by_the_speed() {
        let p = Pacer::start(Speed::Factor(4.0), 10.0);
        let now = p.wall0;
        assert_eq!(p.delay(12.0, now), Duration::from_millis(500));
        assert_eq!(p.delay(9.0, now), Duration::ZERO, "a sample before t0 is due at once");
        assert_eq!(p.delay(f64::NAN, now), Duration::ZERO);
        assert_eq!(p.delay(12.0, now + Duration::from_secs(1)), Duration::ZERO);
        let m = Pacer::start(Speed::Max, 0.0);
        assert_eq!(m.delay(1e6, m.wall0), Duration::ZERO);
    }

    #[test]
    fn negative_times_are_shifted_to_zero() {
        assert_eq!(time_offset_s(&scenario(&[-2.5, 1.0], &[-1.0], &[])), 2.5);
        assert_eq!(time_offset_s(&scenario(&[0.5], &[], &[])), 0.0);
        assert_eq!(time_offset_s(&scenario(&[], &[], &[])), 0.0);
    }
}
