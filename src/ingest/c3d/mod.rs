//! C3D files: 3D points and analog channels -> the trial model.
//!
//! Written here rather than taken from a crate: the one Rust C3D crate
//! (`c3dio`, last released in April 2024) is not kept up, and spinelab's
//! readers report the byte offset of whatever they cannot read, which a
//! wrapped reader would not give.
//!
//! What is read, as the C3D user guide describes it and as ezc3d and py-c3d
//! read the real files of `../shared/data/real`:
//! - the header block (parameter block pointer and the 0x50 key, point count,
//!   analog samples per frame, first and last frame, scale, data start block,
//!   frame rate) and the parameter section ([`params`]), in the processor
//!   encoding its header names (Intel, DEC, MIPS);
//! - points as int16 × `POINT:SCALE` or as floats (a negative scale), `x y z`
//!   and a residual word; a negative residual is a gap (NaN). Units from
//!   `POINT:UNITS`, converted to metres once here. Labels from `POINT:LABELS`,
//!   `LABELS2`, ...; `Subject:` prefixes stripped unless kept; the points that
//!   `POINT:ANGLES`, `FORCES`, `MOMENTS`, `POWERS`, `SCALARS` or `REACTIONS`
//!   name (model outputs) are not markers and are left out;
//! - analog samples, channel-interleaved after each frame's points, as
//!   `(raw − ANALOG:OFFSET) × ANALOG:SCALE × ANALOG:GEN_SCALE` (raw unsigned
//!   when `ANALOG:FORMAT` is `UNSIGNED`), in the units of `ANALOG:UNITS`
//!   (converted to SI once here; a unit spinelab does not know is kept as
//!   declared, so an EMG channel in it is refused later by name). The analog
//!   rate is the frame rate × samples per frame (the header's; some files
//!   carry a wrong `ANALOG:RATE`). A channel is named by its label; its
//!   component is the text after the label's last `.` (as a Nexus CSV export
//!   names it: `Delt_ant.EMG1` -> `EMG1`);
//! - the first frame (header), so the trial's time origin is that of frame 1,
//!   as for the CSV exports.
//!
//! Events, force-platform geometry and camera masks are not read. [`write`]
//! writes a trial as C3D (`spinelab convert IN OUT.c3d`).

mod events;
pub mod params;
mod stream;
pub mod write;

pub use stream::AnalogStream;

use std::path::Path;

use params::{Bytes, Encoding, Fault, Params, fault, parse_params};

use super::error::{ErrorKind, IngestError};
use super::vicon_csv::strip_prefix;
use crate::model::{Channel, Markers, Signal};
use crate::units::{Quantity, Unit, parse_unit};

/// What a C3D file holds, before it becomes the trial model.
#[derive(Debug, Clone, PartialEq)]
pub struct C3d {
    /// Processor encoding.
    pub encoding: Encoding,
    /// Points stored as floats (else int16).
    pub float: bool,
    /// Camera frame rate, Hz.
    pub rate_hz: f64,
    /// First frame number (1-based, from the header).
    pub first_frame: i64,
    /// Frames in the file.
    pub frames: usize,
    /// Markers (model outputs left out), in metres; `None` without points.
    pub markers: Option<Markers>,
    /// For each marker, the index of its point in the file.
    pub marker_points: Vec<usize>,
    /// Analog channels in SI units; `None` without analogs.
    pub analog: Option<Signal>,
    /// The declared unit of the points.
    pub point_unit: String,
    /// The events the file lists (EVENT group, else the header's block).
    pub events: Vec<crate::model::Event>,
}

/// Read a C3D file.
pub fn read(path: &Path, keep_subject_prefix: bool) -> Result<C3d, IngestError> {
    let data = std::fs::read(path).map_err(|e| IngestError::file(path, ErrorKind::Io(e)))?;
    from_bytes(path, &data, keep_subject_prefix)
}

