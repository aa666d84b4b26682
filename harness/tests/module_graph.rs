//! The harness's modules form no cycle (issue 9): module A depends on B when
//! A's code (not its comments, not its tests) names `crate::B`. A cycle is
//! reported with its path.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// Module name → the modules it names.
fn graph() -> BTreeMap<String, BTreeSet<String>> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    for e in std::fs::read_dir(&src).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "rs") {
            files.push((p.file_stem().unwrap().to_string_lossy().to_string(), p));
        } else if p.join("mod.rs").is_file() {
            files.push((p.file_name().unwrap().to_string_lossy().to_string(), p.join("mod.rs")));
        }
    }
    let mut g = BTreeMap::new();
    for (name, path) in files.into_iter().filter(|(n, _)| n != "lib") {
        let text = std::fs::read_to_string(&path).unwrap();
        let code = text.split("#[cfg(test)]").next().unwrap_or("");
        let mut deps = BTreeSet::new();
        for line in code.lines().filter(|l| !l.trim_start().starts_with("//")) {
            for part in line.split("crate::").skip(1) {
                let m: String = part.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
                if !m.is_empty() && m != name {
                    deps.insert(m);
                }
            }
        }
        g.insert(name, deps);
    }
    g
}

fn find_cycle(g: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        u: &str,
        g: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        path: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        state.insert(u.to_string(), 1);
        path.push(u.to_string());
        for v in g[u].iter().filter(|v| g.contains_key(*v)) {
            match state.get(v) {
                Some(1) => {
                    let start = path.iter().position(|x| x == v).unwrap();
                    let mut cycle = path[start..].to_vec();
                    cycle.push(v.clone());
                    return Some(cycle);
                }
                Some(_) => {}
                None => {
                    if let Some(c) = visit(v, g, state, path) {
                        return Some(c);
                    }
                }
            }
        }
        path.pop();
        state.insert(u.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for u in g.keys() {
        if !state.contains_key(u) {
            if let Some(c) = visit(u, g, &mut state, &mut Vec::new()) {
                return Some(c);
            }
        }
    }
    None
}

#[test]
fn the_harness_modules_form_no_cycle() {
    let g = graph();
    assert!(g.len() > 20 && g["runner"].contains("stream"), "the graph was not read: {g:?}");
    if let Some(c) = find_cycle(&g) {
        panic!("module cycle: {}", c.join(" → "));
    }
}

#[test]
fn a_cycle_is_found() {
    let mut g = BTreeMap::new();
    g.insert("a".to_string(), BTreeSet::from(["b".to_string()]));
    g.insert("b".to_string(), BTreeSet::from(["c".to_string()]));
    g.insert("c".to_string(), BTreeSet::from(["a".to_string()]));
    assert_eq!(find_cycle(&g), Some(vec!["a".into(), "b".into(), "c".into(), "a".into()]));
    g.get_mut("c").unwrap().clear();
    assert_eq!(find_cycle(&g), None);
}
