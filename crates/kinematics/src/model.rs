//! The arm model in internal units (millimetres, radians) and the standard DH transform.

use nalgebra::{IsometryMatrix3, Matrix3, Rotation3, Translation3, Vector3};

/// Joint-space vector: (q1, q2, q3) in radians.
pub type JointVector = Vector3<f64>;

/// A standard DH row with its α trigonometry precomputed (it never changes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DhRow {
    /// Offset along z (mm).
    pub d: f64,
    /// Constant added to the joint variable (the whole θ for a fixed row).
    pub theta: f64,
    /// Length along x (mm).
    pub a: f64,
    /// Twist about x (rad).
    pub alpha: f64,
    cos_alpha: f64,
    sin_alpha: f64,
}

impl DhRow {
    /// A row of d, θ, a (mm) and α (rad).
    pub fn new(d: f64, theta: f64, a: f64, alpha: f64) -> Self {
        let (sin_alpha, cos_alpha) = alpha.sin_cos();
        DhRow {
            d,
            theta,
            a,
            alpha,
            cos_alpha,
            sin_alpha,
        }
    }

    /// `Rz(θ)·Tz(d)·Tx(a)·Rx(α)` applied to a point, given sin θ and cos θ.
    #[inline(always)]
    pub(crate) fn apply(&self, (s, c): (f64, f64), p: Vector3<f64>) -> Vector3<f64> {
        let y = self.cos_alpha * p.y - self.sin_alpha * p.z;
        let z = self.sin_alpha * p.y + self.cos_alpha * p.z + self.d;
        let x = p.x + self.a;
        Vector3::new(c * x - s * y, s * x + c * y, z)
    }

    /// The row as a rigid transform, given sin θ and cos θ.
    #[inline(always)]
    pub(crate) fn transform(&self, (s, c): (f64, f64)) -> IsometryMatrix3<f64> {
        let (ca, sa) = (self.cos_alpha, self.sin_alpha);
        #[rustfmt::skip]
        let r = Matrix3::new(
            c, -s * ca,  s * sa,
            s,  c * ca, -c * sa,
            0.0,    sa,      ca,
        );
        IsometryMatrix3::from_parts(
            Translation3::new(self.a * c, self.a * s, self.d),
            Rotation3::from_matrix_unchecked(r),
        )
    }

    pub(crate) fn cos_alpha(&self) -> f64 {
        self.cos_alpha
    }

    pub(crate) fn sin_alpha(&self) -> f64 {
        self.sin_alpha
    }
}

/// A joint angle outside the joint's limits: the one way every part of the toolkit says so
/// (the model, the arm, the link, the inverse kinematics).
///
/// ```
/// use hephaestus_kinematics::{JointLimits, LimitViolation};
/// let v = LimitViolation {
///     joint: 1,
///     name: "shoulder".into(),
///     angle: 100f64.to_radians(),
///     limits: JointLimits::new(-0.5, 1.5),
/// };
/// assert_eq!(v.to_string(), "joint 2 (shoulder) at 100.00° is outside its limits [-28.65°, 85.94°]");
/// ```
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("joint {}{} at {:.2}° is outside its limits [{:.2}°, {:.2}°]", .joint + 1, named(.name), crate::units::degrees(*.angle), crate::units::degrees(.limits.min), crate::units::degrees(.limits.max))]
pub struct LimitViolation {
    /// The joint (0-based).
    pub joint: usize,
    /// Its name (empty where only the actuator is known).
    pub name: String,
    /// The angle asked for (rad; NaN is outside every limit).
    pub angle: f64,
    /// Its limits (rad).
    pub limits: JointLimits,
}

/// ` (name)`, or nothing for an unnamed joint.
fn named(name: &str) -> String {
    if name.is_empty() {
        String::new()
    } else {
        format!(" ({name})")
    }
}

/// Inclusive joint range in radians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// Lower limit (rad).
    pub min: f64,
    /// Upper limit (rad).
    pub max: f64,
}

impl JointLimits {
    /// Limits from `min` to `max` (rad).
    pub fn new(min: f64, max: f64) -> Self {
        JointLimits { min, max }
    }

