//! Reading bags: MCAP, rosbag2 folders (sqlite3 or MCAP storage) and ROS 1
//! `.bag` files, into one list of raw messages.
//!
//! Requires nothing installed. Formats:
//! - MCAP (mcap.dev specification, "Format"), with the `mcap` crate;
//!   messages of channels whose encoding is `cdr` (ROS 2) or `ros1` are
//!   kept, others counted; attachments are kept (`beaconloc convert` puts
//!   calibration.csv and the other scenario files there).
//! - rosbag2 folders (design.ros2.org "rosbag2"): `metadata.yaml` names the
//!   storage and files; `.db3` files are read with SQLite (tables `topics`
//!   and `messages`, rusqlite with SQLite bundled), `.mcap` files as above.
//!   A lone `.db3` file is read too.
//! - ROS 1 bags, format 2.0 (wiki.ros.org/Bags/Format/2.0): records,
//!   connections and chunks (none, bz2, lz4), with this crate's own reader
//!   (`ros1_bag`: bounded, fuzzed; why not the `rosbag` crate is said there).
//!
//! Messages come out sorted by log (receive) time, stably.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::error::{BagError, Result};
use crate::msg::{normalize_type_name, RosMessage};
use crate::ros1::FromRos1;

/// What a bag is stored as.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BagFormat {
    /// One MCAP file.
    Mcap,
    /// A rosbag2 folder (or one `.db3` file).
    Rosbag2,
    /// A ROS 1 `.bag` file.
    Ros1,
}

impl std::fmt::Display for BagFormat {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            BagFormat::Mcap => "MCAP",
            BagFormat::Rosbag2 => "rosbag2",
            BagFormat::Ros1 => "ROS 1 bag",
        })
    }
}

/// How a message's bytes are serialized.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Encoding {
    /// ROS 2 CDR with its encapsulation header.
    Cdr,
    /// ROS 1 serialization.
    Ros1,
}

/// One recorded message, still serialized.
#[derive(Debug, Clone, PartialEq)]
pub struct BagMessage {
    /// Topic, as recorded.
    pub topic: String,
    /// Type, `pkg/msg/Type` (ROS 1 names are normalized to this form).
    pub type_name: String,
    /// Serialization.
    pub encoding: Encoding,
    /// Log (receive) time, ns.
    pub log_time_ns: u64,
    /// The serialized message.
    pub data: Vec<u8>,
}

impl BagMessage {
    /// The message decoded as `T`; an error if the recorded type is not `T`
    /// or the bytes do not decode.
    pub fn decode<T: FromRos1>(&self) -> Result<T> {
        if self.type_name != T::TYPE_NAME {
            return Err(BagError::Decode {
                type_name: T::TYPE_NAME.to_string(),
                encoding: match self.encoding {
                    Encoding::Cdr => "cdr",
                    Encoding::Ros1 => "ros1",
                },
                reason: format!("the topic {} carries {}", self.topic, self.type_name),
            });
        }
        match self.encoding {
            Encoding::Cdr => crate::cdr::decode(&self.data),
            Encoding::Ros1 => T::from_ros1(&self.data),
        }
    }
}

/// A whole bag in memory.
#[derive(Debug, Clone)]
pub struct Bag {
    /// Where it was read from.
    pub path: PathBuf,
    /// Its format.
    pub format: BagFormat,
    /// Every message with a known encoding, sorted by log time.
    pub messages: Vec<BagMessage>,
    /// MCAP attachments: name and bytes.
    pub attachments: Vec<(String, Vec<u8>)>,
    /// Messages skipped because of their encoding (e.g. `protobuf`), per topic.
    pub skipped_encoding: BTreeMap<String, usize>,
}

impl Bag {
    /// Reads a bag, detecting the format: a folder is rosbag2; a file is
    /// told by its magic bytes (`\x89MCAP`, `#ROSBAG V2.0`, `SQLite format 3`).
    pub fn open(path: &Path) -> Result<Bag> {
        Bag::open_with(path, ReadOptions::default())
    }

