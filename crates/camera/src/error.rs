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
    /// The text is not a camera description.
    #[error("{0}")]
    Toml(String),
}

impl CameraError {
    pub(crate) fn invalid(key: impl Into<String>, reason: impl Into<String>) -> Self {
        CameraError::Invalid {
            key: key.into(),
            reason: reason.into(),
        }
    }
}
