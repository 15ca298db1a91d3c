//! Reading tree files: YAML → tree definitions (`TreeDef`, `NodeDef`), every shape error
//! reported with its position.

use super::*;

impl Loader<'_> {
    pub(super) fn err(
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

    pub(super) fn load_path(&mut self, path: &Path, from: Option<(usize, u64, u64)>) {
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

    pub(super) fn load_text(&mut self, text: &str, name: String, dir: Option<PathBuf>, top: bool) {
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

    pub(super) fn tree(&mut self, f: usize, name: Key, body: Node) {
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

    pub(super) fn decls(&mut self, f: usize, tree: &str, v: Node) -> Vec<PortDecl> {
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

    pub(super) fn node(&mut self, f: usize, tree: &str, v: Node, parent: &str, index: usize) -> Option<NodeDef> {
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

pub(super) type ArgErr = (u64, u64, String);

pub(super) fn arg_value_at(port: &str, v: Node) -> Result<(ArgValue, (u64, u64)), ArgErr> {
    let at = (v.line, v.column);
    arg_value(port, v).map(|a| (a, at))
}

pub(super) fn arg_value(port: &str, v: Node) -> Result<ArgValue, ArgErr> {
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

pub(super) fn literal(y: Yaml, line: u64, column: u64) -> Result<Value, ArgErr> {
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
