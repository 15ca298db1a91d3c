//! The simulator's physical world (rapier, z-up): flat ground, the stones as dynamic bodies
//! (colliders from [`crate::physics`], the helper the planners use too), the arm's link boxes
//! as kinematic bodies following the joint state, the palm kinematic, and two jaws as dynamic
//! bodies driven by motors, so that a grasp holds or slips by physics: friction, clamp force,
//! mass and contact geometry.
//!
//! The jaws are parallel plates sliding along the gripper's y axis (prismatic joints), placed
//! where the real jaws' tips are at the same aperture: HEAP's jaws turn about pivots, but turned
//! open they form a wedge, and in rapier a 1 t stone gripped across its centre of mass at 25 kN
//! slid 15–29 cm down such jaws in a lift (tried: revolute jaws, friction 0.6–2.0, a mirrored or
//! a locked second jaw, a smooth lift). Parallel plates are what the rapier prototype in
//! DESIGN.md measured holding. Jaw drive, as that prototype settled it: jaw 0 carries the clamp,
//! a velocity motor closing it with its force limited to the clamp force; jaw 1 is servoed
//! stiffly to the mirror of jaw 0, so that the pair cannot drift sideways together (two
//! independent force-limited jaws let a held stone walk out).

use crate::format::scenario::{Physics, Terrain};
use crate::geometry::Pose;
use crate::geometry::convert::{from_glam_pose, to_glam_point, to_glam_pose, to_glam_vector};
use crate::machine::{GripperDesc, JointState, Kinematics, MachineDescription};
use crate::physics;
use crate::stone::{Stone, StoneId};
use rapier3d::prelude::*;

const MACHINE: Group = Group::GROUP_1;
const JAWS: Group = Group::GROUP_2;
const STONES: Group = Group::GROUP_3;
const GROUND: Group = Group::GROUP_4;

/// The physics step, s: 240 Hz; with 64 solver iterations while a stone is held, 1 t stones
/// clamped at 25 kN across the centre of mass creep 0.6–3.5 mm in a 10 s lift. Measured on
/// the way: 100 Hz steps 220 mm; 240 Hz 68 mm; with friction in the bias pass and warm-started
/// joints 7.9 mm (8 iterations); then at μ 0.6 without contact recycling 10.9 mm (8), 5.9 mm
/// (16), 3.1–6.8 mm (32), 0.5–4.9 mm (48).
pub const PHYSICS_DT: f64 = 1.0 / 240.0;

/// What a scenario says of the world besides its stones: the ground and the physics.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Surroundings {
    /// The ground.
    pub terrain: Terrain,
    /// Gravity, friction (stone on stone and ground), restitution, solver iterations (while
    /// nothing is held; a held stone gets 64). The step is the driver's `dt`.
    pub physics: Physics,
}

/// Fastest a stone moves, m/s, and spins, rad/s (see [`SimWorld::step`]).
const MAX_STONE_SPEED: f32 = 8.0;
const MAX_STONE_SPIN: f32 = 8.0;

/// A part of the simulated machine (for [`SimWorld::machine_contacts`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Part {
    /// The link with this index in [`Kinematics::link_names`].
    Link(usize),
    /// The gripper's palm.
    Palm,
    /// Jaw 0 (at +y, the clamping one) or jaw 1.
    Jaw(usize),
}

/// Friction of the jaws on stone (as stone on stone).
pub const JAW_FRICTION: f32 = 0.6;

/// How fast the jaws close, m/s of each plate.
const CLOSING_SPEED: f32 = 0.4;

/// The jaw servos' stiffness and damping (per unit mass: rapier's acceleration-based motors).
const SERVO: (f32, f32) = (2.0e4, 2.0e3);

/// Each jaw plate's mass, kg.
const JAW_MASS: f32 = 150.0;

/// The jaws' command.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum JawDrive {
    /// Move to this jaw angle (rad) and hold it.
    Angle(f64),
    /// Close with at most this clamp force (N).
    Clamp(f64),
}

