//! The error of a training run's files (checkpoints, saved replay
//! memories, JSON results).

use crate::rock::FileError;
use std::path::PathBuf;

/// A file of a training run (checkpoint, saved replay memory, JSON) that
/// could not be read or written, or whose contents are not what it claims.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// The file could not be read.
    #[error("{}: cannot read", .path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The file could not be written (through its temporary file).
    #[error("{}: cannot write", .path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: FileError,
    },
    /// The file is truncated, foreign or inconsistent, or its contents
    /// could not be encoded.
    #[error("{}: {problem}", .path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        problem: String,
    },
}

impl StoreError {
    pub(crate) fn invalid(path: &std::path::Path, problem: impl std::fmt::Display) -> StoreError {
        StoreError::Invalid {
            path: path.to_path_buf(),
            problem: problem.to_string(),
        }
    }

    pub(crate) fn read(path: &std::path::Path, source: std::io::Error) -> StoreError {
        StoreError::Read {
            path: path.to_path_buf(),
            source,
        }
    }

    pub(crate) fn write(path: &std::path::Path, source: FileError) -> StoreError {
        StoreError::Write {
            path: path.to_path_buf(),
            source,
        }
    }
}
