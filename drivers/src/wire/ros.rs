//! Standard ROS 2 messages with their exact field order and types, so that their CDR bytes
//! are those of a ROS 2 node (checked against PyPI's `rosbags` serializer in
//! tests/wire.rs), plus conversions to and from our types.

use super::WireError;
use crate::cloud::PointCloud;
use crate::geometry::{Point, Pose, Rotation};
use serde::{Deserialize, Serialize};

/// builtin_interfaces/Time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Default, Serialize, Deserialize)]
pub struct Time {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds, below 10⁹.
    pub nanosec: u32,
}

impl Time {
    /// From seconds (clamped to the representable range; NaN gives zero).
    pub fn from_secs(s: f64) -> Time {
        let s = if s.is_nan() { 0.0 } else { s.clamp(i32::MIN as f64, i32::MAX as f64) };
        let sec = s.floor();
        let nanosec = (((s - sec) * 1e9).round() as u32).min(999_999_999);
        Time { sec: sec as i32, nanosec }
    }

    /// As seconds.
    pub fn as_secs(&self) -> f64 {
        self.sec as f64 + self.nanosec as f64 * 1e-9
    }
}

/// builtin_interfaces/Duration (same layout as Time).
pub type Duration = Time;

/// std_msgs/Header.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Header {
    /// When.
    pub stamp: Time,
    /// In which frame.
    pub frame_id: String,
}

impl Header {
    /// A header at `t` seconds in `frame`.
    pub fn new(t: f64, frame: &str) -> Header {
        Header { stamp: Time::from_secs(t), frame_id: frame.to_owned() }
    }
}

/// sensor_msgs/JointState.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct JointState {
    /// Stamp and frame.
    pub header: Header,
    /// Joint names.
    pub name: Vec<String>,
    /// Positions (rad or m), one per name.
    pub position: Vec<f64>,
    /// Velocities, one per name or none.
    pub velocity: Vec<f64>,
    /// Efforts, one per name or none.
    pub effort: Vec<f64>,
}

impl JointState {
    /// Checks that the arrays agree with the names.
    pub fn validate(&self) -> Result<(), WireError> {
        let n = self.name.len();
        let bad = |reason: String| Err(WireError::Invalid { what: "JointState", reason });
        if self.position.len() != n {
            return bad(format!("{n} names but {} positions", self.position.len()));
        }
        for (field, v) in [("velocity", &self.velocity), ("effort", &self.effort)] {
            if !v.is_empty() && v.len() != n {
                return bad(format!("{n} names but {} {field} values", v.len()));
            }
        }
        Ok(())
    }
}

/// geometry_msgs/Point.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct RosPoint {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

/// geometry_msgs/Quaternion (x, y, z, w order on the wire).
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
    fn default() -> Self {
        Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }
    }
}

/// geometry_msgs/Pose.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct RosPose {
    /// Position.
    pub position: RosPoint,
    /// Orientation.
    pub orientation: Quaternion,
}

impl From<&Pose> for RosPose {
    fn from(t: &Pose) -> Self {
        let v = t.translation.vector;
        let q = t.rotation.quaternion();
        RosPose {
            position: RosPoint { x: v.x, y: v.y, z: v.z },
            orientation: Quaternion { x: q.i, y: q.j, z: q.k, w: q.w },
        }
    }
}

impl RosPose {
    /// As a pose; the quaternion must be finite and of unit norm within 1e-6.
    pub fn to_pose(&self) -> Result<Pose, WireError> {
        let o = self.orientation;
        let q = nalgebra::Quaternion::new(o.w, o.x, o.y, o.z);
        let p = self.position;
        if ![p.x, p.y, p.z, o.w, o.x, o.y, o.z].iter().all(|v| v.is_finite()) || (q.norm() - 1.0).abs() > 1e-6 {
            return Err(WireError::Invalid { what: "Pose", reason: "non-finite value or non-unit quaternion".into() });
        }
        Ok(Pose::from_parts(nalgebra::Translation3::new(p.x, p.y, p.z), Rotation::from_quaternion(q.normalize())))
    }
}