/// One stone in the world.
#[derive(serde::Serialize, serde::Deserialize)]
struct Body {
    id: StoneId,
    handle: RigidBodyHandle,
    collider: ColliderHandle,
    mass: f64,
}

/// The physical world of the simulator (serialisable: a snapshot holds it whole).
#[derive(serde::Serialize, serde::Deserialize)]
pub struct SimWorld {
    /// The rapier world (public for tests and the evaluation key).
    pub physics: PhysicsWorld,
    gripper: GripperDesc,
    palm: RigidBodyHandle,
    jaws: [(RigidBodyHandle, ColliderHandle, ImpulseJointHandle); 2],
    links: Vec<(usize, RigidBodyHandle)>,
    stones: Vec<Body>,
    drive: JawDrive,
    /// Where jaw 0's plate is driven to now while held at an angle (its centre's y in the
    /// gripper, m): ramped towards the angle asked at the jaws' speed, as a gripper's valve
    /// moves them, not stepped there.
    #[serde(default)]
    ramp: f32,
    dt: f64,
    /// Solver iterations while nothing is held, and while a stone is in the jaws.
    iterations: (usize, usize),
    /// Angular damping of a stone resting on the ground or on stones, 1/s.
    rolling_damping: f32,
}

impl SimWorld {
    /// A world with the scenario's ground and physics, `stones` at their poses, and the
    /// machine at `q` with jaw angle `jaw`; `dt` is the step (s).
    pub fn new(
        machine: &MachineDescription,
        kin: &Kinematics,
        around: &Surroundings,
        stones: &[(Stone, Pose)],
        q: &JointState,
        jaw: f64,
        dt: f64,
    ) -> Result<SimWorld, String> {
        let poses = kin.link_poses(q).map_err(|e| e.to_string())?;
        let gi = kin.link_names().iter().position(|n| *n == machine.gripper.link.value).ok_or("no gripper link")?;
        let links: Vec<(usize, Pose)> = (0..poses.len()).map(|i| (i, poses[i])).collect();
        Self::build(machine, around, kin.link_names(), &links, &poses[gi], stones, jaw, dt)
    }

    /// A world with only the gripper, its palm at `t_world_gripper` (for calibrating grasps
    /// without an arm in the way).
    pub fn gripper_only(
        machine: &MachineDescription,
        t_world_gripper: &Pose,
        stones: &[(Stone, Pose)],
        jaw: f64,
        dt: f64,
    ) -> Result<SimWorld, String> {
        Self::build(machine, &Surroundings::default(), &[], &[], t_world_gripper, stones, jaw, dt)
    }

