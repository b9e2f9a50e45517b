//! # shoal-toml
//!
//! Maps between byte offsets in a TOML text and field paths such as `vehicles[2].gains.gsta.z.k1`,
//! so that both parse errors (which carry a span) and validation errors (which carry a path) can
//! name the file, the line and the field. Shared by scenario files (shoal-scenario), mission
//! files (shoal-shore) and agent files (shoal-cli); its own crate so that the shore does not
//! depend on the tank and its physics engine.

use std::ops::Range;

use toml_edit::{Item, Table, Value};

/// Every key and array element of a document: its path and where it is written.
#[derive(Debug, Default)]
pub struct FieldMap {
    entries: Vec<Entry>,
}

#[derive(Debug)]
struct Entry {
    path: String,
    /// Span of the key (or of the element, for array elements), then of the whole value.
    key: Option<Range<usize>>,
    value: Option<Range<usize>>,
}

impl FieldMap {
    /// Indexes `text`; an unparsable text gives an empty map.
    pub fn new(text: &str) -> Self {
        let mut map = FieldMap::default();
        if let Ok(doc) = toml_edit::Document::parse(text) {
            map.table("", doc.as_table());
        }
        map
    }

    fn push(&mut self, path: String, key: Option<Range<usize>>, value: Option<Range<usize>>) {
        self.entries.push(Entry { path, key, value });
    }

    fn table(&mut self, prefix: &str, table: &Table) {
        for (k, item) in table.iter() {
            let path = join(prefix, k);
            let key_span = table.key(k).and_then(|key| key.span());
            self.item(path, key_span, item);
        }
    }

    fn item(&mut self, path: String, key_span: Option<Range<usize>>, item: &Item) {
        match item {
            Item::None => {}
            Item::Value(v) => self.value(path, key_span, v),
            Item::Table(t) => {
                self.push(path.clone(), key_span.or_else(|| t.span()), t.span());
                self.table(&path, t);
            }
            Item::ArrayOfTables(a) => {
                self.push(path.clone(), key_span, a.span());
                for (i, t) in a.iter().enumerate() {
                    let p = format!("{path}[{i}]");
                    self.push(p.clone(), t.span(), t.span());
                    self.table(&p, t);
                }
            }
        }
    }

    fn value(&mut self, path: String, key_span: Option<Range<usize>>, v: &Value) {
        self.push(path.clone(), key_span, v.span());
        match v {
            Value::InlineTable(t) => {
                for (k, inner) in t.iter() {
                    let key_span = t.key(k).and_then(|key| key.span());
                    self.value(join(&path, k), key_span, inner);
                }
            }
            Value::Array(a) => {
                for (i, inner) in a.iter().enumerate() {
                    self.value(format!("{path}[{i}]"), inner.span(), inner);
                }
            }
            _ => {}
        }
    }

    /// The byte offset where `path` is written (its key), or of its closest written ancestor
    /// (a defaulted field has no text of its own).
    pub fn offset_of(&self, path: &str) -> Option<usize> {
        let mut p = path.to_string();
        loop {
            if let Some(e) = self.entries.iter().find(|e| e.path == p)
                && let Some(s) = e.key.clone().or_else(|| e.value.clone())
            {
                return Some(s.start);
            }
            let cut = p.rfind(['.', '['])?;
            p.truncate(cut);
        }
    }

    /// The path of the innermost field written at `offset`.
    pub fn path_at(&self, offset: usize) -> Option<&str> {
        let contains = |r: &Option<Range<usize>>| r.as_ref().is_some_and(|r| r.contains(&offset));
        self.entries
            .iter()
            .filter(|e| contains(&e.key) || contains(&e.value))
            .max_by_key(|e| {
                // Innermost: the shortest span that holds the offset.
                let len = |r: &Option<Range<usize>>| {
                    r.as_ref()
                        .filter(|r| r.contains(&offset))
                        .map_or(usize::MAX, |r| r.len())
                };
                std::cmp::Reverse(len(&e.key).min(len(&e.value)))
            })
            .map(|e| e.path.as_str())
    }
}

fn join(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_string()
    } else {
        format!("{prefix}.{key}")
    }
}

/// Why a TOML text could not be deserialized: where, and what the parser said.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParseFailure {
    pub line: usize,
    pub column: usize,
    /// The field path at the error, when the error points into the document.
    pub field: Option<String>,
    pub message: String,
}

/// Deserializes `text` as `T` (as strictly as `T`'s serde attributes say) and returns it with
/// the text's [`FieldMap`], for locating the validation errors that come later.
pub fn from_str<T: serde::de::DeserializeOwned>(text: &str) -> Result<(T, FieldMap), ParseFailure> {
    let fields = FieldMap::new(text);
    match toml::from_str(text) {
        Ok(value) => Ok((value, fields)),
        Err(e) => {
            let offset = e.span().map_or(0, |s| s.start);
            let (line, column) = line_column(text, offset);
            Err(ParseFailure {
                line,
                column,
                field: e
                    .span()
                    .and_then(|_| fields.path_at(offset))
                    .map(String::from),
                message: e.message().trim().to_string(),
            })
        }
    }
}

/// The line (1-based) where `path` is written in `text`, if it is.
pub fn line_of(fields: &FieldMap, text: &str, path: &str) -> Option<usize> {
    fields.offset_of(path).map(|o| line_column(text, o).0)
}

/// 1-based line and column of a byte offset.
pub fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let column = before.rfind('\n').map_or(offset, |nl| offset - nl - 1) + 1;
    (line, column)
}

#[cfg(test)]
mod tests {
    use super::*;

    const DOC: &str = "name = \"a\"\n\n[[vehicles]]\nid = \"v\"\n[vehicles.gains.gsta]\nz = { lambda = 1.0, k1 = -2.0, k2 = 0.01 }\n\n[[vehicles]]\nid = \"w\"\npath.yaw = { type = \"sine\", amplitude = [1, 2] }\n";

    #[test]
    fn paths_resolve_to_lines() {
        let m = FieldMap::new(DOC);
        let line = |p: &str| line_column(DOC, m.offset_of(p).unwrap()).0;
        assert_eq!(line("name"), 1);
        assert_eq!(line("vehicles[0].id"), 4);
        assert_eq!(line("vehicles[0].gains.gsta.z.k1"), 6);
        assert_eq!(line("vehicles[1].id"), 9);
        assert_eq!(line("vehicles[1].path.yaw.amplitude[1]"), 10);
        // A defaulted field resolves to its nearest written ancestor.
        assert_eq!(line("vehicles[1].path.yaw.period_s"), 10);
    }

    #[test]
    fn offsets_resolve_to_paths() {
        let m = FieldMap::new(DOC);
        let at = DOC.find("-2.0").unwrap();
        assert_eq!(m.path_at(at), Some("vehicles[0].gains.gsta.z.k1"));
        assert_eq!(line_column(DOC, at), (6, 26));
    }
}
