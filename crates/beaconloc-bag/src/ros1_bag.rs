//! ROS 1 bag files, format 2.0 (wiki.ros.org/Bags/Format/2.0), read from
//! bytes that are trusted in nothing.
//!
//! Written here rather than taken from the `rosbag` crate (0.6), which a
//! corrupt file could crash: it slices by the header's `index_pos` without
//! a check (a panic), reserves a chunk's buffer from its untrusted `size`
//! field before decompressing (up to 4 GiB, an abort when it cannot be
//! had), and memory-maps the file (SIGBUS when the file shrinks while it is
//! read). This reader walks the records in file order, so a bag whose
//! recorder was killed before it wrote the index reads too; every length is
//! checked against the bytes left, decompressed chunks are bounded by
//! [`MAX_ROS1_CHUNK_BYTES`] each and [`MAX_ROS1_DECOMPRESSED_BYTES`] in all,
//! and an error names the byte offset of the record at fault.
//!
//! Records: a `u32` header length, the header (fields, each a `u32` length
//! then `name=value`), a `u32` data length and the data. Ops used: 0x03 bag
//! header, 0x05 chunk (`compression` none, bz2 or lz4, `size` decompressed;
//! its data holds connection and message records), 0x07 connection (`conn`,
//! `topic`; its data holds the `type` field), 0x02 message data (`conn`,
//! `time` as sec and nsec `u32`s). Index records (0x04, 0x06) are skipped.

use std::collections::BTreeMap;
use std::io::Read;

use crate::msg::normalize_type_name;
use crate::read::{BagMessage, Encoding};

/// The file's first bytes.
pub const MAGIC: &[u8] = b"#ROSBAG V2.0\n";

/// The largest chunk, decompressed, bytes: a recorder's chunks are 768 KiB
/// by default, a large map a few tens of MiB.
pub const MAX_ROS1_CHUNK_BYTES: u32 = 1 << 30;

/// The most decompressed chunk bytes one bag may hold: past this a
/// compressed bag is refused (naming the size), as a decompression bomb
/// would be.
pub const MAX_ROS1_DECOMPRESSED_BYTES: u64 = 4 << 30;

const OP_MESSAGE: u8 = 0x02;
const OP_BAG_HEADER: u8 = 0x03;
const OP_CHUNK: u8 = 0x05;
const OP_CONNECTION: u8 = 0x07;

/// A header field: name and value, borrowed from the bytes.
type Field<'a> = (&'a [u8], &'a [u8]);

/// One record: its header fields and data, borrowed from the bytes.
struct Record<'a> {
    at: u64,
    fields: Vec<Field<'a>>,
    data: &'a [u8],
}

impl<'a> Record<'a> {
    fn field(&self, name: &str) -> Option<&'a [u8]> {
        self.fields.iter().find(|(n, _)| *n == name.as_bytes()).map(|(_, v)| *v)
    }

    fn op(&self) -> Result<u8, String> {
        match self.field("op") {
            Some([op]) => Ok(*op),
            Some(v) => Err(format!("record at byte {}: field op has {} bytes, not 1", self.at, v.len())),
            None => Err(format!("record at byte {}: no op field", self.at)),
        }
    }

    fn u32_field(&self, name: &str) -> Result<u32, String> {
        match self.field(name) {
            Some(v) if v.len() == 4 => Ok(u32::from_le_bytes([v[0], v[1], v[2], v[3]])),
            Some(v) => Err(format!("record at byte {}: field {name} has {} bytes, not 4", self.at, v.len())),
            None => Err(format!("record at byte {}: no {name} field", self.at)),
        }
    }

    fn str_field(&self, name: &str) -> Result<&'a str, String> {
        let v = self.field(name).ok_or_else(|| format!("record at byte {}: no {name} field", self.at))?;
        std::str::from_utf8(v).map_err(|_| format!("record at byte {}: field {name} is not UTF-8", self.at))
    }
}

