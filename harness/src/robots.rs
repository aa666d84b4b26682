//! Where robot variants are found: the one resolver of robot names and
//! paths, used by specs (relative to the spec file) and by the command line
//! (relative to the working directory).

use std::path::{Path, PathBuf};

/// A robot name (`justin` → the nearest `models/justin.toml` in `dir` or a
/// folder above it; `testbot/testbot_standing` → its
/// `models/testbot/testbot_standing.toml`) or a path to a variant file
/// (relative to `dir`).
pub fn resolve(dir: &Path, robot: &str) -> PathBuf {
    if !is_name(robot) {
        return dir.join(robot);
    }
    let start = absolute(dir);
    let file = format!("{robot}.toml");
    let mut nearest = None;
    for d in start.ancestors() {
        let models = d.join("models");
        let cand = models.join(&file);
        if cand.exists() {
            return cand;
        }
        if nearest.is_none() && models.is_dir() {
            nearest = Some(cand);
        }
    }
    // Not found: where the nearest models/ folder would hold it (what an
    // error names), else under `dir`.
    nearest.unwrap_or_else(|| dir.join("models").join(file))
}

/// Whether `robot` is a variant name, looked up in models/ (`justin`, or
/// `testbot/testbot_standing` for a variant in a folder of models/), rather
/// than a path: a path has an extension (`../models/justin.toml`), or starts
/// at the root, `.` or `..`.
pub fn is_name(robot: &str) -> bool {
    let p = Path::new(robot);
    !robot.is_empty() && p.extension().is_none() && p.components().all(|c| matches!(c, std::path::Component::Normal(_)))
}

/// The variant names in the nearest `models/` folder at or above `dir`:
/// its `.toml` files, and those in its folders one level down
/// (`testbot/testbot_standing`), sorted.
pub fn known(dir: &Path) -> Vec<String> {
    for d in absolute(dir).ancestors() {
        if let Ok(rd) = std::fs::read_dir(d.join("models")) {
            let mut v = Vec::new();
            for p in rd.filter_map(|e| e.ok().map(|e| e.path())) {
                if p.is_dir() {
                    // A folder whose name is not UTF-8 holds no name a spec
                    // could write.
                    let Some(folder) = p.file_name().and_then(|s| s.to_str()) else { continue };
                    if let Ok(sub) = std::fs::read_dir(&p) {
                        v.extend(
                            sub.filter_map(|e| e.ok().map(|e| e.path()))
                                .filter_map(|p| variant_stem(&p))
                                .map(|s| format!("{folder}/{s}")),
                        );
                    }
                } else {
                    v.extend(variant_stem(&p));
                }
            }
            v.sort();
            return v;
        }
    }
    Vec::new()
}

/// The name of a variant file (`justin` for `justin.toml`), None for any
/// other file.
fn variant_stem(p: &Path) -> Option<String> {
    if p.extension()? != "toml" {
        return None;
    }
    p.file_stem()?.to_str().map(str::to_string)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_name_has_no_extension_and_only_plain_folders() {
        for name in ["justin", "ets7-redundant", "testbot/testbot_standing"] {
            assert!(is_name(name), "{name}");
        }
        for path in ["../models/justin.toml", "justin.toml", "./justin", "../justin", "/models/justin", ""] {
            assert!(!is_name(path), "{path}");
        }
    }

    #[test]
    fn a_name_in_a_folder_of_models_resolves_there_and_is_listed() {
        let specs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../specs");
        let models = specs.join("../models").canonicalize().unwrap();
        assert_eq!(resolve(&specs, "testbot/testbot_standing"), models.join("testbot/testbot_standing.toml"));
        assert_eq!(resolve(&specs, "justin"), models.join("justin.toml"));
        let known = known(&specs);
        for name in ["justin", "planar2", "testbot/testbot_standing", "testbot/testbot_floating"] {
            assert!(known.iter().any(|k| k == name), "{name} not in {known:?}");
        }
        assert!(known.iter().all(|k| resolve(&specs, k).is_file()), "{known:?}");
        assert!(known.windows(2).all(|w| w[0] < w[1]), "{known:?}");
        // A name that is not there: where the nearest models/ would hold it.
        assert_eq!(resolve(&specs, "testbot/nope"), models.join("testbot/nope.toml"));
    }

    /// A folder of models/ whose name is not UTF-8 is skipped (it was listed
    /// as `/stem`, a name no spec can write).
    #[cfg(unix)]
    #[test]
    fn a_folder_named_in_no_utf8_is_not_listed() {
        use std::os::unix::ffi::OsStrExt;
        let dir = tempfile::tempdir().unwrap();
        let models = dir.path().join("models");
        let odd = models.join(std::ffi::OsStr::from_bytes(b"odd\xff"));
        std::fs::create_dir_all(&odd).unwrap();
        std::fs::write(models.join("a.toml"), "").unwrap();
        std::fs::write(odd.join("b.toml"), "").unwrap();
        std::fs::create_dir_all(models.join("fine")).unwrap();
        std::fs::write(models.join("fine/c.toml"), "").unwrap();
        assert_eq!(known(dir.path()), ["a", "fine/c"]);
    }
}
