//! ROS 2 bags: a bag directory (with `metadata.yaml`) or one of its storage files, `.db3`
//! (see [`crate::db3`]) or `.mcap` (see [`crate::mcap`]). Messages are CDR.
//! A bag split into several files is read file after file, in the order `metadata.yaml` lists.

use crate::bag::{Message, MessageSource, Topic};
use crate::ros_msgs::Wire;
use flowgrasp_engine::OpError;
use std::path::{Path, PathBuf};

pub use crate::db3::SQLITE_MAGIC;

/// The storage files of a ROS 2 bag given as a directory or a file.
pub fn storage_files(path: &Path) -> Result<Vec<PathBuf>, OpError> {
    if !path.is_dir() {
        return Ok(vec![path.to_path_buf()]);
    }
    let metadata = path.join("metadata.yaml");
    let mut files = Vec::new();
    if let Ok(text) = std::fs::read_to_string(&metadata) {
        // `relative_file_paths:` followed by `- name` lines (the only part needed here).
        let mut in_list = false;
        for line in text.lines() {
            let trimmed = line.trim();
            if trimmed.starts_with("relative_file_paths:") {
                in_list = true;
            } else if in_list {
                match trimmed.strip_prefix("- ") {
                    Some(name) => files.push(path.join(name.trim().trim_matches(['\'', '"']))),
                    None => in_list = false,
                }
            }
        }
    }
    if files.is_empty() {
        let entries = std::fs::read_dir(path)
            .map_err(|e| OpError::new(format!("{}: cannot list: {e}", path.display())))?;
        files = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "db3" || x == "mcap"))
            .collect();
        files.sort();
    }
    if files.is_empty() {
        return Err(OpError::new(format!(
            "{}: no .db3 or .mcap file in this bag directory",
            path.display()
        )));
    }
    Ok(files)
}

/// Opens one storage file by its magic bytes.
fn open_file(path: &Path) -> Result<Box<dyn MessageSource>, OpError> {
    let mut head = [0u8; 16];
    let n = std::fs::File::open(path)
        .and_then(|mut f| std::io::Read::read(&mut f, &mut head))
        .map_err(|e| OpError::new(format!("{}: cannot open: {e}", path.display())))?;
    if head[..n].starts_with(SQLITE_MAGIC) {
        Ok(Box::new(crate::db3::Db3::open(path)?))
    } else if head[..n].starts_with(crate::mcap::MAGIC) {
        Ok(Box::new(crate::mcap::Mcap::open(path)?))
    } else {
        Err(OpError::new(format!(
            "{}: bad magic: neither a rosbag2 sqlite3 (.db3) nor an MCAP file",
            path.display()
        )))
    }
}

/// A ROS 2 bag of one or more storage files, as one stream of messages.
pub struct Bag2 {
    name: String,
    files: Vec<PathBuf>,
    current: Box<dyn MessageSource>,
    index: usize,
    /// Topic names and types selected (files may number topics differently).
    selected: Option<Vec<(String, String)>>,
    /// Messages of the files before the current one.
    offset: u64,
    /// Messages naming no topic in the files before the current one.
    without_topic: u64,
    /// The first damage found past the messages of a file before the current one.
    earlier_damage: Option<String>,
}

impl Bag2 {
    pub fn open(path: &Path) -> Result<Bag2, OpError> {
        let files = storage_files(path)?;
        let current = open_file(&files[0])?;
        Ok(Bag2 {
            name: path.display().to_string(),
            files,
            current,
            index: 0,
            selected: None,
            offset: 0,
            without_topic: 0,
            earlier_damage: None,
        })
    }

    fn apply_selection(&mut self) {
        if let Some(selected) = &self.selected {
            let indices: Vec<usize> = (self.current.topics().iter().enumerate())
                .filter(|(_, t)| {
                    selected
                        .iter()
                        .any(|(n, ty)| *n == t.name && *ty == t.msg_type)
                })
                .map(|(i, _)| i)
                .collect();
            self.current.select(&indices);
        }
    }
}

impl MessageSource for Bag2 {
    fn name(&self) -> &str {
        if self.files.len() == 1 {
            self.current.name()
        } else {
            &self.name
        }
    }

    fn wire(&self) -> Wire {
        Wire::Cdr
    }

    fn topics(&self) -> &[Topic] {
        self.current.topics()
    }

    fn select(&mut self, topics: &[usize]) {
        let all = self.current.topics();
        self.selected = Some(
            topics
                .iter()
                .filter_map(|i| all.get(*i))
                .map(|t| (t.name.clone(), t.msg_type.clone()))
                .collect(),
        );
        self.apply_selection();
    }

    fn next(&mut self) -> Result<Option<Message>, OpError> {
        loop {
            if let Some(mut message) = self.current.next()? {
                message.number += self.offset;
                return Ok(Some(message));
            }
            if self.index + 1 >= self.files.len() {
                return Ok(None);
            }
            self.index += 1;
            self.offset += 1 << 40; // message numbers of the next file, distinct from the last
            self.without_topic += self.current.messages_without_topic();
            if self.earlier_damage.is_none() {
                self.earlier_damage = self.current.damage();
            }
            self.current = open_file(&self.files[self.index])?;
            self.apply_selection();
        }
    }

    fn data(&self) -> &[u8] {
        self.current.data()
    }

    fn damage(&self) -> Option<String> {
        self.earlier_damage
            .clone()
            .or_else(|| self.current.damage())
    }

    fn messages_without_topic(&self) -> u64 {
        self.without_topic + self.current.messages_without_topic()
    }
}

/// The `rosbag2` format: events from a ROS 2 bag (directory, `.db3` or `.mcap`).
pub fn format() -> crate::format::Format {
    crate::format::Format {
        name: "rosbag2",
        source: "replay.rosbag2",
        doc: "ROS 2 bag (directory, .db3 or .mcap): events of an event_camera_msgs/EventPacket (evt3, mono) or dvs_msgs/EventArray topic",
        extensions: &["db3", "mcap"],
        sniff: |head| head.starts_with(SQLITE_MAGIC) || head.starts_with(crate::mcap::MAGIC),
        open: |path, options| {
            let bag = Bag2::open(path)?;
            Ok(Box::new(crate::bag_events::BagEventReader::new(
                Box::new(bag),
                options,
            )?))
        },
        create: None,
        params: crate::bag_events::params,
    }
}

/// Whether a directory is a ROS 2 bag (for `format: auto` on a directory).
pub fn is_bag_dir(path: &Path) -> bool {
    path.is_dir() && storage_files(path).is_ok()
}
