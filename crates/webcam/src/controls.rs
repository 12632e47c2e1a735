//! A webcam's V4L2 controls (exposure, gain, white balance …): listed, and set by a key made of
//! the driver's name for them (`Exposure (Absolute)` is `exposure_absolute`), so that a user can
//! stop clipping or a colour cast at the source instead of correcting it afterwards.

use std::path::Path;

use serde::Serialize;

use crate::WebcamError;

/// The `[webcam]` section: controls set on a V4L2 webcam each time it is opened, by key
/// (`hephaestus camera controls` lists them), e.g. `controls = { exposure_auto = 1,
/// exposure_absolute = 150 }`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WebcamConfig {
    /// Key → value.
    pub controls: std::collections::BTreeMap<String, i32>,
}

/// One control as the device describes it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Control {
    /// The key it is set by: the driver's name, lower case, runs of other characters as `_`.
    pub key: String,
    /// The driver's name for it.
    pub name: String,
    /// Its value now.
    pub value: i32,
    /// The least value it takes.
    pub minimum: i32,
    /// The largest value it takes.
    pub maximum: i32,
    /// The step between values.
    pub step: i32,
    /// The driver's default.
    pub default: i32,
}

/// A device's controls, in the driver's order.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Controls {
    /// The device.
    pub path: std::path::PathBuf,
    /// Its controls.
    pub controls: Vec<Control>,
}

impl std::fmt::Display for Controls {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "{}: {} controls", self.path.display(), self.controls.len())?;
        for c in &self.controls {
            writeln!(
                f,
                "  {:<32} {:>6}  ({}–{}, step {}, default {})",
                c.key, c.value, c.minimum, c.maximum, c.step, c.default
            )?;
        }
        Ok(())
    }
}

/// The key of a control named `name`: `White Balance Temperature, Auto` →
/// `white_balance_temperature_auto`.
pub fn control_key(name: &str) -> String {
    let mut key = String::new();
    for part in name
        .split(|c: char| !c.is_ascii_alphanumeric())
        .filter(|p| !p.is_empty())
    {
        if !key.is_empty() {
            key.push('_');
        }
        key.push_str(&part.to_ascii_lowercase());
    }
    key
}

/// `settings` in the order they are best applied: the automatic modes first (an absolute
/// exposure is refused while automatic exposure is on), then the rest by key.
pub fn application_order<'a>(settings: impl IntoIterator<Item = (&'a str, i32)>) -> Vec<(&'a str, i32)> {
    let mut v: Vec<(&str, i32)> = settings.into_iter().collect();
    v.sort_by_key(|(k, _)| (!k.contains("auto"), *k));
    v
}

/// The controls of the device at `path`.
#[cfg(target_os = "linux")]
pub fn list_controls(path: &Path) -> Result<Controls, WebcamError> {
    let device = open(path)?;
    let described = describe(path, &device)?;
    Ok(read_all(path, &device, &described))
}

/// Set each of `settings` (key, value) on the device at `path`, automatic modes first; every
/// key must name one of its controls and every value lie in its range. The controls after.
#[cfg(target_os = "linux")]
pub fn set_controls<'a>(
    path: &Path,
    settings: impl IntoIterator<Item = (&'a str, i32)>,
) -> Result<Controls, WebcamError> {
    let mut device = open(path)?;
    let described = describe(path, &device)?;
    let known = read_all(path, &device, &described);
    for (key, value) in application_order(settings) {
        let Some(k) = known.controls.iter().position(|c| c.key == key) else {
            let keys: Vec<&str> = known.controls.iter().map(|c| c.key.as_str()).collect();
            return Err(WebcamError::Control(format!(
                "{} has no control `{key}` (it has: {})",
                path.display(),
                keys.join(", ")
            )));
        };
        let c = &known.controls[k];
        if !(c.minimum..=c.maximum).contains(&value) {
            return Err(WebcamError::Control(format!(
                "{key} = {value} is outside {}–{} on {}",
                c.minimum,
                c.maximum,
                path.display()
            )));
        }
        device.write_control_raw(described[k].id(), value).map_err(|e| {
            WebcamError::Control(format!("setting {key} = {value} on {}: {e}", path.display()))
        })?;
    }
    Ok(read_all(path, &device, &described))
}

