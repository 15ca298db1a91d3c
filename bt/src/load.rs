//! Loading trees: YAML files (with includes) → checked definitions → a built [`Tree`].
//!
//! Everything is validated at load, never at the first tick: unknown node types and ports
//! (with a "did you mean"), wrong numbers of children, missing required ports, literals of
//! the wrong type, undefined or recursive subtrees, duplicate tree names, and inputs nothing
//! provides. Every error names the file, line, column and the node's path, and all errors of
//! the files are reported together. The format is documented in `docs/trees.md`.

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

impl Loader<'_> {
    fn err(
        &mut self,
        file: usize,
        line: u64,
        column: u64,
        tree: Option<&str>,
        node: Option<&str>,
        message: impl Into<String>,
    ) {
        self.errors.push(Diagnostic {
            file: self.files[file].clone(),
            line,
            column,
            tree: tree.map(str::to_owned),
            node: node.map(str::to_owned),
            message: message.into(),
        });
    }

    fn load_path(&mut self, path: &Path, from: Option<(usize, u64, u64)>) {
        let canon = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
        if !self.seen.insert(canon) {
            return; // included twice (or a cycle): once is enough
        }
        if self.files.len() >= MAX_FILES {
            if let Some((f, l, c)) = from {
                self.err(f, l, c, None, None, format!("more than {MAX_FILES} files included"));
            }
            return;
        }
        let too_big = std::fs::metadata(path).is_ok_and(|m| m.len() > MAX_FILE_BYTES as u64);
        let read = if too_big {
            Err(std::io::Error::other(format!("more than the {MAX_FILE_BYTES} bytes a tree file may be")))
        } else {
            std::fs::read_to_string(path)
        };
        match read {
            Ok(text) => {
                self.load_text(&text, path.display().to_string(), path.parent().map(Path::to_path_buf), from.is_none())
            }
            Err(e) => {
                self.files.push(path.display().to_string());
                self.texts.push(String::new());
                let me = self.files.len() - 1;
                match from {
                    Some((f, l, c)) => {
                        self.err(f, l, c, None, None, format!("cannot include `{}`: {e}", path.display()))
                    }
                    None => self.err(me, 0, 0, None, None, e.to_string()),
                }
            }
        }
    }

    fn load_text(&mut self, text: &str, name: String, dir: Option<PathBuf>, top: bool) {
        self.files.push(name);
        let f = self.files.len() - 1;
        if text.len() > MAX_FILE_BYTES {
            self.texts.push(String::new());
            return self.err(
                f,
                0,
                0,
                None,
                None,
                format!("the file is {} bytes, more than the {MAX_FILE_BYTES} a tree file may be", text.len()),
            );
        }
        self.texts.push(text.to_owned());
        let doc = match yaml::parse(text) {
            Ok(d) => d,
            Err(e) => return self.err(f, e.line, e.column, None, None, e.message),
        };
        let Yaml::Map(entries) = doc.value else {
            return self.err(
                f,
                doc.line,
                doc.column,
                None,
                None,
                "a tree file is a mapping with `trees:` (and optionally `main:` and `include:`)",
            );
        };
        let mut includes = Vec::new();
        for (k, v) in entries {
            match k.text.as_str() {
                "main" => match v.value {
                    Yaml::Str(s) if top => self.main = Some(s),
                    Yaml::Str(_) => {}
                    _ => self.err(f, v.line, v.column, None, None, "`main` names a tree"),
                },
                "include" => match v.value {
                    Yaml::Seq(items) => {
                        for i in items {
                            match i.value {
                                Yaml::Str(s) => includes.push((s, i.line, i.column)),
                                _ => self.err(f, i.line, i.column, None, None, "an include is a file path"),
                            }
                        }
                    }
                    Yaml::Str(s) => includes.push((s, v.line, v.column)),
                    _ => self.err(f, v.line, v.column, None, None, "`include` is a list of file paths"),
                },
                "trees" => match v.value {
                    Yaml::Map(trees) => {
                        for (name, body) in trees {
                            self.tree(f, name, body);
                        }
                    }
                    _ => self.err(f, v.line, v.column, None, None, "`trees` maps tree names to trees"),
                },
                other => {
                    let hint = closest(other, ["main", "include", "trees"]).map_or(String::new(), did_you_mean);
                    self.err(f, k.line, k.column, None, None, format!("unknown key `{other}`{hint}"));
                }
            }
        }
        for (inc, line, column) in includes {
            let p = dir.as_deref().unwrap_or(Path::new(".")).join(&inc);
            self.load_path(&p, Some((f, line, column)));
        }
    }

    fn tree(&mut self, f: usize, name: Key, body: Node) {
        if let Some(prev) = self.trees.iter().find(|t| t.name == name.text) {
            let at = format!("{}:{}:{}", self.files[prev.file], prev.line, prev.column);
            return self.err(
                f,
                name.line,
                name.column,
                Some(&name.text),
                None,
                format!("tree `{}` is already defined at {at}", name.text),
            );
        }
        let mut def = TreeDef {
            name: name.text.clone(),
            file: f,
            line: name.line,
            column: name.column,
            inputs: Vec::new(),
            outputs: Vec::new(),
            root: None,
        };
        let Yaml::Map(entries) = body.value else {
            self.err(
                f,
                body.line,
                body.column,
                Some(&def.name),
                None,
                "a tree is a mapping with `root:` (and optionally `inputs:`, `outputs:`)",
            );
            return self.trees.push(def);
        };
        for (k, v) in entries {
            match k.text.as_str() {
                "inputs" => def.inputs = self.decls(f, &def.name, v),
                "outputs" => def.outputs = self.decls(f, &def.name, v),
                "root" => def.root = self.node(f, &def.name, v, "", 0),
                other => {
                    let hint = closest(other, ["inputs", "outputs", "root"]).map_or(String::new(), did_you_mean);
                    self.err(f, k.line, k.column, Some(&def.name), None, format!("unknown key `{other}`{hint}"));
                }
            }
        }
        if def.root.is_none() {
            self.err(f, name.line, name.column, Some(&def.name), None, "the tree has no `root:`");
        }
        self.trees.push(def);
    }

    fn decls(&mut self, f: usize, tree: &str, v: Node) -> Vec<PortDecl> {
        let Yaml::Map(entries) = v.value else {
            self.err(
                f,
                v.line,
                v.column,
                Some(tree),
                None,
                "ports are declared as `name: type` (bool, int, float, string, list, any)",
            );
            return Vec::new();
        };
        let mut out: Vec<PortDecl> = Vec::new();
        for (k, t) in entries {
            let ty = match &t.value {
                Yaml::Str(s) => self.reg.port_type(s),
                Yaml::Null => Some(PortType::Any),
                _ => None,
            };
            if out.iter().any(|d| d.name == k.text) {
                self.err(f, k.line, k.column, Some(tree), None, format!("port `{}` is declared twice", k.text));
                continue;
            }
            match ty {
                Some(ty) => out.push(PortDecl { name: k.text, ty }),
                None => self.err(
                    f,
                    t.line,
                    t.column,
                    Some(tree),
                    None,
                    format!(
                        "port `{}`: unknown type (bool, int, float, string, list, any or a registered type)",
                        k.text
                    ),
                ),
            }
        }
        out
    }

    fn node(&mut self, f: usize, tree: &str, v: Node, parent: &str, index: usize) -> Option<NodeDef> {
        let (kind, kl, kc, body) = match v.value {
            Yaml::Str(s) => (s, v.line, v.column, None),
            Yaml::Map(mut m) if m.len() == 1 => {
                let (k, b) = m.remove(0);
                (k.text, k.line, k.column, Some(b))
            }
            Yaml::Map(m) => {
                let keys: Vec<&str> = m.iter().map(|(k, _)| k.text.as_str()).collect();
                self.err(f, v.line, v.column, Some(tree), Some(parent), format!(
                    "a node is a mapping with one key, its type; found {} keys ({}) — indent its ports under the type",
                    keys.len(), keys.join(", ")
                ));
                return None;
            }
            other => {
                self.err(
                    f,
                    v.line,
                    v.column,
                    Some(tree),
                    Some(parent),
                    format!("expected a node (a type name, or `Type: {{ports}}`), found {}", other.kind()),
                );
                return None;
            }
        };
        let mut name = None;
        let mut args = Vec::new();
        let mut conds = Vec::new();
        let mut child_nodes = Vec::new();
        match body.map(|b| (b.line, b.column, b.value)) {
            None | Some((_, _, Yaml::Null)) => {}
            Some((_, _, Yaml::Seq(items))) => child_nodes = items,
            Some((_, _, Yaml::Map(entries))) => {
                for (k, val) in entries {
                    match k.text.as_str() {
                        "name" => match val.value {
                            Yaml::Str(s) if !s.is_empty() && !s.contains('/') => name = Some(s),
                            _ => self.err(
                                f,
                                val.line,
                                val.column,
                                Some(tree),
                                Some(parent),
                                "`name` is a non-empty string without `/`",
                            ),
                        },
                        "children" => match val.value {
                            Yaml::Seq(items) => child_nodes.extend(items),
                            _ => self.err(
                                f,
                                val.line,
                                val.column,
                                Some(tree),
                                Some(parent),
                                "`children` is a list of nodes",
                            ),
                        },
                        "child" => child_nodes.push(val),
                        c if CONDITIONS.contains(&c) => match val.value {
                            Yaml::Str(code) => conds.push(CondDef {
                                kind: CONDITIONS.iter().position(|x| *x == c).unwrap_or(0),
                                code,
                                at: (val.line, val.column),
                            }),
                            _ => self.err(
                                f,
                                val.line,
                                val.column,
                                Some(tree),
                                Some(parent),
                                format!("`{c}` is a script"),
                            ),
                        },
                        _ => match arg_value_at(&k.text, val) {
                            Ok((value, at)) => {
                                args.push(Arg { name: k.text, line: k.line, column: k.column, at, value })
                            }
                            Err((l, c, m)) => {
                                self.err(f, l, c, Some(tree), Some(parent), format!("port `{}`: {m}", k.text))
                            }
                        },
                    }
                }
            }
            Some((l, c, other)) => {
                self.err(
                    f,
                    l,
                    c,
                    Some(tree),
                    Some(parent),
                    format!("`{kind}`: expected ports (a mapping) or children (a list), found {}", other.kind()),
                );
            }
        }
        let segment = name.clone().unwrap_or_else(|| format!("{kind}[{index}]"));
        let path = if parent.is_empty() { segment } else { format!("{parent}/{segment}") };
        let wanted = child_nodes.len();
        let children: Vec<NodeDef> =
            child_nodes.into_iter().enumerate().filter_map(|(i, c)| self.node(f, tree, c, &path, i)).collect();
        Some(NodeDef { kind, broken: children.len() != wanted, line: kl, column: kc, path, args, conds, children })
    }
}

