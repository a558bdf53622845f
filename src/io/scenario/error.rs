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
