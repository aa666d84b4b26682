//! Typed errors for model loading. Every variant names the file and the
//! element at fault, with the line (and column) where the file has it;
//! nothing in model loading panics on bad input.
//!
//! Loading collects every independent problem it finds (all bad inertias,
//! all unknown names, ...) into one [`ModelErrors`], printed one per line,
//! so a user fixes a URDF in one pass instead of one run per error.

use std::fmt;
use std::path::{Path, PathBuf};

/// Where an error is: a file and, when known, the 1-based line and column.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Location {
    pub file: PathBuf,
    pub line: Option<u32>,
    pub column: Option<u32>,
}

impl Location {
    /// The whole file (no position known).
    pub fn file(file: impl AsRef<Path>) -> Location {
        Location { file: file.as_ref().to_path_buf(), line: None, column: None }
    }
    /// A line and column in a file.
    pub fn at(file: impl AsRef<Path>, line: usize, column: usize) -> Location {
        let n = |x: usize| Some(u32::try_from(x).unwrap_or(u32::MAX));
        Location { file: file.as_ref().to_path_buf(), line: n(line), column: n(column) }
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
            if let Some(c) = self.column {
                write!(f, ":{c}")?;
            }
        }
        Ok(())
    }
}

#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error("{at}: cannot read: {source}")]
    Io {
        at: Location,
        #[source]
        source: std::io::Error,
    },
    #[error("{at}: not a valid URDF: {message}")]
    UrdfParse { at: Location, message: String },
    #[error("{at}: not a valid robot variant: {message}")]
    VariantParse { at: Location, message: String },
    #[error("{at}: joint `{joint}`: {message}")]
    Joint { at: Location, joint: String, message: String },
    #[error("{at}: link `{link}`: {message}")]
    Link { at: Location, link: String, message: String },
    #[error("{at}: the kinematic tree has {count} roots ({roots}); exactly one link must have no parent")]
    Roots { at: Location, count: usize, roots: String },
    #[error("{at}: kinematic loop: link `{link}` is the child of more than one joint")]
    Loop { at: Location, link: String },
    #[error("{at}: link `{link}`: inertia is not positive definite (eigenvalues {}){detail}", crate::inertia_check::moments(.eigenvalues))]
    InertiaNotPositive { at: Location, link: String, eigenvalues: [f64; 3], detail: String },
    #[error("{at}: link `{link}`: principal moments {} violate the triangle inequality{detail}", crate::inertia_check::moments(.moments))]
    InertiaTriangle { at: Location, link: String, moments: [f64; 3], detail: String },
    /// A moving body (a joint's child link with the links fixed to it) whose
    /// merged mass or inertia the plants cannot simulate.
    #[error("{at}: joint `{joint}`: the body it moves ({links}) has {message}")]
    BodyInertia { at: Location, joint: String, links: String, message: String },
    #[error("{at}: {field}: unknown joint `{joint}`{hint}")]
    UnknownJoint { at: Location, field: String, joint: String, hint: String },
    #[error("{at}: {field}: unknown link `{link}`{hint}")]
    UnknownLink { at: Location, field: String, link: String, hint: String },
    #[error("{at}: {field}: {message}")]
    Variant { at: Location, field: String, message: String },
    /// A problem with the parameter overrides (they come from a scenario, not a file).
    #[error("overrides: {0}")]
    Overrides(FieldError),
    #[error("unknown group `{group}`{hint}")]
    UnknownGroup { group: String, hint: String },
    #[error("partition: {message}")]
    Partition { message: String },
}

/// Every error of one load, in the order found (file order within a file).
#[derive(Debug)]
pub struct ModelErrors(pub Vec<ModelError>);

impl ModelErrors {
    pub fn iter(&self) -> std::slice::Iter<'_, ModelError> {
        self.0.iter()
    }
    pub fn len(&self) -> usize {
        self.0.len()
    }
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

impl From<ModelError> for ModelErrors {
    fn from(e: ModelError) -> ModelErrors {
        ModelErrors(vec![e])
    }
}

impl From<Vec<ModelError>> for ModelErrors {
    fn from(v: Vec<ModelError>) -> ModelErrors {
        ModelErrors(v)
    }
}

impl fmt::Display for ModelErrors {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write_lines(f, &self.0)
    }
}

/// Each item on its own line (no trailing newline): how a list of errors prints.
pub fn write_lines<T: fmt::Display>(f: &mut fmt::Formatter<'_>, items: &[T]) -> fmt::Result {
    for (i, e) in items.iter().enumerate() {
        if i > 0 {
            writeln!(f)?;
        }
        write!(f, "{e}")?;
    }
    Ok(())
}

