//! The generated parts of docs/spec-format.md: the defaults table (from the
//! JSON Schema, so every default is defined once, in the types) and the
//! signals table (from the signal table in [`crate::trace`]). `cargo xtask
//! schema` rewrites them between their markers; a test fails when the
//! committed document is stale.

use serde_json::Value;

/// Markers around a generated region: `<!-- generated: NAME -->` … `<!-- end generated -->`.
fn markers(name: &str) -> (String, &'static str) {
    (format!("<!-- generated: {name} (cargo xtask schema) -->\n"), "<!-- end generated -->")
}

/// The document with its generated regions replaced; errors name a missing marker.
pub fn regenerate(doc: &str) -> Result<String, String> {
    let mut out = doc.to_string();
    for (name, body) in [("defaults", defaults_table()), ("signals", crate::trace::signals_doc_table())] {
        let (open, close) = markers(name);
        let a = out.find(&open).ok_or_else(|| format!("no `{}` marker", open.trim()))? + open.len();
        let b = a + out[a..].find(close).ok_or_else(|| format!("no `{close}` after `{}`", open.trim()))?;
        out.replace_range(a..b, &body);
    }
    Ok(out)
}

/// Every field with a default: `| field | default | meaning |`.
pub fn defaults_table() -> String {
    let schema: Value = serde_json::from_str(&crate::spec::json_schema()).expect("the schema is JSON");
    let mut rows = Vec::new();
    walk(&schema, &schema, "", &mut rows);
    // [truth] and [belief] are the same table: one row each field.
    rows.retain(|(p, _, _)| !p.starts_with("belief."));
    for (p, _, _) in rows.iter_mut() {
        if let Some(rest) = p.strip_prefix("truth.") {
            *p = format!("truth|belief.{rest}");
        }
    }
    let mut s = String::from("| field | default | meaning |\n|---|---|---|\n");
    for (path, default, meaning) in rows {
        let path = match path.strip_prefix("truth|belief.") {
            Some(rest) => format!("`truth.{rest}`, `belief.{rest}`"),
            None => format!("`{path}`"),
        };
        s.push_str(&format!("| {path} | `{default}` | {meaning} |\n"));
    }
    s
}

fn resolve<'a>(root: &'a Value, v: &'a Value) -> &'a Value {
    match v.get("$ref").and_then(Value::as_str).and_then(|r| r.strip_prefix("#/$defs/")) {
        Some(name) => &root["$defs"][name],
        None => v,
    }
}

/// The first sentence of a description, on one line.
fn first_sentence(d: &str) -> String {
    let one = d.split_whitespace().collect::<Vec<_>>().join(" ");
    let mut from = 0;
    while let Some(i) = one[from..].find(". ").map(|i| from + i) {
        let before = &one[..i];
        if !(before.ends_with("e.g") || before.ends_with("i.e") || before.ends_with("cf")) {
            return one[..=i].to_string();
        }
        from = i + 2;
    }
    one
}

fn walk(root: &Value, v: &Value, prefix: &str, rows: &mut Vec<(String, String, String)>) {
    let v = resolve(root, v);
    let Some(props) = v.get("properties").and_then(Value::as_object) else { return };
    for (k, p) in props {
        let path = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        let target = resolve(root, p);
        if let Some(d) = p.get("default") {
            let meaning =
                p.get("description").or_else(|| target.get("description")).and_then(Value::as_str).unwrap_or("");
            let shown = match d {
                Value::Null => "none".to_string(),
                other => other.to_string(),
            };
            // An object default (a whole table) is described by its fields' rows.
            if !d.is_object() {
                rows.push((path.clone(), shown, first_sentence(meaning)));
            }
        }
        walk(root, p, &path, rows);
        if let Some(items) = p.get("items") {
            walk(root, items, &format!("{path}[]"), rows);
        }
        for alt in p.get("anyOf").and_then(Value::as_array).into_iter().flatten() {
            walk(root, alt, &path, rows);
        }
    }
}