/// Bytes read front to back, every length checked against what is left.
struct Cursor<'a> {
    bytes: &'a [u8],
    pos: usize,
    /// Offset of `bytes[0]` in the file (for errors), or of the chunk
    /// holding them.
    base: u64,
    /// Chunk records are named by their chunk's offset and their own.
    in_chunk: bool,
}

impl<'a> Cursor<'a> {
    fn at(&self) -> String {
        if self.in_chunk {
            format!("byte {} of the chunk at byte {}", self.pos, self.base)
        } else {
            format!("byte {}", self.base + self.pos as u64)
        }
    }

    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], String> {
        let left = self.bytes.len() - self.pos;
        if n > left {
            return Err(format!("{} at {}: {n} bytes declared, {left} left", what, self.at()));
        }
        let s = &self.bytes[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    fn u32(&mut self, what: &str) -> Result<u32, String> {
        let b = self.take(4, what)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    fn done(&self) -> bool {
        self.pos == self.bytes.len()
    }

    fn record(&mut self) -> Result<Record<'a>, String> {
        let at = if self.in_chunk { self.pos as u64 } else { self.base + self.pos as u64 };
        let header_len = self.u32("a record's header length")? as usize;
        let header = self.take(header_len, "a record header")?;
        let fields = fields(header).map_err(|e| format!("record header at {}: {e}", self.at()))?;
        let data_len = self.u32("a record's data length")? as usize;
        let data = self.take(data_len, "a record's data")?;
        Ok(Record { at, fields, data })
    }
}

/// `name=value` fields, each behind its `u32` length.
fn fields(mut b: &[u8]) -> Result<Vec<Field<'_>>, String> {
    let mut out = Vec::new();
    while !b.is_empty() {
        if b.len() < 4 {
            return Err(format!("{} stray bytes after the last field", b.len()));
        }
        let n = u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize;
        let rest = &b[4..];
        if n > rest.len() {
            return Err(format!("a field of {n} bytes with {} left", rest.len()));
        }
        let field = &rest[..n];
        let eq = field.iter().position(|&c| c == b'=').ok_or("a field without `=`")?;
        out.push((&field[..eq], &field[eq + 1..]));
        b = &rest[n..];
    }
    Ok(out)
}

/// What the walk keeps between records.
#[derive(Default)]
struct State {
    /// Connection id to (topic, type).
    conns: BTreeMap<u32, (String, String)>,
    messages: Vec<BagMessage>,
    decompressed: u64,
}

impl State {
    /// A connection or message record (inside a chunk or not); other ops
    /// are the caller's.
    fn take_record(&mut self, r: &Record<'_>, op: u8) -> Result<(), String> {
        match op {
            OP_CONNECTION => {
                let id = r.u32_field("conn")?;
                let topic = r.str_field("topic")?.to_string();
                let data = Record { at: r.at, fields: fields(r.data).map_err(|e| format!("connection at byte {}: {e}", r.at))?, data: &[] };
                let ty = normalize_type_name(data.str_field("type")?);
                self.conns.insert(id, (topic, ty));
            }
            OP_MESSAGE => {
                let id = r.u32_field("conn")?;
                let time = r.field("time").filter(|t| t.len() == 8).ok_or_else(|| format!("message at byte {}: no 8-byte time field", r.at))?;
                let sec = u32::from_le_bytes([time[0], time[1], time[2], time[3]]) as u64;
                let nsec = u32::from_le_bytes([time[4], time[5], time[6], time[7]]) as u64;
                if nsec >= 1_000_000_000 {
                    return Err(format!("message at byte {}: nanoseconds {nsec} of its time are not below 1e9", r.at));
                }
                let (topic, ty) = self.conns.get(&id).ok_or_else(|| format!("message at byte {} of connection {id}, never defined before it", r.at))?;
                self.messages.push(BagMessage {
                    topic: topic.clone(),
                    type_name: ty.clone(),
                    encoding: Encoding::Ros1,
                    log_time_ns: sec * 1_000_000_000 + nsec,
                    data: r.data.to_vec(),
                });
            }
            _ => {}
        }
        Ok(())
    }

