//! Reading an .rrd back: which entities it holds, how many frames each, how many instances per
//! batch, and the text log. Used by the tests and by `dem inspect`.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::Context as _;
use rerun::external::arrow::array::{Array, AsArray};
use rerun::external::re_log_encoding::DecoderApp;
use rerun::log::{Chunk, LogMsg};

/// One component of one entity in a recording.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ComponentStats {
    /// Batches logged on a timeline (frames).
    pub temporal: usize,
    /// Batches logged static.
    pub static_: usize,
    /// Largest batch (instances, e.g. particles).
    pub max_instances: usize,
    /// Smallest batch.
    pub min_instances: usize,
    /// Instances of the batch logged at each `step` (temporal batches).
    pub by_step: BTreeMap<i64, usize>,
    /// Timeline → the time of each temporal batch on it, in the order logged (a batch logged
    /// without a timeline is absent from that timeline's list).
    pub times: BTreeMap<String, Vec<i64>>,
}

/// What a recording holds.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RrdSummary {
    /// Messages decoded.
    pub messages: usize,
    /// True when decoding stopped on an error (a truncated file), after `messages` messages.
    pub truncated: bool,
    /// entity path → component ("Points2D:positions") → stats (the recording's data, not the
    /// blueprint's).
    pub entities: BTreeMap<String, BTreeMap<String, ComponentStats>>,
    /// Timelines seen.
    pub timelines: Vec<String>,
    /// The text log, in order.
    pub log: Vec<String>,
    /// True when a blueprint came with the recording.
    pub has_blueprint: bool,
}

impl RrdSummary {
    /// Stats of `entity`'s `component`, if logged.
    pub fn component(&self, entity: &str, component: &str) -> Option<&ComponentStats> {
        self.entities.get(entity)?.get(component)
    }
}

/// Decodes the .rrd at `path`. A file cut short (a killed run) is read up to the cut.
pub fn read_rrd(path: &Path) -> anyhow::Result<RrdSummary> {
    let file =
        std::fs::File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    let mut out = RrdSummary::default();
    let mut timelines = std::collections::BTreeSet::new();
    for msg in DecoderApp::decode_lazy(std::io::BufReader::new(file)) {
        let msg = match msg {
            Ok(m) => m,
            Err(e) => {
                anyhow::ensure!(
                    out.messages > 0,
                    "{} is not a Rerun recording: {e}",
                    path.display()
                );
                out.truncated = true;
                break;
            }
        };
        out.messages += 1;
        let LogMsg::ArrowMsg(store, arrow) = &msg else {
            continue;
        };
        if store.kind() == rerun::StoreKind::Blueprint {
            out.has_blueprint = true;
            continue;
        }
        let chunk = Chunk::from_arrow_msg(arrow)?;
        let entity = chunk.entity_path().to_string();
        let entity = entity.trim_start_matches('/').to_owned();
        for t in chunk.timelines().keys() {
            timelines.insert(t.to_string());
        }
        let steps: Option<Vec<i64>> = chunk
            .timelines()
            .iter()
            .find(|(name, _)| name.as_str() == "step")
            .map(|(_, col)| col.times_raw().to_vec());
        let times: Vec<(String, Vec<i64>)> = chunk
            .timelines()
            .iter()
            .map(|(name, col)| (name.to_string(), col.times_raw().to_vec()))
            .collect();
        for column in chunk.components().values() {
            let name = column.descriptor.component.to_string();
            let list = &column.list_array;
            let stats = out
                .entities
                .entry(entity.clone())
                .or_default()
                .entry(name.clone())
                .or_default();
            for r in 0..list.len() {
                if list.is_null(r) {
                    continue;
                }
                let n = list.value_length(r) as usize;
                if chunk.is_static() {
                    stats.static_ += 1;
                } else {
                    stats.temporal += 1;
                    if let Some(step) = steps.as_ref().and_then(|s| s.get(r)) {
                        stats.by_step.insert(*step, n);
                    }
                    for (name, t) in &times {
                        if let Some(&t) = t.get(r) {
                            stats.times.entry(name.clone()).or_default().push(t);
                        }
                    }
                }
                stats.min_instances = if stats.temporal + stats.static_ == 1 {
                    n
                } else {
                    stats.min_instances.min(n)
                };
                stats.max_instances = stats.max_instances.max(n);
                if entity == "log" && name.ends_with(":text") {
                    let values = list.value(r);
                    if let Some(s) = values.as_string_opt::<i32>() {
                        out.log.extend((0..s.len()).map(|k| s.value(k).to_owned()));
                    }
                }
            }
        }
    }
    out.timelines = timelines.into_iter().collect();
    Ok(out)
}