    #[allow(clippy::too_many_arguments)] // the world's parts, each once
    fn build(
        machine: &MachineDescription,
        around: &Surroundings,
        link_names: &[String],
        link_poses: &[(usize, Pose)],
        t_world_gripper: &Pose,
        stones: &[(Stone, Pose)],
        jaw: f64,
        dt: f64,
    ) -> Result<SimWorld, String> {
        let p = &around.physics;
        let base_iterations = (p.solver_iterations as usize).clamp(1, 64);
        let mut w = physics::world(dt, base_iterations);
        w.gravity = Vector::new(0.0, 0.0, -p.gravity as f32);
        // Friction in the bias pass too, and warm-started joints: without them a clamped stone
        // creeps down the jaws under its weight (5 mm/s for 1 t at 25 kN).
        w.integration_parameters.friction_in_bias_pass = true;
        w.integration_parameters.warmstart_joints = true;
        w.integration_parameters.contact_recycling = false;
        let (gb, gc) = physics::ground(&around.terrain)?;
        let gc = gc.friction(p.friction as f32);
        let g = w.insert_body(gb);
        w.insert_collider(
            gc.collision_groups(InteractionGroups::new(GROUND, STONES | JAWS, Default::default())),
            Some(g),
        );
        // The arm's link boxes, kinematic.
        let mut links = Vec::new();
        for (i, pose) in link_poses {
            let Some(l) = machine.links.iter().find(|l| l.name.value == link_names[*i]) else { continue };
            if l.collision.is_empty() {
                continue;
            }
            let b = w.insert_body(RigidBodyBuilder::kinematic_position_based().pose(to_glam_pose(pose)));
            for bx in &l.collision {
                let [x, y, z] = bx.size.value.map(|s| s as f32 / 2.0);
                let c = ColliderBuilder::cuboid(x, y, z)
                    .translation(to_glam_point(&crate::geometry::Point::from(bx.center)))
                    .collision_groups(InteractionGroups::new(MACHINE, STONES, Default::default()));
                w.insert_collider(c, Some(b));
            }
            links.push((*i, b));
        }
        // The palm, kinematic, in the gripper frame.
        let g_desc = machine.gripper.clone();
        let t_world_gripper = *t_world_gripper;
        let palm = w.insert_body(RigidBodyBuilder::kinematic_position_based().pose(to_glam_pose(&t_world_gripper)));
        let [px, py, pz] = g_desc.palm.size.value.map(|s| s as f32 / 2.0);
        w.insert_collider(
            ColliderBuilder::cuboid(px, py, pz)
                .translation(to_glam_point(&crate::geometry::Point::from(g_desc.palm.center)))
                .friction(physics::STONE_FRICTION)
                .collision_groups(InteractionGroups::new(MACHINE, STONES, Default::default())),
            Some(palm),
        );
        // The jaws: dynamic plates on prismatic joints along the gripper's y.
        let j = &g_desc.jaw;
        let anchor = Vector::new(g_desc.pivot_x as f32, 0.0, g_desc.tcp.xyz[2] as f32);
        let half_open = (g_desc.aperture_at(jaw) / 2.0 + j.thickness / 2.0) as f32;
        let max_half = (g_desc.max_aperture.value / 2.0 + j.thickness / 2.0) as f32;
        let mut jaws = Vec::new();
        for k in 0..2 {
            let side = if k == 0 { 1.0f32 } else { -1.0 };
            let at = Pose::from_parts(
                nalgebra::Translation3::new(g_desc.pivot_x, f64::from(side * half_open), g_desc.tcp.xyz[2]),
                Default::default(),
            );
            let body =
                w.insert_body(RigidBodyBuilder::dynamic().pose(to_glam_pose(&(t_world_gripper * at))).can_sleep(false));
            let c = w.insert_collider(
                ColliderBuilder::cuboid(j.length as f32 / 2.0, j.thickness as f32 / 2.0, j.width as f32 / 2.0)
                    .translation(Vector::new(j.length as f32 / 2.0, 0.0, 0.0))
                    .mass(JAW_MASS)
                    .friction(JAW_FRICTION)
                    .friction_combine_rule(CoefficientCombineRule::Max)
                    .collision_groups(InteractionGroups::new(JAWS, STONES | JAWS | GROUND, Default::default())),
                Some(body),
            );
            // Jaw 0 sits at +y, jaw 1 at −y; the joint position is the plate centre's y.
            let t = j.thickness as f32 / 2.0;
            let limits = if k == 0 { [t, max_half] } else { [-max_half, -t] };
            // Anchored at the plate's centre of mass: the servo's stiffness is per unit of the
            // joint's effective mass, which at an anchor off the centre of mass takes in the
            // plate's turning too (a third of its mass at the pivot: the servo gave 45 mm at
            // 60 kN, where 3 MN/m gives 20).
            let joint = PrismaticJointBuilder::new(Vector::Y)
                .local_anchor1(anchor + Vector::new(j.length as f32 / 2.0, 0.0, 0.0))
                .local_anchor2(Vector::new(j.length as f32 / 2.0, 0.0, 0.0))
                .limits(limits)
                .build();
            let jh = w.insert_impulse_joint(palm, body, joint);
            jaws.push((body, c, jh));
        }
        let jaws = [jaws[0], jaws[1]];
        let mut bodies = Vec::new();
        for (s, t) in stones {
            let h = w.insert_body(RigidBodyBuilder::dynamic().pose(to_glam_pose(t)));
            let c = w.insert_collider(
                physics::stone_collider(s)
                    .friction(p.friction as f32)
                    .restitution(p.restitution as f32)
                    .collision_groups(InteractionGroups::new(
                        STONES,
                        STONES | GROUND | JAWS | MACHINE,
                        Default::default(),
                    )),
                Some(h),
            );
            bodies.push(Body { id: s.id().clone(), handle: h, collider: c, mass: s.mass() });
        }
        let mut world = SimWorld {
            physics: w,
            gripper: g_desc,
            palm,
            jaws,
            links,
            stones: bodies,
            drive: JawDrive::Angle(jaw),
            ramp: half_open,
            dt,
            iterations: (base_iterations, 64),
            rolling_damping: p.rolling_damping.max(0.0) as f32,
        };
        world.drive_jaws(JawDrive::Angle(jaw));
        // One step builds the broad phase, so that ray casts work at once. (Detecting collisions
        // alone leaves rapier's islands unset and its next step asserts.)
        world.step();
        Ok(world)
    }