    /// Tolerance for "within limits": rounding in IK must not flip a solution at the limit.
    pub const SLACK: f64 = 1e-9;

    /// Whether `q` is within the limits (a rounding slack allowed).
    pub fn contains(&self, q: f64) -> bool {
        q >= self.min - Self::SLACK && q <= self.max + Self::SLACK
    }

    /// How far `q` lies outside the range (0 inside).
    pub fn violation(&self, q: f64) -> f64 {
        (self.min - q).max(q - self.max).max(0.0)
    }

    /// `q` moved into the limits.
    pub fn clamp(&self, q: f64) -> f64 {
        q.clamp(self.min, self.max)
    }

    /// The middle of the range.
    pub fn center(&self) -> f64 {
        0.5 * (self.min + self.max)
    }
}

/// One revolute joint of the model.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// Its name.
    pub name: String,
    /// Its DH row.
    pub dh: DhRow,
    /// Its limits (rad).
    pub limits: JointLimits,
    /// rad/s
    pub max_velocity: f64,
    /// rad/s²
    pub max_acceleration: f64,
    /// Actuator angle at joint angle 0 (rad): the re-homing correction.
    pub actuator_offset: f64,
    /// +1 or −1
    pub actuator_direction: f64,
}

/// The 3-DOF arm: a fixed base row and three revolute joints in a standard DH chain.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmModel {
    pub(crate) base: DhRow,
    pub(crate) base_transform: IsometryMatrix3<f64>,
    pub(crate) joints: [Joint; 3],
    pub(crate) homing_pose: JointVector,
    /// The lowest the tool point may go (robot frame z, mm): the table.
    pub(crate) floor_z: f64,
}

/// How far below the floor a tool point still counts as on it (mm): the tip touching the table
/// (a board corner, read back through the servos' noise) is at the table, not below it.
pub const FLOOR_SLACK_MM: f64 = 0.1;

/// A tool position below the table.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("the tool would be at z = {z_mm:.1} mm, below the table (arm.min_tool_z_mm = {floor_mm} mm)")]
pub struct BelowFloor {
    /// Where it would be (mm).
    pub z_mm: f64,
    /// The floor (mm).
    pub floor_mm: f64,
}

/// Invalid arm description; each variant names the configuration key at fault.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// Not three joints (how many were given).
    #[error("arm.joints: this arm has exactly 3 joints, the configuration lists {0}")]
    JointCount(usize),
    /// A value is not a finite number.
    #[error("{key}: must be a finite number")]
    NotFinite {
        /// The key.
        key: String,
    },
    /// A joint's lower limit is not below its upper.
    #[error("{key}: joint range is empty (min {min}° is not below max {max}°)")]
    EmptyLimits {
        /// The key.
        key: String,
        /// The lower limit given (°).
        min: f64,
        /// The upper limit given (°).
        max: f64,
    },
    /// A value outside its range.
    #[error("{key}: must be in [{min}, {max}], got {value}")]
    OutOfRange {
        /// The key.
        key: String,
        /// The value given.
        value: f64,
        /// The least allowed.
        min: f64,
        /// The most allowed.
        max: f64,
    },
    /// A joint without a name.
    #[error("{key}: must not be empty")]
    Unnamed {
        /// The key.
        key: String,
    },
    /// A pose outside a joint's limits.
    #[error("{key}: {value}° is outside the joint's limits")]
    OutsideLimits {
        /// The key.
        key: String,
        /// The angle given (°).
        value: f64,
    },
}

impl ArmModel {
    /// An arm of the fixed `base` row, `joints` and its firmware homing pose.
    pub fn new(base: DhRow, joints: [Joint; 3], homing_pose: JointVector) -> Self {
        let base_transform = base.transform(base.theta.sin_cos());
        ArmModel {
            base,
            base_transform,
            joints,
            homing_pose,
            floor_z: 0.0,
        }
    }

    /// This arm with its tool kept at or above `z` (mm, robot frame): the table's height.
    pub fn with_floor(mut self, z: f64) -> Self {
        self.floor_z = z;
        self
    }

    /// The lowest the tool point may go (robot frame z, mm).
    pub fn floor_z(&self) -> f64 {
        self.floor_z
    }

