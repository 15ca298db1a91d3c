//! Scan accumulation: clouds captured at several sensor poses merged into one map in the
//! world frame, with the machine's own points removed (its link collision boxes, and the
//! gripper's palm and jaws, at the joint state of each capture) and duplicates merged by
//! voxel. The same filter removes the gripper from in-hand scans ([`crate::perception`]'s
//! `in_hand`).

use super::PerceptionError;
use super::cloud::voxel_downsample;
use cairn_drivers::cloud::{PointCloud, SourceLabel};
use cairn_drivers::geometry::{Point, Pose, Vector, pose_xyz_rpy};
use cairn_drivers::machine::{JointState, Kinematics, MachineDescription};

/// One capture: a cloud in the sensor frame, where the sensor was, and the machine's state.
#[derive(Debug, Clone)]
pub struct Capture {
    /// Points in the sensor frame.
    pub cloud: PointCloud,
    /// The sensor pose at capture, `T_world_sensor`.
    pub t_world_sensor: Pose,
    /// Joint positions at capture.
    pub joints: JointState,
    /// Jaw angle at capture, rad (outward positive).
    pub jaw_angle: f64,
    /// Label for the capture's points in the map.
    pub label: SourceLabel,
}

/// A box in some frame: `T_frame_box` and half extents.
#[derive(Debug, Clone, Copy)]
struct Box3 {
    t_frame_box: Pose,
    half: Vector,
}

impl Box3 {
    fn contains(&self, t_world_frame: &Pose, p: &Point) -> bool {
        let local = (t_world_frame * self.t_frame_box).inverse_transform_point(p);
        (0..3).all(|i| local[i].abs() <= self.half[i])
    }
}

/// The machine's shape for removing its own points.
#[derive(Debug, Clone)]
pub struct SelfFilter {
    /// (link index, box) for every link collision box.
    links: Vec<(usize, Box3)>,
    /// Gripper link index, palm box, jaw box (in the jaw frame), and the jaw geometry source.
    gripper: (usize, Box3, Box3),
    description: MachineDescription,
}

impl SelfFilter {
    /// The filter of a machine, every box grown by `margin` on each side (m).
    pub fn new(desc: &MachineDescription, margin: f64) -> Result<SelfFilter, PerceptionError> {
        let grow = |size: [f64; 3]| Vector::new(size[0], size[1], size[2]) / 2.0 + Vector::repeat(margin.max(0.0));
        let mut links = Vec::new();
        for (i, l) in desc.links.iter().enumerate() {
            for b in &l.collision {
                links.push((i, Box3 { t_frame_box: pose_xyz_rpy(b.center, [0.0; 3]), half: grow(b.size.value) }));
            }
        }
        let g = &desc.gripper;
        let gi = desc
            .links
            .iter()
            .position(|l| l.name.value == g.link.value)
            .ok_or_else(|| PerceptionError::Invalid(format!("no gripper link `{}`", g.link.value)))?;
        let palm = Box3 { t_frame_box: pose_xyz_rpy(g.palm.center, [0.0; 3]), half: grow(g.palm.size.value) };
        let jaw = Box3 {
            t_frame_box: pose_xyz_rpy([g.jaw.length / 2.0, 0.0, 0.0], [0.0; 3]),
            half: grow([g.jaw.length, g.jaw.thickness, g.jaw.width]),
        };
        Ok(SelfFilter { links, gripper: (gi, palm, jaw), description: desc.clone() })
    }

    /// For each world point, whether it lies outside the machine at state `q`.
    pub fn keep(
        &self,
        fk: &Kinematics,
        q: &JointState,
        jaw_angle: f64,
        points: &[Point],
    ) -> Result<Vec<bool>, PerceptionError> {
        let poses = fk.link_poses(q).map_err(|e| PerceptionError::Invalid(e.to_string()))?;
        let (gi, palm, jaw) = &self.gripper;
        let t_world_gripper = poses[*gi];
        let jaws = self.description.gripper.jaw_poses(jaw_angle);
        Ok(points
            .iter()
            .map(|p| {
                let on_link = self.links.iter().any(|(i, b)| b.contains(&poses[*i], p));
                let on_gripper = palm.contains(&t_world_gripper, p)
                    || jaws.iter().any(|t_gripper_jaw| jaw.contains(&(t_world_gripper * t_gripper_jaw), p));
                !(on_link || on_gripper)
            })
            .collect())
    }

