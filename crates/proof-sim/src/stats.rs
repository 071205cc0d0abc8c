//! Named statistics, gem5 style: every unit owns a group of counters, each with a name, a
//! unit and a description; ratios are [`Formula`]s over counters, evaluated when the group is
//! dumped, never computed by hand at print time.
//!
//! In: counts from the simulator's units (`opp`, `shading`, `filter`, `image_space`). Out: a
//! text dump (`name value # description (unit)`, one line each, like gem5's `stats.txt`) and
//! a JSON object keyed by the full dotted name.

use std::collections::BTreeMap;
use std::fmt::Write;

use serde_json::{json, Map, Value};

/// What a statistic holds.
#[derive(Clone, Debug, PartialEq)]
pub enum StatValue {
    Scalar(u64),
    /// A measured real number that is not a ratio of counters (e.g. a clock in MHz).
    Real(f64),
    /// `buckets[k]`: how many samples had value `k` (the last bucket may be `≥ k`).
    Histogram(Vec<u64>),
}

/// A ratio or product of counters, evaluated at dump time.
#[derive(Clone, Debug, PartialEq)]
pub enum Formula {
    /// `num / den` (0 when `den` is 0).
    Ratio(String, String),
    /// `scale · num / den`.
    ScaledRatio(f64, String, String),
    /// `scale · a · b`.
    Product(f64, String, String),
}

#[derive(Clone, Debug, PartialEq)]
struct Stat {
    value: StatValue,
    unit: &'static str,
    desc: String,
}

/// One unit's statistics (or several units', with dotted names).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StatGroup {
    stats: BTreeMap<String, Stat>,
    formulas: BTreeMap<String, (Formula, &'static str, String)>,
    /// Names in the order they were declared, for the text dump.
    order: Vec<String>,
}

impl StatGroup {
    pub fn new() -> StatGroup {
        StatGroup::default()
    }

    fn declare(&mut self, name: &str) {
        assert!(
            !self.stats.contains_key(name) && !self.formulas.contains_key(name),
            "statistic {name} declared twice"
        );
        self.order.push(name.to_string());
    }

    /// A counter.
    pub fn scalar(&mut self, name: &str, value: u64, unit: &'static str, desc: impl Into<String>) {
        self.declare(name);
        let desc = desc.into();
        self.stats.insert(
            name.to_string(),
            Stat {
                value: StatValue::Scalar(value),
                unit,
                desc,
            },
        );
    }

    /// A measured real value (a parameter echoed into the report, a mean of a histogram).
    pub fn real(&mut self, name: &str, value: f64, unit: &'static str, desc: impl Into<String>) {
        self.declare(name);
        self.stats.insert(
            name.to_string(),
            Stat {
                value: StatValue::Real(value),
                unit,
                desc: desc.into(),
            },
        );
    }

    pub fn histogram(
        &mut self,
        name: &str,
        buckets: Vec<u64>,
        unit: &'static str,
        desc: impl Into<String>,
    ) {
        self.declare(name);
        self.stats.insert(
            name.to_string(),
            Stat {
                value: StatValue::Histogram(buckets),
                unit,
                desc: desc.into(),
            },
        );
    }

    /// `name = num / den`.
    pub fn ratio(
        &mut self,
        name: &str,
        num: &str,
        den: &str,
        unit: &'static str,
        desc: impl Into<String>,
    ) {
        self.formula(name, Formula::Ratio(num.into(), den.into()), unit, desc);
    }

    pub fn formula(
        &mut self,
        name: &str,
        formula: Formula,
        unit: &'static str,
        desc: impl Into<String>,
    ) {
        self.declare(name);
        self.formulas
            .insert(name.to_string(), (formula, unit, desc.into()));
    }

    /// Appends another group's statistics under `prefix.`.
    pub fn merge(&mut self, prefix: &str, other: StatGroup) {
        let rename = |n: &str| format!("{prefix}.{n}");
        for name in &other.order {
            let full = rename(name);
            self.declare(&full);
            if let Some(s) = other.stats.get(name) {
                self.stats.insert(full, s.clone());
            } else if let Some((f, unit, desc)) = other.formulas.get(name) {
                let f = match f {
                    Formula::Ratio(a, b) => Formula::Ratio(rename(a), rename(b)),
                    Formula::ScaledRatio(k, a, b) => Formula::ScaledRatio(*k, rename(a), rename(b)),
                    Formula::Product(k, a, b) => Formula::Product(*k, rename(a), rename(b)),
                };
                self.formulas.insert(full, (f, unit, desc.clone()));
            }
        }
    }

