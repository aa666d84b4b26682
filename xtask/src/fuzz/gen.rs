//! Inputs: the corpora and the mutations drawn from them.
//!
//! An input is a pure function of (seed, index): a ChaCha8 stream seeded
//! from both feeds `arbitrary::Unstructured`, which picks the kind of input,
//! the corpus entry and the structured operations ([`Op`], [`TextOp`],
//! values from [`Num`] and [`Val`]: NaN, ±inf, 0, -0, denormals, huge, the
//! caps ± a hair, words of the corpora). A TOML document that parses is
//! mutated as a document (replace, remove, insert, scale or graft a value at
//! a field path, so the result still parses and reaches validation); one
//! that does not, and every URDF, is mutated as text.

use std::path::{Path, PathBuf};

use arbitrary::{Arbitrary, Unstructured};
use rand::{RngCore, SeedableRng};
use rns_controller::ModelOverrides;
use toml::{Table, Value};

#[allow(dead_code, clippy::all)]
#[path = "../../../controller/tests/corpus/bad_models.rs"]
mod bad_models;

/// One generated input.
#[derive(Clone, Debug)]
pub enum Input {
    /// A spec text (named `file`, for robot names and relative paths) and `--set` strings.
    Spec { file: PathBuf, text: String, sets: Vec<String> },
    /// A robot variant and its URDF, with model overrides.
    Model { urdf_path: PathBuf, urdf: String, variant_path: PathBuf, variant: String, overrides: Box<ModelOverrides> },
    /// A `--set` argument alone.
    Set(String),
}

impl Input {
    /// The input as a person would reproduce it.
    pub fn render(&self) -> String {
        match self {
            Input::Spec { file, text, sets } => {
                let sets: String = sets.iter().map(|s| format!(" --set '{s}'")).collect();
                format!("== spec {} (cargo xtask run <it>{sets})\n{text}", file.display())
            }
            Input::Model { urdf_path, urdf, variant_path, variant, overrides } => format!(
                "== variant {}\n{variant}\n== urdf {}\n{urdf}\n== overrides\n{overrides:?}",
                variant_path.display(),
                urdf_path.display()
            ),
            Input::Set(s) => format!("== --set '{s}'"),
        }
    }
}

/// A variant, its URDF and overrides.
#[derive(Clone, Debug)]
pub struct ModelCase {
    pub urdf_path: PathBuf,
    pub urdf: String,
    pub variant_path: PathBuf,
    pub variant: String,
    pub overrides: ModelOverrides,
}

/// What inputs are made from.
pub struct Corpus {
    /// (file, text): specs/ and harness/tests/bad_specs/.
    pub specs: Vec<(PathBuf, String)>,
    pub models: Vec<ModelCase>,
    /// Keys and string values of every TOML in the corpora (for inserted keys and names).
    pub words: Vec<String>,
    /// Field paths of the specs (for `--set`).
    pub paths: Vec<String>,
}

fn read_dir_toml(dir: &Path) -> Result<Vec<PathBuf>, String> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| format!("{}: {e}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    v.sort();
    Ok(v)
}