    /// A chunk's records, decompressed within the bounds.
    fn chunk(&mut self, r: &Record<'_>) -> Result<(), String> {
        let size = r.u32_field("size")?;
        let compression = r.str_field("compression")?;
        if size > MAX_ROS1_CHUNK_BYTES {
            return Err(format!("chunk at byte {}: {size} bytes decompressed, more than a chunk may hold ({MAX_ROS1_CHUNK_BYTES})", r.at));
        }
        self.decompressed += size as u64;
        if self.decompressed > MAX_ROS1_DECOMPRESSED_BYTES {
            return Err(format!(
                "chunk at byte {}: the chunks so far decompress to {} bytes, more than a bag may hold here ({MAX_ROS1_DECOMPRESSED_BYTES})",
                r.at, self.decompressed
            ));
        }
        let owned;
        let bytes: &[u8] = match compression {
            "none" => r.data,
            "bz2" => {
                owned = decompress(bzip2::read::BzDecoder::new(r.data), size).map_err(|e| format!("chunk at byte {}: bz2: {e}", r.at))?;
                &owned
            }
            "lz4" => {
                let dec = lz4::Decoder::new(r.data).map_err(|e| format!("chunk at byte {}: lz4: {e}", r.at))?;
                owned = decompress(dec, size).map_err(|e| format!("chunk at byte {}: lz4: {e}", r.at))?;
                &owned
            }
            other => return Err(format!("chunk at byte {}: compression `{other}` (known: none, bz2, lz4)", r.at)),
        };
        if bytes.len() != size as usize {
            return Err(format!("chunk at byte {}: {} bytes decompressed, its header says {size}", r.at, bytes.len()));
        }
        let mut c = Cursor { bytes, pos: 0, base: r.at, in_chunk: true };
        while !c.done() {
            let rec = c.record()?;
            let op = rec.op()?;
            if op != OP_CONNECTION && op != OP_MESSAGE {
                return Err(format!("record at byte {} of the chunk at byte {}: op {op:#04x} inside a chunk", rec.at, r.at));
            }
            self.take_record(&rec, op).map_err(|e| format!("{e} (in the chunk at byte {})", r.at))?;
        }
        Ok(())
    }
}

/// At most `size + 1` bytes out of `r` (one more than declared shows a
/// chunk that lies about its size), growing as the data really arrives.
fn decompress(r: impl Read, size: u32) -> std::io::Result<Vec<u8>> {
    let mut out = Vec::with_capacity((size as usize).min(1 << 20));
    r.take(size as u64 + 1).read_to_end(&mut out)?;
    Ok(out)
}

/// A bag header's `index_pos` (where the recorder wrote the index, 0 while
/// recording) past the end of the file: the file was cut short.
fn check_index_pos(header: &Record<'_>, file_len: usize) -> Result<(), String> {
    let Some(v) = header.field("index_pos") else { return Ok(()) };
    let pos = <[u8; 8]>::try_from(v).map(u64::from_le_bytes).map_err(|_| format!("bag header at byte {}: index_pos has {} bytes, not 8", header.at, v.len()))?;
    if pos > file_len as u64 {
        return Err(format!("bag header at byte {}: the index is at byte {pos}, past the end of the file ({file_len} bytes): the file was cut short", header.at));
    }
    Ok(())
}

