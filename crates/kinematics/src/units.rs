//! Degrees at the edges. The code works in radians; a person (the command line, a report, the
//! console, the configuration) reads and types degrees. Every conversion goes through here.

/// An angle a person typed (degrees) as the code's radians.
pub fn radians(degrees: f64) -> f64 {
    degrees.to_radians()
}

/// An angle (or a speed) of the code's, in radians, as a person reads it: degrees.
pub fn degrees(radians: f64) -> f64 {
    radians.to_degrees()
}

/// Radians → degrees for a report (angles, speeds or accelerations of any number of joints).
///
/// ```
/// use hephaestus_kinematics::{JointVector, units::deg};
/// let q = JointVector::new(std::f64::consts::FRAC_PI_2, 0.0, -std::f64::consts::PI);
/// assert_eq!(deg(q), [90.0, 0.0, -180.0]);
/// ```
pub fn deg<const N: usize>(v: impl Into<[f64; N]>) -> [f64; N] {
    v.into().map(degrees)
}
