//! A C3D file's analog channels read a block of frames at a time, so that a
//! recording of any length is processed in bounded memory (`spinelab emg
//! --stream`).
//!
//! The header and the parameter section are read and checked as [`super::parse`]
//! checks them (the frames must fit the file's length; a parameter whose
//! data runs past the section's declared blocks, as in some real files, has
//! more of the file read until it parses or the whole-file reader's error is
//! met); then the data
//! section is read in blocks of whole frames (~4 MB) and
//! each block's analog samples are decoded by the whole-file reader's
//! decoder, with the same offsets, scales and units: the same values, bit
//! for bit. The points are not decoded.

use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use super::params::{Bytes, Encoding, Fault};
use super::{
    AnalogSetup, BLOCK_BYTES, DataLayout, Head, analog_setup, decode_analog, head, located,
};
use crate::ingest::error::{ErrorKind, IngestError};
use crate::model::Signal;

/// Bytes of frames read at a time (each decoded in cache-sized parts of
/// [`BLOCK_BYTES`]).
const STREAM_BYTES: usize = 16 * BLOCK_BYTES;

/// A C3D file's analog channels, a block of frames at a time.
#[derive(Debug)]
pub struct AnalogStream {
    path: PathBuf,
    file: File,
    enc: Encoding,
    lay: DataLayout,
    /// Points per frame (their words come before each frame's samples).
    n_points: usize,
    /// Analog samples per frame and channel.
    spf: usize,
    setup: AnalogSetup,
    /// Frames read so far.
    read: usize,
    buf: Vec<u8>,
}

/// The file's first bytes: the header block and the whole parameter section
/// (as far as the file goes).
fn read_head(file: &mut File) -> std::io::Result<Vec<u8>> {
    fn upto(file: &mut File, buf: &mut Vec<u8>, end: usize) -> std::io::Result<()> {
        let want = end.saturating_sub(buf.len()) as u64;
        file.take(want).read_to_end(buf)?;
        Ok(())
    }
    let mut buf = Vec::with_capacity(512);
    upto(file, &mut buf, 512)?;
    if buf.len() == 512 && buf[0] > 0 {
        let pstart = (buf[0] as usize - 1) * 512;
        upto(file, &mut buf, pstart + 512)?;
        if let Some(&blocks) = buf.get(pstart + 2) {
            upto(file, &mut buf, pstart + 512 * usize::from(blocks).max(1))?;
        }
    }
    Ok(buf)
}

/// The head and, with analog channels and frames, their decoding setup.
fn analog_head(bytes: &[u8], len: usize) -> Result<(Head, Option<AnalogSetup>), Fault> {
    let hd = head(bytes, len)?;
    if hd.lay.channels == 0 || hd.lay.frames == 0 {
        return Ok((hd, None));
    }
    let b = Bytes {
        data: bytes,
        enc: hd.enc,
    };
    let setup = analog_setup(&b, &hd.params, &hd.lay, hd.h.spf)?;
    Ok((hd, Some(setup)))
}

impl AnalogStream {
    /// Open `path` and read its header and parameters; `None` when the file
    /// has no analog channels or no frames.
    pub fn open(path: &Path) -> Result<Option<AnalogStream>, IngestError> {
        let io = |e| IngestError::file(path, ErrorKind::Io(e));
        let mut file = File::open(path).map_err(io)?;
        let size = file.metadata().map_err(io)?.len();
        let len = usize::try_from(size).unwrap_or(usize::MAX);
        let mut bytes = read_head(&mut file).map_err(io)?;
        // A parameter whose data runs past the parameter section's declared
        // blocks (seen in real files) needs more of the file: read more and
        // parse again, so that the stream accepts what the whole-file reader
        // accepts and refuses the rest with the same error.
        let (h, setup) = loop {
            match analog_head(&bytes, len) {
                Err(_) if bytes.len() < len => {
                    let more = bytes.len().max(1 << 20);
                    (&mut file)
                        .take(more as u64)
                        .read_to_end(&mut bytes)
                        .map_err(io)?;
                }
                r => break r.map_err(|f| located(path, size, f))?,
            }
        };
        let Some(setup) = setup else {
            return Ok(None);
        };
        file.seek(SeekFrom::Start(h.lay.start as u64)).map_err(io)?;
        Ok(Some(AnalogStream {
            path: path.to_path_buf(),
            file,
            enc: h.enc,
            lay: h.lay,
            n_points: h.h.n_points,
            spf: h.h.spf,
            setup,
            read: 0,
            buf: Vec::new(),
        }))
    }

    /// The analog channels without samples, their rate and start time.
    pub fn header(&self) -> &Signal {
        &self.setup.signal
    }

    /// The points (markers) each frame holds, which the stream skips.
    pub fn points(&self) -> usize {
        self.n_points
    }

    /// The next block's samples per channel, SI; `None` after the last frame.
    pub fn next_block(&mut self) -> Result<Option<Vec<Vec<f64>>>, IngestError> {
        let left = self.lay.frames - self.read;
        if left == 0 {
            return Ok(None);
        }
        let k = (STREAM_BYTES / self.lay.frame_bytes.max(1)).clamp(1, left);
        self.buf.resize(k * self.lay.frame_bytes, 0);
        self.file
            .read_exact(&mut self.buf)
            .map_err(|e| IngestError::file(&self.path, ErrorKind::Io(e)))?;
        let lay = DataLayout {
            frames: k,
            ..self.lay
        };
        let b = Bytes {
            data: &self.buf,
            enc: self.enc,
        };
        let mut out = self.setup.signal.channels.clone();
        for c in out.iter_mut() {
            c.data.reserve(k * self.spf);
        }
        let s = &self.setup;
        let astart = 4 * self.n_points * lay.word;
        decode_analog(
            &b, &lay, astart, self.spf, s.unsigned, &s.offset, &s.factor, &mut out,
        );
        self.read += k;
        Ok(Some(out.into_iter().map(|c| c.data).collect()))
    }
}
