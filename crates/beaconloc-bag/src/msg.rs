//! ROS message types as Rust structs, in the ROS 2 (Humble and later) field
//! layout, one module per ROS package.
//!
//! Requires nothing: the structs derive `serde` traits whose field order is
//! the `.msg` field order, so the same struct is CDR-encoded by
//! [`crate::cdr`] for bags and by RustDDS on the wire. Fixed arrays
//! (`float64[36]`) are serde tuples (no length prefix), sequences and
//! strings carry a `u32` length, as the OMG CDR rules (DDS-XTypes 1.3,
//! section 7.4.3) and `rosidl_typesupport_fastrtps` do.
//!
//! Every type implements [`RosMessage`]: its ROS 2 name and its `.msg`
//! definition. [`schema_text`] concatenates a definition with those of its
//! dependencies as rosbag2 and the MCAP `ros2msg` schema encoding expect
//! (MCAP spec, "Well-known schema encodings: ros2msg").
//!
//! The `beaconloc_msgs` definitions are the files of the ROS 2 interface
//! package in `ros/beaconloc_msgs/msg`, included verbatim, so bags and a
//! colcon build agree.

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::error::{BagError, Result};

/// A ROS message type: its ROS 2 name and `.msg` definition.
pub trait RosMessage: Serialize + DeserializeOwned {
    /// ROS 2 name, `package/msg/Type`.
    const TYPE_NAME: &'static str;
    /// The `.msg` definition (this type alone, no dependencies).
    const DEFINITION: &'static str;
}

macro_rules! ros_message {
    ($t:ty, $name:literal, $def:expr) => {
        impl RosMessage for $t {
            const TYPE_NAME: &'static str = $name;
            const DEFINITION: &'static str = $def;
        }
    };
}

/// Serde for `float64[36]` (serde has impls only up to 32 elements): a
/// tuple, which CDR and ROS 1 both write without a length.
mod array36 {
    use serde::de::{Error, SeqAccess, Visitor};
    use serde::ser::SerializeTuple;
    use serde::{Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &[f64; 36], s: S) -> Result<S::Ok, S::Error> {
        let mut t = s.serialize_tuple(36)?;
        for x in v {
            t.serialize_element(x)?;
        }
        t.end()
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 36], D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = [f64; 36];
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("36 float64 values")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<[f64; 36], A::Error> {
                let mut out = [0.0; 36];
                for (i, slot) in out.iter_mut().enumerate() {
                    *slot = seq.next_element()?.ok_or_else(|| A::Error::invalid_length(i, &self))?;
                }
                Ok(out)
            }
        }
        d.deserialize_tuple(36, V)
    }
}

/// `builtin_interfaces`.
pub mod builtin_interfaces {
    use super::*;

    /// `builtin_interfaces/msg/Time`: seconds and nanoseconds since the epoch
    /// (or since the start of a simulation).
    #[derive(Debug, Clone, Copy, Default, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
    pub struct Time {
        /// Seconds.
        pub sec: i32,
        /// Nanoseconds, `< 1e9`.
        pub nanosec: u32,
    }

    /// `builtin_interfaces/msg/Duration`.
    #[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
    pub struct Duration {
        /// Seconds.
        pub sec: i32,
        /// Nanoseconds, `< 1e9`.
        pub nanosec: u32,
    }

    ros_message!(Time, "builtin_interfaces/msg/Time", "int32 sec\nuint32 nanosec\n");
    ros_message!(Duration, "builtin_interfaces/msg/Duration", "int32 sec\nuint32 nanosec\n");

    impl Time {
        /// The time `t_s` seconds, rounded to the nearest nanosecond.
        ///
        /// Errors: a non-finite time or one outside the `int32` seconds range.
        pub fn from_secs_f64(t_s: f64) -> Result<Time> {
            if !t_s.is_finite() || t_s < i32::MIN as f64 || t_s >= i32::MAX as f64 {
                return Err(BagError::TimeOutOfRange(t_s));
            }
            let total_ns = (t_s * 1e9).round() as i64;
            // The product can round across a second; integer arithmetic from here on.
            let sec = total_ns.div_euclid(1_000_000_000);
            let nanosec = total_ns.rem_euclid(1_000_000_000) as u32;
            let sec = i32::try_from(sec).map_err(|_| BagError::TimeOutOfRange(t_s))?;
            Ok(Time { sec, nanosec })
        }

        /// Whole nanoseconds since the epoch.
        pub fn as_nanos(&self) -> i64 {
            self.sec as i64 * 1_000_000_000 + self.nanosec as i64
        }

