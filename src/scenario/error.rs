//! Scenario errors: every one names the file, the field (with its line when it can be found)
//! and the fix.

use std::fmt;
use std::path::PathBuf;

/// A scenario that cannot run.
#[derive(Clone, Debug, PartialEq)]
pub struct ScenarioError {
    /// The scenario file.
    pub file: PathBuf,
    /// Dotted field path, e.g. `contact.k1` or `walls[2].motion.mass` (empty when unknown).
    pub field: String,
    /// 1-based line of the field in the file, when known.
    pub line: Option<usize>,
    /// What is wrong.
    pub problem: String,
    /// How to fix it.
    pub fix: String,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
        }
        if !self.field.is_empty() {
            write!(f, ": field `{}`", self.field)?;
        }
        write!(f, ": {}\n  fix: {}", self.problem, self.fix)
    }
}

impl std::error::Error for ScenarioError {}

/// Finds the line of a dotted field path in TOML text: `simulation.dt`, `walls[1].motion`,
/// `particles.list[3].radius`, `particles.generate.count`. Keys inside an inline table are
/// found on the line of the table. A small scanner, enough for error messages.
pub fn line_of(text: &str, path: &str) -> Option<usize> {
    let mut table = String::new();
    let mut counts: std::collections::HashMap<String, usize> = Default::default();
    let mut best: Option<(usize, usize)> = None; // (matched length, line)
    for (n, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if let Some(name) = table_header(line, &mut counts) {
            table = name;
            consider(&mut best, path, &table, n + 1);
            continue;
        }
        if let Some((key, value)) = line.split_once('=') {
            let key = key.trim();
            let full = if table.is_empty() {
                key.to_string()
            } else {
                format!("{table}.{key}")
            };
            consider(&mut best, path, &full, n + 1);
            let value = value.trim();
            if value.starts_with('{') {
                for part in value.trim_matches(|c| c == '{' || c == '}').split(',') {
                    if let Some((k, _)) = part.split_once('=') {
                        consider(&mut best, path, &format!("{full}.{}", k.trim()), n + 1);
                    }
                }
            }
        }
    }
    best.map(|(_, l)| l)
}

/// The dotted name of a table header line (`[a.b]` → `a.b`, the k-th `[[x]]` → `x[k]`).
pub fn table_header(
    line: &str,
    counts: &mut std::collections::HashMap<String, usize>,
) -> Option<String> {
    if let Some(name) = line.strip_prefix("[[").and_then(|l| l.strip_suffix("]]")) {
        let name = name.trim().to_string();
        let k = counts.entry(name.clone()).or_insert(0);
        let table = format!("{name}[{k}]");
        *k += 1;
        return Some(table);
    }
    line.strip_prefix('[')
        .and_then(|l| l.strip_suffix(']'))
        .map(|n| n.trim().to_string())
}

fn consider(best: &mut Option<(usize, usize)>, path: &str, candidate: &str, line: usize) {
    let matches = path == candidate
        || (path.starts_with(candidate) && path[candidate.len()..].starts_with(['.', '[']));
    if matches && best.is_none_or(|(len, _)| candidate.len() > len) {
        *best = Some((candidate.len(), line));
    }
}

/// Input that cannot run, other than a scenario file: a sweep file, a flag's value, a flag
/// without the one it needs, a path a flag cannot use. The message names the file or flag and
/// the fix; `dem` exits 2 for it, as for a [`ScenarioError`] and clap's own refusals.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct BadInput(pub String);

/// A number as messages print it: at most six significant digits, with an exponent outside
/// 1e-4 ≤ |v| < 1e6 (Rust's `{}` had printed `max_overlap = 1e-320` with 320 digits).
pub fn short(v: f64) -> String {
    let trim = |s: &str| match s.contains('.') {
        true => s.trim_end_matches('0').trim_end_matches('.').to_owned(),
        false => s.to_owned(),
    };
    let a = v.abs();
    if !v.is_finite() || v == 0.0 {
        format!("{v}")
    } else if (1e-4..1e6).contains(&a) {
        let decimals = (5 - a.log10().floor() as i32).max(0) as usize;
        trim(&format!("{v:.decimals$}"))
    } else {
        let s = format!("{v:.5e}");
        let (mantissa, exponent) = s.split_once('e').unwrap_or((&s, "0"));
        format!("{}e{exponent}", trim(mantissa))
    }
}

/// `text` with every number of more than 12 characters printed [`short`] (the TOML parser's own
/// messages print a value like 1e-320 with all its digits).
pub fn short_numbers(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut number = String::new();
    let flush = |number: &mut String, out: &mut String| {
        match number.parse::<f64>() {
            Ok(v) if number.len() > 12 => out.push_str(&short(v)),
            _ => out.push_str(number),
        }
        number.clear();
    };
    for c in text.chars() {
        let continues = c.is_ascii_digit()
            || (!number.is_empty() && (c == '.' || c == 'e' || c == 'E'))
            || ((c == '-' || c == '+') && number.ends_with(['e', 'E']));
        if continues {
            number.push(c);
        } else {
            flush(&mut number, &mut out);
            out.push(c);
        }
    }
    flush(&mut number, &mut out);
    out
}