    /// `p` (a tool position, mm) at or above the floor, or how far below it is.
    pub fn check_floor(&self, p: &Vector3<f64>) -> Result<(), BelowFloor> {
        if p.z >= self.floor_z - FLOOR_SLACK_MM {
            Ok(())
        } else {
            Err(BelowFloor {
                z_mm: p.z,
                floor_mm: self.floor_z,
            })
        }
    }

    /// The real Hephaestus arm, as described by [`crate::ArmConfig::default`].
    pub fn hephaestus() -> Self {
        crate::ArmConfig::default()
            .to_model()
            .expect("the built-in arm configuration is valid")
    }

    /// The three joints.
    pub fn joints(&self) -> &[Joint; 3] {
        &self.joints
    }

    /// The fixed base row.
    pub fn base(&self) -> &DhRow {
        &self.base
    }

    /// The firmware's calibration (homing) pose (rad).
    pub fn homing_pose(&self) -> JointVector {
        self.homing_pose
    }

    /// Each joint's limits.
    pub fn limits(&self) -> [JointLimits; 3] {
        self.joints.each_ref().map(|j| j.limits)
    }

    /// Whether every joint of `q` is within its limits.
    pub fn within_limits(&self, q: &JointVector) -> bool {
        self.joints
            .iter()
            .zip(q.iter())
            .all(|(j, &qi)| j.limits.contains(qi))
    }

    /// The joint furthest outside its limits: (index, amount in rad), `None` within them.
    pub fn limit_violation(&self, q: &JointVector) -> Option<(usize, f64)> {
        self.joints
            .iter()
            .zip(q.iter())
            .enumerate()
            .map(|(i, (j, &qi))| (i, j.limits.violation(qi)))
            .filter(|&(_, v)| v > JointLimits::SLACK)
            .max_by(|a, b| a.1.total_cmp(&b.1))
    }

    /// Every joint of `q` within its limits, or the joint furthest outside them.
    pub fn check_limits(&self, q: &JointVector) -> Result<(), LimitViolation> {
        match self.limit_violation(q) {
            None => Ok(()),
            Some((i, _)) => Err(LimitViolation {
                joint: i,
                name: self.joints[i].name.clone(),
                angle: q[i],
                limits: self.joints[i].limits,
            }),
        }
    }

    /// `q` with every joint moved to at least `margin` (rad) inside its limits (to the middle of a
    /// range narrower than twice that).
    pub fn clamp_within(&self, q: &JointVector, margin: f64) -> JointVector {
        JointVector::from_fn(|i, _| {
            let l = self.joints[i].limits;
            let (lo, hi) = (l.min + margin, l.max - margin);
            if lo <= hi {
                q[i].clamp(lo, hi)
            } else {
                0.5 * (l.min + l.max)
            }
        })
    }

    /// `q` with every joint moved into its limits.
    pub fn clamp_to_limits(&self, q: &JointVector) -> JointVector {
        JointVector::from_fn(|i, _| self.joints[i].limits.clamp(q[i]))
    }

    /// The joint limits as the actuators see them (through offset and direction): what a link
    /// to the servos or firmware checks before sending.
    pub fn actuator_limits(&self) -> [JointLimits; 3] {
        self.joints.each_ref().map(|j| {
            let (a, b) = (
                j.actuator_direction * j.limits.min + j.actuator_offset,
                j.actuator_direction * j.limits.max + j.actuator_offset,
            );
            JointLimits::new(a.min(b), a.max(b))
        })
    }

    /// Joint angles → actuator angles (direction · q + offset), radians.
    pub fn to_actuator(&self, q: &JointVector) -> JointVector {
        JointVector::from_fn(|i, _| {
            let j = &self.joints[i];
            j.actuator_direction * q[i] + j.actuator_offset
        })
    }

    /// Actuator angles → joint angles, the inverse of [`ArmModel::to_actuator`].
    pub fn from_actuator(&self, a: &JointVector) -> JointVector {
        JointVector::from_fn(|i, _| {
            let j = &self.joints[i];
            (a[i] - j.actuator_offset) * j.actuator_direction
        })
    }
}
