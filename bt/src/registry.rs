//! The registry of node types: each with a static manifest (category, ports, description)
//! and, for leaves, a factory that receives the node's port bindings and the shared
//! resources (a machine client, a planner) when the tree is built. Validation needs only the
//! manifests, so a tree can be checked with no machine present.

use crate::node::Leaf;
use crate::port::{Binding, Input, Output, PortDir, PortSpec};
use crate::value::{FromValue, IntoValue};
use std::any::{Any, TypeId};
use std::collections::HashMap;
use std::sync::Arc;

/// What kind of node a type is; it fixes how many children it takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Category {
    /// A leaf that acts.
    Action,
    /// A leaf that checks.
    Condition,
    /// One or more children.
    Control,
    /// Exactly one child.
    Decorator,
}

impl Category {
    /// Lowercase name.
    pub fn as_str(self) -> &'static str {
        match self {
            Category::Action => "action",
            Category::Condition => "condition",
            Category::Control => "control",
            Category::Decorator => "decorator",
        }
    }
}

/// A node type's manifest.
#[derive(Debug, Clone)]
pub struct NodeTypeInfo {
    /// The name written in YAML.
    pub name: &'static str,
    /// Other accepted names (e.g. `Retry` for `RetryUntilSuccessful`).
    pub aliases: &'static [&'static str],
    /// Category.
    pub category: Category,
    /// Ports.
    pub ports: Vec<PortSpec>,
    /// One line for people and the editor schema.
    pub description: &'static str,
    /// Allowed number of children, when not the category's (controls: 1..; decorators: 1).
    pub child_range: Option<(usize, usize)>,
}

impl NodeTypeInfo {
    /// A manifest.
    pub fn new(name: &'static str, category: Category, description: &'static str) -> Self {
        NodeTypeInfo { name, aliases: &[], category, ports: Vec::new(), description, child_range: None }
    }
    /// With a port.
    pub fn port(mut self, p: PortSpec) -> Self {
        self.ports.push(p);
        self
    }
    /// With a number of children other than the category's.
    pub fn children(mut self, min: usize, max: usize) -> Self {
        self.child_range = Some((min, max));
        self
    }
    /// With aliases.
    pub fn aliases(mut self, a: &'static [&'static str]) -> Self {
        self.aliases = a;
        self
    }
    /// The port named `name`.
    pub fn find_port(&self, name: &str) -> Option<&PortSpec> {
        self.ports.iter().find(|p| p.name == name)
    }
}

/// Shared resources handed to factories, by type.
#[derive(Default, Clone)]
pub struct Resources {
    map: HashMap<TypeId, Arc<dyn Any + Send + Sync>>,
}

impl Resources {
    /// Adds (or replaces) a resource.
    pub fn insert<R: Any + Send + Sync>(&mut self, r: Arc<R>) {
        self.map.insert(TypeId::of::<R>(), r);
    }
    /// The resource of type `R`.
    pub fn get<R: Any + Send + Sync>(&self) -> Option<Arc<R>> {
        self.map.get(&TypeId::of::<R>()).and_then(|a| a.clone().downcast::<R>().ok())
    }
}

/// What a factory sees: the node's port bindings and the resources.
pub struct Build<'a> {
    pub(crate) ports: &'a [(&'a PortSpec, Binding)],
    pub(crate) resources: &'a Resources,
}

impl<'a> Build<'a> {
    fn binding(&self, name: &str) -> Result<&(&'a PortSpec, Binding), String> {
        self.ports
            .iter()
            .find(|(p, _)| p.name == name)
            .ok_or_else(|| format!("node has no port `{name}` in its manifest"))
    }

    /// A typed handle on input port `name`.
    pub fn input<T: FromValue + Clone>(&self, name: &str) -> Result<Input<T>, String> {
        let (spec, b) = self.binding(name)?;
        Ok(Input::new(spec.name, b.clone()))
    }

    /// A typed handle on output port `name`.
    pub fn output<T: IntoValue>(&self, name: &str) -> Result<Output<T>, String> {
        let (_, b) = self.binding(name)?;
        Ok(Output::new(b))
    }

    /// The raw binding of a port.
    pub fn raw(&self, name: &str) -> Result<&Binding, String> {
        Ok(&self.binding(name)?.1)
    }

    /// The compiled script of a script port.
    pub fn script(&self, name: &str) -> Result<std::sync::Arc<crate::script::Compiled>, String> {
        match self.raw(name)? {
            Binding::Script(c) => Ok(c.clone()),
            _ => Err(format!("port `{name}` is not a script")),
        }
    }

    /// A shared resource, or an error naming it.
    pub fn resource<R: Any + Send + Sync>(&self) -> Result<Arc<R>, String> {
        self.resources.get::<R>().ok_or_else(|| format!("resource {} is not available", std::any::type_name::<R>()))
    }
}

