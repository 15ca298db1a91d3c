//! Substitution rules: replacing nodes by path pattern when a tree is built.

use super::*;

/// Rules that replace nodes by path when a tree is built — how a skill or a subtree is tested
/// alone. A pattern is a node path in which `*` matches one segment and `**` any number
/// (`**/PlanGrasp[1]`, `main/*/Retry[0]`); the first matching rule wins, and the replacement
/// keeps the replaced node's path (and its blackboard scope).
///
/// In YAML (`cairn tick --substitute FILE`), a mapping from pattern to node:
///
/// ```yaml
/// "**/PlanGrasp[0]": {TestAction: {results: [running, success]}}
/// "place/Localize": AlwaysFailure
/// ```
#[derive(Debug, Clone, Default)]
pub struct Substitutions {
    rules: Vec<(Vec<String>, NodeDef)>,
}

impl Substitutions {
    /// Adds a rule: nodes matching `pattern` become the node written in `node_yaml`.
    pub fn add(&mut self, pattern: &str, node_yaml: &str, reg: &Registry) -> Result<(), LoadError> {
        let text = format!("{pattern:?}: {node_yaml}\n");
        let more = Substitutions::parse(&text, "<substitution>", reg)?;
        self.rules.extend(more.rules);
        Ok(())
    }

    /// Parses a YAML mapping of pattern → node.
    pub fn parse(text: &str, file: &str, reg: &Registry) -> Result<Self, LoadError> {
        let mut l = Loader::new(reg);
        l.files.push(file.to_owned());
        l.texts.push(text.to_owned());
        let mut rules = Vec::new();
        match yaml::parse(text) {
            Err(e) => l.err(0, e.line, e.column, None, None, e.message),
            Ok(Node { value: Yaml::Map(entries), .. }) => {
                for (k, v) in entries {
                    let pattern: Vec<String> = k.text.split('/').map(str::to_owned).collect();
                    if pattern.iter().any(String::is_empty) {
                        l.err(0, k.line, k.column, None, None, format!("`{}` is not a node path pattern", k.text));
                        continue;
                    }
                    let name = format!("substitute `{}`", k.text);
                    if let Some(node) = l.node(0, &name, v, "", 0) {
                        let t = TreeDef {
                            name,
                            file: 0,
                            line: k.line,
                            column: k.column,
                            inputs: Vec::new(),
                            outputs: Vec::new(),
                            root: None,
                        };
                        l.check_node(&[], &t, &node, &mut Flow::default());
                        rules.push((pattern, node));
                    }
                }
            }
            Ok(n) => l.err(0, n.line, n.column, None, None, "substitutions are a mapping of node path pattern to node"),
        }
        if l.errors.is_empty() { Ok(Substitutions { rules }) } else { Err(LoadError(l.errors)) }
    }

    /// Reads a substitution file.
    pub fn load(path: &Path, reg: &Registry) -> Result<Self, LoadError> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            LoadError(vec![Diagnostic {
                file: path.display().to_string(),
                line: 0,
                column: 0,
                tree: None,
                node: None,
                message: e.to_string(),
            }])
        })?;
        Self::parse(&text, &path.display().to_string(), reg)
    }

    /// Number of rules.
    pub fn len(&self) -> usize {
        self.rules.len()
    }

    /// Whether there are no rules.
    pub fn is_empty(&self) -> bool {
        self.rules.is_empty()
    }

    pub(super) fn find(&self, path: &str) -> Option<&NodeDef> {
        if self.rules.is_empty() {
            return None;
        }
        let segs: Vec<&str> = path.split('/').collect();
        self.rules.iter().find(|(p, _)| glob(p, &segs)).map(|(_, n)| n)
    }
}

/// Whether `segs` match `pattern` (`*` one segment, `**` any number).
pub(super) fn glob(pattern: &[String], segs: &[&str]) -> bool {
    match pattern.split_first() {
        None => segs.is_empty(),
        Some((p, rest)) if p == "**" => (0..=segs.len()).any(|k| glob(rest, &segs[k..])),
        Some((p, rest)) => segs.split_first().is_some_and(|(s, more)| (p == "*" || p == s) && glob(rest, more)),
    }
}

/// A copy of `n` placed at `path` (its children follow it).
pub(super) fn repath(n: &NodeDef, path: String) -> NodeDef {
    let children = n
        .children
        .iter()
        .map(|c| {
            let seg = c.path.rsplit('/').next().unwrap_or(&c.path);
            repath(c, format!("{path}/{seg}"))
        })
        .collect();
    NodeDef { path, children, ..n.clone() }
}

#[cfg(test)]
mod tests {
    use super::glob;

    #[test]
    pub(super) fn globs_match_segments() {
        let p = |s: &str| s.split('/').map(str::to_owned).collect::<Vec<_>>();
        assert!(glob(&p("**/Plan"), &["a", "b", "Plan"]));
        assert!(glob(&p("**/Plan"), &["Plan"]));
        assert!(glob(&p("a/*/c"), &["a", "x", "c"]));
        assert!(!glob(&p("a/*/c"), &["a", "x", "y", "c"]));
        assert!(glob(&p("a/**"), &["a"]));
        assert!(!glob(&p("b/**"), &["a"]));
    }
}
