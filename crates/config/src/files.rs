//! The user's files, never trusted: only regular files are read (a FIFO would block on open,
//! `/dev/zero` never ends), never more than a stated number of bytes, images within a size
//! (decompression bombs); a folder of photos in natural order; every output written whole or
//! not at all.

use std::fs::File;
use std::io::{BufRead, Read, Write};
use std::path::{Path, PathBuf};

use image::RgbImage;

/// Largest TOML file read (configuration, camera, extrinsics): far above any real one.
pub const TOML_LIMIT: u64 = 1 << 20;
/// Largest image file read (bytes).
pub const IMAGE_FILE_LIMIT: u64 = 256 << 20;
/// Largest decoded image side (pixels), as the camera files allow.
pub const IMAGE_SIDE_LIMIT: u32 = hephaestus_camera::MAX_IMAGE_SIDE;
/// The extensions of the photos a folder is read for.
const PHOTO_EXTENSIONS: [&str; 3] = ["png", "jpg", "jpeg"];

/// Why a file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    /// The operating system refused (missing, no permission, …).
    #[error("cannot read {}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the system said.
        #[source]
        source: std::io::Error,
    },
    /// A directory, FIFO, socket or device: not a file that has an end.
    #[error("cannot read {}: not a regular file (it is a {kind})", path.display())]
    NotRegular {
        /// The file.
        path: PathBuf,
        /// What it is instead.
        kind: &'static str,
    },
    /// Larger than the limit for its kind.
    #[error("cannot read {}: larger than {limit} bytes", path.display())]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// The limit (bytes).
        limit: u64,
    },
    /// Not UTF-8 text.
    #[error("cannot read {}: not UTF-8 text", path.display())]
    NotText {
        /// The file.
        path: PathBuf,
    },
    /// Not an image this build decodes, or a broken one.
    #[error("cannot read image {}: {source}", path.display())]
    Image {
        /// The file.
        path: PathBuf,
        /// What the decoder said.
        #[source]
        source: image::ImageError,
    },
    /// An output could not be written (a full disk, no permission); nothing was left half
    /// written.
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// What the system said.
        #[source]
        source: std::io::Error,
    },
}

pub(crate) fn kind_of(meta: &std::fs::Metadata) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    let t = meta.file_type();
    if t.is_dir() {
        "directory"
    } else if t.is_fifo() {
        "FIFO"
    } else if t.is_socket() {
        "socket"
    } else if t.is_char_device() {
        "character device"
    } else if t.is_block_device() {
        "block device"
    } else {
        "special file"
    }
}

/// Open `path` for reading if it is a regular file (symbolic links followed) of at most `limit`
/// bytes.
pub fn open_regular(path: &Path, limit: u64) -> Result<File, FileError> {
    let io = |source| FileError::Io {
        path: path.to_owned(),
        source,
    };
    // Look before opening: opening a FIFO blocks until someone writes to it.
    let meta = std::fs::metadata(path).map_err(io)?;
    if !meta.is_file() {
        return Err(FileError::NotRegular {
            path: path.to_owned(),
            kind: kind_of(&meta),
        });
    }
    if meta.len() > limit {
        return Err(FileError::TooLarge {
            path: path.to_owned(),
            limit,
        });
    }
    File::open(path).map_err(io)
}

/// The whole of a regular file of at most `limit` bytes (it may grow while read: the limit
/// still holds).
pub fn read_bytes(path: &Path, limit: u64) -> Result<Vec<u8>, FileError> {
    let file = open_regular(path, limit)?;
    let mut bytes = Vec::new();
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|source| FileError::Io {
            path: path.to_owned(),
            source,
        })?;
    if bytes.len() as u64 > limit {
        return Err(FileError::TooLarge {
            path: path.to_owned(),
            limit,
        });
    }
    Ok(bytes)
}

/// The whole of a regular UTF-8 text file of at most `limit` bytes.
pub fn read_text(path: &Path, limit: u64) -> Result<String, FileError> {
    String::from_utf8(read_bytes(path, limit)?).map_err(|_| FileError::NotText {
        path: path.to_owned(),
    })
}

/// An image file (PNG or JPEG) as 8-bit RGB, refusing what is not a regular file, files over
/// [`IMAGE_FILE_LIMIT`], images over [`IMAGE_SIDE_LIMIT`] pixels a side and JPEGs cut short.
pub fn load_image(path: &Path) -> Result<RgbImage, FileError> {
    let bytes = read_bytes(path, IMAGE_FILE_LIMIT)?;
    decode_image(&bytes, path)
}

