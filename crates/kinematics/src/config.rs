//! The arm's description as a user writes it: TOML, degrees and millimetres.
//!
//! [`ArmConfig`] is the serde face of the arm; [`ArmConfig::to_model`] validates it and converts
//! degrees to radians once, giving the [`ArmModel`] the rest of the code works with.

use crate::units::radians;
use serde::{Deserialize, Serialize};

use crate::model::{ArmModel, DhRow, Joint, JointLimits, ModelError};

/// One standard Denavit–Hartenberg row, `T = Rz(θ)·Tz(d)·Tx(a)·Rx(α)`.
///
/// For a joint row `theta_deg` is the constant offset added to the joint variable.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DhConfig {
    /// Offset along z (mm).
    pub d_mm: f64,
    /// Rotation about z (degrees); a joint's variable is added to it.
    pub theta_deg: f64,
    /// Length along x (mm).
    pub a_mm: f64,
    /// Twist about x (degrees).
    pub alpha_deg: f64,
}

/// Whether a joint turns the same way as its actuator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Direction {
    /// Actuator angle grows with the joint angle.
    Normal,
    /// Actuator angle falls as the joint angle grows.
    Reversed,
}

/// One revolute joint: its DH row, limits, motion limits and actuator mapping.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointConfig {
    /// Its name (plots, errors, the URDF).
    pub name: String,
    /// Its DH row.
    pub dh: DhConfig,
    /// Lower limit (degrees).
    pub min_deg: f64,
    /// Upper limit (degrees).
    pub max_deg: f64,
    /// Largest joint speed a planned move may use.
    pub max_velocity_deg_s: f64,
    /// Largest joint acceleration a planned move may use.
    pub max_acceleration_deg_s2: f64,
    /// Actuator angle = direction · q + offset (the re-homing correction lives here).
    pub offset_deg: f64,
    /// Whether the actuator turns the same way.
    pub direction: Direction,
}

/// The whole arm: a fixed base row, then the three joints.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmConfig {
    /// The fixed row from the table to joint 1.
    pub base: DhConfig,
    /// The three joints, base to elbow.
    pub joints: Vec<JointConfig>,
    /// The firmware's calibration (homing) pose.
    pub homing_pose_deg: [f64; 3],
    /// The lowest the tool point may go, robot frame z (mm): the table's surface, 0 for the
    /// course's bench. Every move, jog and taught pose keeps to it.
    #[serde(default)]
    pub min_tool_z_mm: f64,
}

impl Default for ArmConfig {
    /// The real Hephaestus arm (the course's published DH rows and limits). Motion limits are conservative fractions
    /// of the LX-224's ~0.2 s/60° no-load speed, so a loaded servo can keep up.
    fn default() -> Self {
        let joint = |name: &str, d_mm, theta_deg, a_mm, alpha_deg, min_deg, max_deg| JointConfig {
            name: name.to_owned(),
            dh: DhConfig {
                d_mm,
                theta_deg,
                a_mm,
                alpha_deg,
            },
            min_deg,
            max_deg,
            max_velocity_deg_s: 150.0,
            max_acceleration_deg_s2: 600.0,
            offset_deg: 0.0,
            direction: Direction::Normal,
        };
        ArmConfig {
            base: DhConfig {
                d_mm: 55.0,
                theta_deg: 0.0,
                a_mm: 0.0,
                alpha_deg: 0.0,
            },
            joints: vec![
                joint("base_yaw", 40.0, 0.0, 0.0, -90.0, -90.0, 90.0),
                joint("shoulder", 0.0, -90.0, 100.0, 0.0, -45.0, 100.0),
                joint("elbow", 0.0, 90.0, 100.0, 0.0, -90.0, 63.0),
            ],
            homing_pose_deg: [-90.0, 86.14, 33.71],
            min_tool_z_mm: 0.0,
        }
    }
}

impl DhConfig {
    fn to_row(self) -> DhRow {
        DhRow::new(
            self.d_mm,
            radians(self.theta_deg),
            self.a_mm,
            radians(self.alpha_deg),
        )
    }
}

/// Largest angle of the `[arm]` section, either way (degrees): a turn.
pub const MAX_ANGLE_DEG: f64 = 360.0;
/// Largest length of the `[arm]` section, either way (mm): 10 m.
pub const MAX_LENGTH_MM: f64 = 10_000.0;