    /// Moves the arm's kinematic bodies to the link poses of `q` over the next step.
    pub fn set_arm(&mut self, kin: &Kinematics, q: &JointState) -> Result<(), String> {
        let poses = kin.link_poses(q).map_err(|e| e.to_string())?;
        for (i, b) in &self.links {
            self.physics.bodies[*b].set_next_kinematic_position(to_glam_pose(&poses[*i]));
        }
        let gi = kin.link_names().iter().position(|n| *n == self.gripper.link.value).ok_or("no gripper link")?;
        self.physics.bodies[self.palm].set_next_kinematic_position(to_glam_pose(&poses[gi]));
        Ok(())
    }

    /// Moves the palm (and so the jaws) to `t_world_gripper` over the next step.
    pub fn set_gripper_pose(&mut self, t_world_gripper: &Pose) {
        self.physics.bodies[self.palm].set_next_kinematic_position(to_glam_pose(t_world_gripper));
    }

    /// Sets the jaws' command.
    pub fn drive_jaws(&mut self, drive: JawDrive) {
        self.drive = drive;
        // Held at an angle, jaw 0 moves from where it is at the jaws' speed (see `step`).
        self.ramp = self.jaw_offset(0) as f32;
        let big = (self.gripper.clamp_force.max * 4.0) as f32;
        let joints = &mut self.physics.impulse_joints;
        if let Some(j) = joints.get_mut(self.jaws[0].2, true) {
            match drive {
                JawDrive::Clamp(f) => {
                    j.data.set_motor_velocity(JointAxis::LinX, -CLOSING_SPEED, 1.0e4);
                    j.data.set_motor_max_force(JointAxis::LinX, f as f32);
                }
                JawDrive::Angle(_) => {
                    j.data.set_motor_max_force(JointAxis::LinX, big);
                }
            }
        }
        if let Some(j) = joints.get_mut(self.jaws[1].2, true) {
            j.data.set_motor_max_force(JointAxis::LinX, big);
        }
    }

    /// Jaw `k`'s plate centre along the gripper's y (m).
    fn jaw_offset(&self, k: usize) -> f64 {
        let b = &self.physics.bodies;
        let t_gripper_jaw =
            from_glam_pose(b[self.palm].position()).inverse() * from_glam_pose(b[self.jaws[k].0].position());
        t_gripper_jaw.translation.vector.y
    }

    /// The jaw angle of the real (turning) jaws at the simulated aperture (rad).
    pub fn jaw_angle(&self) -> f64 {
        let [lo, _] = self.gripper.jaw_angle_limits.value;
        self.gripper.angle_for_aperture(self.aperture()).unwrap_or(lo)
    }

    /// Where the jaws' centre lies along the gripper's y, m: 0 when they sit symmetric about
    /// the gripper, as a real gripper's linked jaws do.
    pub fn jaws_centre(&self) -> f64 {
        (self.jaw_offset(0) + self.jaw_offset(1)) / 2.0
    }

