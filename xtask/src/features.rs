//! CI's `features` step: `cargo xtask` (which resolves features for xtask
//! alone) and `cargo test --workspace` (which adds the features its
//! dev-dependencies turn on) must resolve every crate they share alike, or
//! the README's two commands compile nalgebra, parry, rapier, the harness and
//! the proc-macros twice (on CI's 2 cores the test step took 297 s against
//! 174 s once they agreed). xtask/Cargo.toml's feature-unification block
//! turns those features on in xtask too; this step fails, naming the line to
//! add, when a dependency change makes the two drift apart.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::process::Command;

/// Whether a crate is compiled for the target or for the host (a build
/// script's or a proc-macro's dependency): resolver 2 resolves the two apart.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Context {
    Target,
    Host,
}

/// Resolved features of each `(package with version, context)`: resolver 2
/// gives one set per package and context, and [`parse_tree`] says so when
/// the tree shows two.
pub type Resolved = BTreeMap<(String, Context), BTreeSet<String>>;

/// Parses `cargo tree --no-dedupe -f '{p} [{f}]'` (indented, edge kinds
/// shown as `[build-dependencies]` / `[dev-dependencies]` headers): a node
/// is a host one when an ancestor is a proc-macro or it sits under a
/// `[build-dependencies]` header.
pub fn parse_tree(out: &str) -> Result<Resolved, String> {
    let mut resolved = Resolved::new();
    // (depth, whether this entry's children are host ones)
    let mut stack: Vec<(usize, bool)> = Vec::new();
    for line in out.lines() {
        if line.trim().is_empty() {
            stack.clear();
            continue;
        }
        let chars: Vec<char> = line.chars().collect();
        let mut depth = 0;
        while chars.len() >= 4 * (depth + 1) {
            let cell: String = chars[4 * depth..4 * (depth + 1)].iter().collect();
            if matches!(cell.as_str(), "│   " | "    " | "├── " | "└── ") {
                depth += 1;
            } else {
                break;
            }
        }
        let body: String = chars[4 * depth..].iter().collect::<String>().trim().to_string();
        while stack.last().is_some_and(|&(d, _)| d >= depth) {
            stack.pop();
        }
        let parent_host = stack.last().is_some_and(|&(_, h)| h);
        if body.starts_with('[') {
            stack.push((depth, parent_host || body == "[build-dependencies]"));
            continue;
        }
        let body = body.trim_end_matches(" (*)");
        let (head, features) = body
            .strip_suffix(']')
            .and_then(|b| b.rsplit_once(" ["))
            .ok_or_else(|| format!("cargo tree: expected `name vX [features]`, found `{body}`"))?;
        let mut words = head.split_whitespace();
        let (Some(name), Some(version)) = (words.next(), words.next()) else {
            return Err(format!("cargo tree: expected `name vX`, found `{head}`"));
        };
        let context = if parent_host { Context::Host } else { Context::Target };
        let set = features.split(',').filter(|f| !f.is_empty()).map(str::to_string).collect();
        let key = (format!("{name} {version}"), context);
        if let Some(seen) = resolved.get(&key).filter(|seen| **seen != set) {
            return Err(format!(
                "cargo tree: {} ({context:?}) shows two feature sets, {seen:?} and {set:?}; expected one",
                key.0
            ));
        }
        resolved.insert(key, set);
        let proc_macro = words.any(|w| w == "(proc-macro)");
        stack.push((depth, parent_host || proc_macro));
    }
    Ok(resolved)
}

fn tree(root: &Path, select: &[&str], edges: &str) -> Result<Resolved, String> {
    let mut args = vec!["tree", "--locked", "--no-dedupe", "--target", "host-tuple", "-e", edges, "-f", "{p} [{f}]"];
    args.extend_from_slice(select);
    let line = format!("cargo {}", args.join(" "));
    let out = Command::new("cargo").args(&args).current_dir(root).output().map_err(|e| format!("{line}: {e}"))?;
    if !out.status.success() {
        return Err(format!("`{line}` failed: {}", String::from_utf8_lossy(&out.stderr).trim()));
    }
    parse_tree(&String::from_utf8_lossy(&out.stdout))
}

