//! Writing a trial in the spinelab JSON profile ([`super::profile`] reads
//! it): chunked, zstd, with summary and message indexes; the
//! `spinelab.trial` record (with `time_origin_ns`) before the messages, so
//! that a reader that streams the file knows the time origin before the
//! first message. Times are `WRITER_ORIGIN_NS + t`, t in s on the trial's
//! clock, rounded to the ns.
//!
//! [`write`] takes a whole trial; [`EmgWriter`] takes an analog signal a
//! block at a time (`spinelab convert --stream`), in memory bounded by the
//! MCAP chunk and one message. Both cut the signal into messages of
//! [`WriteMeta::block`] samples counted from its first sample and encode
//! them with the same function, so a signal written either way gives the
//! same bytes.

use std::collections::BTreeMap;
use std::io::{Seek, Write};

use ::mcap::records::{MessageHeader, Metadata};

use super::profile::{EMG_JSON_SCHEMA, EMG_SCHEMA, MARKERS_JSON_SCHEMA, MARKERS_SCHEMA};
use super::profile::{TRIAL_METADATA, WRITER_ORIGIN_NS};
use crate::model::{Markers, Signal};

/// What the writer needs besides the data.
#[derive(Debug, Clone, Default)]
pub struct WriteMeta {
    /// The `spinelab.trial` record (`time_origin_ns` is added).
    pub trial: BTreeMap<String, String>,
    /// Samples per EMG block.
    pub block: usize,
}

/// Why a trial cannot be written in the profile.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    /// Two markers share a name: the marker message is an object keyed by
    /// name, so one of them would be lost.
    #[error(
        "markers {first} and {second} are both named `{name}`; the marker message keys markers by name, so one would be lost (rename one)"
    )]
    DuplicateMarker {
        /// The name.
        name: String,
        /// Its first marker (1-based).
        first: usize,
        /// The second (1-based).
        second: usize,
    },
    /// A block of the streamed signal does not have one column per channel.
    #[error("a block has {got} channels, the signal {expected}")]
    Channels {
        /// The header's channels.
        expected: usize,
        /// The block's.
        got: usize,
    },
    /// The MCAP writer failed.
    #[error(transparent)]
    Mcap(#[from] ::mcap::McapError),
}

/// The first marker name used twice, as a [`WriteError`].
fn duplicate_marker(m: &Markers) -> Option<WriteError> {
    let mut first: BTreeMap<&str, usize> = BTreeMap::new();
    for (i, n) in m.names.iter().enumerate() {
        if let Some(&j) = first.get(n.as_str()) {
            return Some(WriteError::DuplicateMarker {
                name: n.clone(),
                first: j + 1,
                second: i + 1,
            });
        }
        first.insert(n, i);
    }
    None
}

/// A writer with the profile's options and the trial record written.
fn open<W: Write + Seek>(w: W, meta: &WriteMeta) -> Result<::mcap::Writer<W>, WriteError> {
    let mut out = ::mcap::WriteOptions::new()
        .compression(Some(::mcap::Compression::Zstd))
        .profile("spinelab")
        .library(concat!("spinelab ", env!("CARGO_PKG_VERSION")))
        .create(w)?;
    let mut trial = meta.trial.clone();
    trial.insert("time_origin_ns".into(), WRITER_ORIGIN_NS.to_string());
    out.write_metadata(&Metadata {
        name: TRIAL_METADATA.into(),
        metadata: trial,
    })?;
    Ok(out)
}

