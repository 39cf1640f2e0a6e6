//! The spinelab JSON profile: reading a trial (also from ROS 2 Markers);
//! [`super::write`] writes one.
//!
//! The writer stores SI values (`unit` `m` for markers, `V` for EMG) with
//! the shortest decimal that reads back to the same `f64`, so a trial written
//! and read again has the same bits.
//!
//! Beyond ../shared/spec/MCAP.md, so that nothing the trial model holds is
//! lost in a conversion (all optional; files without them read as before):
//! - an `/emg` block may carry, one entry per channel, `units` (the unit of
//!   that channel's samples; then any unit spinelab knows, or one it keeps as
//!   declared, not only volts: a C3D file's force-plate channels travel as
//!   `N`, `N m`, `m`), `file_units` (the unit the original file declared,
//!   e.g. `N mm`, which a C3D writer gives back) and `descriptions`; the
//!   block's `unit` is then the first channel's, for readers of the plain
//!   profile;
//! - the `/markers` channel's metadata may hold `descriptions`, a JSON
//!   object of marker name to description, and `events`, a JSON list of
//!   `{"context", "label", "time_s"}` on the trial's clock (C3D events).

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::path::Path;

use ::mcap::records::{MessageHeader, Record};

use super::{Role, SchemaDecl, remember_schema, role_of, ros2, scan};
use crate::ingest::error::{ErrorKind, IngestError};
use crate::model::{Channel, Markers, Signal};
use crate::units::{Quantity, Unit, parse_unit};

/// Schema name of the marker messages.
pub const MARKERS_SCHEMA: &str = "spinelab.Markers";
/// Schema name of the EMG blocks.
pub const EMG_SCHEMA: &str = "spinelab.EmgBlock";
/// Name of the trial metadata record.
pub const TRIAL_METADATA: &str = "spinelab.trial";
/// Time origin the writer uses (2023-11-14 22:13:20 UTC, in ns).
pub const WRITER_ORIGIN_NS: u64 = 1_700_000_000_000_000_000;

pub(super) const MARKERS_JSON_SCHEMA: &str = r#"{"$schema":"https://json-schema.org/draft/2020-12/schema","title":"spinelab.Markers","type":"object","required":["frame","unit","markers"],"properties":{"frame":{"type":"integer"},"unit":{"type":"string"},"markers":{"type":"object","additionalProperties":{"oneOf":[{"type":"null"},{"type":"array","items":{"type":"number"},"minItems":3,"maxItems":3}]}}}}"#;
pub(super) const EMG_JSON_SCHEMA: &str = r#"{"$schema":"https://json-schema.org/draft/2020-12/schema","title":"spinelab.EmgBlock","type":"object","required":["t0_ns","rate_hz","unit","channels","samples"],"properties":{"t0_ns":{"type":"integer"},"rate_hz":{"type":"number"},"unit":{"type":"string"},"channels":{"type":"array","items":{"type":"string"}},"units":{"type":"array","items":{"type":"string"}},"file_units":{"type":"array","items":{"type":"string"}},"descriptions":{"type":"array","items":{"type":"string"}},"samples":{"type":"array","items":{"type":"array","items":{"type":"number"}}}}}"#;

/// A channel's metadata entry `key` read as JSON (`None` when absent); an
/// entry that is not `what` is an error naming the channel.
fn json_metadata<T: serde::de::DeserializeOwned>(
    path: &Path,
    c: &::mcap::records::Channel,
    key: &str,
    what: &str,
) -> Result<Option<T>, IngestError> {
    let Some(text) = c.metadata.get(key) else {
        return Ok(None);
    };
    serde_json::from_str(text).map(Some).map_err(|e| {
        IngestError::file(
            path,
            ErrorKind::Other(format!(
                "channel `{}`: `{key}` metadata is not {what}: {e}",
                c.topic
            )),
        )
    })
}

/// Marker frame interval jitter allowed, as a fraction of the frame period.
pub const JITTER: f64 = 0.25;

/// A trial read from an MCAP file.
#[derive(Debug, Clone, PartialEq)]
pub struct McapTrial {
    /// EMG, if the file has an EMG stream.
    pub signal: Option<Signal>,
    /// Markers, if the file has a marker stream.
    pub markers: Option<Markers>,
    /// The `spinelab.trial` metadata record, if any.
    pub metadata: BTreeMap<String, String>,
}

/// A decoded EMG block.
pub(super) struct EmgBlock {
    pub(super) t0_ns: u64,
    rate_hz: f64,
    unit: String,
    channels: Vec<String>,
    /// Per channel, when the block says: (units, file units, descriptions).
    per_channel: PerChannel,
    pub(super) samples: Vec<Vec<f64>>,
}

/// EMG blocks as they arrive: joined into one run while each starts where
/// the last ended (within half a sample) with the same rate, channels and
/// units, as a file written in time order has them; any other block is kept
/// whole and sorted in at the end ([`EmgStream::into_blocks`]), where the
/// checks name a hole or an overlap.
#[derive(Default)]
struct EmgStream {
    /// The run's start and its blocks joined (the first block's header, all
    /// the samples).
    run: Option<(u64, EmgBlock)>,
    /// Samples per channel in the run.
    run_len: usize,
    /// Blocks that did not continue the run.
    blocks: Vec<(u64, EmgBlock)>,
}

