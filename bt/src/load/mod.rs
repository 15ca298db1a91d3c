//! Loading trees: YAML files (with includes) → checked definitions → a built [`Tree`].
//!
//! Everything is validated at load, never at the first tick: unknown node types and ports
//! (with a "did you mean"), wrong numbers of children, missing required ports, literals of
//! the wrong type, undefined or recursive subtrees, duplicate tree names, and inputs nothing
//! provides. Every error names the file, line, column and the node's path, and all errors of
//! the files are reported together. The format is documented in `docs/trees.md`.

mod build;
mod check;
mod parse;
mod substitute;

use build::{Builder, Scope};
pub use substitute::Substitutions;
use substitute::repath;

use crate::blackboard::{Blackboard, Entry};
use crate::clock::Clock;
use crate::port::{Binding, PortDir, PortSpec};
use crate::registry::{Build, Maker, Registry, closest, did_you_mean};
use crate::tree::{Kind, Slot, Tree, builtin_kind, children_allowed};
use crate::value::{PortType, Value};
use crate::yaml::{self, Key, Node, Yaml};
use std::collections::{HashMap, HashSet};
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// One problem in a tree file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Diagnostic {
    /// The file.
    pub file: String,
    /// 1-based line (0: unknown).
    pub line: u64,
    /// 1-based column (0: unknown).
    pub column: u64,
    /// The tree, when the problem is inside one.
    pub tree: Option<String>,
    /// The node's path in its tree (`Sequence[0]/Retry[2]`), when at a node.
    pub node: Option<String>,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if self.line > 0 {
            write!(f, ":{}:{}", self.line, self.column)?;
        }
        match (&self.tree, &self.node) {
            (Some(t), Some(n)) => write!(f, ": {t}: {n}")?,
            (Some(t), None) => write!(f, ": {t}")?,
            _ => {}
        }
        write!(f, ": {}", self.message)
    }
}

/// Why trees could not be loaded or built: every problem found, in file order.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}", .0.iter().map(ToString::to_string).collect::<Vec<_>>().join("\n"))]
pub struct LoadError(pub Vec<Diagnostic>);

/// A port declaration of a tree (`inputs:` / `outputs:`).
#[derive(Debug, Clone)]
pub struct PortDecl {
    /// Name.
    pub name: String,
    /// Type.
    pub ty: PortType,
}

#[derive(Debug, Clone)]
enum ArgValue {
    Lit(Value),
    Ref { root: bool, key: String },
}

#[derive(Debug, Clone)]
struct Arg {
    name: String,
    line: u64,
    column: u64,
    /// Where the value starts (for positions inside scripts).
    at: (u64, u64),
    value: ArgValue,
}

/// Condition attributes any node may carry, in evaluation order (BT.CPP's `_skipIf`, `_while`, `_onSuccess`, ...).
pub const CONDITIONS: [&str; 8] =
    ["failure_if", "success_if", "skip_if", "while", "on_success", "on_failure", "on_halted", "post"];

#[derive(Debug, Clone)]
struct CondDef {
    /// Index into [`CONDITIONS`].
    kind: usize,
    code: String,
    at: (u64, u64),
}

#[derive(Debug, Clone)]
struct NodeDef {
    kind: String,
    /// A child failed to parse (its error is reported): skip the child-count check.
    broken: bool,
    line: u64,
    column: u64,
    path: String,
    args: Vec<Arg>,
    conds: Vec<CondDef>,
    children: Vec<NodeDef>,
}

/// A tree definition.
#[derive(Debug, Clone)]
pub struct TreeDef {
    /// Its name.
    pub name: String,
    file: usize,
    line: u64,
    column: u64,
    /// Declared inputs.
    pub inputs: Vec<PortDecl>,
    /// Declared outputs.
    pub outputs: Vec<PortDecl>,
    root: Option<NodeDef>,
}

/// Loaded, checked tree definitions: a file and everything it includes.
#[derive(Debug, Clone)]
pub struct TreeFile {
    files: Vec<String>,
    trees: Vec<TreeDef>,
    main: Option<String>,
}

/// Files a load may pull in through includes.
const MAX_FILES: usize = 256;

/// Largest tree file read (bytes).
pub const MAX_FILE_BYTES: usize = 16 * 1024 * 1024;

struct Loader<'r> {
    reg: &'r Registry,
    files: Vec<String>,
    texts: Vec<String>,
    trees: Vec<TreeDef>,
    main: Option<String>,
    errors: Vec<Diagnostic>,
    seen: HashSet<PathBuf>,
}

