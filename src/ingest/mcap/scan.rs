//! Streaming over the records of an MCAP file, with the byte offset reached.
//!
//! The `mcap` crate's sans-io linear reader is fed from the file through its own
//! buffer: memory stays bounded by the largest record or chunk. Untrusted files
//! are read with a record length limit and chunk CRCs checked before a chunk's
//! records are used (without them a corrupt chunk header can make the reader
//! try to allocate its claimed size, and a corrupt payload pass as valid).

use std::fs::File;
use std::io::Read;
use std::path::Path;

use ::mcap::records::Record;
use ::mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use crate::ingest::error::{ErrorKind, IngestError};

/// Longest record (or decompressed chunk) accepted: 256 MiB.
pub const RECORD_LIMIT: usize = 256 << 20;

/// Call `f` with every record of the file in order (records inside chunks
/// included, chunks themselves not), with the number of bytes read so far.
/// A truncated or corrupt file is an error that names the byte offset reached.
pub fn for_each_record(
    path: &Path,
    f: impl FnMut(Record<'_>) -> Result<(), IngestError>,
) -> Result<u64, IngestError> {
    let io = |e| IngestError::file(path, ErrorKind::Io(e));
    let file = File::open(path).map_err(io)?;
    let size = file.metadata().map_err(io)?.len();
    for_each_record_in(file, size, path, f)
}

/// [`for_each_record`] over any reader of `size` bytes; `path` names it in
/// messages.
pub fn for_each_record_in<R: Read>(
    mut file: R,
    size: u64,
    path: &Path,
    mut f: impl FnMut(Record<'_>) -> Result<(), IngestError>,
) -> Result<u64, IngestError> {
    let io = |e| IngestError::file(path, ErrorKind::Io(e));
    let options = LinearReaderOptions::default()
        .with_record_length_limit(RECORD_LIMIT)
        .with_prevalidate_chunk_crcs(true);
    let mut reader = LinearReader::new_with_options(options);
    let mut offset: u64 = 0;
    let corrupt = |offset: u64, e: ::mcap::McapError| {
        IngestError::file(
            path,
            ErrorKind::McapCorrupt {
                offset,
                size,
                message: e.to_string(),
            },
        )
    };
    while let Some(event) = reader.next_event() {
        match event {
            Ok(LinearReadEvent::ReadRequest(need)) => {
                let buf = reader.insert(need);
                let n = loop {
                    match file.read(buf) {
                        Ok(n) => break n,
                        Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                        Err(e) => return Err(io(e)),
                    }
                };
                reader.notify_read(n);
                offset += n as u64;
            }
            Ok(LinearReadEvent::Record { data, opcode }) => {
                if let Some(message) = attachment_too_short(opcode, data) {
                    return Err(IngestError::file(
                        path,
                        ErrorKind::McapCorrupt {
                            offset,
                            size,
                            message,
                        },
                    ));
                }
                let record = ::mcap::parse_record(opcode, data).map_err(|e| corrupt(offset, e))?;
                f(record)?;
            }
            Err(e) => return Err(corrupt(offset, e)),
        }
    }
    Ok(offset)
}

/// `mcap::parse_record` slices an attachment's body before checking that its
/// CRC fits after the declared header (mcap 0.26 panics there on a corrupt
/// length): check it first.
fn attachment_too_short(opcode: u8, body: &[u8]) -> Option<String> {
    if opcode != ::mcap::records::op::ATTACHMENT {
        return None;
    }
    let u32_at = |i: usize| {
        body.get(i..i + 4)
            .map(|b| u32::from_le_bytes(b.try_into().expect("4 bytes")) as usize)
    };
    // log_time, create_time, name, media_type, data length
    let name = u32_at(16)?;
    let media_at = 20usize.checked_add(name)?;
    let media = u32_at(media_at)?;
    let header = media_at
        .checked_add(4)?
        .checked_add(media)?
        .checked_add(8)?;
    if body.len() < header.saturating_add(4) {
        return Some(format!(
            "attachment record of {} bytes, shorter than its header ({header} bytes) and CRC",
            body.len()
        ));
    }
    None
}