/// [`parse`] with the fault as an error naming `path`.
pub fn from_bytes(path: &Path, data: &[u8], keep_subject_prefix: bool) -> Result<C3d, IngestError> {
    parse(data, keep_subject_prefix).map_err(|f| located(path, data.len() as u64, f))
}

/// A fault as an error naming `path` and the file's `size`.
fn located(path: &Path, size: u64, f: Fault) -> IngestError {
    IngestError::file(
        path,
        ErrorKind::C3d {
            offset: f.offset,
            size,
            message: f.message,
        },
    )
}

/// The header, the parameters and the frames' layout: what a file says
/// before its data.
struct Head {
    enc: Encoding,
    params: Params,
    h: Header,
    /// `POINT:SCALE`, else the header's (negative: float data).
    scale: f64,
    lay: DataLayout,
}

/// Read the header and the parameter section from `data`, the file's first
/// bytes (at least to the end of its parameter section); `len` is the whole
/// file's length, which the frames must fit.
fn head(data: &[u8], len: usize) -> Result<Head, Fault> {
    let pstart = parameter_start(data)?;
    let enc = processor_encoding(data, pstart)?;
    let b = Bytes { data, enc };
    let blocks = b.u8(pstart + 2, "the parameter block count")? as usize;
    let params = parse_params(&b, pstart, blocks)?;
    let h = Header::read(&b)?;
    let frames = frame_count(&b, &params, h.first, h.last)?;
    let scale = point_scale(&b, &params, h.scale)?;
    let start_block = data_start_block(&b, &params, h.data_start)?;
    let lay = DataLayout::new(&h, frames, scale < 0.0, (start_block - 1) * 512, len)?;
    Ok(Head {
        enc,
        params,
        h,
        scale,
        lay,
    })
}

/// Parse the bytes of a C3D file.
pub fn parse(data: &[u8], keep_subject_prefix: bool) -> Result<C3d, Fault> {
    let Head {
        enc,
        params,
        h,
        scale,
        lay,
    } = head(data, data.len())?;
    let b = Bytes { data, enc };
    let (frames, float) = (lay.frames, lay.float);

    let point_unit = params
        .strings(&b, "POINT", "UNITS")
        .and_then(|u| u.into_iter().next())
        .unwrap_or_else(|| "mm".into());
    let (markers, marker_points) = if h.n_points == 0 || frames == 0 {
        (None, Vec::new())
    } else {
        let (m, k) = read_points(
            &b,
            &params,
            &lay,
            h.n_points,
            scale.abs(),
            &point_unit,
            keep_subject_prefix,
        )?;
        (Some(m), k)
    };
    let analog = if lay.channels == 0 || frames == 0 {
        None
    } else {
        Some(read_analog(
            &b,
            &params,
            &lay,
            lay.start + 4 * h.n_points * lay.word,
            h.spf,
        )?)
    };
    let events = events::events(&b, &params);
    let markers = markers.map(|m| Markers {
        events: events.clone(),
        ..m
    });
    Ok(C3d {
        encoding: enc,
        float,
        rate_hz: h.rate_hz,
        first_frame: h.first,
        frames,
        markers,
        marker_points,
        analog,
        point_unit,
        events,
    })
}

/// Check the length, C3D key and parameter pointer; the parameter section's offset.
fn parameter_start(data: &[u8]) -> Result<usize, Fault> {
    if data.len() < 512 {
        return Err(fault(
            data.len(),
            format!(
                "the file has {} bytes, less than the 512-byte C3D header",
                data.len()
            ),
        ));
    }
    if data[1] != 0x50 {
        return Err(fault(
            1,
            format!(
                "byte 2 is 0x{:02x}, not the C3D key 0x50 (not a C3D file?)",
                data[1]
            ),
        ));
    }
    let param_block = data[0] as usize;
    if param_block == 0 {
        return Err(fault(
            0,
            "the parameter block pointer is 0 (expected 1 or more)",
        ));
    }
    Ok((param_block - 1) * 512)
}