    /// Aperture between the jaws' inner faces, m.
    pub fn aperture(&self) -> f64 {
        (self.jaw_offset(0) - self.jaw_offset(1) - self.gripper.jaw.thickness).max(0.0)
    }

    /// Advances one step.
    pub fn step(&mut self) {
        // Held at an angle, jaw 0's servo follows a target moving towards the angle asked at
        // the jaws' speed, with that speed fed forward. Stepped to the angle at once, the
        // servo flung the plate open at metres a second.
        let mut ramp_speed = 0.0;
        if let JawDrive::Angle(a) = self.drive {
            let (g, t) = (&self.gripper, self.gripper.jaw.thickness);
            let goal = (g.aperture_at(a).clamp(0.0, g.max_aperture.value) / 2.0 + t / 2.0) as f32;
            let most = CLOSING_SPEED * self.dt as f32;
            let next = self.ramp + (goal - self.ramp).clamp(-most, most);
            ramp_speed = (next - self.ramp) / self.dt as f32;
            self.ramp = next;
            if let Some(j) = self.physics.impulse_joints.get_mut(self.jaws[0].2, true) {
                j.data.set_motor(JointAxis::LinX, next, ramp_speed, SERVO.0, SERVO.1);
            }
        }
        // Jaw 1 follows the mirror of jaw 0, as a gripper's linked jaws move. Its target is set
        // inward by how far the force it bears deflects its servo (3 MN/m: 20 mm at 60 kN), so
        // that it sits at the mirror whatever the clamp; otherwise a stone clamped on its seat
        // is shoved along the closing axis as the clamp eases. Only while clamping, and at most
        // the clamp force: jaw 0 then bears no more. Held at an angle, jaw 0 is a stiff servo
        // too, and a jaw jammed on two stones read meganewtons, which set jaw 1 further in,
        // which jammed it harder.
        let bearing = match self.drive {
            JawDrive::Clamp(f) => self.clamp_force().min(f),
            JawDrive::Angle(_) => 0.0,
        };
        let mirror = (-self.jaw_offset(0) + bearing / f64::from(SERVO.0 * JAW_MASS)) as f32;
        // The ramp's speed is fed forward while jaw 0 follows it: a servo following the
        // position alone lagged 28 mm behind a plate opening at 0.4 m/s, so jaw 1 left a stone
        // set on its seat last, 60 ms late, and pushed it. Not while clamping: fed
        // jaw 0's speed as it closed, jaw 1 met a block with it and the clamp read 68 kN at 60
        // asked (and 9 at 5), a state rapier's contacts then held; so the jaws still close up
        // to 20 mm off-centre, and centre on what they clamp.
        let follow = match self.drive {
            JawDrive::Angle(_) if (self.jaw_offset(0) as f32 - self.ramp).abs() < 0.01 => -ramp_speed,
            _ => 0.0,
        };
        if let Some(j) = self.physics.impulse_joints.get_mut(self.jaws[1].2, true) {
            j.data.set_motor(JointAxis::LinX, mirror, follow, SERVO.0, SERVO.1);
        }
        let held = self.held();
        self.physics.integration_parameters.num_solver_iterations =
            if held.is_empty() { self.iterations.0 } else { self.iterations.1 };
        // Rolling resistance, which rapier lacks, on what a stone rolls on (else a rounded
        // boulder rocks for tens of seconds): not in the air, and not while the machine
        // touches it (the jaws closing on it, pushing or holding it, as before).
        for s in &self.stones {
            let (mut on_something, mut touched) = (false, false);
            for p in self.physics.narrow_phase.contact_pairs_with(s.collider).filter(|p| p.has_any_active_contact()) {
                let other = if p.collider1 == s.collider { p.collider2 } else { p.collider1 };
                match self.physics.colliders.get(other).map(|c| c.collision_groups().memberships) {
                    Some(g) if g & (GROUND | STONES) != Group::empty() => on_something = true,
                    Some(_) => touched = true,
                    None => {}
                }
            }
            let rolling = on_something && !touched;
            if let Some(b) = self.physics.bodies.get_mut(s.handle) {
                b.set_angular_damping(if rolling { self.rolling_damping } else { 0.0 });
            }
        }
        self.physics.step();
        // The arm and palm are kinematic (infinite force): driven into a stone trapped against
        // the ground, rapier resolves the overlap with whatever velocity it takes, and the stone
        // flew across the site (once, a kilometre). A real machine's hydraulics stall instead.
        // Stones are capped at speeds a pushed or falling boulder reaches (a 3 m fall: 7.7 m/s).
        for s in &self.stones {
            if let Some(b) = self.physics.bodies.get_mut(s.handle) {
                let (v, w) = (b.linvel(), b.angvel());
                if v.length() > MAX_STONE_SPEED {
                    b.set_linvel(v * (MAX_STONE_SPEED / v.length()), false);
                }
                if w.length() > MAX_STONE_SPIN {
                    b.set_angvel(w * (MAX_STONE_SPIN / w.length()), false);
                }
            }
        }
    }

