//! What the camera crate refuses.

/// A camera, extrinsics or workspace description the crate cannot use.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CameraError {
    /// A value out of its range; `key` names it as the file spells it.
    #[error("{key}: {reason}")]
    Invalid {
        /// The key, e.g. `workspace.square_mm` or `rotation`.
        key: String,
        /// What is wrong with its value.
        reason: String,
    },
    /// The text is not a camera description: not TOML, a value of the wrong type, an unknown
    /// key. Where in the text, and the parser's own error.
    #[error("line {line}, column {column}: {}", .source.message())]
    Toml {
        /// 1-based line (0 when the parser gives no place).
        line: usize,
        /// 1-based column.
        column: usize,
        /// What the parser said.
        #[source]
        source: toml::de::Error,
    },
}

impl CameraError {
    /// `source`, an error parsing `text`, with its place in it.
    pub(crate) fn toml(text: &str, source: toml::de::Error) -> Self {
        let (line, column) = source.span().map_or((0, 0), |span| {
            let before = text.get(..span.start).unwrap_or(text);
            let line = before.matches('\n').count() + 1;
            let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
            (line, column)
        });
        CameraError::Toml { line, column, source }
    }

    pub(crate) fn invalid(key: impl Into<String>, reason: impl Into<String>) -> Self {
        CameraError::Invalid {
            key: key.into(),
            reason: reason.into(),
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_camera_file_that_is_no_toml_says_where_and_keeps_the_parsers_error() {
        let text = "model = \"fisheye\"\nfx = \"wide\"\n";
        let err = crate::Camera::from_toml(text).unwrap_err();
        let crate::CameraError::Toml { line, column, .. } = &err else {
            panic!("{err:?}")
        };
        assert_eq!((*line, *column), (2, 6), "{err}");
        assert!(err.to_string().starts_with("line 2, column 6: "), "{err}");
        assert!(std::error::Error::source(&err).is_some());
    }
}