        /// The time in seconds: the `f64` nearest to the exact decimal value
        /// `sec.nanosec`, so a time written from a CSV field with at most nine
        /// decimals comes back as the same `f64` the CSV reader gives (within
        /// about 46 days of zero, where an `f64` resolves nanoseconds; epoch
        /// times come back within one unit in the last place).
        pub fn as_secs_f64(&self) -> f64 {
            let ns = self.as_nanos();
            let sign = if ns < 0 { "-" } else { "" };
            let a = ns.unsigned_abs();
            format!("{sign}{}.{:09}", a / 1_000_000_000, a % 1_000_000_000).parse().unwrap_or(ns as f64 * 1e-9)
        }
    }

    impl Duration {
        /// A duration of `d_s` seconds (non-finite or negative: zero, which
        /// ROS reads as "forever" for marker lifetimes).
        pub fn from_secs_f64(d_s: f64) -> Duration {
            match Time::from_secs_f64(d_s) {
                Ok(t) if d_s >= 0.0 => Duration { sec: t.sec, nanosec: t.nanosec },
                _ => Duration::default(),
            }
        }
    }
}

/// `std_msgs`.
pub mod std_msgs {
    use super::builtin_interfaces::Time;
    use super::*;

    /// `std_msgs/msg/Header` (ROS 2: no `seq`).
    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
    pub struct Header {
        /// Time stamp.
        pub stamp: Time,
        /// Frame of the data.
        pub frame_id: String,
    }

    /// `std_msgs/msg/ColorRGBA`.
    #[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
    pub struct ColorRGBA {
        /// Red, 0-1.
        pub r: f32,
        /// Green, 0-1.
        pub g: f32,
        /// Blue, 0-1.
        pub b: f32,
        /// Opacity, 0-1.
        pub a: f32,
    }

    ros_message!(Header, "std_msgs/msg/Header", "builtin_interfaces/Time stamp\nstring frame_id\n");
    ros_message!(ColorRGBA, "std_msgs/msg/ColorRGBA", "float32 r\nfloat32 g\nfloat32 b\nfloat32 a\n");
}

/// `geometry_msgs`.
pub mod geometry_msgs {
    use super::std_msgs::Header;
    use super::*;

    /// `geometry_msgs/msg/Point`.
    #[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
    pub struct Point {
        /// x, m.
        pub x: f64,
        /// y, m.
        pub y: f64,
        /// z, m.
        pub z: f64,
    }

    /// `geometry_msgs/msg/Vector3`.
    #[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
    pub struct Vector3 {
        /// x.
        pub x: f64,
        /// y.
        pub y: f64,
        /// z.
        pub z: f64,
    }

    /// `geometry_msgs/msg/Quaternion`.
    #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
    pub struct Quaternion {
        /// x.
        pub x: f64,
        /// y.
        pub y: f64,
        /// z.
        pub z: f64,
        /// w.
        pub w: f64,
    }

