//! Lexer and Pratt parser of the scripting language.

use crate::value::Value;

/// A parse error at a byte offset of the script.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParseError {
    /// Byte offset into the script.
    pub offset: usize,
    /// What is wrong.
    pub message: String,
}

/// Binary operators.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BinOp {
    /// `+`
    Add,
    /// `-`
    Sub,
    /// `*`
    Mul,
    /// `/`
    Div,
    /// `%`
    Rem,
    /// `..`
    Concat,
    /// `==`
    Eq,
    /// `!=`
    Ne,
    /// `<`
    Lt,
    /// `<=`
    Le,
    /// `>`
    Gt,
    /// `>=`
    Ge,
    /// `&&`
    And,
    /// `||`
    Or,
}

/// A parsed expression or statement.
#[derive(Debug, Clone, PartialEq)]
pub enum Expr {
    /// A literal.
    Lit(Value),
    /// A name: a blackboard key or an enum.
    Name(String, usize),
    /// `!e`
    Not(Box<Expr>),
    /// `-e`
    Neg(Box<Expr>),
    /// `a op b`
    Bin(BinOp, Box<Expr>, Box<Expr>),
    /// `c ? a : b`
    Cond(Box<Expr>, Box<Expr>, Box<Expr>),
    /// `key := e` (create = true) or `key = e`.
    Assign {
        /// The key.
        key: String,
        /// `:=` rather than `=`.
        create: bool,
        /// The value.
        value: Box<Expr>,
        /// Offset of the key.
        at: usize,
    },
    /// `a; b; c` — the value is the last one's.
    Seq(Vec<Expr>),
}

impl Expr {
    /// Names read (not assigned) anywhere in the expression.
    pub fn reads(&self, out: &mut Vec<String>) {
        match self {
            Expr::Lit(_) => {}
            Expr::Name(n, _) => out.push(n.clone()),
            Expr::Not(e) | Expr::Neg(e) => e.reads(out),
            Expr::Bin(_, a, b) => {
                a.reads(out);
                b.reads(out);
            }
            Expr::Cond(c, a, b) => {
                c.reads(out);
                a.reads(out);
                b.reads(out);
            }
            Expr::Assign { value, .. } => value.reads(out),
            Expr::Seq(v) => v.iter().for_each(|e| e.reads(out)),
        }
    }

