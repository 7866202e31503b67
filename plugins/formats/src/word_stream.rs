//! Streaming file reader for word-oriented event encodings (EVT 2.0, EVT 3.0): reads the file
//! in 1 MiB blocks and feeds whole words to a [`WordDecoder`], keeping byte offsets for errors.

use flowgrasp_engine::replay::{Anomalies, Anomaly, EventReader};
use flowgrasp_engine::{Event, OpError, Resolution};
use std::io::Read;

const BLOCK: usize = 1 << 20;

/// A decoding fault: where (byte offset in the slice given to `decode`), what, and its kind
/// (counted when skipped).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Fault {
    pub at: usize,
    pub what: String,
    pub kind: Anomaly,
}

/// A stateful decoder of a stream of fixed-size little-endian words.
pub trait WordDecoder {
    /// Bytes per word.
    const WORD: usize;

    /// Decodes whole words from `bytes` into `out` until the input is used up or `out.len()`
    /// reaches `limit` (checked between words). Returns the bytes consumed. On a fault,
    /// `out` holds the events of the words before it and `Fault::at` is the bad word's offset.
    fn decode(&mut self, bytes: &[u8], out: &mut Vec<Event>, limit: usize) -> Result<usize, Fault>;

    /// The number of words a skipped fault spans (the bad word, or a whole multi-word event).
    fn skip_len(&self) -> usize {
        Self::WORD
    }
}

/// What to do with a corrupt word: stop with an error, or skip it and count it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OnError {
    Fail,
    Skip,
}

impl OnError {
    pub fn from_options(options: &crate::format::Options) -> Result<OnError, OpError> {
        match options.get("on_error").and_then(|v| v.as_str()) {
            None | Some("fail") => Ok(OnError::Fail),
            Some("skip") => Ok(OnError::Skip),
            Some(other) => Err(OpError::new(format!(
                "on_error must be 'fail' or 'skip', got '{other}'"
            ))),
        }
    }

    /// The `on_error` parameter of the readers that can skip.
    pub fn param() -> flowgrasp_engine::ParamSpec {
        flowgrasp_engine::ParamSpec::choice(
            "on_error",
            &["fail", "skip"],
            "fail",
            "on corrupt input: fail with an error, or skip the corrupt word/packet/message and count it",
        )
    }
}

/// An [`EventReader`] over a word stream after its header.
pub struct WordStreamReader<R: Read, D: WordDecoder> {
    input: R,
    name: String,
    decoder: D,
    resolution: Option<Resolution>,
    on_error: OnError,
    buf: Vec<u8>,
    /// Start of undecoded bytes in `buf`.
    start: usize,
    /// File offset of `buf[0]`.
    base: u64,
    eof: bool,
    events: u64,
    /// (index of the first event decoded after a refill, file offset of the buffer then), for
    /// `locate`: one entry per 1 MiB block.
    marks: Vec<(u64, u64)>,
    skipped: u64,
    /// What was skipped, by kind.
    anomalies: Anomalies,
}

impl<R: Read, D: WordDecoder> WordStreamReader<R, D> {
    /// `leftover` are bytes already read past the header, which ends at file offset `data_start`.
    pub fn new(
        input: R,
        name: &str,
        decoder: D,
        resolution: Option<Resolution>,
        leftover: Vec<u8>,
        data_start: u64,
        on_error: OnError,
    ) -> Self {
        WordStreamReader {
            input,
            name: name.to_owned(),
            decoder,
            resolution,
            on_error,
            buf: leftover,
            start: 0,
            base: data_start,
            eof: false,
            events: 0,
            marks: Vec::new(),
            skipped: 0,
            anomalies: Anomalies::default(),
        }
    }

    /// Words skipped so far with `on_error: skip`.
    pub fn skipped(&self) -> u64 {
        self.skipped
    }

    fn refill(&mut self) -> Result<(), OpError> {
        self.buf.drain(..self.start);
        self.base += self.start as u64;
        self.start = 0;
        let len = self.buf.len();
        self.buf.resize(len + BLOCK, 0);
        let n = loop {
            match self.input.read(&mut self.buf[len..]) {
                Ok(n) => break n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => {
                    self.buf.truncate(len);
                    return Err(OpError::new(format!(
                        "{}: read error at byte {}: {e}",
                        self.name,
                        self.base + len as u64
                    )));
                }
            }
        };
        self.buf.truncate(len + n);
        self.eof = n == 0;
        if self
            .marks
            .last()
            .is_none_or(|(events, _)| *events < self.events)
        {
            self.marks.push((self.events, self.base));
        }
        Ok(())
    }

    fn fault(&mut self, fault: Fault) -> Option<OpError> {
        let offset = self.base + (self.start + fault.at) as u64;
        match self.on_error {
            OnError::Fail => Some(OpError::new(format!(
                "{}: byte offset {offset}: {}",
                self.name, fault.what
            ))),
            OnError::Skip => {
                self.skipped += 1;
                self.anomalies.note(fault.kind);
                tracing::warn!(file = %self.name, offset, skipped = self.skipped, "skipping corrupt word: {}", fault.what);
                None
            }
        }
    }
}

impl<R: Read, D: WordDecoder> EventReader for WordStreamReader<R, D> {
    fn skipped(&self) -> u64 {
        Self::skipped(self)
    }

    fn anomalies(&self) -> Anomalies {
        self.anomalies
    }

    fn read(&mut self, out: &mut Vec<Event>, max: usize) -> Result<bool, OpError> {
        let target = out.len() + max;
        loop {
            let whole = (self.buf.len() - self.start) / D::WORD * D::WORD;
            if whole > 0 {
                let before = out.len();
                let result =
                    self.decoder
                        .decode(&self.buf[self.start..self.start + whole], out, target);
                self.events += (out.len() - before) as u64;
                match result {
                    Ok(used) => self.start += used,
                    Err(fault) => {
                        let at = fault.at;
                        if let Some(err) = self.fault(fault) {
                            self.start += at;
                            return Err(err);
                        }
                        let skip = self.decoder.skip_len().max(D::WORD);
                        self.start = (self.start + at + skip).min(self.buf.len());
                    }
                }
                if out.len() >= target {
                    return Ok(true);
                }
                if self.buf.len() - self.start >= D::WORD {
                    continue;
                }
            }
            if self.eof {
                let rest = self.buf.len() - self.start;
                if rest > 0 {
                    let offset = self.base + self.start as u64;
                    self.start = self.buf.len();
                    let what = format!(
                        "truncated file: {rest} trailing byte(s), less than one {}-byte word",
                        D::WORD
                    );
                    if self.on_error == OnError::Fail {
                        return Err(OpError::new(format!(
                            "{}: byte offset {offset}: {what}",
                            self.name
                        )));
                    }
                    self.skipped += 1;
                    self.anomalies.note(Anomaly::Truncated);
                    tracing::warn!(file = %self.name, offset, "{what}");
                }
                return Ok(false);
            }
            self.refill()?;
        }
    }

    fn locate(&self, index: u64) -> String {
        match self.marks.partition_point(|(at, _)| *at <= index) {
            0 => format!("{}: event {index}", self.name),
            i => format!(
                "{}: event {index}, after byte offset {}",
                self.name,
                self.marks[i - 1].1
            ),
        }
    }

    fn resolution(&self) -> Option<Resolution> {
        self.resolution
    }
}
