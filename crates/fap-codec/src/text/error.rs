//! What went wrong in a `.fap` text file, and where.

use std::fmt;

/// A parse error at a 1-based line and column (columns count bytes).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TextError {
    /// 1-based line.
    pub line: u64,
    /// 1-based byte column.
    pub column: u64,
    /// What was wrong.
    pub kind: TextErrorKind,
}

/// The kinds of text errors.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum TextErrorKind {
    /// Something other than what the grammar allows here.
    Unexpected {
        /// What the grammar allows.
        expected: String,
        /// What the file holds (a quoted token, `end of line` or `end of file`).
        found: String,
    },
    /// A line is longer than [`ParseOptions::max_line_len`](super::decoder::ParseOptions).
    LineTooLong {
        /// The limit in bytes.
        limit: usize,
    },
    /// More frames than [`ParseOptions::max_frames`](super::decoder::ParseOptions).
    TooManyFrames {
        /// The limit.
        limit: u64,
    },
}

impl TextError {
    pub(crate) fn unexpected(line: u64, column: u64, expected: impl Into<String>, found: impl Into<String>) -> Self {
        TextError { line, column, kind: TextErrorKind::Unexpected { expected: expected.into(), found: found.into() } }
    }
}

impl fmt::Display for TextError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}: ", self.line, self.column)?;
        match &self.kind {
            TextErrorKind::Unexpected { expected, found } => write!(f, "expected {expected}, found {found}"),
            TextErrorKind::LineTooLong { limit } => {
                write!(f, "expected a line of at most {limit} bytes, found a longer one")
            }
            TextErrorKind::TooManyFrames { limit } => {
                write!(f, "expected at most {limit} frames, found more")
            }
        }
    }
}

impl std::error::Error for TextError {}

/// `'token'`, shortened to 40 bytes.
pub(crate) fn quote(token: &[u8]) -> String {
    let shown = &token[..token.len().min(40)];
    let mut s = format!("'{}'", String::from_utf8_lossy(shown));
    if token.len() > 40 {
        s.insert(s.len() - 1, '…');
    }
    s
}
