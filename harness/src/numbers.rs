//! The one rule for numbers in a scenario file: every float is finite and
//! within ±1e9 ([`rns_controller::error::MAX_MAGNITUDE`], the models' bound).
//!
//! TOML allows `nan`, `inf` and `-inf`, and serde takes them into any `f64`
//! field. No field of a spec has a use for them (a bound, a gain, a time, a
//! scale, gravity, a law's parameter), so validation checks the document
//! before it is typed, every `--set` value and every sweep case's value, and
//! a field added later is covered without a line of its own. No field needs
//! a magnitude beyond 1e9 in its SI unit either (a gain, a mass, a time);
//! one there is a unit slip, and products of such numbers overflow. Ranges
//! that depend on the field are checked by the field's own step.

use toml::{Table, Value};

/// (field path, value) of every non-finite float under `path` (`a.b[2].c`,
/// the paths of [`crate::diagnostic::Source`]), in key order.
pub fn out_of_range(v: &Value, path: &str) -> Vec<(String, f64)> {
    let mut out = Vec::new();
    walk(v, path, &mut out);
    out
}

/// [`out_of_range`] over a whole document.
pub fn out_of_range_in_table(t: &Table) -> Vec<(String, f64)> {
    let mut out = Vec::new();
    walk_table(t, "", &mut out);
    out
}

fn walk_table(t: &Table, prefix: &str, out: &mut Vec<(String, f64)>) {
    for (k, v) in t {
        let path = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        walk(v, &path, out);
    }
}

fn walk(v: &Value, path: &str, out: &mut Vec<(String, f64)>) {
    match v {
        Value::Float(x) if !rns_controller::error::in_range(*x) => out.push((path.to_string(), *x)),
        Value::Table(t) => walk_table(t, path, out),
        Value::Array(a) => {
            for (i, item) in a.iter().enumerate() {
                walk(item, &format!("{path}[{i}]"), out);
            }
        }
        _ => {}
    }
}

/// The message of a number out of range.
pub fn message(x: f64) -> String {
    if x.is_finite() {
        format!("{x:e} is beyond ±{:e}", rns_controller::error::MAX_MAGNITUDE)
    } else {
        format!("{x} is not a finite number")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_every_out_of_range_float_with_its_path() {
        let t: Table =
            "a = nan\nb = [1.0, inf]\n[c]\nd = { e = -inf, f = 2 }\n[[g]]\nh = 1e308\ni = 1e9\n".parse().unwrap();
        let found: Vec<String> = out_of_range_in_table(&t).into_iter().map(|(p, x)| format!("{p}={x:e}")).collect();
        assert_eq!(found, ["a=NaN", "b[1]=inf", "c.d.e=-inf", "g[0].h=1e308"]);
        assert_eq!(message(1e308), "1e308 is beyond ±1e9");
        assert!(out_of_range(&Value::Float(1.0), "x").is_empty());
    }
}
