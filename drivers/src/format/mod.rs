//! The files a user writes: catalog manifest ([`catalog`]), wall plan ([`plan`]), scenario
//! ([`scenario`]), and the machine description ([`crate::machine`]).
//!
//! Every format is YAML, carries `version: 1`, rejects unknown fields, has a JSON Schema
//! generated from the same types (`cairn schema KIND`, committed under `docs/schemas/`), and is
//! validated at load: every error names the file, the line and column, and the field's path
//! (`stones[3].pose.rotation`), and all errors of a file are reported together.
//!
//! Loading goes through [`parse_yaml`]: serde-saphyr (panic-free, positions for every value,
//! alias and depth budgets) with serde_path_to_error for the field path. Values whose
//! position matters after parsing are wrapped in [`At`].

pub mod catalog;
pub mod hardware;
pub mod plan;
pub mod pose;
pub mod scenario;

use schemars::JsonSchema;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::fmt;
use std::path::Path;

/// The version every format of this release reads and writes.
pub const FORMAT_VERSION: u32 = 1;

/// Largest file any loader reads (bytes): a guard against runaway inputs.
pub const MAX_FILE_BYTES: u64 = 64 * 1024 * 1024;

/// Where in a text file something is. `line` and `column` are 1-based; 0 means unknown.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Location {
    /// The file's path as given, or a name such as `<input>`.
    pub file: String,
    /// 1-based line, 0 when unknown.
    pub line: u64,
    /// 1-based column, 0 when unknown.
    pub column: u64,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line == 0 {
            write!(f, "{}", self.file)
        } else {
            write!(f, "{}:{}:{}", self.file, self.line, self.column)
        }
    }
}

/// One problem in a file: where, which field, what is wrong.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Diagnostic {
    /// Where the offending value is.
    pub location: Location,
    /// The field's path from the document root, e.g. `stones[2].pose.rotation`.
    pub field: String,
    /// What is wrong, for a person.
    pub message: String,
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.field.is_empty() {
            write!(f, "{}: {}", self.location, self.message)
        } else {
            write!(f, "{}: {}: {}", self.location, self.field, self.message)
        }
    }
}

/// Why a file could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum FormatError {
    /// The file could not be read (missing, unreadable, too large).
    #[error("{file}: {message}")]
    Io {
        /// The file.
        file: String,
        /// What the OS said.
        message: String,
    },
    /// The file was read and is wrong: not YAML, wrong shape, or invalid values. Holds every
    /// problem found, in file order.
    #[error("{}", display_all(.0))]
    Invalid(Vec<Diagnostic>),
}

fn display_all(d: &[Diagnostic]) -> String {
    d.iter().map(ToString::to_string).collect::<Vec<_>>().join("\n")
}

impl FormatError {
    /// The diagnostics, empty for an I/O error.
    pub fn diagnostics(&self) -> &[Diagnostic] {
        match self {
            FormatError::Io { .. } => &[],
            FormatError::Invalid(d) => d,
        }
    }
}

/// A value with the line and column it was read from. Compares, serializes and has the JSON
/// Schema of the bare value, so documents round-trip equal whatever their layout.
#[derive(Debug, Clone, Default)]
pub struct At<T> {
    /// The value.
    pub value: T,
    /// 1-based line it was read from, 0 when built in code.
    pub line: u64,
    /// 1-based column, 0 when built in code.
    pub column: u64,
}

impl<T> At<T> {
    /// A value with no source position.
    pub fn new(value: T) -> Self {
        At { value, line: 0, column: 0 }
    }

    /// Its location in `file`.
    pub fn location(&self, file: &str) -> Location {
        Location { file: file.to_owned(), line: self.line, column: self.column }
    }
}

impl<T> From<T> for At<T> {
    fn from(value: T) -> Self {
        At::new(value)
    }
}

impl<T> std::ops::Deref for At<T> {
    type Target = T;
    fn deref(&self) -> &T {
        &self.value
    }
}

impl<T: PartialEq> PartialEq for At<T> {
    fn eq(&self, other: &Self) -> bool {
        self.value == other.value
    }
}

impl<'de, T: Deserialize<'de>> Deserialize<'de> for At<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = serde_saphyr::Spanned::<T>::deserialize(d)?;
        Ok(At { value: s.value, line: s.referenced.line(), column: s.referenced.column() })
    }
}

