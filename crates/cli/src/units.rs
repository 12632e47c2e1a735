//! The one place where the command line's degrees become the code's radians and back.

use hephaestus_kinematics::JointVector;

/// Joint angles typed by the user (degrees, or radians with `--rad`).
pub fn joints_in(values: &[f64; 3], rad: bool) -> JointVector {
    let q = JointVector::from(*values);
    if rad { q } else { q.map(f64::to_radians) }
}

/// Radians → degrees for output (angles, speeds or accelerations of any number of joints).
pub fn deg<const N: usize>(v: impl Into<[f64; N]>) -> [f64; N] {
    v.into().map(f64::to_degrees)
}
