//! The time-ordered merge of RSSI and odometry: the one order in which
//! every driver (offline `locate`, the Foxglove replay, the ROS node's
//! replay, `beaconloc run --replay`) feeds the streaming localizer
//! [`super::online::OnlineLocator`], so that they all give the same poses.
//!
//! The rule: every RSSI sample at or before an odometry sample's time goes
//! in before it, then the odometry sample; the RSSI samples after the last
//! odometry sample come at the end. At equal times RSSI goes first because
//! a tick uses the samples up to its own time. Within each series the
//! order is kept as given, and every sample comes out exactly once.
//!
//! Requires both series sorted by time (as `beaconloc_io::read_scenario`
//! returns them); the merge does not check it. A time that is NaN compares
//! false: a NaN RSSI time waits until the odometry is exhausted, a NaN
//! odometry time goes before the RSSI still waiting.
//!
//! Pure: no I/O, no allocation; the iterator borrows the two slices.
//!
//! # Example
//! ```
//! use beaconloc::pipeline::merge::{merge, Event};
//! use beaconloc::{OdomSample, Pose2, RssiSample};
//!
//! let rssi = [0.0, 0.5, 1.0].map(|t_s| RssiSample { t_s, beacon: 0, rssi_dbm: -60.0 });
//! let odom = [0.5].map(|t_s| OdomSample { t_s, pose_in_odom: Pose2::new(0.0, 0.0, 0.0) });
//! let kinds: Vec<&str> = merge(&rssi, &odom)
//!     .map(|e| match e {
//!         Event::Rssi(_) => "rssi",
//!         Event::Odom(_) => "odom",
//!     })
//!     .collect();
//! // The RSSI sample at 0.5 s goes before the odometry sample at 0.5 s.
//! assert_eq!(kinds, ["rssi", "rssi", "odom", "rssi"]);
//! ```

use std::iter::FusedIterator;

use crate::{OdomSample, RssiSample};

/// One input of the localizer, in merge order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Event {
    /// An RSSI sample.
    Rssi(RssiSample),
    /// A cumulative odometry pose.
    Odom(OdomSample),
}

impl Event {
    /// The sample's time, s.
    pub fn t_s(&self) -> f64 {
        match self {
            Event::Rssi(r) => r.t_s,
            Event::Odom(o) => o.t_s,
        }
    }
}

/// The samples of `rssi` and `odom` in merge order (see the module docs).
pub fn merge<'a>(rssi: &'a [RssiSample], odom: &'a [OdomSample]) -> Merge<'a> {
    Merge { rssi, odom }
}

/// The iterator [`merge`] returns: what is left of each series.
#[derive(Debug, Clone)]
pub struct Merge<'a> {
    rssi: &'a [RssiSample],
    odom: &'a [OdomSample],
}

impl Iterator for Merge<'_> {
    type Item = Event;

    fn next(&mut self) -> Option<Event> {
        match (self.rssi.split_first(), self.odom.split_first()) {
            (Some((r, rest)), Some((o, _))) if r.t_s <= o.t_s => {
                self.rssi = rest;
                Some(Event::Rssi(*r))
            }
            (_, Some((o, rest))) => {
                self.odom = rest;
                Some(Event::Odom(*o))
            }
            (Some((r, rest)), None) => {
                self.rssi = rest;
                Some(Event::Rssi(*r))
            }
            (None, None) => None,
        }
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        let n = self.rssi.len() + self.odom.len();
        (n, Some(n))
    }
}

impl ExactSizeIterator for Merge<'_> {}