impl Corpus {
    pub fn load(root: &Path) -> Result<Corpus, String> {
        let mut specs = Vec::new();
        for dir in [root.join("specs"), root.join("harness/tests/bad_specs")] {
            for f in read_dir_toml(&dir)? {
                let text = std::fs::read_to_string(&f).map_err(|e| format!("{}: {e}", f.display()))?;
                specs.push((f, text));
            }
        }
        let mut models = Vec::new();
        for dir in [root.join("models"), root.join("models/testbot")] {
            for f in read_dir_toml(&dir)? {
                let variant = std::fs::read_to_string(&f).map_err(|e| format!("{}: {e}", f.display()))?;
                let urdf_rel = variant
                    .parse::<Table>()
                    .ok()
                    .and_then(|t| t.get("urdf").and_then(Value::as_str).map(str::to_string))
                    .ok_or_else(|| format!("{}: no urdf", f.display()))?;
                let urdf_path = f.parent().unwrap_or(root).join(urdf_rel);
                let urdf = std::fs::read_to_string(&urdf_path).map_err(|e| format!("{}: {e}", urdf_path.display()))?;
                models.push(ModelCase {
                    urdf_path,
                    urdf,
                    variant_path: f,
                    variant,
                    overrides: ModelOverrides::default(),
                });
            }
        }
        for (_, urdf, variant, overrides) in bad_models::corpus() {
            models.push(ModelCase {
                urdf_path: "t.urdf".into(),
                urdf,
                variant_path: "t.toml".into(),
                variant,
                overrides,
            });
        }
        let mut words = std::collections::BTreeSet::new();
        let mut paths = std::collections::BTreeSet::new();
        for text in specs.iter().map(|(_, t)| t).chain(models.iter().map(|m| &m.variant)) {
            if let Ok(t) = text.parse::<Table>() {
                collect_words(&Value::Table(t.clone()), &mut words);
                for p in leaf_paths(&t) {
                    paths.insert(p.display());
                }
            }
        }
        for m in &models {
            for w in m.urdf.split('"').skip(1).step_by(2).filter(|w| w.len() < 40 && !w.contains(' ')) {
                words.insert(w.to_string());
            }
        }
        Ok(Corpus { specs, models, words: words.into_iter().collect(), paths: paths.into_iter().collect() })
    }
}

fn collect_words(v: &Value, out: &mut std::collections::BTreeSet<String>) {
    match v {
        Value::String(s) if s.len() < 60 => {
            out.insert(s.clone());
        }
        Value::Table(t) => {
            for (k, x) in t {
                out.insert(k.clone());
                collect_words(x, out);
            }
        }
        Value::Array(a) => a.iter().for_each(|x| collect_words(x, out)),
        _ => {}
    }
}

/// A field path inside a TOML document.
#[derive(Clone, Debug, PartialEq)]
enum Seg {
    Key(String),
    Index(usize),
}

#[derive(Clone, Debug, PartialEq)]
struct FieldPath(Vec<Seg>);

impl FieldPath {
    /// As `--set` writes it: `a.b[2].c`.
    fn display(&self) -> String {
        let mut s = String::new();
        for seg in &self.0 {
            match seg {
                Seg::Key(k) if s.is_empty() => s.push_str(k),
                Seg::Key(k) => {
                    s.push('.');
                    s.push_str(k);
                }
                Seg::Index(i) => s.push_str(&format!("[{i}]")),
            }
        }
        s
    }
}

/// Every path to a value (tables and arrays included), in document order.
fn all_paths(t: &Table) -> Vec<FieldPath> {
    let mut out = Vec::new();
    fn walk(v: &Value, at: &mut Vec<Seg>, out: &mut Vec<FieldPath>) {
        out.push(FieldPath(at.clone()));
        match v {
            Value::Table(t) => {
                for (k, x) in t {
                    at.push(Seg::Key(k.clone()));
                    walk(x, at, out);
                    at.pop();
                }
            }
            Value::Array(a) => {
                for (i, x) in a.iter().enumerate() {
                    at.push(Seg::Index(i));
                    walk(x, at, out);
                    at.pop();
                }
            }
            _ => {}
        }
    }
    for (k, v) in t {
        walk(v, &mut vec![Seg::Key(k.clone())], &mut out);
    }
    out
}

fn leaf_paths(t: &Table) -> Vec<FieldPath> {
    all_paths(t).into_iter().filter(|p| get(t, p).is_some_and(|v| !v.is_table() && !v.is_array())).collect()
}

fn get<'a>(t: &'a Table, p: &FieldPath) -> Option<&'a Value> {
    let (Seg::Key(first), rest) = p.0.split_first()? else { return None };
    let mut cur = t.get(first)?;
    for seg in rest {
        cur = match (seg, cur) {
            (Seg::Key(k), Value::Table(t)) => t.get(k)?,
            (Seg::Index(i), Value::Array(a)) => a.get(*i)?,
            _ => return None,
        };
    }
    Some(cur)
}

fn get_mut<'a>(t: &'a mut Table, p: &FieldPath) -> Option<&'a mut Value> {
    let (Seg::Key(first), rest) = p.0.split_first()? else { return None };
    let mut cur = t.get_mut(first)?;
    for seg in rest {
        cur = match (seg, cur) {
            (Seg::Key(k), Value::Table(t)) => t.get_mut(k)?,
            (Seg::Index(i), Value::Array(a)) => a.get_mut(*i)?,
            _ => return None,
        };
    }
    Some(cur)
}

