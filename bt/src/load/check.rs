//! Checking tree definitions against the registry: node types, children, ports, literals,
//! scripts, subtrees, recursion and data flow (inputs no one provides).

use super::*;

impl Loader<'_> {
    /// Where byte `offset` of a script whose YAML value starts at `at` lies in the file.
    pub(super) fn script_pos(&self, file: usize, at: (u64, u64), code: &str, offset: usize) -> (u64, u64) {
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
    pub(super) fn check_script(
        &mut self,
        t: &TreeDef,
        n: &NodeDef,
        at: (u64, u64),
        what: &str,
        code: &str,
        flow: &mut Flow,
    ) {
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

    pub(super) fn node_err(
        &mut self,
        t: &TreeDef,
        n: &NodeDef,
        (line, column): (u64, u64),
        message: impl Into<String>,
    ) {
        self.err(t.file, line, column, Some(&t.name), Some(&n.path), message);
    }

    pub(super) fn finish(mut self) -> Result<TreeFile, LoadError> {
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

    pub(super) fn check_node(&mut self, trees: &[TreeDef], t: &TreeDef, n: &NodeDef, flow: &mut Flow) {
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
    pub(super) fn check_arg(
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

    pub(super) fn check_subtree(&mut self, trees: &[TreeDef], t: &TreeDef, n: &NodeDef, flow: &mut Flow) {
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

    pub(super) fn check_recursion(&mut self, trees: &[TreeDef], t: &TreeDef, n: &NodeDef, stack: &mut Vec<String>) {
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