type ArgErr = (u64, u64, String);

fn arg_value_at(port: &str, v: Node) -> Result<(ArgValue, (u64, u64)), ArgErr> {
    let at = (v.line, v.column);
    arg_value(port, v).map(|a| (a, at))
}

fn arg_value(port: &str, v: Node) -> Result<ArgValue, ArgErr> {
    match v.value {
        Yaml::Str(s) => {
            if let Some(rest) = s.strip_prefix("$$") {
                return Ok(ArgValue::Lit(Value::str(&format!("${rest}"))));
            }
            let Some(key) = s.strip_prefix('$') else {
                return Ok(ArgValue::Lit(Value::str(&s)));
            };
            let (root, key) = match key.strip_prefix('/') {
                Some(k) => (true, k),
                None => (false, key),
            };
            let key = if key.is_empty() { port } else { key };
            if !key.chars().all(|c| c.is_alphanumeric() || c == '_' || c == '-' || c == '.') {
                return Err((
                    v.line,
                    v.column,
                    format!(
                        "`{s}` is not a blackboard reference (`$key`, `$` or `$/key`; write `$$` for a literal `$`)"
                    ),
                ));
            }
            Ok(ArgValue::Ref { root, key: key.to_owned() })
        }
        Yaml::Null => Err((v.line, v.column, "has no value".into())),
        Yaml::Map(_) => Err((v.line, v.column, "a port value is a literal or `$key`, not a mapping".into())),
        other => Ok(ArgValue::Lit(literal(other, v.line, v.column)?)),
    }
}