    /// `cloud` (world frame) without the gripper's points, the gripper at `t_world_gripper`.
    pub fn without_gripper(&self, cloud: &PointCloud, t_world_gripper: &Pose, jaw_angle: f64) -> PointCloud {
        let (_, palm, jaw) = &self.gripper;
        let jaws = self.description.gripper.jaw_poses(jaw_angle);
        cloud.filtered(|_, p| {
            !(palm.contains(t_world_gripper, p) || jaws.iter().any(|t| jaw.contains(&(t_world_gripper * t), p)))
        })
    }
}

/// Merges captures into one world-frame map: each moved by its sensor pose, the machine's own
/// points removed, labelled by capture, then voxel-deduplicated (`voxel` m; 0 keeps every point).
pub fn accumulate(
    captures: &[Capture],
    fk: &Kinematics,
    filter: &SelfFilter,
    voxel: f64,
) -> Result<PointCloud, PerceptionError> {
    let mut map = PointCloud { points: Vec::new(), normals: None, labels: Some(Vec::new()) };
    for c in captures {
        c.cloud.validate().map_err(|e| PerceptionError::Invalid(format!("capture: {e}")))?;
        let world: Vec<Point> = c.cloud.points.iter().map(|p| c.t_world_sensor * p).collect();
        let keep = filter.keep(fk, &c.joints, c.jaw_angle, &world)?;
        let kept: Vec<Point> = world.into_iter().zip(&keep).filter(|(_, k)| **k).map(|(p, _)| p).collect();
        map.extend(&PointCloud::labelled(kept, c.label));
    }
    if voxel > 0.0 { voxel_downsample(&map, voxel) } else { Ok(map) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_machine_is_cut_out_and_the_rest_kept() {
        let desc = MachineDescription::heap().unwrap();
        let fk = desc.kinematics().unwrap();
        let q = JointState(vec![0.0, -0.5, 1.2, 0.5, 1.0, 0.0, 0.0]);
        let poses = fk.link_poses(&q).unwrap();
        let boom = desc.links.iter().position(|l| l.name.value == "boom").unwrap();
        let on_boom = poses[boom] * Point::new(1.3, 0.0, -0.05);
        let tcp = fk.tcp_pose(&q).unwrap();
        let gripper = desc.links.iter().position(|l| l.name.value == "gripper").unwrap();
        let on_palm = poses[gripper] * Point::new(0.25, 0.0, 0.174);
        let far = Point::new(6.0, -4.0, 0.3);
        let filter = SelfFilter::new(&desc, 0.05).unwrap();
        let keep = filter.keep(&fk, &q, 0.5, &[on_boom, on_palm, far, tcp.translation.vector.into()]).unwrap();
        assert_eq!(&keep[..3], &[false, false, true]);
        // Two captures from one sensor pose overlap: voxels merge them, labels say where from.
        let cloud = PointCloud::labelled(vec![Point::new(5.0, 0.0, 0.0), Point::new(5.0, 0.3, 0.0)], SourceLabel(0));
        let caps: Vec<Capture> = (0..2)
            .map(|k| Capture {
                cloud: cloud.clone(),
                t_world_sensor: Pose::identity(),
                joints: q.clone(),
                jaw_angle: 0.5,
                label: SourceLabel(k),
            })
            .collect();
        let map = accumulate(&caps, &fk, &filter, 0.0).unwrap();
        assert_eq!(map.len(), 4);
        assert_eq!(map.labels.as_ref().unwrap()[3], SourceLabel(1));
        assert_eq!(accumulate(&caps, &fk, &filter, 0.05).unwrap().len(), 2);
    }
}