impl EmgStream {
    fn push(&mut self, b: EmgBlock) {
        let n = b.samples.first().map_or(0, Vec::len);
        if self.blocks.is_empty() {
            match &mut self.run {
                Some((t0, r)) if continues(*t0, self.run_len, r, &b) => {
                    for (d, s) in r.samples.iter_mut().zip(b.samples) {
                        d.extend_from_slice(&s);
                    }
                    self.run_len += n;
                    return;
                }
                None if b.rate_hz > 0.0 => {
                    self.run_len = n;
                    self.run = Some((b.t0_ns, b));
                    return;
                }
                _ => {}
            }
        }
        self.blocks.push((b.t0_ns, b));
    }

    fn is_empty(&self) -> bool {
        self.run.is_none() && self.blocks.is_empty()
    }

    /// Every block, the run as one.
    fn into_blocks(self) -> Vec<(u64, EmgBlock)> {
        self.run.into_iter().chain(self.blocks).collect()
    }
}

/// Whether `b` continues a run from `t0` of `len` samples with `r`'s header.
fn continues(t0: u64, len: usize, r: &EmgBlock, b: &EmgBlock) -> bool {
    let period = 1e9 / r.rate_hz;
    let expected = t0 as f64 + len as f64 * period;
    b.rate_hz == r.rate_hz
        && b.channels == r.channels
        && b.unit == r.unit
        && b.per_channel == r.per_channel
        && (b.t0_ns as f64 - expected).abs() <= 0.5 * period
}

/// The optional per-channel lists of an EMG block.
#[derive(Debug, Clone, Default, PartialEq)]
struct PerChannel {
    units: Option<Vec<String>>,
    file_units: Option<Vec<String>>,
    descriptions: Option<Vec<String>>,
}

impl PerChannel {
    /// A list whose length is not the number of channels, by its field name.
    fn misfit(&self, channels: usize) -> Option<&'static str> {
        let bad = |l: &Option<Vec<String>>| l.as_ref().is_some_and(|l| l.len() != channels);
        [
            ("units", &self.units),
            ("file_units", &self.file_units),
            ("descriptions", &self.descriptions),
        ]
        .into_iter()
        .find(|(_, l)| bad(l))
        .map(|(n, _)| n)
    }
}

/// One marker frame before assembly.
struct Frame {
    time_ns: i128,
    frame: i64,
    /// (marker index, position in m)
    points: Vec<(usize, [f64; 3])>,
}

/// Marker frames of one stream.
struct MarkerStream {
    topic: String,
    rate_hz: Option<f64>,
    names: Vec<String>,
    /// The channel's `descriptions` metadata (marker name to description).
    descriptions: Option<BTreeMap<String, String>>,
    /// The channel's `events` metadata.
    events: Vec<crate::model::Event>,
    /// The frames that came in order, already as trajectories.
    run: Option<MarkerRun>,
    /// Frames that did not follow the run (held whole, sorted at the end).
    frames: Vec<Frame>,
}

/// Marker frames that arrived in order (consecutive frame numbers, each one
/// period after the last within [`JITTER`]), laid out as trajectories as they
/// come, so that a file written in time order (as spinelab writes) is never
/// held as frames: the memory is the trajectories themselves.
struct MarkerRun {
    first_frame: i64,
    /// Each frame's time stamp, ns.
    times: Vec<i128>,
    /// `positions[k][f]`, NaN where frame `f` lacks marker `k`.
    positions: Vec<Vec<[f64; 3]>>,
}

impl MarkerRun {
    fn start(f: Frame, names: usize) -> MarkerRun {
        let mut r = MarkerRun {
            first_frame: f.frame,
            times: Vec::new(),
            positions: Vec::new(),
        };
        r.append(f, names);
        r
    }

    /// Whether `f` is the next frame at `rate`.
    fn follows(&self, f: &Frame, rate: f64) -> bool {
        let period = 1e9 / rate;
        let last = *self.times.last().expect("a run has a frame");
        let dt = (f.time_ns - last) as f64;
        f.frame == self.first_frame + self.times.len() as i64
            && (dt - period).abs() <= JITTER * period
    }

    fn append(&mut self, f: Frame, names: usize) {
        let n = self.times.len();
        // a marker first seen now has been missing from every frame so far
        self.positions.resize_with(names, || vec![[f64::NAN; 3]; n]);
        for p in &mut self.positions {
            p.push([f64::NAN; 3]);
        }
        for (k, p) in f.points {
            self.positions[k][n] = p;
        }
        self.times.push(f.time_ns);
    }

    /// Back to frames (only when frames out of order must be sorted in).
    fn into_frames(self) -> Vec<Frame> {
        (0..self.times.len())
            .map(|i| Frame {
                time_ns: self.times[i],
                frame: self.first_frame + i as i64,
                points: (0..self.positions.len())
                    .filter(|&k| !self.positions[k][i][0].is_nan())
                    .map(|k| (k, self.positions[k][i]))
                    .collect(),
            })
            .collect()
    }
}

impl MarkerStream {
    /// Add a decoded frame: to the run while frames follow each other
    /// (streams with a known rate), else to the frames sorted at the end.
    fn push(&mut self, f: Frame) {
        if let (Some(rate), true) = (self.rate_hz, self.frames.is_empty()) {
            match &mut self.run {
                Some(r) if r.follows(&f, rate) => return r.append(f, self.names.len()),
                None => return self.run = Some(MarkerRun::start(f, self.names.len())),
                Some(_) => {}
            }
        }
        self.frames.push(f);
    }

