//! The one place where the command line's degrees become the code's radians and back.

use hephaestus_kinematics::JointVector;

/// An angle typed by the user (degrees) as the code's radians.
pub fn radians(degrees: f64) -> f64 {
    degrees.to_radians()
}

/// An angle (or a speed) of the code's, in radians, as the user reads it: degrees.
pub fn degrees(radians: f64) -> f64 {
    radians.to_degrees()
}

/// Joint angles typed by the user (degrees, or radians with `--rad`).
pub fn joints_in(values: &[f64; 3], rad: bool) -> JointVector {
    let q = JointVector::from(*values);
    if rad { q } else { q.map(radians) }
}

/// Radians → degrees for output (angles, speeds or accelerations of any number of joints).
pub fn deg<const N: usize>(v: impl Into<[f64; N]>) -> [f64; N] {
    v.into().map(degrees)
}

/// clap's parser for every number on the command line: a finite `f64` (`inf` and `NaN` parse
/// as floats but are no angle, length or time).
pub fn finite(text: &str) -> Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(format!("`{text}` is not a finite number")),
        Err(_) => Err(format!("`{text}` is not a number")),
    }
}

/// `-inf`, `-infinity` or `-nan` in any case: what a user means as a number, not options.
pub fn is_negative_non_finite(arg: &str) -> bool {
    arg.strip_prefix('-')
        .is_some_and(|rest| ["inf", "infinity", "nan"].contains(&rest.to_ascii_lowercase().as_str()))
}
