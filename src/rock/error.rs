//! Errors of the file readers: each names the file and, where known, the line.

use std::fmt;
use std::path::PathBuf;

/// A file that could not be read or understood.
#[derive(Debug, Clone, PartialEq)]
pub struct FileError {
    /// The file (or `<memory>` for parsed strings).
    pub path: PathBuf,
    /// 1-based line number, where the problem has one.
    pub line: Option<usize>,
    /// What is wrong.
    pub message: String,
    /// The operating system's error kind when the file could not be read
    /// or written at all; `None` when its contents are at fault.
    pub io: Option<std::io::ErrorKind>,
}

impl FileError {
    pub(crate) fn new(
        path: impl Into<PathBuf>,
        line: Option<usize>,
        message: impl Into<String>,
    ) -> Self {
        FileError {
            path: path.into(),
            line,
            message: message.into(),
            io: None,
        }
    }

    /// The file could not be read or written: `what` failed with `e`.
    pub(crate) fn io(path: impl Into<PathBuf>, what: &str, e: &std::io::Error) -> Self {
        FileError {
            path: path.into(),
            line: None,
            message: format!("{what}: {e}"),
            io: Some(e.kind()),
        }
    }
}

impl fmt::Display for FileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(l) => write!(f, "{}:{}: {}", self.path.display(), l, self.message),
            None => write!(f, "{}: {}", self.path.display(), self.message),
        }
    }
}

impl std::error::Error for FileError {}
