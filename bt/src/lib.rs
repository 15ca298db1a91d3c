//! # cairn-bt: the behaviour-tree engine
//!
//! Trees in YAML, the node set of BehaviorTree.CPP 4 tick for tick, exact load errors
//! (file, line, column, node path, all at once), async actions, and a tick that allocates
//! nothing. It knows nothing of excavators: skills register their leaves in a [`Registry`].
//!
//! ```
//! use cairn_bt::{Registry, TreeFile, WallClock, Status};
//! use std::sync::Arc;
//!
//! let yaml = r#"
//! trees:
//!   Main:
//!     root:
//!       Sequence:
//!         - TestCondition: {results: [success]}
//!         - RetryUntilSuccessful:
//!             num_attempts: 3
//!             child: {TestAction: {results: [failure, success]}}
//! "#;
//! let reg = Registry::new();
//! let file = TreeFile::parse(yaml, "example.yaml", &reg).unwrap();
//! let mut tree = file.build(&reg, None, Arc::new(WallClock::default())).unwrap();
//! let mut status = tree.tick_once().unwrap();
//! while status == Status::Running {
//!     status = tree.tick_once().unwrap();
//! }
//! assert_eq!(status, Status::Success);
//! ```
//!
//! Layout: [`tree`] is the engine; `control/` and `decorator/` hold one file per built-in
//! node type; [`action`] the built-in leaves and the worker and future adapters; [`load`]
//! the YAML loader and validator; [`runner`] ticks a tree on wake-ups or at a period of its
//! [`Clock`]; [`trace`] writes the JSON-lines transition log.

pub mod action;
pub mod blackboard;
pub mod clock;
mod control;
mod decorator;
pub mod load;
pub mod node;
pub mod port;
pub mod registry;
pub mod runner;
pub mod schema;
pub mod script;
pub mod status;
pub mod trace;
pub mod tree;
pub mod value;
pub mod wake;
pub mod yaml;

pub use blackboard::{Blackboard, Entry};
pub use clock::{Clock, ManualClock, WallClock};
pub use load::{Diagnostic, LoadError, Substitutions, TreeFile};
pub use node::{Ctx, Leaf, NodeError, NodeResult, StatefulAction, SyncAction};
pub use port::{Input, Output, PortDir, PortSpec};
pub use registry::{Build, Category, NodeTypeInfo, Registry, Resources};
pub use status::Status;
pub use tree::{NodeInfo, Observer, RuntimeError, Transition, Tree};
pub use value::{FromValue, IntoValue, PortType, Value};
pub use wake::WakeSignal;