/// PNG or JPEG bytes (of `origin`, for errors) as 8-bit RGB, within the same bounds as
/// [`load_image`].
pub fn decode_image(bytes: &[u8], origin: &Path) -> Result<RgbImage, FileError> {
    let bad = |source| FileError::Image {
        path: origin.to_owned(),
        source,
    };
    if hephaestus_webcam::truncated_jpeg(bytes) {
        let cut = image::error::DecodingError::new(
            image::error::ImageFormatHint::Exact(image::ImageFormat::Jpeg),
            "the JPEG is cut short (no end-of-image marker)",
        );
        return Err(bad(image::ImageError::Decoding(cut)));
    }
    let mut reader = image::ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|source| FileError::Io {
            path: origin.to_owned(),
            source,
        })?;
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(IMAGE_SIDE_LIMIT);
    limits.max_image_height = Some(IMAGE_SIDE_LIMIT);
    reader.limits(limits);
    reader.decode().map(|i| i.to_rgb8()).map_err(bad)
}

/// The photos `paths` name: each file as given, each folder's PNG and JPEG files in natural
/// order (`Image2` before `Image10`, as cameras and people number them).
pub fn image_files(paths: &[PathBuf]) -> Result<Vec<PathBuf>, FileError> {
    let mut files = Vec::new();
    for p in paths {
        if !p.is_dir() {
            files.push(p.clone());
            continue;
        }
        let io = |source| FileError::Io {
            path: p.clone(),
            source,
        };
        let mut inside = Vec::new();
        for entry in std::fs::read_dir(p).map_err(io)? {
            let path = entry.map_err(io)?.path();
            let photo = path
                .extension()
                .is_some_and(|x| PHOTO_EXTENSIONS.contains(&x.to_string_lossy().to_lowercase().as_str()));
            if photo {
                inside.push(path);
            }
        }
        inside.sort_by(|a, b| natord::compare(&a.to_string_lossy(), &b.to_string_lossy()));
        files.extend(inside);
    }
    Ok(files)
}

/// The next line of `reader` into `buf` (without its newline), at most `limit` bytes: a
/// longer one is an `InvalidData` error, not a buffer that grows with it. `Ok(false)` at the end.
pub fn read_line_within(reader: &mut dyn BufRead, buf: &mut Vec<u8>, limit: u64) -> std::io::Result<bool> {
    buf.clear();
    let n = reader.take(limit + 1).read_until(b'\n', buf)?;
    if buf.last() == Some(&b'\n') {
        buf.pop();
    } else if n as u64 > limit {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("longer than {limit} bytes"),
        ));
    }
    Ok(n > 0)
}

/// Encode `image` in the format its extension names (`.png`, `.jpg`, `.jpeg`) and write it
/// whole or not at all.
pub fn save_image(path: &Path, image: &RgbImage) -> Result<(), FileError> {
    let bytes = encode_image(path, image)?;
    write_atomic(path, &bytes)
}

/// Encode `image` as [`save_image`] does and write it as a new file: never over one there
/// ([`FileError::already_exists`] says so).
pub fn save_image_new(path: &Path, image: &RgbImage) -> Result<(), FileError> {
    let bytes = encode_image(path, image)?;
    write_new(path, &bytes)
}

fn encode_image(path: &Path, image: &RgbImage) -> Result<Vec<u8>, FileError> {
    let failed = |source| FileError::Write {
        path: path.to_owned(),
        source,
    };
    let format = match image::ImageFormat::from_path(path) {
        Ok(f @ (image::ImageFormat::Png | image::ImageFormat::Jpeg)) => f,
        _ => {
            return Err(failed(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "images are written as .png or .jpg",
            )));
        }
    };
    let mut bytes = std::io::Cursor::new(Vec::new());
    image
        .write_to(&mut bytes, format)
        .map_err(|e| failed(std::io::Error::other(e)))?;
    Ok(bytes.into_inner())
}

impl FileError {
    /// A new file was to be written where one already is.
    pub fn already_exists(&self) -> bool {
        matches!(self, FileError::Write { source, .. } if source.kind() == std::io::ErrorKind::AlreadyExists)
    }
}