/// Write a trial: the markers' messages, then the EMG blocks. Markers that
/// share a name are refused ([`WriteError::DuplicateMarker`]) before
/// anything is written.
pub fn write<W: Write + Seek>(
    w: W,
    signal: Option<&Signal>,
    markers: Option<&Markers>,
    meta: &WriteMeta,
) -> Result<(), WriteError> {
    if let Some(e) = markers.and_then(duplicate_marker) {
        return Err(e);
    }
    let mut out = open(w, meta)?;
    let mut buf: Vec<u8> = Vec::new();
    if let Some(m) = markers {
        write_markers(&mut out, m, &mut buf)?;
    }
    if let Some(s) = signal {
        let mut emg = EmgChannel::add(&mut out, s)?;
        for start in (0..s.len()).step_by(meta.block.max(1)) {
            let end = (start + meta.block.max(1)).min(s.len());
            let samples: Vec<&[f64]> = s.channels.iter().map(|c| &c.data[start..end]).collect();
            emg.message(&mut out, &samples, &mut buf)?;
        }
    }
    out.finish()?;
    Ok(())
}

/// The writer's time stamp of `t` seconds: `WRITER_ORIGIN_NS + t`, in ns.
fn writer_ns(t: f64) -> u64 {
    WRITER_ORIGIN_NS.wrapping_add_signed((t * 1e9).round() as i64)
}

/// Write the `/markers` channel: one message per frame (`buf` is reused).
fn write_markers<W: Write + Seek>(
    out: &mut ::mcap::Writer<W>,
    m: &Markers,
    buf: &mut Vec<u8>,
) -> Result<(), ::mcap::McapError> {
    let schema = out.add_schema(MARKERS_SCHEMA, "jsonschema", MARKERS_JSON_SCHEMA.as_bytes())?;
    let mut md = BTreeMap::new();
    md.insert("rate_hz".to_string(), format!("{:?}", m.rate_hz));
    md.insert("up_axis".to_string(), "z".to_string());
    if m.descriptions.len() == m.names.len() && m.descriptions.iter().any(|d| !d.is_empty()) {
        let d: BTreeMap<&str, &str> = m
            .names
            .iter()
            .zip(&m.descriptions)
            .map(|(n, d)| (n.as_str(), d.as_str()))
            .collect();
        md.insert(
            "descriptions".to_string(),
            serde_json::to_string(&d).map_err(json_err)?,
        );
    }
    if !m.events.is_empty() {
        md.insert(
            "events".to_string(),
            serde_json::to_string(&m.events).map_err(json_err)?,
        );
    }
    let ch = out.add_channel(schema, "/markers", "json", &md)?;
    for f in 0..m.frames() {
        buf.clear();
        // the markers object in the model's order
        buf.extend_from_slice(
            format!(
                "{{\"frame\":{},\"unit\":\"m\",\"markers\":{{",
                m.first_frame + f as i64
            )
            .as_bytes(),
        );
        for (k, name) in m.names.iter().enumerate() {
            if k > 0 {
                buf.push(b',');
            }
            serde_json::to_writer(&mut *buf, name).map_err(json_err)?;
            buf.push(b':');
            let p = m.positions[k][f];
            if p.iter().any(|v| v.is_nan()) {
                buf.extend_from_slice(b"null");
            } else {
                serde_json::to_writer(&mut *buf, &p).map_err(json_err)?;
            }
        }
        buf.extend_from_slice(b"}}");
        let t = writer_ns(m.time_of(f));
        out.write_to_known_channel(
            &MessageHeader {
                channel_id: ch,
                sequence: f as u32,
                log_time: t,
                publish_time: t,
            },
            buf,
        )?;
    }
    Ok(())
}

/// One `/emg` message as JSON: the fields in name order (the order the
/// profile's writer has always used).
#[derive(serde::Serialize)]
struct EmgMessage<'a> {
    channels: &'a [String],
    descriptions: &'a [String],
    file_units: &'a [String],
    rate_hz: f64,
    samples: &'a [&'a [f64]],
    t0_ns: u64,
    unit: &'a str,
    units: &'a [String],
}

