//! Reads an `.rrd` back with Rerun's own decoder: which entities it holds and at which times.
//! For tests and for checking an interrupted recording (a file cut mid-message decodes up to
//! its last whole message).

use std::collections::BTreeMap;
use std::path::Path;

use re_log_encoding::DecoderApp;

use crate::rerun;
use rerun::log::{Chunk, LogMsg};

use crate::recorder::VizError;

/// One entity's rows.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct EntityRows {
    /// Rows logged as static.
    pub static_rows: usize,
    /// Per timeline, the time value of every row (sorted; frame numbers, sim time in ns).
    pub times: BTreeMap<String, Vec<i64>>,
}

impl EntityRows {
    /// Rows on `timeline`.
    pub fn rows_on(&self, timeline: &str) -> usize {
        self.times.get(timeline).map_or(0, Vec::len)
    }
}

/// What a recording file holds (its recording store; the blueprint store is counted apart).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RrdContents {
    /// Entity path (without the leading `/`) to its rows.
    pub entities: BTreeMap<String, EntityRows>,
    /// Chunks of the blueprint store.
    pub blueprint_chunks: usize,
    /// Decoded messages.
    pub messages: usize,
    /// Whether decoding stopped at an error (a cut tail): the message of that error.
    pub cut: Option<String>,
}

impl RrdContents {
    /// Rows of `entity` on `timeline` (0 if absent).
    pub fn rows(&self, entity: &str, timeline: &str) -> usize {
        self.entities.get(entity).map_or(0, |e| e.rows_on(timeline))
    }

    /// The times of `entity` on `timeline`, sorted (empty if absent).
    pub fn times(&self, entity: &str, timeline: &str) -> &[i64] {
        self.entities
            .get(entity)
            .and_then(|e| e.times.get(timeline))
            .map_or(&[], Vec::as_slice)
    }
}

/// Decodes `path` message by message; stops at the first undecodable message (reported in
/// [`RrdContents::cut`]) instead of failing, so a killed recording shows what survived.
pub fn read_rrd(path: &Path) -> Result<RrdContents, VizError> {
    let file = std::fs::File::open(path)
        .map_err(|e| VizError::Read(format!("{}: {e}", path.display())))?;
    let mut out = RrdContents::default();
    for msg in DecoderApp::decode_lazy(std::io::BufReader::new(file)) {
        let msg = match msg {
            Ok(m) => m,
            Err(e) => {
                out.cut = Some(e.to_string());
                break;
            }
        };
        out.messages += 1;
        let LogMsg::ArrowMsg(store, arrow) = msg else {
            continue;
        };
        if !store.is_recording() {
            out.blueprint_chunks += 1;
            continue;
        }
        let chunk = Chunk::from_arrow_msg(&arrow)
            .map_err(|e| VizError::Read(format!("{}: chunk: {e}", path.display())))?;
        let path = chunk.entity_path().to_string();
        let entity = out
            .entities
            .entry(path.trim_start_matches('/').to_string())
            .or_default();
        if chunk.is_static() {
            entity.static_rows += chunk.num_rows();
        }
        for (name, col) in chunk.timelines() {
            entity
                .times
                .entry(name.to_string())
                .or_default()
                .extend_from_slice(col.times_raw());
        }
    }
    for e in out.entities.values_mut() {
        for t in e.times.values_mut() {
            t.sort_unstable();
        }
    }
    Ok(out)
}