/// Remove the value at `p` (a key from its table, an element from its array).
fn remove(t: &mut Table, p: &FieldPath) {
    let Some((last, parent)) = p.0.split_last() else { return };
    if parent.is_empty() {
        if let Seg::Key(k) = last {
            t.remove(k);
        }
        return;
    }
    match (last, get_mut(t, &FieldPath(parent.to_vec()))) {
        (Seg::Key(k), Some(Value::Table(x))) => {
            x.remove(k);
        }
        (Seg::Index(i), Some(Value::Array(a))) if *i < a.len() => {
            a.remove(*i);
        }
        _ => {}
    }
}

/// Numbers at the edges.
#[derive(Arbitrary, Clone, Copy, Debug)]
pub enum Num {
    Nan,
    Inf,
    NegInf,
    Zero,
    NegZero,
    Denormal,
    Tiny,
    Huge,
    Max,
    MinusOne,
    Half,
    One,
    Two,
    /// The duration cap and a hair above it.
    Cap,
    AboveCap,
    /// A control period and a step that nearly divides it.
    Period,
    NearStep,
    Any(f64),
}

impl Num {
    pub fn value(self) -> f64 {
        match self {
            Num::Nan => f64::NAN,
            Num::Inf => f64::INFINITY,
            Num::NegInf => f64::NEG_INFINITY,
            Num::Zero => 0.0,
            Num::NegZero => -0.0,
            Num::Denormal => 5e-324,
            Num::Tiny => 1e-300,
            Num::Huge => 1e300,
            Num::Max => f64::MAX,
            Num::MinusOne => -1.0,
            Num::Half => 0.5,
            Num::One => 1.0,
            Num::Two => 2.0,
            Num::Cap => 600.0,
            Num::AboveCap => 600.000001,
            Num::Period => 1e-3,
            Num::NearStep => 8.3333333e-5,
            Num::Any(x) => x,
        }
    }
}

/// Integers at the edges.
#[derive(Arbitrary, Clone, Copy, Debug)]
pub enum Int {
    Zero,
    MinusOne,
    One,
    Big,
    Max,
    Min,
    Any(i64),
}

impl Int {
    fn value(self) -> i64 {
        match self {
            Int::Zero => 0,
            Int::MinusOne => -1,
            Int::One => 1,
            Int::Big => 1 << 40,
            Int::Max => i64::MAX,
            Int::Min => i64::MIN,
            Int::Any(x) => x,
        }
    }
}

/// A TOML value to put somewhere.
#[derive(Arbitrary, Clone, Debug)]
pub enum Val {
    Float(Num),
    Int(Int),
    Word(u16),
    Bool(bool),
    EmptyArray,
    Floats(Num, Num, Num),
    Words(u16, u16),
    EmptyTable,
    Table(u16, Num),
}

impl Val {
    fn value(&self, words: &[String]) -> Value {
        let word = |i: u16| Value::String(pick(words, i).cloned().unwrap_or_default());
        match self {
            Val::Float(n) => Value::Float(n.value()),
            Val::Int(i) => Value::Integer(i.value()),
            Val::Word(i) => word(*i),
            Val::Bool(b) => Value::Boolean(*b),
            Val::EmptyArray => Value::Array(Vec::new()),
            Val::Floats(a, b, c) => {
                Value::Array(vec![Value::Float(a.value()), Value::Float(b.value()), Value::Float(c.value())])
            }
            Val::Words(a, b) => Value::Array(vec![word(*a), word(*b)]),
            Val::EmptyTable => Value::Table(Table::new()),
            Val::Table(k, n) => {
                let mut t = Table::new();
                t.insert(pick(words, *k).cloned().unwrap_or_default(), Value::Float(n.value()));
                Value::Table(t)
            }
        }
    }

    /// As written after `--set key=`.
    fn text(&self, words: &[String]) -> String {
        match self.value(words) {
            Value::String(s) => s,
            v => v.to_string(),
        }
    }
}