/// geometry_msgs/PoseStamped.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PoseStamped {
    /// Stamp and the frame the pose is expressed in.
    pub header: Header,
    /// The pose.
    pub pose: RosPose,
}

/// sensor_msgs/PointField.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PointField {
    /// Field name (x, y, z, intensity, ...).
    pub name: String,
    /// Byte offset within a point.
    pub offset: u32,
    /// One of the `PointField` datatype constants (7 = FLOAT32, 8 = FLOAT64).
    pub datatype: u8,
    /// Elements in the field.
    pub count: u32,
}

/// PointField datatype FLOAT32.
pub const FLOAT32: u8 = 7;
/// PointField datatype FLOAT64.
pub const FLOAT64: u8 = 8;

/// sensor_msgs/PointCloud2.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PointCloud2 {
    /// Stamp and the frame the points are in.
    pub header: Header,
    /// Rows (1 for an unordered cloud).
    pub height: u32,
    /// Points per row.
    pub width: u32,
    /// The layout of a point.
    pub fields: Vec<PointField>,
    /// Byte order of `data`.
    pub is_bigendian: bool,
    /// Bytes per point.
    pub point_step: u32,
    /// Bytes per row.
    pub row_step: u32,
    /// The points.
    #[serde(with = "octets")]
    pub data: Vec<u8>,
    /// No invalid (NaN) points.
    pub is_dense: bool,
}

impl PointCloud2 {
    /// An unordered cloud of x, y, z as FLOAT32 (what LiDAR drivers publish).
    pub fn from_points(header: Header, points: &[Point]) -> PointCloud2 {
        let mut data = Vec::with_capacity(points.len() * 12);
        for p in points {
            for c in [p.x, p.y, p.z] {
                data.extend_from_slice(&(c as f32).to_le_bytes());
            }
        }
        let field = |name: &str, offset| PointField { name: name.into(), offset, datatype: FLOAT32, count: 1 };
        PointCloud2 {
            header,
            height: 1,
            width: points.len() as u32,
            fields: vec![field("x", 0), field("y", 4), field("z", 8)],
            is_bigendian: false,
            point_step: 12,
            row_step: 12 * points.len() as u32,
            data,
            is_dense: true,
        }
    }

    /// The x, y, z of every point (FLOAT32 or FLOAT64 fields, either byte order); points with
    /// a non-finite coordinate are dropped, as a non-dense cloud marks missing returns so.
    pub fn to_cloud(&self) -> Result<PointCloud, WireError> {
        let bad = |reason: String| WireError::Invalid { what: "PointCloud2", reason };
        let step = self.point_step as usize;
        let (w, h) = (self.width as usize, self.height as usize);
        let count = w.checked_mul(h).ok_or_else(|| bad("width × height overflows".into()))?;
        if (self.row_step as usize) < w.saturating_mul(step) {
            return Err(bad(format!("row_step {} < width {w} × point_step {step}", self.row_step)));
        }
        let need = (self.row_step as usize).checked_mul(h).ok_or_else(|| bad("row_step × height overflows".into()))?;
        if self.data.len() != need {
            return Err(bad(format!("{} data bytes, expected row_step × height = {need}", self.data.len())));
        }
        let mut axes = [(0usize, FLOAT32); 3];
        for (k, name) in ["x", "y", "z"].iter().enumerate() {
            let f = self.fields.iter().find(|f| f.name == *name).ok_or_else(|| bad(format!("no field {name}")))?;
            let size = match f.datatype {
                FLOAT32 => 4,
                FLOAT64 => 8,
                d => return Err(bad(format!("field {name} has datatype {d}; want FLOAT32 or FLOAT64"))),
            };
            if f.offset as usize + size > step {
                return Err(bad(format!("field {name} at offset {} does not fit point_step {step}", f.offset)));
            }
            axes[k] = (f.offset as usize, f.datatype);
        }
        let read = |b: &[u8], (off, dt): (usize, u8)| -> f64 {
            let be = self.is_bigendian;
            match dt {
                FLOAT32 => {
                    let a = [b[off], b[off + 1], b[off + 2], b[off + 3]];
                    (if be { f32::from_be_bytes(a) } else { f32::from_le_bytes(a) }) as f64
                }
                _ => {
                    let mut a = [0u8; 8];
                    a.copy_from_slice(&b[off..off + 8]);
                    if be { f64::from_be_bytes(a) } else { f64::from_le_bytes(a) }
                }
            }
        };
        let mut points = Vec::with_capacity(count);
        for row in 0..h {
            let r = &self.data[row * self.row_step as usize..];
            for i in 0..w {
                let b = &r[i * step..(i + 1) * step];
                let p = Point::new(read(b, axes[0]), read(b, axes[1]), read(b, axes[2]));
                if p.coords.iter().all(|c| c.is_finite()) {
                    points.push(p);
                }
            }
        }
        Ok(PointCloud { points, normals: None, labels: None })
    }
}