    impl Default for Quaternion {
        /// The identity rotation (the `.msg` default `w = 1`).
        fn default() -> Self {
            Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }
        }
    }

    impl Quaternion {
        /// A rotation by `yaw_rad` about +z.
        pub fn from_yaw(yaw_rad: f64) -> Self {
            let h = 0.5 * yaw_rad;
            Quaternion { x: 0.0, y: 0.0, z: h.sin(), w: h.cos() }
        }

        /// The heading (rotation about +z) of this rotation, rad in (-pi, pi];
        /// `None` for a zero or non-finite quaternion (no orientation given).
        pub fn yaw(&self) -> Option<f64> {
            let n2 = self.x * self.x + self.y * self.y + self.z * self.z + self.w * self.w;
            if !n2.is_finite() || n2 < 1e-12 {
                return None;
            }
            // ZYX Euler yaw as tf2::getYaw, in the form that needs no unit norm.
            let (x, y, z, w) = (self.x, self.y, self.z, self.w);
            Some((2.0 * (w * z + x * y)).atan2(w * w + x * x - y * y - z * z))
        }
    }

    /// `geometry_msgs/msg/Pose`.
    #[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
    pub struct Pose {
        /// Position.
        pub position: Point,
        /// Orientation.
        pub orientation: Quaternion,
    }

    /// `geometry_msgs/msg/PoseStamped`.
    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
    pub struct PoseStamped {
        /// Stamp and frame.
        pub header: Header,
        /// The pose.
        pub pose: Pose,
    }

    /// `geometry_msgs/msg/PoseArray` (a particle cloud).
    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
    pub struct PoseArray {
        /// Stamp and frame.
        pub header: Header,
        /// The poses.
        pub poses: Vec<Pose>,
    }

    /// `geometry_msgs/msg/PoseWithCovariance`: row-major 6x6 covariance of
    /// (x, y, z, rotation about x, about y, about z).
    #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
    pub struct PoseWithCovariance {
        /// The pose.
        pub pose: Pose,
        /// Covariance, row-major 6x6.
        #[serde(with = "array36")]
        pub covariance: [f64; 36],
    }

    impl Default for PoseWithCovariance {
        fn default() -> Self {
            PoseWithCovariance { pose: Pose::default(), covariance: [0.0; 36] }
        }
    }

    /// `geometry_msgs/msg/PoseWithCovarianceStamped`.
    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
    pub struct PoseWithCovarianceStamped {
        /// Stamp and frame.
        pub header: Header,
        /// Pose with covariance.
        pub pose: PoseWithCovariance,
    }

    /// `geometry_msgs/msg/Twist`.
    #[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
    pub struct Twist {
        /// Linear velocity, m/s.
        pub linear: Vector3,
        /// Angular velocity, rad/s.
        pub angular: Vector3,
    }

    /// `geometry_msgs/msg/TwistWithCovariance`.
    #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
    pub struct TwistWithCovariance {
        /// The twist.
        pub twist: Twist,
        /// Covariance, row-major 6x6.
        #[serde(with = "array36")]
        pub covariance: [f64; 36],
    }

    impl Default for TwistWithCovariance {
        fn default() -> Self {
            TwistWithCovariance { twist: Twist::default(), covariance: [0.0; 36] }
        }
    }

    /// `geometry_msgs/msg/Transform`.
    #[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
    pub struct Transform {
        /// Translation, m.
        pub translation: Vector3,
        /// Rotation.
        pub rotation: Quaternion,
    }

    /// `geometry_msgs/msg/TransformStamped`: `child_frame_id` expressed in `header.frame_id`.
    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
    pub struct TransformStamped {
        /// Stamp and parent frame.
        pub header: Header,
        /// Child frame.
        pub child_frame_id: String,
        /// Parent from child.
        pub transform: Transform,
    }

    ros_message!(Point, "geometry_msgs/msg/Point", "float64 x\nfloat64 y\nfloat64 z\n");
    ros_message!(Vector3, "geometry_msgs/msg/Vector3", "float64 x\nfloat64 y\nfloat64 z\n");
    ros_message!(Quaternion, "geometry_msgs/msg/Quaternion", "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n");
    ros_message!(Pose, "geometry_msgs/msg/Pose", "Point position\nQuaternion orientation\n");
    ros_message!(PoseStamped, "geometry_msgs/msg/PoseStamped", "std_msgs/Header header\nPose pose\n");
    ros_message!(PoseArray, "geometry_msgs/msg/PoseArray", "std_msgs/Header header\nPose[] poses\n");
    ros_message!(PoseWithCovariance, "geometry_msgs/msg/PoseWithCovariance", "Pose pose\nfloat64[36] covariance\n");
    ros_message!(
        PoseWithCovarianceStamped,
        "geometry_msgs/msg/PoseWithCovarianceStamped",
        "std_msgs/Header header\nPoseWithCovariance pose\n"
    );
    ros_message!(Twist, "geometry_msgs/msg/Twist", "Vector3 linear\nVector3 angular\n");
    ros_message!(TwistWithCovariance, "geometry_msgs/msg/TwistWithCovariance", "Twist twist\nfloat64[36] covariance\n");
    ros_message!(Transform, "geometry_msgs/msg/Transform", "Vector3 translation\nQuaternion rotation\n");
    ros_message!(
        TransformStamped,
        "geometry_msgs/msg/TransformStamped",
        "std_msgs/Header header\nstring child_frame_id\nTransform transform\n"
    );
}

/// `nav_msgs`.
pub mod nav_msgs {
    use super::geometry_msgs::{PoseWithCovariance, TwistWithCovariance};
    use super::std_msgs::Header;
    use super::*;

    /// `nav_msgs/msg/Odometry`: pose in `header.frame_id`, twist in `child_frame_id`.
    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
    pub struct Odometry {
        /// Stamp and the odometry frame.
        pub header: Header,
        /// The robot's frame.
        pub child_frame_id: String,
        /// Pose in the odometry frame.
        pub pose: PoseWithCovariance,
        /// Velocity in the robot's frame.
        pub twist: TwistWithCovariance,
    }