fn pick<T>(v: &[T], i: u16) -> Option<&T> {
    (!v.is_empty()).then(|| &v[i as usize % v.len()])
}

/// A structured change of a TOML document.
#[derive(Arbitrary, Clone, Debug)]
pub enum Op {
    Replace {
        at: u16,
        with: Val,
    },
    Remove {
        at: u16,
    },
    Insert {
        at: u16,
        key: u16,
        with: Val,
    },
    Scale {
        at: u16,
        by: Num,
    },
    /// Put the value of another path (of this document) here.
    Graft {
        at: u16,
        from: u16,
    },
    /// Append a copy of an element to its array (a second segment, criterion, ...).
    Duplicate {
        at: u16,
    },
}

/// A change of a text.
#[derive(Arbitrary, Clone, Debug)]
pub enum TextOp {
    Truncate(u16),
    Delete {
        at: u16,
        len: u8,
    },
    Insert {
        at: u16,
        token: Token,
    },
    /// Replace the n-th number of the text.
    Number {
        which: u16,
        with: Num,
    },
    /// Replace the n-th quoted string of the text (an XML attribute, a TOML string).
    Quoted {
        which: u16,
        with: Quoted,
    },
    DuplicateLine(u16),
    DeleteLine(u16),
}

/// Something to insert into a text.
#[derive(Arbitrary, Clone, Copy, Debug)]
pub enum Token {
    Nan,
    Inf,
    Quote,
    Bracket,
    Brace,
    Equals,
    Newline,
    Header,
    Lt,
    Close,
    Word(u16),
    Byte(u8),
}

/// A replacement for a quoted string.
#[derive(Arbitrary, Clone, Copy, Debug)]
pub enum Quoted {
    Empty,
    Num(Num),
    Three(Num, Num, Num),
    Two(Num, Num),
    Word(u16),
    Spaces,
}

fn fmt_num(x: f64) -> String {
    if x.is_nan() {
        "nan".into()
    } else if x.is_infinite() {
        if x > 0.0 {
            "inf".into()
        } else {
            "-inf".into()
        }
    } else {
        format!("{x:?}")
    }
}

fn floor_char(s: &str, i: usize) -> usize {
    let mut i = i.min(s.len());
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// Byte ranges of the numbers of a text.
fn numbers(s: &str) -> Vec<std::ops::Range<usize>> {
    let b = s.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts = b[i].is_ascii_digit() && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_'));
        if starts {
            let j = (i..b.len()).find(|&j| !(b[j].is_ascii_digit() || b".eE+-".contains(&b[j]))).unwrap_or(b.len());
            out.push(if i > 0 && b[i - 1] == b'-' { i - 1..j } else { i..j });
            i = j;
        } else {
            i += 1;
        }
    }
    out
}

fn quoted(s: &str) -> Vec<std::ops::Range<usize>> {
    let idx: Vec<usize> = s.match_indices('"').map(|(i, _)| i).collect();
    idx.chunks(2).filter(|c| c.len() == 2).map(|c| c[0] + 1..c[1]).collect()
}