/// The `/emg` channel: what every message repeats, and where the next one
/// starts.
struct EmgChannel {
    id: u16,
    /// A signal without samples: rate, start, channels.
    clock: Signal,
    names: Vec<String>,
    /// The samples' SI units, the units each came from, descriptions.
    units: Vec<String>,
    file_units: Vec<String>,
    descriptions: Vec<String>,
    /// Messages and samples written.
    messages: u32,
    samples: usize,
}

impl EmgChannel {
    /// Declare the channel of `s`'s channels (its samples are not read).
    fn add<W: Write + Seek>(
        out: &mut ::mcap::Writer<W>,
        s: &Signal,
    ) -> Result<EmgChannel, ::mcap::McapError> {
        let schema = out.add_schema(EMG_SCHEMA, "jsonschema", EMG_JSON_SCHEMA.as_bytes())?;
        let md = BTreeMap::from([("rate_hz".to_string(), format!("{:?}", s.rate_hz))]);
        let id = out.add_channel(schema, "/emg", "json", &md)?;
        let each = |f: fn(&crate::model::Channel) -> String| s.channels.iter().map(f).collect();
        Ok(EmgChannel {
            id,
            clock: Signal {
                rate_hz: s.rate_hz,
                start_s: s.start_s,
                channels: Vec::new(),
            },
            names: each(|c| c.name.clone()),
            // the samples are SI; the unit each came from and its description travel too
            units: each(|c| c.unit.si_name().to_string()),
            file_units: each(|c| c.unit.declared.clone()),
            descriptions: each(|c| c.description.clone()),
            messages: 0,
            samples: 0,
        })
    }

    /// Write the next message: `samples`, one slice per channel, the
    /// samples that follow the last message's.
    fn message<W: Write + Seek>(
        &mut self,
        out: &mut ::mcap::Writer<W>,
        samples: &[&[f64]],
        buf: &mut Vec<u8>,
    ) -> Result<(), ::mcap::McapError> {
        let t0 = writer_ns(self.clock.time_of(self.samples));
        let m = EmgMessage {
            channels: &self.names,
            descriptions: &self.descriptions,
            file_units: &self.file_units,
            rate_hz: self.clock.rate_hz,
            samples,
            t0_ns: t0,
            unit: self.units.first().map_or("V", String::as_str),
            units: &self.units,
        };
        buf.clear();
        serde_json::to_writer(&mut *buf, &m).map_err(json_err)?;
        out.write_to_known_channel(
            &MessageHeader {
                channel_id: self.id,
                sequence: self.messages,
                log_time: t0,
                publish_time: t0,
            },
            buf,
        )?;
        self.messages += 1;
        self.samples += samples.first().map_or(0, |c| c.len());
        Ok(())
    }
}

/// A trial of analog channels only, written a block at a time: the samples
/// of a message are held until it is full ([`WriteMeta::block`]), the
/// messages in the MCAP writer's chunk until it is full; nothing else.
pub struct EmgWriter<W: Write + Seek> {
    out: ::mcap::Writer<W>,
    emg: EmgChannel,
    block: usize,
    /// Samples of the message being filled, per channel.
    held: Vec<Vec<f64>>,
    buf: Vec<u8>,
}

impl<W: Write + Seek> std::fmt::Debug for EmgWriter<W> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EmgWriter")
            .field("channels", &self.emg.names)
            .field("samples", &self.emg.samples)
            .finish_non_exhaustive()
    }
}

impl<W: Write + Seek> EmgWriter<W> {
    /// Start the file: the trial record, the `/emg` channel of `header`'s
    /// channels, rate and start time (its samples are not read).
    pub fn create(w: W, header: &Signal, meta: &WriteMeta) -> Result<Self, WriteError> {
        let mut out = open(w, meta)?;
        let emg = EmgChannel::add(&mut out, header)?;
        Ok(EmgWriter {
            out,
            emg,
            block: meta.block.max(1),
            held: vec![Vec::new(); header.channels.len()],
            buf: Vec::new(),
        })
    }

