//! A YAML document as a tree of values that remember their line and column. It is built
//! straight from the events of serde-saphyr's parser (`granit-parser`: panic-free and
//! fuzzed), which is three times faster than going through serde for tree files, with our own
//! budgets: nesting depth, node count (aliases expanded included), one document per file.
//!
//! Scalars resolve by the YAML 1.2 core schema: `true`/`false` only (so `no`, `on`, `n` stay
//! strings), `~`/`null`/empty, decimal, `0x`, `0o` integers, floats with `.inf` and `.nan`.

use serde_saphyr::granit_parser::{Event, Parser, ScalarStyle, Span};
use std::collections::HashMap;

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

/// Most nesting a tree file may have (a node costs about three levels).
pub const MAX_DEPTH: usize = 400;
/// Most YAML nodes in one file, aliases expanded.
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

fn at(span: &Span) -> (u64, u64) {
    (span.start.line() as u64, span.start.col() as u64 + 1)
}

fn error(span: &Span, message: impl Into<String>) -> ParseError {
    let (line, column) = at(span);
    ParseError { message: message.into(), line, column }
}

/// A plain scalar by the YAML 1.2 core schema.
fn resolve_plain(s: &str) -> Yaml {
    match s {
        "" | "~" | "null" | "Null" | "NULL" => return Yaml::Null,
        "true" | "True" | "TRUE" => return Yaml::Bool(true),
        "false" | "False" | "FALSE" => return Yaml::Bool(false),
        ".inf" | ".Inf" | ".INF" | "+.inf" | "+.Inf" | "+.INF" => return Yaml::Float(f64::INFINITY),
        "-.inf" | "-.Inf" | "-.INF" => return Yaml::Float(f64::NEG_INFINITY),
        ".nan" | ".NaN" | ".NAN" => return Yaml::Float(f64::NAN),
        _ => {}
    }
    let b = s.as_bytes();
    let digits = |t: &str| !t.is_empty() && t.bytes().all(|c| c.is_ascii_digit());
    let unsigned = s.strip_prefix(['-', '+']).unwrap_or(s);
    if digits(unsigned)
        && let Ok(i) = s.parse::<i64>()
    {
        return Yaml::Int(i);
    }
    if let Some(h) = s.strip_prefix("0x")
        && !h.is_empty()
        && h.bytes().all(|c| c.is_ascii_hexdigit())
        && let Ok(i) = i64::from_str_radix(h, 16)
    {
        return Yaml::Int(i);
    }
    if let Some(o) = s.strip_prefix("0o")
        && !o.is_empty()
        && o.bytes().all(|c| (b'0'..=b'7').contains(&c))
        && let Ok(i) = i64::from_str_radix(o, 8)
    {
        return Yaml::Int(i);
    }
    let float_like = b.iter().any(u8::is_ascii_digit)
        && b.iter().all(|c| c.is_ascii_digit() || matches!(c, b'.' | b'e' | b'E' | b'-' | b'+'))
        && !s.ends_with(['e', 'E', '+', '-']);
    if float_like && let Ok(f) = s.parse::<f64>() {
        return Yaml::Float(f);
    }
    Yaml::Str(s.to_owned())
}

fn count(n: &Node) -> usize {
    match &n.value {
        Yaml::Seq(v) => 1 + v.iter().map(count).sum::<usize>(),
        Yaml::Map(m) => 1 + m.iter().map(|(_, v)| 1 + count(v)).sum::<usize>(),
        _ => 1,
    }
}

/// Checks a collection that is about to open: no tags, not too deep.
fn open(stack: &[Frame], span: &Span, tag: Option<&serde_saphyr::granit_parser::Tag>) -> Result<(), ParseError> {
    if let Some(t) = tag {
        return Err(error(span, format!("unsupported tag `{}{}` on a collection", t.handle(), t.suffix())));
    }
    if stack.len() >= MAX_DEPTH {
        return Err(error(span, format!("nesting deeper than {MAX_DEPTH} levels")));
    }
    Ok(())
}

enum Frame {
    Seq { items: Vec<Node>, line: u64, column: u64, anchor: usize },
    Map { entries: Vec<(Key, Node)>, key: Option<Key>, line: u64, column: u64, anchor: usize },
}

