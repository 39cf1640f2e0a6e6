//! The events of a C3D file: the `EVENT` group (`USED`, `CONTEXTS`,
//! `LABELS`, `TIMES` as minutes and seconds, time = 60 min + s), else the
//! header's event block (words 150-234: the key 12345, the number of events,
//! up to 18 times as floats and 4-character labels, no contexts).

use super::params::{Bytes, Params};
use crate::model::Event;

/// Key in header word 150 when the header holds an event block.
const HEADER_EVENTS_KEY: u16 = 12345;

/// The file's events in the order it lists them.
pub(super) fn events(b: &Bytes, params: &Params) -> Vec<Event> {
    if params.get("EVENT", "USED").is_some() {
        return group_events(b, params);
    }
    header_events(b)
}

fn group_events(b: &Bytes, params: &Params) -> Vec<Event> {
    let n = params.number(b, "EVENT", "USED").unwrap_or(0.0).max(0.0) as usize;
    let labels = params.string_list(b, "EVENT", "LABELS");
    let contexts = params.string_list(b, "EVENT", "CONTEXTS");
    let times = params.number_list(b, "EVENT", "TIMES").unwrap_or_default();
    let text = |v: &[String], i: usize| v.get(i).cloned().unwrap_or_default();
    (0..n.min(times.len() / 2))
        .map(|i| Event {
            context: text(&contexts, i),
            label: text(&labels, i),
            time_s: 60.0 * times[2 * i] + times[2 * i + 1],
        })
        .collect()
}

fn header_events(b: &Bytes) -> Vec<Event> {
    let word = |n: usize| b.u16(2 * (n - 1), "a header word").ok();
    if word(150) != Some(HEADER_EVENTS_KEY) {
        return Vec::new();
    }
    let n = usize::from(word(151).unwrap_or(0)).min(18);
    (0..n)
        .filter_map(|i| {
            let time_s = b.f32(2 * (153 - 1) + 4 * i, "a header event time").ok()?;
            let at = 2 * (199 - 1) + 4 * i;
            let label = b.data.get(at..at + 4)?;
            Some(Event {
                context: String::new(),
                label: String::from_utf8_lossy(label).trim().to_string(),
                time_s,
            })
        })
        .collect()
}