    /// A counter's value; panics if `name` is not a scalar (a programming error).
    pub fn get(&self, name: &str) -> u64 {
        match self.stats.get(name).map(|s| &s.value) {
            Some(StatValue::Scalar(v)) => *v,
            _ => panic!("no scalar statistic {name}"),
        }
    }

    /// A scalar, real or formula as a number.
    pub fn value(&self, name: &str) -> f64 {
        if let Some((f, _, _)) = self.formulas.get(name) {
            return self.eval(f);
        }
        match self.stats.get(name).map(|s| &s.value) {
            Some(StatValue::Scalar(v)) => *v as f64,
            Some(StatValue::Real(v)) => *v,
            _ => panic!("no numeric statistic {name}"),
        }
    }

    pub fn histogram_of(&self, name: &str) -> &[u64] {
        match self.stats.get(name).map(|s| &s.value) {
            Some(StatValue::Histogram(h)) => h,
            _ => panic!("no histogram statistic {name}"),
        }
    }

    fn eval(&self, f: &Formula) -> f64 {
        let (k, num, den) = match f {
            Formula::Ratio(a, b) => (1.0, a, b),
            Formula::ScaledRatio(k, a, b) => (*k, a, b),
            Formula::Product(k, a, b) => return k * self.value(a) * self.value(b),
        };
        let d = self.value(den);
        if d == 0.0 {
            0.0
        } else {
            k * self.value(num) / d
        }
    }

    /// The text dump: one statistic per line, histograms as `name::k value` lines.
    pub fn dump_text(&self) -> String {
        let mut out = String::new();
        for name in &self.order {
            if let Some((f, unit, desc)) = self.formulas.get(name) {
                let _ = writeln!(out, "{name:<44} {:>16.6} # {desc} ({unit})", self.eval(f));
                continue;
            }
            let s = &self.stats[name];
            match &s.value {
                StatValue::Scalar(v) => {
                    let _ = writeln!(out, "{name:<44} {v:>16} # {} ({})", s.desc, s.unit);
                }
                StatValue::Real(v) => {
                    let _ = writeln!(out, "{name:<44} {v:>16.6} # {} ({})", s.desc, s.unit);
                }
                StatValue::Histogram(h) => {
                    let total: u64 = h.iter().sum();
                    let _ = writeln!(
                        out,
                        "{:<44} {total:>16} # {} ({})",
                        format!("{name}::total"),
                        s.desc,
                        s.unit
                    );
                    for (k, v) in h.iter().enumerate().filter(|(_, v)| **v > 0) {
                        let _ = writeln!(out, "{:<44} {v:>16}", format!("{name}::{k}"));
                    }
                }
            }
        }
        out
    }

    /// JSON: `{ name: { value, unit, desc } }`, formulas evaluated.
    pub fn to_json(&self) -> Value {
        let mut map = Map::new();
        for name in &self.order {
            let v = if let Some((f, unit, desc)) = self.formulas.get(name) {
                json!({ "value": self.eval(f), "unit": unit, "desc": desc })
            } else {
                let s = &self.stats[name];
                let value = match &s.value {
                    StatValue::Scalar(v) => json!(v),
                    StatValue::Real(v) => json!(v),
                    StatValue::Histogram(h) => json!(h),
                };
                json!({ "value": value, "unit": s.unit, "desc": s.desc })
            };
            map.insert(name.clone(), v);
        }
        Value::Object(map)
    }
}

/// Adds `value` to a histogram, growing it as needed.
pub fn count(histogram: &mut Vec<u64>, value: usize, times: u64) {
    if histogram.len() <= value {
        histogram.resize(value + 1, 0);
    }
    histogram[value] += times;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formulas_are_evaluated_over_counters_and_survive_merging() {
        let mut g = StatGroup::new();
        g.scalar("busy", 30, "cycle", "busy cycles");
        g.scalar("cycles", 120, "cycle", "all cycles");
        g.ratio("utilisation", "busy", "cycles", "ratio", "busy / cycles");
        let mut top = StatGroup::new();
        top.merge("unit", g);
        assert_eq!(top.value("unit.utilisation"), 0.25);
        assert_eq!(top.get("unit.busy"), 30);
        let text = top.dump_text();
        assert!(text.contains("unit.utilisation"), "{text}");
        assert_eq!(top.to_json()["unit.busy"]["value"], 30);
    }

    #[test]
    fn a_zero_denominator_gives_zero() {
        let mut g = StatGroup::new();
        g.scalar("a", 3, "", "a");
        g.scalar("b", 0, "", "b");
        g.ratio("r", "a", "b", "", "a/b");
        assert_eq!(g.value("r"), 0.0);
    }
}