    /// `nav_msgs/msg/MapMetaData`.
    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
    pub struct MapMetaData {
        /// When the map was loaded.
        pub map_load_time: super::builtin_interfaces::Time,
        /// Cell size, m.
        pub resolution: f32,
        /// Cells per row.
        pub width: u32,
        /// Rows.
        pub height: u32,
        /// The pose of cell (0, 0)'s corner in the map frame.
        pub origin: super::geometry_msgs::Pose,
    }

    /// `nav_msgs/msg/OccupancyGrid`: row-major from cell (0, 0), occupancy
    /// 0-100, -1 unknown.
    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
    pub struct OccupancyGrid {
        /// Stamp and frame.
        pub header: Header,
        /// Size and placement.
        pub info: MapMetaData,
        /// Cells.
        pub data: Vec<i8>,
    }

    ros_message!(
        MapMetaData,
        "nav_msgs/msg/MapMetaData",
        "builtin_interfaces/Time map_load_time\nfloat32 resolution\nuint32 width\nuint32 height\ngeometry_msgs/Pose origin\n"
    );
    ros_message!(OccupancyGrid, "nav_msgs/msg/OccupancyGrid", "std_msgs/Header header\nMapMetaData info\nint8[] data\n");

    ros_message!(
        Odometry,
        "nav_msgs/msg/Odometry",
        "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\ngeometry_msgs/TwistWithCovariance twist\n"
    );
}

/// `nav2_msgs` (what nav2_amcl publishes besides geometry_msgs).
pub mod nav2_msgs {
    use super::geometry_msgs::Pose;
    use super::std_msgs::Header;
    use super::*;

    /// `nav2_msgs/msg/Particle`: one particle's pose and weight.
    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
    pub struct Particle {
        /// The pose.
        pub pose: Pose,
        /// Its normalized weight.
        pub weight: f64,
    }

    /// `nav2_msgs/msg/ParticleCloud`: nav2_amcl's `particle_cloud`.
    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
    pub struct ParticleCloud {
        /// Stamp and the map frame.
        pub header: Header,
        /// The particles.
        pub particles: Vec<Particle>,
    }

    ros_message!(Particle, "nav2_msgs/msg/Particle", "geometry_msgs/Pose pose\nfloat64 weight\n");
    ros_message!(ParticleCloud, "nav2_msgs/msg/ParticleCloud", "std_msgs/Header header\nParticle[] particles\n");
}

/// `rosgraph_msgs`.
pub mod rosgraph_msgs {
    use super::builtin_interfaces::Time;
    use super::*;

    /// `rosgraph_msgs/msg/Clock`: simulated time on `/clock` (nodes with
    /// `use_sim_time` take their clock from it; `ros2 bag play --clock`).
    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
    pub struct Clock {
        /// The time now.
        pub clock: Time,
    }

    ros_message!(Clock, "rosgraph_msgs/msg/Clock", "builtin_interfaces/Time clock\n");
}

/// `tf2_msgs`.
pub mod tf2_msgs {
    use super::geometry_msgs::TransformStamped;
    use super::*;

    /// `tf2_msgs/msg/TFMessage`, on `/tf` and `/tf_static`.
    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
    pub struct TFMessage {
        /// The transforms.
        pub transforms: Vec<TransformStamped>,
    }

    ros_message!(TFMessage, "tf2_msgs/msg/TFMessage", "geometry_msgs/TransformStamped[] transforms\n");
}

/// `sensor_msgs` (what `visualization_msgs/Marker` needs, and `LaserScan`).
pub mod sensor_msgs {
    use super::std_msgs::Header;
    use super::*;

    /// `sensor_msgs/msg/LaserScan`: one sweep of a planar laser. Beam `i`
    /// points at `angle_min + i * angle_increment` in `header.frame_id`; the
    /// stamp is the first beam's time. Ranges outside `[range_min,
    /// range_max]` are no return; REP 117: `+inf` nothing detected, `-inf`
    /// too close, NaN an erroneous reading.
    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
    pub struct LaserScan {
        /// Stamp (first beam) and the laser's frame.
        pub header: Header,
        /// Angle of the first beam, rad.
        pub angle_min: f32,
        /// Angle of the last beam, rad.
        pub angle_max: f32,
        /// Angle between beams, rad (negative: clockwise).
        pub angle_increment: f32,
        /// Time between beams, s.
        pub time_increment: f32,
        /// Time between sweeps, s.
        pub scan_time: f32,
        /// Shortest valid range, m.
        pub range_min: f32,
        /// Longest valid range, m.
        pub range_max: f32,
        /// One range per beam, m.
        pub ranges: Vec<f32>,
        /// One intensity per beam (device units), or none.
        pub intensities: Vec<f32>,
    }