    /// Whether any frame arrived.
    fn has_frames(&self) -> bool {
        self.run.is_some() || !self.frames.is_empty()
    }

    /// The earliest frame time, ns.
    fn first_time(&self) -> Option<i128> {
        let run = self.run.as_ref().map(|r| r.times[0]);
        self.frames.iter().map(|f| f.time_ns).chain(run).min()
    }

    /// The index of marker `name`, added if new; `hint` is where it is
    /// likely to be (its place in the frame: frames list markers alike).
    fn marker(&mut self, name: &str, hint: usize) -> usize {
        if self.names.get(hint).is_some_and(|n| n == name) {
            return hint;
        }
        match self.names.iter().position(|n| n == name) {
            Some(i) => i,
            None => {
                self.names.push(name.to_string());
                self.names.len() - 1
            }
        }
    }
}

pub(super) fn stream_err(path: &Path, topic: &str, time_s: f64, message: String) -> IngestError {
    IngestError::file(
        path,
        ErrorKind::McapStream {
            topic: topic.to_string(),
            time_s,
            message,
        },
    )
}

/// Read a trial: the spinelab JSON profile, or ROS 2 Markers. Other topics are
/// skipped; a channel on `/markers` or `/emg`, or a `.../Markers` ROS 2
/// schema, whose schema is not one of ours is an error quoting its name.
pub fn read(path: &Path) -> Result<McapTrial, IngestError> {
    let io = |e| IngestError::file(path, ErrorKind::Io(e));
    let file = std::fs::File::open(path).map_err(io)?;
    let size = file.metadata().map_err(io)?.len();
    read_in(file, size, path)
}

/// [`read`] from any reader of `size` bytes; `path` names it in messages.
///
/// Two stages overlap: a scoped thread reads and decompresses the file
/// (the `mcap` crate's chunk decompression is serial) and hands the records
/// on in batches of ~[`HANDOFF_BYTES`] through a channel of two, while this
/// thread takes them in and decodes the messages in parallel batches. At
/// most a few batches are in flight, so memory stays bounded by them and
/// the trial being assembled.
pub fn read_in<R: std::io::Read + Send>(
    file: R,
    size: u64,
    path: &Path,
) -> Result<McapTrial, IngestError> {
    type Batch = Vec<Record<'static>>;
    let mut reading = Reading::default();
    std::thread::scope(|scope| {
        let (tx, rx) = std::sync::mpsc::sync_channel::<Batch>(2);
        let producer = scope.spawn(move || {
            let (mut batch, mut bytes) = (Batch::new(), 0usize);
            scan::for_each_record_in(file, size, path, |r| {
                bytes += record_bytes(&r);
                batch.push(r.into_owned());
                if bytes >= HANDOFF_BYTES {
                    bytes = 0;
                    // a closed channel: the reader stopped at an error of its own
                    tx.send(std::mem::take(&mut batch))
                        .map_err(|_| stopped(path))?;
                }
                Ok(())
            })?;
            tx.send(batch).map_err(|_| stopped(path))?;
            Ok::<(), IngestError>(())
        });
        let taken = rx
            .iter()
            .flatten()
            .try_for_each(|r| reading.record(path, r));
        drop(rx);
        let scanned = producer.join().expect("the MCAP scanning thread panicked");
        // the reader's error is about a record the scanner had passed, so it
        // comes first in file order (the scanner then only saw the channel
        // close); else the scanner's own (it names the offset)
        taken.and(scanned)
    })?;
    reading.finish(path)
}

/// Bytes of records handed from the scanning thread at a time.
const HANDOFF_BYTES: usize = 4 << 20;

/// The payload size of a record, for batching.
fn record_bytes(r: &Record<'_>) -> usize {
    match r {
        Record::Message { data, .. } => data.len(),
        _ => 64,
    }
}

/// The scanning thread's error when the reading side has stopped first (never
/// returned: the reading side's own error is).
fn stopped(path: &Path) -> IngestError {
    IngestError::file(path, ErrorKind::Other("reading stopped".into()))
}

/// What [`read_in`] gathers from the records, in file order.
#[derive(Default)]
pub(super) struct Reading {
    /// Schemas by id.
    schemas: BTreeMap<u16, SchemaDecl>,
    /// Channels by id: role, topic and metadata.
    roles: BTreeMap<u16, (Role, String, BTreeMap<String, String>)>,
    /// The marker stream, once its channel is declared.
    markers: Option<MarkerStream>,
    /// Decoded EMG blocks with their start times.
    emg: EmgStream,
    /// The EMG stream's topic (empty until declared).
    emg_topic: String,
    /// The `spinelab.trial` metadata record.
    metadata: BTreeMap<String, String>,
    /// Messages waiting to be decoded.
    pending: Vec<Pending>,
    /// Bytes of the pending messages.
    pending_bytes: usize,
}

impl Reading {
    /// Take in one record.
    pub(super) fn record(&mut self, path: &Path, r: Record<'_>) -> Result<(), IngestError> {
        match r {
            Record::Schema { header, data } => remember_schema(&mut self.schemas, header, data),
            Record::Channel(c) => self.channel(path, c)?,
            Record::Message { header, data } => self.message(path, header, data)?,
            Record::Metadata(m) if m.name == TRIAL_METADATA => self.metadata = m.metadata,
            _ => {}
        }
        Ok(())
    }

