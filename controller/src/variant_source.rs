//! Source positions of a robot-variant file: the line and column of every
//! field path (`base[1].axis`, `groups.arm[2]`, `lock.*wheel*`), so that
//! semantic errors found after parsing point into the file.
//!
//! The text is parsed twice: once into [`VariantFile`] (serde) and once into
//! toml's spanned document (`toml::de::DeTable`), whose keys and values carry
//! byte spans; paths are built as the loader's error messages name fields.
//! A variant given without its text (e.g. built in code) has no positions and
//! every error names the file only.

use std::ops::Range;
use std::path::{Path, PathBuf};

use crate::error::{Location, ModelError};
use crate::variant::VariantFile;

/// A variant file's path, text and the spans of its fields.
#[derive(Clone, Debug, Default)]
pub struct VariantSource {
    file: PathBuf,
    text: String,
    /// (path, key span, value span), in document order.
    entries: Vec<(String, Range<usize>, Range<usize>)>,
}

impl VariantSource {
    /// A file without text: errors name the file only.
    pub fn unlocated(file: &Path) -> VariantSource {
        VariantSource { file: file.to_path_buf(), ..Default::default() }
    }

    /// Parse a variant file; a syntax or type error is located.
    pub fn parse(file: &Path, text: &str) -> Result<(VariantFile, VariantSource), ModelError> {
        let mut src = VariantSource { file: file.to_path_buf(), text: text.to_string(), entries: Vec::new() };
        match toml::de::DeTable::parse(text) {
            Ok(root) => walk_table(root.get_ref(), "", &mut src.entries),
            Err(e) => return Err(src.parse_error(e.span(), e.message())),
        }
        let variant: VariantFile = toml::from_str(text).map_err(|e| src.parse_error(e.span(), e.message()))?;
        Ok((variant, src))
    }

    fn parse_error(&self, span: Option<Range<usize>>, message: &str) -> ModelError {
        let message = message.trim();
        // A pose written as a joint table (`[poses.p] j1 = 0.3`), the shape a
        // reader of other tools expects: say the shape this format has.
        let hint = if message.ends_with("expected `unit` or `joints`") {
            "; a pose is `unit = \"deg\"` (or \"rad\") and `joints = { joint = value, ... }`"
        } else {
            ""
        };
        ModelError::VariantParse {
            at: span.map(|s| self.location_of_offset(s.start)).unwrap_or_else(|| self.whole()),
            message: format!("{message}{hint}"),
        }
    }

    pub fn file(&self) -> &Path {
        &self.file
    }

    pub fn whole(&self) -> Location {
        Location::file(&self.file)
    }

    fn location_of_offset(&self, offset: usize) -> Location {
        let offset = offset.min(self.text.len());
        let before = &self.text[..offset];
        let line = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map(|i| i + 1).unwrap_or(0);
        let column = self.text[line_start..offset].chars().count() + 1;
        Location::at(&self.file, line, column)
    }

    /// The value of a field path, or for a missing field its nearest present
    /// parent (`base[0].axis` missing → `base[0]`), or the whole file.
    pub fn locate(&self, path: &str) -> Location {
        let mut p = path.to_string();
        loop {
            if let Some((_, k, v)) = self.entries.iter().find(|(q, _, _)| *q == p) {
                return self.location_of_offset(if v.is_empty() { k.start } else { v.start });
            }
            match p.rfind(['.', '[']) {
                Some(i) => p.truncate(i),
                None => return self.whole(),
            }
        }
    }

    /// The key of a field path (for names used as keys: `lock.*wheel*`,
    /// `poses.x.joints.j`), else as [`VariantSource::locate`].
    pub fn locate_key(&self, path: &str) -> Location {
        match self.entries.iter().find(|(q, _, _)| q == path) {
            Some((_, k, _)) => self.location_of_offset(k.start),
            None => self.locate(path),
        }
    }
}

/// Every key of a parsed TOML table, by its dotted path (`a.b[2].c`), with
/// the byte spans of its key and of its value, into `out` (depth first).
/// Shared with the harness's spec locator.
pub fn walk_table(t: &toml::de::DeTable<'_>, prefix: &str, out: &mut Vec<(String, Range<usize>, Range<usize>)>) {
    for (k, v) in t.iter() {
        let path = if prefix.is_empty() { k.get_ref().to_string() } else { format!("{prefix}.{}", k.get_ref()) };
        out.push((path.clone(), k.span(), v.span()));
        walk_value(v.get_ref(), &path, out);
    }
}

fn walk_value(v: &toml::de::DeValue<'_>, path: &str, out: &mut Vec<(String, Range<usize>, Range<usize>)>) {
    match v {
        toml::de::DeValue::Table(t) => walk_table(t, path, out),
        toml::de::DeValue::Array(a) => {
            for (i, item) in a.iter().enumerate() {
                let p = format!("{path}[{i}]");
                out.push((p.clone(), item.span(), item.span()));
                walk_value(item.get_ref(), &p, out);
            }
        }
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn field_paths_have_lines() {
        let text = "name = \"t\"\nurdf = \"t.urdf\"\n[[base]]\njoint = \"a\"\nstiffness = 1.0\ndamping = 0.0\n\
                    [groups]\narm = [\"j1\",\n  \"j2\"]\n";
        let (_, src) = VariantSource::parse(Path::new("t.toml"), text).unwrap();
        assert_eq!(src.locate("base[0].joint").line, Some(4));
        assert_eq!(src.locate("groups.arm[1]").line, Some(9));
        assert_eq!(src.locate("base[0].axis").line, Some(3), "a missing field: its table header");
        assert_eq!(src.locate("nothing").line, None);
    }

    #[test]
    fn parse_errors_are_located() {
        let e = VariantSource::parse(Path::new("t.toml"), "name = \"t\"\nurdf = 3\n").unwrap_err().to_string();
        assert!(e.starts_with("t.toml:2:"), "{e}");
    }
}
