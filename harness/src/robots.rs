//! Where robot variants are found: the one resolver of robot names and
//! paths, used by specs (relative to the spec file) and by the command line
//! (relative to the working directory).

use std::path::{Path, PathBuf};

/// A robot name (`justin` → the nearest `models/justin.toml` in `dir` or a
/// folder above it) or a path to a variant file (relative to `dir`).
pub fn resolve(dir: &Path, robot: &str) -> PathBuf {
    if !is_name(robot) {
        return dir.join(robot);
    }
    let start = absolute(dir);
    let mut cur = Some(start.as_path());
    while let Some(d) = cur {
        let cand = d.join("models").join(format!("{robot}.toml"));
        if cand.exists() {
            return cand;
        }
        cur = d.parent();
    }
    dir.join("models").join(format!("{robot}.toml"))
}

/// Whether `robot` is a variant name (`justin`: looked up in models/) rather
/// than a path (an extension or a folder in it).
pub fn is_name(robot: &str) -> bool {
    let p = Path::new(robot);
    p.extension().is_none() && p.components().count() == 1
}

/// The variant names in the nearest `models/` folder at or above `dir`.
pub fn known(dir: &Path) -> Vec<String> {
    let start = absolute(dir);
    let mut cur = Some(start.as_path());
    while let Some(d) = cur {
        if let Ok(rd) = std::fs::read_dir(d.join("models")) {
            let mut v: Vec<String> = rd
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "toml"))
                .filter_map(|p| p.file_stem().and_then(|s| s.to_str()).map(str::to_string))
                .collect();
            v.sort();
            return v;
        }
        cur = d.parent();
    }
    Vec::new()
}

fn absolute(dir: &Path) -> PathBuf {
    let d = if dir.as_os_str().is_empty() { Path::new(".") } else { dir };
    d.canonicalize().unwrap_or_else(|_| d.to_path_buf())
}

/// The folder a spec's relative paths start from.
pub fn spec_dir(spec_file: &Path) -> &Path {
    spec_file.parent().unwrap_or(Path::new("."))
}

/// Ok when `path` and the URDF its variant names resolve, after symlinks,
/// inside `root`; else what is outside (untrusted specs: a spec from a
/// stranger must not pull a file from elsewhere on the machine into the
/// run's logs).
pub fn confined(root: &Path, path: &Path) -> Result<(), String> {
    let root = root.canonicalize().map_err(|e| format!("{}: {e}", root.display()))?;
    let inside = |p: &Path| -> Result<(), String> {
        let real = p.canonicalize().map_err(|e| format!("{}: {e}", p.display()))?;
        if real.starts_with(&root) {
            Ok(())
        } else {
            Err(format!("`{}` resolves to {}, outside the repository {}", p.display(), real.display(), root.display()))
        }
    };
    inside(path)?;
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let urdf =
        text.parse::<toml::Table>().ok().and_then(|t| t.get("urdf").and_then(|u| u.as_str()).map(str::to_string));
    match urdf {
        Some(u) => inside(&path.parent().unwrap_or(Path::new(".")).join(u)),
        // The loader reports a variant without a URDF.
        None => Ok(()),
    }
}