    /// Keys assigned anywhere in the expression.
    pub fn writes(&self, out: &mut Vec<String>) {
        match self {
            Expr::Assign { key, value, .. } => {
                out.push(key.clone());
                value.writes(out);
            }
            Expr::Not(e) | Expr::Neg(e) => e.writes(out),
            Expr::Bin(_, a, b) => {
                a.writes(out);
                b.writes(out);
            }
            Expr::Cond(c, a, b) => {
                c.writes(out);
                a.writes(out);
                b.writes(out);
            }
            Expr::Seq(v) => v.iter().for_each(|e| e.writes(out)),
            Expr::Lit(_) | Expr::Name(..) => {}
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Num(Value),
    Str(String),
    Name(String),
    Op(&'static str),
    End,
}

const OPS: [&str; 24] = [
    ":=", "==", "!=", "<=", ">=", "&&", "||", "..", "+", "-", "*", "/", "%", "<", ">", "!", "=", "(", ")", "?", ":",
    ";", "&", "|",
];

fn lex(src: &str) -> Result<Vec<(Tok, usize)>, ParseError> {
    let b = src.as_bytes();
    let mut i = 0;
    let mut out = Vec::new();
    while i < b.len() {
        let c = b[i];
        if c.is_ascii_whitespace() {
            i += 1;
            continue;
        }
        let start = i;
        if c.is_ascii_digit() || (c == b'.' && b.get(i + 1).is_some_and(u8::is_ascii_digit)) {
            while i < b.len() && (b[i].is_ascii_digit() || b[i] == b'_') {
                i += 1;
            }
            let mut float = false;
            if i + 1 < b.len() && b[i] == b'.' && b[i + 1] != b'.' {
                float = true;
                i += 1;
                while i < b.len() && b[i].is_ascii_digit() {
                    i += 1;
                }
            }
            if i < b.len() && (b[i] == b'e' || b[i] == b'E') {
                let mut j = i + 1;
                if j < b.len() && (b[j] == b'+' || b[j] == b'-') {
                    j += 1;
                }
                if j < b.len() && b[j].is_ascii_digit() {
                    float = true;
                    i = j;
                    while i < b.len() && b[i].is_ascii_digit() {
                        i += 1;
                    }
                }
            }
            let text: String = src[start..i].chars().filter(|c| *c != '_').collect();
            let v = if float {
                text.parse::<f64>().map(Value::Float).ok()
            } else {
                text.parse::<i64>().map(Value::Int).ok()
            };
            let v = v.ok_or_else(|| ParseError { offset: start, message: format!("`{text}` is not a number") })?;
            out.push((Tok::Num(v), start));
            continue;
        }
        if c == b'\'' || c == b'"' {
            let Some(len) = src[i + 1..].find(c as char) else {
                return Err(ParseError { offset: start, message: "string is not closed".into() });
            };
            out.push((Tok::Str(src[i + 1..i + 1 + len].to_owned()), start));
            i += len + 2;
            continue;
        }
        if c.is_ascii_alphabetic() || c == b'_' || c == b'@' {
            while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'_' || b[i] == b'@') {
                i += 1;
            }
            out.push((Tok::Name(src[start..i].to_owned()), start));
            continue;
        }
        match OPS.iter().find(|op| src[i..].starts_with(**op)) {
            Some(op) if *op == "&" || *op == "|" => {
                return Err(ParseError {
                    offset: start,
                    message: format!("`{op}` is not an operator (use `{op}{op}`)"),
                });
            }
            Some(op) => {
                out.push((Tok::Op(op), start));
                i += op.len();
            }
            None => {
                let ch = src[i..].chars().next().unwrap_or('?');
                return Err(ParseError { offset: start, message: format!("unexpected character `{ch}`") });
            }
        }
    }
    out.push((Tok::End, src.len()));
    Ok(out)
}

struct Parser {
    toks: Vec<(Tok, usize)>,
    pos: usize,
    depth: usize,
}

/// Deepest nesting a script may have.
const MAX_DEPTH: usize = 64;

impl Parser {
    fn peek(&self) -> &Tok {
        &self.toks[self.pos].0
    }
    fn at(&self) -> usize {
        self.toks[self.pos].1
    }
    fn bump(&mut self) -> (Tok, usize) {
        let t = self.toks[self.pos].clone();
        if self.pos + 1 < self.toks.len() {
            self.pos += 1;
        }
        t
    }
    fn err<T>(&self, message: impl Into<String>) -> Result<T, ParseError> {
        Err(ParseError { offset: self.at(), message: message.into() })
    }

    fn statements(&mut self) -> Result<Expr, ParseError> {
        let mut v = Vec::new();
        loop {
            if matches!(self.peek(), Tok::End) {
                break;
            }
            v.push(self.statement()?);
            match self.peek() {
                Tok::Op(";") => {
                    self.bump();
                }
                Tok::End => break,
                other => return self.err(format!("expected `;` or the end, found {}", describe(other))),
            }
        }
        match v.len() {
            0 => self.err("the script is empty"),
            1 => Ok(v.remove(0)),
            _ => Ok(Expr::Seq(v)),
        }
    }

    fn statement(&mut self) -> Result<Expr, ParseError> {
        if let (Tok::Name(n), Tok::Op(op)) =
            (self.peek().clone(), &self.toks[(self.pos + 1).min(self.toks.len() - 1)].0)
            && (*op == ":=" || *op == "=")
        {
            let at = self.at();
            let create = *op == ":=";
            self.bump();
            self.bump();
            let value = self.expr(0)?;
            return Ok(Expr::Assign { key: n, create, value: Box::new(value), at });
        }
        self.expr(0)
    }

    /// Pratt loop: binding powers ternary 1, || 2, && 3, == != 4, < <= > >= 5, .. 6, + - 7, * / % 8.
    fn expr(&mut self, min: u8) -> Result<Expr, ParseError> {
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            return self.err("the expression nests too deeply");
        }
        let mut lhs = self.unary()?;
        loop {
            let Tok::Op(op) = self.peek().clone() else { break };
            if op == "?" {
                if min > 1 {
                    break;
                }
                self.bump();
                let a = self.expr(1)?;
                if !matches!(self.peek(), Tok::Op(":")) {
                    return self.err("expected `:` of `c ? a : b`");
                }
                self.bump();
                let b = self.expr(1)?;
                lhs = Expr::Cond(Box::new(lhs), Box::new(a), Box::new(b));
                continue;
            }
            let (bp, bop) = match op {
                "||" => (2, BinOp::Or),
                "&&" => (3, BinOp::And),
                "==" => (4, BinOp::Eq),
                "!=" => (4, BinOp::Ne),
                "<" => (5, BinOp::Lt),
                "<=" => (5, BinOp::Le),
                ">" => (5, BinOp::Gt),
                ">=" => (5, BinOp::Ge),
                ".." => (6, BinOp::Concat),
                "+" => (7, BinOp::Add),
                "-" => (7, BinOp::Sub),
                "*" => (8, BinOp::Mul),
                "/" => (8, BinOp::Div),
                "%" => (8, BinOp::Rem),
                _ => break,
            };
            if bp <= min {
                break;
            }
            self.bump();
            let rhs = self.expr(bp)?;
            lhs = Expr::Bin(bop, Box::new(lhs), Box::new(rhs));
        }
        self.depth -= 1;
        Ok(lhs)
    }

    fn unary(&mut self) -> Result<Expr, ParseError> {
        match self.peek().clone() {
            Tok::Op("!") => {
                self.bump();
                Ok(Expr::Not(Box::new(self.unary_nested()?)))
            }
            Tok::Op("-") => {
                self.bump();
                Ok(Expr::Neg(Box::new(self.unary_nested()?)))
            }
            _ => self.primary(),
        }
    }

    fn unary_nested(&mut self) -> Result<Expr, ParseError> {
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            return self.err("the expression nests too deeply");
        }
        let e = self.unary();
        self.depth -= 1;
        e
    }