fn literal(y: Yaml, line: u64, column: u64) -> Result<Value, ArgErr> {
    Ok(match y {
        Yaml::Bool(b) => Value::Bool(b),
        Yaml::Int(i) => Value::Int(i),
        Yaml::Float(x) => Value::Float(x),
        Yaml::Str(s) if s.starts_with('$') && !s.starts_with("$$") => {
            return Err((line, column, "references cannot appear inside lists".into()));
        }
        Yaml::Str(s) => Value::str(s.strip_prefix('$').filter(|_| s.starts_with("$$")).unwrap_or(&s)),
        Yaml::Seq(items) => {
            let v: Result<Vec<Value>, ArgErr> = items.into_iter().map(|n| literal(n.value, n.line, n.column)).collect();
            Value::List(Arc::from(v?))
        }
        Yaml::Null => return Err((line, column, "null is not a value".into())),
        Yaml::Map(_) => return Err((line, column, "a mapping is not a value".into())),
    })
}

/// Reads and writes of blackboard keys in one tree, for the "input no one provides" check.
#[derive(Default)]
struct Flow {
    reads: Vec<(String, bool, u64, u64, String)>, // key, root?, line, col, node path
    local_writes: HashSet<String>,
}

impl TreeFile {
    /// Loads a file and its includes, and checks every tree.
    pub fn load(path: &Path, reg: &Registry) -> Result<TreeFile, LoadError> {
        let mut l = Loader {
            reg,
            files: Vec::new(),
            texts: Vec::new(),
            trees: Vec::new(),
            main: None,
            errors: Vec::new(),
            seen: HashSet::new(),
        };
        l.load_path(path, None);
        l.finish()
    }

