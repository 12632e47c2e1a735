//! An MCAP file as rosbag2 (Jazzy) and Foxglove open it: the `ros2` profile, each channel's
//! `ros2msg` schema (the type's definition with its dependencies) and `cdr` messages, its
//! `offered_qos_profiles` and `topic_type_hash` metadata, and the summary with statistics and
//! indexes that `ros2 bag info` reads unguarded.
//!
//! Written beside its path and moved into place when finished, so the file appears whole or not
//! at all; a recording cut short by Ctrl-C is finished on the way out (its summary written).

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use crate::keys::Qos;
use crate::types::{msgdef, rihs01};

/// Why a recording could not be written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum McapError {
    /// The path is no place for a recording (a folder, a device, one of the run's inputs).
    #[error("cannot record into {}: {why}", path.display())]
    Path {
        /// The path.
        path: PathBuf,
        /// Why not.
        why: String,
    },
    /// The file could not be made or moved into place.
    #[error("cannot write {}: {source}", path.display())]
    Io {
        /// The path.
        path: PathBuf,
        /// What the system said.
        #[source]
        source: std::io::Error,
    },
    /// The MCAP writer failed (a full disk).
    #[error("cannot write {}: {source}", path.display())]
    Mcap {
        /// The path.
        path: PathBuf,
        /// What the writer said.
        #[source]
        source: mcap::McapError,
    },
}

/// A recording being written.
pub struct McapFile {
    writer: Option<mcap::Writer<BufWriter<File>>>,
    temporary: Option<tempfile::TempPath>,
    path: PathBuf,
    channels: HashMap<String, u16>,
    sequence: u32,
    messages: u64,
    bytes: u64,
}

/// Whether `path` can take a recording: a new file, or a regular file to replace, in a folder
/// that exists.
pub fn check_path(path: &Path) -> Result<(), McapError> {
    let refuse = |why: String| McapError::Path {
        path: path.to_owned(),
        why,
    };
    if let Ok(meta) = std::fs::metadata(path)
        && !meta.is_file()
    {
        return Err(refuse(if meta.is_dir() {
            "it is a folder".into()
        } else {
            "it is no regular file (a FIFO, a socket or a device)".into()
        }));
    }
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if !dir.is_dir() {
        return Err(refuse(format!("no folder {}", dir.display())));
    }
    Ok(())
}

impl McapFile {
    /// Start a recording to go to `path` (checked with [`check_path`]).
    pub fn create(path: &Path) -> Result<McapFile, McapError> {
        check_path(path)?;
        let io = |source| McapError::Io {
            path: path.to_owned(),
            source,
        };
        let dir = path
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        let name = path
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        let tmp = tempfile::Builder::new()
            .prefix(&format!(".{name}."))
            .suffix(".part")
            .tempfile_in(dir)
            .map_err(io)?;
        // A recording is the user's to read (0644), not the temporary's private 0600.
        {
            use std::os::unix::fs::PermissionsExt;
            tmp.as_file()
                .set_permissions(std::fs::Permissions::from_mode(0o644))
                .map_err(io)?;
        }
        let (file, temporary) = tmp.into_parts();
        let options = mcap::WriteOptions::new().profile("ros2").compression(None);
        let writer = options
            .create(BufWriter::new(file))
            .map_err(|source| McapError::Mcap {
                path: path.to_owned(),
                source,
            })?;
        Ok(McapFile {
            writer: Some(writer),
            temporary: Some(temporary),
            path: path.to_owned(),
            channels: HashMap::new(),
            sequence: 0,
            messages: 0,
            bytes: 0,
        })
    }

    fn failed(&self, source: mcap::McapError) -> McapError {
        McapError::Mcap {
            path: self.path.clone(),
            source,
        }
    }

    /// The channel of `topic` (fully qualified) carrying `ty` with `qos`, added on first use.
    pub fn channel(&mut self, topic: &str, ty: &'static str, qos: Qos) -> Result<u16, McapError> {
        if let Some(&id) = self.channels.get(topic) {
            return Ok(id);
        }
        let Some(writer) = self.writer.as_mut() else {
            return Err(McapError::Path {
                path: self.path.clone(),
                why: "the recording is finished".into(),
            });
        };
        let added = writer
            .add_schema(ty, "ros2msg", msgdef(ty).as_bytes())
            .and_then(|schema| {
                let metadata = BTreeMap::from([
                    ("offered_qos_profiles".to_owned(), qos.yaml()),
                    ("topic_type_hash".to_owned(), rihs01(ty)),
                ]);
                writer.add_channel(schema, topic, "cdr", &metadata)
            });
        let id = added.map_err(|e| self.failed(e))?;
        self.channels.insert(topic.to_owned(), id);
        Ok(id)
    }

    /// `cdr` on `channel` at `log_ns` (ns since the UNIX epoch: the run's clock).
    pub fn write(&mut self, channel: u16, log_ns: u64, cdr: &[u8]) -> Result<(), McapError> {
        self.sequence = self.sequence.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: self.sequence,
            log_time: log_ns,
            publish_time: log_ns,
        };
        let Some(writer) = self.writer.as_mut() else {
            return Ok(());
        };
        let written = writer.write_to_known_channel(&header, cdr);
        written.map_err(|e| self.failed(e))?;
        self.messages += 1;
        self.bytes += cdr.len() as u64;
        Ok(())
    }

    /// Messages written so far, and their bytes.
    pub fn written(&self) -> (u64, u64) {
        (self.messages, self.bytes)
    }

    /// Write the summary and move the file into place; its path.
    pub fn finish(mut self) -> Result<PathBuf, McapError> {
        self.close()?;
        Ok(self.path.clone())
    }

    fn close(&mut self) -> Result<(), McapError> {
        let Some(mut writer) = self.writer.take() else {
            return Ok(());
        };
        writer.finish().map_err(|e| self.failed(e))?;
        drop(writer);
        if let Some(tmp) = self.temporary.take() {
            tmp.persist(&self.path).map_err(|e| McapError::Io {
                path: self.path.clone(),
                source: e.error,
            })?;
        }
        Ok(())
    }
}

/// A recording dropped unfinished (a panic on the way) is finished all the same: a readable
/// file beats a half-written one.
impl Drop for McapFile {
    fn drop(&mut self) {
        if let Err(e) = self.close() {
            tracing::warn!("{e}");
        }
    }
}
