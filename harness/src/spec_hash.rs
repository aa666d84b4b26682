//! The hash of what changes a scenario's numbers (goldens and results
//! record it; editing a description changes nothing, editing a URDF does).

use std::fmt::Write as _;
use std::path::Path;

/// The hash of what changes a scenario's numbers: the resolved spec without
/// its name, description and tags (comments are never in it), and the
/// robot's variant file and URDF, both without comments or formatting.
/// FNV-1a 64, hex.
pub fn spec_hash(spec: &crate::spec::Spec, variant: &Path, urdf: &Path) -> String {
    let mut s = spec.clone();
    s.scenario.name.clear();
    s.scenario.description.clear();
    s.scenario.tags.clear();
    let mut text = serde_json::to_string(&s).unwrap_or_default();
    let variant_text = std::fs::read_to_string(variant).unwrap_or_default();
    text.push_str("\0variant\0");
    match variant_text.parse::<toml::Table>() {
        Ok(t) => text.push_str(&toml::to_string(&t).unwrap_or(variant_text)),
        Err(_) => text.push_str(&variant_text),
    }
    let urdf_text = std::fs::read_to_string(urdf).unwrap_or_default();
    text.push_str("\0urdf\0");
    match roxmltree::Document::parse(&urdf_text) {
        Ok(doc) => canonical_xml(doc.root_element(), &mut text),
        Err(_) => text.push_str(&urdf_text),
    }
    fnv1a(&text)
}

/// Elements, sorted attributes and trimmed text; no comments, no formatting.
fn canonical_xml(node: roxmltree::Node, out: &mut String) {
    if node.is_text() {
        let t = node.text().unwrap_or("").trim();
        if !t.is_empty() {
            out.push_str(t);
        }
        return;
    }
    if !node.is_element() {
        return;
    }
    let name = node.tag_name().name();
    let mut attrs: Vec<(&str, &str)> = node.attributes().map(|a| (a.name(), a.value())).collect();
    attrs.sort();
    let _ = write!(out, "<{name}");
    for (k, v) in attrs {
        let _ = write!(out, " {k}={v:?}");
    }
    out.push('>');
    for c in node.children() {
        canonical_xml(c, out);
    }
    let _ = write!(out, "</{name}>");
}

fn fnv1a(s: &str) -> String {
    let mut h: u64 = 0xcbf29ce484222325;
    for b in s.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    format!("{h:016x}")
}