    /// The next samples, one column per channel (the columns of equal
    /// length); every full message is written.
    pub fn push(&mut self, columns: &[Vec<f64>]) -> Result<(), WriteError> {
        if columns.len() != self.held.len() {
            return Err(WriteError::Channels {
                expected: self.held.len(),
                got: columns.len(),
            });
        }
        let n = columns.first().map_or(0, Vec::len);
        let mut at = 0;
        while at < n {
            // a whole message straight from the columns, when none is held
            if self.held[0].is_empty() && n - at >= self.block {
                let samples: Vec<&[f64]> =
                    columns.iter().map(|c| &c[at..at + self.block]).collect();
                self.emg.message(&mut self.out, &samples, &mut self.buf)?;
                at += self.block;
                continue;
            }
            let take = (self.block - self.held[0].len()).min(n - at);
            for (h, c) in self.held.iter_mut().zip(columns) {
                h.extend_from_slice(&c[at..at + take]);
            }
            at += take;
            if self.held[0].len() == self.block {
                self.flush()?;
            }
        }
        Ok(())
    }

    fn flush(&mut self) -> Result<(), WriteError> {
        let samples: Vec<&[f64]> = self.held.iter().map(Vec::as_slice).collect();
        self.emg.message(&mut self.out, &samples, &mut self.buf)?;
        self.held.iter_mut().for_each(Vec::clear);
        Ok(())
    }

    /// The last, shorter message, the summary and the footer; the samples
    /// written per channel.
    pub fn finish(mut self) -> Result<usize, WriteError> {
        if self.held.first().is_some_and(|h| !h.is_empty()) {
            self.flush()?;
        }
        self.out.finish()?;
        Ok(self.emg.samples)
    }
}

fn json_err(e: serde_json::Error) -> ::mcap::McapError {
    ::mcap::McapError::Io(std::io::Error::other(e))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Channel;
    use crate::units::parse_unit;

    fn signal(n: usize) -> Signal {
        let ch = |name: &str, unit: &str, k: f64| Channel {
            description: format!("{name} sensor"),
            name: name.into(),
            component: name.into(),
            unit: parse_unit(unit).unwrap(),
            data: (0..n).map(|i| (i as f64 * k).sin() * 1e-3).collect(),
        };
        Signal {
            rate_hz: 2000.0,
            start_s: 0.25,
            channels: vec![ch("A", "mV", 0.1), ch("B", "V", 0.37)],
        }
    }

    fn whole(s: &Signal, meta: &WriteMeta) -> Vec<u8> {
        let mut out = std::io::Cursor::new(Vec::new());
        write(&mut out, Some(s), None, meta).unwrap();
        out.into_inner()
    }

    #[test]
    fn a_signal_pushed_in_any_blocks_is_the_whole_signal_written() {
        let s = signal(2_537);
        let meta = WriteMeta {
            trial: BTreeMap::from([("source".into(), "t".into())]),
            block: 100,
        };
        let expected = whole(&s, &meta);
        // blocks shorter, equal to and longer than a message, and empty ones
        for cut in [1usize, 37, 100, 999, 2_537, 10_000] {
            let mut out = std::io::Cursor::new(Vec::new());
            let mut w = EmgWriter::create(&mut out, &s, &meta).unwrap();
            for cols in s.blocks(cut) {
                w.push(&cols).unwrap();
                w.push(&[Vec::new(), Vec::new()]).unwrap();
            }
            assert_eq!(w.finish().unwrap(), s.len());
            assert!(out.into_inner() == expected, "blocks of {cut}");
        }
    }

    #[test]
    fn a_block_of_other_channels_is_refused() {
        let s = signal(10);
        let mut out = std::io::Cursor::new(Vec::new());
        let mut w = EmgWriter::create(&mut out, &s, &WriteMeta::default()).unwrap();
        let e = w.push(&[vec![1.0]]).unwrap_err();
        assert_eq!(e.to_string(), "a block has 1 channels, the signal 2");
    }
}
