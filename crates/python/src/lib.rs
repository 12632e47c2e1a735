//! `hephaestus._native`: the Hephaestus stack as a Python extension (PyO3, the stable ABI of
//! CPython ≥ 3.9). The `hephaestus` package (`python/hephaestus`) re-exports it.
//!
//! Owns the Python face only: arrays in and out (numpy), degrees at the edge as the command line
//! takes them, errors as exceptions under `hephaestus.Error` with the messages the command line
//! prints, batches run without the GIL. It must hold no logic of its own: every answer is a
//! library's (kinematics, motion, vision, camera, bench, workstation).

use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;

mod arm;
mod camera;
mod model;
mod points;

create_exception!(
    hephaestus,
    Error,
    PyException,
    "Every error the Hephaestus stack raises."
);
create_exception!(
    hephaestus,
    OutOfReach,
    Error,
    "A tool position the arm cannot reach."
);
create_exception!(
    hephaestus,
    OutsideLimits,
    Error,
    "Joint angles outside the joints' limits (or a move that would pass them)."
);
create_exception!(
    hephaestus,
    ConfigError,
    Error,
    "A configuration, camera or extrinsics file that is unreadable or wrong (the message names the key and line)."
);
create_exception!(
    hephaestus,
    LinkError,
    Error,
    "The arm's link: it would not open, or stopped answering."
);
create_exception!(
    hephaestus,
    CameraError,
    Error,
    "A camera, a photo or a calibration that cannot be used."
);

/// The configuration file at `path`, or the built-in one.
pub(crate) fn config(path: Option<&std::path::Path>) -> PyResult<hephaestus_config::Config> {
    match path {
        Some(p) => hephaestus_config::Config::load(p).map_err(|e| error(Kind::Config, e)),
        None => Ok(hephaestus_config::Config::default()),
    }
}

/// A Rust error as the Python exception of its kind, with its message.
pub(crate) fn error<E: std::fmt::Display>(kind: Kind, e: E) -> PyErr {
    let message = e.to_string();
    match kind {
        Kind::General => Error::new_err(message),
        Kind::Reach => OutOfReach::new_err(message),
        Kind::Limits => OutsideLimits::new_err(message),
        Kind::Config => ConfigError::new_err(message),
        Kind::Link => LinkError::new_err(message),
        Kind::Camera => CameraError::new_err(message),
    }
}

/// Which exception an error raises.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Kind {
    General,
    Reach,
    Limits,
    Config,
    Link,
    Camera,
}

/// The `IkError`'s exception: out of reach, outside the limits, or a bad target.
pub(crate) fn ik_error(e: hephaestus_kinematics::IkError) -> PyErr {
    use hephaestus_kinematics::IkError;
    match e {
        IkError::JointLimit { .. } => error(Kind::Limits, e),
        IkError::NotFinite { .. } | IkError::UnsupportedGeometry(_) => {
            pyo3::exceptions::PyValueError::new_err(e.to_string())
        }
        _ => error(Kind::Reach, e),
    }
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("Error", py.get_type::<Error>())?;
    m.add("OutOfReach", py.get_type::<OutOfReach>())?;
    m.add("OutsideLimits", py.get_type::<OutsideLimits>())?;
    m.add("ConfigError", py.get_type::<ConfigError>())?;
    m.add("LinkError", py.get_type::<LinkError>())?;
    m.add("CameraError", py.get_type::<CameraError>())?;
    m.add_class::<model::ArmModel>()?;
    m.add_function(wrap_pyfunction!(model::trajectory, m)?)?;
    m.add_class::<camera::Camera>()?;
    m.add_function(wrap_pyfunction!(camera::detect, m)?)?;
    m.add_function(wrap_pyfunction!(camera::load_image, m)?)?;
    m.add_function(wrap_pyfunction!(camera::decode_image, m)?)?;
    m.add_function(wrap_pyfunction!(camera::calibrate_intrinsics, m)?)?;
    m.add_class::<arm::Arm>()?;
    m.add_function(wrap_pyfunction!(arm::connect, m)?)?;
    m.add_class::<arm::Workstation>()?;
    Ok(())
}