/// The processor encoding named by the parameter section's processor byte.
fn processor_encoding(data: &[u8], pstart: usize) -> Result<Encoding, Fault> {
    let raw = Bytes {
        data,
        enc: Encoding::Intel,
    };
    let proc_byte = raw.u8(pstart + 3, "the parameter section's processor byte")?;
    Encoding::from_processor(proc_byte).ok_or_else(|| {
        fault(
            pstart + 3,
            format!("processor type {proc_byte} (expected 84 Intel, 85 DEC or 86 MIPS)"),
        )
    })
}

/// The header fields the reader uses (the first 512-byte block).
struct Header {
    /// Points per frame.
    n_points: usize,
    /// Analog samples per frame (all channels).
    analog_per_frame: usize,
    /// First frame number.
    first: i64,
    /// Last frame number (16 bits; see [`frame_count`]).
    last: i64,
    /// Point scale factor (negative: float coordinates).
    scale: f64,
    /// Data start block (1-based; 0 = see `POINT:DATA_START`).
    data_start: usize,
    /// Analog samples per frame and channel.
    spf: usize,
    /// Camera frame rate, Hz.
    rate_hz: f64,
}

impl Header {
    /// Read the header's fields and check its frame rate.
    fn read(b: &Bytes) -> Result<Header, Fault> {
        let h = Header {
            n_points: b.u16(2, "the point count")? as usize,
            analog_per_frame: b.u16(4, "the analog count")? as usize,
            first: b.u16(6, "the first frame")? as i64,
            last: b.u16(8, "the last frame")? as i64,
            scale: b.f32(12, "the scale factor")?,
            data_start: b.u16(16, "the data start block")? as usize,
            spf: b.u16(18, "the analog samples per frame")? as usize,
            rate_hz: b.f32(20, "the frame rate")?,
        };
        if !(h.rate_hz > 0.0) || !h.rate_hz.is_finite() {
            return Err(fault(
                20,
                format!("the frame rate is {} (expected > 0 Hz)", h.rate_hz),
            ));
        }
        Ok(h)
    }
}

/// Frames from the header's first and last frame; past 65,535 frames the
/// header overflows and `TRIAL:ACTUAL_END_FIELD` (two 16-bit words) holds the
/// last frame.
fn frame_count(b: &Bytes, params: &Params, first: i64, last: i64) -> Result<usize, Fault> {
    let mut last = last;
    if let Some(v) = params.numbers(b, "TRIAL", "ACTUAL_END_FIELD")
        && v.len() >= 2
    {
        let words = (v[0] as i64 & 0xffff) | ((v[1] as i64 & 0xffff) << 16);
        if words > last {
            last = words;
        }
    }
    if last < first {
        return Err(fault(
            8,
            format!("the last frame ({last}) is before the first ({first})"),
        ));
    }
    Ok((last - first + 1) as usize)
}

/// The point scale: `POINT:SCALE` (else the header's), checked against the header's.
fn point_scale(b: &Bytes, params: &Params, header_scale: f64) -> Result<f64, Fault> {
    match params.number(b, "POINT", "SCALE").filter(|s| *s != 0.0) {
        None => Ok(header_scale),
        // they must agree on the storage (the sign) and, for integer
        // coordinates, on the scale: which one the writer used cannot be told
        // (float coordinates do not depend on it)
        Some(p)
            if header_scale != 0.0
                && ((p < 0.0) != (header_scale < 0.0)
                    || (p > 0.0 && (p - header_scale).abs() > 1e-6 * p.abs())) =>
        {
            Err(fault(
                12,
                format!(
                    "the header's scale factor {} and POINT:SCALE {} disagree (expected the same)",
                    header_scale as f32, p as f32
                ),
            ))
        }
        Some(p) => Ok(p),
    }
}

/// The data start block: the header's, else `POINT:DATA_START` (never 0).
fn data_start_block(b: &Bytes, params: &Params, header_start: usize) -> Result<usize, Fault> {
    let start_block = if header_start > 0 {
        header_start
    } else {
        params
            .number(b, "POINT", "DATA_START")
            .map_or(0, |v| v as usize)
    };
    if start_block == 0 {
        return Err(fault(
            16,
            "the data start block is 0 in the header and in POINT:DATA_START",
        ));
    }
    Ok(start_block)
}