    fn primary(&mut self) -> Result<Expr, ParseError> {
        let (t, at) = self.bump();
        match t {
            Tok::Num(v) => Ok(Expr::Lit(v)),
            Tok::Str(s) => Ok(Expr::Lit(Value::str(&s))),
            Tok::Name(n) if n == "true" => Ok(Expr::Lit(Value::Bool(true))),
            Tok::Name(n) if n == "false" => Ok(Expr::Lit(Value::Bool(false))),
            Tok::Name(n) => Ok(Expr::Name(n, at)),
            Tok::Op("(") => {
                let e = self.expr(0)?;
                if !matches!(self.peek(), Tok::Op(")")) {
                    return self.err(format!("expected `)`, found {}", describe(self.peek())));
                }
                self.bump();
                Ok(e)
            }
            other => Err(ParseError { offset: at, message: format!("expected a value, found {}", describe(&other)) }),
        }
    }
}

fn describe(t: &Tok) -> String {
    match t {
        Tok::Num(v) => format!("number {v:?}"),
        Tok::Str(s) => format!("string '{s}'"),
        Tok::Name(n) => format!("`{n}`"),
        Tok::Op(o) => format!("`{o}`"),
        Tok::End => "the end of the script".into(),
    }
}

/// Parses a script.
pub fn parse(src: &str) -> Result<Expr, ParseError> {
    let toks = lex(src)?;
    Parser { toks, pos: 0, depth: 0 }.statements()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn precedence_and_statements() {
        let e = parse("a := 1 + 2 * 3; b = a > 6 && !c || d").unwrap();
        let Expr::Seq(v) = e else { panic!() };
        assert_eq!(v.len(), 2);
        assert!(matches!(&v[0], Expr::Assign { key, create: true, .. } if key == "a"));
        assert!(
            matches!(&v[1], Expr::Assign { create: false, value, .. } if matches!(**value, Expr::Bin(BinOp::Or, ..)))
        );
    }

    #[test]
    fn errors_point_at_the_offending_byte() {
        assert_eq!(parse("a := 1 +").unwrap_err().offset, 8);
        assert_eq!(parse("x := 'open").unwrap_err().message, "string is not closed");
        assert_eq!(parse("a & b").unwrap_err().offset, 2);
        assert_eq!(parse("(1").unwrap_err().message, "expected `)`, found the end of the script");
        assert!(parse(&"(".repeat(500)).is_err());
        assert!(parse(&"!".repeat(500)).is_err());
    }
}