impl std::error::Error for ModelErrors {}

impl IntoIterator for ModelErrors {
    type Item = ModelError;
    type IntoIter = std::vec::IntoIter<ModelError>;
    fn into_iter(self) -> Self::IntoIter {
        self.0.into_iter()
    }
}

/// A problem with one field of a configuration: the field's path relative to
/// the configuration's root (e.g. `kd.zeta`, `payloads[0].mass`), what is
/// wrong, what was expected and an optional hint. Library validators return
/// these; the harness locates them in the user's file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FieldError {
    pub field: String,
    pub message: String,
    pub expected: Option<String>,
    pub hint: Option<String>,
}

impl FieldError {
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> FieldError {
        FieldError { field: field.into(), message: message.into(), expected: None, hint: None }
    }
    pub fn expected(mut self, e: impl Into<String>) -> FieldError {
        self.expected = Some(e.into());
        self
    }
    pub fn hint(mut self, h: Option<String>) -> FieldError {
        self.hint = h;
        self
    }
    /// The same error under a parent path: `kd.zeta` under `controller` is `controller.kd.zeta`.
    pub fn under(mut self, parent: &str) -> FieldError {
        if !parent.is_empty() {
            self.field = if self.field.is_empty() {
                parent.to_string()
            } else if self.field.starts_with('[') {
                format!("{parent}{}", self.field)
            } else {
                format!("{parent}.{}", self.field)
            };
        }
        self
    }
}

impl std::fmt::Display for FieldError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.field, self.message)?;
        if let Some(e) = &self.expected {
            write!(f, " (expected {e})")?;
        }
        if let Some(h) = &self.hint {
            write!(f, " ({h})")?;
        }
        Ok(())
    }
}

/// The largest magnitude of a number of a model (URDF lengths, masses,
/// inertias; variant gravity, springs, poses; overrides), in SI units. No
/// robot comes near it (1e9 kg, 1e9 m); well below it the dynamics cannot
/// overflow (products of three such numbers summed over a tree stay near
/// 1e30), and a number beyond it is a unit slip or a corrupted file.
pub const MAX_MAGNITUDE: f64 = 1e9;

/// `x` is finite and `|x| ≤ MAX_MAGNITUDE`.
pub fn in_range(x: f64) -> bool {
    x.is_finite() && x.abs() <= MAX_MAGNITUDE
}

/// "did you mean `x`?" for the closest candidate within a third of the name's
/// length (at least 2 edits), or None. The one did-you-mean of the project.
pub fn did_you_mean<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<String> {
    // At most a third of the name (2 for short names), and never every
    // character: `zz` is not a slip for `a`.
    let n = name.chars().count();
    let limit = (n / 3).max(2).min(n.saturating_sub(1));
    candidates
        .into_iter()
        .map(|c| (edit_distance(name, c), c))
        .filter(|(d, _)| *d <= limit)
        .min()
        .map(|(_, c)| format!("did you mean `{c}`?"))
}

/// "one of `a`, `b`, `c`" (at most 12 shown): the project's list of alternatives in messages.
pub fn one_of<'a>(candidates: impl IntoIterator<Item = &'a str>) -> String {
    let all: Vec<&str> = candidates.into_iter().collect();
    let shown: Vec<String> = all.iter().take(12).map(|c| format!("`{c}`")).collect();
    let more = if all.len() > 12 { format!(" (and {} more)", all.len() - 12) } else { String::new() };
    format!("one of {}{more}", shown.join(", "))
}

/// [`did_you_mean`] as a message suffix: " (did you mean `x`?)" or "".
pub fn hint_suffix<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> String {
    did_you_mean(name, candidates).map(|h| format!(" ({h})")).unwrap_or_default()
}

/// Levenshtein distance.
pub fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut cur = vec![0; b.len() + 1];
    for (i, ca) in a.chars().enumerate() {
        cur[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != *cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn did_you_mean_offers_slips_not_strangers() {
        let names = ["a", "d", "base_pitch", "right_elbow"];
        assert_eq!(did_you_mean("dd", names).as_deref(), Some("did you mean `d`?"));
        assert_eq!(did_you_mean("base_pich", names).as_deref(), Some("did you mean `base_pitch`?"));
        assert_eq!(did_you_mean("rigth_elbow", names).as_deref(), Some("did you mean `right_elbow`?"));
        // Every character different is no slip, however short the names.
        assert_eq!(did_you_mean("zz", names), None);
        assert_eq!(did_you_mean("x", names), None);
        assert_eq!(did_you_mean("torso", names), None);
    }
}