    /// An MCAP file's bytes as a bag (what [`Bag::open_with`] does with a
    /// `.mcap` file, for callers that hold the bytes: tests, fuzzing);
    /// `name` labels it in errors.
    pub fn from_mcap_bytes(bytes: &[u8], name: &Path, opts: ReadOptions) -> Result<Bag> {
        let mut bag = Bag {
            path: name.to_path_buf(),
            format: BagFormat::Mcap,
            messages: Vec::new(),
            attachments: Vec::new(),
            skipped_encoding: BTreeMap::new(),
        };
        read_mcap_bytes(bytes, name, &mut bag, opts)?;
        bag.messages.sort_by_key(|m| m.log_time_ns);
        Ok(bag)
    }

    /// A ROS 1 bag file's bytes as a bag (what [`Bag::open`] does with a
    /// `.bag` file); `name` labels it in errors.
    pub fn from_ros1_bytes(bytes: &[u8], name: &Path) -> Result<Bag> {
        let mut messages = crate::ros1_bag::read_ros1_bytes(bytes).map_err(|reason| BagError::Ros1Bag { path: name.to_path_buf(), reason })?;
        messages.sort_by_key(|m| m.log_time_ns);
        Ok(Bag { path: name.to_path_buf(), format: BagFormat::Ros1, messages, attachments: Vec::new(), skipped_encoding: BTreeMap::new() })
    }

    /// [`Bag::open`] with `opts` (whether to check MCAP CRCs).
    pub fn open_with(path: &Path, opts: ReadOptions) -> Result<Bag> {
        let mut bag = Bag {
            path: path.to_path_buf(),
            format: BagFormat::Mcap,
            messages: Vec::new(),
            attachments: Vec::new(),
            skipped_encoding: BTreeMap::new(),
        };
        if path.is_dir() {
            bag.format = BagFormat::Rosbag2;
            for file in rosbag2_files(path)? {
                if file.extension().is_some_and(|e| e == "mcap") {
                    read_mcap(&file, &mut bag, opts)?;
                } else {
                    read_sqlite(&file, &mut bag)?;
                }
            }
        } else {
            let head = read_head(path)?;
            if head.starts_with(b"\x89MCAP") {
                read_mcap(path, &mut bag, opts)?;
            } else if head.starts_with(b"#ROSBAG V2.0") {
                bag.format = BagFormat::Ros1;
                read_ros1(path, &mut bag)?;
            } else if head.starts_with(b"SQLite format 3\0") {
                bag.format = BagFormat::Rosbag2;
                read_sqlite(path, &mut bag)?;
            } else if head.starts_with(b"#ROSBAG") {
                return Err(BagError::Format {
                    path: path.to_path_buf(),
                    reason: "a ROS 1 bag of a version other than 2.0 (reindex or migrate it with rosbag)".into(),
                });
            } else {
                return Err(BagError::Format {
                    path: path.to_path_buf(),
                    reason: "not an MCAP file, ROS 1 bag, rosbag2 folder or sqlite3 database".into(),
                });
            }
        }
        bag.messages.sort_by_key(|m| m.log_time_ns);
        Ok(bag)
    }

    /// Topics: name to (type, message count).
    pub fn topics(&self) -> BTreeMap<String, (String, usize)> {
        let mut out: BTreeMap<String, (String, usize)> = BTreeMap::new();
        for m in &self.messages {
            out.entry(m.topic.clone()).or_insert_with(|| (m.type_name.clone(), 0)).1 += 1;
        }
        out
    }

    /// Messages on `topic` (a leading `/` on either side is ignored).
    pub fn on_topic<'a>(&'a self, topic: &'a str) -> impl Iterator<Item = &'a BagMessage> + 'a {
        let want = topic.trim_start_matches('/');
        self.messages.iter().filter(move |m| m.topic.trim_start_matches('/') == want)
    }

    /// Whether `topic` has messages.
    pub fn has_topic(&self, topic: &str) -> bool {
        self.on_topic(topic).next().is_some()
    }

    /// The attachment called `name`.
    pub fn attachment(&self, name: &str) -> Option<&[u8]> {
        self.attachments.iter().find(|(n, _)| n == name).map(|(_, d)| d.as_slice())
    }
}

/// Whether `path` looks like a bag (a folder with metadata.yaml or .db3 /
/// .mcap files, or a file with a bag's magic bytes) rather than a scenario folder.
pub fn is_bag(path: &Path) -> bool {
    if path.is_dir() {
        if path.join("beacons.csv").exists() {
            return false;
        }
        return path.join("metadata.yaml").exists() || rosbag2_files(path).is_ok_and(|f| !f.is_empty());
    }
    read_head(path).is_ok_and(|h| h.starts_with(b"\x89MCAP") || h.starts_with(b"#ROSBAG") || h.starts_with(b"SQLite format 3\0"))
}

