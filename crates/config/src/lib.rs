//! The one configuration file, `hephaestus.toml`: each section belongs to the crate that uses
//! it (`[arm]` → kinematics, `[vision]` → vision, `[link]` → link, `[workspace]` → camera, `[sorter]` → sorter); this crate only puts them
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

use hephaestus_camera::{Camera, Extrinsics, WorkspaceGeometry};
use hephaestus_kinematics::{ArmConfig, ArmModel, IkSolver, JointVector, ModelError};
use hephaestus_link::LinkConfig;
use hephaestus_sorter::SorterConfig;
use hephaestus_vision::{Detector, VisionConfig};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

mod document;
pub mod edit;
pub mod files;
pub mod notes;
pub mod outputs;
pub mod targets;

pub use files::FileError;

/// Sections renamed, as (old name, new name): the old name is still read, with a warning.
pub const RENAMED_SECTIONS: [(&str, &str); 1] = [("camera", "workspace")];

/// The whole configuration. Sections left out take the built-in default (the real arm).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// `[arm]`: the DH chain, limits and actuators.
    pub arm: ArmConfig,
    /// `[vision]`: colour classes and ball filters.
    pub vision: VisionConfig,
    /// `[link]`: retries and the servo bus.
    pub link: LinkConfig,
    /// `[workspace]`: where the board lies, its squares and the balls' size (read from
    /// `[camera]` too, the section's old name, with a warning: see [`Config::deprecations`]).
    #[serde(alias = "camera")]
    pub workspace: WorkspaceGeometry,
    /// `[sorter]`: home, bins and the state machine's patience.
    pub sorter: SorterConfig,
    /// `[webcam]`: V4L2 controls set when the webcam is opened.
    pub webcam: hephaestus_webcam::WebcamConfig,
}

/// Why a TOML file (configuration, camera, extrinsics) was refused.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error(transparent)]
    Read(#[from] FileError),
    /// Not TOML, or a value of the wrong type or an unknown key.
    #[error("{origin}: line {line}, column {column}: {message}")]
    Syntax {
        /// The file (or `config` for text).
        origin: String,
        /// 1-based line (0 when unknown).
        line: usize,
        /// 1-based column.
        column: usize,
        /// What the parser said.
        message: String,
    },
    /// Well-formed, but a value is out of its range; the message starts with the key.
    #[error("{origin}: {}{message}", line.map_or(String::new(), |l| format!("line {l}: ")))]
    Invalid {
        /// The file (or `config` for text).
        origin: String,
        /// The key's line, when it is written in the file.
        line: Option<usize>,
        /// `key: what is wrong`.
        message: String,
    },
}

