//! Writing a trial as C3D: Intel processor, float storage, points in mm.
//!
//! Enough of the format for every reader (ezc3d, py-c3d, Nexus, this crate's):
//! the header, `POINT` (USED, SCALE -1, RATE, DATA_START, FRAMES, LABELS,
//! DESCRIPTIONS, UNITS `mm`), `ANALOG` (USED, LABELS, DESCRIPTIONS, UNITS,
//! SCALE 1, OFFSET 0, GEN_SCALE 1, RATE) and
//! `TRIAL:ACTUAL_START_FIELD`/`ACTUAL_END_FIELD`; lists longer than 255
//! entries continue in `LABELS2`, `SCALE2`, ... Gaps are written as `0 0 0`
//! with residual -1. Samples are stored as 32-bit floats (about 7 significant
//! digits). Nothing is lost that the model holds: descriptions are the
//! channels' and markers' own (empty strings for a trial from a format
//! without them), and each analog channel is written in the unit its source
//! declared (`ANALOG:UNITS`; a force plate's `N mm` moment stays in N mm,
//! values divided by the unit's factor to SI). An analog channel's label
//! is `<device>.<component>` so that reading it back gives the same component
//! (a Nexus CSV channel `Noraxon - TES` becomes `Noraxon.TES`).

use crate::model::{Markers, Signal};

/// Why a trial cannot be written as C3D.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WriteError {
    /// Nothing to write.
    #[error("the trial has neither markers nor analog channels")]
    Empty,
    /// The analog rate is not a whole multiple of the marker rate.
    #[error(
        "the analog rate {analog_hz} Hz is not a whole multiple of the marker rate {marker_hz} Hz"
    )]
    Rates {
        /// Analog rate.
        analog_hz: f64,
        /// Marker rate.
        marker_hz: f64,
    },
    /// Analog samples and marker frames do not cover the same time.
    #[error("{samples} analog samples are not {frames} frames × {per_frame} samples per frame")]
    Lengths {
        /// Samples per channel.
        samples: usize,
        /// Marker frames.
        frames: usize,
        /// Samples per frame.
        per_frame: usize,
    },
    /// A number the format cannot hold.
    #[error("{what} is {value}, beyond what C3D can hold ({limit})")]
    Limit {
        /// What.
        what: &'static str,
        /// The value.
        value: String,
        /// The limit.
        limit: &'static str,
    },
}

fn limit(what: &'static str, value: impl ToString, limit: &'static str) -> WriteError {
    WriteError::Limit {
        what,
        value: value.to_string(),
        limit,
    }
}

/// A parameter's data.
enum Data {
    Int(Vec<i16>),
    Float(Vec<f32>),
    /// Floats as a `[2, n]` array (pairs: EVENT:TIMES as minutes, seconds).
    Pairs(Vec<f32>),
    Text(Vec<String>),
}

/// The parameter section being built.
struct Section {
    bytes: Vec<u8>,
    /// Position of the last item's `next` offset.
    last_next: Option<usize>,
}

impl Section {
    fn new() -> Self {
        Section {
            bytes: vec![0x01, 0x50, 0, 84],
            last_next: None,
        }
    }

    fn item(&mut self, id: i8, name: &str, body: &[u8]) {
        self.bytes.push(name.len() as u8);
        self.bytes.push(id as u8);
        self.bytes.extend_from_slice(name.as_bytes());
        let next = (2 + body.len()) as i16;
        self.last_next = Some(self.bytes.len());
        self.bytes.extend_from_slice(&next.to_le_bytes());
        self.bytes.extend_from_slice(body);
    }

    fn group(&mut self, id: i8, name: &str) {
        self.item(-id, name, &[0]);
    }