/// Reads and writes of blackboard keys in one tree, for the "input no one provides" check.
#[derive(Default)]
struct Flow {
    reads: Vec<(String, bool, u64, u64, String)>, // key, root?, line, col, node path
    local_writes: HashSet<String>,
}

impl<'r> Loader<'r> {
    fn new(reg: &'r Registry) -> Self {
        Loader {
            reg,
            files: Vec::new(),
            texts: Vec::new(),
            trees: Vec::new(),
            main: None,
            errors: Vec::new(),
            seen: HashSet::new(),
        }
    }
}

impl TreeFile {
    /// Loads a file and its includes, and checks every tree.
    pub fn load(path: &Path, reg: &Registry) -> Result<TreeFile, LoadError> {
        let mut l = Loader::new(reg);
        l.load_path(path, None);
        l.finish()
    }

    /// Loads YAML text (`name` names it in errors; includes are relative to the working directory).
    pub fn parse(text: &str, name: &str, reg: &Registry) -> Result<TreeFile, LoadError> {
        let mut l = Loader::new(reg);
        l.load_text(text, name.to_owned(), None, true);
        l.finish()
    }

    /// Tree names, in file order.
    pub fn tree_names(&self) -> impl Iterator<Item = &str> {
        self.trees.iter().map(|t| t.name.as_str())
    }

    /// The tree that runs by default: `main:`, or the only tree.
    pub fn main(&self) -> Option<&str> {
        self.main.as_deref().or_else(|| if self.trees.len() == 1 { Some(self.trees[0].name.as_str()) } else { None })
    }

    /// A tree definition by name.
    pub fn tree(&self, name: &str) -> Option<&TreeDef> {
        self.trees.iter().find(|t| t.name == name)
    }

    /// Number of nodes written in all trees (before subtrees are expanded).
    pub fn node_count(&self) -> usize {
        fn count(n: &NodeDef) -> usize {
            1 + n.children.iter().map(count).sum::<usize>()
        }
        self.trees.iter().filter_map(|t| t.root.as_ref()).map(count).sum()
    }

    /// Builds tree `name` (default: the main tree), calling the node factories.
    pub fn build(&self, reg: &Registry, name: Option<&str>, clock: Arc<dyn Clock>) -> Result<Tree, LoadError> {
        self.build_with(reg, name, clock, &Substitutions::default())
    }

    /// Builds tree `name`, replacing every node whose path matches a substitution rule.
    pub fn build_with(
        &self,
        reg: &Registry,
        name: Option<&str>,
        clock: Arc<dyn Clock>,
        subst: &Substitutions,
    ) -> Result<Tree, LoadError> {
        let name = match name.or_else(|| self.main()) {
            Some(n) => n,
            None => {
                return Err(self.top_error(format!(
                    "which tree? the file defines {} and names no `main:`",
                    self.trees.iter().map(|t| t.name.as_str()).collect::<Vec<_>>().join(", ")
                )));
            }
        };
        let Some(def) = self.tree(name) else {
            let hint = closest(name, self.tree_names()).map_or(String::new(), did_you_mean);
            return Err(self.top_error(format!("no tree named `{name}`{hint}")));
        };
        let mut b = Builder {
            file: self,
            reg,
            slots: Vec::new(),
            children: Vec::new(),
            paths: Vec::new(),
            types: Vec::new(),
            bb: Blackboard::default(),
            scopes: Vec::new(),
            errors: Vec::new(),
            subst,
            substituting: false,
        };
        b.scopes.push(Scope { keys: HashMap::new(), prefix: String::new() });
        for d in def.inputs.iter().chain(&def.outputs) {
            b.entry(0, &d.name);
        }
        if let Some(root) = &def.root {
            b.node(def, root, 0, String::new(), 0);
        }
        if !b.errors.is_empty() {
            return Err(LoadError(b.errors));
        }
        let root_scope: Vec<(String, Entry)> = b.scopes[0].keys.iter().map(|(k, e)| (k.clone(), *e)).collect();
        Ok(Tree::from_parts(b.slots, b.children, b.bb, b.paths, b.types, root_scope, clock))
    }

    fn top_error(&self, message: String) -> LoadError {
        LoadError(vec![Diagnostic {
            file: self.files.first().cloned().unwrap_or_default(),
            line: 0,
            column: 0,
            tree: None,
            node: None,
            message,
        }])
    }
}
