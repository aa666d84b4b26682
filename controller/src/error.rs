//! Typed errors for model loading. Every variant names the file and the
//! element at fault; nothing in model loading panics on bad input.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error("{file}: cannot read: {source}")]
    Io {
        file: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{file}: not a valid URDF: {message}")]
    UrdfParse { file: PathBuf, message: String },
    #[error("{file}: not a valid robot variant: {message}")]
    VariantParse { file: PathBuf, message: String },
    #[error("{file}: joint `{joint}`: {message}")]
    Joint { file: PathBuf, joint: String, message: String },
    #[error("{file}: link `{link}`: {message}")]
    Link { file: PathBuf, link: String, message: String },
    #[error("{file}: the kinematic tree has {count} roots ({roots}); exactly one link must have no parent")]
    Roots { file: PathBuf, count: usize, roots: String },
    #[error("{file}: kinematic loop: link `{link}` is the child of more than one joint")]
    Loop { file: PathBuf, link: String },
    #[error("{file}: link `{link}`: inertia is not positive definite (eigenvalues {eigenvalues:?})")]
    InertiaNotPositive { file: PathBuf, link: String, eigenvalues: [f64; 3] },
    #[error("{file}: link `{link}`: principal moments {moments:?} violate the triangle inequality")]
    InertiaTriangle { file: PathBuf, link: String, moments: [f64; 3] },
    #[error("{file}: {field}: unknown joint `{joint}`{hint}")]
    UnknownJoint { file: PathBuf, field: String, joint: String, hint: String },
    #[error("{file}: {field}: unknown link `{link}`{hint}")]
    UnknownLink { file: PathBuf, field: String, link: String, hint: String },
    #[error("{file}: {field}: {message}")]
    Variant { file: PathBuf, field: String, message: String },
    #[error("unknown group `{group}`{hint}")]
    UnknownGroup { group: String, hint: String },
    #[error("partition: {message}")]
    Partition { message: String },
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

/// "did you mean `x`?" for the closest candidate within a third of the name's
/// length (at least 2 edits), or None. The one did-you-mean of the project.
pub fn did_you_mean<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<String> {
    let limit = (name.chars().count() / 3).max(2);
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
