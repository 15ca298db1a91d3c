//! Forward kinematics over a [`MachineDescription`]: the world pose of every link, of the
//! tool centre point and of every sensor, for a joint state.
//!
//! The base sits at `T_world_base` = (0, 0, base_height): the world origin is on the ground
//! under the turn axis. A joint's child frame is `T_parent_child(q) = origin · motion(q)`,
//! where the motion turns about (revolute, continuous) or slides along (prismatic) the axis
//! given in the child frame, as in URDF.

use super::{JointKind, MachineDescription};
use crate::format::Checker;
use crate::geometry::{Pose, UnitVector, Vector};
use std::collections::{HashMap, HashSet};

/// Positions of the moving joints, in the order of [`Kinematics::joint_names`] (rad or m).
#[derive(Debug, Clone, PartialEq)]
pub struct JointState(pub Vec<f64>);

/// Why forward kinematics could not be computed or a state is not allowed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KinematicsError {
    /// The description's chain is malformed (the message names the joint or link).
    #[error("malformed machine description: {0}")]
    Malformed(String),
    /// A joint state has the wrong number of positions.
    #[error("joint state has {got} positions, the machine has {want} moving joints")]
    WrongLength {
        /// Positions given.
        got: usize,
        /// Moving joints.
        want: usize,
    },
    /// A joint position is NaN or infinite.
    #[error("joint `{0}` position is not finite")]
    NonFinite(String),
    /// A joint position is outside its limits.
    #[error("joint `{joint}` at {value:.4} is outside its limits [{lower}, {upper}]")]
    OutOfLimits {
        /// The joint.
        joint: String,
        /// Its position.
        value: f64,
        /// Lower limit.
        lower: f64,
        /// Upper limit.
        upper: f64,
    },
    /// No link or sensor of that name.
    #[error("no link or sensor named `{0}`")]
    Unknown(String),
}

#[derive(Debug, Clone)]
struct Joint {
    name: String,
    kind: JointKind,
    axis: UnitVector,
    parent: usize,
    child: usize,
    t_parent_child0: Pose,
    limits: Option<[f64; 2]>,
    max_rate: Option<f64>,
}

/// Forward kinematics of a validated description.
#[derive(Debug, Clone)]
pub struct Kinematics {
    links: Vec<String>,
    /// Joints in an order where every parent link is placed before its child.
    joints: Vec<Joint>,
    /// For each joint (in `joints` order), its index in the joint state, if it moves.
    state_index: Vec<Option<usize>>,
    moving: Vec<usize>,
    t_world_base: Pose,
    gripper_link: usize,
    t_gripper_tcp: Pose,
    sensors: Vec<(String, usize, Pose)>,
}

/// Records structural problems of the chain (also run when a description is loaded).
pub fn check_structure(m: &MachineDescription, c: &mut Checker<'_>) {
    let mut link_names = HashSet::new();
    for (i, l) in m.links.iter().enumerate() {
        if !link_names.insert(l.name.value.as_str()) {
            c.error(&l.name, format!("links[{i}].name"), format!("link `{}` is described twice", l.name.value));
        }
        for (k, b) in l.collision.iter().enumerate() {
            if b.size.iter().any(|s| !(*s > 0.0)) {
                c.error(&b.size, format!("links[{i}].collision[{k}].size"), "box sizes must be positive");
            }
        }
    }
    let mut joint_names = HashSet::new();
    let mut children = HashSet::new();
    for (i, j) in m.joints.iter().enumerate() {
        let f = |n: &str| format!("joints[{i}].{n}");
        if !joint_names.insert(j.name.value.as_str()) {
            c.error(&j.name, f("name"), format!("joint `{}` is described twice", j.name.value));
        }
        for (what, l) in [("parent", &j.parent), ("child", &j.child)] {
            if !link_names.contains(l.value.as_str()) {
                c.error(l, f(what), format!("no link named `{}`", l.value));
            }
        }
        if !children.insert(j.child.value.as_str()) {
            c.error(&j.child, f("child"), format!("link `{}` has two parent joints", j.child.value));
        }
        let moving = j.kind != JointKind::Fixed;
        match (&j.axis, moving) {
            (None, true) => c.error(&j.name, f("axis"), "a moving joint needs an axis"),
            (Some(a), _) if !(Vector::from(a.value).norm() > 1e-9) => c.error(a, f("axis"), "axis must not be zero"),
            _ => {}
        }
        let needs_limits = matches!(j.kind, JointKind::Revolute | JointKind::Prismatic);
        match &j.limits {
            None if needs_limits => c.error(&j.name, f("limits"), "revolute and prismatic joints need limits"),
            Some(l) if !(l.value[0] < l.value[1]) => c.error(l, f("limits"), "lower limit must be below upper"),
            _ => {}
        }
        match &j.max_rate {
            None if moving => c.error(&j.name, f("max_rate"), "a moving joint needs max_rate"),
            Some(r) if !(r.value > 0.0) => c.error(r, f("max_rate"), "max_rate must be positive"),
            _ => {}
        }
    }
    if !link_names.contains(m.gripper.link.value.as_str()) {
        c.error(&m.gripper.link, "gripper.link", format!("no link named `{}`", m.gripper.link.value));
    }
    for (i, s) in m.lidars.iter().enumerate() {
        if !link_names.contains(s.link.value.as_str()) {
            c.error(&s.link, format!("lidars[{i}].link"), format!("no link named `{}`", s.link.value));
        }
    }
    if c_is_clean(m)
        && let Err(e) = Kinematics::new(m)
    {
        c.error_at(0, 0, "joints", e.to_string());
    }
}

