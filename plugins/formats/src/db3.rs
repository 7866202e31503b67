//! The rosbag2 sqlite3 storage file (`.db3`): tables `topics(id, name, type,
//! serialization_format)` and `messages(id, topic_id, timestamp, data)`; messages are CDR.

use crate::bag::{Message, MessageSource, Topic, normalise_type};
use crate::ros_msgs::Wire;
use flowgrasp_engine::OpError;
use std::path::{Path, PathBuf};

pub const SQLITE_MAGIC: &[u8] = b"SQLite format 3\0";

/// Rows fetched from sqlite per query: bounds memory while streaming.
const PAGE: i64 = 64;

/// A rosbag2 sqlite3 storage file, read row by row in id (rowid) order: a damaged page then
/// ends the stream after every row before it, where ordering by timestamp would sort the
/// whole table first and fail before the first row. The time order that rosbag2 replays in
/// is checked instead, per selected topic.
pub struct Db3 {
    name: String,
    db: rusqlite::Connection,
    /// What `db` reads when the file is cut inside a page (dropped after `db`).
    _whole_pages: Option<TempCopy>,
    topics: Vec<Topic>,
    /// Topic ids of `topics`.
    ids: Vec<i64>,
    selected: Vec<i64>,
    page: std::collections::VecDeque<(i64, usize, i64, Vec<u8>)>,
    last_id: i64,
    current: Vec<u8>,
    exhausted: bool,
    /// The error that ended the last page, returned once its rows are read.
    failed: Option<OpError>,
    /// The last selected message per topic: (id, timestamp), for the time order check.
    last_time: Vec<Option<(i64, i64)>>,
    without_topic: u64,
    /// How the file is shorter than its header declares, as `byte offset N: ...`.
    truncation: Option<String>,
}

/// Whether the sqlite header (https://sqlite.org/fileformat.html, "The Database Header")
/// declares more pages than the file holds.
fn sqlite_truncation(path: &Path) -> Option<Truncation> {
    let mut file = std::fs::File::open(path).ok()?;
    let file_len = file.metadata().ok()?.len();
    let mut head = [0u8; 100];
    std::io::Read::read_exact(&mut file, &mut head).ok()?;
    let be32 = |at: usize| u32::from_be_bytes([head[at], head[at + 1], head[at + 2], head[at + 3]]);
    let page_size = match u16::from_be_bytes([head[16], head[17]]) {
        1 => 65_536,
        n => n as u64,
    };
    // The page count is valid only while "version-valid-for" matches the change counter.
    let pages = be32(28) as u64;
    if be32(92) != be32(24) || pages == 0 {
        return None;
    }
    (file_len < pages * page_size).then_some(Truncation {
        file_len,
        pages,
        page_size,
    })
}

/// A sqlite file shorter than its header declares.
struct Truncation {
    file_len: u64,
    pages: u64,
    page_size: u64,
}

impl Truncation {
    /// `byte offset N: truncated file: ...`, for error lines.
    fn describe(&self) -> String {
        let (len, pages, size) = (self.file_len, self.pages, self.page_size);
        format!(
            "byte offset {len}: truncated file: {len} of the {} bytes its header declares ({pages} pages of {size})",
            pages * size
        )
    }

    /// The file's whole pages copied to a temporary file, when the cut leaves a part page:
    /// sqlite reads a part page as if zeros followed (os_unix.c zero-fills a short read and
    /// the pager accepts it), which would hand out rows with zeroed bytes. Past the whole
    /// pages, sqlite reports a malformed image instead.
    fn whole_pages(&self, path: &Path) -> std::io::Result<Option<TempCopy>> {
        let whole = self.file_len / self.page_size * self.page_size;
        if whole == self.file_len {
            return Ok(None);
        }
        static COPIES: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let n = COPIES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let copy = TempCopy(std::env::temp_dir().join(format!(
            "flowgrasp-{}-{n}-whole-pages.db3",
            std::process::id()
        )));
        let mut to = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&copy.0)?;
        let from = std::fs::File::open(path)?;
        std::io::copy(&mut std::io::Read::take(from, whole), &mut to)?;
        Ok(Some(copy))
    }
}

/// A temporary file, removed on drop.
struct TempCopy(PathBuf);

