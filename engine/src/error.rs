//! The error an operator, source or reader reports; the engine adds the node id.

use crate::payload::PortKind;

/// An error with a message that says where and what (file, line/offset, port).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct OpError {
    message: String,
}

impl OpError {
    pub fn new(message: impl Into<String>) -> Self {
        OpError {
            message: message.into(),
        }
    }

    /// A payload on an input that does not take it. The dataflow adapter checks port kinds,
    /// so only direct callers of an operator (tests, embedders) meet this.
    pub fn unexpected_input(op: &str, input: usize, got: PortKind) -> Self {
        OpError::new(format!("{op}: unexpected {got} on input {input}"))
    }

    pub fn message(&self) -> &str {
        &self.message
    }
}

impl std::fmt::Display for OpError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for OpError {}

impl From<String> for OpError {
    fn from(message: String) -> Self {
        OpError { message }
    }
}

impl From<&str> for OpError {
    fn from(message: &str) -> Self {
        OpError {
            message: message.to_owned(),
        }
    }
}