/// Parses YAML text (one document) into a positioned tree.
pub fn parse(text: &str) -> Result<Node, ParseError> {
    let mut parser = Parser::new_from_str(text);
    let mut stack: Vec<Frame> = Vec::new();
    let mut anchors: HashMap<usize, (Node, usize)> = HashMap::new();
    let mut nodes = 0usize;
    let mut root: Option<Node> = None;
    let mut documents = 0usize;
    while let Some(ev) = parser.next_event() {
        let (event, span) = ev.map_err(|e| {
            let m = e.marker();
            ParseError { message: e.info(), line: m.line() as u64, column: m.col() as u64 + 1 }
        })?;
        let (line, column) = at(&span);
        let finished: Option<(Node, usize)> = match event {
            Event::StreamStart { .. } | Event::StreamEnd { .. } | Event::DocumentEnd { .. } => None,
            Event::DocumentStart { .. } => {
                documents += 1;
                if documents > 1 {
                    return Err(error(&span, "a tree file holds one YAML document (found a second `---`)"));
                }
                None
            }
            Event::Scalar { value, style, anchor_id, tag, .. } => {
                let v = match (&tag, style) {
                    (Some(t), _) if t.is_yaml_core_schema() => match t.suffix() {
                        "str" => Yaml::Str(value.to_string()),
                        "int" | "float" | "bool" | "null" => match resolve_plain(&value) {
                            y @ (Yaml::Int(_) | Yaml::Float(_)) if t.suffix() == "int" || t.suffix() == "float" => y,
                            y @ Yaml::Bool(_) if t.suffix() == "bool" => y,
                            y @ Yaml::Null if t.suffix() == "null" => y,
                            _ => return Err(error(&span, format!("`{value}` is not a valid !!{}", t.suffix()))),
                        },
                        other => return Err(error(&span, format!("unsupported tag !!{other}"))),
                    },
                    (Some(t), _) => {
                        return Err(error(&span, format!("unsupported tag `{}{}`", t.handle(), t.suffix())));
                    }
                    (None, ScalarStyle::Plain { .. }) => resolve_plain(&value),
                    (None, _) => Yaml::Str(value.to_string()),
                };
                Some((Node { value: v, line, column }, anchor_id))
            }
            Event::Alias { anchor_id, .. } => {
                let Some((n, size)) = anchors.get(&anchor_id) else {
                    return Err(error(&span, "alias to an unknown anchor"));
                };
                nodes += size;
                if nodes > MAX_NODES {
                    return Err(error(&span, format!("more than {MAX_NODES} YAML nodes once aliases are expanded")));
                }
                Some((Node { value: n.value.clone(), line, column }, 0))
            }
            Event::SequenceStart { anchor_id, tag, .. } => {
                open(&stack, &span, tag.as_deref())?;
                stack.push(Frame::Seq { items: Vec::new(), line, column, anchor: anchor_id });
                None
            }
            Event::MappingStart { anchor_id, tag, .. } => {
                open(&stack, &span, tag.as_deref())?;
                stack.push(Frame::Map { entries: Vec::new(), key: None, line, column, anchor: anchor_id });
                None
            }
            Event::SequenceEnd { .. } => match stack.pop() {
                Some(Frame::Seq { items, line, column, anchor }) => {
                    Some((Node { value: Yaml::Seq(items), line, column }, anchor))
                }
                _ => return Err(error(&span, "unbalanced sequence end")),
            },
            Event::MappingEnd { .. } => match stack.pop() {
                Some(Frame::Map { entries, key: None, line, column, anchor }) => {
                    Some((Node { value: Yaml::Map(entries), line, column }, anchor))
                }
                _ => return Err(error(&span, "unbalanced mapping end")),
            },
            _ => None,
        };
        let Some((node, anchor)) = finished else { continue };
        nodes += 1;
        if nodes > MAX_NODES {
            return Err(error(&span, format!("more than {MAX_NODES} YAML nodes")));
        }
        if anchor != 0 {
            let size = count(&node);
            anchors.insert(anchor, (node.clone(), size));
        }
        match stack.last_mut() {
            None => root = Some(node),
            Some(Frame::Seq { items, .. }) => items.push(node),
            Some(Frame::Map { entries, key, .. }) => match key.take() {
                None => {
                    let text = match node.value {
                        Yaml::Str(s) => s,
                        Yaml::Int(i) => i.to_string(),
                        Yaml::Float(f) => f.to_string(),
                        Yaml::Bool(b) => b.to_string(),
                        Yaml::Null => "null".into(),
                        Yaml::Seq(_) | Yaml::Map(_) => {
                            return Err(ParseError {
                                message: "a mapping key must be a scalar".into(),
                                line: node.line,
                                column: node.column,
                            });
                        }
                    };
                    if text == "<<" {
                        return Err(ParseError {
                            message: "merge keys (`<<`) are not supported in tree files".into(),
                            line: node.line,
                            column: node.column,
                        });
                    }
                    if entries.iter().any(|(k, _)| k.text == text) {
                        return Err(ParseError {
                            message: format!("duplicate key `{text}`"),
                            line: node.line,
                            column: node.column,
                        });
                    }
                    *key = Some(Key { text, line: node.line, column: node.column });
                }
                Some(k) => entries.push((k, node)),
            },
        }
    }
    Ok(root.unwrap_or(Node { value: Yaml::Null, line: 1, column: 1 }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scalar(s: &str) -> Yaml {
        parse(&format!("k: {s}\n"))
            .map(|n| match n.value {
                Yaml::Map(mut m) => m.remove(0).1.value,
                other => other,
            })
            .unwrap()
    }

    #[test]
    fn scalars_follow_the_yaml_1_2_core_schema() {
        assert!(matches!(scalar("no"), Yaml::Str(s) if s == "no"));
        assert!(matches!(scalar("n"), Yaml::Str(_)));
        assert!(matches!(scalar("True"), Yaml::Bool(true)));
        assert!(matches!(scalar("~"), Yaml::Null));
        assert!(matches!(scalar("-42"), Yaml::Int(-42)));
        assert!(matches!(scalar("0x1F"), Yaml::Int(31)));
        assert!(matches!(scalar("0o17"), Yaml::Int(15)));
        assert!(matches!(scalar("2.5e-3"), Yaml::Float(f) if (f - 0.0025).abs() < 1e-15));
        assert!(matches!(scalar("-.inf"), Yaml::Float(f) if f == f64::NEG_INFINITY));
        assert!(matches!(scalar("'3'"), Yaml::Str(s) if s == "3"));
        assert!(matches!(scalar("1.2.3"), Yaml::Str(_)));
        assert!(matches!(scalar("$key"), Yaml::Str(s) if s == "$key"));
        assert!(matches!(scalar("!!str 12"), Yaml::Str(s) if s == "12"));
        assert!(matches!(scalar("99999999999999999999"), Yaml::Float(_))); // too big for i64
    }

    #[test]
    fn positions_aliases_and_errors() {
        let n = parse("a:\n  - x\n  - &b [1, 2]\nc: *b\n").unwrap();
        let Yaml::Map(m) = n.value else { panic!() };
        assert_eq!((m[0].0.line, m[0].0.column), (1, 1));
        let Yaml::Seq(items) = &m[0].1.value else { panic!() };
        assert_eq!((items[0].line, items[0].column), (2, 5));
        assert!(matches!(&m[1].1.value, Yaml::Seq(v) if v.len() == 2));
        let e = parse("a: 1\na: 2\n").unwrap_err();
        assert_eq!((e.line, e.column, e.message.as_str()), (2, 1, "duplicate key `a`"));
        assert!(parse("a: 1\n---\nb: 2\n").unwrap_err().message.contains("one YAML document"));
        assert!(parse("x: &a {k: 1}\ny:\n  <<: *a\n").unwrap_err().message.contains("merge keys"));
        assert!(parse("a: !custom 1\n").unwrap_err().message.contains("unsupported tag"));
        assert!(parse("a: [1, 2\n").is_err());
        let deep = parse(&format!("a: {}1{}\n", "[".repeat(500), "]".repeat(500))).unwrap_err();
        assert!(deep.message.contains("nesting") || deep.message.contains("recursion limit"), "{}", deep.message);
    }

    #[test]
    fn alias_bombs_hit_the_node_budget() {
        let mut y = String::from("a: &a [x,x,x,x,x,x,x,x,x,x]\n");
        let mut prev = 'a';
        for c in 'b'..='j' {
            y += &format!(
                "{c}: &{c} [*{prev},*{prev},*{prev},*{prev},*{prev},*{prev},*{prev},*{prev},*{prev},*{prev}]\n"
            );
            prev = c;
        }
        let e = parse(&y).unwrap_err();
        assert!(e.message.contains("aliases are expanded"), "{}", e.message);
    }
}
