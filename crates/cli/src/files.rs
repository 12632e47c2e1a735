//! The user's files: images read within bounds, outputs checked before the work (never an
//! input, a place that can be written) and written whole or not at all (a temporary file
//! beside the target, renamed into place).

use std::io::{BufReader, Write};
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};

use hephaestus_config::files::open_regular;
use image::RgbImage;

use crate::output::Failure;

/// Largest image file read (bytes).
const IMAGE_FILE_LIMIT: u64 = 256 << 20;
/// Largest decoded image side (pixels), as the camera files allow.
const IMAGE_SIDE_LIMIT: u32 = hephaestus_camera::MAX_IMAGE_SIDE;

/// An image file (PNG or JPEG) as 8-bit RGB, refusing what is not a regular file, files over
/// 256 MiB and images over 16384 pixels a side (decompression bombs).
pub fn load_image(path: &Path) -> Result<RgbImage, Failure> {
    let bad =
        |e: &dyn std::fmt::Display| Failure::BadInput(format!("cannot read image {}: {e}", path.display()));
    let file = open_regular(path, IMAGE_FILE_LIMIT).map_err(Failure::bad_input)?;
    let mut reader = image::ImageReader::new(BufReader::new(file))
        .with_guessed_format()
        .map_err(|e| bad(&e))?;
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(IMAGE_SIDE_LIMIT);
    limits.max_image_height = Some(IMAGE_SIDE_LIMIT);
    reader.limits(limits);
    reader.decode().map(|i| i.to_rgb8()).map_err(|e| bad(&e))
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

/// Write `bytes` to `path` whole or not at all: a temporary file beside it, renamed into place.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), Failure> {
    let failed = |e: std::io::Error| Failure::Output(format!("cannot write {}: {e}", path.display()));
    let name = path
        .file_name()
        .ok_or_else(|| Failure::BadInput(format!("cannot write {}: not a file name", path.display())))?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(format!(".tmp-{}", std::process::id()));
    let tmp = path.with_file_name(tmp_name);
    let written = std::fs::File::create(&tmp).and_then(|mut f| {
        f.write_all(bytes)?;
        f.sync_all()
    });
    match written.and_then(|()| std::fs::rename(&tmp, path)) {
        Ok(()) => Ok(()),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(failed(e))
        }
    }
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

/// Change `setting` in the configuration file at `path` (its comments and layout kept, the
/// whole checked first), whole or not at all.
pub fn write_setting(path: &Path, setting: &hephaestus_config::edit::Setting) -> Result<(), Failure> {
    let text = hephaestus_config::edit::set(path, setting).map_err(Failure::bad_input)?;
    write_atomic(path, text.as_bytes())
}

/// Make the folder `dir` (and its parents).
pub fn make_dir(dir: &Path) -> Result<(), Failure> {
    std::fs::create_dir_all(dir).map_err(|e| Failure::Output(format!("cannot create {}: {e}", dir.display())))
}