#[cfg(target_os = "linux")]
fn open(path: &Path) -> Result<linuxvideo::Device, WebcamError> {
    linuxvideo::Device::open(path).map_err(|source| match source.raw_os_error() {
        // Opened, but its capability query is not understood: a file, not a V4L2 device.
        Some(crate::v4l2::ENOTTY) => WebcamError::NotCapture {
            path: path.to_owned(),
            source,
        },
        _ => WebcamError::Open {
            path: path.to_owned(),
            source,
        },
    })
}

/// The device's controls as it describes them, in its order.
#[cfg(target_os = "linux")]
fn describe(
    path: &Path,
    device: &linuxvideo::Device,
) -> Result<Vec<linuxvideo::controls::ControlDesc>, WebcamError> {
    device
        .controls()
        .collect::<Result<_, _>>()
        .map_err(|source| WebcamError::NotCapture {
            path: path.to_owned(),
            source,
        })
}

/// The `described` controls with their values now. One that cannot be read (a write-only
/// button, one inactive in this mode) is listed at its default.
#[cfg(target_os = "linux")]
fn read_all(
    path: &Path,
    device: &linuxvideo::Device,
    described: &[linuxvideo::controls::ControlDesc],
) -> Controls {
    let controls = described
        .iter()
        .map(|desc| Control {
            key: control_key(desc.name()),
            name: desc.name().to_owned(),
            value: device.read_control_raw(desc.id()).unwrap_or(desc.default_value()),
            minimum: desc.minimum(),
            maximum: desc.maximum(),
            step: desc.step(),
            default: desc.default_value(),
        })
        .collect();
    Controls {
        path: path.to_owned(),
        controls,
    }
}

/// Where V4L2 is not, there are no controls.
#[cfg(not(target_os = "linux"))]
pub fn list_controls(_path: &Path) -> Result<Controls, WebcamError> {
    Err(WebcamError::Unsupported)
}

/// Where V4L2 is not, there are no controls.
#[cfg(not(target_os = "linux"))]
pub fn set_controls<'a>(
    _path: &Path,
    _settings: impl IntoIterator<Item = (&'a str, i32)>,
) -> Result<Controls, WebcamError> {
    Err(WebcamError::Unsupported)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_are_the_drivers_names_in_snake_case() {
        assert_eq!(
            control_key("White Balance Temperature, Auto"),
            "white_balance_temperature_auto"
        );
        assert_eq!(control_key("Exposure (Absolute)"), "exposure_absolute");
        assert_eq!(control_key("Gain"), "gain");
        assert_eq!(control_key("  Power Line Frequency "), "power_line_frequency");
    }

    #[test]
    fn automatic_modes_are_set_first() {
        let order = application_order([("exposure_absolute", 150), ("gain", 10), ("exposure_auto", 1)]);
        assert_eq!(
            order,
            [("exposure_auto", 1), ("exposure_absolute", 150), ("gain", 10)]
        );
    }

    #[test]
    #[cfg(target_os = "linux")]
    fn a_file_that_is_no_camera_is_a_clear_error() {
        let err = list_controls(Path::new("/dev/null")).unwrap_err();
        assert!(matches!(err, WebcamError::NotCapture { .. }), "{err}");
        assert!(
            err.to_string()
                .contains("/dev/null is not a video capture device"),
            "{err}"
        );
        let err = list_controls(Path::new("/no/such/video9")).unwrap_err();
        assert!(matches!(err, WebcamError::Open { .. }), "{err}");
    }
}