/// Where the frames are and how one frame is laid out.
#[derive(Debug, Clone, Copy)]
struct DataLayout {
    /// Byte offset of the first frame.
    start: usize,
    /// Frames in the file.
    frames: usize,
    /// Bytes of one frame (points, then analog samples).
    frame_bytes: usize,
    /// Values stored as floats (else int16).
    float: bool,
    /// Bytes of one stored value (4 for floats, 2 for int16).
    word: usize,
    /// Analog channels.
    channels: usize,
    /// Camera frame rate, Hz.
    rate_hz: f64,
    /// First frame number.
    first: i64,
}

impl DataLayout {
    /// The frames' layout from `start`, checked against the analog counts and the file length.
    fn new(
        h: &Header,
        frames: usize,
        float: bool,
        start: usize,
        len: usize,
    ) -> Result<DataLayout, Fault> {
        let (analog_per_frame, spf) = (h.analog_per_frame, h.spf);
        let word = if float { 4 } else { 2 };
        let channels = analog_per_frame.checked_div(spf).unwrap_or(0);
        if spf > 0 && !analog_per_frame.is_multiple_of(spf) {
            return Err(fault(
                4,
                format!(
                    "{analog_per_frame} analog samples per frame do not divide into {spf} samples per channel"
                ),
            ));
        }
        let frame_bytes = (4 * h.n_points + analog_per_frame) * word;
        let need = frames.saturating_mul(frame_bytes);
        if start > len || need > len - start {
            let whole = len.saturating_sub(start) / frame_bytes.max(1);
            return Err(fault(
                len.min(start.saturating_add(whole * frame_bytes)),
                format!(
                    "the header declares {frames} frames of {frame_bytes} bytes from byte {start}, \
                     but the file holds {whole} whole frames (truncated?)"
                ),
            ));
        }
        Ok(DataLayout {
            start,
            frames,
            frame_bytes,
            float,
            word,
            channels,
            rate_hz: h.rate_hz,
            first: h.first,
        })
    }
}

/// The markers (model outputs left out) and, for each, the index of its point.
fn read_points(
    b: &Bytes,
    params: &Params,
    lay: &DataLayout,
    n_points: usize,
    scale: f64,
    unit: &str,
    keep_prefix: bool,
) -> Result<(Markers, Vec<usize>), Fault> {
    let u = parse_unit(unit)
        .filter(|u| u.quantity == Quantity::Length)
        .ok_or_else(|| {
            fault(
                param_offset(params, "POINT", "UNITS"),
                format!("POINT:UNITS is `{unit}`, not a length (m, cm, mm)"),
            )
        })?;
    let labels = params.string_list(b, "POINT", "LABELS");
    let keep = marker_indices(b, params, &labels, n_points);
    let names = marker_names(&labels, &keep, keep_prefix);
    let descriptions = kept_descriptions(b, params, "POINT", &keep);
    let (to_m, int_scale) = (u.to_si, scale * u.to_si);
    let positions = decode_points(b, lay, &keep, to_m, int_scale);
    let markers = Markers {
        descriptions,
        events: Vec::new(),
        rate_hz: lay.rate_hz,
        first_frame: lay.first,
        start_s: (lay.first - 1) as f64 / lay.rate_hz,
        names,
        positions,
    };
    Ok((markers, keep))
}

/// `GROUP:DESCRIPTIONS` (continued in `DESCRIPTIONS2`, ...) of the kept
/// indices, an empty string where the list is short; empty without the
/// parameter or when every kept description is blank.
fn kept_descriptions(b: &Bytes, params: &Params, group: &str, keep: &[usize]) -> Vec<String> {
    if params.get(group, "DESCRIPTIONS").is_none() {
        return Vec::new();
    }
    let all = params.string_list(b, group, "DESCRIPTIONS");
    let kept: Vec<String> = keep
        .iter()
        .map(|&i| all.get(i).cloned().unwrap_or_default())
        .collect();
    if kept.iter().all(String::is_empty) {
        return Vec::new(); // blank descriptions say nothing
    }
    kept
}

