//! Typed blackboard values and port types.
//!
//! Scalars, strings and lists are built in; any other Rust type is stored as [`Value::Any`]
//! under a name registered with the [`crate::Registry`]. Cloning a value never allocates:
//! strings, lists and custom values are reference counted.

use std::any::Any;
use std::fmt;
use std::sync::Arc;

/// A blackboard value.
#[derive(Clone)]
pub enum Value {
    /// true / false.
    Bool(bool),
    /// A signed integer.
    Int(i64),
    /// A float.
    Float(f64),
    /// A string.
    Str(Arc<str>),
    /// A list of values.
    List(Arc<[Value]>),
    /// A value of a registered Rust type, with its type name.
    Any(&'static str, Arc<dyn Any + Send + Sync>),
}

impl fmt::Debug for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Value::Bool(v) => write!(f, "{v}"),
            Value::Int(v) => write!(f, "{v}"),
            Value::Float(v) => write!(f, "{v:?}"),
            Value::Str(v) => write!(f, "{v:?}"),
            Value::List(v) => f.debug_list().entries(v.iter()).finish(),
            Value::Any(t, _) => write!(f, "<{t}>"),
        }
    }
}

impl PartialEq for Value {
    fn eq(&self, other: &Self) -> bool {
        match (self, other) {
            (Value::Bool(a), Value::Bool(b)) => a == b,
            (Value::Int(a), Value::Int(b)) => a == b,
            (Value::Float(a), Value::Float(b)) => a == b,
            (Value::Int(a), Value::Float(b)) | (Value::Float(b), Value::Int(a)) => (*a as f64) == *b,
            (Value::Str(a), Value::Str(b)) => a == b,
            (Value::List(a), Value::List(b)) => a == b,
            (Value::Any(_, a), Value::Any(_, b)) => Arc::ptr_eq(a, b),
            _ => false,
        }
    }
}

impl Value {
    /// The value's type.
    pub fn type_of(&self) -> PortType {
        match self {
            Value::Bool(_) => PortType::Bool,
            Value::Int(_) => PortType::Int,
            Value::Float(_) => PortType::Float,
            Value::Str(_) => PortType::String,
            Value::List(_) => PortType::List,
            Value::Any(t, _) => PortType::Named(t),
        }
    }

    /// A string value.
    pub fn str(s: &str) -> Value {
        Value::Str(Arc::from(s))
    }

    /// A value of a Rust type registered as `type_name` (see `Registry::register_type`).
    pub fn any<T: Any + Send + Sync>(type_name: &'static str, v: T) -> Value {
        Value::Any(type_name, Arc::new(v))
    }

    /// The Rust value inside a [`Value::Any`], if it is a `T`.
    pub fn downcast_ref<T: Any>(&self) -> Option<&T> {
        match self {
            Value::Any(_, a) => a.downcast_ref::<T>(),
            _ => None,
        }
    }
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Value::Str(s) => f.write_str(s),
            other => write!(f, "{other:?}"),
        }
    }
}

/// The declared type of a port or tree input.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PortType {
    /// Anything.
    Any,
    /// true / false.
    Bool,
    /// Integer.
    Int,
    /// Float (integers convert).
    Float,
    /// String.
    String,
    /// List of anything.
    List,
    /// A script (a string checked and compiled when the tree loads).
    Script,
    /// A registered Rust type.
    Named(&'static str),
}

impl PortType {
    /// The name used in YAML and the schema.
    pub fn name(self) -> &'static str {
        match self {
            PortType::Any => "any",
            PortType::Bool => "bool",
            PortType::Int => "int",
            PortType::Float => "float",
            PortType::String => "string",
            PortType::List => "list",
            PortType::Script => "script",
            PortType::Named(n) => n,
        }
    }

    /// Converts `v` to this type where a person would expect it (int → float), or says why not.
    pub fn convert(self, v: Value) -> Result<Value, String> {
        match (self, v) {
            (PortType::Any, v) => Ok(v),
            (PortType::Float, Value::Int(i)) => Ok(Value::Float(i as f64)),
            (PortType::Script, v @ Value::Str(_)) => Ok(v),
            (t, v) if v.type_of() == t => Ok(v),
            (t, v) => Err(format!("expected {}, found {} `{v:?}`", t.name(), v.type_of().name())),
        }
    }
}

/// Conversion from a blackboard value to a Rust type, for typed port reads.
pub trait FromValue: Sized {
    /// The port type this Rust type reads as.
    const TYPE: PortType;
    /// Extracts the value, or `None` when it is of another type.
    fn from_value(v: &Value) -> Option<Self>;
}

/// Conversion from a Rust type to a blackboard value, for typed port writes.
pub trait IntoValue {
    /// Makes the value.
    fn into_value(self) -> Value;
}

macro_rules! scalar {
    ($t:ty, $pt:expr, $pat:pat => $e:expr, $make:expr) => {
        impl FromValue for $t {
            const TYPE: PortType = $pt;
            fn from_value(v: &Value) -> Option<Self> {
                match v {
                    $pat => Some($e),
                    _ => None,
                }
            }
        }
        impl IntoValue for $t {
            fn into_value(self) -> Value {
                $make(self)
            }
        }
    };
}

scalar!(bool, PortType::Bool, Value::Bool(b) => *b, Value::Bool);
scalar!(i64, PortType::Int, Value::Int(i) => *i, Value::Int);
scalar!(Arc<str>, PortType::String, Value::Str(s) => s.clone(), Value::Str);
scalar!(Arc<[Value]>, PortType::List, Value::List(l) => l.clone(), Value::List);

impl FromValue for f64 {
    const TYPE: PortType = PortType::Float;
    fn from_value(v: &Value) -> Option<Self> {
        match v {
            Value::Float(f) => Some(*f),
            Value::Int(i) => Some(*i as f64),
            _ => None,
        }
    }
}

impl IntoValue for f64 {
    fn into_value(self) -> Value {
        Value::Float(self)
    }
}

impl FromValue for Value {
    const TYPE: PortType = PortType::Any;
    fn from_value(v: &Value) -> Option<Self> {
        Some(v.clone())
    }
}

impl IntoValue for Value {
    fn into_value(self) -> Value {
        self
    }
}

impl IntoValue for &str {
    fn into_value(self) -> Value {
        Value::str(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, PartialEq)]
    struct Grasp {
        cost: f64,
    }

    #[test]
    fn registered_types_round_trip_and_type_checks_hold() {
        let v = Value::any("Grasp", Grasp { cost: 0.5 });
        assert_eq!(v.type_of(), PortType::Named("Grasp"));
        assert_eq!(v.downcast_ref::<Grasp>(), Some(&Grasp { cost: 0.5 }));
        assert!(v.downcast_ref::<String>().is_none());
        assert_eq!(PortType::Named("Grasp").convert(v.clone()).map(|x| x.type_of()), Ok(PortType::Named("Grasp")));
        assert!(PortType::Int.convert(v).is_err());
        assert_eq!(PortType::Float.convert(Value::Int(2)), Ok(Value::Float(2.0)));
        assert!(PortType::Bool.convert(Value::str("yes")).is_err());
    }
}
