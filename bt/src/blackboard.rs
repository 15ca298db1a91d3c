//! The blackboard: every key of every tree instance, resolved to a slot when the tree is
//! built, so that reading a port at run time is an index, not a lookup.
//!
//! Each subtree instance has its own scope; a remapped port (or an autoremapped one) makes
//! the subtree's key the same slot as the caller's key; `$/key` always names the root scope.

use crate::value::Value;

/// Where a blackboard key lives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Entry(pub(crate) u32);

/// All entries of a tree.
#[derive(Debug, Default, Clone)]
pub struct Blackboard {
    values: Vec<Option<Value>>,
    names: Vec<String>,
}

impl Blackboard {
    pub(crate) fn add(&mut self, name: String) -> Entry {
        self.values.push(None);
        self.names.push(name);
        Entry((self.values.len() - 1) as u32)
    }

    /// The value at `e`, if set.
    pub fn get(&self, e: Entry) -> Option<&Value> {
        self.values.get(e.0 as usize).and_then(Option::as_ref)
    }

    /// Sets the value at `e`.
    pub fn set(&mut self, e: Entry, v: Value) {
        if let Some(slot) = self.values.get_mut(e.0 as usize) {
            *slot = Some(v);
        }
    }

    /// Clears the value at `e`.
    pub fn unset(&mut self, e: Entry) {
        if let Some(slot) = self.values.get_mut(e.0 as usize) {
            *slot = None;
        }
    }

    /// The scoped name of `e` (e.g. `PlaceStone/target`), for messages.
    pub fn name(&self, e: Entry) -> &str {
        self.names.get(e.0 as usize).map_or("?", String::as_str)
    }

    /// The entry named `name` in the root scope (keys without `/`).
    pub fn root_entry(&self, name: &str) -> Option<Entry> {
        self.names.iter().position(|n| n == name).map(|i| Entry(i as u32))
    }

    /// Every (name, value) that is set, in creation order.
    pub fn iter(&self) -> impl Iterator<Item = (&str, &Value)> {
        self.names.iter().zip(&self.values).filter_map(|(n, v)| v.as_ref().map(|v| (n.as_str(), v)))
    }
}
