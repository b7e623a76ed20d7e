//! Errors of reading a model description: every parse or validation error names where it happened.

use std::fmt;

/// An error reading a model description.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Malformed or invalid XML, at a position in the text.
    #[error("line {line}, column {column}, in <{element}>: {message}")]
    Parse {
        /// 1-based line.
        line: usize,
        /// 1-based column (in characters).
        column: usize,
        /// The innermost element being read ("" at top level).
        element: String,
        /// What is wrong, naming the attribute and value where there is one.
        message: String,
    },
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The path given.
        path: String,
        /// The underlying error.
        source: std::io::Error,
    },
}

/// 1-based (line, column) of byte `offset` in `src`; column counts characters.
pub(crate) fn line_column(src: &str, offset: usize) -> (usize, usize) {
    let mut offset = offset.min(src.len());
    while !src.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &src[..offset];
    let line = before.bytes().filter(|&b| b == b'\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |p| p + 1);
    let column = before[line_start..].chars().count() + 1;
    (line, column)
}

impl Error {
    /// A parse error at byte `offset` of `src` in `element`.
    pub(crate) fn at(src: &str, offset: usize, element: &str, message: impl fmt::Display) -> Error {
        let (line, column) = line_column(src, offset);
        Error::Parse {
            line,
            column,
            element: element.to_string(),
            message: message.to_string(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_column_is_one_based_and_counts_characters() {
        let s = "ab\ncé\nx";
        assert_eq!(line_column(s, 0), (1, 1));
        assert_eq!(line_column(s, 2), (1, 3));
        assert_eq!(line_column(s, 3), (2, 1));
        // 'x' is at byte 7 ("é" is two bytes) but column 1 of line 3.
        assert_eq!(line_column(s, 7), (3, 1));
        // Past the end clamps to the end.
        assert_eq!(line_column(s, 100), (3, 2));
    }
}