    /// Take in a channel: its role, and the marker or EMG stream it starts.
    fn channel(&mut self, path: &Path, c: ::mcap::records::Channel) -> Result<(), IngestError> {
        if self.roles.contains_key(&c.id) {
            return Ok(());
        }
        let schema = self.schemas.get(&c.schema_id);
        let role = role_of(schema, &c.message_encoding);
        let name = schema.map(|s| s.name.as_str()).unwrap_or("");
        let ours_by_topic = c.topic == "/markers" || c.topic == "/emg";
        let ros_markers = name.ends_with("/Markers");
        if role == Role::Unknown && (ours_by_topic || ros_markers) {
            return Err(IngestError::file(
                path,
                ErrorKind::McapSchema {
                    topic: c.topic.clone(),
                    schema: name.to_string(),
                    encoding: c.message_encoding.clone(),
                },
            ));
        }
        if matches!(role, Role::Markers | Role::Ros2Markers) {
            self.marker_channel(path, &c, role)?;
        }
        if role == Role::Emg {
            if !self.emg_topic.is_empty() && self.emg_topic != c.topic {
                return Err(IngestError::file(
                    path,
                    ErrorKind::Other(format!(
                        "two EMG streams, `{}` and `{}` (expected one per trial)",
                        self.emg_topic, c.topic
                    )),
                ));
            }
            self.emg_topic = c.topic.clone();
        }
        self.roles.insert(c.id, (role, c.topic, c.metadata));
        Ok(())
    }

    /// Start the marker stream of a marker channel (one per trial), with its rate.
    fn marker_channel(
        &mut self,
        path: &Path,
        c: &::mcap::records::Channel,
        role: Role,
    ) -> Result<(), IngestError> {
        if let Some(m) = self.markers.as_ref().filter(|m| m.topic != c.topic) {
            return Err(IngestError::file(
                path,
                ErrorKind::Other(format!(
                    "two marker streams, `{}` and `{}` (expected one per trial)",
                    m.topic, c.topic
                )),
            ));
        }
        let rate_hz = match c.metadata.get("rate_hz") {
            Some(r) => Some(
                r.trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|r| *r > 0.0)
                    .ok_or_else(|| {
                        IngestError::file(path, ErrorKind::BadRate { found: r.clone() })
                    })?,
            ),
            None if role == Role::Markers => {
                return Err(IngestError::file(
                    path,
                    ErrorKind::Other(format!(
                        "channel `{}` has no `rate_hz` in its metadata (required for marker streams)",
                        c.topic
                    )),
                ));
            }
            None => None,
        };
        let descriptions = json_metadata(path, c, "descriptions", "a JSON object of strings")?;
        let events = json_metadata(path, c, "events", "a JSON list of {context, label, time_s}")?
            .unwrap_or_default();
        self.markers = Some(MarkerStream {
            topic: c.topic.clone(),
            rate_hz,
            names: Vec::new(),
            descriptions,
            events,
            run: None,
            frames: Vec::new(),
        });
        Ok(())
    }

    /// A message of a marker or EMG channel, to decode; `None` for the
    /// other channels' (skipped).
    pub(super) fn pending(
        &self,
        header: MessageHeader,
        data: std::borrow::Cow<'_, [u8]>,
    ) -> Option<Pending> {
        let (role, topic, _) = self.roles.get(&header.channel_id)?;
        (*role != Role::Unknown).then(|| Pending {
            role: *role,
            topic: topic.clone(),
            t: header.log_time,
            data: data.into_owned(),
        })
    }

    /// The `spinelab.trial` record's values (empty without one).
    pub(super) fn metadata(&self) -> &BTreeMap<String, String> {
        &self.metadata
    }

    /// The EMG stream's topic (empty without one).
    /// The marker stream's topic, once its channel is declared.
    pub(super) fn marker_topic(&self) -> Option<&str> {
        self.markers.as_ref().map(|m| m.topic.as_str())
    }

    pub(super) fn emg_topic(&self) -> &str {
        &self.emg_topic
    }

    /// Queue a marker or EMG message; decode the queue once it holds [`PENDING_BYTES`].
    fn message(
        &mut self,
        path: &Path,
        header: MessageHeader,
        data: std::borrow::Cow<'_, [u8]>,
    ) -> Result<(), IngestError> {
        let Some(p) = self.pending(header, data) else {
            return Ok(());
        };
        self.pending_bytes += p.data.len();
        self.pending.push(p);
        if self.pending_bytes >= PENDING_BYTES {
            apply(
                path,
                std::mem::take(&mut self.pending),
                &mut self.markers,
                &mut self.emg,
            )?;
            self.pending_bytes = 0;
        }
        Ok(())
    }

    /// Decode the messages still queued and assemble the trial.
    fn finish(mut self, path: &Path) -> Result<McapTrial, IngestError> {
        apply(path, self.pending, &mut self.markers, &mut self.emg)?;
        if self.markers.is_none() && self.emg.is_empty() {
            let topics: Vec<&str> = self.roles.values().map(|(_, t, _)| t.as_str()).collect();
            return Err(IngestError::file(
                path,
                ErrorKind::Other(format!(
                    "no marker or EMG stream of the spinelab profile or ROS 2 Markers (topics: {})",
                    if topics.is_empty() {
                        "none".to_string()
                    } else {
                        topics.join(", ")
                    }
                )),
            ));
        }
        let emg = self.emg.into_blocks();
        let origin = time_origin(path, &self.metadata, self.markers.as_ref(), &emg)?;
        let signal = if emg.is_empty() {
            None
        } else {
            Some(assemble_emg(path, &self.emg_topic, emg, origin)?)
        };
        let markers = match self.markers {
            Some(m) if m.has_frames() => Some(assemble_markers(path, m, origin)?),
            _ => None,
        };
        Ok(McapTrial {
            signal,
            markers,
            metadata: self.metadata,
        })
    }
}

