//! The one error of reading and writing the records: which file, which line, what was wrong.

use std::path::{Path, PathBuf};

/// A record file that could not be written or read back.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The file system refused (missing file, permissions, full disk).
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A JSON record that does not serialise or parse (the message names the field).
    #[error("{}: {source}", path.display())]
    Json {
        path: PathBuf,
        #[source]
        source: serde_json::Error,
    },
    /// One row of a CSV record is not what its writer writes.
    #[error("{}:{line}: {problem}", path.display())]
    Row {
        path: PathBuf,
        /// 1-based, the header being line 1.
        line: usize,
        problem: RowProblem,
    },
}

/// What is wrong with one CSV row.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RowProblem {
    #[error("expected {expected} fields, found {found}")]
    FieldCount { expected: usize, found: usize },
    #[error("{column}: `{text}`: {reason}")]
    Number {
        column: String,
        text: String,
        reason: String,
    },
    #[error("{column}: unknown command source code `{text}`")]
    Source { column: String, text: String },
}

impl RecordError {
    pub(crate) fn io(path: &Path, source: std::io::Error) -> RecordError {
        RecordError::Io {
            path: path.to_path_buf(),
            source,
        }
    }

    pub(crate) fn json(path: &Path, source: serde_json::Error) -> RecordError {
        RecordError::Json {
            path: path.to_path_buf(),
            source,
        }
    }
}

/// Parses CSV fields for one row, naming the file, the line and the column of a bad field.
pub(crate) struct RowReader<'a> {
    pub path: &'a Path,
    /// 1-based line number.
    pub line: usize,
    pub header: &'a [String],
    pub fields: Vec<&'a str>,
}

impl<'a> RowReader<'a> {
    /// Splits `text` (line `line` of `path`) at commas and checks the field count.
    pub fn new(
        path: &'a Path,
        line: usize,
        header: &'a [String],
        text: &'a str,
    ) -> Result<RowReader<'a>, RecordError> {
        let fields: Vec<&str> = text.split(',').collect();
        let r = RowReader {
            path,
            line,
            header,
            fields,
        };
        if r.fields.len() != header.len() {
            return Err(r.error(RowProblem::FieldCount {
                expected: header.len(),
                found: r.fields.len(),
            }));
        }
        Ok(r)
    }

    pub fn error(&self, problem: RowProblem) -> RecordError {
        RecordError::Row {
            path: self.path.to_path_buf(),
            line: self.line,
            problem,
        }
    }

    /// Field `i` parsed as `T`.
    pub fn parse<T: std::str::FromStr>(&self, i: usize) -> Result<T, RecordError>
    where
        T::Err: std::fmt::Display,
    {
        self.fields[i].parse::<T>().map_err(|e| {
            self.error(RowProblem::Number {
                column: self.header[i].to_string(),
                text: self.fields[i].to_string(),
                reason: e.to_string(),
            })
        })
    }

    /// Field `i` as a command source code.
    pub fn source(&self, i: usize) -> Result<super::CommandSource, RecordError> {
        self.fields[i]
            .parse::<u8>()
            .ok()
            .and_then(super::CommandSource::from_code)
            .ok_or_else(|| {
                self.error(RowProblem::Source {
                    column: self.header[i].to_string(),
                    text: self.fields[i].to_string(),
                })
            })
    }
}