    /// Loads YAML text (`name` names it in errors; includes are relative to the working directory).
    pub fn parse(text: &str, name: &str, reg: &Registry) -> Result<TreeFile, LoadError> {
        let mut l = Loader {
            reg,
            files: Vec::new(),
            texts: Vec::new(),
            trees: Vec::new(),
            main: None,
            errors: Vec::new(),
            seen: HashSet::new(),
        };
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

impl Loader<'_> {
    /// Where byte `offset` of a script whose YAML value starts at `at` lies in the file.
    fn script_pos(&self, file: usize, at: (u64, u64), code: &str, offset: usize) -> (u64, u64) {
        let offset = offset.min(code.len());
        let text = self.texts.get(file).map_or("", String::as_str);
        let line_text = text.lines().nth(at.0.saturating_sub(1) as usize).unwrap_or("");
        let first = line_text.chars().nth(at.1.saturating_sub(1) as usize).unwrap_or(' ');
        let before = code.get(..offset).unwrap_or("");
        let newlines = before.matches('\n').count() as u64;
        let since_nl = before.rsplit('\n').next().unwrap_or("").chars().count() as u64;
        match first {
            '|' | '>' => {
                let l = at.0 + 1 + newlines;
                let indent = text.lines().nth(l as usize - 1).map_or(0, |t| t.len() - t.trim_start().len()) as u64;
                (l, indent + since_nl + 1)
            }
            '\'' | '"' if newlines == 0 => (at.0, at.1 + 1 + since_nl),
            _ if newlines == 0 => (at.0, at.1 + since_nl),
            // Block scalars are reported at their first content line; later lines share its indent.
            _ => (at.0 + newlines, at.1 + since_nl),
        }
    }

    /// Parses a script, reporting a syntax error at its place in the file, and records the
    /// keys it reads and writes.
    fn check_script(&mut self, t: &TreeDef, n: &NodeDef, at: (u64, u64), what: &str, code: &str, flow: &mut Flow) {
        match crate::script::parse(code) {
            Ok(e) => {
                let mut reads = Vec::new();
                let mut writes = Vec::new();
                e.reads(&mut reads);
                e.writes(&mut writes);
                flow.local_writes.extend(writes);
                for r in reads {
                    if self.reg.enum_value(&r).is_none() {
                        flow.reads.push((r, false, at.0, at.1, n.path.clone()));
                    }
                }
            }
            Err(e) => {
                let pos = self.script_pos(t.file, at, code, e.offset);
                self.node_err(t, n, pos, format!("{what}: {}", e.message));
            }
        }
    }

    fn node_err(&mut self, t: &TreeDef, n: &NodeDef, (line, column): (u64, u64), message: impl Into<String>) {
        self.err(t.file, line, column, Some(&t.name), Some(&n.path), message);
    }

    fn finish(mut self) -> Result<TreeFile, LoadError> {
        if let Some(m) = &self.main
            && !self.trees.iter().any(|t| &t.name == m)
        {
            let hint = closest(m, self.trees.iter().map(|t| t.name.as_str())).map_or(String::new(), did_you_mean);
            let msg = format!("`main` names no tree: `{m}`{hint}");
            self.err(0, 0, 0, None, None, msg);
        }
        let trees = std::mem::take(&mut self.trees);
        let main_name = self.main.clone().or_else(|| if trees.len() == 1 { Some(trees[0].name.clone()) } else { None });
        let mut flows: Vec<Flow> = Vec::new();
        for t in &trees {
            let mut flow = Flow::default();
            if let Some(root) = &t.root {
                self.check_node(&trees, t, root, &mut flow);
            }
            flows.push(flow);
        }
        // Recursion among subtrees.
        for t in &trees {
            if let Some(root) = &t.root {
                self.check_recursion(&trees, t, root, &mut vec![t.name.clone()]);
            }
        }
        // Inputs nothing provides.
        let mut root_provided: HashSet<String> = HashSet::new();
        for (t, fl) in trees.iter().zip(&flows) {
            if Some(&t.name) == main_name.as_ref() {
                root_provided.extend(t.inputs.iter().chain(&t.outputs).map(|d| d.name.clone()));
                root_provided.extend(fl.local_writes.iter().cloned());
            }
            root_provided.extend(fl.local_writes.iter().filter_map(|k| k.strip_prefix('/').map(str::to_owned)));
        }
        for (t, fl) in trees.iter().zip(&flows) {
            let declared: HashSet<&str> = t.inputs.iter().chain(&t.outputs).map(|d| d.name.as_str()).collect();
            for (key, root, line, column, path) in &fl.reads {
                let ok = if *root {
                    root_provided.contains(key)
                } else {
                    declared.contains(key.as_str()) || fl.local_writes.contains(key)
                };
                if !ok {
                    let msg = if *root {
                        format!("`$/{key}` is read here but no tree writes it and the main tree does not declare it")
                    } else {
                        format!(
                            "`${key}` is read here but nothing provides it: declare it in the tree's `inputs:` or write it first"
                        )
                    };
                    self.err(t.file, *line, *column, Some(&t.name), Some(path), msg);
                }
            }
        }
        self.trees = trees;
        if self.errors.is_empty() {
            Ok(TreeFile { files: self.files, trees: self.trees, main: self.main })
        } else {
            self.errors.sort_by(|a, b| (&a.file, a.line, a.column).cmp(&(&b.file, b.line, b.column)));
            self.errors.dedup();
            Err(LoadError(self.errors))
        }
    }

    fn check_node(&mut self, trees: &[TreeDef], t: &TreeDef, n: &NodeDef, flow: &mut Flow) {
        let reg = self.reg;
        let Some(info) = reg.info(&n.kind) else {
            let hint = reg.suggest(&n.kind).map_or(String::new(), did_you_mean);
            self.node_err(t, n, (n.line, n.column), format!("unknown node type `{}`{hint}", n.kind));
            for c in &n.children {
                self.check_node(trees, t, c, flow);
            }
            return;
        };
        let (lo, hi) = children_allowed(info);
        let got = n.children.len();
        if (got < lo || got > hi) && !n.broken {
            let want = match (lo, hi) {
                (0, 0) => "no children".to_owned(),
                (1, 1) => "exactly one child".to_owned(),
                _ => "at least one child".to_owned(),
            };
            self.node_err(
                t,
                n,
                (n.line, n.column),
                format!("`{}` is a {} and takes {want}, found {got}", n.kind, info.category.as_str()),
            );
        }
        for c in &n.conds {
            self.check_script(t, n, c.at, &format!("`{}`", CONDITIONS[c.kind]), &c.code, flow);
        }
        if info.name == "Switch"
            && !n.broken
            && let Some(Arg { value: ArgValue::Lit(Value::List(cases)), .. }) =
                n.args.iter().find(|a| a.name == "cases")
            && cases.len() + 1 != n.children.len()
        {
            let msg = format!(
                "{} cases need {} children (the last is the default), found {}",
                cases.len(),
                cases.len() + 1,
                n.children.len()
            );
            self.node_err(t, n, (n.line, n.column), msg);
        }
        if info.name == "SubTree" {
            self.check_subtree(trees, t, n, flow);
        } else {
            for a in &n.args {
                let Some(spec) = info.find_port(&a.name) else {
                    let hint = closest(&a.name, info.ports.iter().map(|p| p.name)).map_or(String::new(), did_you_mean);
                    let known = if info.ports.is_empty() {
                        " (it has no ports)".to_owned()
                    } else {
                        format!("; its ports: {}", info.ports.iter().map(|p| p.name).collect::<Vec<_>>().join(", "))
                    };
                    self.node_err(
                        t,
                        n,
                        (a.line, a.column),
                        format!(
                            "`{}` has no port `{}`{hint}{}",
                            n.kind,
                            a.name,
                            if hint.is_empty() { known } else { String::new() }
                        ),
                    );
                    continue;
                };
                self.check_arg(t, n, a, spec.dir, spec.ty, spec.check, flow);
            }
            for p in &info.ports {
                if p.required && !n.args.iter().any(|a| a.name == p.name) {
                    self.node_err(
                        t,
                        n,
                        (n.line, n.column),
                        format!("`{}` needs port `{}` ({}: {})", n.kind, p.name, p.ty.name(), p.description),
                    );
                }
            }
        }
        for c in &n.children {
            self.check_node(trees, t, c, flow);
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn check_arg(
        &mut self,
        t: &TreeDef,
        n: &NodeDef,
        a: &Arg,
        dir: PortDir,
        ty: PortType,
        check: Option<crate::port::LiteralCheck>,
        flow: &mut Flow,
    ) {
        match &a.value {
            ArgValue::Lit(v) => {
                if dir == PortDir::Out || dir == PortDir::InOut {
                    self.node_err(
                        t,
                        n,
                        (a.line, a.column),
                        format!("port `{}` is an output: give a blackboard key such as `${}`", a.name, a.name),
                    );
                    return;
                }
                if let (PortType::Script, Value::Str(code)) = (ty, v) {
                    let code = code.to_string();
                    self.check_script(t, n, a.at, &format!("port `{}`", a.name), &code, flow);
                    return;
                }
                match ty.convert(v.clone()) {
                    Ok(v) => {
                        if let Some(Err(m)) = check.map(|c| c(&v)) {
                            self.node_err(t, n, (a.line, a.column), format!("port `{}`: {m}", a.name));
                        }
                    }
                    Err(m) => self.node_err(t, n, (a.line, a.column), format!("port `{}`: {m}", a.name)),
                }
            }
            ArgValue::Ref { root, key } => {
                let k = if *root { format!("/{key}") } else { key.clone() };
                if dir.writes() {
                    flow.local_writes.insert(k.clone());
                }
                if dir == PortDir::In {
                    flow.reads.push((key.clone(), *root, a.line, a.column, n.path.clone()));
                }
            }
        }
    }

    fn check_subtree(&mut self, trees: &[TreeDef], t: &TreeDef, n: &NodeDef, flow: &mut Flow) {
        let f = t.file;
        let mut target = None;
        let mut autoremap = false;
        for a in &n.args {
            match (a.name.as_str(), &a.value) {
                ("tree", ArgValue::Lit(Value::Str(s))) => target = Some((s.to_string(), a.line, a.column)),
                ("tree", _) => self.node_err(t, n, (a.line, a.column), "`tree` names a tree (a literal)"),
                ("autoremap", ArgValue::Lit(Value::Bool(b))) => autoremap = *b,
                ("autoremap", _) => self.node_err(t, n, (a.line, a.column), "`autoremap` is true or false"),
                _ => {}
            }
        }
        let Some((target, tl, tc)) = target else {
            return self.node_err(t, n, (n.line, n.column), "`SubTree` needs `tree: Name`");
        };
        let Some(def) = trees.iter().find(|d| d.name == target) else {
            let hint = closest(&target, trees.iter().map(|d| d.name.as_str())).map_or(String::new(), did_you_mean);
            return self.err(f, tl, tc, Some(&t.name), Some(&n.path), format!("no tree named `{target}`{hint}"));
        };
        for a in n.args.iter().filter(|a| a.name != "tree" && a.name != "autoremap") {
            let decl = def
                .inputs
                .iter()
                .map(|d| (d, PortDir::In))
                .chain(def.outputs.iter().map(|d| (d, PortDir::Out)))
                .find(|(d, _)| d.name == a.name);
            match decl {
                Some((d, dir)) => self.check_arg(t, n, a, dir, d.ty, None, flow),
                None => {
                    let names: Vec<&str> = def.inputs.iter().chain(&def.outputs).map(|d| d.name.as_str()).collect();
                    let hint = closest(&a.name, names.iter().copied()).map_or(String::new(), did_you_mean);
                    self.node_err(
                        t,
                        n,
                        (a.line, a.column),
                        format!("tree `{target}` declares no port `{}`{hint}", a.name),
                    );
                }
            }
        }
        for d in &def.inputs {
            if n.args.iter().any(|a| a.name == d.name) {
                continue;
            }
            if autoremap && !d.name.starts_with('_') {
                flow.reads.push((d.name.clone(), false, n.line, n.column, n.path.clone()));
            } else {
                self.node_err(
                    t,
                    n,
                    (n.line, n.column),
                    format!("tree `{target}` needs input `{}`: give `{}: $key` or `autoremap: true`", d.name, d.name),
                );
            }
        }
        if autoremap {
            for d in def.outputs.iter().filter(|d| !d.name.starts_with('_')) {
                if !n.args.iter().any(|a| a.name == d.name) {
                    flow.local_writes.insert(d.name.clone());
                }
            }
        }
    }

    fn check_recursion(&mut self, trees: &[TreeDef], t: &TreeDef, n: &NodeDef, stack: &mut Vec<String>) {
        if n.kind == "SubTree" {
            let target = n.args.iter().find_map(|a| match (&*a.name, &a.value) {
                ("tree", ArgValue::Lit(Value::Str(s))) => Some(s.to_string()),
                _ => None,
            });
            if let Some(target) = target {
                if stack.contains(&target) {
                    let chain = format!("{} → {target}", stack.join(" → "));
                    if stack.len() == 1 || stack[0] == target {
                        let msg = format!("recursive subtree: {chain}");
                        self.node_err(t, n, (n.line, n.column), msg);
                    }
                    return;
                }
                if stack.len() < 64
                    && let Some(def) = trees.iter().find(|d| d.name == target)
                    && let Some(root) = &def.root
                {
                    stack.push(target);
                    self.check_recursion(trees, t, root, stack);
                    stack.pop();
                }
            }
        }
        for c in &n.children {
            self.check_recursion(trees, t, c, stack);
        }
    }
}

/// Resolves script names in one blackboard scope of the tree being built.
struct ScopeResolver<'b, 'a> {
    b: &'b mut Builder<'a>,
    scope: usize,
}

impl crate::script::Resolver for ScopeResolver<'_, '_> {
    fn key(&mut self, name: &str) -> Entry {
        self.b.entry(self.scope, name)
    }
    fn constant(&self, name: &str) -> Option<Value> {
        self.b.reg.enum_value(name).map(Value::Int)
    }
}

struct Scope {
    keys: HashMap<String, Entry>,
    prefix: String,
}

struct Builder<'a> {
    file: &'a TreeFile,
    reg: &'a Registry,
    slots: Vec<Slot>,
    children: Vec<u32>,
    paths: Vec<String>,
    types: Vec<&'static str>,
    bb: Blackboard,
    scopes: Vec<Scope>,
    errors: Vec<Diagnostic>,
    subst: &'a Substitutions,
    substituting: bool,
}

impl Builder<'_> {
    fn entry(&mut self, scope: usize, key: &str) -> Entry {
        if let Some(e) = self.scopes[scope].keys.get(key) {
            return *e;
        }
        let e = self.bb.add(format!("{}{key}", self.scopes[scope].prefix));
        self.scopes[scope].keys.insert(key.to_owned(), e);
        e
    }

    fn resolve(&mut self, scope: usize, root: bool, key: &str) -> Entry {
        self.entry(if root { 0 } else { scope }, key)
    }

    fn fail(&mut self, t: &TreeDef, n: &NodeDef, message: String) {
        self.errors.push(Diagnostic {
            file: self.file.files[t.file].clone(),
            line: n.line,
            column: n.column,
            tree: Some(t.name.clone()),
            node: Some(n.path.clone()),
            message,
        });
    }

    fn compile(&mut self, scope: usize, code: &str) -> Option<crate::script::Compiled> {
        let e = crate::script::parse(code).ok()?;
        let mut r = ScopeResolver { b: self, scope };
        Some(crate::script::Compiled::new(&e, &mut r))
    }

    fn binding(&mut self, scope: usize, spec: &PortSpec, arg: Option<&Arg>) -> Binding {
        if let (PortType::Script, Some(ArgValue::Lit(Value::Str(code)))) = (spec.ty, arg.map(|a| &a.value)) {
            return self.compile(scope, code).map_or(Binding::None, |c| Binding::Script(Arc::new(c)));
        }
        match arg.map(|a| &a.value) {
            Some(ArgValue::Lit(v)) => Binding::Literal(spec.ty.convert(v.clone()).unwrap_or_else(|_| v.clone())),
            Some(ArgValue::Ref { root, key }) => Binding::Entry(self.resolve(scope, *root, key)),
            None => spec.default.clone().map_or(Binding::None, Binding::Literal),
        }
    }

    /// Builds `n` (of tree `t`, in blackboard `scope`) and returns its slot index.
    fn node(&mut self, t: &TreeDef, n: &NodeDef, scope: usize, prefix: String, depth: usize) -> usize {
        let id = self.slots.len();
        let path = if prefix.is_empty() { n.path.clone() } else { format!("{prefix}/{}", n.path) };
        if !self.substituting {
            let subst = self.subst;
            if let Some(replacement) = subst.find(&path) {
                let r = repath(replacement, n.path.clone());
                self.substituting = true;
                let id = self.node(t, &r, scope, prefix, depth);
                self.substituting = false;
                return id;
            }
        }
        let reg = self.reg;
        let Some((info, maker, shown)) = reg.lookup(&n.kind) else {
            self.fail(t, n, format!("unknown node type `{}`", n.kind));
            return id;
        };
        let name = info.name;
        let conds = if n.conds.is_empty() {
            None
        } else {
            let mut c: [Option<crate::script::Compiled>; 8] = Default::default();
            for d in &n.conds {
                c[d.kind] = self.compile(scope, &d.code);
            }
            Some(Box::new(c))
        };
        self.slots.push(Slot {
            status: crate::status::Status::Idle,
            conds,
            kind: Kind::SubTree,
            first: 0,
            count: 0,
            ticks: 0,
            halts: 0,
        });
        self.paths.push(path.clone());
        self.types.push(shown);
        let mut ids = Vec::new();
        if name == "SubTree" {
            if depth > 64 {
                self.fail(t, n, "subtrees nest more than 64 deep".into());
                return id;
            }
            let target = n.args.iter().find_map(|a| match (&*a.name, &a.value) {
                ("tree", ArgValue::Lit(Value::Str(s))) => Some(s.to_string()),
                _ => None,
            });
            let autoremap =
                n.args.iter().any(|a| a.name == "autoremap" && matches!(a.value, ArgValue::Lit(Value::Bool(true))));
            let Some(def) = target.as_deref().and_then(|s| self.file.tree(s)) else {
                self.fail(t, n, "SubTree names no known tree".into());
                return id;
            };
            let sub = self.scopes.len();
            self.scopes.push(Scope { keys: HashMap::new(), prefix: format!("{path}/") });
            for d in def.inputs.iter().chain(&def.outputs) {
                match n.args.iter().find(|a| a.name == d.name).map(|a| &a.value) {
                    Some(ArgValue::Ref { root, key }) => {
                        let e = self.resolve(scope, *root, key);
                        self.scopes[sub].keys.insert(d.name.clone(), e);
                    }
                    Some(ArgValue::Lit(v)) => {
                        let e = self.entry(sub, &d.name);
                        self.bb.set(e, d.ty.convert(v.clone()).unwrap_or_else(|_| v.clone()));
                    }
                    None if autoremap && !d.name.starts_with('_') => {
                        let e = self.entry(scope, &d.name);
                        self.scopes[sub].keys.insert(d.name.clone(), e);
                    }
                    None => {}
                }
            }
            if let Some(root) = &def.root {
                ids.push(self.node(def, root, sub, path.clone(), depth + 1) as u32);
            }
        } else {
            let bindings: Vec<(&PortSpec, Binding)> = info
                .ports
                .iter()
                .map(|p| {
                    let arg = n.args.iter().find(|a| a.name == p.name);
                    (p, self.binding(scope, p, arg))
                })
                .collect();
            let build = Build { ports: &bindings, resources: &reg.resources };
            let kind = match maker {
                Maker::Builtin(b) => builtin_kind(*b, &build),
                Maker::Leaf(factory) => factory(&build).map(Kind::Leaf),
            };
            match kind {
                Ok(k) => self.slots[id].kind = k,
                Err(m) => self.fail(t, n, format!("cannot build `{}`: {m}", n.kind)),
            }
            for c in &n.children {
                ids.push(self.node(t, c, scope, prefix.clone(), depth) as u32);
            }
        }
        self.slots[id].first = self.children.len() as u32;
        self.slots[id].count = ids.len() as u32;
        self.children.extend(ids);
        id
    }
}

/// Rules that replace nodes by path when a tree is built — how a skill or a subtree is tested
/// alone. A pattern is a node path in which `*` matches one segment and `**` any number
/// (`**/PlanGrasp[1]`, `main/*/Retry[0]`); the first matching rule wins, and the replacement
/// keeps the replaced node's path (and its blackboard scope).
///
/// In YAML (`cairn tick --substitute FILE`), a mapping from pattern to node:
///
/// ```yaml
/// "**/PlanGrasp[0]": {TestAction: {results: [running, success]}}
/// "place/Localize": AlwaysFailure
/// ```
#[derive(Debug, Clone, Default)]
pub struct Substitutions {
    rules: Vec<(Vec<String>, NodeDef)>,
}

impl Substitutions {
    /// Adds a rule: nodes matching `pattern` become the node written in `node_yaml`.
    pub fn add(&mut self, pattern: &str, node_yaml: &str, reg: &Registry) -> Result<(), LoadError> {
        let text = format!("{pattern:?}: {node_yaml}\n");
        let more = Substitutions::parse(&text, "<substitution>", reg)?;
        self.rules.extend(more.rules);
        Ok(())
    }