/// The time origin, ns: the trial record's `time_origin_ns`, else the first time stamp.
fn time_origin(
    path: &Path,
    metadata: &BTreeMap<String, String>,
    markers: Option<&MarkerStream>,
    emg: &[(u64, EmgBlock)],
) -> Result<i128, IngestError> {
    let m = markers.and_then(MarkerStream::first_time);
    let e = emg.iter().map(|(t, _)| i128::from(*t)).min();
    origin_of(path, metadata, m.into_iter().chain(e).min())
}

/// The trial record's `time_origin_ns`, else `first` (the earliest time
/// stamp of the streams), else 0.
pub(super) fn origin_of(
    path: &Path,
    metadata: &BTreeMap<String, String>,
    first: Option<i128>,
) -> Result<i128, IngestError> {
    Ok(match metadata.get("time_origin_ns") {
        Some(v) => v.trim().parse::<i128>().map_err(|_| {
            IngestError::file(
                path,
                ErrorKind::Other(format!(
                    "`time_origin_ns` = `{v}` in `{TRIAL_METADATA}` is not an integer"
                )),
            )
        })?,
        None => first.unwrap_or(0),
    })
}

/// The `spinelab.trial` metadata record of an MCAP file, if it has one
/// (one streaming pass; messages are not decoded).
pub fn trial_metadata(path: &Path) -> Result<Option<BTreeMap<String, String>>, IngestError> {
    let mut found = None;
    scan::for_each_record(path, |r| {
        if let Record::Metadata(m) = r
            && m.name == TRIAL_METADATA
        {
            found = Some(m.metadata);
        }
        Ok(())
    })?;
    Ok(found)
}

/// Messages are decoded in parallel batches of about this many bytes (the
/// memory held besides the decoded arrays and the current chunk). 4 MB keeps
/// both cores busy (a batch is ~20 EMG blocks) and the peak of the
/// benchmark's 10-minute trial at 1.19 times its decoded size (16 MB: 1.46).
pub(super) const PENDING_BYTES: usize = 4 << 20;

/// A message waiting to be decoded.
pub(super) struct Pending {
    pub(super) role: Role,
    topic: String,
    /// Its log time, ns.
    pub(super) t: u64,
    pub(super) data: Vec<u8>,
}

/// A decoded message.
pub(super) enum Decoded<'a> {
    /// (frame, time, positions in m by marker name, the names borrowed from
    /// the message where they can be)
    Markers(i64, i128, Vec<(Cow<'a, str>, Option<[f64; 3]>)>),
    Emg(EmgBlock),
}

/// A `spinelab.Markers` message logged at `t`: positions in m.
fn marker_frame(
    data: &[u8],
    t: u64,
    bad_msg: impl Fn(u64, String) -> IngestError,
) -> Result<Decoded<'_>, IngestError> {
    let m = super::json::marker_frame(data)
        .map_err(|e| bad_msg(t, format!("not a spinelab.Markers message: {e}")))?;
    let unit = parse_unit(&m.unit)
        .filter(|u| u.quantity == Quantity::Length)
        .ok_or_else(|| {
            bad_msg(
                t,
                format!("marker unit `{}` is not a length (m, cm, mm)", m.unit),
            )
        })?;
    let points = m
        .markers
        .into_iter()
        .map(|(name, p)| (name, p.map(|p| p.map(|v| v * unit.to_si))))
        .collect();
    Ok(Decoded::Markers(m.frame, i128::from(t), points))
}

