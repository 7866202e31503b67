//! Shared by the conformance tests: decode a whole file and summarise it.
#![allow(dead_code)] // each test uses a part

use flowgrasp_engine::Event;
use flowgrasp_formats::format::{self, Options};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

pub fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

/// Count, ON count, first and last event, sha256 over `t,x,y,p\n` lines.
#[derive(Debug, PartialEq, Eq)]
pub struct Summary {
    pub events: u64,
    pub on: u64,
    pub first: (u64, u16, u16, bool),
    pub last: (u64, u16, u16, bool),
    pub sha256: String,
}

pub fn read_all(path: &Path, format_name: &str, options: &Options) -> Vec<Event> {
    let mut reader = format::open(path, format_name, options).unwrap();
    let mut events = Vec::new();
    while reader.read(&mut events, 10_000).unwrap() {}
    events
}

/// Reads until the end or an error: (events, error message).
pub fn read(path: &Path, format_name: &str, options: &Options) -> (Vec<Event>, Option<String>) {
    let mut reader = match format::open(path, format_name, options) {
        Ok(r) => r,
        Err(e) => return (Vec::new(), Some(e.message().to_string())),
    };
    let mut events = Vec::new();
    loop {
        match reader.read(&mut events, 1000) {
            Ok(true) => {}
            Ok(false) => return (events, None),
            Err(e) => return (events, Some(e.message().to_string())),
        }
    }
}

pub fn summarise(events: &[Event]) -> Summary {
    let mut hash = Sha256::new();
    for e in events {
        hash.update(format!("{},{},{},{}\n", e.t, e.x, e.y, e.polarity as u8));
    }
    let tuple = |e: &Event| (e.t, e.x, e.y, e.polarity);
    Summary {
        events: events.len() as u64,
        on: events.iter().filter(|e| e.polarity).count() as u64,
        first: tuple(&events[0]),
        last: tuple(events.last().unwrap()),
        sha256: hash.finalize().iter().map(|b| format!("{b:02x}")).collect(),
    }
}
