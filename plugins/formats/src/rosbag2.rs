//! ROS 2 bags: a bag directory (with `metadata.yaml`) or one of its storage files, `.db3`
//! (rosbag2 sqlite3 storage: tables `topics(id, name, type, serialization_format)` and
//! `messages(id, topic_id, timestamp, data)`) or `.mcap` (see [`crate::mcap`]). Messages are CDR.
//! A bag split into several files is read file after file, in the order `metadata.yaml` lists.

use crate::bag::{Message, MessageSource, Topic, normalise_type};
use crate::ros_msgs::Wire;
use flowgrasp_engine::OpError;
use std::path::{Path, PathBuf};

pub const SQLITE_MAGIC: &[u8] = b"SQLite format 3\0";

/// Rows fetched from sqlite per query: bounds memory while streaming.
const PAGE: i64 = 64;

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
        Ok(Box::new(Db3::open(path)?))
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
            self.current = open_file(&self.files[self.index])?;
            self.apply_selection();
        }
    }

    fn data(&self) -> &[u8] {
        self.current.data()
    }
}

/// A rosbag2 sqlite3 storage file.
pub struct Db3 {
    name: String,
    db: rusqlite::Connection,
    topics: Vec<Topic>,
    /// Topic ids of `topics`.
    ids: Vec<i64>,
    selected: Vec<i64>,
    page: std::collections::VecDeque<(i64, usize, i64, Vec<u8>)>,
    last_id: i64,
    current: Vec<u8>,
    exhausted: bool,
}

impl Db3 {
    pub fn open(path: &Path) -> Result<Db3, OpError> {
        let name = path.display().to_string();
        let err = |e: rusqlite::Error| OpError::new(format!("{name}: sqlite: {e}"));
        let db =
            rusqlite::Connection::open_with_flags(path, rusqlite::OpenFlags::SQLITE_OPEN_READ_ONLY)
                .map_err(err)?;
        let mut topics = Vec::new();
        let mut ids = Vec::new();
        {
            let mut stmt = db
                .prepare("SELECT id, name, type, serialization_format FROM topics ORDER BY id")
                .map_err(err)?;
            let rows = stmt
                .query_map([], |r| {
                    Ok((
                        r.get::<_, i64>(0)?,
                        r.get::<_, String>(1)?,
                        r.get::<_, String>(2)?,
                        r.get::<_, String>(3)?,
                    ))
                })
                .map_err(err)?;
            for row in rows {
                let (id, topic, msg_type, serialization) = row.map_err(err)?;
                // Only CDR topics can be decoded; others are listed under their format.
                let mut msg_type = normalise_type(&msg_type);
                if serialization != "cdr" {
                    msg_type = format!("{msg_type} ({serialization})");
                }
                ids.push(id);
                topics.push(Topic {
                    name: topic,
                    msg_type,
                    // Not counted: a count would read the whole table at open.
                    messages: None,
                });
            }
        }
        let selected = ids.clone();
        Ok(Db3 {
            name,
            db,
            topics,
            ids,
            selected,
            page: Default::default(),
            last_id: i64::MIN,
            current: Vec::new(),
            exhausted: false,
        })
    }

    fn fetch_page(&mut self) -> Result<(), OpError> {
        if self.selected.is_empty() {
            self.exhausted = true;
            return Ok(());
        }
        let list = self
            .selected
            .iter()
            .map(|id| id.to_string())
            .collect::<Vec<_>>()
            .join(",");
        let sql = format!(
            "SELECT id, topic_id, timestamp, data FROM messages WHERE id > ?1 AND topic_id IN ({list}) ORDER BY id LIMIT {PAGE}"
        );
        let name = &self.name;
        let err = |e: rusqlite::Error| OpError::new(format!("{name}: sqlite: {e}"));
        let mut stmt = self.db.prepare_cached(&sql).map_err(err)?;
        let rows = stmt
            .query_map([self.last_id], |r| {
                Ok((
                    r.get::<_, i64>(0)?,
                    r.get::<_, i64>(1)?,
                    r.get::<_, i64>(2)?,
                    r.get::<_, Vec<u8>>(3)?,
                ))
            })
            .map_err(err)?;
        let mut n = 0;
        for row in rows {
            let (id, topic_id, timestamp, data) = row.map_err(err)?;
            let topic = self.ids.iter().position(|t| *t == topic_id).unwrap_or(0);
            self.page.push_back((id, topic, timestamp, data));
            self.last_id = id;
            n += 1;
        }
        self.exhausted = n < PAGE;
        Ok(())
    }
}

impl MessageSource for Db3 {
    fn name(&self) -> &str {
        &self.name
    }

    fn wire(&self) -> Wire {
        Wire::Cdr
    }

    fn topics(&self) -> &[Topic] {
        &self.topics
    }

    fn select(&mut self, topics: &[usize]) {
        self.selected = topics
            .iter()
            .filter_map(|i| self.ids.get(*i).copied())
            .collect();
    }

    fn data(&self) -> &[u8] {
        &self.current
    }

    fn next(&mut self) -> Result<Option<Message>, OpError> {
        if self.page.is_empty() && !self.exhausted {
            self.fetch_page()?;
        }
        let Some((id, topic, timestamp, data)) = self.page.pop_front() else {
            return Ok(None);
        };
        self.current = data;
        // Message numbers are the rows' ids (1-based in rosbag2), as a sqlite user sees them.
        Ok(Some(Message {
            topic,
            number: id as u64,
            log_time_ns: timestamp.max(0) as u64,
        }))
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
