//! Writing MCAP bags in the ROS 2 profile (mcap.dev specification,
//! "Profiles: ROS 2"): header profile `ros2`, schemas in the `ros2msg`
//! encoding (the `.msg` text with its dependencies, [`crate::msg::schema_text`]),
//! channels in the `cdr` message encoding, zstd-compressed chunks. `ros2 bag
//! play`, Foxglove, `rosbags` and `mcap-ros2-support` read these files.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};

use crate::error::{BagError, Result};
use crate::msg::{schema_text, RosMessage};

/// An MCAP file being written. Call [`McapRecorder::finish`] at the end:
/// the summary and index are written then (a file not finished is still
/// readable from the start, without the index).
pub struct McapRecorder<W: Write + Seek> {
    writer: mcap::Writer<W>,
    path: PathBuf,
    schemas: HashMap<String, u16>,
    channels: HashMap<String, (u16, String)>,
    sequence: u32,
    temp: TempFile,
}

/// The temporary file an atomic recorder writes (and a handle to sync it),
/// removed unless renamed over its target by [`McapRecorder::finish`].
#[derive(Default)]
struct TempFile(Option<(PathBuf, File)>);

impl Drop for TempFile {
    fn drop(&mut self) {
        if let Some((p, _)) = self.0.take() {
            let _ = std::fs::remove_file(p);
        }
    }
}

impl McapRecorder<BufWriter<File>> {
    /// Writes `path` atomically: into an exclusively created temporary file
    /// beside it ([`beaconloc_io::safe`]), renamed over `path` by
    /// [`McapRecorder::finish`]; dropped unfinished, or failing, it leaves
    /// `path` as it was. A `path` that exists and is not a regular file is
    /// refused. For conversions, where a half-written bag is worth nothing.
    pub fn create(path: &Path) -> Result<Self> {
        let (tmp, f) = beaconloc_io::safe::create_temp_beside(path)?;
        let sync = match f.try_clone() {
            Ok(sync) => sync,
            Err(source) => {
                let _ = std::fs::remove_file(&tmp);
                return Err(BagError::Io { path: tmp, source });
            }
        };
        let temp = TempFile(Some((tmp, sync)));
        let mut rec = McapRecorder::new(BufWriter::new(f), path)?;
        rec.temp = temp;
        Ok(rec)
    }

    /// Writes `path` in place (created, or truncated), so that a recording
    /// killed before [`McapRecorder::finish`] is still readable from the
    /// start. For live recordings; a `path` that exists and is not a
    /// regular file is refused.
    pub fn create_in_place(path: &Path) -> Result<Self> {
        beaconloc_io::safe::ensure_replaceable(path)?;
        let f = File::create(path).map_err(|source| BagError::Io { path: path.to_path_buf(), source })?;
        McapRecorder::new(BufWriter::new(f), path)
    }
}

impl<W: Write + Seek> McapRecorder<W> {
    /// A recorder writing into `w`; `path` names it in errors.
    pub fn new(w: W, path: &Path) -> Result<Self> {
        let writer = mcap::WriteOptions::new()
            .profile("ros2")
            .library(concat!("beaconloc-bag ", env!("CARGO_PKG_VERSION")))
            .compression(Some(mcap::Compression::Zstd))
            .create(w)
            .map_err(|source| BagError::Mcap { path: path.to_path_buf(), source })?;
        Ok(McapRecorder {
            writer,
            path: path.to_path_buf(),
            schemas: HashMap::new(),
            channels: HashMap::new(),
            sequence: 0,
            temp: TempFile::default(),
        })
    }

    fn channel(&mut self, topic: &str, type_name: &str) -> Result<u16> {
        if let Some((id, ty)) = self.channels.get(topic) {
            if ty != type_name {
                return Err(BagError::Encode {
                    type_name: type_name.to_string(),
                    reason: format!("topic {topic} already carries {ty}"),
                });
            }
            return Ok(*id);
        }
        let path = self.path.clone();
        let mcap_err = |source| BagError::Mcap { path: path.clone(), source };
        let schema = match self.schemas.get(type_name) {
            Some(&id) => id,
            None => {
                let text = schema_text(type_name)?;
                let id = self.writer.add_schema(type_name, "ros2msg", text.as_bytes()).map_err(mcap_err)?;
                self.schemas.insert(type_name.to_string(), id);
                id
            }
        };
        let id = self.writer.add_channel(schema, topic, "cdr", &BTreeMap::new()).map_err(mcap_err)?;
        self.channels.insert(topic.to_string(), (id, type_name.to_string()));
        Ok(id)
    }

    /// Writes `msg` on `topic` at log time `log_time_ns`.
    pub fn write<T: RosMessage>(&mut self, topic: &str, log_time_ns: u64, msg: &T) -> Result<()> {
        let bytes = crate::cdr::encode(msg)?;
        self.write_cdr(topic, T::TYPE_NAME, log_time_ns, &bytes)
    }

    /// Writes an already CDR-encoded message of `type_name` (one this crate
    /// has a definition for) on `topic`.
    pub fn write_cdr(&mut self, topic: &str, type_name: &str, log_time_ns: u64, cdr: &[u8]) -> Result<()> {
        let channel_id = self.channel(topic, type_name)?;
        self.sequence = self.sequence.wrapping_add(1);
        let header = mcap::records::MessageHeader { channel_id, sequence: self.sequence, log_time: log_time_ns, publish_time: log_time_ns };
        self.writer.write_to_known_channel(&header, cdr).map_err(|source| BagError::Mcap { path: self.path.clone(), source })
    }

    /// Attaches a file (e.g. `calibration.csv`, media type `text/csv`).
    pub fn attach(&mut self, name: &str, media_type: &str, data: &[u8]) -> Result<()> {
        let a = mcap::Attachment {
            log_time: 0,
            create_time: 0,
            name: name.to_string(),
            media_type: media_type.to_string(),
            data: std::borrow::Cow::Borrowed(data),
        };
        self.writer.attach(&a).map_err(|source| BagError::Mcap { path: self.path.clone(), source })
    }

    /// Writes the summary and index and flushes (a file of
    /// [`McapRecorder::create`] is then synced and renamed over its target).
    pub fn finish(mut self) -> Result<()> {
        let path = self.path.clone();
        self.writer.finish().map_err(|source| BagError::Mcap { path: path.clone(), source })?;
        self.writer.into_inner().flush().map_err(|source| BagError::Io { path: path.clone(), source })?;
        if let Some((tmp, file)) = &self.temp.0 {
            file.sync_all().map_err(|source| BagError::Io { path: tmp.clone(), source })?;
            std::fs::rename(tmp, &path).map_err(|source| BagError::Io { path: path.clone(), source })?;
            self.temp.0 = None;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::beaconloc_msgs::LocationTag;

    #[test]
    fn create_replaces_the_target_only_when_finished() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.mcap");
        std::fs::write(&path, "the user's file").unwrap();
        let mut rec = McapRecorder::create(&path).unwrap();
        rec.write("/t", 1, &LocationTag::default()).unwrap();
        drop(rec);
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "the user's file", "an unfinished bag replaces nothing");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "and leaves no temporary file");
        let mut rec = McapRecorder::create(&path).unwrap();
        rec.write("/t", 1, &LocationTag::default()).unwrap();
        rec.finish().unwrap();
        assert_eq!(crate::read::Bag::open(&path).unwrap().messages.len(), 1);
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }
}
