//! ROS 1 serialization (ROS wiki, "msg serialization"): little-endian,
//! no alignment, `u32`-length-prefixed strings and sequences, `time` as two
//! `u32` (seconds, nanoseconds), and a `std_msgs/Header` that starts with a
//! `uint32 seq`.
//!
//! Requires nothing; decodes the ROS 1 layout of the messages a scenario
//! needs into the crate's ROS 2 structs (the header's `seq` is dropped).
//! Garbage bytes give an error, never a panic.

use crate::error::{BagError, Result};
use crate::msg::beaconloc_msgs::{Beacon, BeaconMap, LocationTag};
use crate::msg::builtin_interfaces::Time;
use crate::msg::geometry_msgs::{
    Point, Pose, PoseStamped, PoseWithCovariance, PoseWithCovarianceStamped, Quaternion, Transform, TransformStamped,
    Vector3,
};
use crate::msg::nav_msgs::Odometry;
use crate::msg::sensor_msgs::LaserScan;
use crate::msg::tf2_msgs::TFMessage;
use crate::msg::std_msgs::Header;
use crate::msg::RosMessage;

/// A reading position in a ROS 1 message.
struct Cursor<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> Cursor<'a> {
    fn take(&mut self, n: usize) -> std::result::Result<&'a [u8], String> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.buf.len()).ok_or_else(|| {
            format!("needs {n} bytes at offset {}, message has {}", self.pos, self.buf.len())
        })?;
        let s = &self.buf[self.pos..end];
        self.pos = end;
        Ok(s)
    }
    fn u8(&mut self) -> std::result::Result<u8, String> {
        Ok(self.take(1)?[0])
    }
    fn u32(&mut self) -> std::result::Result<u32, String> {
        let b = self.take(4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    fn f64(&mut self) -> std::result::Result<f64, String> {
        let b = self.take(8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(f64::from_le_bytes(a))
    }
    fn f32(&mut self) -> std::result::Result<f32, String> {
        let b = self.take(4)?;
        Ok(f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    fn f32_seq(&mut self) -> std::result::Result<Vec<f32>, String> {
        let n = self.u32()? as usize;
        // Checked against the bytes left before allocating: garbage may claim 4e9 values.
        let bytes = self.take(n.checked_mul(4).ok_or_else(|| format!("{n} float32 values overflow"))?)?;
        Ok(bytes.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect())
    }
    fn bool(&mut self) -> std::result::Result<bool, String> {
        Ok(self.u8()? != 0)
    }
    fn string(&mut self) -> std::result::Result<String, String> {
        let n = self.u32()? as usize;
        let b = self.take(n)?;
        String::from_utf8(b.to_vec()).map_err(|e| format!("string at offset {}: {e}", self.pos - n))
    }
    fn time(&mut self) -> std::result::Result<Time, String> {
        let sec = self.u32()?;
        let nanosec = self.u32()?;
        let sec = i32::try_from(sec).map_err(|_| format!("time {sec} s does not fit a ROS 2 int32"))?;
        if nanosec >= 1_000_000_000 {
            return Err(format!("time nanoseconds {nanosec} >= 1e9"));
        }
        Ok(Time { sec, nanosec })
    }
    fn header(&mut self) -> std::result::Result<Header, String> {
        let _seq = self.u32()?;
        Ok(Header { stamp: self.time()?, frame_id: self.string()? })
    }
    fn point(&mut self) -> std::result::Result<Point, String> {
        Ok(Point { x: self.f64()?, y: self.f64()?, z: self.f64()? })
    }
    fn pose(&mut self) -> std::result::Result<Pose, String> {
        let position = self.point()?;
        let orientation = Quaternion { x: self.f64()?, y: self.f64()?, z: self.f64()?, w: self.f64()? };
        Ok(Pose { position, orientation })
    }
    fn pose_cov(&mut self) -> std::result::Result<PoseWithCovariance, String> {
        let pose = self.pose()?;
        let mut covariance = [0.0; 36];
        for c in &mut covariance {
            *c = self.f64()?;
        }
        Ok(PoseWithCovariance { pose, covariance })
    }
    fn finish<T>(&self, v: T) -> std::result::Result<T, String> {
        if self.pos != self.buf.len() {
            return Err(format!("{} bytes left over after the message", self.buf.len() - self.pos));
        }
        Ok(v)
    }
}

fn run<T: RosMessage>(bytes: &[u8], f: impl FnOnce(&mut Cursor) -> std::result::Result<T, String>) -> Result<T> {
    let mut c = Cursor { buf: bytes, pos: 0 };
    f(&mut c)
        .and_then(|v| c.finish(v))
        .map_err(|reason| BagError::Decode { type_name: T::TYPE_NAME.to_string(), encoding: "ros1", reason })
}

/// `beaconloc_msgs/LocationTag` in the ROS 1 layout.
pub fn location_tag(bytes: &[u8]) -> Result<LocationTag> {
    run(bytes, |c| Ok(LocationTag { header: c.header()?, tag_id: c.string()?, group_id: c.u32()?, rssi: c.f64()? }))
}

/// `nav_msgs/Odometry` in the ROS 1 layout (the twist is read and checked, then dropped).
pub fn odometry(bytes: &[u8]) -> Result<Odometry> {
    run(bytes, |c| {
        let header = c.header()?;
        let child_frame_id = c.string()?;
        let pose = c.pose_cov()?;
        c.take(6 * 8 + 36 * 8)?;
        Ok(Odometry { header, child_frame_id, pose, twist: Default::default() })
    })
}

/// `geometry_msgs/PoseStamped` in the ROS 1 layout.
pub fn pose_stamped(bytes: &[u8]) -> Result<PoseStamped> {
    run(bytes, |c| Ok(PoseStamped { header: c.header()?, pose: c.pose()? }))
}

/// `geometry_msgs/PoseWithCovarianceStamped` in the ROS 1 layout.
pub fn pose_with_covariance_stamped(bytes: &[u8]) -> Result<PoseWithCovarianceStamped> {
    run(bytes, |c| Ok(PoseWithCovarianceStamped { header: c.header()?, pose: c.pose_cov()? }))
}

/// `tf2_msgs/TFMessage` in the ROS 1 layout (`/tf_static`, for a laser's mount).
pub fn tf_message(bytes: &[u8]) -> Result<TFMessage> {
    run(bytes, |c| {
        let n = c.u32()? as usize;
        // Each transform takes at least 72 bytes: a huge count in garbage must not allocate.
        if n > c.buf.len() / 72 + 1 {
            return Err(format!("{n} transforms cannot fit in {} bytes", c.buf.len()));
        }
        let mut transforms = Vec::with_capacity(n);
        for _ in 0..n {
            let header = c.header()?;
            let child_frame_id = c.string()?;
            let translation = Vector3 { x: c.f64()?, y: c.f64()?, z: c.f64()? };
            let rotation = Quaternion { x: c.f64()?, y: c.f64()?, z: c.f64()?, w: c.f64()? };
            transforms.push(TransformStamped { header, child_frame_id, transform: Transform { translation, rotation } });
        }
        Ok(TFMessage { transforms })
    })
}

/// `sensor_msgs/LaserScan` in the ROS 1 layout (same fields as ROS 2).
pub fn laser_scan(bytes: &[u8]) -> Result<LaserScan> {
    run(bytes, |c| {
        Ok(LaserScan {
            header: c.header()?,
            angle_min: c.f32()?,
            angle_max: c.f32()?,
            angle_increment: c.f32()?,
            time_increment: c.f32()?,
            scan_time: c.f32()?,
            range_min: c.f32()?,
            range_max: c.f32()?,
            ranges: c.f32_seq()?,
            intensities: c.f32_seq()?,
        })
    })
}

/// `beaconloc_msgs/BeaconMap` in the ROS 1 layout.
pub fn beacon_map(bytes: &[u8]) -> Result<BeaconMap> {
    run(bytes, |c| {
        let header = c.header()?;
        let n = c.u32()? as usize;
        // Each beacon takes at least 46 bytes: a huge count in garbage must not allocate.
        if n > c.buf.len() / 46 + 1 {
            return Err(format!("{n} beacons cannot fit in {} bytes", c.buf.len()));
        }
        let mut beacons = Vec::with_capacity(n);
        for _ in 0..n {
            beacons.push(Beacon {
                id: c.string()?,
                position: c.point()?,
                has_z: c.bool()?,
                has_model: c.bool()?,
                rssi_at_1m: c.f64()?,
                path_loss_exponent: c.f64()?,
            });
        }
        Ok(BeaconMap { header, beacons })
    })
}

/// Messages that can be read from a ROS 1 bag.
pub trait FromRos1: RosMessage {
    /// Decodes the ROS 1 layout.
    fn from_ros1(bytes: &[u8]) -> Result<Self>;
}

macro_rules! from_ros1 {
    ($t:ty, $f:ident) => {
        impl FromRos1 for $t {
            fn from_ros1(bytes: &[u8]) -> Result<Self> {
                $f(bytes)
            }
        }
    };
}

from_ros1!(LocationTag, location_tag);
from_ros1!(Odometry, odometry);
from_ros1!(PoseStamped, pose_stamped);
from_ros1!(PoseWithCovarianceStamped, pose_with_covariance_stamped);
from_ros1!(BeaconMap, beacon_map);
from_ros1!(LaserScan, laser_scan);
from_ros1!(TFMessage, tf_message);
