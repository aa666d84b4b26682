//! `--set key=value` overrides, applied to the parsed TOML document before it
//! is typed (so they are validated like the file itself). Keys are dotted
//! paths with array indices: `plant.kind`, `controller.kp.left_arm[3]`,
//! `trajectory[0].by` (`trajectory.0.by` works too). Values are TOML
//! (`0.5`, `"rapier"`, `[1, 2]`, `true`); a value that is not valid TOML is
//! taken as a string, so `--set plant.kind=reference` works unquoted.
//! `a.x|b.x=1` sets both paths.

use toml::{Table, Value};

/// One `key=value`.
#[derive(Clone, Debug, PartialEq)]
pub struct Set {
    pub path: String,
    pub value: Value,
}

impl Set {
    pub fn parse(arg: &str) -> Result<Set, String> {
        let (k, v) = arg.split_once('=').ok_or_else(|| format!("--set `{arg}`: expected key=value"))?;
        let k = k.trim();
        if k.is_empty() {
            return Err(format!("--set `{arg}`: empty key"));
        }
        Ok(Set { path: k.to_string(), value: parse_value(v.trim()) })
    }

    /// `key=value` as it would be written on the command line.
    pub fn display(&self) -> String {
        format!("{}={}", self.path, value_str(&self.value))
    }
}

/// A value as written in TOML (strings without quotes when plain).
pub fn value_str(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

fn parse_value(v: &str) -> Value {
    let doc = format!("v = {v}");
    match doc.parse::<Table>() {
        Ok(mut t) => t.remove("v").unwrap_or(Value::String(v.to_string())),
        Err(_) => Value::String(v.to_string()),
    }
}

#[derive(Debug)]
enum Seg {
    Key(String),
    Index(usize),
}

fn segments(path: &str) -> Result<Vec<Seg>, String> {
    let mut out = Vec::new();
    for part in path.split('.') {
        let (name, rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if !name.is_empty() {
            match name.parse::<usize>() {
                Ok(i) if !out.is_empty() => out.push(Seg::Index(i)),
                _ => out.push(Seg::Key(name.to_string())),
            }
        } else if rest.is_empty() {
            return Err(format!("--set `{path}`: empty path component"));
        }
        let mut r = rest;
        while let Some(stripped) = r.strip_prefix('[') {
            let end = stripped.find(']').ok_or_else(|| format!("--set `{path}`: missing `]`"))?;
            let i = stripped[..end].parse::<usize>().map_err(|_| format!("--set `{path}`: bad index"))?;
            out.push(Seg::Index(i));
            r = &stripped[end + 1..];
        }
        if !r.is_empty() {
            return Err(format!("--set `{path}`: unexpected `{r}`"));
        }
    }
    Ok(out)
}

/// Apply one override; intermediate tables are created, arrays must have the
/// index. A key of several paths joined by `|` sets each of them to the value
/// (a sweep that varies `truth.x` and `belief.x` together).
pub fn apply(doc: &mut Table, set: &Set) -> Result<(), String> {
    if set.path.contains('|') {
        for path in set.path.split('|') {
            apply(doc, &Set { path: path.trim().to_string(), value: set.value.clone() })?;
        }
        return Ok(());
    }
    let segs = segments(&set.path)?;
    let Some((Seg::Key(first), rest)) = segs.split_first() else {
        return Err(format!("--set `{}`: must start with a key", set.path));
    };
    let mut cur: &mut Value = doc.entry(first.clone()).or_insert_with(|| Value::Table(Table::new()));
    for seg in rest {
        cur = match seg {
            Seg::Key(k) => match cur {
                Value::Table(t) => t.entry(k.clone()).or_insert_with(|| Value::Table(Table::new())),
                _ => return Err(format!("--set `{}`: `{k}` is inside a value that is not a table", set.path)),
            },
            Seg::Index(i) => match cur {
                Value::Array(a) => {
                    let len = a.len();
                    a.get_mut(*i)
                        .ok_or_else(|| format!("--set `{}`: index {i} out of range (length {len})", set.path))?
                }
                _ => return Err(format!("--set `{}`: index [{i}] into a value that is not an array", set.path)),
            },
        };
    }
    *cur = set.value.clone();
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sets_nested_and_indexed() {
        let mut t: Table = "[plant]\nkind = \"rapier\"\n[[trajectory]]\nby = 1.0\n".parse().unwrap();
        apply(&mut t, &Set::parse("plant.kind=reference").unwrap()).unwrap();
        apply(&mut t, &Set::parse("trajectory[0].by=2.5").unwrap()).unwrap();
        apply(&mut t, &Set::parse("trajectory.0.unit=deg").unwrap()).unwrap();
        apply(&mut t, &Set::parse("controller.kp_scale.left_arm=0.1").unwrap()).unwrap();
        assert_eq!(t["plant"]["kind"].as_str(), Some("reference"));
        assert_eq!(t["trajectory"][0]["by"].as_float(), Some(2.5));
        assert_eq!(t["trajectory"][0]["unit"].as_str(), Some("deg"));
        assert_eq!(t["controller"]["kp_scale"]["left_arm"].as_float(), Some(0.1));
        assert!(apply(&mut t, &Set::parse("trajectory[3].by=1").unwrap()).is_err());
        assert!(Set::parse("novalue").is_err());
        apply(&mut t, &Set::parse("truth.mass_scale|belief.mass_scale=1.1").unwrap()).unwrap();
        assert_eq!((t["truth"]["mass_scale"].as_float(), t["belief"]["mass_scale"].as_float()), (Some(1.1), Some(1.1)));
    }
}
