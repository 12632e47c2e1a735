//! What a job will write, checked before it does any work: never one of its inputs (the same
//! file under another name or a link included), only where a file can be created, and images
//! only in a format this build writes. A job that would fail at its end fails at its start.

use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};

/// An output a job will write.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Output<'a> {
    /// A file; its folder must exist.
    File(&'a Path),
    /// An image file: `.png` or `.jpg`/`.jpeg`.
    Image(&'a Path),
    /// A TOML file (a configuration, camera or extrinsics): `.toml`, so a slip of the
    /// argument never writes one over a photo.
    Toml(&'a Path),
    /// A folder of files, made if absent.
    Dir(&'a Path),
}

/// Why an output is refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum OutputError {
    /// It names one of the inputs.
    #[error("refusing to write {} over the input {}", output.display(), input.display())]
    OverInput {
        /// The output.
        output: PathBuf,
        /// The input it names.
        input: PathBuf,
    },
    /// It cannot be written there (the message says why).
    #[error("cannot write {}: {why}", path.display())]
    NotWritable {
        /// The output.
        path: PathBuf,
        /// Why not.
        why: String,
    },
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

/// `dir` exists (or can be made) and a file can be created in it, for `what`.
fn check_writable_dir(dir: &Path, what: &Path) -> Result<(), OutputError> {
    let refuse = |why: String| OutputError::NotWritable {
        path: what.to_owned(),
        why,
    };
    let at = existing_ancestor(dir);
    if !at.is_dir() {
        return Err(refuse(format!("{} is not a directory", at.display())));
    }
    // Only trying tells (read-only mounts, /proc, permissions).
    let probe = tempfile::Builder::new()
        .prefix(".hephaestus-probe-")
        .tempfile_in(&at);
    probe.map(drop).map_err(|e| refuse(e.to_string()))
}

/// Refuse, before any work, an output that is one of the `inputs`, that cannot be written, or
/// (an image) whose format is not one this build writes.
pub fn check_outputs(inputs: &[&Path], outputs: &[Output]) -> Result<(), OutputError> {
    for out in outputs {
        let (Output::File(path) | Output::Image(path) | Output::Toml(path) | Output::Dir(path)) = *out;
        if let Some(input) = inputs.iter().find(|i| same_file(i, path)) {
            return Err(OutputError::OverInput {
                output: path.to_owned(),
                input: input.to_path_buf(),
            });
        }
        let refuse = |why: String| OutputError::NotWritable {
            path: path.to_owned(),
            why,
        };
        match out {
            Output::Dir(dir) => check_writable_dir(dir, dir)?,
            Output::File(file) | Output::Image(file) | Output::Toml(file) => {
                // A FIFO, a socket or a device would be replaced by the rename that writes an
                // output whole (a pipe someone reads, `/dev/null` itself): only files are.
                if let Ok(meta) = std::fs::metadata(file)
                    && !meta.is_file()
                {
                    return Err(refuse(format!(
                        "it is a {}: an output replaces a regular file only",
                        crate::files::kind_of(&meta)
                    )));
                }
                let parent = file.parent().filter(|p| !p.as_os_str().is_empty());
                let parent = parent.unwrap_or(Path::new("."));
                if !parent.is_dir() {
                    return Err(refuse(format!("no directory {}", parent.display())));
                }
                check_writable_dir(parent, file)?;
                let writable = matches!(
                    image::ImageFormat::from_path(file),
                    Ok(image::ImageFormat::Png | image::ImageFormat::Jpeg)
                );
                if matches!(out, Output::Image(_)) && !writable {
                    return Err(refuse("images are written as .png or .jpg".into()));
                }
                if matches!(out, Output::Toml(_)) && file.extension().is_none_or(|x| x != "toml") {
                    return Err(refuse("it is written as TOML: name it NAME.toml".into()));
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_output_over_an_input_or_in_no_folder_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("photo.png");
        std::fs::write(&input, b"x").unwrap();
        let over = check_outputs(&[&input], &[Output::Image(&input)]).unwrap_err();
        assert!(matches!(over, OutputError::OverInput { .. }), "{over}");
        let nowhere = dir.path().join("absent/out.png");
        let e = check_outputs(&[], &[Output::Image(&nowhere)]).unwrap_err();
        assert!(e.to_string().contains("no directory"), "{e}");
        let e = check_outputs(&[], &[Output::Toml(&input)]).unwrap_err();
        assert!(e.to_string().contains("NAME.toml"), "{e}");
        let bmp = dir.path().join("out.bmp");
        let e = check_outputs(&[], &[Output::Image(&bmp)]).unwrap_err();
        assert!(e.to_string().contains(".png or .jpg"), "{e}");
        let fine = dir.path().join("new/plots");
        check_outputs(
            &[&input],
            &[Output::Dir(&fine), Output::File(&dir.path().join("c.toml"))],
        )
        .unwrap();
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            1,
            "the probes are gone"
        );
    }
}