/// Whether the basic name checks pass, so that building the chain is meaningful.
fn c_is_clean(m: &MachineDescription) -> bool {
    let links: HashSet<&str> = m.links.iter().map(|l| l.name.value.as_str()).collect();
    m.joints.iter().all(|j| links.contains(j.parent.value.as_str()) && links.contains(j.child.value.as_str()))
}

impl Kinematics {
    /// Builds the chain. Fails on cycles, several roots, or unknown names.
    pub fn new(m: &MachineDescription) -> Result<Self, KinematicsError> {
        let links: Vec<String> = m.links.iter().map(|l| l.name.value.clone()).collect();
        let index: HashMap<&str, usize> = links.iter().enumerate().map(|(i, n)| (n.as_str(), i)).collect();
        let find = |n: &str| index.get(n).copied().ok_or_else(|| KinematicsError::Unknown(n.to_owned()));
        let mut pending: Vec<Joint> = Vec::new();
        for j in &m.joints {
            let axis = j.axis.as_ref().map_or(Vector::x(), |a| Vector::from(a.value));
            pending.push(Joint {
                name: j.name.value.clone(),
                kind: j.kind,
                axis: UnitVector::try_new(axis, 1e-12)
                    .ok_or_else(|| KinematicsError::Malformed(format!("joint `{}` has a zero axis", j.name.value)))?,
                parent: find(&j.parent.value)?,
                child: find(&j.child.value)?,
                t_parent_child0: j.origin.pose(),
                limits: j.limits.as_ref().map(|l| l.value),
                max_rate: j.max_rate.as_ref().map(|r| r.value),
            });
        }
        let has_parent: HashSet<usize> = pending.iter().map(|j| j.child).collect();
        let roots: Vec<&String> = (0..links.len()).filter(|i| !has_parent.contains(i)).map(|i| &links[i]).collect();
        if roots.len() != 1 {
            return Err(KinematicsError::Malformed(format!("the chain needs exactly one root link, found {roots:?}")));
        }
        let root = index[roots[0].as_str()];
        // Order joints parent-first.
        let mut placed = vec![false; links.len()];
        placed[root] = true;
        let mut joints = Vec::with_capacity(pending.len());
        while !pending.is_empty() {
            let before = pending.len();
            let mut rest = Vec::new();
            for j in pending {
                if placed[j.parent] {
                    placed[j.child] = true;
                    joints.push(j);
                } else {
                    rest.push(j);
                }
            }
            pending = rest;
            if pending.len() == before {
                return Err(KinematicsError::Malformed("the joints form a cycle".into()));
            }
        }
        // The state follows the description's order of moving joints.
        let moving_names: Vec<&str> =
            m.joints.iter().filter(|j| j.kind != JointKind::Fixed).map(|j| j.name.value.as_str()).collect();
        let state_index: Vec<Option<usize>> =
            joints.iter().map(|j| moving_names.iter().position(|n| *n == j.name)).collect();
        let moving: Vec<usize> =
            (0..moving_names.len()).map(|k| state_index.iter().position(|s| *s == Some(k)).unwrap_or(0)).collect();
        let sensors = m
            .lidars
            .iter()
            .map(|s| Ok((s.name.value.clone(), find(&s.link.value)?, s.origin.pose())))
            .collect::<Result<Vec<_>, KinematicsError>>()?;
        Ok(Kinematics {
            gripper_link: find(&m.gripper.link.value)?,
            t_gripper_tcp: m.gripper.tcp.pose(),
            links,
            joints,
            state_index,
            moving,
            t_world_base: Pose::translation(0.0, 0.0, m.base_height),
            sensors,
        })
    }

    /// Names of the moving joints, in joint-state order.
    pub fn joint_names(&self) -> Vec<&str> {
        self.moving.iter().map(|&j| self.joints[j].name.as_str()).collect()
    }

    /// Link names, in description order (the order of [`Kinematics::link_poses`]).
    pub fn link_names(&self) -> &[String] {
        &self.links
    }

