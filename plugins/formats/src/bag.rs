//! What the bag readers (ROS 1 `.bag`, ROS 2 `.db3` and `.mcap`) have in common: topics, a
//! stream of serialised messages in recording order, and the choice of a topic.

use crate::ros_msgs::Wire;
use flowgrasp_engine::OpError;

/// A topic of a bag and its message type, normalised to `package/Name` (ROS 2 `pkg/msg/Name`
/// becomes `pkg/Name`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Topic {
    pub name: String,
    pub msg_type: String,
    /// Messages on the topic, when the bag's index says.
    pub messages: Option<u64>,
}

pub fn normalise_type(msg_type: &str) -> String {
    msg_type.replace("/msg/", "/")
}

/// One message; its bytes are [`MessageSource::data`] until the next call of `next`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Message {
    /// Index into [`MessageSource::topics`].
    pub topic: usize,
    /// 0-based number of the message in the bag, in reading order (all topics).
    pub number: u64,
    /// Receive time stamped by the recorder, ns.
    pub log_time_ns: u64,
}

/// A bag as a stream of messages of the selected topics.
pub trait MessageSource {
    fn name(&self) -> &str;
    fn wire(&self) -> Wire;
    /// Every topic known so far (all of them for indexed bags).
    fn topics(&self) -> &[Topic];
    /// Restricts the stream to these topics (indices into `topics`).
    fn select(&mut self, topics: &[usize]);
    /// Moves to the next message of a selected topic, or returns `None` at the end.
    fn next(&mut self) -> Result<Option<Message>, OpError>;
    /// The serialised bytes of the message `next` returned last.
    fn data(&self) -> &[u8];
    /// Damage found while opening (a cut or corrupt index, summary or record), naming its
    /// byte offset. Where it lies past the messages, the stream still ends cleanly and the
    /// event reader warns with it; damage among the messages ends the stream with an error.
    fn damage(&self) -> Option<String> {
        None
    }
    /// Messages left out of the stream so far because they name no topic of the bag.
    fn messages_without_topic(&self) -> u64 {
        0
    }
}

/// The message types that carry events.
pub const EVENT_TYPES: &[&str] = &["event_camera_msgs/EventPacket", "dvs_msgs/EventArray"];

/// `name (type), ...` of every topic known so far, for error lines.
pub fn topic_list(source: &dyn MessageSource) -> String {
    let topics = source.topics();
    if topics.is_empty() {
        return "none".to_owned();
    }
    topics
        .iter()
        .map(|t| format!("{} ({})", t.name, t.msg_type))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The topic named `wanted`, or the first topic of one of `types`.
pub fn choose_topic(
    source: &dyn MessageSource,
    wanted: Option<&str>,
    types: &[&str],
    what: &str,
) -> Result<usize, OpError> {
    let topics = source.topics();
    let listing = || topic_list(source);
    match wanted.filter(|w| !w.is_empty()) {
        Some(name) => {
            let index = topics.iter().position(|t| t.name == name).ok_or_else(|| {
                OpError::new(format!(
                    "{}: no topic '{name}' (topics: {})",
                    source.name(),
                    listing()
                ))
            })?;
            if !types.contains(&topics[index].msg_type.as_str()) {
                return Err(OpError::new(format!(
                    "{}: topic '{name}' has type {}, not {what} ({})",
                    source.name(),
                    topics[index].msg_type,
                    types.join(" or ")
                )));
            }
            Ok(index)
        }
        None => topics
            .iter()
            .position(|t| types.contains(&t.msg_type.as_str()))
            .ok_or_else(|| {
                OpError::new(format!(
                    "{}: no topic of {what} ({}); topics: {}",
                    source.name(),
                    types.join(" or "),
                    listing()
                ))
            }),
    }
}

/// Opens a bag of any kind: a ROS 1 `.bag`, or a ROS 2 bag directory, `.db3` or `.mcap`.
pub fn open(path: &std::path::Path) -> Result<Box<dyn MessageSource>, OpError> {
    let mut head = [0u8; 16];
    let n = if path.is_dir() {
        0
    } else {
        std::fs::File::open(path)
            .and_then(|mut f| std::io::Read::read(&mut f, &mut head))
            .map_err(|e| OpError::new(format!("{}: cannot open: {e}", path.display())))?
    };
    if head[..n].starts_with(crate::rosbag1::MAGIC) {
        Ok(Box::new(crate::rosbag1::Bag1::open(path)?))
    } else {
        Ok(Box::new(crate::rosbag2::Bag2::open(path)?))
    }
}
