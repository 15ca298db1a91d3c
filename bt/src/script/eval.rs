//! Scripts with their names resolved to blackboard slots (or enum constants), and their
//! evaluation.

use super::parse::{BinOp, Expr};
use crate::blackboard::{Blackboard, Entry};
use crate::value::Value;
use std::sync::Arc;

/// How a script's names become slots when a tree is built.
pub trait Resolver {
    /// The slot of key `name` in the node's scope.
    fn key(&mut self, name: &str) -> Entry;
    /// The value of enum constant `name`, if one is registered.
    fn constant(&self, name: &str) -> Option<Value>;
}

#[derive(Debug, Clone)]
enum C {
    Lit(Value),
    Key(Entry),
    Not(Box<C>),
    Neg(Box<C>),
    Bin(BinOp, Box<C>, Box<C>),
    Cond(Box<C>, Box<C>, Box<C>),
    Assign(Entry, bool, Box<C>),
    Seq(Vec<C>),
}

/// A script ready to run against a blackboard.
#[derive(Debug, Clone)]
pub struct Compiled {
    code: C,
}

impl Compiled {
    /// Resolves the names of a parsed script.
    pub fn new(e: &Expr, r: &mut dyn Resolver) -> Compiled {
        fn go(e: &Expr, r: &mut dyn Resolver) -> C {
            match e {
                Expr::Lit(v) => C::Lit(v.clone()),
                Expr::Name(n, _) => match r.constant(n) {
                    Some(v) => C::Lit(v),
                    None => C::Key(r.key(n)),
                },
                Expr::Not(a) => C::Not(Box::new(go(a, r))),
                Expr::Neg(a) => C::Neg(Box::new(go(a, r))),
                Expr::Bin(op, a, b) => C::Bin(*op, Box::new(go(a, r)), Box::new(go(b, r))),
                Expr::Cond(c, a, b) => C::Cond(Box::new(go(c, r)), Box::new(go(a, r)), Box::new(go(b, r))),
                Expr::Assign { key, create, value, .. } => C::Assign(r.key(key), *create, Box::new(go(value, r))),
                Expr::Seq(v) => C::Seq(v.iter().map(|e| go(e, r)).collect()),
            }
        }
        Compiled { code: go(e, r) }
    }

    /// Runs the script; its value is the last statement's.
    pub fn eval(&self, bb: &mut Blackboard) -> Result<Value, String> {
        eval(&self.code, bb)
    }

    /// Runs the script and requires a boolean.
    pub fn eval_bool(&self, bb: &mut Blackboard) -> Result<bool, String> {
        match self.eval(bb)? {
            Value::Bool(b) => Ok(b),
            other => Err(format!("the condition gave {} `{other:?}`, not true or false", other.type_of().name())),
        }
    }
}

fn num(v: &Value) -> Option<f64> {
    match v {
        Value::Int(i) => Some(*i as f64),
        Value::Float(f) => Some(*f),
        _ => None,
    }
}

fn truth(v: Value) -> Result<bool, String> {
    match v {
        Value::Bool(b) => Ok(b),
        other => Err(format!("expected true or false, found {} `{other:?}`", other.type_of().name())),
    }
}

fn eval(c: &C, bb: &mut Blackboard) -> Result<Value, String> {
    Ok(match c {
        C::Lit(v) => v.clone(),
        C::Key(e) => bb.get(*e).cloned().ok_or_else(|| format!("key `{}` is not set", bb.name(*e)))?,
        C::Not(a) => Value::Bool(!truth(eval(a, bb)?)?),
        C::Neg(a) => match eval(a, bb)? {
            Value::Int(i) => Value::Int(i.checked_neg().ok_or("integer overflow")?),
            Value::Float(f) => Value::Float(-f),
            other => return Err(format!("cannot negate {} `{other:?}`", other.type_of().name())),
        },
        C::Cond(cond, a, b) => {
            if truth(eval(cond, bb)?)? {
                eval(a, bb)?
            } else {
                eval(b, bb)?
            }
        }
        C::Assign(e, create, value) => {
            if !create && bb.get(*e).is_none() {
                return Err(format!("`{} = ...`: the key does not exist; create it with `:=`", bb.name(*e)));
            }
            let v = eval(value, bb)?;
            bb.set(*e, v.clone());
            v
        }
        C::Seq(v) => {
            let mut last = Value::Bool(true);
            for c in v {
                last = eval(c, bb)?;
            }
            last
        }
        C::Bin(BinOp::And, a, b) => Value::Bool(truth(eval(a, bb)?)? && truth(eval(b, bb)?)?),
        C::Bin(BinOp::Or, a, b) => Value::Bool(truth(eval(a, bb)?)? || truth(eval(b, bb)?)?),
        C::Bin(op, a, b) => binary(*op, eval(a, bb)?, eval(b, bb)?)?,
    })
}