    /// The gripper link's index in [`Kinematics::link_names`].
    pub fn gripper_link(&self) -> usize {
        self.gripper_link
    }

    /// `T_gripper_tcp`: the TCP in the gripper link's frame.
    pub fn t_gripper_tcp(&self) -> Pose {
        self.t_gripper_tcp
    }

    /// Limits of each moving joint (`None` for continuous joints), joint-state order.
    pub fn limits(&self) -> Vec<Option<[f64; 2]>> {
        self.moving.iter().map(|&j| self.joints[j].limits).collect()
    }

    /// Largest speed of each moving joint, joint-state order.
    pub fn max_rates(&self) -> Vec<f64> {
        self.moving.iter().map(|&j| self.joints[j].max_rate.unwrap_or(0.0)).collect()
    }

    /// All zeros (or each joint's nearest limit to zero): a valid state to start from.
    pub fn zero_state(&self) -> JointState {
        JointState(
            self.moving.iter().map(|&j| self.joints[j].limits.map_or(0.0, |[lo, hi]| 0.0f64.clamp(lo, hi))).collect(),
        )
    }

    /// The base in the world, `T_world_base`.
    pub fn t_world_base(&self) -> Pose {
        self.t_world_base
    }

    /// Checks length and finiteness of `q`.
    pub fn check_state(&self, q: &JointState) -> Result<(), KinematicsError> {
        if q.0.len() != self.moving.len() {
            return Err(KinematicsError::WrongLength { got: q.0.len(), want: self.moving.len() });
        }
        if let Some(k) = q.0.iter().position(|v| !v.is_finite()) {
            return Err(KinematicsError::NonFinite(self.joints[self.moving[k]].name.clone()));
        }
        Ok(())
    }

    /// Checks `q` and that every position is within its limits.
    pub fn check_limits(&self, q: &JointState) -> Result<(), KinematicsError> {
        self.check_state(q)?;
        for (k, &j) in self.moving.iter().enumerate() {
            if let Some([lo, hi]) = self.joints[j].limits {
                let v = q.0[k];
                if v < lo || v > hi {
                    return Err(KinematicsError::OutOfLimits {
                        joint: self.joints[j].name.clone(),
                        value: v,
                        lower: lo,
                        upper: hi,
                    });
                }
            }
        }
        Ok(())
    }

    /// `T_world_link` for every link, in [`Kinematics::link_names`] order. Limits are not
    /// enforced here (see [`Kinematics::check_limits`]).
    pub fn link_poses(&self, q: &JointState) -> Result<Vec<Pose>, KinematicsError> {
        self.check_state(q)?;
        let mut poses = vec![Pose::identity(); self.links.len()];
        let mut done = vec![false; self.links.len()];
        for (ji, j) in self.joints.iter().enumerate() {
            let motion = match (j.kind, self.state_index[ji]) {
                (JointKind::Fixed, _) | (_, None) => Pose::identity(),
                (JointKind::Prismatic, Some(k)) => {
                    Pose::from_parts((j.axis.into_inner() * q.0[k]).into(), Default::default())
                }
                (JointKind::Revolute | JointKind::Continuous, Some(k)) => {
                    Pose::from_parts(Default::default(), nalgebra::UnitQuaternion::from_axis_angle(&j.axis, q.0[k]))
                }
            };
            let t_world_parent = if done[j.parent] { poses[j.parent] } else { self.t_world_base };
            poses[j.child] = t_world_parent * j.t_parent_child0 * motion;
            done[j.child] = true;
        }
        for (i, d) in done.iter().enumerate() {
            if !d {
                poses[i] = self.t_world_base; // the root
            }
        }
        Ok(poses)
    }

    /// `T_world_link` of one link.
    pub fn link_pose(&self, q: &JointState, link: &str) -> Result<Pose, KinematicsError> {
        let i = self.links.iter().position(|l| l == link).ok_or_else(|| KinematicsError::Unknown(link.to_owned()))?;
        Ok(self.link_poses(q)?[i])
    }

    /// `T_world_tcp`: the gripper's tool centre point.
    pub fn tcp_pose(&self, q: &JointState) -> Result<Pose, KinematicsError> {
        Ok(self.link_poses(q)?[self.gripper_link] * self.t_gripper_tcp)
    }

    /// `T_world_sensor` of a LiDAR.
    pub fn sensor_pose(&self, q: &JointState, sensor: &str) -> Result<Pose, KinematicsError> {
        let (_, link, t_link_sensor) =
            self.sensors.iter().find(|s| s.0 == sensor).ok_or_else(|| KinematicsError::Unknown(sensor.to_owned()))?;
        Ok(self.link_poses(q)?[*link] * t_link_sensor)
    }
}
