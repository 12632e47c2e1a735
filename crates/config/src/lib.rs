//! The one configuration file, `hephaestus.toml`: each section belongs to the crate that uses
//! it (`[arm]` → kinematics, `[vision]` → vision, `[link]` → link, `[camera]` → camera, `[sorter]` → sorter); this crate only puts them
//! together, loads and validates them.
//!
//! Unknown keys are errors, and every error names the key and the line it is on.
//!
//! ```
//! let text = "[arm]\nhoming_pose_deg = [0.0, 0.0, 0.0]\n";
//! // A section must be complete: `[arm]` without its joints is an error naming the key.
//! let err = hephaestus_config::Config::from_toml_str(text).unwrap_err();
//! assert!(err.to_string().contains("missing field `base`"), "{err}");
//! ```

use std::path::Path;

use hephaestus_camera::WorkspaceGeometry;
use hephaestus_kinematics::{ArmConfig, ArmModel, ModelError};
use hephaestus_link::LinkConfig;
use hephaestus_sorter::SorterConfig;
use hephaestus_vision::{Detector, VisionConfig};
use serde::{Deserialize, Serialize};

/// The whole configuration. Sections left out take the built-in default (the real arm).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    pub arm: ArmConfig,
    pub vision: VisionConfig,
    pub link: LinkConfig,
    pub camera: WorkspaceGeometry,
    pub sorter: SorterConfig,
}

#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("cannot read config {path}: {source}")]
    Read { path: String, source: std::io::Error },
    #[error("{origin}: line {line}, column {column}: {message}")]
    Syntax {
        origin: String,
        line: usize,
        column: usize,
        message: String,
    },
    #[error("{origin}: {message}")]
    Invalid { origin: String, message: String },
}

impl Config {
    /// Parse and validate a TOML document.
    pub fn from_toml_str(text: &str) -> Result<Config, ConfigError> {
        Self::parse(text, "config")
    }

    /// Read, parse and validate a TOML file.
    pub fn load(path: &Path) -> Result<Config, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: path.display().to_string(),
            source,
        })?;
        Self::parse(&text, &path.display().to_string())
    }

    fn parse(text: &str, origin: &str) -> Result<Config, ConfigError> {
        let config: Config = toml::from_str(text).map_err(|e| {
            let (line, column) = e.span().map_or((0, 0), |s| line_column(text, s.start));
            ConfigError::Syntax {
                origin: origin.to_owned(),
                line,
                column,
                message: e.message().trim().to_owned(),
            }
        })?;
        let invalid = |message: String| ConfigError::Invalid {
            origin: origin.to_owned(),
            message,
        };
        config.arm_model().map_err(|e| invalid(e.to_string()))?;
        config.detector().map_err(|e| invalid(e.to_string()))?;
        config.link.retry().map_err(invalid)?;
        config.camera.validate().map_err(invalid)?;
        config.sorter.validate().map_err(invalid)?;
        let model = config.arm_model().map_err(|e| invalid(e.to_string()))?;
        config.link.lx224_link(model.actuator_limits()).map_err(invalid)?;
        Ok(config)
    }

    /// The validated arm model of this configuration.
    pub fn arm_model(&self) -> Result<ArmModel, ModelError> {
        self.arm.to_model()
    }

    /// The ball detector of this configuration.
    pub fn detector(&self) -> Result<Detector, hephaestus_vision::VisionError> {
        Detector::new(self.vision.clone())
    }

    /// The configuration as TOML, loadable by [`Config::from_toml_str`].
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).expect("the configuration types serialise to TOML")
    }
}

/// 1-based line and column of a byte offset.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
    (line, column)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_round_trips_through_toml() {
        let text = Config::default().to_toml_string();
        assert_eq!(Config::from_toml_str(&text).unwrap(), Config::default());
    }

    #[test]
    fn empty_file_is_the_real_arm() {
        let c = Config::from_toml_str("").unwrap();
        assert_eq!(c.arm.joints[1].max_deg, 100.0);
    }

    #[test]
    fn unknown_key_is_named_with_its_line() {
        let mut text = Config::default().to_toml_string();
        let at = text.find("min_deg").unwrap();
        text.insert_str(at, "min_dgr = 3.0\n");
        let line = text[..at].matches('\n').count() + 1;
        let err = Config::from_toml_str(&text).unwrap_err().to_string();
        assert!(err.contains("min_dgr"), "{err}");
        assert!(err.contains(&format!("line {line},")), "{err}");
    }

    #[test]
    fn invalid_limits_name_the_key() {
        let mut c = Config::default();
        c.arm.joints[2].min_deg = 70.0;
        let err = Config::from_toml_str(&c.to_toml_string())
            .unwrap_err()
            .to_string();
        assert!(err.contains("arm.joints[2].min_deg"), "{err}");
    }

    #[test]
    fn wrong_type_is_reported_with_line() {
        let err = Config::from_toml_str("[arm]\nhoming_pose_deg = \"up\"\n")
            .unwrap_err()
            .to_string();
        assert!(err.contains("line 2"), "{err}");
    }

    #[test]
    fn missing_file_is_a_read_error() {
        let err = Config::load(Path::new("/nonexistent/hephaestus.toml")).unwrap_err();
        assert!(matches!(err, ConfigError::Read { .. }));
    }
}

#[cfg(test)]
mod vision_tests {
    use super::*;

    #[test]
    fn bad_link_values_name_the_key() {
        let mut c = Config::default();
        c.link.lx224[2].id = 1;
        let err = Config::from_toml_str(&c.to_toml_string())
            .unwrap_err()
            .to_string();
        assert!(err.contains("link.lx224"), "{err}");
        let mut c = Config::default();
        c.link.attempts = 0;
        let err = Config::from_toml_str(&c.to_toml_string())
            .unwrap_err()
            .to_string();
        assert!(err.contains("link.attempts"), "{err}");
    }

    #[test]
    fn bad_vision_values_name_the_key() {
        let mut c = Config::default();
        c.vision.classes[0].min_saturation = 1.5;
        let err = Config::from_toml_str(&c.to_toml_string())
            .unwrap_err()
            .to_string();
        assert!(err.contains("vision.classes[0].min_saturation"), "{err}");
    }
}