/// Equality as scripts and Switch see it: numbers by value, strings by text, a string
/// against a number by the number it spells.
pub(crate) fn loose_eq(a: &Value, b: &Value) -> bool {
    match (a, b) {
        (Value::Str(s), n) | (n, Value::Str(s)) if num(n).is_some() => s.trim().parse::<f64>().ok() == num(n),
        _ => match (num(a), num(b)) {
            (Some(x), Some(y)) => x == y,
            _ => a == b,
        },
    }
}

fn binary(op: BinOp, a: Value, b: Value) -> Result<Value, String> {
    use BinOp::*;
    Ok(match op {
        Concat => Value::Str(Arc::from(format!("{a}{b}"))),
        Eq => Value::Bool(loose_eq(&a, &b)),
        Ne => Value::Bool(!loose_eq(&a, &b)),
        Lt | Le | Gt | Ge => {
            let ord = match (&a, &b) {
                (Value::Str(x), Value::Str(y)) => x.cmp(y),
                _ => match (num(&a), num(&b)) {
                    (Some(x), Some(y)) => x.partial_cmp(&y).ok_or("cannot compare NaN")?,
                    _ => return Err(format!("cannot compare {} with {}", a.type_of().name(), b.type_of().name())),
                },
            };
            Value::Bool(match op {
                Lt => ord.is_lt(),
                Le => ord.is_le(),
                Gt => ord.is_gt(),
                _ => ord.is_ge(),
            })
        }
        Add | Sub | Mul | Div | Rem => match (&a, &b) {
            (Value::Int(x), Value::Int(y)) if op != Div => Value::Int(
                match op {
                    Add => x.checked_add(*y),
                    Sub => x.checked_sub(*y),
                    Mul => x.checked_mul(*y),
                    _ => x.checked_rem(*y),
                }
                .ok_or_else(|| {
                    if op == Rem && *y == 0 { "remainder by zero".to_owned() } else { "integer overflow".to_owned() }
                })?,
            ),
            _ => {
                let (Some(x), Some(y)) = (num(&a), num(&b)) else {
                    return Err(format!(
                        "arithmetic needs numbers, found {} and {}{}",
                        a.type_of().name(),
                        b.type_of().name(),
                        if op == Add { " (join strings with `..`)" } else { "" }
                    ));
                };
                Value::Float(match op {
                    Add => x + y,
                    Sub => x - y,
                    Mul => x * y,
                    Div => x / y,
                    _ => x % y,
                })
            }
        },
        And | Or => unreachable_logic()?,
    })
}

fn unreachable_logic() -> Result<Value, String> {
    Err("internal: logic operators are evaluated lazily".into())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::script::parse;
    use std::collections::HashMap;

    struct R<'a> {
        bb: &'a mut Blackboard,
        keys: HashMap<String, Entry>,
    }
    impl Resolver for R<'_> {
        fn key(&mut self, name: &str) -> Entry {
            if let Some(e) = self.keys.get(name) {
                return *e;
            }
            let e = self.bb.add(name.to_owned());
            self.keys.insert(name.to_owned(), e);
            e
        }
        fn constant(&self, name: &str) -> Option<Value> {
            (name == "RED").then_some(Value::Int(2))
        }
    }

    fn run(src: &str, bb: &mut Blackboard, keys: &mut HashMap<String, Entry>) -> Result<Value, String> {
        let e = parse(src).map_err(|e| e.message)?;
        let mut r = R { bb, keys: std::mem::take(keys) };
        let c = Compiled::new(&e, &mut r);
        *keys = r.keys;
        c.eval(bb)
    }

    #[test]
    fn evaluates_like_bt_cpp() {
        let mut bb = Blackboard::default();
        let mut k = HashMap::new();
        assert_eq!(run("a := 2; b := a * 3 + 1; b", &mut bb, &mut k), Ok(Value::Int(7)));
        assert_eq!(run("a / 4", &mut bb, &mut k), Ok(Value::Float(0.5)));
        assert_eq!(run("'id-' .. a", &mut bb, &mut k), Ok(Value::str("id-2")));
        assert_eq!(run("a == RED && !(b < 7)", &mut bb, &mut k), Ok(Value::Bool(true)));
        assert_eq!(run("a > 1 ? 'big' : 'small'", &mut bb, &mut k), Ok(Value::str("big")));
        assert!(run("c = 1", &mut bb, &mut k).unwrap_err().contains("does not exist"));
        assert!(run("a + 'x'", &mut bb, &mut k).unwrap_err().contains("join strings with `..`"));
        assert!(run("nope > 1", &mut bb, &mut k).unwrap_err().contains("not set"));
        assert!(run("1 && true", &mut bb, &mut k).is_err());
        assert!(run("9223372036854775807 + 1", &mut bb, &mut k).unwrap_err().contains("overflow"));
        assert!(run("1 % 0", &mut bb, &mut k).is_err());
    }
}