    /// Parses a YAML mapping of pattern → node.
    pub fn parse(text: &str, file: &str, reg: &Registry) -> Result<Self, LoadError> {
        let mut l = Loader {
            reg,
            files: vec![file.to_owned()],
            texts: vec![text.to_owned()],
            trees: Vec::new(),
            main: None,
            errors: Vec::new(),
            seen: HashSet::new(),
        };
        let mut rules = Vec::new();
        match yaml::parse(text) {
            Err(e) => l.err(0, e.line, e.column, None, None, e.message),
            Ok(Node { value: Yaml::Map(entries), .. }) => {
                for (k, v) in entries {
                    let pattern: Vec<String> = k.text.split('/').map(str::to_owned).collect();
                    if pattern.iter().any(String::is_empty) {
                        l.err(0, k.line, k.column, None, None, format!("`{}` is not a node path pattern", k.text));
                        continue;
                    }
                    let name = format!("substitute `{}`", k.text);
                    if let Some(node) = l.node(0, &name, v, "", 0) {
                        let t = TreeDef {
                            name,
                            file: 0,
                            line: k.line,
                            column: k.column,
                            inputs: Vec::new(),
                            outputs: Vec::new(),
                            root: None,
                        };
                        l.check_node(&[], &t, &node, &mut Flow::default());
                        rules.push((pattern, node));
                    }
                }
            }
            Ok(n) => l.err(0, n.line, n.column, None, None, "substitutions are a mapping of node path pattern to node"),
        }
        if l.errors.is_empty() { Ok(Substitutions { rules }) } else { Err(LoadError(l.errors)) }
    }

