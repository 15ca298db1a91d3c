//! # cairn-drivers: the machine and its world
//!
//! The lowest Cairn crate with geometry. It holds the vocabulary every other part speaks:
//!
//! - [`geometry`]: frames and poses (`T_a_b` maps b-coordinates to a), f64 nalgebra types in
//!   the public API, and the one seam ([`geometry::convert`]) to the f32 glam types of
//!   parry/rapier;
//! - [`cloud`]: point clouds with optional normals and per-point source labels;
//! - [`mesh`]: triangle meshes, OBJ/PLY reading and writing, hygiene for real scans (weld,
//!   topology, repair), mass properties and surface sampling;
//! - [`stone`]: stones, procedural boulders and the catalog;
//! - [`machine`]: the machine description (HEAP by default) and forward kinematics;
//! - [`format`](mod@format): the files a user writes (catalog manifest, wall plan, scenario), versioned,
//!   with JSON Schemas and `file:line:column` errors;
//! - [`scene`]: a seeded scene generator (dump area and wall course), the shared fixture;
//! - [`wire`]: the zenoh protocol's messages (CDR, ROS 2 layouts) and keys;
//! - [`link`], [`client`]: zenoh sessions, and the commander's side of the protocol;
//! - [`serve`], [`safety`]: what every driver does on its side (ports, watchdog, checks);
//! - [`physics`], [`sim`]: the rapier world and the simulation driver;
//! - [`hardware`]: the bridge to a real machine's ROS 2 controllers.
//!
//! ```
//! use cairn_drivers::machine::MachineDescription;
//! use cairn_drivers::stone::procedural::{boulder, BoulderParams};
//!
//! let heap = MachineDescription::heap().unwrap();
//! let fk = heap.kinematics().unwrap();
//! let q = fk.zero_state();
//! let t_world_tcp = fk.tcp_pose(&q).unwrap();
//! assert!(t_world_tcp.translation.vector.x > 5.0);
//!
//! let stone = boulder("b0".parse().unwrap(), 7, &BoulderParams::default()).unwrap();
//! assert!((445.0..=2425.0).contains(&stone.mass()));
//! ```

pub mod client;
pub mod cloud;
pub mod format;
pub mod geometry;
pub mod hardware;
pub mod link;
pub mod machine;
pub mod mesh;
pub mod physics;
pub mod safety;
pub mod scene;
pub mod serve;
pub mod sim;
pub mod stone;
pub mod wire;