/// Decode one message (a pure function: run in parallel).
pub(super) fn decode<'a>(path: &Path, p: &'a Pending) -> Result<Decoded<'a>, IngestError> {
    let (topic, t) = (p.topic.as_str(), p.t);
    let bad_msg = |t: u64, e: String| stream_err(path, topic, t as f64 * 1e-9, e);
    match p.role {
        Role::Markers => marker_frame(&p.data, t, bad_msg),
        Role::Ros2Markers => {
            let m = ros2::decode(&p.data).map_err(|e| bad_msg(t, e))?;
            let points = m
                .markers
                .into_iter()
                .map(|(n, p)| (Cow::Owned(n), Some(p)))
                .collect();
            Ok(Decoded::Markers(
                i64::from(m.frame_number),
                m.stamp_ns,
                points,
            ))
        }
        Role::Emg => {
            let raw = super::json::emg_block(&p.data)
                .map_err(|e| bad_msg(t, format!("not a spinelab.EmgBlock message: {e}")))?;
            let samples = raw.samples;
            if samples.len() != raw.channels.len() {
                return Err(bad_msg(
                    raw.t0_ns,
                    format!(
                        "{} channels named, {} sample arrays",
                        raw.channels.len(),
                        samples.len()
                    ),
                ));
            }
            if samples.iter().any(|s| s.len() != samples[0].len()) {
                return Err(bad_msg(
                    raw.t0_ns,
                    "channels of one block differ in length".into(),
                ));
            }
            let per_channel = PerChannel {
                units: raw.units,
                file_units: raw.file_units,
                descriptions: raw.descriptions,
            };
            if let Some(field) = per_channel.misfit(raw.channels.len()) {
                return Err(bad_msg(
                    raw.t0_ns,
                    format!(
                        "`{field}` does not have one entry for each of the {} channels",
                        raw.channels.len()
                    ),
                ));
            }
            Ok(Decoded::Emg(EmgBlock {
                t0_ns: raw.t0_ns,
                rate_hz: raw.rate_hz,
                unit: raw.unit,
                channels: raw.channels,
                per_channel,
                samples,
            }))
        }
        Role::Unknown => unreachable!("unknown topics are not queued"),
    }
}

/// Decode a batch in parallel and add it, in file order (the first bad
/// message in file order is the error).
fn apply(
    path: &Path,
    batch: Vec<Pending>,
    markers: &mut Option<MarkerStream>,
    emg: &mut EmgStream,
) -> Result<(), IngestError> {
    use rayon::prelude::*;
    let decoded: Vec<Result<Decoded, IngestError>> =
        batch.par_iter().map(|p| decode(path, p)).collect();
    // (the batch is kept while the frames are taken: their names borrow it)
    for d in decoded {
        match d? {
            Decoded::Markers(frame, time_ns, named) => {
                let s = markers.as_mut().expect("marker stream declared");
                let mut points = Vec::with_capacity(named.len());
                let mut seen = vec![false; s.names.len() + named.len()];
                for (j, (name, p)) in named.into_iter().enumerate() {
                    let k = s.marker(&name, j);
                    if std::mem::replace(&mut seen[k], true) {
                        // one of the two positions would be dropped
                        return Err(stream_err(
                            path,
                            &s.topic,
                            time_ns as f64 * 1e-9,
                            format!("marker `{name}` appears twice in frame {frame}"),
                        ));
                    }
                    if let Some(p) = p {
                        points.push((k, p));
                    }
                }
                s.push(Frame {
                    time_ns,
                    frame,
                    points,
                });
            }
            Decoded::Emg(b) => emg.push(b),
        }
    }
    Ok(())
}

/// The EMG signal, in V, of the checked blocks of one stream.
fn assemble_emg(
    path: &Path,
    topic: &str,
    mut blocks: Vec<(u64, EmgBlock)>,
    origin: i128,
) -> Result<Signal, IngestError> {
    blocks.sort_by_key(|(t, _)| *t);
    let (mut signal, scale) = emg_header(path, topic, &blocks[0].1, origin)?;
    let at = |t: u64| (i128::from(t) - origin) as f64 * 1e-9;
    let total: usize = blocks.iter().map(|(_, b)| b.samples[0].len()).sum();
    check_emg_blocks(path, topic, &blocks, at)?;
    let data = emg_data(&mut blocks, total, &scale);
    for (c, d) in signal.channels.iter_mut().zip(data) {
        c.data = d;
    }
    Ok(signal)
}

/// The EMG signal a stream's first block (in time) describes, without
/// samples: rate, start on the trial's clock, channels and units; and each
/// channel's factor to SI.
pub(super) fn emg_header(
    path: &Path,
    topic: &str,
    first: &EmgBlock,
    origin: i128,
) -> Result<(Signal, Vec<f64>), IngestError> {
    let rate = first.rate_hz;
    let at = |t: u64| (i128::from(t) - origin) as f64 * 1e-9;
    if !(rate > 0.0) {
        return Err(stream_err(
            path,
            topic,
            at(first.t0_ns),
            format!("rate_hz {rate} is not > 0"),
        ));
    }
    let units = channel_units(first).map_err(|e| stream_err(path, topic, at(first.t0_ns), e))?;
    let descriptions = &first.per_channel.descriptions;
    let scale: Vec<f64> = units.iter().map(|(k, _)| *k).collect();
    let channels = first
        .channels
        .iter()
        .zip(units)
        .enumerate()
        .map(|(c, (name, (_, unit)))| Channel {
            description: descriptions
                .as_ref()
                .map_or_else(String::new, |d| d[c].clone()),
            // `<device> - <component>` as in Vicon exports
            component: name.rsplit(" - ").next().unwrap_or(name).to_string(),
            name: name.clone(),
            unit,
            data: Vec::new(),
        })
        .collect();
    let signal = Signal {
        rate_hz: rate,
        start_s: at(first.t0_ns),
        channels,
    };
    Ok((signal, scale))
}

