//! The command line's numbers: finite, and degrees (or radians with `--rad`) turned into the
//! code's radians by `hephaestus_kinematics::units`, the one place that converts.

use hephaestus_kinematics::JointVector;
pub use hephaestus_kinematics::units::{deg, radians};

/// Joint angles typed by the user (degrees, or radians with `--rad`).
pub fn joints_in(values: &[f64; 3], rad: bool) -> JointVector {
    let q = JointVector::from(*values);
    if rad { q } else { q.map(radians) }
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

/// clap's parser for `AxB` (`x`, `X` or `×`): two whole numbers 1–16384, a frame size or a grid.
pub fn pair(text: &str) -> Result<(u32, u32), String> {
    let (a, b) = text
        .split_once(['x', 'X', '×'])
        .ok_or_else(|| format!("`{text}` is not AxB (e.g. 800x600)"))?;
    let side = |v: &str| match v.trim().parse::<u32>() {
        Ok(n @ 1..=16384) => Ok(n),
        _ => Err(format!("`{v}` is not a whole number 1–16384")),
    };
    Ok((side(a)?, side(b)?))
}

/// clap's parser for one of `all` by its name (`--help` lists the names).
pub fn one_of<T: Copy + Send + Sync + 'static>(
    all: &'static [T],
    name: fn(T) -> &'static str,
) -> impl clap::builder::TypedValueParser<Value = T> {
    let names: Vec<&'static str> = all.iter().map(|&t| name(t)).collect();
    // The names were checked by the parser: the first is only a fallback no input reaches.
    use clap::builder::TypedValueParser;
    clap::builder::PossibleValuesParser::new(names)
        .map(move |text| all.iter().copied().find(|&t| name(t) == text).unwrap_or(all[0]))
}