    ros_message!(LaserScan, "sensor_msgs/msg/LaserScan", LASER_SCAN_DEFINITION);

    /// The ROS 2 `sensor_msgs/msg/LaserScan.msg` fields (comments dropped).
    const LASER_SCAN_DEFINITION: &str = "std_msgs/Header header
float32 angle_min
float32 angle_max
float32 angle_increment
float32 time_increment
float32 scan_time
float32 range_min
float32 range_max
float32[] ranges
float32[] intensities
";

    /// `sensor_msgs/msg/CompressedImage`.
    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
    pub struct CompressedImage {
        /// Stamp and frame.
        pub header: Header,
        /// `jpeg` or `png`.
        pub format: String,
        /// The compressed image.
        pub data: Vec<u8>,
    }

    ros_message!(CompressedImage, "sensor_msgs/msg/CompressedImage", "std_msgs/Header header\nstring format\nuint8[] data\n");
}

/// `visualization_msgs` (the Humble and later layout of `Marker`).
pub mod visualization_msgs {
    use super::builtin_interfaces::Duration;
    use super::geometry_msgs::{Point, Pose, Vector3};
    use super::sensor_msgs::CompressedImage;
    use super::std_msgs::{ColorRGBA, Header};
    use super::*;

    /// `visualization_msgs/msg/UVCoordinate`.
    #[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
    pub struct UVCoordinate {
        /// u.
        pub u: f32,
        /// v.
        pub v: f32,
    }

    /// `visualization_msgs/msg/MeshFile`.
    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
    pub struct MeshFile {
        /// File name.
        pub filename: String,
        /// File contents.
        pub data: Vec<u8>,
    }

    /// `visualization_msgs/msg/Marker`.
    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
    pub struct Marker {
        /// Stamp and frame.
        pub header: Header,
        /// Namespace.
        pub ns: String,
        /// Id within the namespace.
        pub id: i32,
        /// Shape: [`Marker::CYLINDER`], [`Marker::TEXT_VIEW_FACING`], ...
        #[serde(rename = "type")]
        pub type_: i32,
        /// [`Marker::ADD`], [`Marker::DELETE`], [`Marker::DELETEALL`].
        pub action: i32,
        /// Pose in the frame.
        pub pose: Pose,
        /// Size, m.
        pub scale: Vector3,
        /// Colour.
        pub color: ColorRGBA,
        /// How long the marker stays (zero: forever).
        pub lifetime: Duration,
        /// Re-transform every frame.
        pub frame_locked: bool,
        /// Points of list types.
        pub points: Vec<Point>,
        /// Per-point colours.
        pub colors: Vec<ColorRGBA>,
        /// Texture resource URI.
        pub texture_resource: String,
        /// Texture.
        pub texture: CompressedImage,
        /// Texture coordinates.
        pub uv_coordinates: Vec<UVCoordinate>,
        /// Text of text markers.
        pub text: String,
        /// Mesh resource URI.
        pub mesh_resource: String,
        /// Mesh file.
        pub mesh_file: MeshFile,
        /// Use the mesh's materials.
        pub mesh_use_embedded_materials: bool,
    }

    impl Marker {
        /// Shape: sphere.
        pub const SPHERE: i32 = 2;
        /// Shape: cylinder.
        pub const CYLINDER: i32 = 3;
        /// Shape: text facing the viewer.
        pub const TEXT_VIEW_FACING: i32 = 9;
        /// Action: add or modify.
        pub const ADD: i32 = 0;
        /// Action: delete this marker.
        pub const DELETE: i32 = 2;
        /// Action: delete every marker.
        pub const DELETEALL: i32 = 3;
    }

    /// `visualization_msgs/msg/MarkerArray`.
    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
    pub struct MarkerArray {
        /// The markers.
        pub markers: Vec<Marker>,
    }

    ros_message!(UVCoordinate, "visualization_msgs/msg/UVCoordinate", "float32 u\nfloat32 v\n");
    ros_message!(MeshFile, "visualization_msgs/msg/MeshFile", "string filename\nuint8[] data\n");
    ros_message!(Marker, "visualization_msgs/msg/Marker", MARKER_DEFINITION);
    ros_message!(MarkerArray, "visualization_msgs/msg/MarkerArray", "Marker[] markers\n");