impl<T: Serialize> Serialize for At<T> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.value.serialize(s)
    }
}

impl<T: JsonSchema> JsonSchema for At<T> {
    fn inline_schema() -> bool {
        T::inline_schema()
    }
    fn schema_name() -> std::borrow::Cow<'static, str> {
        T::schema_name()
    }
    fn schema_id() -> std::borrow::Cow<'static, str> {
        T::schema_id()
    }
    fn json_schema(generator: &mut schemars::SchemaGenerator) -> schemars::Schema {
        T::json_schema(generator)
    }
}

/// Collects the problems of one file during validation.
#[derive(Debug)]
pub struct Checker<'a> {
    file: &'a str,
    found: Vec<Diagnostic>,
}

impl<'a> Checker<'a> {
    /// A checker for `file`.
    pub fn new(file: &'a str) -> Self {
        Checker { file, found: Vec::new() }
    }

    /// The file being checked.
    pub fn file(&self) -> &str {
        self.file
    }

    /// Records a problem at a positioned value.
    pub fn error<T>(&mut self, at: &At<T>, field: impl Into<String>, message: impl Into<String>) {
        self.found.push(Diagnostic { location: at.location(self.file), field: field.into(), message: message.into() });
    }

    /// Records a problem at an explicit line and column.
    pub fn error_at(&mut self, line: u64, column: u64, field: impl Into<String>, message: impl Into<String>) {
        self.found.push(Diagnostic {
            location: Location { file: self.file.to_owned(), line, column },
            field: field.into(),
            message: message.into(),
        });
    }

    /// Takes in the problems another file's loader found.
    pub fn extend(&mut self, err: FormatError) {
        match err {
            FormatError::Io { file, message } => self.found.push(Diagnostic {
                location: Location { file, line: 0, column: 0 },
                field: String::new(),
                message,
            }),
            FormatError::Invalid(d) => self.found.extend(d),
        }
    }

    /// `Ok(value)` when nothing was found, else every problem, sorted by position.
    pub fn finish<T>(mut self, value: T) -> Result<T, FormatError> {
        if self.found.is_empty() {
            Ok(value)
        } else {
            self.found.sort_by_key(|d| (d.location.file != self.file, d.location.line, d.location.column));
            Err(FormatError::Invalid(self.found))
        }
    }
}