/// The points that are markers: all but those a model-output group names.
fn marker_indices(b: &Bytes, params: &Params, labels: &[String], n_points: usize) -> Vec<usize> {
    let mut not_markers = std::collections::BTreeSet::new();
    for g in [
        "ANGLES",
        "FORCES",
        "MOMENTS",
        "POWERS",
        "SCALARS",
        "REACTIONS",
    ] {
        not_markers.extend(params.string_list(b, "POINT", g));
    }
    (0..n_points)
        .filter(|&i| labels.get(i).is_none_or(|l| !not_markers.contains(l)))
        .collect()
}

/// The kept points' names: labels (`Point<n>` if empty), prefix stripped unless kept.
fn marker_names(labels: &[String], keep: &[usize], keep_prefix: bool) -> Vec<String> {
    keep.iter()
        .map(|&i| {
            let l = labels.get(i).cloned().unwrap_or_default();
            let l = if l.is_empty() {
                format!("Point{}", i + 1)
            } else {
                l
            };
            if keep_prefix {
                l
            } else {
                strip_prefix(&l).to_string()
            }
        })
        .collect()
}

/// Decode the kept points of every frame (a gap is NaN), scaled to metres.
fn decode_points(
    b: &Bytes,
    lay: &DataLayout,
    keep: &[usize],
    to_m: f64,
    int_scale: f64,
) -> Vec<Vec<[f64; 3]>> {
    let (frames, frame_bytes, float, word) = (lay.frames, lay.frame_bytes, lay.float, lay.word);
    let area = &b.data[lay.start..lay.start + frames * frame_bytes];
    // blocks of frames that stay in cache, and in each one marker at a time
    let mut positions: Vec<Vec<[f64; 3]>> =
        keep.iter().map(|_| Vec::with_capacity(frames)).collect();
    let block = (BLOCK_BYTES / frame_bytes.max(1)).max(1);
    for f0 in (0..frames).step_by(block) {
        let range = f0..(f0 + block).min(frames);
        for (p, &i) in positions.iter_mut().zip(keep) {
            let at = |f: usize, j: usize| f * frame_bytes + (4 * i + j) * word;
            let r = range.clone();
            if float {
                p.extend(r.map(|f| {
                    let v = |j| b.f32_of(bytes4(area, at(f, j)));
                    if v(3) < 0.0 {
                        [f64::NAN; 3]
                    } else {
                        [v(0) * to_m, v(1) * to_m, v(2) * to_m]
                    }
                }));
            } else {
                p.extend(r.map(|f| {
                    let v = |j| b.u16_of(bytes2(area, at(f, j))) as i16 as f64;
                    if v(3) < 0.0 {
                        [f64::NAN; 3]
                    } else {
                        [v(0) * int_scale, v(1) * int_scale, v(2) * int_scale]
                    }
                }));
            }
        }
    }
    positions
}

/// The byte offset of a parameter (0 if it is missing).
fn param_offset(params: &Params, group: &str, name: &str) -> usize {
    params.get(group, name).map_or(0, |p| p.offset)
}

/// The analog channels of a file, from byte `astart`, in SI units.
fn read_analog(
    b: &Bytes,
    params: &Params,
    lay: &DataLayout,
    astart: usize,
    spf: usize,
) -> Result<Signal, Fault> {
    let a = analog_setup(b, params, lay, spf)?;
    let mut out = a.signal.channels;
    for c in out.iter_mut() {
        c.data.reserve(lay.frames * spf);
    }
    decode_analog(
        b, lay, astart, spf, a.unsigned, &a.offset, &a.factor, &mut out,
    );
    Ok(Signal {
        channels: out,
        ..a.signal
    })
}