impl FusedIterator for Merge<'_> {}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Pose2;
    use proptest::prelude::*;

    fn rssi(times: &[f64]) -> Vec<RssiSample> {
        times.iter().enumerate().map(|(i, &t_s)| RssiSample { t_s, beacon: i, rssi_dbm: -60.0 }).collect()
    }

    fn odom(times: &[f64]) -> Vec<OdomSample> {
        times.iter().enumerate().map(|(i, &t_s)| OdomSample { t_s, pose_in_odom: Pose2::new(i as f64, 0.0, 0.0) }).collect()
    }

    /// The loop every driver used to write out by hand, as the oracle.
    fn by_hand(r: &[RssiSample], o: &[OdomSample]) -> Vec<Event> {
        let mut out = Vec::new();
        let mut next = 0;
        for s in o {
            while next < r.len() && r[next].t_s <= s.t_s {
                out.push(Event::Rssi(r[next]));
                next += 1;
            }
            out.push(Event::Odom(*s));
        }
        out.extend(r[next..].iter().map(|s| Event::Rssi(*s)));
        out
    }

    fn kinds(ev: &[Event]) -> String {
        ev.iter().map(|e| if matches!(e, Event::Rssi(_)) { 'r' } else { 'o' }).collect()
    }

    #[test]
    fn rssi_at_an_odometry_time_goes_first() {
        let (r, o) = (rssi(&[0.0, 0.5, 1.0, 1.5]), odom(&[0.5, 1.2]));
        let ev: Vec<Event> = merge(&r, &o).collect();
        assert_eq!(kinds(&ev), "rroror");
        assert_eq!(ev[1], Event::Rssi(r[1]));
        assert_eq!(ev[2], Event::Odom(o[0]));
    }

    #[test]
    fn empty_series() {
        assert_eq!(merge(&[], &[]).count(), 0);
        let r = rssi(&[1.0, 2.0]);
        assert_eq!(kinds(&merge(&r, &[]).collect::<Vec<_>>()), "rr");
        let o = odom(&[1.0, 2.0]);
        assert_eq!(kinds(&merge(&[], &o).collect::<Vec<_>>()), "oo");
    }

    #[test]
    fn nan_times_follow_the_hand_written_rule() {
        let (r, o) = (rssi(&[f64::NAN, 0.1]), odom(&[0.0, f64::NAN, 1.0]));
        let ev: Vec<Event> = merge(&r, &o).collect();
        assert_eq!(kinds(&ev), "ooorr");
        assert_eq!(format!("{ev:?}"), format!("{:?}", by_hand(&r, &o)));
    }

    #[test]
    fn size_is_exact_as_it_goes() {
        let (r, o) = (rssi(&[0.0, 1.0, 2.0]), odom(&[0.5, 1.5]));
        let mut it = merge(&r, &o);
        for left in (0..5).rev() {
            assert!(it.next().is_some());
            assert_eq!(it.len(), left);
        }
        assert_eq!(it.next(), None);
        assert_eq!(it.next(), None);
    }

    /// Times on a coarse grid, so that ties are common.
    fn sorted_times(max: usize) -> impl Strategy<Value = Vec<f64>> {
        prop::collection::vec(0u32..20, 0..max).prop_map(|mut v| {
            v.sort_unstable();
            v.into_iter().map(|t| f64::from(t) * 0.25).collect()
        })
    }

    proptest! {
        #[test]
        fn every_sample_once_in_order_with_rssi_first_at_ties(rt in sorted_times(40), ot in sorted_times(40)) {
            let (r, o) = (rssi(&rt), odom(&ot));
            let ev: Vec<Event> = merge(&r, &o).collect();
            prop_assert_eq!(ev.len(), r.len() + o.len());
            // Each series comes out whole and in its own order.
            let got_r: Vec<RssiSample> = ev.iter().filter_map(|e| match e { Event::Rssi(s) => Some(*s), _ => None }).collect();
            let got_o: Vec<OdomSample> = ev.iter().filter_map(|e| match e { Event::Odom(s) => Some(*s), _ => None }).collect();
            prop_assert_eq!(&got_r, &r);
            prop_assert_eq!(&got_o, &o);
            // Time order overall.
            prop_assert!(ev.windows(2).all(|w| w[0].t_s() <= w[1].t_s()));
            // At an odometry sample, exactly the RSSI samples at or before
            // its time have gone in.
            let mut seen = 0;
            for e in &ev {
                match e {
                    Event::Rssi(_) => seen += 1,
                    Event::Odom(s) => prop_assert_eq!(seen, r.iter().filter(|x| x.t_s <= s.t_s).count()),
                }
            }
            prop_assert_eq!(ev, by_hand(&r, &o));
        }

        #[test]
        fn unsorted_input_merges_as_the_hand_written_loop(rt in prop::collection::vec(-5.0f64..5.0, 0..30), ot in prop::collection::vec(-5.0f64..5.0, 0..30)) {
            let (r, o) = (rssi(&rt), odom(&ot));
            prop_assert_eq!(merge(&r, &o).collect::<Vec<_>>(), by_hand(&r, &o));
        }
    }
}
