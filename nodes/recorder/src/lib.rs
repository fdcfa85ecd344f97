//! The recorder: a fleet's topics in an MCAP file, as `ros2 bag record -s mcap` writes one.
//!
//! # Brief overview
//!
//! * [`Recording`] — the pure part: one MCAP file (profile `ros2`), a channel per topic with
//!   message encoding `cdr`, and per message type a `ros2msg` schema holding its `.msg`
//!   definition and every type it uses ([`hetpatrol_msgs::definitions::schema`]). Foxglove,
//!   `mcap-ros2-support`, `rosbags` and `ros2 bag` read such a file without our message
//!   packages installed.
//! * [`ros`] (feature `ros`) — the `fleet_recorder` node: subscribes to every topic of the
//!   suite for the fleet of its params file and writes each message as it arrives, with the
//!   time it arrived as log time and its publisher's source timestamp as publish time.
//!
//! Messages are recorded as the CDR of the message the node decoded, re-encoded. For the
//! suite's types that is the bytes sent, padding aside; a message that does not decode is
//! counted, not recorded.
#![warn(missing_docs)]
#![cfg_attr(test, allow(clippy::unwrap_used))]

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};

#[cfg(feature = "ros")]
pub mod ros;

/// Why a recording failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RecordError {
    /// The file could not be created.
    #[error("creating {path}: {source}")]
    Create {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A message type with no definition to make its schema from.
    #[error(transparent)]
    Schema(#[from] hetpatrol_msgs::MsgError),
    /// Writing the MCAP records.
    #[error("writing the recording: {0}")]
    Mcap(#[from] mcap::McapError),
}

/// Messages recorded per topic.
pub type Counts = BTreeMap<String, u64>;

/// An MCAP file being written.
pub struct Recording<W: Write + Seek> {
    writer: mcap::Writer<W>,
    schemas: BTreeMap<String, u16>,
    channels: BTreeMap<String, (u16, u32)>,
    counts: Counts,
}

impl Recording<BufWriter<File>> {
    /// Creates (or truncates) `path`.
    ///
    /// # Errors
    /// [`RecordError::Create`], [`RecordError::Mcap`].
    pub fn create(path: &Path) -> Result<Self, RecordError> {
        let file = File::create(path).map_err(|source| RecordError::Create {
            path: path.to_owned(),
            source,
        })?;
        Recording::new(BufWriter::new(file))
    }
}

impl<W: Write + Seek> Recording<W> {
    /// A recording into `w`.
    ///
    /// # Errors
    /// [`RecordError::Mcap`].
    pub fn new(w: W) -> Result<Self, RecordError> {
        let writer = mcap::WriteOptions::new()
            .profile("ros2")
            .library(concat!("hetpatrol ", env!("CARGO_PKG_VERSION")))
            .compression(None)
            .create(w)?;
        Ok(Recording {
            writer,
            schemas: BTreeMap::new(),
            channels: BTreeMap::new(),
            counts: Counts::new(),
        })
    }

    /// Records one message of `topic`, of ROS type `type_name` (`pkg/msg/Type`), as its CDR
    /// payload (encapsulation header included); times in nanoseconds since the epoch.
    ///
    /// # Errors
    /// [`RecordError::Schema`] for a type without a definition, [`RecordError::Mcap`].
    pub fn write(
        &mut self,
        topic: &str,
        type_name: &str,
        log_time_ns: u64,
        publish_time_ns: u64,
        cdr: &[u8],
    ) -> Result<(), RecordError> {
        let channel = match self.channels.get_mut(topic) {
            Some(c) => c,
            None => {
                let schema = match self.schemas.get(type_name) {
                    Some(&id) => id,
                    None => {
                        let text = hetpatrol_msgs::definitions::schema(type_name)?;
                        let id = self
                            .writer
                            .add_schema(type_name, "ros2msg", text.as_bytes())?;
                        self.schemas.insert(type_name.to_owned(), id);
                        id
                    }
                };
                let id = self
                    .writer
                    .add_channel(schema, topic, "cdr", &BTreeMap::new())?;
                self.channels.entry(topic.to_owned()).or_insert((id, 0))
            }
        };
        channel.1 += 1;
        let header = mcap::records::MessageHeader {
            channel_id: channel.0,
            sequence: channel.1,
            log_time: log_time_ns,
            publish_time: publish_time_ns,
        };
        self.writer.write_to_known_channel(&header, cdr)?;
        *self.counts.entry(topic.to_owned()).or_insert(0) += 1;
        Ok(())
    }

    /// Messages so far, per topic.
    pub fn counts(&self) -> &Counts {
        &self.counts
    }

    /// Writes the summary (statistics, indexes) and the footer; the messages per topic.
    ///
    /// # Errors
    /// [`RecordError::Mcap`].
    pub fn finish(mut self) -> Result<Counts, RecordError> {
        self.writer.finish()?;
        Ok(self.counts)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hetpatrol_msgs::std_msgs::Float32MultiArray;

    #[test]
    fn writes_channels_schemas_and_messages_a_reader_finds() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.mcap");
        let mut rec = Recording::create(&path).unwrap();
        let grid = Float32MultiArray::grid(1, 2, vec![0.25, 0.5]).unwrap();
        let cdr = hetpatrol_shell_free_cdr(&grid);
        for t in [10, 20] {
            rec.write(
                "/importance_estimate",
                "std_msgs/msg/Float32MultiArray",
                t,
                t - 1,
                &cdr,
            )
            .unwrap();
        }
        rec.write(
            "/idleness/asv",
            "std_msgs/msg/Float32MultiArray",
            30,
            30,
            &cdr,
        )
        .unwrap();
        let counts = rec.finish().unwrap();
        assert_eq!(counts["/importance_estimate"], 2);
        let bytes = std::fs::read(&path).unwrap();
        let messages: Vec<_> = mcap::MessageStream::new(&bytes)
            .unwrap()
            .map(Result::unwrap)
            .collect();
        assert_eq!(messages.len(), 3);
        let m = &messages[1];
        assert_eq!(m.channel.topic, "/importance_estimate");
        assert_eq!(m.channel.message_encoding, "cdr");
        let schema = m.channel.schema.as_ref().unwrap();
        assert_eq!(schema.name, "std_msgs/msg/Float32MultiArray");
        assert_eq!(schema.encoding, "ros2msg");
        assert!(std::str::from_utf8(&schema.data)
            .unwrap()
            .contains("MSG: std_msgs/MultiArrayDimension"));
        assert_eq!((m.sequence, m.log_time, m.publish_time), (2, 20, 19));
        assert_eq!(&*m.data, &cdr[..]);
        // One schema for the two channels of one type.
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        assert_eq!(summary.schemas.len(), 1);
        assert_eq!(summary.channels.len(), 2);
        assert_eq!(summary.stats.unwrap().message_count, 3);
    }

    #[test]
    fn refuses_a_type_without_a_definition() {
        let mut rec = Recording::new(std::io::Cursor::new(Vec::new())).unwrap();
        let e = rec
            .write("/chatter", "std_msgs/msg/String", 1, 1, &[0, 1, 0, 0])
            .unwrap_err();
        assert!(e.to_string().contains("std_msgs/String"), "{e}");
    }

    /// Some bytes standing for a payload: the recording does not look inside.
    fn hetpatrol_shell_free_cdr(g: &Float32MultiArray) -> Vec<u8> {
        let mut v = vec![0, 1, 0, 0];
        v.extend(g.data.iter().flat_map(|f| f.to_le_bytes()));
        v
    }
}
