//! TOML errors as scenario errors: the table, key and line they belong to, and the fix.

use crate::model::units::short_numbers;

use super::{error, Ctx, ScenarioError};

impl Ctx {
    pub(super) fn parse_error(&self, e: &toml::de::Error) -> ScenarioError {
        let line = e.span().map(|s| {
            self.text[..s.start.min(self.text.len())]
                .matches('\n')
                .count()
                + 1
        });
        let msg = short_numbers(e.message().trim());
        let quoted = msg.split('`').nth(1).unwrap_or("").to_string();
        let mut table = line.map(|l| self.table_at(l)).unwrap_or_default();
        // A key of an inline table (`motion = { type = "stress", … }`) belongs to that table.
        if let Some(inline) = line.and_then(|l| self.inline_table_at(l)) {
            table = join(&table, &inline);
        }
        // The top-level tables are missing from the document, not from the table of line 1.
        if msg.starts_with("missing field")
            && ["simulation", "contact", "particles"].contains(&quoted.as_str())
        {
            table.clear();
        }
        let (field, fix) = if msg.starts_with("unknown field") {
            (
                join(&table, &quoted),
                format!(
                    "remove `{quoted}` or correct its spelling; {}",
                    msg.split_once(", ")
                        .map(|x| x.1)
                        .unwrap_or("see README.md for the fields")
                ),
            )
        } else if msg.starts_with("missing field") {
            let fix = match table.is_empty() {
                true => format!("add a [{quoted}] table (see README.md, scenario format)"),
                false => {
                    format!("add `{quoted} = …` to the table (see README.md, scenario format)")
                }
            };
            (join(&table, &quoted), fix)
        } else if msg.starts_with("unknown variant") {
            (
                table.clone(),
                format!(
                    "use one of the allowed values: {}",
                    msg.split_once(", ").map(|x| x.1).unwrap_or("")
                ),
            )
        } else if msg.starts_with("invalid length") {
            let key = line.and_then(|l| self.key_at(l));
            (
                key.map_or(table.clone(), |k| join(&table, &k)),
                "give the list with as many values as the field has: [x, y] for a point, normal or gravity, [min, max] for a radius range, [xmin, ymin, xmax, ymax] for a region".into(),
            )
        } else {
            let key = line.and_then(|l| self.key_at(l));
            (key.map_or(table.clone(), |k| join(&table, &k)), "correct the TOML syntax or the value's type at that line (numbers need a digit before the decimal point, strings need quotes)".into())
        };
        ScenarioError {
            file: self.file.clone(),
            field,
            line,
            problem: msg,
            fix,
        }
    }

    /// The key of the inline table that 1-based `line` sets (`key = { … }`), if it sets one.
    pub(super) fn inline_table_at(&self, line: usize) -> Option<String> {
        let key = self.key_at(line)?;
        let l = self.text.lines().nth(line - 1)?;
        let value = l.split_once('=')?.1.trim_start();
        value.starts_with('{').then_some(key)
    }

    /// The key that 1-based `line` sets (`key = …`), if it sets one.
    pub(super) fn key_at(&self, line: usize) -> Option<String> {
        let l = self.text.lines().nth(line.checked_sub(1)?)?;
        let (key, _) = l.split('#').next()?.split_once('=')?;
        let key = key.trim();
        let bare = !key.is_empty()
            && key
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
        bare.then(|| key.to_string())
    }

    /// The dotted table name in force at 1-based `line`.
    pub(super) fn table_at(&self, line: usize) -> String {
        let mut table = String::new();
        let mut counts = Default::default();
        for raw in self.text.lines().take(line) {
            let l = raw.split('#').next().unwrap_or("").trim();
            if let Some(name) = error::table_header(l, &mut counts) {
                table = name;
            }
        }
        table
    }
}

pub(super) fn join(table: &str, key: &str) -> String {
    match (table.is_empty(), key.is_empty()) {
        (true, _) => key.to_string(),
        (false, true) => table.to_string(),
        (false, false) => format!("{table}.{key}"),
    }
}