impl ArmConfig {
    /// Validate and convert to radians. Errors name the offending key.
    pub fn to_model(&self) -> Result<ArmModel, ModelError> {
        let [j1, j2, j3] = self.joints.as_slice() else {
            return Err(ModelError::JointCount(self.joints.len()));
        };
        // Finite, and within what a desk arm can be: an angle within a turn each way, a length
        // within 10 m (far larger values loaded, then made the kinematics loop or overflow).
        let within = |key: String, v: f64, bound: f64| {
            if !v.is_finite() {
                Err(ModelError::NotFinite { key })
            } else if v.abs() > bound {
                Err(ModelError::OutOfRange {
                    key,
                    value: v,
                    min: -bound,
                    max: bound,
                })
            } else {
                Ok(())
            }
        };
        let angle = |key: String, v: f64| within(key, v, MAX_ANGLE_DEG);
        let length = |key: String, v: f64| within(key, v, MAX_LENGTH_MM);
        for (key, dh) in std::iter::once(("arm.base".to_owned(), &self.base)).chain(
            self.joints
                .iter()
                .enumerate()
                .map(|(i, j)| (format!("arm.joints[{i}].dh"), &j.dh)),
        ) {
            length(format!("{key}.d_mm"), dh.d_mm)?;
            angle(format!("{key}.theta_deg"), dh.theta_deg)?;
            length(format!("{key}.a_mm"), dh.a_mm)?;
            angle(format!("{key}.alpha_deg"), dh.alpha_deg)?;
        }
        let joint = |i: usize, j: &JointConfig| -> Result<Joint, ModelError> {
            let key = |k: &str| format!("arm.joints[{i}].{k}");
            angle(key("min_deg"), j.min_deg)?;
            angle(key("max_deg"), j.max_deg)?;
            angle(key("offset_deg"), j.offset_deg)?;
            if j.min_deg >= j.max_deg {
                return Err(ModelError::EmptyLimits {
                    key: key("min_deg"),
                    min: j.min_deg,
                    max: j.max_deg,
                });
            }
            if j.name.trim().is_empty() {
                return Err(ModelError::Unnamed { key: key("name") });
            }
            // A real servo turns between a degree and a few turns a second; far outside that
            // the planned durations overflow.
            for (k, v, min, max) in [
                ("max_velocity_deg_s", j.max_velocity_deg_s, 0.1, 3600.0),
                ("max_acceleration_deg_s2", j.max_acceleration_deg_s2, 0.1, 1e5),
            ] {
                if !(v >= min && v <= max) {
                    return Err(ModelError::OutOfRange {
                        key: key(k),
                        value: v,
                        min,
                        max,
                    });
                }
            }
            Ok(Joint {
                name: j.name.clone(),
                dh: j.dh.to_row(),
                limits: JointLimits::new(radians(j.min_deg), radians(j.max_deg)),
                max_velocity: radians(j.max_velocity_deg_s),
                max_acceleration: radians(j.max_acceleration_deg_s2),
                actuator_offset: radians(j.offset_deg),
                actuator_direction: match j.direction {
                    Direction::Normal => 1.0,
                    Direction::Reversed => -1.0,
                },
            })
        };
        for (i, v) in self.homing_pose_deg.iter().enumerate() {
            angle(format!("arm.homing_pose_deg[{i}]"), *v)?;
        }
        let joints = [joint(0, j1)?, joint(1, j2)?, joint(2, j3)?];
        for (i, (j, q)) in joints.iter().zip(self.homing_pose_deg).enumerate() {
            if !j.limits.contains(radians(q)) {
                return Err(ModelError::OutsideLimits {
                    key: format!("arm.homing_pose_deg[{i}]"),
                    value: q,
                });
            }
        }
        if self.min_tool_z_mm.is_nan() || self.min_tool_z_mm.abs() > MAX_LENGTH_MM {
            return Err(ModelError::OutOfRange {
                key: "arm.min_tool_z_mm".into(),
                value: self.min_tool_z_mm,
                min: -MAX_LENGTH_MM,
                max: MAX_LENGTH_MM,
            });
        }
        Ok(ArmModel::new(
            self.base.to_row(),
            joints,
            self.homing_pose_deg.map(radians).into(),
        )
        .with_floor(self.min_tool_z_mm))
    }
}