fn apply_text(text: &mut String, op: &TextOp, words: &[String]) {
    let len = text.len().max(1);
    match op {
        TextOp::Truncate(at) => {
            let i = floor_char(text, *at as usize % len);
            text.truncate(i);
        }
        TextOp::Delete { at, len: n } => {
            let a = floor_char(text, *at as usize % len);
            let b = floor_char(text, a + *n as usize);
            text.replace_range(a..b, "");
        }
        TextOp::Insert { at, token } => {
            let i = floor_char(text, *at as usize % len);
            let t = match token {
                Token::Nan => "nan".to_string(),
                Token::Inf => "-inf".to_string(),
                Token::Quote => "\"".into(),
                Token::Bracket => "[".into(),
                Token::Brace => "{".into(),
                Token::Equals => " = ".into(),
                Token::Newline => "\n".into(),
                Token::Header => "\n[[x]]\n".into(),
                Token::Lt => "<".into(),
                Token::Close => "/>".into(),
                Token::Word(w) => pick(words, *w).cloned().unwrap_or_default(),
                Token::Byte(b) => char::from(*b).to_string(),
            };
            text.insert_str(i, &t);
        }
        TextOp::Number { which, with } => {
            let nums = numbers(text);
            if let Some(r) = pick(&nums, *which).cloned() {
                text.replace_range(r, &fmt_num(with.value()));
            }
        }
        TextOp::Quoted { which, with } => {
            let q = quoted(text);
            if let Some(r) = pick(&q, *which).cloned() {
                let v = match with {
                    Quoted::Empty => String::new(),
                    Quoted::Num(n) => fmt_num(n.value()),
                    Quoted::Three(a, b, c) => {
                        format!("{} {} {}", fmt_num(a.value()), fmt_num(b.value()), fmt_num(c.value()))
                    }
                    Quoted::Two(a, b) => format!("{} {}", fmt_num(a.value()), fmt_num(b.value())),
                    Quoted::Word(w) => pick(words, *w).cloned().unwrap_or_default(),
                    Quoted::Spaces => "  ".into(),
                };
                text.replace_range(r, &v);
            }
        }
        TextOp::DuplicateLine(n) | TextOp::DeleteLine(n) => {
            let lines: Vec<&str> = text.lines().collect();
            if lines.is_empty() {
                return;
            }
            let k = *n as usize % lines.len();
            let mut out: Vec<&str> = Vec::with_capacity(lines.len() + 1);
            for (i, l) in lines.iter().enumerate() {
                if i == k && matches!(op, TextOp::DeleteLine(_)) {
                    continue;
                }
                out.push(l);
                if i == k && matches!(op, TextOp::DuplicateLine(_)) {
                    out.push(l);
                }
            }
            *text = out.join("\n") + "\n";
        }
    }
}

fn apply_op(t: &mut Table, op: &Op, words: &[String]) {
    let paths = all_paths(t);
    let at = |i: u16| pick(&paths, i).cloned();
    match op {
        Op::Replace { at: i, with } => {
            if let Some(p) = at(*i) {
                if let Some(v) = get_mut(t, &p) {
                    *v = with.value(words);
                }
            }
        }
        Op::Remove { at: i } => {
            if let Some(p) = at(*i) {
                remove(t, &p);
            }
        }
        Op::Insert { at: i, key, with } => {
            let key = pick(words, *key).cloned().unwrap_or_default();
            let target = match at(*i) {
                Some(p) => get_mut(t, &p),
                None => None,
            };
            match target {
                Some(Value::Table(x)) => {
                    x.insert(key, with.value(words));
                }
                Some(Value::Array(a)) => a.push(with.value(words)),
                _ => {
                    t.insert(key, with.value(words));
                }
            }
        }
        Op::Scale { at: i, by } => {
            if let Some(Value::Float(x)) = at(*i).and_then(|p| get_mut(t, &p)) {
                *x *= by.value();
            }
        }
        Op::Graft { at: i, from } => {
            let donor = at(*from).and_then(|p| get(t, &p).cloned());
            if let (Some(p), Some(d)) = (at(*i), donor) {
                if let Some(v) = get_mut(t, &p) {
                    *v = d;
                }
            }
        }
        Op::Duplicate { at: i } => {
            if let Some(Value::Array(a)) = at(*i).and_then(|p| get_mut(t, &p)) {
                if let Some(first) = a.first().cloned() {
                    a.push(first);
                }
            }
        }
    }
}

/// A mutated TOML text: as a document when it parses (mostly), else as text.
fn mutate_toml(u: &mut Unstructured, text: &str, words: &[String]) -> String {
    let structured = u.ratio(7u8, 8u8).unwrap_or(true);
    if let (true, Ok(mut t)) = (structured, text.parse::<Table>()) {
        let n = u.int_in_range(1..=3u8).unwrap_or(1);
        for _ in 0..n {
            if let Ok(op) = Op::arbitrary(u) {
                apply_op(&mut t, &op, words);
            }
        }
        if let Ok(s) = toml::to_string(&t) {
            return s;
        }
    }
    mutate_text(u, text, words)
}

