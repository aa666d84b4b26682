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

/// ", did you mean `x`?" for the closest candidate by edit distance, or "".
pub fn did_you_mean<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> String {
    let mut best: Option<(usize, &str)> = None;
    for c in candidates {
        let d = edit_distance(name, c);
        if best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, c));
        }
    }
    match best {
        Some((d, c)) if d <= (name.len().max(3) / 3).max(2) => format!(" (did you mean `{c}`?)"),
        _ => String::new(),
    }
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