/// How the analog samples are decoded: the channels (named, in SI units,
/// without samples), the raw format, and each channel's offset and factor.
#[derive(Debug)]
struct AnalogSetup {
    signal: Signal,
    unsigned: bool,
    offset: Vec<f64>,
    factor: Vec<f64>,
}

/// The analog channels' names, units, offsets and factors from the parameters.
fn analog_setup(
    b: &Bytes,
    params: &Params,
    lay: &DataLayout,
    spf: usize,
) -> Result<AnalogSetup, Fault> {
    let channels = lay.channels;
    let labels = params.string_list(b, "ANALOG", "LABELS");
    let units = params.string_list(b, "ANALOG", "UNITS");
    let unsigned = params
        .strings(b, "ANALOG", "FORMAT")
        .and_then(|f| f.into_iter().next())
        .is_some_and(|f| f.eq_ignore_ascii_case("UNSIGNED"));
    let scale = per_channel(b, params, "SCALE", 1.0, channels)?;
    let offset = analog_offsets(b, params, channels, unsigned)?;
    let gen_scale = params.number(b, "ANALOG", "GEN_SCALE").unwrap_or(1.0);
    let mut out = analog_channels(&labels, &units, channels, 0);
    let all: Vec<usize> = (0..channels).collect();
    for (ch, d) in out
        .iter_mut()
        .zip(kept_descriptions(b, params, "ANALOG", &all))
    {
        ch.description = d;
    }
    let factor: Vec<f64> = (0..channels)
        .map(|c| scale[c] * gen_scale * out[c].unit.to_si)
        .collect();
    Ok(AnalogSetup {
        signal: Signal {
            rate_hz: lay.rate_hz * spf as f64,
            start_s: (lay.first - 1) as f64 / lay.rate_hz,
            channels: out,
        },
        unsigned,
        offset,
        factor,
    })
}

/// `ANALOG:<name>` per channel (`default` if missing); an error if too short.
fn per_channel(
    b: &Bytes,
    params: &Params,
    name: &str,
    default: f64,
    channels: usize,
) -> Result<Vec<f64>, Fault> {
    match params.number_list(b, "ANALOG", name) {
        None => Ok(vec![default; channels]),
        Some(v) if v.len() < channels => Err(fault(
            param_offset(params, "ANALOG", name),
            format!(
                "ANALOG:{name} has {} values for {channels} analog channels",
                v.len()
            ),
        )),
        Some(v) => Ok(v),
    }
}

/// `ANALOG:OFFSET` per channel, read as unsigned for unsigned integer data.
fn analog_offsets(
    b: &Bytes,
    params: &Params,
    channels: usize,
    unsigned: bool,
) -> Result<Vec<f64>, Fault> {
    let mut offset = per_channel(b, params, "OFFSET", 0.0, channels)?;
    if unsigned && params.get("ANALOG", "OFFSET").is_some_and(|p| p.kind == 2) {
        // unsigned data have unsigned offsets (0x8000 is 32768, not -32768)
        for o in offset.iter_mut() {
            if *o < 0.0 {
                *o += 65536.0;
            }
        }
    }
    Ok(offset)
}

/// Empty channels with their names and units, with room for `n` samples each.
fn analog_channels(labels: &[String], units: &[String], channels: usize, n: usize) -> Vec<Channel> {
    (0..channels)
        .map(|c| {
            let label = labels.get(c).cloned().filter(|l| !l.is_empty());
            let name = label.unwrap_or_else(|| format!("Channel{}", c + 1));
            let declared = units.get(c).cloned().unwrap_or_default();
            let unit = parse_unit(&declared).unwrap_or(Unit {
                quantity: Quantity::Other,
                declared,
                to_si: 1.0,
            });
            Channel {
                description: String::new(),
                component: name
                    .rsplit_once('.')
                    .map_or(name.clone(), |(_, c)| c.to_string()),
                name,
                unit,
                data: Vec::with_capacity(n),
            }
        })
        .collect()
}