fn mutate_text(u: &mut Unstructured, text: &str, words: &[String]) -> String {
    let mut s = text.to_string();
    let n = u.int_in_range(1..=3u8).unwrap_or(1);
    for _ in 0..n {
        if let Ok(op) = TextOp::arbitrary(u) {
            apply_text(&mut s, &op, words);
        }
    }
    s
}

/// A `--set` argument: a corpus path (sometimes mangled) and a value.
fn gen_set(u: &mut Unstructured, c: &Corpus) -> String {
    let path = pick(&c.paths, u.arbitrary().unwrap_or(0)).cloned().unwrap_or_default();
    let path = match u.int_in_range(0..=9u8).unwrap_or(0) {
        0 => format!("{path}[{}]", u.arbitrary::<u8>().unwrap_or(0)),
        1 => format!("{path}.{}", pick(&c.words, u.arbitrary().unwrap_or(0)).cloned().unwrap_or_default()),
        2 => path.replace('[', "."),
        3 => format!("{path}[99999999999999999999]"),
        4 => String::new(),
        _ => path,
    };
    let value = match u.int_in_range(0..=7u8).unwrap_or(0) {
        0 => "[".to_string(),
        1 => String::new(),
        2 => "{ x = nan }".into(),
        _ => Val::arbitrary(u).map(|v| v.text(&c.words)).unwrap_or_default(),
    };
    match u.int_in_range(0..=15u8).unwrap_or(0) {
        0 => path,
        1 => format!("={value}"),
        _ => format!("{path}={value}"),
    }
}

/// Input `index` of `seed`.
pub fn generate(c: &Corpus, seed: u64, index: u64) -> Input {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ index.wrapping_mul(0x9E37_79B9_7F4A_7C15));
    let mut bytes = vec![0u8; 256];
    rng.fill_bytes(&mut bytes);
    let mut u = Unstructured::new(&bytes);
    match u.int_in_range(0..=19u8).unwrap_or(0) {
        0..=11 => {
            let (file, text) = pick(&c.specs, u.arbitrary().unwrap_or(0)).cloned().unwrap_or_default();
            let text = if u.ratio(1u8, 10u8).unwrap_or(false) { text } else { mutate_toml(&mut u, &text, &c.words) };
            let n = u.int_in_range(0..=2u8).unwrap_or(0);
            let sets = (0..n).map(|_| gen_set(&mut u, c)).collect();
            Input::Spec { file, text, sets }
        }
        12..=18 => {
            let m = pick(&c.models, u.arbitrary().unwrap_or(0)).cloned().expect("a model corpus");
            let (mut variant, mut urdf) = (m.variant.clone(), m.urdf.clone());
            if u.ratio(1u8, 2u8).unwrap_or(true) {
                variant = mutate_toml(&mut u, &variant, &c.words);
            } else {
                urdf = mutate_text(&mut u, &urdf, &c.words);
            }
            Input::Model {
                urdf_path: m.urdf_path,
                urdf,
                variant_path: m.variant_path,
                variant,
                overrides: Box::new(m.overrides),
            }
        }
        _ => Input::Set(gen_set(&mut u, c)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inputs_are_a_function_of_seed_and_index() {
        let c = Corpus::load(&crate::workspace_root()).unwrap();
        assert!(c.specs.len() > 40 && c.models.len() > 20, "{} specs, {} models", c.specs.len(), c.models.len());
        for i in 0..50 {
            assert_eq!(generate(&c, 3, i).render(), generate(&c, 3, i).render());
        }
        let kinds: std::collections::BTreeSet<&str> = (0..200)
            .map(|i| match generate(&c, 3, i) {
                Input::Spec { .. } => "spec",
                Input::Model { .. } => "model",
                Input::Set(_) => "set",
            })
            .collect();
        assert_eq!(kinds.len(), 3, "{kinds:?}");
    }

    #[test]
    fn text_numbers_and_paths() {
        let r = numbers("a = -1.5e3\nb = x2\n<o xyz=\"0 0.1\"/>");
        assert_eq!(r.len(), 3);
        let t: Table = "a = 1\n[b]\nc = [1, 2]\n".parse().unwrap();
        let shown: Vec<String> = leaf_paths(&t).iter().map(FieldPath::display).collect();
        assert_eq!(shown, ["a", "b.c[0]", "b.c[1]"]);
    }
}
