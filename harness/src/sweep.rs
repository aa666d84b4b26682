//! `[sweep]`: one spec → named cases, each a list of `--set` overrides.
//! Cases: explicit tables of key = value, in order.
//! Grid: the cartesian product of the values, keys in sorted order, the last
//! key varying fastest. Random: `count` draws, uniform in each range, from a
//! ChaCha8 stream seeded by `seed` (the mapping from the stream to values is
//! written out here so that it does not depend on `rand`'s distributions).

use rand::{RngCore, SeedableRng};
use toml::Value;

use crate::overrides::{value_str, Set};
use crate::spec::Sweep;

/// One case of a sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct Case {
    /// Suffix after the scenario name, e.g. `left_arm=0.1` or `r03`.
    pub suffix: String,
    pub sets: Vec<Set>,
}

/// The last path component of a key, without indices (`controller.kp_scale.left_arm` → `left_arm`;
/// of several paths `a.x|b.x`, the first's).
fn leaf(key: &str) -> &str {
    let key = key.split('|').next().unwrap_or(key);
    let last = key.rsplit('.').next().unwrap_or(key);
    last.split('[').next().unwrap_or(last)
}

/// Round to 6 significant digits so drawn values read well in names and goldens.
fn round6(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let mag = 10f64.powi(5 - x.abs().log10().floor() as i32);
    (x * mag).round() / mag
}

/// `key=value,...` from each set's leaf name.
fn suffix(sets: &[Set]) -> String {
    sets.iter()
        .map(|s| format!("{}={}", leaf(&s.path), value_str(&s.value).replace([' ', '"'], "")))
        .collect::<Vec<_>>()
        .join(",")
}

pub fn expand(sweep: &Sweep) -> Vec<Case> {
    match sweep {
        Sweep::Grid { values } => {
            let keys: Vec<(&String, &Vec<Value>)> = values.iter().collect();
            let total: usize = keys.iter().map(|(_, v)| v.len()).product();
            if keys.is_empty() || total == 0 {
                return Vec::new();
            }
            let mut cases = Vec::with_capacity(total);
            for mut n in 0..total {
                let mut picks = vec![0; keys.len()];
                for (k, (_, vals)) in keys.iter().enumerate().rev() {
                    picks[k] = n % vals.len();
                    n /= vals.len();
                }
                let sets: Vec<Set> = keys
                    .iter()
                    .zip(&picks)
                    .map(|((k, vals), &i)| Set { path: (*k).clone(), value: vals[i].clone() })
                    .collect();
                cases.push(Case { suffix: suffix(&sets), sets });
            }
            cases
        }
        Sweep::Cases { cases } => cases
            .iter()
            .map(|c| {
                let sets: Vec<Set> = c.iter().map(|(k, v)| Set { path: k.clone(), value: v.clone() }).collect();
                Case { suffix: suffix(&sets), sets }
            })
            .collect(),
        Sweep::Random { seed, count, ranges } => {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(*seed);
            let width = count.saturating_sub(1).to_string().len().max(2);
            (0..*count)
                .map(|i| {
                    let sets = ranges
                        .iter()
                        .map(|(k, [lo, hi])| {
                            let u = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
                            Set { path: k.clone(), value: Value::Float(round6(lo + u * (hi - lo))) }
                        })
                        .collect();
                    Case { suffix: format!("r{i:0width$}"), sets }
                })
                .collect()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    #[test]
    fn grid_is_a_cartesian_product_in_key_order() {
        let mut values = BTreeMap::new();
        values.insert("a.x".to_string(), vec![Value::Float(1.0), Value::Float(2.0)]);
        values.insert("b[0].y".to_string(), vec![Value::Integer(3), Value::Integer(4), Value::Integer(5)]);
        let cases = expand(&Sweep::Grid { values });
        let names: Vec<_> = cases.iter().map(|c| c.suffix.as_str()).collect();
        assert_eq!(names, ["x=1.0,y=3", "x=1.0,y=4", "x=1.0,y=5", "x=2.0,y=3", "x=2.0,y=4", "x=2.0,y=5"]);
    }

    #[test]
    fn random_is_seeded_and_in_range() {
        let mut ranges = BTreeMap::new();
        ranges.insert("belief.mass_scale".to_string(), [0.9, 1.1]);
        let s = Sweep::Random { seed: 7, count: 12, ranges };
        let a = expand(&s);
        assert_eq!(a, expand(&s));
        assert_eq!(a.len(), 12);
        assert_eq!(a[3].suffix, "r03");
        for c in &a {
            let v = c.sets[0].value.as_float().unwrap();
            assert!((0.9..=1.1).contains(&v), "{v}");
        }
    }
}