/// A section's value out of its range, from the crate that owns the section; each names its key.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SectionError {
    /// `[arm]`.
    #[error(transparent)]
    Arm(#[from] ModelError),
    /// `[vision]`.
    #[error(transparent)]
    Vision(#[from] hephaestus_vision::VisionError),
    /// `[link]`.
    #[error(transparent)]
    Link(#[from] hephaestus_link::LinkError),
    /// `[workspace]`.
    #[error(transparent)]
    Workspace(#[from] hephaestus_camera::CameraError),
    /// `[sorter]`.
    #[error(transparent)]
    Sorter(#[from] hephaestus_sorter::SorterError),
    /// Sections that do not fit together (a pose outside the arm's limits or reach).
    #[error("{key}: {reason}")]
    Across {
        /// The key at fault.
        key: String,
        /// Why.
        reason: String,
    },
}

impl Config {
    /// Parse and validate a TOML document.
    pub fn from_toml_str(text: &str) -> Result<Config, ConfigError> {
        Self::parse(text, "config")
    }

    /// Read, parse and validate a TOML file.
    pub fn load(path: &Path) -> Result<Config, ConfigError> {
        Self::load_noting(path).map(|(config, _)| config)
    }

    /// [`Config::load`], with a warning for each old name the file still uses.
    pub fn load_noting(path: &Path) -> Result<(Config, Vec<String>), ConfigError> {
        let text = files::read_text(path, files::TOML_LIMIT)?;
        let origin = path.display().to_string();
        let config = Self::parse(&text, &origin)?;
        Ok((config, Self::deprecations(&text, &origin)))
    }

    /// A warning for each section `text` names by its old name (read for this release).
    ///
    /// ```
    /// use hephaestus_config::Config;
    /// let old = Config::default().to_toml_string().replace("[workspace", "[camera");
    /// assert_eq!(Config::from_toml_str(&old).unwrap(), Config::default());
    /// let text = "[camera]\nsquare_mm = 25.0\n";
    /// let said = Config::deprecations(text, "hephaestus.toml");
    /// assert!(said[0].contains("line 1: `[camera]` is now `[workspace]`"), "{said:?}");
    /// ```
    pub fn deprecations(text: &str, origin: &str) -> Vec<String> {
        RENAMED_SECTIONS
            .iter()
            .filter_map(|&(old, new)| {
                let line = document::line_of(text, old)?;
                Some(format!(
                    "{origin}: line {line}: `[{old}]` is now `[{new}]`; the old name is read for this release only: rename it"
                ))
            })
            .collect()
    }

    fn parse(text: &str, origin: &str) -> Result<Config, ConfigError> {
        let config: Config = document::parse(text, origin)?;
        config
            .validate()
            .map_err(|e| document::invalid(text, origin, e.to_string()))?;
        Ok(config)
    }

    /// Every section's own checks, then the checks across sections: poses inside the joint
    /// limits, home and every bin within reach. Every error names its key.
    pub fn validate(&self) -> Result<(), SectionError> {
        let model = self.arm_model()?;
        self.detector()?;
        self.link.retry()?;
        self.workspace.validate()?;
        self.sorter.validate()?;
        self.link.lx224_link(model.actuator_limits())?;
        let look = JointVector::from(self.sorter.look_deg.map(f64::to_radians));
        if let Some((i, _)) = model.limit_violation(&look) {
            return Err(SectionError::Across {
                key: format!("sorter.look_deg[{i}]"),
                reason: format!("{}° is outside joint {}'s limits", self.sorter.look_deg[i], i + 1),
            });
        }
        let reach = |key: String, p: [f64; 3]| {
            model
                .solve_ik(&Vector3::from(p), &JointVector::zeros(), &IkSolver::Analytic)
                .map(|_| ())
                .map_err(|e| SectionError::Across {
                    key,
                    reason: format!("({}, {}, {}) mm cannot be reached: {e}", p[0], p[1], p[2]),
                })
        };
        let above_table = |key: String, p: [f64; 3]| {
            model
                .check_floor(&Vector3::from(p))
                .map_err(|e| SectionError::Across {
                    key,
                    reason: e.to_string(),
                })
        };
        reach("sorter.home_mm".into(), self.sorter.home_mm)?;
        above_table("sorter.home_mm".into(), self.sorter.home_mm)?;
        let classes: Vec<&str> = (self.vision.classes.iter())
            .filter(|c| c.target)
            .map(|c| c.name.as_str())
            .collect();
        for (i, b) in self.sorter.bins.iter().enumerate() {
            // A bin no colour class produces is never filled (`purple`, `Red`, a class that is
            // no target).
            if !classes.contains(&b.color.as_str()) {
                return Err(SectionError::Across {
                    key: format!("sorter.bins[{i}].color"),
                    reason: format!(
                        "`{}` is no [vision] class of a ball to sort; the classes are {}",
                        b.color,
                        classes.join(", ")
                    ),
                });
            }
            reach(format!("sorter.bins[{i}].drop_mm"), b.drop_mm)?;
            above_table(format!("sorter.bins[{i}].drop_mm"), b.drop_mm)?;
        }
        Ok(())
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

    /// As TOML with each section and key preceded by a comment saying what it means and its
    /// units (see [`notes`]): what `hephaestus config` prints, a file that explains itself.
    pub fn to_commented_toml(&self) -> String {
        notes::commented(&self.to_toml_string()).expect("the configuration's own TOML parses as a document")
    }
}

/// Read and check a camera file (`camera.toml`, from `hephaestus calibrate intrinsics`).
pub fn load_camera(path: &Path) -> Result<Camera, ConfigError> {
    load_checked(path, Camera::validate)
}

/// Read and check an extrinsics file (`extrinsics.toml`, from `hephaestus calibrate
/// extrinsics`).
pub fn load_extrinsics(path: &Path) -> Result<Extrinsics, ConfigError> {
    load_checked(path, Extrinsics::validate)
}

/// A TOML file as a `T`, then `check`ed; errors name the key and its line.
fn load_checked<T, E: std::fmt::Display>(
    path: &Path,
    check: fn(&T) -> Result<(), E>,
) -> Result<T, ConfigError>
where
    T: serde::de::DeserializeOwned + Serialize,
{
    let text = files::read_text(path, files::TOML_LIMIT)?;
    let origin = path.display().to_string();
    let value: T = document::parse(&text, &origin)?;
    check(&value).map_err(|e| document::invalid(&text, &origin, e.to_string()))?;
    Ok(value)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_value_of_the_wrong_type_is_named_by_its_key_path() {
        for (text, key) in [
            ("[arm]\nmin_tool_z_mm = \"x\"\n", "arm.min_tool_z_mm:"),
            (
                "[webcam]\ncontrols = { exposure_auto = 1, gain = 1.5 }\n",
                "webcam.controls.gain:",
            ),
            ("[[arm.joints]]\nname = 3\n", "arm.joints.name:"),
        ] {
            let err = Config::from_toml_str(text).unwrap_err().to_string();
            assert!(err.contains("line 2") && err.contains(key), "{err}");
        }
    }

    #[test]
    fn webcam_controls_load_and_a_misspelt_key_is_named() {
        let c = Config::from_toml_str("[webcam]\ncontrols = { exposure_auto = 1, gain = 20 }\n").unwrap();
        assert_eq!(c.webcam.controls.get("exposure_auto"), Some(&1));
        assert_eq!(c.webcam.controls.len(), 2);
        let err = Config::from_toml_str("[webcam]\ncontrol = { gain = 20 }\n").unwrap_err();
        assert!(
            err.to_string().contains("control") && err.to_string().contains("line 2"),
            "{err}"
        );
    }

    #[test]
    fn default_round_trips_through_toml() {
        let text = Config::default().to_toml_string();
        assert_eq!(Config::from_toml_str(&text).unwrap(), Config::default());
    }

    #[test]
    fn the_old_camera_section_is_the_workspace_with_a_warning() {
        let new = Config::default().to_toml_string();
        assert!(new.contains("[workspace]") && !new.contains("[camera]"), "{new}");
        let old = new.replace("[workspace", "[camera");
        assert_eq!(Config::from_toml_str(&old).unwrap(), Config::default());
        let said = Config::deprecations(&old, "old.toml");
        assert_eq!(said.len(), 1, "{said:?}");
        assert!(said[0].contains("`[camera]` is now `[workspace]`"), "{said:?}");
        assert!(Config::deprecations(&new, "new.toml").is_empty());
        // Its keys' errors find their lines under the old name; its arrays are still checked.
        let bad = old.replace("square_mm = 25.0", "square_mm = -1.0");
        let err = Config::from_toml_str(&bad).unwrap_err().to_string();
        assert!(
            err.contains("workspace.square_mm") && err.contains("line "),
            "{err}"
        );
        let long = old.replace(
            "[0.0, 0.0, 0.0, 1.0]]",
            "[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 1.0]]",
        );
        let err = Config::from_toml_str(&long).unwrap_err().to_string();
        assert!(err.contains("takes 4 values"), "{err}");
        // Both names at once: one section written twice.
        let both = format!("{new}\n[camera]\nsquare_mm = 30.0\n");
        assert!(Config::from_toml_str(&both).is_err());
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