    /// Reads a substitution file.
    pub fn load(path: &Path, reg: &Registry) -> Result<Self, LoadError> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            LoadError(vec![Diagnostic {
                file: path.display().to_string(),
                line: 0,
                column: 0,
                tree: None,
                node: None,
                message: e.to_string(),
            }])
        })?;
        Self::parse(&text, &path.display().to_string(), reg)
    }

    /// Number of rules.
    pub fn len(&self) -> usize {
        self.rules.len()
    }

    /// Whether there are no rules.
    pub fn is_empty(&self) -> bool {
        self.rules.is_empty()
    }

    fn find(&self, path: &str) -> Option<&NodeDef> {
        if self.rules.is_empty() {
            return None;
        }
        let segs: Vec<&str> = path.split('/').collect();
        self.rules.iter().find(|(p, _)| glob(p, &segs)).map(|(_, n)| n)
    }
}

/// Whether `segs` match `pattern` (`*` one segment, `**` any number).
fn glob(pattern: &[String], segs: &[&str]) -> bool {
    match pattern.split_first() {
        None => segs.is_empty(),
        Some((p, rest)) if p == "**" => (0..=segs.len()).any(|k| glob(rest, &segs[k..])),
        Some((p, rest)) => segs.split_first().is_some_and(|(s, more)| (p == "*" || p == s) && glob(rest, more)),
    }
}

/// A copy of `n` placed at `path` (its children follow it).
fn repath(n: &NodeDef, path: String) -> NodeDef {
    let children = n
        .children
        .iter()
        .map(|c| {
            let seg = c.path.rsplit('/').next().unwrap_or(&c.path);
            repath(c, format!("{path}/{seg}"))
        })
        .collect();
    NodeDef { path, children, ..n.clone() }
}

#[cfg(test)]
mod tests {
    use super::glob;

    #[test]
    fn globs_match_segments() {
        let p = |s: &str| s.split('/').map(str::to_owned).collect::<Vec<_>>();
        assert!(glob(&p("**/Plan"), &["a", "b", "Plan"]));
        assert!(glob(&p("**/Plan"), &["Plan"]));
        assert!(glob(&p("a/*/c"), &["a", "x", "c"]));
        assert!(!glob(&p("a/*/c"), &["a", "x", "y", "c"]));
        assert!(glob(&p("a/**"), &["a"]));
        assert!(!glob(&p("b/**"), &["a"]));
    }
}