/// The messages of a ROS 1 bag held in `bytes` (the whole file), in file
/// order; an error says what is wrong and at which byte.
pub fn read_ros1_bytes(bytes: &[u8]) -> Result<Vec<BagMessage>, String> {
    if !bytes.starts_with(MAGIC) {
        return Err("not a ROS 1 bag of format 2.0 (no `#ROSBAG V2.0` line)".into());
    }
    let mut c = Cursor { bytes: &bytes[MAGIC.len()..], pos: 0, base: MAGIC.len() as u64, in_chunk: false };
    let mut st = State::default();
    let mut first = true;
    while !c.done() {
        let r = c.record()?;
        let op = r.op()?;
        if first && op != OP_BAG_HEADER {
            return Err(format!("record at byte {}: the first record is op {op:#04x}, not the bag header", r.at));
        }
        if first {
            check_index_pos(&r, bytes.len())?;
        }
        first = false;
        match op {
            OP_CHUNK => st.chunk(&r)?,
            _ => st.take_record(&r, op)?,
        }
    }
    if first {
        return Err(format!("no bag header record at byte {} after the `#ROSBAG V2.0` line", MAGIC.len()));
    }
    Ok(st.messages)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field(name: &str, value: &[u8]) -> Vec<u8> {
        let mut f = ((name.len() + 1 + value.len()) as u32).to_le_bytes().to_vec();
        f.extend_from_slice(name.as_bytes());
        f.push(b'=');
        f.extend_from_slice(value);
        f
    }

    fn record(fields: &[Vec<u8>], data: &[u8]) -> Vec<u8> {
        let header: Vec<u8> = fields.concat();
        let mut r = (header.len() as u32).to_le_bytes().to_vec();
        r.extend(header);
        r.extend((data.len() as u32).to_le_bytes());
        r.extend_from_slice(data);
        r
    }

    /// A bag of one connection and two messages in one uncompressed chunk.
    fn bag() -> Vec<u8> {
        let conn = record(
            &[field("op", &[OP_CONNECTION]), field("conn", &0u32.to_le_bytes()), field("topic", b"/odom")],
            &[field("topic", b"/odom"), field("type", b"nav_msgs/Odometry")].concat(),
        );
        let msg = |sec: u32, payload: &[u8]| {
            let time = [sec.to_le_bytes(), 5u32.to_le_bytes()].concat();
            record(&[field("op", &[OP_MESSAGE]), field("conn", &0u32.to_le_bytes()), field("time", &time)], payload)
        };
        let inner = [conn, msg(7, b"ab"), msg(8, b"cde")].concat();
        let chunk = record(
            &[field("op", &[OP_CHUNK]), field("compression", b"none"), field("size", &(inner.len() as u32).to_le_bytes())],
            &inner,
        );
        // index_pos: the end of the file, where an index would start.
        let header = |end: u64| record(&[field("op", &[OP_BAG_HEADER]), field("index_pos", &end.to_le_bytes())], &[b' '; 16]);
        let end = (MAGIC.len() + header(0).len() + chunk.len()) as u64;
        [MAGIC.to_vec(), header(end), chunk].concat()
    }

    #[test]
    fn reads_a_bag_without_its_index_in_file_order() {
        let m = read_ros1_bytes(&bag()).unwrap();
        assert_eq!(m.len(), 2);
        assert_eq!((m[0].topic.as_str(), m[0].type_name.as_str(), m[0].log_time_ns), ("/odom", "nav_msgs/msg/Odometry", 7_000_000_005));
        assert_eq!(m[1].data, b"cde");
    }

    #[test]
    fn every_truncation_is_an_error_with_an_offset_never_a_panic() {
        let b = bag();
        for n in MAGIC.len()..b.len() {
            let e = read_ros1_bytes(&b[..n]).unwrap_err();
            assert!(e.contains("byte"), "{n}: {e}");
        }
    }

    #[test]
    fn a_chunk_that_lies_about_its_size_is_refused_before_any_allocation() {
        let mut b = bag();
        // The chunk's size field: its value follows the last `size=`.
        let at = b.windows(5).rposition(|w| w == b"size=").unwrap() + 5;
        b[at..at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
        let e = read_ros1_bytes(&b).unwrap_err();
        assert!(e.contains("more than a chunk may hold"), "{e}");
        b[at..at + 4].copy_from_slice(&3u32.to_le_bytes());
        let e = read_ros1_bytes(&b).unwrap_err();
        assert!(e.contains("its header says 3"), "{e}");
    }
}