/// Decode every frame's analog samples into `out` as `(raw - offset) * factor`.
#[allow(clippy::too_many_arguments)]
fn decode_analog(
    b: &Bytes,
    lay: &DataLayout,
    astart: usize,
    spf: usize,
    unsigned: bool,
    offset: &[f64],
    factor: &[f64],
    out: &mut [Channel],
) {
    let (frames, frame_bytes, float, word) = (lay.frames, lay.frame_bytes, lay.float, lay.word);
    let channels = lay.channels;
    // blocks of frames that stay in cache, and in each one channel at a time
    let n_words = (frames - 1) * (frame_bytes / word) + spf * channels;
    let area = &b.data[astart..astart + n_words * word];
    let block = (BLOCK_BYTES / frame_bytes.max(1)).max(1);
    for f0 in (0..frames).step_by(block) {
        let samples = f0 * spf..(f0 + block).min(frames) * spf;
        for (c, ch) in out.iter_mut().enumerate() {
            let (o, k) = (offset[c], factor[c]);
            let at = move |i: usize| (i / spf) * frame_bytes + (i % spf * channels + c) * word;
            let s = samples.clone();
            let raw = |i: usize| -> f64 {
                if float {
                    b.f32_of(bytes4(area, at(i)))
                } else if unsigned {
                    b.u16_of(bytes2(area, at(i))) as f64
                } else {
                    b.u16_of(bytes2(area, at(i))) as i16 as f64
                }
            };
            ch.data.extend(s.map(|i| (raw(i) - o) * k));
        }
    }
}

/// Bytes of frames decoded together (one channel or marker at a time).
const BLOCK_BYTES: usize = 256 * 1024;

#[inline(always)]
fn bytes2(d: &[u8], at: usize) -> [u8; 2] {
    [d[at], d[at + 1]]
}

