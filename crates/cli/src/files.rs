//! The user's files as the commands meet them, with the exit status each failure deserves:
//! reading within bounds and writing whole or not at all are `hephaestus_config::files`',
//! outputs checked before the work `hephaestus_config::outputs`'.

use std::path::Path;

use hephaestus_config::files;
pub use hephaestus_config::outputs::Output;
use image::RgbImage;

use crate::output::Failure;

/// An image file as 8-bit RGB, read within bounds (`hephaestus_config::files::load_image`).
pub fn load_image(path: &Path) -> Result<RgbImage, Failure> {
    files::load_image(path).map_err(Failure::bad_input)
}

/// Refuse, before any work, an output that is one of the `inputs`, that cannot be written, or
/// (an image) whose format is not one this build writes (`hephaestus_config::outputs`).
pub fn check_outputs(inputs: &[&Path], outputs: &[Output]) -> Result<(), Failure> {
    hephaestus_config::outputs::check_outputs(inputs, outputs).map_err(Failure::bad_input)
}

/// Write `bytes` to `path` whole or not at all.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), Failure> {
    files::write_atomic(path, bytes).map_err(|e| Failure::Output(e.to_string()))
}

/// Encode `image` in the format its extension names and write it whole or not at all.
pub fn save_image(path: &Path, image: &RgbImage) -> Result<(), Failure> {
    files::save_image(path, image).map_err(|e| Failure::Output(e.to_string()))
}

/// The configuration file a measuring command writes `what` into: `--config FILE`.
pub fn config_to_write<'a>(config_path: Option<&'a Path>, what: &str) -> Result<&'a Path, Failure> {
    config_path.ok_or_else(|| {
        Failure::BadInput(format!(
            "{what} into the configuration file: give --config FILE (start one with `hephaestus config > hephaestus.toml`)"
        ))
    })
}

/// Change `setting` in the configuration file at `path` (`hephaestus_config::edit::write`).
pub fn write_setting(path: &Path, setting: &hephaestus_config::edit::Setting) -> Result<(), Failure> {
    hephaestus_config::edit::write(path, setting).map_err(|e| match e {
        hephaestus_config::ConfigError::Read(files::FileError::Write { .. }) => {
            Failure::Output(e.to_string())
        }
        e => Failure::bad_input(e),
    })
}

/// Make the folder `dir` (and its parents).
pub fn make_dir(dir: &Path) -> Result<(), Failure> {
    std::fs::create_dir_all(dir).map_err(|e| Failure::Output(format!("cannot create {}: {e}", dir.display())))
}