fn read_head(path: &Path) -> Result<Vec<u8>> {
    use std::io::Read;
    let io = |source| BagError::Io { path: path.to_path_buf(), source };
    let mut f = std::fs::File::open(path).map_err(io)?;
    let mut head = vec![0u8; 16];
    let mut n = 0;
    while n < head.len() {
        let k = f.read(&mut head[n..]).map_err(io)?;
        if k == 0 {
            break;
        }
        n += k;
    }
    head.truncate(n);
    Ok(head)
}

/// Most storage files a rosbag2 metadata.yaml may name (a recorder splits
/// a bag every few hundred MiB; this is over a petabyte of them).
pub const MAX_ROSBAG2_FILES: usize = 1 << 20;

/// The largest rosbag2 metadata.yaml read, bytes (a recorder's is a few KiB).
pub const MAX_METADATA_BYTES: u64 = 64 << 20;

/// The storage file names in a rosbag2 `metadata.yaml` (`text`, read from
/// `meta`): `rosbag2_bagfile_information.relative_file_paths`, each a
/// relative path inside the bag folder (an absolute path or one through
/// `..` is refused: a bag names its own files, nothing else on the disk).
pub fn rosbag2_file_names(text: &str, meta: &Path) -> Result<Vec<String>> {
    let bad = |reason: String| BagError::Format { path: meta.to_path_buf(), reason };
    let v: serde_yaml_ng::Value = serde_yaml_ng::from_str(text).map_err(|e| bad(format!("not YAML: {e}")))?;
    let files = v
        .get("rosbag2_bagfile_information")
        .and_then(|i| i.get("relative_file_paths"))
        .and_then(|p| p.as_sequence())
        .ok_or_else(|| bad("no rosbag2_bagfile_information.relative_file_paths".into()))?;
    if files.len() > MAX_ROSBAG2_FILES {
        return Err(bad(format!("relative_file_paths names {} files, more than {MAX_ROSBAG2_FILES}", files.len())));
    }
    let mut out = Vec::with_capacity(files.len());
    for f in files {
        let name = f.as_str().ok_or_else(|| bad("relative_file_paths holds a non-string".into()))?;
        let inside = !name.is_empty() && Path::new(name).components().all(|c| matches!(c, std::path::Component::Normal(_) | std::path::Component::CurDir));
        if !inside {
            return Err(bad(format!("relative_file_paths names `{name}`, which is not a file inside the bag folder")));
        }
        out.push(name.to_string());
    }
    Ok(out)
}

/// The storage files of a rosbag2 folder: metadata.yaml's
/// `relative_file_paths` when present, else every `.db3` / `.mcap` file.
fn rosbag2_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let meta = dir.join("metadata.yaml");
    if meta.exists() {
        let size = std::fs::metadata(&meta).map_err(|source| BagError::Io { path: meta.clone(), source })?.len();
        if size > MAX_METADATA_BYTES {
            return Err(BagError::Format { path: meta, reason: format!("{size} bytes, more than a metadata.yaml may be ({MAX_METADATA_BYTES})") });
        }
        let text = std::fs::read_to_string(&meta).map_err(|source| BagError::Io { path: meta.clone(), source })?;
        let mut out = Vec::new();
        for name in rosbag2_file_names(&text, &meta)? {
            let p = dir.join(&name);
            if !p.exists() {
                return Err(BagError::Format { path: meta.clone(), reason: format!("names {name}, which is missing") });
            }
            out.push(p);
        }
        return Ok(out);
    }
    let entries = std::fs::read_dir(dir).map_err(|source| BagError::Io { path: dir.to_path_buf(), source })?;
    let mut out: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "db3" || e == "mcap"))
        .collect();
    out.sort();
    if out.is_empty() {
        return Err(BagError::Format {
            path: dir.to_path_buf(),
            reason: "a folder without metadata.yaml, .db3 or .mcap files is not a rosbag2 bag".into(),
        });
    }
    Ok(out)
}

