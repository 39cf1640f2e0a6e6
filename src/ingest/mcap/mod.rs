//! MCAP trials (`../shared/spec/MCAP.md`): the spinelab JSON profile (read and
//! written) and ROS 2 `mocap4r2_msgs/msg/Markers` (read).
//!
//! Time base: every timestamp is in ns; a trial's time 0 is the
//! `time_origin_ns` value of its `spinelab.trial` metadata record when there is
//! one (the writer puts it there), else the earliest stream timestamp in the
//! file. Marker frame `i` of a stream is at `start_s + i / rate_hz` with
//! `start_s` its first message's time; EMG starts at its first block's `t0_ns`.
//!
//! `inspect` counts as the MCAP conformance suite does: every Message record,
//! and distinct schema and channel ids (schemas and channels may be repeated in
//! the summary section). Unknown topics are listed and skipped by the reader.

mod emg_stream;
mod json;
pub mod profile;
pub mod ros2;
pub mod scan;
pub mod write;

pub use emg_stream::EmgStream;

use std::collections::BTreeMap;
use std::path::Path;

use ::mcap::records::Record;
use serde::Serialize;

use crate::ingest::error::IngestError;

/// What a channel of an MCAP file is to spinelab.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Role {
    /// spinelab JSON profile markers (`spinelab.Markers`).
    Markers,
    /// spinelab JSON profile EMG blocks (`spinelab.EmgBlock`).
    Emg,
    /// ROS 2 `mocap4r2_msgs/msg/Markers`.
    Ros2Markers,
    /// Anything else: listed, skipped.
    Unknown,
}

/// One channel, as `inspect` reports it.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct McapChannel {
    /// Channel id.
    pub id: u16,
    /// Topic.
    pub topic: String,
    /// Schema name (empty for a schemaless channel).
    pub schema: String,
    /// Schema encoding.
    pub schema_encoding: String,
    /// Message encoding.
    pub message_encoding: String,
    /// Messages on the channel.
    pub message_count: u64,
    /// First and last log time, ns.
    pub first_log_time_ns: Option<u64>,
    /// Last log time, ns.
    pub last_log_time_ns: Option<u64>,
    /// Message rate from the log times, Hz (at least 2 messages).
    pub rate_hz: Option<f64>,
    /// Intervals between consecutive messages longer than 1.5 median intervals.
    pub time_gaps: usize,
    /// Channel metadata.
    pub metadata: BTreeMap<String, String>,
    /// What spinelab makes of it.
    pub role: Role,
}

/// A metadata record.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct McapMetadata {
    /// Record name.
    pub name: String,
    /// Its key-value pairs.
    pub metadata: BTreeMap<String, String>,
}

/// What `spinelab inspect` reports of an MCAP file.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct McapInfo {
    /// Always `mcap`.
    pub format: &'static str,
    /// Header profile.
    pub profile: String,
    /// Header library.
    pub library: String,
    /// Message records.
    pub message_count: u64,
    /// Distinct schema ids.
    pub schema_count: usize,
    /// Distinct channel ids.
    pub channel_count: usize,
    /// Attachment records.
    pub attachment_count: usize,
    /// Metadata records.
    pub metadata: Vec<McapMetadata>,
    /// Earliest log time, ns.
    pub start_time_ns: Option<u64>,
    /// Latest log time, ns.
    pub end_time_ns: Option<u64>,
    /// Channels by id.
    pub channels: Vec<McapChannel>,
    /// Topics spinelab skips.
    pub skipped_topics: Vec<String>,
}

/// A schema as declared.
#[derive(Debug, Clone)]
pub(crate) struct SchemaDecl {
    pub name: String,
    pub encoding: String,
    pub data: Vec<u8>,
}

/// Keep the first declaration of each schema id (a summary section may
/// repeat them; a repeat is not copied).
pub(crate) fn remember_schema(
    schemas: &mut BTreeMap<u16, SchemaDecl>,
    header: ::mcap::records::SchemaHeader,
    data: std::borrow::Cow<'_, [u8]>,
) {
    schemas.entry(header.id).or_insert_with(|| SchemaDecl {
        name: header.name,
        encoding: header.encoding,
        data: data.into_owned(),
    });
}

/// The role of a channel from its schema and encodings.
pub(crate) fn role_of(schema: Option<&SchemaDecl>, message_encoding: &str) -> Role {
    let Some(s) = schema else {
        return Role::Unknown;
    };
    match (s.name.as_str(), message_encoding) {
        (profile::MARKERS_SCHEMA, "json") => Role::Markers,
        (profile::EMG_SCHEMA, "json") => Role::Emg,
        (_, "cdr") if s.encoding == "ros2msg" && ros2::is_markers_schema(&s.data) => {
            Role::Ros2Markers
        }
        _ => Role::Unknown,
    }
}

/// Inspect an MCAP file: one streaming pass over its records.
pub fn inspect(path: &Path) -> Result<McapInfo, IngestError> {
    let io = |e| IngestError::file(path, crate::ingest::ErrorKind::Io(e));
    let file = std::fs::File::open(path).map_err(io)?;
    let size = file.metadata().map_err(io)?.len();
    inspect_from(file, size, path)
}

