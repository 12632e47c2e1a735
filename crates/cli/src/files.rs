//! The user's files as the commands meet them: outputs checked before the work (never an
//! input, a place that can be written); reading within bounds and writing whole or not at all
//! are `hephaestus_config::files`'.

use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};

use hephaestus_config::files;
use image::RgbImage;

use crate::output::Failure;

/// An image file as 8-bit RGB, read within bounds (`hephaestus_config::files::load_image`).
pub fn load_image(path: &Path) -> Result<RgbImage, Failure> {
    files::load_image(path).map_err(Failure::bad_input)
}

/// Whether `output` names the same file as `input` (both existing: same device and inode, so
/// links and `./` spellings are caught).
fn same_file(input: &Path, output: &Path) -> bool {
    match (std::fs::metadata(input), std::fs::metadata(output)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

/// The nearest existing ancestor of `path` (itself if it exists).
fn existing_ancestor(path: &Path) -> PathBuf {
    let mut p = if path.is_absolute() {
        path.to_owned()
    } else {
        Path::new(".").join(path)
    };
    while std::fs::symlink_metadata(&p).is_err() {
        if !p.pop() {
            return PathBuf::from(".");
        }
    }
    p
}

/// `dir` exists (or can be made) and a file can be created in it.
fn check_writable_dir(dir: &Path, what: &Path) -> Result<(), Failure> {
    let at = existing_ancestor(dir);
    if !at.is_dir() {
        return Err(Failure::BadInput(format!(
            "cannot write {}: {} is not a directory",
            what.display(),
            at.display()
        )));
    }
    // Only trying tells (read-only mounts, /proc, permissions).
    let probe = at.join(format!(".hephaestus-probe-{}", std::process::id()));
    match std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
    {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => Err(Failure::BadInput(format!("cannot write {}: {e}", what.display()))),
    }
}

/// What a command will write, checked before it does any work.
pub enum Output<'a> {
    /// A file; its folder must exist.
    File(&'a Path),
    /// An image file: `.png` or `.jpg`/`.jpeg`.
    Image(&'a Path),
    /// A folder of files, made if absent.
    Dir(&'a Path),
}

/// Refuse, before any work, an output that is one of the `inputs`, that cannot be written, or
/// (an image) whose format is not one this build writes.
pub fn check_outputs(inputs: &[&Path], outputs: &[Output]) -> Result<(), Failure> {
    for out in outputs {
        let (Output::File(path) | Output::Image(path) | Output::Dir(path)) = *out;
        if let Some(input) = inputs.iter().find(|i| same_file(i, path)) {
            return Err(Failure::BadInput(format!(
                "refusing to write {} over the input {}",
                path.display(),
                input.display()
            )));
        }
        match out {
            Output::Dir(dir) => check_writable_dir(dir, dir)?,
            Output::File(file) | Output::Image(file) => {
                if file.is_dir() {
                    return Err(Failure::BadInput(format!(
                        "cannot write {}: it is a directory",
                        file.display()
                    )));
                }
                let parent = file.parent().filter(|p| !p.as_os_str().is_empty());
                let parent = parent.unwrap_or(Path::new("."));
                if !parent.is_dir() {
                    return Err(Failure::BadInput(format!(
                        "cannot write {}: no directory {}",
                        file.display(),
                        parent.display()
                    )));
                }
                check_writable_dir(parent, file)?;
                if matches!(out, Output::Image(_)) {
                    image_format(file)?;
                }
            }
        }
    }
    Ok(())
}

fn image_format(path: &Path) -> Result<image::ImageFormat, Failure> {
    match image::ImageFormat::from_path(path) {
        Ok(f @ (image::ImageFormat::Png | image::ImageFormat::Jpeg)) => Ok(f),
        _ => Err(Failure::BadInput(format!(
            "cannot write {}: images are written as .png or .jpg",
            path.display()
        ))),
    }
}

/// Write `bytes` to `path` whole or not at all.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), Failure> {
    files::write_atomic(path, bytes).map_err(|e| Failure::Output(e.to_string()))
}

/// Encode `image` in the format its extension names and write it atomically.
pub fn save_image(path: &Path, image: &RgbImage) -> Result<(), Failure> {
    let format = image_format(path)?;
    let mut bytes = std::io::Cursor::new(Vec::new());
    image
        .write_to(&mut bytes, format)
        .map_err(|e| Failure::Output(format!("cannot encode {}: {e}", path.display())))?;
    write_atomic(path, bytes.get_ref())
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