impl Drop for TempCopy {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

impl Db3 {
    pub fn open(path: &Path) -> Result<Db3, OpError> {
        let name = path.display().to_string();
        let cut = sqlite_truncation(path);
        let truncation = cut.as_ref().map(Truncation::describe);
        let prefix = truncation
            .as_ref()
            .map_or(String::new(), |t| format!("{t}; "));
        let err = |e: rusqlite::Error| OpError::new(format!("{name}: {prefix}sqlite: {e}"));
        let whole_pages = match &cut {
            Some(cut) => cut.whole_pages(path).map_err(|e| {
                OpError::new(format!("{name}: {prefix}cannot copy its whole pages: {e}"))
            })?,
            None => None,
        };
        let read = whole_pages.as_ref().map_or(path, |c| c.0.as_path());
        let db =
            rusqlite::Connection::open_with_flags(read, rusqlite::OpenFlags::SQLITE_OPEN_READ_ONLY)
                .map_err(err)?;
        if truncation.is_some() {
            // sqlite refuses a file shorter than its header's page count unless the schema is
            // writable (btree.c, lockBtree); the connection stays read-only, and reading
            // then stops at the first page past the cut.
            db.pragma_update(None, "writable_schema", true)
                .map_err(err)?;
        }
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
            _whole_pages: whole_pages,
            last_time: vec![None; topics.len()],
            topics,
            ids,
            selected,
            page: Default::default(),
            last_id: i64::MIN,
            current: Vec::new(),
            exhausted: false,
            failed: None,
            without_topic: 0,
            truncation,
        })
    }

    /// Queues the next rows of the selected topics; an error ends the stream after them.
    fn fetch_page(&mut self) {
        if self.selected.is_empty() {
            self.exhausted = true;
            return;
        }
        if let Err(e) = self.fetch_rows() {
            let prefix = self
                .truncation
                .as_ref()
                .map_or(String::new(), |t| format!("{t}; "));
            let after = match self.last_id {
                i64::MIN => "before the first message".to_owned(),
                id => format!("after message id {id}"),
            };
            let what = match e {
                Fetch::Sqlite(e) => format!("sqlite: {e} {after}"),
                Fetch::Order(what) => what,
            };
            self.failed = Some(OpError::new(format!("{}: {prefix}{what}", self.name)));
            self.exhausted = true;
        }
    }

    fn fetch_rows(&mut self) -> Result<(), Fetch> {
        let list = self
            .selected
            .iter()
            .map(|id| id.to_string())
            .collect::<Vec<_>>()
            .join(",");
        // Every row, so that rows naming no topic are counted; the data of the selected only.
        let sql = format!(
            "SELECT id, topic_id, timestamp, CASE WHEN topic_id IN ({list}) THEN data END FROM messages WHERE id > ?1 ORDER BY id LIMIT {PAGE}"
        );
        let mut stmt = self.db.prepare_cached(&sql).map_err(Fetch::Sqlite)?;
        let mut rows = stmt.query([self.last_id]).map_err(Fetch::Sqlite)?;
        let mut n = 0;
        while let Some(row) = rows.next().map_err(Fetch::Sqlite)? {
            let (id, topic_id, timestamp) = (|| {
                Ok::<_, rusqlite::Error>((
                    row.get::<_, i64>(0)?,
                    row.get::<_, i64>(1)?,
                    row.get::<_, i64>(2)?,
                ))
            })()
            .map_err(Fetch::Sqlite)?;
            let data: Option<Vec<u8>> = row.get(3).map_err(Fetch::Sqlite)?;
            n += 1;
            let Some(topic) = self.ids.iter().position(|t| *t == topic_id) else {
                self.without_topic += 1;
                self.last_id = id;
                continue;
            };
            if let Some(data) = data {
                if let Some((before, time)) = self.last_time[topic].filter(|(_, t)| timestamp < *t)
                {
                    return Err(Fetch::Order(format!(
                        "message id {id} on {} has timestamp {timestamp} ns, before message id {before}'s {time} ns: messages out of time order are not supported",
                        self.topics[topic].name
                    )));
                }
                self.last_time[topic] = Some((id, timestamp));
                self.page.push_back((id, topic, timestamp, data));
            }
            self.last_id = id;
        }
        self.exhausted = n < PAGE;
        Ok(())
    }
}

/// Why reading rows stopped.
enum Fetch {
    Sqlite(rusqlite::Error),
    Order(String),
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

    fn damage(&self) -> Option<String> {
        self.truncation
            .as_ref()
            .map(|t| format!("{}: {t}", self.name))
    }

    fn messages_without_topic(&self) -> u64 {
        self.without_topic
    }

    fn next(&mut self) -> Result<Option<Message>, OpError> {
        while self.page.is_empty() && !self.exhausted {
            self.fetch_page();
        }
        let Some((id, topic, timestamp, data)) = self.page.pop_front() else {
            return match self.failed.take() {
                Some(e) => Err(e),
                None => Ok(None),
            };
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