/// Write `bytes` to a new file at `path`, whole or not at all, never over anything there (a
/// file, a link, a FIFO): linked into place only if the name is free.
pub fn write_new(path: &Path, bytes: &[u8]) -> Result<(), FileError> {
    let failed = |source| FileError::Write {
        path: path.to_owned(),
        source,
    };
    let tmp = temporary_beside(path, bytes).map_err(failed)?;
    tmp.persist_noclobber(path).map_err(|e| failed(e.error))?;
    Ok(())
}

/// A synced temporary file beside `path` (so the rename stays on one file system) holding
/// `bytes`, with the mode the file it replaces has (a new one: 0644).
fn temporary_beside(path: &Path, bytes: &[u8]) -> std::io::Result<tempfile::NamedTempFile> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let name = path
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    remove_stale_temporaries(dir, &name);
    let mut tmp = tempfile::Builder::new()
        .prefix(&temporary_prefix(&name, std::process::id()))
        .suffix(".tmp")
        .tempfile_in(dir)?;
    // A temporary file is made private (0600); the output keeps the mode the file it replaces
    // had, and a new one gets the usual 0644.
    let permissions = std::fs::metadata(path)
        .map(|m| m.permissions())
        .unwrap_or_else(|_| {
            use std::os::unix::fs::PermissionsExt;
            std::fs::Permissions::from_mode(0o644)
        });
    tmp.as_file().set_permissions(permissions)?;
    tmp.write_all(bytes)?;
    tmp.as_file().sync_all()?;
    Ok(tmp)
}

/// Write `bytes` to `path` whole or not at all: a temporary file beside it (so the rename stays
/// on one file system), synced, then renamed into place; on failure it is removed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), FileError> {
    let failed = |source| FileError::Write {
        path: path.to_owned(),
        source,
    };
    // A rename would replace a FIFO, a socket or a device node (a pipe someone reads, a
    // terminal) with a file: only a regular file, or nothing, is replaced.
    if let Ok(meta) = std::fs::symlink_metadata(path)
        && !meta.is_file()
        && !meta.file_type().is_symlink()
    {
        return Err(failed(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("it is a {}, not a file to replace", kind_of(&meta)),
        )));
    }
    if let Ok(meta) = std::fs::metadata(path)
        && !meta.is_file()
    {
        return Err(failed(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("it names a {}, not a file to replace", kind_of(&meta)),
        )));
    }
    let tmp = temporary_beside(path, bytes).map_err(failed)?;
    tmp.persist(path).map_err(|e| failed(e.error))?;
    Ok(())
}

/// `.NAME.PID.`: a temporary names the file it will replace and the process writing it, so a
/// later write can tell one left by a killed writer (`kill -9`) from one still being written.
fn temporary_prefix(name: &str, pid: u32) -> String {
    format!(".{name}.{pid}.")
}

