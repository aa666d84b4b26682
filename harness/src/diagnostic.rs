//! Errors in input files that name the file, line, column, field path and
//! what was expected, with a did-you-mean hint where a name was mistyped.

use std::fmt;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// One problem in an input file.
#[derive(Clone, Debug, PartialEq)]
pub struct SpecError {
    pub file: PathBuf,
    /// 1-based line and column, when the field is in the file.
    pub line: Option<usize>,
    pub column: Option<usize>,
    /// Field path, e.g. `controller.kp.right_arm[2]` (empty for the whole file).
    pub path: String,
    pub message: String,
    pub expected: Option<String>,
    pub hint: Option<String>,
    /// The source line and a caret under the span.
    pub snippet: Option<String>,
}

impl fmt::Display for SpecError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "error: {}", self.file.display())?;
        if let (Some(l), Some(c)) = (self.line, self.column) {
            write!(f, ":{l}:{c}")?;
        }
        if !self.path.is_empty() {
            write!(f, ": {}", self.path)?;
        }
        write!(f, ": {}", self.message)?;
        if let Some(e) = &self.expected {
            write!(f, "\n  expected: {e}")?;
        }
        if let Some(h) = &self.hint {
            write!(f, "\n  help: {h}")?;
        }
        if let Some(s) = &self.snippet {
            write!(f, "\n{s}")?;
        }
        Ok(())
    }
}

/// Several errors, printed one after the other.
#[derive(Clone, Debug, PartialEq)]
pub struct SpecErrors(pub Vec<SpecError>);

impl fmt::Display for SpecErrors {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        rns_controller::error::write_lines(f, &self.0)
    }
}

impl std::error::Error for SpecErrors {}

/// A source file with the spans of every key and value, for locating field paths.
#[derive(Clone, Debug)]
pub struct Source {
    pub file: PathBuf,
    pub text: String,
    /// (path, key span, value span), in document order.
    entries: Vec<(String, Range<usize>, Range<usize>)>,
}

impl Source {
    /// Index a TOML text. A syntax error is returned located.
    #[allow(clippy::result_large_err)]
    pub fn new(file: &Path, text: String) -> Result<Source, SpecError> {
        let mut entries = Vec::new();
        match toml::de::DeTable::parse(&text) {
            Ok(root) => rns_controller::variant_source::walk_table(root.get_ref(), "", &mut entries),
            Err(e) => {
                let mut src = Source { file: file.to_path_buf(), text: text.clone(), entries };
                let span = e.span();
                let err = src.error_at(span, e.message().trim().to_string());
                src.entries.clear();
                return Err(err);
            }
        }
        Ok(Source { file: file.to_path_buf(), text, entries })
    }

    /// The deepest field whose key or value contains byte `offset`.
    pub fn path_at(&self, offset: usize) -> Option<&str> {
        self.entries
            .iter()
            .filter(|(_, k, v)| k.contains(&offset) || v.contains(&offset) || (v.is_empty() && v.start == offset))
            .min_by_key(|(_, k, v)| {
                let len = if k.contains(&offset) { k.len() } else { v.len() };
                (len, usize::MAX - k.start)
            })
            .map(|(p, _, _)| p.as_str())
    }

    /// The span of a field path: its value, or for a missing field the nearest present parent.
    pub fn span_of(&self, path: &str) -> Option<Range<usize>> {
        let mut p = path.to_string();
        loop {
            if let Some((_, k, v)) = self.entries.iter().find(|(q, _, _)| *q == p) {
                return Some(if v.is_empty() { k.clone() } else { v.clone() });
            }
            // Strip the last component: `a.b[2]` → `a.b`, `a.b` → `a`.
            let cut = p.rfind(['.', '[']);
            match cut {
                Some(i) => p.truncate(i),
                None => return None,
            }
        }
    }

    /// The key span of a field (for "unknown key" style errors).
    pub fn key_span_of(&self, path: &str) -> Option<Range<usize>> {
        self.entries.iter().find(|(q, _, _)| q == path).map(|(_, k, _)| k.clone()).or_else(|| self.span_of(path))
    }

    fn line_col(&self, offset: usize) -> (usize, usize, usize, usize) {
        let offset = offset.min(self.text.len());
        let before = &self.text[..offset];
        let line = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map(|i| i + 1).unwrap_or(0);
        let col = self.text[line_start..offset].chars().count() + 1;
        let line_end = self.text[offset..].find('\n').map(|i| offset + i).unwrap_or(self.text.len());
        (line, col, line_start, line_end)
    }

    /// An error located at a span (None: the whole file).
    pub fn error_at(&self, span: Option<Range<usize>>, message: String) -> SpecError {
        let mut err = SpecError {
            file: self.file.clone(),
            line: None,
            column: None,
            path: String::new(),
            message,
            expected: None,
            hint: None,
            snippet: None,
        };
        if let Some(span) = span {
            let (line, col, ls, le) = self.line_col(span.start);
            err.line = Some(line);
            err.column = Some(col);
            let src_line = self.text[ls..le].trim_end_matches('\r');
            let width = self.text[span.start.min(le)..span.end.clamp(span.start.min(le), le)].chars().count().max(1);
            let gutter = line.to_string().len();
            err.snippet = Some(format!(
                "{:gutter$} |\n{line} | {src_line}\n{:gutter$} | {}{}",
                "",
                "",
                " ".repeat(col - 1),
                "^".repeat(width)
            ));
            if let Some(p) = self.path_at(span.start) {
                err.path = p.to_string();
            }
        }
        err
    }

    /// An error about a field path, located at its value if the file has it.
    pub fn error(&self, path: &str, message: impl Into<String>) -> SpecError {
        let mut e = self.error_at(self.span_of(path), message.into());
        e.path = path.to_string();
        e
    }

    /// An error located at the field's key (unknown names in maps).
    pub fn key_error(&self, path: &str, message: impl Into<String>) -> SpecError {
        let mut e = self.error_at(self.key_span_of(path), message.into());
        e.path = path.to_string();
        e
    }
}

impl SpecError {
    pub fn expected(mut self, e: impl Into<String>) -> Self {
        self.expected = Some(e.into());
        self
    }
    pub fn hint(mut self, h: Option<String>) -> Self {
        self.hint = h;
        self
    }
    /// An error not tied to a source file position.
    pub fn plain(file: &Path, path: &str, message: impl Into<String>) -> SpecError {
        SpecError {
            file: file.to_path_buf(),
            line: None,
            column: None,
            path: path.to_string(),
            message: message.into(),
            expected: None,
            hint: None,
            snippet: None,
        }
    }
}

/// Did-you-mean hints: the controller crate's, one rule for the whole project.
pub use rns_controller::error::{did_you_mean, hint_suffix, one_of};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_and_spans() {
        let text = "a = 1\n[b]\nc = [1, 2]\n[[d]]\ne = \"x\"\n".to_string();
        let src = Source::new(Path::new("t.toml"), text.clone()).unwrap();
        let off = text.find('2').unwrap();
        assert_eq!(src.path_at(off), Some("b.c[1]"));
        let e = src.error("d[0].e", "bad");
        assert_eq!((e.line, e.column), (Some(5), Some(5)));
        assert_eq!(did_you_mean("left_armm", ["left_arm", "right_arm"]), Some("did you mean `left_arm`?".into()));
        assert_eq!(did_you_mean("zzz", ["left_arm"]), None);
    }
}