/// Per channel of a block: the factor that takes its samples to SI, and the
/// unit the model records (the original file's, where the block names it).
/// Without `units`, the block's one `unit` must be a voltage (the plain
/// profile's EMG).
fn channel_units(b: &EmgBlock) -> Result<Vec<(f64, Unit)>, String> {
    let Some(units) = &b.per_channel.units else {
        let unit = parse_unit(&b.unit)
            .filter(|u| u.quantity == Quantity::Voltage)
            .ok_or_else(|| format!("EMG unit `{}` is not a voltage (V, mV, uV)", b.unit))?;
        return Ok(vec![(unit.to_si, unit); b.channels.len()]);
    };
    let kept = |u: &str| {
        parse_unit(u).unwrap_or(Unit {
            quantity: Quantity::Other,
            declared: u.to_string(),
            to_si: 1.0,
        })
    };
    Ok(units
        .iter()
        .enumerate()
        .map(|(c, u)| {
            let values = kept(u);
            let recorded = match &b.per_channel.file_units {
                Some(f) => Unit {
                    quantity: values.quantity,
                    declared: f[c].clone(),
                    to_si: parse_unit(&f[c])
                        .filter(|p| p.quantity == values.quantity)
                        .map_or(1.0, |p| p.to_si),
                },
                None => values.clone(),
            };
            (values.to_si, recorded)
        })
        .collect())
}

/// Check that the sorted blocks agree with the first and follow each other.
fn check_emg_blocks(
    path: &Path,
    topic: &str,
    blocks: &[(u64, EmgBlock)],
    at: impl Fn(u64) -> f64,
) -> Result<(), IngestError> {
    let first = &blocks[0].1;
    let start = blocks[0].0;
    let mut done = 0usize;
    for (_, b) in blocks {
        follows(first, (start, done), b).map_err(|e| stream_err(path, topic, at(b.t0_ns), e))?;
        done += b.samples[0].len();
    }
    Ok(())
}

/// Whether block `b` has `first`'s header and starts right after the `done`
/// samples from `start` (within half a sample); else what is wrong.
pub(super) fn follows(
    first: &EmgBlock,
    (start, done): (u64, usize),
    b: &EmgBlock,
) -> Result<(), String> {
    let rate = first.rate_hz;
    if b.rate_hz != rate
        || b.channels != first.channels
        || b.unit != first.unit
        || b.per_channel != first.per_channel
    {
        return Err(
            "a block's rate, units, descriptions or channels differ from the first block's".into(),
        );
    }
    // where this block should start: right after the samples so far
    let period_ns = 1e9 / rate;
    let expected = start as f64 + done as f64 * period_ns;
    let off = b.t0_ns as f64 - expected;
    if off.abs() > 0.5 * period_ns {
        let what = if off < 0.0 {
            "overlaps the block before"
        } else {
            "leaves a hole after the block before"
        };
        return Err(format!(
            "the EMG block {what} by {:.3} samples",
            off.abs() / period_ns
        ));
    }
    Ok(())
}

/// The blocks' samples joined per channel and scaled by the channel's `to_si`.
fn emg_data(blocks: &mut [(u64, EmgBlock)], total: usize, to_si: &[f64]) -> Vec<Vec<f64>> {
    // channel by channel, freeing each block's samples as they are copied:
    // the peak stays near one copy of the signal
    let mut data: Vec<Vec<f64>> = Vec::with_capacity(to_si.len());
    if let [(_, b)] = blocks {
        // one block (a file in time order, joined as it was read): the
        // channels move as they are, scaled in place
        for (mut d, &k) in std::mem::take(&mut b.samples).into_iter().zip(to_si) {
            if k != 1.0 {
                d.iter_mut().for_each(|v| *v *= k);
            }
            data.push(d);
        }
        return data;
    }
    for (c, &to_si) in to_si.iter().enumerate() {
        let mut d = Vec::with_capacity(total);
        for (_, b) in blocks.iter_mut() {
            let s = std::mem::take(&mut b.samples[c]);
            if to_si == 1.0 {
                d.extend_from_slice(&s);
            } else {
                d.extend(s.iter().map(|v| v * to_si));
            }
        }
        data.push(d);
    }
    data
}

/// The markers of one stream: its run as it is when every frame followed
/// in order (checked as they came), else all frames sorted by time and
/// checked.
fn assemble_markers(
    path: &Path,
    mut s: MarkerStream,
    origin: i128,
) -> Result<Markers, IngestError> {
    let at = |t: i128| (t - origin) as f64 * 1e-9;
    let (rate, first_frame, start_ns, positions) = match (s.run.take(), s.rate_hz) {
        (Some(mut run), Some(rate)) if s.frames.is_empty() => {
            // (markers first seen late were padded as they came: this only
            // guards the invariant of one trajectory per name)
            let n = run.times.len();
            run.positions
                .resize_with(s.names.len(), || vec![[f64::NAN; 3]; n]);
            (rate, run.first_frame, run.times[0], run.positions)
        }
        (run, _) => {
            s.frames
                .extend(run.into_iter().flat_map(MarkerRun::into_frames));
            s.frames.sort_by_key(|f| (f.time_ns, f.frame));
            let rate = match s.rate_hz {
                Some(r) => r,
                None => median_rate(path, &s, at)?,
            };
            check_marker_frames(path, &s, rate, at)?;
            let f0 = &s.frames[0];
            (rate, f0.frame, f0.time_ns, marker_positions(&s))
        }
    };
    let descriptions = match &s.descriptions {
        Some(d) => s
            .names
            .iter()
            .map(|n| d.get(n).cloned().unwrap_or_default())
            .collect(),
        None => Vec::new(),
    };
    Ok(Markers {
        descriptions,
        events: s.events,
        rate_hz: rate,
        first_frame,
        start_s: at(start_ns),
        names: s.names,
        positions,
    })
}