    /// A parameter of group `id`; `Text` is a char array `[width, count]`.
    fn param(&mut self, id: i8, name: &str, data: &Data) {
        let mut body = Vec::new();
        match data {
            Data::Int(v) => {
                body.push(2);
                dims(&mut body, v.len());
                for x in v {
                    body.extend_from_slice(&x.to_le_bytes());
                }
            }
            Data::Float(v) => {
                body.push(4);
                dims(&mut body, v.len());
                for x in v {
                    body.extend_from_slice(&x.to_le_bytes());
                }
            }
            Data::Pairs(v) => {
                body.extend_from_slice(&[4, 2, 2, (v.len() / 2) as u8]);
                for x in v {
                    body.extend_from_slice(&x.to_le_bytes());
                }
            }
            Data::Text(v) => {
                body.push(0xff);
                let width = v.iter().map(|s| s.len()).max().unwrap_or(0).max(1);
                body.extend_from_slice(&[2, width as u8, v.len() as u8]);
                for s in v {
                    body.extend_from_slice(s.as_bytes());
                    body.extend(std::iter::repeat_n(b' ', width - s.len()));
                }
            }
        }
        body.push(0); // no description
        self.item(id, name, &body);
    }

    /// `NAME`, `NAME2`, ... of at most 255 entries each.
    fn list(&mut self, id: i8, name: &str, data: Data) {
        let chunks: Vec<Data> = match data {
            Data::Int(v) => v.chunks(255).map(|c| Data::Int(c.to_vec())).collect(),
            Data::Float(v) => v.chunks(255).map(|c| Data::Float(c.to_vec())).collect(),
            Data::Pairs(v) => v.chunks(510).map(|c| Data::Pairs(c.to_vec())).collect(),
            Data::Text(v) => v.chunks(255).map(|c| Data::Text(c.to_vec())).collect(),
        };
        for (k, c) in chunks.iter().enumerate() {
            let n = if k == 0 {
                name.to_string()
            } else {
                format!("{name}{}", k + 1)
            };
            self.param(id, &n, c);
        }
    }

    /// The finished section in whole blocks, and their count.
    fn finish(mut self) -> (Vec<u8>, usize) {
        if let Some(at) = self.last_next {
            self.bytes[at..at + 2].copy_from_slice(&0i16.to_le_bytes());
        }
        let blocks = self.bytes.len().div_ceil(512);
        self.bytes.resize(blocks * 512, 0);
        self.bytes[2] = blocks as u8;
        (self.bytes, blocks)
    }
}

/// One dimension of `n` entries (a scalar has none).
fn dims(body: &mut Vec<u8>, n: usize) {
    if n == 1 {
        body.push(0);
    } else {
        body.extend_from_slice(&[1, n as u8]);
    }
}

/// The frame layout of the file: rate, frames, first frame, analog samples
/// per frame, and the counts.
#[derive(Debug, Clone, Copy)]
struct Shape {
    rate: f64,
    frames: usize,
    first: i64,
    last: i64,
    spf: usize,
    n_points: usize,
    channels: usize,
}

/// The bytes of a C3D file holding `markers` and `signal`.
pub fn to_c3d(signal: Option<&Signal>, markers: Option<&Markers>) -> Result<Vec<u8>, WriteError> {
    let signal = signal.filter(|s| !s.channels.is_empty());
    let markers = markers.filter(|m| !m.names.is_empty());
    let shape = shape(signal, markers)?;
    check_limits(&shape, signal, markers)?;
    let mut out = head(&shape, signal, markers)?;
    write_frames(&mut out, &shape, signal, markers);
    let len = out.len().div_ceil(512) * 512;
    out.resize(len, 0);
    Ok(out)
}

/// The header block and the parameter section.
fn head(
    shape: &Shape,
    signal: Option<&Signal>,
    markers: Option<&Markers>,
) -> Result<Vec<u8>, WriteError> {
    let labels = analog_labels(signal);
    if let Some(l) = labels.iter().find(|l| l.len() > 255) {
        return Err(limit("an analog label's length", l.len(), "255 bytes"));
    }
    let (params, data_block) = parameters(shape, signal, markers, labels)?;
    let mut out = header(shape, data_block);
    out.extend_from_slice(&params);
    Ok(out)
}

