//! The scripting language of Script, ScriptCondition, Precondition and the condition
//! attributes (`skip_if`, `while`, `on_success`, ...), after BehaviorTree.CPP 4's:
//!
//! - values: numbers (`3`, `2.5`), strings (`'text'` or `"text"`), `true`, `false`;
//! - blackboard keys by name (`target`), and enum names registered with the [`crate::Registry`];
//! - arithmetic `+ - * / %`, comparison `== != < <= > >=`, logic `&& || !`, string
//!   concatenation `..`, the conditional `c ? a : b`;
//! - `key := value` creates (or overwrites) a key; `key = value` assigns one that must already
//!   hold a value (an error otherwise, as in BT.CPP); statements are separated by `;`.
//!
//! Scripts are parsed when the tree is loaded (errors point at the line and column in the
//! YAML file) and their names resolved to blackboard slots when it is built.

mod eval;
mod parse;

pub(crate) use eval::loose_eq;
pub use eval::{Compiled, Resolver};
pub use parse::{Expr, ParseError, parse};