    const MARKER_DEFINITION: &str = "int32 ARROW=0
int32 CUBE=1
int32 SPHERE=2
int32 CYLINDER=3
int32 LINE_STRIP=4
int32 LINE_LIST=5
int32 CUBE_LIST=6
int32 SPHERE_LIST=7
int32 POINTS=8
int32 TEXT_VIEW_FACING=9
int32 MESH_RESOURCE=10
int32 TRIANGLE_LIST=11
int32 ADD=0
int32 MODIFY=0
int32 DELETE=2
int32 DELETEALL=3
std_msgs/Header header
string ns
int32 id
int32 type
int32 action
geometry_msgs/Pose pose
geometry_msgs/Vector3 scale
std_msgs/ColorRGBA color
builtin_interfaces/Duration lifetime
bool frame_locked
geometry_msgs/Point[] points
std_msgs/ColorRGBA[] colors
string texture_resource
sensor_msgs/CompressedImage texture
UVCoordinate[] uv_coordinates
string text
string mesh_resource
MeshFile mesh_file
bool mesh_use_embedded_materials
";
}

/// `beaconloc_msgs`: this project's interface package (`ros/beaconloc_msgs`).
pub mod beaconloc_msgs {
    use super::geometry_msgs::Point;
    use super::std_msgs::Header;
    use super::*;

    /// `beaconloc_msgs/msg/LocationTag`: one received advertisement (thesis 4.2.1).
    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
    pub struct LocationTag {
        /// Reception time and the receiver's frame.
        pub header: Header,
        /// The beacon's id (MAC address or short name).
        pub tag_id: String,
        /// The frame's group id (0: unknown).
        pub group_id: u32,
        /// Received signal strength, dBm.
        pub rssi: f64,
    }

    /// `beaconloc_msgs/msg/BeaconDistance`: one beacon in range after filtering.
    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
    pub struct BeaconDistance {
        /// The beacon's id.
        pub tag_id: String,
        /// Filtered RSSI, dBm.
        pub rssi: f64,
        /// Range from the path-loss model, m.
        pub distance: f64,
        /// One standard deviation of the range, m.
        pub distance_sigma: f64,
        /// The beacon's position in the map frame, m.
        pub position: Point,
    }

    /// `beaconloc_msgs/msg/BeaconDistances`: every beacon in range (thesis 4.2.2, `distances/<filter>`).
    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
    pub struct BeaconDistances {
        /// Stamp and the map frame.
        pub header: Header,
        /// The RSSI filter.
        pub filter: String,
        /// The beacons in range.
        pub beacons: Vec<BeaconDistance>,
    }

    /// `beaconloc_msgs/msg/Beacon`: one beacon of the map.
    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
    pub struct Beacon {
        /// The beacon's id.
        pub id: String,
        /// Position in the map frame, m.
        pub position: Point,
        /// Whether `position.z` is known.
        pub has_z: bool,
        /// Whether the model fields are set.
        pub has_model: bool,
        /// RSSI at 1 m, dBm.
        pub rssi_at_1m: f64,
        /// Path-loss exponent.
        pub path_loss_exponent: f64,
    }

    /// `beaconloc_msgs/msg/BeaconMap`: the beacon map.
    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
    pub struct BeaconMap {
        /// Stamp and the map frame.
        pub header: Header,
        /// The beacons.
        pub beacons: Vec<Beacon>,
    }

    ros_message!(
        LocationTag,
        "beaconloc_msgs/msg/LocationTag",
        include_str!("../../../ros/beaconloc_msgs/msg/LocationTag.msg")
    );
    ros_message!(
        BeaconDistance,
        "beaconloc_msgs/msg/BeaconDistance",
        include_str!("../../../ros/beaconloc_msgs/msg/BeaconDistance.msg")
    );
    ros_message!(
        BeaconDistances,
        "beaconloc_msgs/msg/BeaconDistances",
        include_str!("../../../ros/beaconloc_msgs/msg/BeaconDistances.msg")
    );
    ros_message!(Beacon, "beaconloc_msgs/msg/Beacon", include_str!("../../../ros/beaconloc_msgs/msg/Beacon.msg"));
    ros_message!(BeaconMap, "beaconloc_msgs/msg/BeaconMap", include_str!("../../../ros/beaconloc_msgs/msg/BeaconMap.msg"));
}