/// A file format: parsed, checked (every problem with its position), read and written the
/// same way for every kind.
pub trait Document: Serialize + DeserializeOwned {
    /// Records every problem of the document in `c`.
    fn check(&self, c: &mut Checker<'_>);

    /// Parses and checks YAML text; `file` names it in errors.
    fn from_yaml(text: &str, file: &str) -> Result<Self, FormatError> {
        let doc: Self = parse_yaml(text, file)?;
        let mut c = Checker::new(file);
        doc.check(&mut c);
        c.finish(doc)
    }

    /// Reads and checks a file.
    fn read(path: &Path) -> Result<Self, FormatError> {
        Self::from_yaml(&read_text(path)?, &path.display().to_string())
    }

    /// The document as YAML.
    fn to_yaml(&self) -> String {
        to_yaml(self)
    }
}

/// Checks a document's `version` field.
pub fn check_version(c: &mut Checker<'_>, version: &At<u32>) {
    if version.value != FORMAT_VERSION {
        c.error(
            version,
            "version",
            format!("unsupported version {} (this release reads version {FORMAT_VERSION})", version.value),
        );
    }
}

/// Parses YAML `text` into `T`. `file` names the source in errors. Never panics; the parser's
/// budgets reject alias bombs and deeply nested documents.
pub fn parse_yaml<T: DeserializeOwned>(text: &str, file: &str) -> Result<T, FormatError> {
    let mut path = String::new();
    let result = serde_saphyr::with_deserializer_from_str(text, |de| {
        serde_path_to_error::deserialize::<_, T>(de).map_err(|e| {
            path = e.path().to_string();
            e.into_inner()
        })
    });
    result.map_err(|e| {
        let (line, column) = e.location().map_or((0, 0), |l| (l.line(), l.column()));
        let mut message = e.without_snippet().to_string();
        if let Some(i) = message.rfind(" at line ") {
            message.truncate(i);
        }
        if path == "." {
            path.clear();
        }
        // A positioned value (`At`) reads through serde-saphyr's `Spanned`, whose inner field
        // is `value`: not a name the user wrote.
        let path = path.replace(".value.", ".").trim_end_matches(".value").to_owned();
        FormatError::Invalid(vec![Diagnostic {
            location: Location { file: file.to_owned(), line, column },
            field: path,
            message,
        }])
    })
}

/// Reads a whole text file, with the size guard and an error that names the file.
pub fn read_text(path: &Path) -> Result<String, FormatError> {
    let file = path.display().to_string();
    let meta = std::fs::metadata(path).map_err(|e| FormatError::Io { file: file.clone(), message: e.to_string() })?;
    if meta.len() > MAX_FILE_BYTES {
        return Err(FormatError::Io {
            file,
            message: format!("file is {} bytes, more than the {MAX_FILE_BYTES} a loader reads", meta.len()),
        });
    }
    let bytes = std::fs::read(path).map_err(|e| FormatError::Io { file: file.clone(), message: e.to_string() })?;
    String::from_utf8(bytes).map_err(|e| FormatError::Io {
        file,
        message: format!("not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
    })
}

/// Serializes a document as YAML.
pub fn to_yaml<T: Serialize>(doc: &T) -> String {
    // Serializing our own plain data structures cannot fail; fall back to an empty document
    // rather than panic if a future type ever makes it.
    serde_saphyr::to_string(doc).unwrap_or_default()
}

/// The JSON Schema of a format, pretty-printed.
pub fn schema_json<T: JsonSchema>() -> String {
    let schema = schemars::schema_for!(T);
    serde_json::to_string_pretty(&schema).unwrap_or_default() + "\n"
}

/// The kinds of file that have a schema, by the name `cairn schema` takes.
pub const SCHEMA_KINDS: [&str; 5] = ["catalog", "wall-plan", "scenario", "machine", "hardware"];

/// The JSON Schema of a kind in [`SCHEMA_KINDS`].
pub fn schema_for_kind(kind: &str) -> Option<String> {
    Some(match kind {
        "catalog" => schema_json::<catalog::CatalogManifest>(),
        "wall-plan" => schema_json::<plan::WallPlan>(),
        "scenario" => schema_json::<scenario::Scenario>(),
        "machine" => schema_json::<crate::machine::MachineDescription>(),
        "hardware" => schema_json::<hardware::HardwareConfig>(),
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Doc {
        a: At<f64>,
        b: Vec<[f64; 3]>,
    }

    #[test]
    fn syntax_errors_name_file_line_column_and_field() {
        let e = parse_yaml::<Doc>("a: 1\nb:\n  - [1, 2, 3]\n  - [1, 2, x]\n", "f.yaml").unwrap_err();
        let d = &e.diagnostics()[0];
        assert_eq!((d.location.line, d.location.column), (4, 12));
        assert_eq!(d.field, "b[1][2]");
        assert!(e.to_string().starts_with("f.yaml:4:12: b[1][2]: "), "{e}");
    }

    #[test]
    fn unknown_fields_are_rejected() {
        let e = parse_yaml::<Doc>("a: 1\nb: []\nc: 2\n", "f.yaml").unwrap_err();
        assert!(e.to_string().contains("unknown field `c`"), "{e}");
        assert_eq!(e.diagnostics()[0].location.line, 3);
    }

    #[test]
    fn positioned_values_remember_where_they_were() {
        let d: Doc = parse_yaml("b: []\na: 2.5\n", "f.yaml").unwrap();
        assert_eq!((d.a.value, d.a.line, d.a.column), (2.5, 2, 4));
        assert_eq!(At::new(2.5), d.a);
    }

    #[test]
    fn alias_bombs_are_rejected() {
        let mut y = String::from("a: &a [1,1,1,1,1,1,1,1,1,1]\n");
        let mut prev = 'a';
        for c in 'b'..='p' {
            y += &format!(
                "{c}: &{c} [*{prev},*{prev},*{prev},*{prev},*{prev},*{prev},*{prev},*{prev},*{prev},*{prev}]\n"
            );
            prev = c;
        }
        let r = parse_yaml::<serde_json::Value>(&y, "bomb.yaml");
        assert!(r.is_err());
    }
}