type LeafFactory = Box<dyn Fn(&Build<'_>) -> Result<Leaf, String> + Send + Sync>;

pub(crate) enum Maker {
    Builtin(crate::tree::Builtin),
    Leaf(LeafFactory),
}

/// Node types by name.
pub struct Registry {
    types: Vec<(NodeTypeInfo, Maker)>,
    value_types: Vec<&'static str>,
    enums: HashMap<String, i64>,
    index: HashMap<&'static str, usize>,
    /// Resources handed to factories.
    pub resources: Resources,
}

impl Default for Registry {
    fn default() -> Self {
        Self::new()
    }
}

impl Registry {
    /// A registry with every built-in node type and the test nodes.
    pub fn new() -> Self {
        let mut r = Registry {
            types: Vec::new(),
            value_types: Vec::new(),
            enums: HashMap::new(),
            index: HashMap::new(),
            resources: Resources::default(),
        };
        crate::tree::register_builtins(&mut r);
        crate::action::register(&mut r);
        r
    }

    pub(crate) fn add(&mut self, info: NodeTypeInfo, maker: Maker) {
        let i = self.types.len();
        self.index.insert(info.name, i);
        for a in info.aliases {
            self.index.insert(a, i);
        }
        if let Some(old) = self.types.iter().position(|(t, _)| t.name == info.name) {
            self.types[old] = (info, maker);
            self.index.insert(self.types[old].0.name, old);
        } else {
            self.types.push((info, maker));
        }
    }

    /// Registers a leaf type. `factory` builds one node from its bindings; it runs when a
    /// tree is built, never when it is only validated.
    pub fn register(
        &mut self,
        info: NodeTypeInfo,
        factory: impl Fn(&Build<'_>) -> Result<Leaf, String> + Send + Sync + 'static,
    ) {
        self.add(info, Maker::Leaf(Box::new(factory)));
    }

    /// Registers an enum: scripts and Switch read each label as its integer value.
    pub fn register_enum(&mut self, labels: &[(&str, i64)]) {
        for (l, v) in labels {
            self.enums.insert((*l).to_owned(), *v);
        }
    }

    /// The value of enum label `name`.
    pub fn enum_value(&self, name: &str) -> Option<i64> {
        self.enums.get(name).copied()
    }

    /// Registers a Rust type by name, so that tree ports can be declared with it and values
    /// of it stored as [`crate::Value::Any`].
    pub fn register_type(&mut self, name: &'static str) {
        if !self.value_types.contains(&name) {
            self.value_types.push(name);
        }
    }

    /// The port type named `name` (`bool`, `int`, `float`, `string`, `list`, `any` or a
    /// registered type).
    pub fn port_type(&self, name: &str) -> Option<crate::value::PortType> {
        use crate::value::PortType as P;
        Some(match name {
            "any" => P::Any,
            "bool" => P::Bool,
            "int" => P::Int,
            "float" => P::Float,
            "string" => P::String,
            "list" => P::List,
            "script" => P::Script,
            other => P::Named(self.value_types.iter().find(|t| **t == other)?),
        })
    }

    /// The manifest of `name` (or an alias).
    pub fn info(&self, name: &str) -> Option<&NodeTypeInfo> {
        self.index.get(name).map(|&i| &self.types[i].0)
    }

    /// One lookup for all a build needs: the manifest, the maker, and the name to display
    /// (the alias when one was written).
    pub(crate) fn lookup(&self, name: &str) -> Option<(&NodeTypeInfo, &Maker, &'static str)> {
        let &i = self.index.get(name)?;
        let (info, maker) = &self.types[i];
        let shown = info.aliases.iter().find(|a| **a == name).copied().unwrap_or(info.name);
        Some((info, maker, shown))
    }

    /// Every manifest, in registration order.
    pub fn types(&self) -> impl Iterator<Item = &NodeTypeInfo> {
        self.types.iter().map(|(t, _)| t)
    }

    /// The registered name closest to `name`, for "did you mean".
    pub fn suggest(&self, name: &str) -> Option<&'static str> {
        closest(name, self.index.keys().copied())
    }
}

/// The candidate closest to `word` when it is close enough to be a likely typo.
pub fn closest<'a>(word: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let lower = word.to_ascii_lowercase();
    candidates
        .into_iter()
        .map(|c| (strsim::damerau_levenshtein(&lower, &c.to_ascii_lowercase()), c))
        .filter(|(d, c)| *d <= (c.len().max(3) / 3).max(2))
        .min()
        .map(|(_, c)| c)
}

/// ` (did you mean `x`?)`, for appending to an error message.
pub fn did_you_mean(suggestion: &str) -> String {
    format!(" (did you mean `{suggestion}`?)")
}

/// Convenience for manifests: an input port spec.
pub fn input<T: FromValue>(name: &'static str, description: &'static str) -> PortSpec {
    PortSpec::input::<T>(name, description)
}

/// Convenience for manifests: an output port spec.
pub fn output<T: FromValue>(name: &'static str, description: &'static str) -> PortSpec {
    PortSpec { dir: PortDir::Out, ..PortSpec::output::<T>(name, description) }
}

/// Convenience for manifests: a port of any type and direction.
pub fn port(name: &'static str, dir: PortDir, ty: crate::value::PortType, description: &'static str) -> PortSpec {
    PortSpec::typed(name, dir, ty, description)
}