/// Whether an attachment record's body holds its header (two times, two
/// length-prefixed strings, the data length) and the CRC after it: the
/// mcap crate (0.26) slices `body[header..len - 4]` without checking and
/// panics on a shorter one (found by the `mcap` fuzz target).
fn attachment_fits(body: &[u8]) -> bool {
    let u32_at = |at: usize| body.get(at..at + 4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize);
    let Some(name_len) = u32_at(16) else { return false };
    let Some(media_at) = 20usize.checked_add(name_len) else { return false };
    let Some(media_len) = u32_at(media_at) else { return false };
    let header = media_at.checked_add(4).and_then(|x| x.checked_add(media_len)).and_then(|x| x.checked_add(8));
    header.and_then(|h| h.checked_add(4)).is_some_and(|need| body.len() >= need)
}

/// The largest MCAP record (or chunk, compressed or not) read, bytes. A
/// writer's chunks are a few MiB; a length field with a flipped bit is
/// exabytes, and must be an error, not an allocation.
pub const MAX_MCAP_RECORD_BYTES: usize = 1 << 30;

/// Memory a bag takes per byte of its file, roughly: the file's bytes and
/// its messages decompressed (zstd and lz4 chunks of ROS messages shrink
/// two to three times).
const BAG_MEMORY_FACTOR: u64 = 4;

/// How much to trust a bag.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReadOptions {
    /// Check MCAP CRCs (chunks before their records are used, the data
    /// section and the summary section), where the writer stored them
    /// (a stored 0 means none). Off only to salvage a bag known bad.
    pub check_crc: bool,
}

impl Default for ReadOptions {
    fn default() -> Self {
        ReadOptions { check_crc: true }
    }
}

/// Reads an MCAP file through the mcap crate's sans-io reader, which bounds
/// every length (by [`MAX_MCAP_RECORD_BYTES`]) before it allocates and checks
/// the CRCs; an error names the byte offset the reader had reached.
fn read_mcap(path: &Path, bag: &mut Bag, opts: ReadOptions) -> Result<()> {
    beaconloc_io::memory::check_fits(path, BAG_MEMORY_FACTOR, "a bag's messages")?;
    let buf = std::fs::read(path).map_err(|source| BagError::Io { path: path.to_path_buf(), source })?;
    read_mcap_bytes(&buf, path, bag, opts)
}

/// [`read_mcap`] on bytes in memory; `path` names them in errors.
fn read_mcap_bytes(buf: &[u8], path: &Path, bag: &mut Bag, opts: ReadOptions) -> Result<()> {
    use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};
    let limit = MAX_MCAP_RECORD_BYTES.min(buf.len().saturating_mul(64).max(1 << 20));
    let options = LinearReaderOptions::default()
        .with_prevalidate_chunk_crcs(opts.check_crc)
        .with_validate_chunk_crcs(opts.check_crc)
        .with_validate_data_section_crc(opts.check_crc)
        .with_validate_summary_section_crc(opts.check_crc)
        .with_record_length_limit(limit);
    let mut reader = LinearReader::new_with_options(options);
    let mut fed = 0usize;
    let at = |offset: usize, source| BagError::McapAt { path: path.to_path_buf(), offset, source };
    let mut schemas: BTreeMap<u16, String> = BTreeMap::new();
    let mut channels: BTreeMap<u16, (String, String, u16)> = BTreeMap::new();
    while let Some(event) = reader.next_event() {
        match event.map_err(|e| at(fed, e))? {
            LinearReadEvent::ReadRequest(need) => {
                let n = need.min(buf.len() - fed);
                reader.insert(n).copy_from_slice(&buf[fed..fed + n]);
                reader.notify_read(n);
                fed += n;
            }
            LinearReadEvent::Record { opcode, data } if opcode == mcap::records::op::ATTACHMENT && !attachment_fits(data) => {
                return Err(BagError::Format {
                    path: path.to_path_buf(),
                    reason: format!("an attachment record at or before byte {fed} is shorter than its own header and CRC"),
                });
            }
            LinearReadEvent::Record { opcode, data } => match mcap::parse_record(opcode, data).map_err(|e| at(fed, e))? {
                mcap::records::Record::Schema { header, .. } => {
                    schemas.insert(header.id, normalize_type_name(&header.name));
                }
                mcap::records::Record::Channel(c) => {
                    channels.insert(c.id, (c.topic, c.message_encoding, c.schema_id));
                }
                mcap::records::Record::Message { header, data } => {
                    let Some((topic, encoding, schema_id)) = channels.get(&header.channel_id) else {
                        return Err(BagError::Format {
                            path: path.to_path_buf(),
                            reason: format!("a message at or before byte {fed} names channel {}, never defined", header.channel_id),
                        });
                    };
                    let encoding = match encoding.as_str() {
                        "cdr" => Encoding::Cdr,
                        "ros1" => Encoding::Ros1,
                        _ => {
                            *bag.skipped_encoding.entry(topic.clone()).or_default() += 1;
                            continue;
                        }
                    };
                    let type_name = schemas.get(schema_id).cloned().unwrap_or_default();
                    bag.messages.push(BagMessage {
                        topic: topic.clone(),
                        type_name,
                        encoding,
                        log_time_ns: header.log_time,
                        data: data.into_owned(),
                    });
                }
                mcap::records::Record::Attachment { header, data, .. } => {
                    bag.attachments.push((header.name, data.into_owned()));
                }
                _ => {}
            },
        }
    }
    Ok(())
}