/// Remove the temporaries of `name` whose writer is gone (no `/proc/PID`): what a write killed
/// before its rename left. Best effort: a temporary that cannot be removed is left alone.
fn remove_stale_temporaries(dir: &Path, name: &str) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let head = format!(".{name}.");
    for entry in entries.flatten() {
        let file = entry.file_name();
        let Some(rest) = file.to_str().and_then(|f| f.strip_prefix(&head)) else {
            continue;
        };
        let Some((pid, _)) = rest.split_once('.') else {
            continue;
        };
        let gone = pid
            .parse::<u32>()
            .is_ok_and(|pid| !Path::new(&format!("/proc/{pid}")).exists());
        if gone && rest.ends_with(".tmp") {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_write_removes_what_a_killed_writer_left_and_nothing_else() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("a.toml");
        // No process has pid 4294967295 (above Linux's pid_max).
        let stale = dir
            .path()
            .join(format!("{}x1.tmp", temporary_prefix("a.toml", u32::MAX)));
        let live = dir.path().join(format!(
            "{}x2.tmp",
            temporary_prefix("a.toml", std::process::id())
        ));
        let other = dir
            .path()
            .join(format!("{}x3.tmp", temporary_prefix("b.toml", u32::MAX)));
        for f in [&stale, &live, &other] {
            std::fs::write(f, "half").unwrap();
        }
        write_atomic(&target, b"whole").unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"whole");
        assert!(!stale.exists(), "a dead writer's temporary stays");
        assert!(live.exists(), "a live writer's temporary was removed");
        assert!(other.exists(), "another file's temporary was removed");
        // The target, the live temporary and the other file's: no temporary of this write.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 3);
    }

    #[test]
    fn a_jpeg_cut_short_is_an_error_not_a_grey_picture() {
        let dir = tempfile::tempdir().unwrap();
        let picture = RgbImage::from_fn(64, 48, |x, y| image::Rgb([x as u8 * 4, y as u8 * 5, 90]));
        let whole = dir.path().join("whole.jpg");
        save_image(&whole, &picture).unwrap();
        assert_eq!(load_image(&whole).unwrap().dimensions(), (64, 48));
        let bytes = std::fs::read(&whole).unwrap();
        let half = dir.path().join("half.jpg");
        std::fs::write(&half, &bytes[..bytes.len() / 2]).unwrap();
        let err = load_image(&half).unwrap_err().to_string();
        assert!(err.contains("half.jpg") && err.contains("cut short"), "{err}");
    }

    #[test]
    fn an_endless_line_is_refused_not_buffered() {
        let mut zeros = std::io::BufReader::new(std::io::repeat(0).take(1 << 30));
        let mut buf = Vec::new();
        let err = read_line_within(&mut zeros, &mut buf, 4096).unwrap_err();
        assert!(err.to_string().contains("longer than"), "{err}");
        assert!(buf.len() <= 4097);
        let mut two = std::io::Cursor::new(b"1,2,3\n4,5,6".to_vec());
        assert!(read_line_within(&mut two, &mut buf, 4096).unwrap());
        assert_eq!(buf, b"1,2,3");
        assert!(read_line_within(&mut two, &mut buf, 4096).unwrap());
        assert_eq!(buf, b"4,5,6");
        assert!(!read_line_within(&mut two, &mut buf, 4096).unwrap());
    }

    #[test]
    fn a_folder_of_photos_is_read_in_natural_order() {
        let dir = tempfile::tempdir().unwrap();
        for name in [
            "Image10.png",
            "Image2.jpg",
            "Image1.PNG",
            "notes.txt",
            "Image9.jpeg",
        ] {
            std::fs::write(dir.path().join(name), b"").unwrap();
        }
        let names: Vec<String> = image_files(&[dir.path().to_owned()])
            .unwrap()
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["Image1.PNG", "Image2.jpg", "Image9.jpeg", "Image10.png"]);
    }

    #[test]
    fn an_atomic_write_replaces_whole_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("out.toml");
        std::fs::write(&f, "old").unwrap();
        write_atomic(&f, b"new").unwrap();
        assert_eq!(std::fs::read_to_string(&f).unwrap(), "new");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
        // Modes: a new output is 0644 (not the temporary's 0600), a replaced one keeps its own.
        use std::os::unix::fs::PermissionsExt;
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        let new = dir.path().join("new.png");
        write_atomic(&new, b"x").unwrap();
        assert_eq!(mode(&new), 0o644);
        std::fs::set_permissions(&f, std::fs::Permissions::from_mode(0o640)).unwrap();
        write_atomic(&f, b"newer").unwrap();
        assert_eq!(mode(&f), 0o640);
        // Into a folder that is not there: an error naming the file, nothing written.
        let err = write_atomic(&dir.path().join("no/such.toml"), b"x").unwrap_err();
        assert!(err.to_string().contains("such.toml"), "{err}");
    }

    #[test]
    fn devices_and_directories_are_refused_without_reading() {
        for (p, kind) in [("/dev/zero", "character device"), ("/", "directory")] {
            let err = read_text(Path::new(p), TOML_LIMIT).unwrap_err();
            assert!(err.to_string().contains(kind), "{err}");
        }
    }

    #[test]
    fn a_fifo_is_refused_at_once() {
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("f");
        let status = std::process::Command::new("mkfifo").arg(&fifo).status().unwrap();
        assert!(status.success());
        let err = read_text(&fifo, TOML_LIMIT).unwrap_err();
        assert!(err.to_string().contains("FIFO"), "{err}");
    }

    #[test]
    fn files_over_the_limit_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("big.toml");
        std::fs::write(&f, vec![b'#'; 101]).unwrap();
        assert!(matches!(
            read_text(&f, 100),
            Err(FileError::TooLarge { limit: 100, .. })
        ));
        assert_eq!(read_text(&f, 101).unwrap().len(), 101);
        std::fs::write(&f, [0xff, 0xfe]).unwrap();
        assert!(matches!(read_text(&f, 100), Err(FileError::NotText { .. })));
    }
}