/// `sequence<uint8>` in CDR: a u32 count, then the bytes. cdr-encoding writes `serialize_bytes`
/// without the count (while reading it back as a sequence, count first), so the count is
/// written here, then the bytes raw; reading is the sequence path.
mod octets {
    use serde::ser::SerializeTuple;
    use serde::{Deserializer, Serialize, Serializer};

    struct Raw<'a>(&'a [u8]);

    impl Serialize for Raw<'_> {
        fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            s.serialize_bytes(self.0)
        }
    }

    pub(super) fn serialize<S: Serializer>(data: &[u8], s: S) -> Result<S::Ok, S::Error> {
        let count = u32::try_from(data.len()).map_err(|_| serde::ser::Error::custom("more than 4 GiB of data"))?;
        let mut t = s.serialize_tuple(2)?;
        t.serialize_element(&count)?;
        t.serialize_element(&Raw(data))?;
        t.end()
    }

    pub(super) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<u8>, D::Error> {
        serde_bytes::deserialize(d)
    }
}

/// trajectory_msgs/JointTrajectoryPoint.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct JointTrajectoryPoint {
    /// Positions, one per joint.
    pub positions: Vec<f64>,
    /// Velocities, one per joint or none.
    pub velocities: Vec<f64>,
    /// Accelerations, one per joint or none.
    pub accelerations: Vec<f64>,
    /// Efforts, one per joint or none.
    pub effort: Vec<f64>,
    /// When this point is to be reached, from the trajectory's start.
    pub time_from_start: Duration,
}

/// trajectory_msgs/JointTrajectory.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct JointTrajectory {
    /// Stamp (zero: start now) and frame.
    pub header: Header,
    /// The joints the points give, in their order.
    pub joint_names: Vec<String>,
    /// The points, strictly increasing in time.
    pub points: Vec<JointTrajectoryPoint>,
}

impl JointTrajectory {
    /// One point: move the named joints to `positions`, arriving `seconds` from now.
    pub fn to(joints: &[&str], positions: &[f64], seconds: f64) -> JointTrajectory {
        JointTrajectory {
            header: Header::default(),
            joint_names: joints.iter().map(|j| j.to_string()).collect(),
            points: vec![JointTrajectoryPoint {
                positions: positions.to_vec(),
                time_from_start: Time::from_secs(seconds),
                ..Default::default()
            }],
        }
    }