fn read_sqlite(path: &Path, bag: &mut Bag) -> Result<()> {
    use rusqlite::{Connection, OpenFlags};
    let sq = |source| BagError::Sqlite { path: path.to_path_buf(), source };
    let db = Connection::open_with_flags(path, OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX)
        .map_err(sq)?;
    let mut topics: BTreeMap<i64, (String, String, String)> = BTreeMap::new();
    {
        let mut st = db.prepare("SELECT id, name, type, serialization_format FROM topics").map_err(sq)?;
        let rows = st
            .query_map([], |r| Ok((r.get::<_, i64>(0)?, r.get::<_, String>(1)?, r.get::<_, String>(2)?, r.get::<_, String>(3)?)))
            .map_err(sq)?;
        for row in rows {
            let (id, name, ty, fmt) = row.map_err(sq)?;
            topics.insert(id, (name, normalize_type_name(&ty), fmt));
        }
    }
    let mut st = db.prepare("SELECT topic_id, timestamp, data FROM messages ORDER BY timestamp, id").map_err(sq)?;
    let rows = st.query_map([], |r| Ok((r.get::<_, i64>(0)?, r.get::<_, i64>(1)?, r.get::<_, Vec<u8>>(2)?))).map_err(sq)?;
    for row in rows {
        let (topic_id, ts, data) = row.map_err(sq)?;
        let Some((name, ty, fmt)) = topics.get(&topic_id) else {
            return Err(BagError::Format { path: path.to_path_buf(), reason: format!("a message names topic id {topic_id}, which is not in the topics table") });
        };
        if fmt != "cdr" {
            *bag.skipped_encoding.entry(name.clone()).or_default() += 1;
            continue;
        }
        let log_time_ns = u64::try_from(ts).map_err(|_| BagError::Format {
            path: path.to_path_buf(),
            reason: format!("negative message timestamp {ts} on {name}"),
        })?;
        bag.messages.push(BagMessage { topic: name.clone(), type_name: ty.clone(), encoding: Encoding::Cdr, log_time_ns, data });
    }
    Ok(())
}

fn read_ros1(path: &Path, bag: &mut Bag) -> Result<()> {
    beaconloc_io::memory::check_fits(path, BAG_MEMORY_FACTOR, "a bag's messages")?;
    let bytes = std::fs::read(path).map_err(|source| BagError::Io { path: path.to_path_buf(), source })?;
    let msgs = crate::ros1_bag::read_ros1_bytes(&bytes).map_err(|reason| BagError::Ros1Bag { path: path.to_path_buf(), reason })?;
    bag.messages.extend(msgs);
    Ok(())
}

/// Decodes every message on `topic` as `T`, with its index on the topic.
pub fn decode_topic<T: FromRos1 + RosMessage>(bag: &Bag, topic: &str) -> Result<Vec<(usize, u64, T)>> {
    bag.on_topic(topic)
        .enumerate()
        .map(|(i, m)| {
            m.decode::<T>().map(|v| (i, m.log_time_ns, v)).map_err(|e| BagError::Message {
                topic: topic.to_string(),
                index: i,
                t_s: m.log_time_ns as f64 * 1e-9,
                reason: e.to_string(),
            })
        })
        .collect()
}
