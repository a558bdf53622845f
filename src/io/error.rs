//! Input that cannot run: the error every refusal of a file, flag or path is (exit 2).

/// Input that cannot run, other than a scenario file: a sweep file, a flag's value, a flag
/// without the one it needs, a path a flag cannot use. The message names the file or flag and
/// the fix; `dem` exits 2 for it, as for a [`ScenarioError`] and clap's own refusals.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct BadInput(pub String);