/// [`inspect`] over any reader of `size` bytes; `path` names it in messages.
pub fn inspect_from<R: std::io::Read>(
    source: R,
    size: u64,
    path: &Path,
) -> Result<McapInfo, IngestError> {
    let mut info = McapInfo {
        format: "mcap",
        profile: String::new(),
        library: String::new(),
        message_count: 0,
        schema_count: 0,
        channel_count: 0,
        attachment_count: 0,
        metadata: Vec::new(),
        start_time_ns: None,
        end_time_ns: None,
        channels: Vec::new(),
        skipped_topics: Vec::new(),
    };
    let mut schemas: BTreeMap<u16, SchemaDecl> = BTreeMap::new();
    let mut channels: BTreeMap<u16, (::mcap::records::Channel, Vec<u64>)> = BTreeMap::new();
    scan::for_each_record_in(source, size, path, |r| {
        match r {
            Record::Header(h) => {
                info.profile = h.profile;
                info.library = h.library;
            }
            Record::Schema { header, data } => remember_schema(&mut schemas, header, data),
            Record::Channel(c) => {
                channels.entry(c.id).or_insert((c, Vec::new()));
            }
            Record::Message { header, .. } => {
                info.message_count += 1;
                if let Some((_, times)) = channels.get_mut(&header.channel_id) {
                    times.push(header.log_time);
                }
                let t = header.log_time;
                info.start_time_ns = Some(info.start_time_ns.map_or(t, |s| s.min(t)));
                info.end_time_ns = Some(info.end_time_ns.map_or(t, |s| s.max(t)));
            }
            Record::Attachment { .. } => info.attachment_count += 1,
            Record::Metadata(m) => info.metadata.push(McapMetadata {
                name: m.name,
                metadata: m.metadata,
            }),
            _ => {}
        }
        Ok(())
    })?;
    info.schema_count = schemas.len();
    info.channel_count = channels.len();
    for (id, (c, mut times)) in channels {
        let schema = schemas.get(&c.schema_id);
        let role = role_of(schema, &c.message_encoding);
        if role == Role::Unknown {
            info.skipped_topics.push(c.topic.clone());
        }
        times.sort_unstable();
        let (rate_hz, time_gaps) = rate_and_gaps(&times);
        info.channels.push(McapChannel {
            id,
            topic: c.topic,
            schema: schema.map(|s| s.name.clone()).unwrap_or_default(),
            schema_encoding: schema.map(|s| s.encoding.clone()).unwrap_or_default(),
            message_encoding: c.message_encoding,
            message_count: times.len() as u64,
            first_log_time_ns: times.first().copied(),
            last_log_time_ns: times.last().copied(),
            rate_hz,
            time_gaps,
            metadata: c.metadata,
            role,
        });
    }
    info.skipped_topics.sort();
    info.skipped_topics.dedup();
    Ok(info)
}

/// Rate from sorted times (ns) and the count of intervals over 1.5 medians.
fn rate_and_gaps(times: &[u64]) -> (Option<f64>, usize) {
    if times.len() < 2 {
        return (None, 0);
    }
    let span = (times[times.len() - 1] - times[0]) as f64 * 1e-9;
    let rate = if span > 0.0 {
        Some((times.len() - 1) as f64 / span)
    } else {
        None
    };
    let mut d: Vec<u64> = times.windows(2).map(|w| w[1] - w[0]).collect();
    d.sort_unstable();
    let median = d[d.len() / 2] as f64;
    let gaps = d.iter().filter(|&&x| x as f64 > 1.5 * median).count();
    (rate, gaps)
}

impl McapInfo {
    /// A human-readable report.
    pub fn to_text(&self) -> String {
        use crate::format::count;
        use std::fmt::Write;
        let mut out = String::new();
        let _ = writeln!(out, "format: mcap");
        let _ = writeln!(
            out,
            "profile `{}`, library `{}`: {}, {}, {}, {}, {}",
            self.profile,
            self.library,
            count(self.message_count as usize, "message", "messages"),
            count(self.schema_count, "schema", "schemas"),
            count(self.channel_count, "channel", "channels"),
            count(self.attachment_count, "attachment", "attachments"),
            count(self.metadata.len(), "metadata record", "metadata records")
        );
        if let (Some(a), Some(b)) = (self.start_time_ns, self.end_time_ns) {
            let _ = writeln!(out, "time: {a} .. {b} ns ({:.3} s)", (b - a) as f64 * 1e-9);
        }
        for m in &self.metadata {
            let keys: Vec<&str> = m.metadata.keys().map(String::as_str).collect();
            let _ = writeln!(out, "metadata `{}`: {}", m.name, keys.join(", "));
        }
        for c in &self.channels {
            let _ = writeln!(
                out,
                "\n[{}] {} ({}; schema `{}` {}, messages {}): {} messages{}{}",
                c.id,
                c.topic,
                match c.role {
                    Role::Markers => "spinelab markers",
                    Role::Emg => "spinelab EMG",
                    Role::Ros2Markers => "ROS 2 markers",
                    Role::Unknown => "skipped",
                },
                c.schema,
                c.schema_encoding,
                c.message_encoding,
                c.message_count,
                c.rate_hz
                    .map(|r| format!(", {r:.3} Hz"))
                    .unwrap_or_default(),
                if c.time_gaps > 0 {
                    format!(", {} time gaps", c.time_gaps)
                } else {
                    String::new()
                }
            );
        }
        if !self.skipped_topics.is_empty() {
            let _ = writeln!(out, "\nskipped topics: {}", self.skipped_topics.join(", "));
        }
        out
    }
}
