//! A YAML document as a tree of values that remember their line and column, read with
//! serde-saphyr (panic-free, budgets against alias bombs and deep nesting). The tree loader
//! walks it, so every error can point at the exact spot.

use serde::de::{self, Deserialize, Deserializer, MapAccess, SeqAccess, Visitor};
use serde_saphyr::Spanned;
use std::fmt;

/// A positioned YAML value.
#[derive(Debug, Clone)]
pub struct Node {
    /// The value.
    pub value: Yaml,
    /// 1-based line.
    pub line: u64,
    /// 1-based column.
    pub column: u64,
}

/// A positioned mapping key.
#[derive(Debug, Clone)]
pub struct Key {
    /// The key text.
    pub text: String,
    /// 1-based line.
    pub line: u64,
    /// 1-based column.
    pub column: u64,
}

/// A YAML value.
#[derive(Debug, Clone)]
pub enum Yaml {
    /// `~`, `null` or nothing.
    Null,
    /// true / false.
    Bool(bool),
    /// An integer that fits i64.
    Int(i64),
    /// A float.
    Float(f64),
    /// A string.
    Str(String),
    /// A sequence.
    Seq(Vec<Node>),
    /// A mapping, in file order.
    Map(Vec<(Key, Node)>),
}

impl Yaml {
    /// A short name of the kind, for messages.
    pub fn kind(&self) -> &'static str {
        match self {
            Yaml::Null => "null",
            Yaml::Bool(_) => "a boolean",
            Yaml::Int(_) => "an integer",
            Yaml::Float(_) => "a float",
            Yaml::Str(_) => "a string",
            Yaml::Seq(_) => "a list",
            Yaml::Map(_) => "a mapping",
        }
    }
}

struct YamlVisitor;

impl<'de> Visitor<'de> for YamlVisitor {
    type Value = Yaml;
    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a YAML value")
    }
    fn visit_bool<E>(self, v: bool) -> Result<Yaml, E> {
        Ok(Yaml::Bool(v))
    }
    fn visit_i64<E>(self, v: i64) -> Result<Yaml, E> {
        Ok(Yaml::Int(v))
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Yaml, E> {
        i64::try_from(v).map(Yaml::Int).map_err(|_| E::custom(format!("integer {v} is too large")))
    }
    fn visit_i128<E: de::Error>(self, v: i128) -> Result<Yaml, E> {
        i64::try_from(v).map(Yaml::Int).map_err(|_| E::custom(format!("integer {v} is too large")))
    }
    fn visit_u128<E: de::Error>(self, v: u128) -> Result<Yaml, E> {
        i64::try_from(v).map(Yaml::Int).map_err(|_| E::custom(format!("integer {v} is too large")))
    }
    fn visit_f64<E>(self, v: f64) -> Result<Yaml, E> {
        Ok(Yaml::Float(v))
    }
    fn visit_str<E>(self, v: &str) -> Result<Yaml, E> {
        Ok(Yaml::Str(v.to_owned()))
    }
    fn visit_string<E>(self, v: String) -> Result<Yaml, E> {
        Ok(Yaml::Str(v))
    }
    fn visit_unit<E>(self) -> Result<Yaml, E> {
        Ok(Yaml::Null)
    }
    fn visit_none<E>(self) -> Result<Yaml, E> {
        Ok(Yaml::Null)
    }
    fn visit_some<D: Deserializer<'de>>(self, d: D) -> Result<Yaml, D::Error> {
        d.deserialize_any(YamlVisitor)
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut a: A) -> Result<Yaml, A::Error> {
        let mut v = Vec::new();
        while let Some(x) = a.next_element::<Spanned<Yaml>>()? {
            v.push(node(x));
        }
        Ok(Yaml::Seq(v))
    }
    fn visit_map<A: MapAccess<'de>>(self, mut a: A) -> Result<Yaml, A::Error> {
        let mut v = Vec::new();
        while let Some(k) = a.next_key::<Spanned<KeyText>>()? {
            let val = a.next_value::<Spanned<Yaml>>()?;
            v.push((Key { text: k.value.0, line: k.referenced.line(), column: k.referenced.column() }, node(val)));
        }
        Ok(Yaml::Map(v))
    }
}

fn node(s: Spanned<Yaml>) -> Node {
    Node { value: s.value, line: s.referenced.line(), column: s.referenced.column() }
}

/// A mapping key read as text whatever its YAML type (`1:` and `true:` are keys too).
struct KeyText(String);

impl<'de> Deserialize<'de> for KeyText {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let y = d.deserialize_any(YamlVisitor)?;
        Ok(KeyText(match y {
            Yaml::Str(s) => s,
            Yaml::Int(i) => i.to_string(),
            Yaml::Float(f) => f.to_string(),
            Yaml::Bool(b) => b.to_string(),
            Yaml::Null => "null".into(),
            Yaml::Seq(_) | Yaml::Map(_) => {
                return Err(de::Error::custom("a mapping key must be a scalar"));
            }
        }))
    }
}

impl<'de> Deserialize<'de> for Yaml {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Yaml, D::Error> {
        d.deserialize_any(YamlVisitor)
    }
}

/// Most nesting a tree file may have (a node costs about three levels).
pub const MAX_DEPTH: usize = 400;
/// Most YAML nodes in one file.
pub const MAX_NODES: usize = 1_000_000;

/// A parse failure: message, line, column (0 when unknown).
#[derive(Debug, Clone)]
pub struct ParseError {
    /// What is wrong.
    pub message: String,
    /// 1-based line.
    pub line: u64,
    /// 1-based column.
    pub column: u64,
}

/// Parses YAML text into a positioned tree.
pub fn parse(text: &str) -> Result<Node, ParseError> {
    let mut options = serde_saphyr::Options::default();
    let mut budget = serde_saphyr::Budget::default();
    budget.max_depth = MAX_DEPTH;
    budget.max_nodes = MAX_NODES;
    options.budget = Some(budget);
    // YAML 1.2 booleans only: `n`, `no`, `on`, `y` stay strings (no "Norway problem").
    options.strict_booleans = true;
    options.with_snippet = false; // we render our own messages; skip snippet bookkeeping
    match serde_saphyr::from_str_with_options::<Spanned<Yaml>>(text, options) {
        Ok(s) => Ok(node(s)),
        Err(e) => {
            let (line, column) = e.location().map_or((0, 0), |l| (l.line(), l.column()));
            let mut message = e.without_snippet().to_string();
            if let Some(i) = message.rfind(" at line ") {
                message.truncate(i);
            }
            Err(ParseError { message, line, column })
        }
    }
}