    /// The step, s.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    fn contact_impulse(&self, a: ColliderHandle, b: ColliderHandle) -> f64 {
        self.physics
            .narrow_phase
            .contact_pair(a, b)
            .filter(|p| p.has_any_active_contact())
            .map_or(0.0, |p| p.total_impulse_magnitude() as f64)
    }

    /// What of the machine touches which stone (or the ground, `None`) now. The arm is
    /// kinematic (it pushes with any force), so a link on a stone is a planning fault; a jaw
    /// on the ground or on a stone it does not hold blocks it. The driver logs these
    /// (evaluation: no skill reads them).
    pub fn machine_contacts(&self) -> Vec<(Part, Option<usize>)> {
        let parts = self.links.iter().map(|&(l, b)| (Part::Link(l), b)).chain([
            (Part::Palm, self.palm),
            (Part::Jaw(0), self.jaws[0].0),
            (Part::Jaw(1), self.jaws[1].0),
        ]);
        let mut out = Vec::new();
        for (part, body) in parts {
            for &c in self.physics.bodies[body].colliders() {
                out.extend(self.stones_and_ground_touching(c).into_iter().map(|o| (part, o)));
            }
        }
        out.sort_unstable();
        out.dedup();
        out
    }

    /// What each stone in both jaws touches besides the jaws: `(held, other)`, `other` the
    /// other stone's index or `None` for the ground (for the driver's log).
    pub fn held_contacts(&self) -> Vec<(usize, Option<usize>)> {
        let mut out = Vec::new();
        for i in self.held() {
            out.extend(self.stones_and_ground_touching(self.stones[i].collider).into_iter().map(|o| (i, o)));
        }
        out.sort_unstable();
        out
    }

    /// What touches collider `c` now, of the stones (`Some(index)`) and the ground (`None`).
    fn stones_and_ground_touching(&self, c: ColliderHandle) -> Vec<Option<usize>> {
        let mut out = Vec::new();
        for p in self.physics.narrow_phase.contact_pairs_with(c).filter(|p| p.has_any_active_contact()) {
            let other = if p.collider1 == c { p.collider2 } else { p.collider1 };
            if let Some(k) = self.stones.iter().position(|s| s.collider == other) {
                out.push(Some(k));
            } else if self.physics.colliders.get(other).is_some_and(|o| o.collision_groups().memberships == GROUND) {
                out.push(None);
            }
        }
        out
    }

    /// How hard what belongs to the groups `from` pushes collider `c` upwards now (N): the
    /// vertical part of their contacts' impulses over the step.
    fn upward_push(&self, c: ColliderHandle, from: Group) -> f64 {
        let impulse: f64 = self
            .physics
            .narrow_phase
            .contact_pairs_with(c)
            .filter(|p| p.has_any_active_contact())
            .filter_map(|p| {
                // The pair's impulse points from its first collider to its second: it is what
                // the first pushes the second with.
                let (other, sign) = if p.collider1 == c { (p.collider2, -1.0) } else { (p.collider1, 1.0) };
                let group = self.physics.colliders.get(other)?.collision_groups().memberships;
                (group & from != Group::empty()).then(|| sign * f64::from(p.total_impulse().z))
            })
            .sum();
        impulse / self.dt
    }

    /// How many of the two jaws touch stone `i`.
    fn jaws_touching(&self, i: usize) -> usize {
        let c = self.stones[i].collider;
        self.jaws
            .iter()
            .filter(|j| self.physics.narrow_phase.contact_pair(j.1, c).is_some_and(|p| p.has_any_active_contact()))
            .count()
    }

    /// Indices of the stones touched by both jaws.
    pub fn held(&self) -> Vec<usize> {
        (0..self.stones.len()).filter(|&i| self.jaws_touching(i) == 2).collect()
    }

    /// The clamp force: the normal force of jaw 0 on what it touches (N).
    pub fn clamp_force(&self) -> f64 {
        let j0 = self.jaws[0].1;
        let mut total: f64 = self.stones.iter().map(|s| self.contact_impulse(j0, s.collider)).sum();
        total += self.contact_impulse(j0, self.jaws[1].1);
        total / self.dt
    }

    /// The vertical load on the gripper (N): of each stone the jaws touch, its weight less
    /// what the ground and other stones bear of it (their contacts' normal forces, upwards),
    /// as a boom cylinder's pressure measures it. A stone set down on a stone loses its load
    /// as one set down on the ground does, gradually as it takes its seat. (Not only stones in
    /// both jaws: one jaw's contact flickers for a step as a clamped stone shifts, and the
    /// load read 0 in mid-air, which stopped a guarded set-down 5 cm above the seat.) Less
    /// what the ground bears of the jaws: set down with the plates reaching below the stone,
    /// the plates met the ground first, the load stayed whole, and the arm pressed them in.
    pub fn load(&self) -> f64 {
        let g = -f64::from(self.physics.gravity.z);
        let stones: f64 = (0..self.stones.len())
            .filter(|&i| self.jaws_touching(i) > 0)
            .map(|i| {
                let s = &self.stones[i];
                (s.mass * g - self.upward_push(s.collider, GROUND | STONES)).max(0.0)
            })
            .sum();
        // A plate set on the ground unloads the boom as a stone set down does.
        let jaws_on_ground: f64 = self.jaws.iter().map(|j| self.upward_push(j.1, GROUND)).sum();
        (stones - jaws_on_ground).max(0.0)
    }

    /// The true pose of stone `i`.
    pub fn stone_pose(&self, i: usize) -> Pose {
        from_glam_pose(self.physics.bodies[self.stones[i].handle].position())
    }

    /// The true pose of the stone with this id.
    pub fn pose_of(&self, id: &StoneId) -> Option<Pose> {
        self.stones.iter().position(|s| s.id == *id).map(|i| self.stone_pose(i))
    }

    /// The stones' ids, in order.
    pub fn stone_ids(&self) -> Vec<StoneId> {
        self.stones.iter().map(|s| s.id.clone()).collect()
    }

    /// The palm's (gripper frame's) true pose.
    pub fn gripper_pose(&self) -> Pose {
        from_glam_pose(self.physics.bodies[self.palm].position())
    }

    /// Whether the jaws are still closing or opening.
    pub fn jaws_moving(&self) -> bool {
        let v = self.physics.bodies[self.jaws[0].0].linvel() - self.physics.bodies[self.palm].linvel();
        v.length() > 0.01
    }

    /// The current drive.
    pub fn drive(&self) -> JawDrive {
        self.drive
    }

    /// The distance along a ray (world frame) to the first surface, up to `max`.
    pub fn cast_ray(&self, origin: &crate::geometry::Point, dir: &crate::geometry::Vector, max: f64) -> Option<f64> {
        let ray = Ray::new(to_glam_point(origin), to_glam_vector(dir));
        self.physics.cast_ray(&ray, max as f32, true, QueryFilter::default()).map(|(_, d)| d as f64)
    }
}