/// The `.msg` definition of a type this crate knows, by ROS 2 name
/// (`pkg/msg/Type`; `pkg/Type` is accepted too).
pub fn definition(type_name: &str) -> Option<&'static str> {
    use beaconloc_msgs as b;
    use geometry_msgs as g;
    let name = normalize_type_name(type_name);
    macro_rules! table {
        ($($t:ty),* $(,)?) => {
            $(if name == <$t>::TYPE_NAME { return Some(<$t>::DEFINITION); })*
        };
    }
    table!(
        builtin_interfaces::Time,
        builtin_interfaces::Duration,
        std_msgs::Header,
        std_msgs::ColorRGBA,
        g::Point,
        g::Vector3,
        g::Quaternion,
        g::Pose,
        g::PoseStamped,
        g::PoseArray,
        g::PoseWithCovariance,
        g::PoseWithCovarianceStamped,
        g::Twist,
        g::TwistWithCovariance,
        g::Transform,
        g::TransformStamped,
        nav_msgs::Odometry,
        nav_msgs::MapMetaData,
        nav_msgs::OccupancyGrid,
        tf2_msgs::TFMessage,
        nav2_msgs::Particle,
        nav2_msgs::ParticleCloud,
        rosgraph_msgs::Clock,
        sensor_msgs::CompressedImage,
        sensor_msgs::LaserScan,
        visualization_msgs::UVCoordinate,
        visualization_msgs::MeshFile,
        visualization_msgs::Marker,
        visualization_msgs::MarkerArray,
        b::LocationTag,
        b::BeaconDistance,
        b::BeaconDistances,
        b::Beacon,
        b::BeaconMap,
    );
    None
}

/// `pkg/Type` and `pkg/msg/Type` (and a ROS 1 `pkg/Type`) to `pkg/msg/Type`.
pub fn normalize_type_name(type_name: &str) -> String {
    let parts: Vec<&str> = type_name.trim().split('/').collect();
    match parts.as_slice() {
        [pkg, ty] => format!("{pkg}/msg/{ty}"),
        _ => type_name.trim().to_string(),
    }
}

/// The types a definition's fields name, qualified (`pkg/msg/Type`), in field order.
fn field_types(package: &str, def: &str) -> Vec<String> {
    const PRIMITIVES: &[&str] = &[
        "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64",
        "uint64", "string", "wstring", "time", "duration",
    ];
    let mut out = Vec::new();
    for line in def.lines() {
        let line = line.split('#').next().unwrap_or("").trim();
        let Some(ty) = line.split_whitespace().next() else { continue };
        if line.contains('=') && !line.contains("<=") {
            continue; // a constant: `int32 CYLINDER=3`
        }
        let base = ty.split(['[', '<']).next().unwrap_or(ty);
        if PRIMITIVES.contains(&base) {
            continue;
        }
        let full = if base.contains('/') { normalize_type_name(base) } else { format!("{package}/msg/{base}") };
        out.push(full);
    }
    out
}

/// A ROS 2 schema: `type_name`'s definition followed by every type it uses,
/// each after a line of 80 `=` and a `MSG: pkg/Type` line (the rosbag2 and
/// `ros2msg` MCAP convention; dependencies depth-first, each once).
///
/// Errors: a type (or dependency) this crate has no definition for.
pub fn schema_text(type_name: &str) -> Result<String> {
    let root = normalize_type_name(type_name);
    let def = definition(&root).ok_or_else(|| BagError::UnknownType(type_name.to_string()))?;
    let mut text = def.to_string();
    let mut seen = vec![root.clone()];
    let mut stack: Vec<String> = field_types(package_of(&root), def).into_iter().rev().collect();
    while let Some(t) = stack.pop() {
        if seen.contains(&t) {
            continue;
        }
        let d = definition(&t).ok_or_else(|| BagError::UnknownType(t.clone()))?;
        if !text.ends_with('\n') {
            text.push('\n');
        }
        let short = t.replacen("/msg/", "/", 1);
        text.push_str(&format!("{}\nMSG: {short}\n{d}", "=".repeat(80)));
        stack.extend(field_types(package_of(&t), d).into_iter().rev());
        seen.push(t);
    }
    Ok(text)
}

fn package_of(type_name: &str) -> &str {
    type_name.split('/').next().unwrap_or("")
}

/// [`schema_text`] of a [`RosMessage`] type.
pub fn schema_of<T: RosMessage>() -> String {
    // Every RosMessage's dependencies are RosMessages of this module (tested).
    schema_text(T::TYPE_NAME).unwrap_or_else(|_| T::DEFINITION.to_string())
}

