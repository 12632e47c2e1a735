//! A file of tool targets (`ik --batch`): one target a line, `x,y,z` or `x y z` in mm, blank
//! lines and `#` comments skipped; read a line at a time, each line bounded, so an endless or
//! binary file costs no more memory than a line.
//!
//! ```
//! use hephaestus_config::targets::{Target, Targets};
//!
//! let file = "# tool targets\n100,0,140\n\n120 40 nan\n";
//! let read: Vec<_> = Targets::new(file.as_bytes()).collect::<Result<_, _>>().unwrap();
//! assert_eq!(read[0], (2, Target::At([100.0, 0.0, 140.0])));
//! assert!(matches!(read[1], (4, Target::Malformed(_))));
//! ```

use std::io::BufRead;

use crate::files::read_line_within;

/// Longest line read (bytes): a target is three numbers.
pub const LINE_LIMIT: u64 = 4096;

/// One line's target.
#[derive(Debug, Clone, PartialEq)]
pub enum Target {
    /// Three finite numbers (mm).
    At([f64; 3]),
    /// Anything else: what to say of it.
    Malformed(String),
}

/// A line that could not be read (too long, or the reader failed).
#[derive(Debug, thiserror::Error)]
#[error("line {line}: {source}")]
pub struct TargetsError {
    /// Its number, from 1.
    pub line: usize,
    /// Why.
    pub source: std::io::Error,
}

/// A target line: `x,y,z` or `x y z`, exactly three finite numbers.
pub fn parse_target(text: &str) -> Option<[f64; 3]> {
    let fields: Vec<&str> = if text.contains(',') {
        text.split(',').map(str::trim).collect()
    } else {
        text.split_whitespace().collect()
    };
    let values: Vec<f64> = fields
        .iter()
        .map(|f| f.parse::<f64>().ok().filter(|v| v.is_finite()))
        .collect::<Option<_>>()?;
    values.try_into().ok()
}

/// The targets of a reader, with their line numbers; ends at the first line that cannot be
/// read.
pub struct Targets<R> {
    reader: R,
    buf: Vec<u8>,
    line: usize,
    failed: bool,
}

impl<R: BufRead> Targets<R> {
    /// The targets `reader` holds.
    pub fn new(reader: R) -> Targets<R> {
        Targets {
            reader,
            buf: Vec::new(),
            line: 0,
            failed: false,
        }
    }
}

impl<R: BufRead> Iterator for Targets<R> {
    type Item = Result<(usize, Target), TargetsError>;

    fn next(&mut self) -> Option<Self::Item> {
        while !self.failed {
            self.line += 1;
            let line = self.line;
            match read_line_within(&mut self.reader, &mut self.buf, LINE_LIMIT) {
                Ok(false) => return None,
                Err(source) => {
                    self.failed = true;
                    return Some(Err(TargetsError { line, source }));
                }
                Ok(true) => {}
            }
            let text = String::from_utf8_lossy(&self.buf);
            let text = text.trim();
            if text.is_empty() || text.starts_with('#') {
                continue;
            }
            let target = parse_target(text).map_or_else(
                || {
                    Target::Malformed(format!(
                        "line {line}: expected three finite numbers `x,y,z`, got `{text}`"
                    ))
                },
                Target::At,
            );
            return Some(Ok((line, target)));
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn targets_are_exactly_three_finite_numbers() {
        assert_eq!(parse_target("100,0,140"), Some([100.0, 0.0, 140.0]));
        assert_eq!(parse_target(" 100 , 0 , 140 "), Some([100.0, 0.0, 140.0]));
        assert_eq!(parse_target("100 0\t140"), Some([100.0, 0.0, 140.0]));
        for bad in [
            "100,,0,140",
            "100,0,140,",
            "100,0",
            "1,2,3,4",
            "1,nan,3",
            "1,inf,3",
            "a,b,c",
            ",1,2",
        ] {
            assert_eq!(parse_target(bad), None, "{bad}");
        }
    }

    #[test]
    fn an_endless_line_is_an_error_naming_it_and_the_last() {
        let mut file = b"1,2,3\n".to_vec();
        file.extend(std::iter::repeat_n(b'7', 10_000));
        file.extend(b"\n4,5,6\n");
        let read: Vec<_> = Targets::new(file.as_slice()).collect();
        assert_eq!(read.len(), 2, "nothing after the line that could not be read");
        assert_eq!(read[0].as_ref().unwrap(), &(1, Target::At([1.0, 2.0, 3.0])));
        let err = read[1].as_ref().unwrap_err();
        assert_eq!(err.line, 2);
        assert!(err.to_string().contains("longer than 4096 bytes"), "{err}");
    }
}