    /// Checks the structure: unique names, every point's arrays of the right length, times
    /// strictly increasing. (Limits, rates and finiteness are the driver's safety check.)
    pub fn validate(&self) -> Result<(), WireError> {
        let bad = |reason: String| Err(WireError::Invalid { what: "JointTrajectory", reason });
        let n = self.joint_names.len();
        for (i, a) in self.joint_names.iter().enumerate() {
            if self.joint_names[..i].contains(a) {
                return bad(format!("joint {a} named twice"));
            }
        }
        if self.points.is_empty() {
            return bad("no points".into());
        }
        let mut last: Option<Time> = None;
        for (k, p) in self.points.iter().enumerate() {
            if p.positions.len() != n {
                return bad(format!("point {k} has {} positions for {n} joints", p.positions.len()));
            }
            for (field, v) in
                [("velocities", &p.velocities), ("accelerations", &p.accelerations), ("effort", &p.effort)]
            {
                if !v.is_empty() && v.len() != n {
                    return bad(format!("point {k} has {} {field} for {n} joints", v.len()));
                }
            }
            if p.time_from_start.nanosec >= 1_000_000_000 {
                return bad(format!("point {k}: nanosec {} ≥ 10⁹", p.time_from_start.nanosec));
            }
            if last.is_some_and(|t| p.time_from_start <= t) {
                return bad(format!("point {k} is not later than point {}", k - 1));
            }
            last = Some(p.time_from_start);
        }
        Ok(())
    }
}

/// rosgraph_msgs/Clock.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Clock {
    /// The time.
    pub clock: Time,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::{decode, encode};

    #[test]
    fn times_round_trip() {
        for s in [0.0, 1.5, 12345.000000001, -2.25] {
            assert!((Time::from_secs(s).as_secs() - s).abs() < 1e-9, "{s}");
        }
        assert_eq!(Time::from_secs(f64::NAN), Time::default());
    }

    #[test]
    fn clouds_round_trip_and_bad_layouts_are_errors() {
        let pts = vec![Point::new(1.0, -2.0, 0.5), Point::new(0.25, 0.0, 3.0)];
        let msg = PointCloud2::from_points(Header::new(3.5, "arm_lidar"), &pts);
        let back: PointCloud2 = decode(&encode(&msg)).unwrap();
        assert_eq!(back, msg);
        assert_eq!(back.to_cloud().unwrap().points, pts);
        let mut short = msg.clone();
        short.data.pop();
        assert!(short.to_cloud().is_err());
        let mut wide = msg.clone();
        wide.fields[2].offset = 10;
        assert!(wide.to_cloud().is_err());
        let mut huge = msg;
        huge.width = u32::MAX;
        huge.height = u32::MAX;
        assert!(huge.to_cloud().is_err());
    }

    #[test]
    fn poses_round_trip_and_reject_non_unit_quaternions() {
        let t =
            Pose::from_parts(nalgebra::Translation3::new(1.0, 2.0, 3.0), Rotation::from_euler_angles(0.1, 0.2, 0.3));
        let r = RosPose::from(&t).to_pose().unwrap();
        assert!(
            (r.translation.vector - t.translation.vector).norm() < 1e-12 && r.rotation.angle_to(&t.rotation) < 1e-12
        );
        let mut bad = RosPose::from(&t);
        bad.orientation.w = 2.0;
        assert!(bad.to_pose().is_err());
    }

    #[test]
    fn trajectories_are_checked() {
        let point = |t: f64, q: Vec<f64>| JointTrajectoryPoint {
            positions: q,
            time_from_start: Time::from_secs(t),
            ..Default::default()
        };
        let mut tr = JointTrajectory {
            header: Header::default(),
            joint_names: vec!["turn".into(), "boom".into()],
            points: vec![point(0.5, vec![0.0, 0.1]), point(1.0, vec![0.1, 0.2])],
        };
        assert!(tr.validate().is_ok());
        tr.points[1].time_from_start = Time::from_secs(0.5);
        assert!(tr.validate().is_err());
        tr.points[1] = point(1.0, vec![0.1]);
        assert!(tr.validate().is_err());
        let js = JointState { name: vec!["a".into()], position: vec![], ..Default::default() };
        assert!(js.validate().is_err());
    }
}
