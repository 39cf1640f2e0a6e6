//! ROS 2 `mocap4r2_msgs/msg/Markers` in CDR (little or big endian).
//!
//! ```text
//! std_msgs/Header header      # builtin_interfaces/Time stamp {int32 sec; uint32 nanosec}; string frame_id
//! uint32 frame_number
//! Marker[] markers            # int8 id_type; int32 marker_index; string marker_name;
//!                             # geometry_msgs/Point translation {float64 x, y, z} (metres)
//! ```
//! CDR aligns each primitive to its size, counted from the end of the 4-byte
//! encapsulation header; strings are a u32 length (with the NUL) and bytes.

/// The schema name of the message.
pub const SCHEMA: &str = "mocap4r2_msgs/msg/Markers";

/// Whether a `ros2msg` schema text is this layout of Markers (older `mocap_msgs`
/// revisions differ and are not taken).
pub fn is_markers_schema(text: &[u8]) -> bool {
    let Ok(text) = std::str::from_utf8(text) else {
        return false;
    };
    // the top-level definition comes before the first `====` separator
    let top = text.split("\n===").next().unwrap_or("");
    let has = |body: &str, line: &str| {
        body.lines().any(|l| {
            let l = l.split('#').next().unwrap_or("").split_whitespace();
            l.collect::<Vec<_>>().join(" ") == line
        })
    };
    let marker = text
        .split("MSG: mocap4r2_msgs/Marker\n")
        .nth(1)
        .map(|s| s.split("\n===").next().unwrap_or(""))
        .unwrap_or("");
    has(top, "std_msgs/Header header")
        && has(top, "uint32 frame_number")
        && (has(top, "Marker[] markers") || has(top, "mocap4r2_msgs/Marker[] markers"))
        && has(marker, "int8 id_type")
        && has(marker, "int32 marker_index")
        && has(marker, "string marker_name")
        && has(marker, "geometry_msgs/Point translation")
}

/// One decoded message.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkersMsg {
    /// `header.stamp`, ns.
    pub stamp_ns: i128,
    /// Frame number.
    pub frame_number: u32,
    /// (name, translation in m).
    pub markers: Vec<(String, [f64; 3])>,
}

/// A CDR reader over one message.
struct Cdr<'a> {
    buf: &'a [u8],
    pos: usize,
    little: bool,
}

impl<'a> Cdr<'a> {
    fn align(&mut self, n: usize) {
        let rel = self.pos - 4;
        self.pos += (n - rel % n) % n;
    }
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let end = self
            .pos
            .checked_add(n)
            .filter(|&e| e <= self.buf.len())
            .ok_or_else(|| format!("message ends at byte {} (needed {n} more)", self.pos))?;
        let s = &self.buf[self.pos..end];
        self.pos = end;
        Ok(s)
    }
    fn u32(&mut self) -> Result<u32, String> {
        self.align(4);
        let b: [u8; 4] = self.take(4)?.try_into().expect("4 bytes");
        Ok(if self.little {
            u32::from_le_bytes(b)
        } else {
            u32::from_be_bytes(b)
        })
    }
    fn i32(&mut self) -> Result<i32, String> {
        Ok(self.u32()? as i32)
    }
    fn f64(&mut self) -> Result<f64, String> {
        self.align(8);
        let b: [u8; 8] = self.take(8)?.try_into().expect("8 bytes");
        Ok(if self.little {
            f64::from_le_bytes(b)
        } else {
            f64::from_be_bytes(b)
        })
    }
    fn string(&mut self) -> Result<String, String> {
        let n = self.u32()? as usize;
        let b = self.take(n)?;
        let b = b.strip_suffix(&[0]).unwrap_or(b);
        String::from_utf8(b.to_vec()).map_err(|_| "a string that is not UTF-8".to_string())
    }
}

/// Decode one CDR-encoded Markers message.
pub fn decode(data: &[u8]) -> Result<MarkersMsg, String> {
    if data.len() < 4 {
        return Err(format!("{} bytes, shorter than the CDR header", data.len()));
    }
    let little = match data[1] {
        0x00 | 0x02 => false,
        0x01 | 0x03 => true,
        k => return Err(format!("unknown CDR representation 0x{k:02x}")),
    };
    let mut c = Cdr {
        buf: data,
        pos: 4,
        little,
    };
    let sec = c.i32()?;
    let nanosec = c.u32()?;
    let _frame_id = c.string()?;
    let frame_number = c.u32()?;
    let n = c.u32()? as usize;
    // each marker takes at least 1 + 3 + 4 + 4 + 24 bytes: a length beyond the
    // message is corrupt, not an allocation to attempt
    if n > data.len() / 36 + 1 {
        return Err(format!("{n} markers cannot fit in {} bytes", data.len()));
    }
    let mut markers = Vec::with_capacity(n);
    for _ in 0..n {
        let _id_type = c.take(1)?;
        let _index = c.i32()?;
        let name = c.string()?;
        let p = [c.f64()?, c.f64()?, c.f64()?];
        markers.push((name, p));
    }
    Ok(MarkersMsg {
        stamp_ns: i128::from(sec) * 1_000_000_000 + i128::from(nanosec),
        frame_number,
        markers,
    })
}

/// Encode a Markers message as little-endian CDR (tests and fixtures).
pub fn encode(msg: &MarkersMsg, frame_id: &str) -> Vec<u8> {
    let mut b = vec![0x00, 0x01, 0x00, 0x00];
    let align = |b: &mut Vec<u8>, n: usize| {
        while !(b.len() - 4).is_multiple_of(n) {
            b.push(0);
        }
    };
    let u32_ = |b: &mut Vec<u8>, v: u32| {
        align(b, 4);
        b.extend_from_slice(&v.to_le_bytes());
    };
    let string = |b: &mut Vec<u8>, s: &str| {
        u32_(b, s.len() as u32 + 1);
        b.extend_from_slice(s.as_bytes());
        b.push(0);
    };
    let sec = msg.stamp_ns.div_euclid(1_000_000_000) as i32;
    let nanosec = msg.stamp_ns.rem_euclid(1_000_000_000) as u32;
    u32_(&mut b, sec as u32);
    u32_(&mut b, nanosec);
    string(&mut b, frame_id);
    u32_(&mut b, msg.frame_number);
    u32_(&mut b, msg.markers.len() as u32);
    for (i, (name, p)) in msg.markers.iter().enumerate() {
        b.push(0);
        u32_(&mut b, i as u32);
        string(&mut b, name);
        for v in p {
            align(&mut b, 8);
            b.extend_from_slice(&v.to_le_bytes());
        }
    }
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_truncation() {
        let m = MarkersMsg {
            stamp_ns: 1_700_000_000_123_456_789,
            frame_number: 42,
            markers: vec![
                ("T12".into(), [0.1, -0.2, 1.3]),
                ("S1".into(), [0.0, 1e-3, 0.9]),
            ],
        };
        let b = encode(&m, "world");
        assert_eq!(decode(&b).unwrap(), m);
        for n in 0..b.len() {
            assert!(decode(&b[..n]).is_err(), "{n}");
        }
    }
}