/// Why a streamed C3D cannot be written.
#[derive(Debug, thiserror::Error)]
pub enum StreamError {
    /// What C3D cannot hold.
    #[error(transparent)]
    Format(#[from] WriteError),
    /// The output failed.
    #[error(transparent)]
    Io(#[from] std::io::Error),
}

/// Analog channels alone written as C3D a block at a time
/// (`convert --stream`): the head first with no frames, the frames as they
/// come, then the head again with their count over the first (its length
/// does not depend on the count: the 16-bit frame words are capped and
/// `TRIAL:ACTUAL_END_FIELD` holds the last frame in two words). The file
/// has the bytes [`to_c3d`] gives for the same signal.
#[derive(Debug)]
pub struct AnalogWriter<W: std::io::Write + std::io::Seek> {
    out: W,
    /// The channels without samples, rate, start time.
    header: Signal,
    frames: usize,
    head_len: usize,
    buf: Vec<u8>,
}

impl<W: std::io::Write + std::io::Seek> AnalogWriter<W> {
    /// Write the head of `header`'s channels, rate and start (its samples
    /// are not read); what C3D cannot hold is refused first.
    pub fn create(mut out: W, header: &Signal) -> Result<Self, StreamError> {
        let header = Signal {
            channels: header
                .channels
                .iter()
                .map(|c| crate::model::Channel {
                    data: Vec::new(),
                    ..c.clone()
                })
                .collect(),
            ..header.clone()
        };
        if header.channels.is_empty() {
            return Err(WriteError::Empty.into());
        }
        let shape = analog_shape(&header, 0);
        check_limits(&shape, Some(&header), None)?;
        let head = head(&shape, Some(&header), None)?;
        out.write_all(&head)?;
        Ok(AnalogWriter {
            out,
            header,
            frames: 0,
            head_len: head.len(),
            buf: Vec::new(),
        })
    }

    /// The next samples, one column per channel (columns of equal length;
    /// a block of other channels is a bug of the caller and panics).
    pub fn push(&mut self, columns: &[Vec<f64>]) -> Result<(), StreamError> {
        assert_eq!(
            columns.len(),
            self.header.channels.len(),
            "a block per channel"
        );
        let n = columns.first().map_or(0, Vec::len);
        self.buf.clear();
        for i in 0..n {
            for (col, c) in columns.iter().zip(&self.header.channels) {
                // back in the unit the channel was declared in, as to_c3d
                let v = (col[i] / c.unit.to_si) as f32;
                self.buf.extend_from_slice(&v.to_le_bytes());
            }
        }
        self.out.write_all(&self.buf)?;
        self.frames += n;
        Ok(())
    }

    /// The last block's padding and the head with the frame count; the
    /// frames written.
    pub fn finish(mut self) -> Result<usize, StreamError> {
        let shape = analog_shape(&self.header, self.frames);
        check_limits(&shape, Some(&self.header), None)?;
        let head = head(&shape, Some(&self.header), None)?;
        assert_eq!(
            head.len(),
            self.head_len,
            "the head does not grow with frames"
        );
        let data = 4 * self.frames * self.header.channels.len();
        let end = self.head_len + data;
        self.out
            .write_all(&vec![0; end.div_ceil(512) * 512 - end])?;
        self.out.seek(std::io::SeekFrom::Start(0))?;
        self.out.write_all(&head)?;
        self.out.flush()?;
        Ok(self.frames)
    }
}

/// The frame layout: the markers' rate and frames, the analogs an integer
/// number of samples per frame; analogs alone are one sample per frame.
fn shape(signal: Option<&Signal>, markers: Option<&Markers>) -> Result<Shape, WriteError> {
    let (rate, frames, first, spf) = match (markers, signal) {
        (None, None) => return Err(WriteError::Empty),
        (Some(m), s) => {
            let spf = match s {
                None => 0,
                Some(s) => samples_per_frame(s, m)?,
            };
            (m.rate_hz, m.frames(), m.first_frame, spf)
        }
        (None, Some(s)) => return Ok(analog_shape(s, s.len())),
    };
    Ok(Shape {
        rate,
        frames,
        first,
        last: first + frames as i64 - 1,
        spf,
        n_points: markers.map_or(0, |m| m.names.len()),
        channels: signal.map_or(0, |s| s.channels.len()),
    })
}

/// The layout of analog channels alone, `frames` samples of `s`'s rate
/// and channels: one sample per frame.
fn analog_shape(s: &Signal, frames: usize) -> Shape {
    let first = 1 + (s.start_s * s.rate_hz).round() as i64;
    Shape {
        rate: s.rate_hz,
        frames,
        first,
        last: first + frames as i64 - 1,
        spf: 1,
        n_points: 0,
        channels: s.channels.len(),
    }
}

fn samples_per_frame(s: &Signal, m: &Markers) -> Result<usize, WriteError> {
    let k = s.rate_hz / m.rate_hz;
    if (k - k.round()).abs() > 1e-9 || k.round() < 1.0 {
        return Err(WriteError::Rates {
            analog_hz: s.rate_hz,
            marker_hz: m.rate_hz,
        });
    }
    let k = k.round() as usize;
    if s.len() != m.frames() * k {
        return Err(WriteError::Lengths {
            samples: s.len(),
            frames: m.frames(),
            per_frame: k,
        });
    }
    Ok(k)
}

/// What the 16-bit header words and 255-byte names can hold.
fn check_limits(
    sh: &Shape,
    signal: Option<&Signal>,
    markers: Option<&Markers>,
) -> Result<(), WriteError> {
    if !(1..=65535).contains(&sh.first) {
        return Err(limit("the first frame", sh.first, "1 to 65535"));
    }
    if sh.n_points > 65535 / 4 {
        return Err(limit("the marker count", sh.n_points, "16383"));
    }
    let events = markers.map_or(0, |m| m.events.len());
    if events > 255 {
        return Err(limit("the event count", events, "255"));
    }
    if sh.channels * sh.spf > 65535 || sh.spf > 65535 {
        let what = "the analog samples per frame";
        return Err(limit(what, sh.channels * sh.spf, "65535"));
    }
    if sh.last > u32::MAX as i64 {
        return Err(limit("the last frame", sh.last, "2^32 - 1"));
    }
    let texts = markers
        .iter()
        .flat_map(|m| m.names.iter().chain(&m.descriptions))
        .chain(
            signal
                .iter()
                .flat_map(|s| &s.channels)
                .flat_map(|c| [&c.name, &c.description, &c.unit.declared]),
        );
    for t in texts {
        if t.len() > 255 {
            return Err(limit(
                "a label, description or unit's length",
                t.len(),
                "255 bytes",
            ));
        }
    }
    Ok(())
}

/// ANALOG:LABELS: `device.component` where the name is a device and a
/// component (as Nexus labels them: `EMG - TES` -> `EMG.TES`), else the name
/// itself; a name that is already `device.component` (read from a C3D file)
/// is kept as it is.
fn analog_labels(signal: Option<&Signal>) -> Vec<String> {
    let label = |c: &crate::model::Channel| {
        let device = c
            .name
            .strip_suffix(&c.component)
            .map(|d| d.trim_end_matches([' ', '-']))
            .unwrap_or("");
        if device.is_empty() || device.ends_with('.') || c.component.contains('.') {
            c.name.clone()
        } else {
            format!("{device}.{}", c.component)
        }
    };
    signal
        .map(|s| s.channels.iter().map(label).collect())
        .unwrap_or_default()
}

/// The parameter section and the block where the data start.
fn parameters(
    sh: &Shape,
    signal: Option<&Signal>,
    markers: Option<&Markers>,
    labels: Vec<String>,
) -> Result<(Vec<u8>, usize), WriteError> {
    let mut sec = Section::new();
    sec.group(1, "POINT");
    sec.group(2, "ANALOG");
    sec.group(3, "TRIAL");
    if let Some(m) = markers.filter(|m| !m.events.is_empty()) {
        event_parameters(&mut sec, &m.events);
    }
    sec.param(1, "USED", &Data::Int(vec![sh.n_points as u16 as i16]));
    sec.param(1, "SCALE", &Data::Float(vec![-1.0]));
    sec.param(1, "RATE", &Data::Float(vec![sh.rate as f32]));
    let frames = Data::Int(vec![sh.frames.min(65535) as u16 as i16]);
    sec.param(1, "FRAMES", &frames);
    sec.param(1, "UNITS", &Data::Text(vec!["mm".into()]));
    if let Some(m) = markers {
        sec.list(1, "LABELS", Data::Text(m.names.clone()));
        sec.list(1, "DESCRIPTIONS", Data::Text(point_descriptions(m)));
    }
    analog_parameters(&mut sec, sh, signal, labels);
    let split = |f: i64| {
        vec![
            (f & 0xffff) as u16 as i16,
            ((f >> 16) & 0xffff) as u16 as i16,
        ]
    };
    sec.param(3, "ACTUAL_START_FIELD", &Data::Int(split(sh.first)));
    sec.param(3, "ACTUAL_END_FIELD", &Data::Int(split(sh.last)));
    // DATA_START goes last: its value depends on the section's length
    sec.param(1, "DATA_START", &Data::Int(vec![0]));
    let at = sec.bytes.len() - 3;
    let (mut params, blocks) = sec.finish();
    let data_block = 2 + blocks;
    if data_block > 65535 {
        return Err(limit("the parameter section", blocks, "65533 blocks"));
    }
    params[at..at + 2].copy_from_slice(&(data_block as u16).to_le_bytes());
    Ok((params, data_block))
}

fn analog_parameters(sec: &mut Section, sh: &Shape, signal: Option<&Signal>, labels: Vec<String>) {
    let channels = sh.channels;
    sec.param(2, "USED", &Data::Int(vec![channels as u16 as i16]));
    sec.param(2, "GEN_SCALE", &Data::Float(vec![1.0]));
    let rate = (sh.rate * sh.spf.max(1) as f64) as f32;
    sec.param(2, "RATE", &Data::Float(vec![rate]));
    if let Some(s) = signal {
        sec.list(2, "LABELS", Data::Text(labels));
        let descriptions = s.channels.iter().map(|c| c.description.clone()).collect();
        sec.list(2, "DESCRIPTIONS", Data::Text(descriptions));
        let units = s.channels.iter().map(|c| c.unit.declared.clone()).collect();
        sec.list(2, "UNITS", Data::Text(units));
        sec.list(2, "SCALE", Data::Float(vec![1.0; channels]));
        sec.list(2, "OFFSET", Data::Int(vec![0; channels]));
    }
}

/// The `EVENT` group: USED, CONTEXTS, LABELS, and TIMES as (minutes,
/// seconds) with the whole minutes split off, as Nexus writes them.
fn event_parameters(sec: &mut Section, events: &[crate::model::Event]) {
    sec.group(4, "EVENT");
    sec.param(4, "USED", &Data::Int(vec![events.len() as i16]));
    let text =
        |f: fn(&crate::model::Event) -> &str| events.iter().map(|e| f(e).to_string()).collect();
    sec.list(4, "CONTEXTS", Data::Text(text(|e| &e.context)));
    sec.list(4, "LABELS", Data::Text(text(|e| &e.label)));
    let times = events
        .iter()
        .flat_map(|e| {
            let minutes = (e.time_s / 60.0).floor();
            [minutes as f32, (e.time_s - 60.0 * minutes) as f32]
        })
        .collect();
    sec.list(4, "TIMES", Data::Pairs(times));
}

/// POINT:DESCRIPTIONS: the markers' own, or empty strings when the trial
/// came from a format without descriptions.
fn point_descriptions(m: &Markers) -> Vec<String> {
    if m.descriptions.len() == m.names.len() {
        m.descriptions.clone()
    } else {
        vec![String::new(); m.names.len()]
    }
}

/// The 512-byte header (Intel, float storage: scale −1).
fn header(sh: &Shape, data_block: usize) -> Vec<u8> {
    let mut out = vec![0u8; 512];
    out[0] = 2;
    out[1] = 0x50;
    let words: [(usize, u16); 6] = [
        (2, sh.n_points as u16),
        (4, (sh.channels * sh.spf) as u16),
        (6, sh.first as u16),
        (8, sh.last.min(65535) as u16),
        (16, data_block as u16),
        (18, sh.spf as u16),
    ];
    for (at, w) in words {
        out[at..at + 2].copy_from_slice(&w.to_le_bytes());
    }
    out[12..16].copy_from_slice(&(-1.0f32).to_le_bytes());
    out[20..24].copy_from_slice(&(sh.rate as f32).to_le_bytes());
    out
}

/// Frame by frame: each point's x, y, z in mm and its residual (−1 and zeros
/// for a gap), then the analog samples of the frame, channel by channel.
fn write_frames(out: &mut Vec<u8>, sh: &Shape, signal: Option<&Signal>, markers: Option<&Markers>) {
    let frame_words = 4 * sh.n_points + sh.channels * sh.spf;
    out.reserve(sh.frames * frame_words * 4 + 512);
    let mut put = |v: f32| out.extend_from_slice(&v.to_le_bytes());
    for f in 0..sh.frames {
        for p in markers.iter().flat_map(|m| &m.positions) {
            let [x, y, z] = p[f];
            if x.is_nan() || y.is_nan() || z.is_nan() {
                for v in [0.0, 0.0, 0.0, -1.0] {
                    put(v);
                }
            } else {
                for v in [x * 1e3, y * 1e3, z * 1e3, 0.0] {
                    put(v as f32);
                }
            }
        }
        if let Some(s) = signal {
            for k in 0..sh.spf {
                for c in &s.channels {
                    // back in the unit the channel was declared in
                    put((c.data[f * sh.spf + k] / c.unit.to_si) as f32);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ingest::c3d::parse;
    use crate::model::Channel;
    use crate::units::Unit;

    #[test]
    fn the_header_event_block_is_read_without_an_event_group() {
        let (m, sig) = trial(2, 1, 10, 1);
        let mut bytes = to_c3d(Some(&sig), Some(&m)).unwrap();
        assert!(parse(&bytes, false).unwrap().events.is_empty());
        // words 150 (key 12345), 151 (2 events), 153.. (times), 199.. (labels)
        bytes[298..300].copy_from_slice(&12345u16.to_le_bytes());
        bytes[300..302].copy_from_slice(&2u16.to_le_bytes());
        bytes[304..308].copy_from_slice(&0.75f32.to_le_bytes());
        bytes[308..312].copy_from_slice(&1.5f32.to_le_bytes());
        bytes[396..400].copy_from_slice(b"RHS ");
        bytes[400..404].copy_from_slice(b"LTO ");
        let e = parse(&bytes, false).unwrap().events;
        let got: Vec<(&str, f64)> = e.iter().map(|e| (e.label.as_str(), e.time_s)).collect();
        assert_eq!(got, [("RHS", 0.75), ("LTO", 1.5)]);
        assert!(e.iter().all(|e| e.context.is_empty()));
    }

    #[test]
    fn analog_channels_streamed_are_the_whole_file_written() {
        let (_, s) = trial(0, 3, 1_003, 1);
        for cut in [1usize, 100, 1_003, 5_000] {
            let mut out = std::io::Cursor::new(Vec::new());
            let mut w = AnalogWriter::create(&mut out, &s).unwrap();
            for cols in s.blocks(cut) {
                w.push(&cols).unwrap();
            }
            assert_eq!(w.finish().unwrap(), s.len());
            assert!(
                out.into_inner() == to_c3d(Some(&s), None).unwrap(),
                "blocks of {cut}"
            );
        }
        // more frames than the 16-bit words hold: the head keeps its length
        let (_, long) = trial(0, 1, 70_000, 1);
        let mut out = std::io::Cursor::new(Vec::new());
        let mut w = AnalogWriter::create(&mut out, &long).unwrap();
        let cols: Vec<Vec<f64>> = long.channels.iter().map(|c| c.data.clone()).collect();
        w.push(&cols).unwrap();
        w.finish().unwrap();
        let bytes = out.into_inner();
        assert!(bytes == to_c3d(Some(&long), None).unwrap());
        assert_eq!(parse(&bytes, false).unwrap().analog.unwrap().len(), 70_000);
    }

    #[test]
    fn labels_read_from_c3d_keep_their_one_dot() {
        let ch = |name: &str, component: &str| Channel {
            description: String::new(),
            name: name.into(),
            component: component.into(),
            unit: Unit::volt(),
            data: vec![0.0],
        };
        let s = Signal {
            rate_hz: 1000.0,
            start_s: 0.0,
            channels: vec![
                ch("Delt_ant.EMG1", "EMG1"),
                ch("EMG - TES", "TES"),
                ch("LES", "LES"),
            ],
        };
        assert_eq!(analog_labels(Some(&s)), ["Delt_ant.EMG1", "EMG.TES", "LES"]);
    }

    fn trial(points: usize, channels: usize, frames: usize, spf: usize) -> (Markers, Signal) {
        let markers = Markers {
            descriptions: Vec::new(),
            events: Vec::new(),
            rate_hz: 200.0,
            first_frame: 101,
            start_s: 100.0 / 200.0,
            names: (0..points).map(|i| format!("M{i}")).collect(),
            positions: (0..points)
                .map(|i| {
                    (0..frames)
                        .map(|f| {
                            if (f + i) % 7 == 3 {
                                [f64::NAN; 3]
                            } else {
                                [0.1 * i as f64, 0.001 * f as f64, -0.25]
                            }
                        })
                        .collect()
                })
                .collect(),
        };
        let signal = Signal {
            rate_hz: 200.0 * spf as f64,
            start_s: 0.5,
            channels: (0..channels)
                .map(|c| Channel {
                    description: String::new(),
                    name: format!("Noraxon - E{c}"),
                    component: format!("E{c}"),
                    unit: Unit::volt(),
                    data: (0..frames * spf)
                        .map(|i| (i as f64 * 0.37 + c as f64).sin() * 1e-4)
                        .collect(),
                })
                .collect(),
        };
        (markers, signal)
    }

    #[test]
    fn a_written_trial_reads_back_to_float_precision() {
        // 300 markers and 300 channels: the lists continue in LABELS2, SCALE2...
        for (points, channels) in [(3, 2), (300, 300), (0, 4), (5, 0)] {
            let (m, s) = trial(points, channels, 40, 10);
            let m = (points > 0).then_some(m);
            let s = (channels > 0).then_some(s);
            let bytes = to_c3d(s.as_ref(), m.as_ref()).unwrap();
            assert_eq!(bytes.len() % 512, 0);
            let c = parse(&bytes, false).unwrap();
            if let Some(m) = &m {
                let r = c.markers.as_ref().unwrap();
                assert_eq!((&r.names, r.first_frame, r.rate_hz), (&m.names, 101, 200.0));
                for (a, b) in r.positions.iter().zip(&m.positions) {
                    for (p, q) in a.iter().zip(b) {
                        for k in 0..3 {
                            assert_eq!(p[k].is_nan(), q[k].is_nan());
                            if !q[k].is_nan() {
                                assert!((p[k] - q[k]).abs() <= 1e-7 * q[k].abs().max(1e-3));
                            }
                        }
                    }
                }
            }
            if let Some(s) = &s {
                let a = c.analog.as_ref().unwrap();
                assert_eq!(a.len(), s.len());
                assert_eq!(a.start_s, s.start_s);
                for (x, y) in a.channels.iter().zip(&s.channels) {
                    assert_eq!(x.component, y.component);
                    assert_eq!(x.name, format!("Noraxon.{}", y.component));
                    for (u, v) in x.data.iter().zip(&y.data) {
                        assert_eq!(*u, *v as f32 as f64);
                    }
                }
            }
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(60))]

        /// Any shape, values and gaps read back as written, to 32-bit floats.
        #[test]
        fn any_trial_reads_back_as_written(
            points in 0usize..6,
            channels in 0usize..5,
            frames in 1usize..40,
            spf in 1usize..12,
            first in 1i64..3000,
            seed in 0u64..u64::MAX,
        ) {
            proptest::prop_assume!(points + channels > 0);
            let mut state = seed;
            let mut next = move || {
                state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 4.0
            };
            let rate = 100.0;
            let m = Markers {
                descriptions: Vec::new(),
                events: Vec::new(),
                rate_hz: rate,
                first_frame: first,
                start_s: (first - 1) as f64 / rate,
                names: (0..points).map(|i| format!("P{i}")).collect(),
                positions: (0..points)
                    .map(|_| {
                        (0..frames)
                            .map(|_| {
                                let v = [next(), next(), next()];
                                if v[0] > 1.5 { [f64::NAN; 3] } else { v }
                            })
                            .collect()
                    })
                    .collect(),
            };
            let s = Signal {
                rate_hz: rate * spf as f64,
                start_s: m.start_s,
                channels: (0..channels)
                    .map(|c| Channel {
                        description: String::new(),
                        name: format!("Dev - C{c}"),
                        component: format!("C{c}"),
                        unit: Unit::volt(),
                        data: (0..frames * spf).map(|_| next() * 1e-3).collect(),
                    })
                    .collect(),
            };
            let (m, s) = ((points > 0).then_some(m), (channels > 0).then_some(s));
            let c = parse(&to_c3d(s.as_ref(), m.as_ref()).unwrap(), false).unwrap();
            if points > 0 {
                proptest::prop_assert_eq!(c.frames, frames);
                proptest::prop_assert_eq!(c.first_frame, first);
            } else {
                // without markers a frame is one analog sample
                proptest::prop_assert_eq!(c.frames, frames * spf);
            }
            if let Some(m) = &m {
                let r = c.markers.as_ref().unwrap();
                for (a, b) in r.positions.iter().zip(&m.positions) {
                    for (p, q) in a.iter().zip(b) {
                        for k in 0..3 {
                            if q[k].is_nan() {
                                proptest::prop_assert!(p[k].is_nan());
                            } else {
                                // mm as float32, back to m
                                let want = (q[k] * 1e3) as f32 as f64 * 1e-3;
                                proptest::prop_assert!((p[k] - want).abs() <= 1e-15 * want.abs().max(1.0));
                            }
                        }
                    }
                }
            }
            if let Some(s) = &s {
                let a = c.analog.as_ref().unwrap();
                proptest::prop_assert_eq!(a.rate_hz, s.rate_hz);
                proptest::prop_assert!((a.start_s - s.start_s).abs() < 1e-12);
                for (x, y) in a.channels.iter().zip(&s.channels) {
                    proptest::prop_assert_eq!(&x.component, &y.component);
                    for (u, v) in x.data.iter().zip(&y.data) {
                        proptest::prop_assert_eq!(*u, *v as f32 as f64);
                    }
                }
            }
        }
    }

    #[test]
    fn what_c3d_cannot_hold_is_refused() {
        let (m, mut s) = trial(2, 1, 10, 10);
        s.rate_hz = 1500.0;
        assert!(matches!(
            to_c3d(Some(&s), Some(&m)),
            Err(WriteError::Rates { .. })
        ));
        let (m, mut s) = trial(2, 1, 10, 10);
        s.channels[0].data.pop();
        assert_eq!(
            to_c3d(Some(&s), Some(&m)).unwrap_err().to_string(),
            "99 analog samples are not 10 frames × 10 samples per frame"
        );
        assert_eq!(to_c3d(None, None), Err(WriteError::Empty));
    }
}
