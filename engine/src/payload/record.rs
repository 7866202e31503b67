//! Generic JSON records: metrics, counts and logs that sinks can write.

use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// A JSON value. It serialises as JSON for human-readable formats and as a JSON string for
/// binary ones (timely's bincode exchange cannot carry a self-describing `Value`).
#[derive(Clone, Debug, PartialEq)]
pub struct Record(pub serde_json::Value);

impl Record {
    pub fn new(value: serde_json::Value) -> Self {
        Record(value)
    }
}

impl From<serde_json::Value> for Record {
    fn from(value: serde_json::Value) -> Self {
        Record(value)
    }
}

impl Serialize for Record {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        if serializer.is_human_readable() {
            self.0.serialize(serializer)
        } else {
            serializer.serialize_str(&self.0.to_string())
        }
    }
}

impl<'de> Deserialize<'de> for Record {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        if deserializer.is_human_readable() {
            serde_json::Value::deserialize(deserializer).map(Record)
        } else {
            let text = String::deserialize(deserializer)?;
            serde_json::from_str(&text)
                .map(Record)
                .map_err(serde::de::Error::custom)
        }
    }
}
