//! Building a checked tree into the engine's arena: blackboard scopes, port bindings,
//! compiled scripts, factories.

use super::*;

/// Resolves script names in one blackboard scope of the tree being built.
pub(super) struct ScopeResolver<'b, 'a> {
    pub(super) b: &'b mut Builder<'a>,
    pub(super) scope: usize,
}

impl crate::script::Resolver for ScopeResolver<'_, '_> {
    fn key(&mut self, name: &str) -> Entry {
        self.b.entry(self.scope, name)
    }
    fn constant(&self, name: &str) -> Option<Value> {
        self.b.reg.enum_value(name).map(Value::Int)
    }
}

pub(super) struct Scope {
    pub(super) keys: HashMap<String, Entry>,
    pub(super) prefix: String,
}

pub(super) struct Builder<'a> {
    pub(super) file: &'a TreeFile,
    pub(super) reg: &'a Registry,
    pub(super) slots: Vec<Slot>,
    pub(super) children: Vec<u32>,
    pub(super) paths: Vec<String>,
    pub(super) types: Vec<&'static str>,
    pub(super) bb: Blackboard,
    pub(super) scopes: Vec<Scope>,
    pub(super) errors: Vec<Diagnostic>,
    pub(super) subst: &'a Substitutions,
    pub(super) substituting: bool,
}

impl Builder<'_> {
    pub(super) fn entry(&mut self, scope: usize, key: &str) -> Entry {
        if let Some(e) = self.scopes[scope].keys.get(key) {
            return *e;
        }
        let e = self.bb.add(format!("{}{key}", self.scopes[scope].prefix));
        self.scopes[scope].keys.insert(key.to_owned(), e);
        e
    }

    pub(super) fn resolve(&mut self, scope: usize, root: bool, key: &str) -> Entry {
        self.entry(if root { 0 } else { scope }, key)
    }

    pub(super) fn fail(&mut self, t: &TreeDef, n: &NodeDef, message: String) {
        self.errors.push(Diagnostic {
            file: self.file.files[t.file].clone(),
            line: n.line,
            column: n.column,
            tree: Some(t.name.clone()),
            node: Some(n.path.clone()),
            message,
        });
    }

    pub(super) fn compile(&mut self, scope: usize, code: &str) -> Option<crate::script::Compiled> {
        let e = crate::script::parse(code).ok()?;
        let mut r = ScopeResolver { b: self, scope };
        Some(crate::script::Compiled::new(&e, &mut r))
    }

    pub(super) fn binding(&mut self, scope: usize, spec: &PortSpec, arg: Option<&Arg>) -> Binding {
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
    pub(super) fn node(&mut self, t: &TreeDef, n: &NodeDef, scope: usize, prefix: String, depth: usize) -> usize {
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