/// The crates xtask's build shares with the workspace's test build whose
/// features differ, each as the line that would unify it.
pub fn drift(xtask: &Resolved, workspace: &Resolved) -> Vec<String> {
    let mut lines = Vec::new();
    for ((package, context), features) in xtask {
        let Some(wanted) = workspace.get(&(package.clone(), *context)) else { continue };
        if wanted == features {
            continue;
        }
        let missing: Vec<&str> = wanted.difference(features).map(String::as_str).collect();
        let section = if *context == Context::Host { "[build-dependencies]" } else { "[dependencies]" };
        let list = |set: &BTreeSet<String>| set.iter().map(String::as_str).collect::<Vec<_>>().join(",");
        lines.push(format!(
            "{package} ({context:?}): xtask resolves [{}], the workspace's tests [{}]; add to xtask/Cargo.toml's \
             {section}: features = {missing:?}",
            list(features),
            list(wanted),
        ));
    }
    lines
}

/// CI's `features` step.
pub fn check(root: &Path) -> Result<(), String> {
    let xtask = tree(root, &["-p", "xtask"], "normal,build")?;
    let workspace = tree(root, &["--workspace"], "normal,build,dev")?;
    let lines = drift(&xtask, &workspace);
    if lines.is_empty() {
        let shared = xtask.keys().filter(|k| workspace.contains_key(*k)).count();
        println!("xtask and the workspace's tests resolve all {shared} shared crates alike");
        Ok(())
    } else {
        Err(format!(
            "{} crates would be compiled twice (once for `cargo xtask`, once for `cargo test --workspace`):\n  {}",
            lines.len(),
            lines.join("\n  ")
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const XTASK: &str = "\
xtask v0.1.0 (/w/xtask) []
├── either v1.19.0 []
├── serde v1.0.230 [derive,std]
│   └── serde_derive v1.0.230 (proc-macro) []
│       └── syn v3.0.10 [full]
└── mcap v0.26.0 [zstd]
    [build-dependencies]
    └── cc v1.2.0 []
        └── either v1.19.0 [std]
";

    #[test]
    fn nodes_under_proc_macros_and_build_dependencies_are_host_ones() {
        let r = parse_tree(XTASK).unwrap();
        let get = |p: &str, c| r.get(&(p.to_string(), c)).map(|s| s.iter().cloned().collect::<Vec<_>>().join(","));
        assert_eq!(get("either v1.19.0", Context::Target).as_deref(), Some(""));
        assert_eq!(get("either v1.19.0", Context::Host).as_deref(), Some("std"));
        assert_eq!(get("syn v3.0.10", Context::Host).as_deref(), Some("full"));
        assert_eq!(get("syn v3.0.10", Context::Target), None);
        assert_eq!(get("serde_derive v1.0.230", Context::Target).as_deref(), Some(""));
        assert_eq!(get("cc v1.2.0", Context::Host).as_deref(), Some(""));
        assert_eq!(get("mcap v0.26.0", Context::Target).as_deref(), Some("zstd"));
    }

    #[test]
    fn drift_names_the_missing_features_and_the_section() {
        let x = parse_tree(XTASK).unwrap();
        let w = parse_tree(&XTASK.replace("syn v3.0.10 [full]", "syn v3.0.10 [fold,full]")).unwrap();
        let lines = drift(&x, &w);
        assert_eq!(lines.len(), 1, "{lines:?}");
        assert!(lines[0].starts_with("syn v3.0.10 (Host)"), "{}", lines[0]);
        assert!(lines[0].contains("[build-dependencies]: features = [\"fold\"]"), "{}", lines[0]);
        assert!(drift(&x, &x).is_empty());
    }

    #[test]
    fn a_line_that_is_not_a_package_is_an_error() {
        let e = parse_tree("xtask v0.1.0 (/w/xtask) []\n└── garbage\n").unwrap_err();
        assert!(e.contains("`garbage`"), "{e}");
    }

    #[test]
    fn two_feature_sets_in_one_context_are_an_error() {
        let e =
            parse_tree("xtask v0.1.0 (/w/xtask) []\n├── either v1.19.0 []\n└── either v1.19.0 [std]\n").unwrap_err();
        assert!(e.contains("either v1.19.0 (Target) shows two feature sets"), "{e}");
    }
}