#[inline(always)]
fn bytes4(d: &[u8], at: usize) -> [u8; 4] {
    [d[at], d[at + 1], d[at + 2], d[at + 3]]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A one-point, one-channel Intel file: header, one parameter block, data.
    fn tiny(float: bool) -> Vec<u8> {
        let mut f = vec![0u8; 3 * 512];
        f[0] = 2;
        f[1] = 0x50;
        f[2..4].copy_from_slice(&1u16.to_le_bytes()); // points
        f[4..6].copy_from_slice(&2u16.to_le_bytes()); // analog per frame
        f[6..8].copy_from_slice(&3u16.to_le_bytes()); // first frame 3
        f[8..10].copy_from_slice(&4u16.to_le_bytes()); // last frame 4
        let scale: f32 = if float { -0.5 } else { 0.5 };
        f[12..16].copy_from_slice(&scale.to_le_bytes());
        f[16..18].copy_from_slice(&3u16.to_le_bytes()); // data at block 3
        f[18..20].copy_from_slice(&2u16.to_le_bytes()); // 2 samples per frame
        f[20..24].copy_from_slice(&100f32.to_le_bytes());
        let p = 512;
        f[p + 2] = 1;
        f[p + 3] = 84;
        let mut at = p + 4;
        let mut item = |f: &mut Vec<u8>, id: i8, name: &str, body: &[u8], last: bool| {
            f[at] = name.len() as u8;
            f[at + 1] = id as u8;
            f[at + 2..at + 2 + name.len()].copy_from_slice(name.as_bytes());
            let next_at = at + 2 + name.len();
            let next = if last { 0 } else { (2 + body.len()) as i16 };
            f[next_at..next_at + 2].copy_from_slice(&next.to_le_bytes());
            f[next_at + 2..next_at + 2 + body.len()].copy_from_slice(body);
            at = next_at + 2 + body.len();
        };
        item(&mut f, -1, "POINT", &[0], false);
        item(&mut f, -2, "ANALOG", &[0], false);
        // a char parameter: type -1, dimensions, the bytes, no description
        let text = |dims: &[u8], bytes: &[u8]| {
            let mut v = vec![0xffu8, dims.len() as u8];
            v.extend_from_slice(dims);
            v.extend_from_slice(bytes);
            v.push(0);
            v
        };
        item(&mut f, 1, "UNITS", &text(&[2], b"mm"), false);
        item(&mut f, 1, "LABELS", &text(&[8, 1], b"S1:ASIS "), false);
        item(&mut f, 2, "LABELS", &text(&[8, 1], b"LES.EMG1"), false);
        item(&mut f, 2, "UNITS", &text(&[2, 1], b"mV"), false);
        let mut ascale = vec![4u8, 1, 1];
        ascale.extend_from_slice(&0.25f32.to_le_bytes());
        ascale.push(0);
        item(&mut f, 2, "SCALE", &ascale, false);
        let mut aoff = vec![2u8, 1, 1];
        aoff.extend_from_slice(&10i16.to_le_bytes());
        aoff.push(0);
        item(&mut f, 2, "OFFSET", &aoff, true);
        let d = 1024;
        if float {
            let vals: [f32; 12] = [
                1.0, 2.0, 3.0, 0.0, 14.0, 18.0, -1.0, -1.0, -1.0, -1.0, 30.0, 50.0,
            ];
            for (k, v) in vals.iter().enumerate() {
                f[d + 4 * k..d + 4 * k + 4].copy_from_slice(&v.to_le_bytes());
            }
            f.resize(d + 48, 0);
        } else {
            let vals: [i16; 12] = [2, 4, 6, 0, 14, 18, 0, 0, 0, -1, 30, 50];
            for (k, v) in vals.iter().enumerate() {
                f[d + 2 * k..d + 2 * k + 2].copy_from_slice(&v.to_le_bytes());
            }
            f.resize(d + 24, 0);
        }
        f
    }

    #[test]
    fn reads_points_gaps_analogs_scales_and_units() {
        for float in [false, true] {
            let c = parse(&tiny(float), false).unwrap();
            assert_eq!((c.frames, c.first_frame, c.float), (2, 3, float));
            let m = c.markers.unwrap();
            assert_eq!(m.names, vec!["ASIS"]);
            assert_eq!(m.positions[0][0], [1e-3, 2e-3, 3e-3]);
            assert!(m.positions[0][1][0].is_nan());
            assert!((m.start_s - 0.02).abs() < 1e-15);
            let a = c.analog.unwrap();
            assert_eq!(a.rate_hz, 200.0);
            assert_eq!(
                (
                    a.channels[0].name.as_str(),
                    a.channels[0].component.as_str()
                ),
                ("LES.EMG1", "EMG1")
            );
            assert_eq!(a.channels[0].unit.quantity, Quantity::Voltage);
            // (raw - 10) * 0.25 mV
            let want = [14.0, 18.0, 30.0, 50.0].map(|r: f64| (r - 10.0) * 0.25 * 1e-3);
            assert_eq!(a.channels[0].data, want);
        }
        let kept = parse(&tiny(false), true).unwrap();
        assert_eq!(kept.markers.unwrap().names, vec!["S1:ASIS"]);
    }

    #[test]
    fn every_truncation_is_an_error_with_an_offset() {
        let f = tiny(false);
        for cut in 0..f.len() {
            let e = parse(&f[..cut], false).unwrap_err();
            assert!(e.offset as usize <= cut, "cut {cut}: {e:?}");
            assert!(!e.message.is_empty());
        }
    }

    #[test]
    fn not_a_c3d_file_is_said_so() {
        let mut f = tiny(false);
        f[1] = 0x51;
        assert!(
            parse(&f, false)
                .unwrap_err()
                .message
                .contains("not the C3D key")
        );
        let mut f = tiny(false);
        f[512 + 3] = 7;
        assert_eq!(
            parse(&f, false).unwrap_err(),
            fault(
                515,
                "processor type 7 (expected 84 Intel, 85 DEC or 86 MIPS)"
            )
        );
    }
}