/// The rate of a stream without one (ROS 2), from the median frame interval.
fn median_rate(
    path: &Path,
    s: &MarkerStream,
    at: impl Fn(i128) -> f64,
) -> Result<f64, IngestError> {
    if s.frames.len() < 2 {
        return Err(stream_err(
            path,
            &s.topic,
            at(s.frames[0].time_ns),
            "one marker frame: no rate".into(),
        ));
    }
    let mut d: Vec<i128> = s
        .frames
        .windows(2)
        .map(|w| w[1].time_ns - w[0].time_ns)
        .collect();
    d.sort_unstable();
    let med = d[d.len() / 2];
    if med <= 0 {
        return Err(stream_err(
            path,
            &s.topic,
            at(s.frames[0].time_ns),
            "frames share one time stamp".into(),
        ));
    }
    Ok(1e9 / med as f64)
}

/// Check that frame numbers follow each other at the period of `rate` (± [`JITTER`]).
fn check_marker_frames(
    path: &Path,
    s: &MarkerStream,
    rate: f64,
    at: impl Fn(i128) -> f64,
) -> Result<(), IngestError> {
    let period = 1e9 / rate;
    for w in s.frames.windows(2) {
        if w[1].frame != w[0].frame + 1 {
            return Err(stream_err(
                path,
                &s.topic,
                at(w[1].time_ns),
                format!(
                    "frame {} follows frame {} (expected {})",
                    w[1].frame,
                    w[0].frame,
                    w[0].frame + 1
                ),
            ));
        }
        let dt = (w[1].time_ns - w[0].time_ns) as f64;
        if (dt - period).abs() > JITTER * period {
            return Err(stream_err(
                path,
                &s.topic,
                at(w[1].time_ns),
                format!(
                    "the frame interval is {:.3} ms, expected {:.3} ms at {rate} Hz (tolerance {:.0} %)",
                    dt * 1e-6,
                    period * 1e-6,
                    JITTER * 100.0
                ),
            ));
        }
    }
    Ok(())
}

/// Each marker's positions by frame (NaN where a frame lacks it).
fn marker_positions(s: &MarkerStream) -> Vec<Vec<[f64; 3]>> {
    let n = s.frames.len();
    let mut positions = vec![vec![[f64::NAN; 3]; n]; s.names.len()];
    for (f, frame) in s.frames.iter().enumerate() {
        for &(k, p) in &frame.points {
            positions[k][f] = p;
        }
    }
    positions
}

/// The `spinelab.trial` record of a trial (what session discovery reads back
/// from an MCAP file the trial pattern does not name).
pub fn trial_record(t: &crate::model::TrialMeta) -> BTreeMap<String, String> {
    let mut m = BTreeMap::from([("subject".to_string(), t.subject.clone())]);
    match &t.kind {
        crate::model::TrialKind::Mvc { muscles } => {
            m.insert("kind".into(), "mvc".into());
            m.insert("muscles".into(), muscles.join(","));
        }
        crate::model::TrialKind::Task => {
            m.insert("kind".into(), "trial".into());
            m.insert("exo".into(), t.exo.to_string());
            m.insert("load_kg".into(), t.load_kg.to_string());
            m.insert("repetition".into(), t.repetition.to_string());
        }
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    fn block(json: &str) -> Result<(), IngestError> {
        let p = Pending {
            role: Role::Emg,
            topic: "/emg".into(),
            t: 0,
            data: json.as_bytes().to_vec(),
        };
        decode(Path::new("t.mcap"), &p).map(|_| ())
    }

    #[test]
    fn per_channel_lists_must_have_one_entry_per_channel() {
        let ok = r#"{"t0_ns":0,"rate_hz":10,"unit":"V","channels":["A","B"],"units":["V","N"],"samples":[[1],[2]]}"#;
        assert!(block(ok).is_ok());
        for field in ["units", "file_units", "descriptions"] {
            let bad = format!(
                r#"{{"t0_ns":0,"rate_hz":10,"unit":"V","channels":["A","B"],"{field}":["V"],"samples":[[1],[2]]}}"#
            );
            let Err(e) = block(&bad) else {
                panic!("{field} of one entry for two channels was read")
            };
            let e = e.to_string();
            assert!(
                e.contains(&format!(
                    "`{field}` does not have one entry for each of the 2 channels"
                )),
                "{e}"
            );
        }
    }

    #[test]
    fn without_units_the_block_unit_must_be_a_voltage() {
        let b = |unit: &str| EmgBlock {
            t0_ns: 0,
            rate_hz: 10.0,
            unit: unit.into(),
            channels: vec!["A".into()],
            per_channel: PerChannel::default(),
            samples: vec![vec![1.0]],
        };
        let mv = channel_units(&b("mV")).unwrap();
        assert_eq!((mv[0].0, mv[0].1.declared.as_str()), (1e-3, "mV"));
        assert!(
            channel_units(&b("N"))
                .unwrap_err()
                .contains("is not a voltage")
        );
        // with `units`, any unit; an unknown one is kept as declared
        let mut k = b("V");
        k.per_channel.units = Some(vec!["furlong".into()]);
        let u = channel_units(&k).unwrap();
        assert_eq!((u[0].0, u[0].1.quantity), (1.0, Quantity::Other));
    }
}
