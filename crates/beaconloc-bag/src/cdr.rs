//! CDR encoding of ROS 2 messages, with the 4-byte encapsulation header
//! that rosbag2, MCAP (`cdr` message encoding) and DDS samples carry.
//!
//! Requires a [`RosMessage`] (serde, fields in `.msg` order). The body is
//! written by the `cdr-encoding` crate (RustDDS's CDR serializer), whose
//! alignment counts from the first byte after the header, as the OMG CDR
//! rules (DDS-XTypes 1.3, 7.4.3.3) and `rmw_fastrtps` do.
//!
//! Header: `00 01 00 00` (CDR, little-endian) on encode; decode accepts
//! little- (`00 01`) and big-endian (`00 00`) plain CDR and refuses the
//! parameter-list and XCDR2 representations. Up to 3 trailing padding bytes
//! are accepted (some writers pad the payload to a multiple of 4).
//!
//! ```
//! use beaconloc_bag::msg::builtin_interfaces::Time;
//! let bytes = beaconloc_bag::cdr::encode(&Time { sec: 1, nanosec: 2 })?;
//! assert_eq!(bytes, [0, 1, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0]);
//! assert_eq!(beaconloc_bag::cdr::decode::<Time>(&bytes)?, Time { sec: 1, nanosec: 2 });
//! # Ok::<(), beaconloc_bag::BagError>(())
//! ```

use byteorder::{BigEndian, LittleEndian};

use crate::error::{BagError, Result};
use crate::msg::RosMessage;

/// The encapsulation header of little-endian plain CDR.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// `msg` as little-endian CDR with its encapsulation header.
pub fn encode<T: RosMessage>(msg: &T) -> Result<Vec<u8>> {
    let body = cdr_encoding::to_vec::<T, LittleEndian>(msg)
        .map_err(|e| BagError::Encode { type_name: T::TYPE_NAME.to_string(), reason: e.to_string() })?;
    let mut out = Vec::with_capacity(body.len() + 4);
    out.extend_from_slice(&CDR_LE_HEADER);
    out.extend_from_slice(&body);
    Ok(out)
}

/// A message from CDR bytes with their encapsulation header.
///
/// Errors (never a panic, whatever the bytes): a short or unknown header,
/// data that ends early or does not fit the type, more than 3 bytes left over.
pub fn decode<T: RosMessage>(bytes: &[u8]) -> Result<T> {
    let bad = |reason: String| BagError::Decode { type_name: T::TYPE_NAME.to_string(), encoding: "cdr", reason };
    if bytes.len() < 4 {
        return Err(bad(format!("{} bytes, shorter than the 4-byte encapsulation header", bytes.len())));
    }
    let body = &bytes[4..];
    let (msg, used) = match (bytes[0], bytes[1]) {
        (0, 1) => cdr_encoding::from_bytes::<T, LittleEndian>(body),
        (0, 0) => cdr_encoding::from_bytes::<T, BigEndian>(body),
        (a, b) => return Err(bad(format!("encapsulation {a:02x} {b:02x} is not plain CDR (00 00 or 00 01)"))),
    }
    .map_err(|e| bad(e.to_string()))?;
    if body.len() - used > 3 {
        return Err(bad(format!("{} bytes left over after the message", body.len() - used)));
    }
    Ok(msg)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::beaconloc_msgs::{BeaconDistance, BeaconDistances, LocationTag};
    use crate::msg::geometry_msgs::PoseWithCovarianceStamped;
    use crate::msg::nav_msgs::Odometry;
    use crate::msg::std_msgs::Header;
    use crate::msg::visualization_msgs::MarkerArray;
    use proptest::prelude::*;

    #[test]
    fn location_tag_bytes_by_hand() {
        let m = LocationTag {
            header: Header { stamp: crate::msg::builtin_interfaces::Time { sec: 5, nanosec: 6 }, frame_id: "ab".into() },
            tag_id: "A".into(),
            group_id: 9,
            rssi: -60.5,
        };
        let b = encode(&m).unwrap();
        let mut want = vec![0, 1, 0, 0, 5, 0, 0, 0, 6, 0, 0, 0, 3, 0, 0, 0, b'a', b'b', 0, 0];
        want.extend([2, 0, 0, 0, b'A', 0, 0, 0, 9, 0, 0, 0]);
        // The f64 aligns to 8 from the start of the body (offset 28 -> 32).
        want.extend([0, 0, 0, 0]);
        want.extend((-60.5f64).to_le_bytes());
        assert_eq!(b, want);
        assert_eq!(decode::<LocationTag>(&b).unwrap(), m);
    }

    #[test]
    fn big_endian_and_bad_headers() {
        assert!(decode::<LocationTag>(&[0, 1]).is_err());
        assert!(decode::<LocationTag>(&[0, 7, 0, 0, 1, 2, 3]).is_err());
        let mut b = encode(&Header::default()).unwrap();
        b.extend([0; 4]);
        assert!(decode::<Header>(&b).is_err(), "4 bytes left over is not padding");
    }

    fn round_trip<T: RosMessage + PartialEq + std::fmt::Debug>(m: &T) {
        assert_eq!(&decode::<T>(&encode(m).unwrap()).unwrap(), m);
    }

    #[test]
    fn defaults_round_trip() {
        round_trip(&Odometry::default());
        round_trip(&PoseWithCovarianceStamped::default());
        round_trip(&MarkerArray { markers: vec![Default::default(), Default::default()] });
        round_trip(&BeaconDistances { beacons: vec![BeaconDistance::default()], ..Default::default() });
        round_trip(&crate::msg::sensor_msgs::LaserScan { ranges: vec![1.0, f32::INFINITY], intensities: vec![7.0], ..Default::default() });
    }

    proptest! {
        #[test]
        fn garbage_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
            let _ = decode::<Odometry>(&bytes);
            let _ = decode::<MarkerArray>(&bytes);
            let _ = decode::<BeaconDistances>(&bytes);
            let mut b = vec![0, 1, 0, 0];
            b.extend(&bytes);
            let _ = decode::<MarkerArray>(&b);
            let _ = decode::<LocationTag>(&b);
            let _ = crate::ros1::odometry(&bytes);
            let _ = crate::ros1::beacon_map(&bytes);
            let _ = crate::ros1::location_tag(&bytes);
            let _ = crate::ros1::laser_scan(&bytes);
            let _ = crate::ros1::tf_message(&bytes);
            let _ = decode::<crate::msg::sensor_msgs::LaserScan>(&b);
        }

        #[test]
        fn tags_round_trip(sec in any::<i32>(), ns in 0u32..1_000_000_000, id in "[A-Z0-9:]{0,17}", rssi in -120.0f64..0.0, g in any::<u32>()) {
            let m = LocationTag { header: Header { stamp: crate::msg::builtin_interfaces::Time { sec, nanosec: ns }, frame_id: "base_link".into() }, tag_id: id, group_id: g, rssi };
            prop_assert_eq!(decode::<LocationTag>(&encode(&m).unwrap()).unwrap(), m);
        }
    }
}