#[cfg(test)]
mod tests {
    use super::builtin_interfaces::Time;
    use super::geometry_msgs::Quaternion;
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn every_known_type_has_a_complete_schema() {
        for name in [
            "geometry_msgs/msg/PoseWithCovarianceStamped",
            "nav_msgs/msg/Odometry",
            "tf2_msgs/msg/TFMessage",
            "visualization_msgs/msg/MarkerArray",
            "beaconloc_msgs/msg/LocationTag",
            "beaconloc_msgs/msg/BeaconDistances",
            "beaconloc_msgs/msg/BeaconMap",
            "geometry_msgs/msg/PoseStamped",
            "sensor_msgs/msg/LaserScan",
        ] {
            schema_text(name).unwrap_or_else(|e| panic!("{name}: {e}"));
        }
    }

    #[test]
    fn odometry_schema_lists_each_dependency_once_in_ros_form() {
        let s = schema_text("nav_msgs/msg/Odometry").unwrap();
        let deps: Vec<&str> = s.lines().filter_map(|l| l.strip_prefix("MSG: ")).collect();
        assert_eq!(
            deps,
            [
                "std_msgs/Header",
                "builtin_interfaces/Time",
                "geometry_msgs/PoseWithCovariance",
                "geometry_msgs/Pose",
                "geometry_msgs/Point",
                "geometry_msgs/Quaternion",
                "geometry_msgs/TwistWithCovariance",
                "geometry_msgs/Twist",
                "geometry_msgs/Vector3",
            ]
        );
        assert_eq!(s.matches(&"=".repeat(80)).count(), deps.len());
    }

    #[test]
    fn marker_constants_are_not_dependencies() {
        let s = schema_text("visualization_msgs/msg/Marker").unwrap();
        assert!(s.contains("MSG: visualization_msgs/UVCoordinate"));
        assert!(!s.contains("MSG: visualization_msgs/ARROW"));
    }

    #[test]
    fn unknown_type_is_an_error() {
        assert!(matches!(schema_text("foo_msgs/msg/Bar"), Err(BagError::UnknownType(_))));
    }

    #[test]
    fn time_rejects_non_finite_and_out_of_range() {
        for t in [f64::NAN, f64::INFINITY, -f64::INFINITY, 3e9, -3e9] {
            assert!(Time::from_secs_f64(t).is_err(), "{t}");
        }
        assert_eq!(Time::from_secs_f64(-0.25).unwrap(), Time { sec: -1, nanosec: 750_000_000 });
        // Rounding up to a whole second carries.
        assert_eq!(Time::from_secs_f64(0.9999999999).unwrap(), Time { sec: 1, nanosec: 0 });
    }

    #[test]
    fn zero_quaternion_has_no_yaw() {
        assert_eq!(Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 0.0 }.yaw(), None);
        assert_eq!(Quaternion { x: f64::NAN, y: 0.0, z: 0.0, w: 1.0 }.yaw(), None);
    }

    proptest! {
        #[test]
        fn csv_times_with_nine_decimals_come_back_identical(ns in -4_000_000_000_000_000i64..4_000_000_000_000_000i64) {
            // A CSV time with at most 9 decimals is the f64 nearest to its decimal text.
            let text = format!("{}{}.{:09}", if ns < 0 { "-" } else { "" }, ns.unsigned_abs() / 1_000_000_000, ns.unsigned_abs() % 1_000_000_000);
            let t: f64 = text.parse().unwrap();
            let back = Time::from_secs_f64(t).unwrap();
            prop_assert_eq!(back.as_nanos(), ns);
            prop_assert_eq!(back.as_secs_f64(), t);
        }

        #[test]
        fn epoch_times_come_back_within_one_ulp(t in 1.0e9f64..2.0e9) {
            let back = Time::from_secs_f64(t).unwrap().as_secs_f64();
            prop_assert!((back - t).abs() <= t * f64::EPSILON, "{} -> {}", t, back);
        }

        #[test]
        fn yaw_round_trips(yaw in -3.0f64..3.0, scale in 0.1f64..10.0) {
            let q = Quaternion::from_yaw(yaw);
            let q = Quaternion { x: q.x * scale, y: q.y * scale, z: q.z * scale, w: q.w * scale };
            prop_assert!((q.yaw().unwrap() - yaw).abs() < 1e-9);
        }
    }
}
