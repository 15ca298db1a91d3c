//! Ports: each node type declares its ports statically (name, direction, type, default,
//! description) and the loader checks every use against that manifest before anything runs.
//! A built node reads and writes through typed handles resolved at build time.

use crate::blackboard::Entry;
use crate::node::{Ctx, NodeError};
use crate::value::{FromValue, IntoValue, PortType, Value};
use std::marker::PhantomData;

/// Which way a port carries data.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PortDir {
    /// Read by the node.
    In,
    /// Written by the node.
    Out,
    /// Both.
    InOut,
}

impl PortDir {
    /// Whether the node reads it.
    pub fn reads(self) -> bool {
        matches!(self, PortDir::In | PortDir::InOut)
    }
    /// Whether the node writes it.
    pub fn writes(self) -> bool {
        matches!(self, PortDir::Out | PortDir::InOut)
    }
    /// `in`, `out` or `inout`.
    pub fn as_str(self) -> &'static str {
        match self {
            PortDir::In => "in",
            PortDir::Out => "out",
            PortDir::InOut => "inout",
        }
    }
}

/// A load-time check of a port's literal value.
pub type LiteralCheck = fn(&Value) -> Result<(), String>;

/// One port of a node type's manifest.
#[derive(Debug, Clone)]
pub struct PortSpec {
    /// The port's name, as written in YAML.
    pub name: &'static str,
    /// Direction.
    pub dir: PortDir,
    /// Type of its values.
    pub ty: PortType,
    /// Value when the port is not given; a port without a default is required.
    pub default: Option<Value>,
    /// For people and the editor schema.
    pub description: &'static str,
    /// Whether a tree must give it.
    pub required: bool,
    /// An extra load-time check of literal values (e.g. "every item is a status").
    pub check: Option<LiteralCheck>,
}

impl PortSpec {
    /// A required input of Rust type `T`.
    pub fn input<T: FromValue>(name: &'static str, description: &'static str) -> Self {
        PortSpec { name, dir: PortDir::In, ty: T::TYPE, default: None, description, required: true, check: None }
    }
    /// An output of Rust type `T` (optional: an unconnected output is not written).
    pub fn output<T: FromValue>(name: &'static str, description: &'static str) -> Self {
        PortSpec { name, dir: PortDir::Out, ty: T::TYPE, default: None, description, required: false, check: None }
    }
    /// An input or output of a given type (for registered Rust types).
    pub fn typed(name: &'static str, dir: PortDir, ty: PortType, description: &'static str) -> Self {
        PortSpec { name, dir, ty, default: None, description, required: dir.reads(), check: None }
    }
    /// The same port with a default value (so it is optional).
    pub fn with_default(mut self, v: impl IntoValue) -> Self {
        self.default = Some(v.into_value());
        self.required = false;
        self
    }
    /// The same port, required even if it is an output.
    pub fn needed(mut self) -> Self {
        self.required = true;
        self
    }
    /// The same port with a load-time check of literals.
    pub fn checked(mut self, f: LiteralCheck) -> Self {
        self.check = Some(f);
        self
    }
}

/// What a port is bound to in a built tree.
#[derive(Debug, Clone)]
pub enum Binding {
    /// A literal, converted to the port's type at load time.
    Literal(Value),
    /// A blackboard entry.
    Entry(Entry),
    /// A compiled script (ports of type script).
    Script(std::sync::Arc<crate::script::Compiled>),
    /// Not given (an optional output).
    None,
}

/// A typed input handle.
#[derive(Debug, Clone)]
pub struct Input<T> {
    pub(crate) name: &'static str,
    pub(crate) binding: Binding,
    pub(crate) cached: Option<T>,
    _t: PhantomData<T>,
}

impl<T: FromValue + Clone> Input<T> {
    pub(crate) fn new(name: &'static str, binding: Binding) -> Self {
        let cached = match &binding {
            Binding::Literal(v) => T::from_value(v),
            _ => None,
        };
        Input { name, binding, cached, _t: PhantomData }
    }

    /// The port's current value.
    pub fn get(&self, ctx: &Ctx<'_>) -> Result<T, NodeError> {
        self.read(ctx.blackboard())
    }
}

/// A typed output handle.
#[derive(Debug, Clone)]
pub struct Output<T> {
    pub(crate) entry: Option<Entry>,
    _t: PhantomData<T>,
}

impl<T: IntoValue> Output<T> {
    pub(crate) fn new(binding: &Binding) -> Self {
        let entry = match binding {
            Binding::Entry(e) => Some(*e),
            _ => None,
        };
        Output { entry, _t: PhantomData }
    }

    /// Writes the port (nothing happens when it is not connected).
    pub fn set(&self, ctx: &mut Ctx<'_>, v: T) {
        if let Some(e) = self.entry {
            ctx.blackboard_mut().set(e, v.into_value());
        }
    }

    /// Whether the port is connected to a key.
    pub fn is_connected(&self) -> bool {
        self.entry.is_some()
    }
}

impl<T: FromValue + Clone> Input<T> {
    /// Reads the port from a blackboard directly (the engine's built-ins use this).
    pub fn read(&self, bb: &crate::blackboard::Blackboard) -> Result<T, NodeError> {
        if let Some(v) = &self.cached {
            return Ok(v.clone());
        }
        match &self.binding {
            Binding::Entry(e) => {
                let v = bb.get(*e).ok_or_else(|| {
                    NodeError(format!("port `{}`: blackboard key `{}` is not set", self.name, bb.name(*e)))
                })?;
                T::from_value(v).ok_or_else(|| {
                    NodeError(format!(
                        "port `{}`: blackboard key `{}` holds {} `{v:?}`, expected {}",
                        self.name,
                        bb.name(*e),
                        v.type_of().name(),
                        T::TYPE.name()
                    ))
                })
            }
            Binding::Literal(v) => {
                Err(NodeError(format!("port `{}`: literal `{v:?}` is not {}", self.name, T::TYPE.name())))
            }
            Binding::Script(_) | Binding::None => Err(NodeError(format!("port `{}` is not given", self.name))),
        }
    }
}
