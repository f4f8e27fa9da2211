//! [`NodeError`]: why a node (or a plugin's init) failed, in words for the trace.

use std::fmt;

/// Why a tick, a halt or a creation failed. A tick's error becomes FAILURE with this
/// message as the reason in the trace; a creation's is a load-time error naming the node.
///
/// Made from a `String` or `&str` (so `?` works on the SDK's `Result<_, String>` calls),
/// from I/O errors, or with [`crate::fail!`]; [`Context`] adds what was being done.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NodeError {
    message: String,
}

impl NodeError {
    pub fn new(message: impl Into<String>) -> Self {
        NodeError {
            message: message.into(),
        }
    }

    pub fn message(&self) -> &str {
        &self.message
    }

    /// `what: message`.
    pub fn context(self, what: impl fmt::Display) -> Self {
        NodeError {
            message: format!("{what}: {}", self.message),
        }
    }
}

impl fmt::Display for NodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl AsRef<str> for NodeError {
    fn as_ref(&self) -> &str {
        &self.message
    }
}

impl From<String> for NodeError {
    fn from(message: String) -> Self {
        NodeError { message }
    }
}

impl From<&str> for NodeError {
    fn from(message: &str) -> Self {
        NodeError::new(message)
    }
}

impl From<std::io::Error> for NodeError {
    fn from(e: std::io::Error) -> Self {
        NodeError::new(e.to_string())
    }
}

impl From<NodeError> for String {
    fn from(e: NodeError) -> Self {
        e.message
    }
}

/// Adds what was being done to an error, or turns a `None` into one:
/// `self.cam.snapshot().context("wrist camera")?`, `found.context("no item near the pose")?`.
pub trait Context<T> {
    fn context(self, what: impl fmt::Display) -> Result<T, NodeError>;
}

impl<T, E: fmt::Display> Context<T> for Result<T, E> {
    fn context(self, what: impl fmt::Display) -> Result<T, NodeError> {
        self.map_err(|e| NodeError::new(format!("{what}: {e}")))
    }
}

impl<T> Context<T> for Option<T> {
    fn context(self, what: impl fmt::Display) -> Result<T, NodeError> {
        self.ok_or_else(|| NodeError::new(what.to_string()))
    }
}

/// Returns a [`NodeError`] made like `format!`: `fail!("no item within {r} m")`.
#[macro_export]
macro_rules! fail {
    ($($arg:tt)*) => {
        return ::core::result::Result::Err($crate::NodeError::new(::std::format!($($arg)*)))
    };
}
