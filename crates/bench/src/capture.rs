//! Calibration photos from the webcam: numbered PNGs in a folder, each searched for the board as
//! it is taken, with the coverage of the image the board has been seen in so far, so a person
//! knows where to hold it next.

use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

use hephaestus_camera::{Coverage, PhotoOptions, find_board};
use hephaestus_webcam::OpenCamera;
use serde::Serialize;

use crate::BenchError;

/// The board as one photo shows it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct ShotBoard {
    /// Inner-corner columns.
    pub cols: usize,
    /// Inner-corner rows.
    pub rows: usize,
    /// Corners found.
    pub corners: usize,
}

/// One photo taken.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Shot {
    /// Where it was saved.
    pub file: PathBuf,
    /// The board in it.
    pub board: Option<ShotBoard>,
    /// Why no board was found.
    pub miss: Option<String>,
}

impl fmt::Display for Shot {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (&self.board, &self.miss) {
            (Some(b), _) => write!(
                f,
                "{}: board {}×{} ({} corners)",
                self.file.display(),
                b.cols,
                b.rows,
                b.corners
            ),
            (None, why) => write!(
                f,
                "{}: no board ({})",
                self.file.display(),
                why.as_deref().unwrap_or("")
            ),
        }
    }
}

/// A series of photos.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Captured {
    /// The folder.
    #[serde(skip)]
    pub dir: PathBuf,
    /// Each photo, in order.
    pub photos: Vec<Shot>,
    /// How many show the board.
    pub with_board: usize,
    /// The parts of the image no board has covered (`top left` …).
    pub uncovered: Vec<&'static str>,
}

impl fmt::Display for Captured {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let uncovered = if self.uncovered.is_empty() {
            "nothing".to_owned()
        } else {
            self.uncovered.join(", ")
        };
        writeln!(
            f,
            "{} of {} photos in {} show the board; not covered: {uncovered}",
            self.with_board,
            self.photos.len(),
            self.dir.display()
        )
    }
}

/// How a series is taken.
#[derive(Debug)]
pub struct Series<'a> {
    /// Photos to take (at most, when they come on cue).
    pub count: u32,
    /// When each photo is taken.
    pub pace: Pace<'a>,
}

/// When the photos of a series are taken.
#[derive(Debug)]
pub enum Pace<'a> {
    /// Every so often, paced from the first, so the board is moved in between.
    Every(Duration),
    /// One photo for each cue (a key press at the bench); the series ends when the sender is
    /// dropped (end of input).
    OnCue(&'a Receiver<()>),
}

/// The numbered photo `n` of a series in `dir`: `photo-NNN.png`.
pub fn photo_file(dir: &Path, n: u32) -> PathBuf {
    dir.join(format!("photo-{n:03}.png"))
}

/// One more than the highest `photo-NNN.png` in `dir` (1 when there is none), or `None` when the
/// highest is the last number there is: a new photo never overwrites one taken before, nor
/// wraps round onto one.
pub fn next_photo_number(dir: &Path) -> Option<u32> {
    let numbered = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|entry| {
            let name = entry.file_name().into_string().ok()?;
            name.strip_prefix("photo-")?
                .strip_suffix(".png")?
                .parse::<u32>()
                .ok()
        });
    numbered.max().map_or(Some(1), |n| n.checked_add(1))
}

/// Save `frame` in `dir` (made if absent) as the next numbered photo, never over a file there
/// (one that appears meanwhile, from another writer, moves it to the number after); its path.
pub fn save_new_photo(dir: &Path, frame: &image::RgbImage) -> Result<PathBuf, BenchError> {
    std::fs::create_dir_all(dir).map_err(|source| hephaestus_config::files::FileError::Write {
        path: dir.to_owned(),
        source,
    })?;
    let full = || BenchError::PhotoNumbers { dir: dir.to_owned() };
    let mut n = next_photo_number(dir).ok_or_else(full)?;
    // Bounded: each try that finds its number taken was beaten to it by another writer.
    for _ in 0..100 {
        let file = photo_file(dir, n);
        match hephaestus_config::files::save_image_new(&file, frame) {
            Ok(()) => return Ok(file),
            Err(e) if e.already_exists() => n = n.checked_add(1).ok_or_else(full)?,
            Err(e) => return Err(e.into()),
        }
    }
    Err(full())
}

/// Take `series` into `dir` (made if absent) as `photo-001.png` …, each searched for the board
/// of `options`; `on_shot` hears of each with the coverage so far. A set `stop` ends the series
/// before its next photo, keeping those taken.
pub fn capture_photos(
    camera: &mut OpenCamera,
    dir: &Path,
    series: Series,
    options: &PhotoOptions,
    stop: Option<&AtomicBool>,
    on_shot: &mut dyn FnMut(&Shot, &Coverage),
) -> Result<Captured, BenchError> {
    let mut coverage = Coverage::default();
    let mut photos = Vec::new();
    let start = Instant::now();
    let stopped = || stop.is_some_and(|s| s.load(Ordering::SeqCst));
    for k in 0..series.count {
        match series.pace {
            // Paced from the start, so the photos come every `interval` whatever each one took.
            Pace::Every(interval) => {
                let due = start + interval * k;
                while !stopped() && Instant::now() < due {
                    std::thread::sleep(
                        due.saturating_duration_since(Instant::now())
                            .min(Duration::from_millis(50)),
                    );
                }
            }
            // Waited for in short steps, so a stop is heard while no cue comes.
            Pace::OnCue(cues) => loop {
                if stopped() {
                    break;
                }
                match cues.recv_timeout(Duration::from_millis(50)) {
                    Ok(()) => break,
                    Err(RecvTimeoutError::Timeout) => {}
                    Err(RecvTimeoutError::Disconnected) => return Ok(captured(dir, photos, &coverage)),
                }
            },
        }
        if stopped() {
            break;
        }
        let frame = camera.frame()?;
        let size = [frame.width(), frame.height()];
        // Numbered after the photos already there: a second series never overwrites the first.
        let file = save_new_photo(dir, &frame)?;
        let gray = image::DynamicImage::ImageRgb8(frame).to_luma8();
        let photo = find_board(file.display().to_string(), &gray, options);
        let shot = match &photo.board {
            Ok(board) => {
                coverage.add(board.corners.iter().map(|c| c.pixel), size);
                Shot {
                    file,
                    board: Some(ShotBoard {
                        cols: board.cols,
                        rows: board.rows,
                        corners: board.corners.len(),
                    }),
                    miss: None,
                }
            }
            Err(why) => Shot {
                file,
                board: None,
                miss: Some(why.to_string()),
            },
        };
        on_shot(&shot, &coverage);
        photos.push(shot);
    }
    Ok(captured(dir, photos, &coverage))
}

fn captured(dir: &Path, photos: Vec<Shot>, coverage: &Coverage) -> Captured {
    Captured {
        dir: dir.to_owned(),
        with_board: photos.iter().filter(|s| s.board.is_some()).count(),
        photos,
        uncovered: coverage.uncovered(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn photo_numbers_follow_the_highest_never_wrap_and_never_overwrite() {
        let dir = tempfile::tempdir().unwrap();
        let frame = image::RgbImage::from_pixel(4, 3, image::Rgb([10, 20, 30]));
        assert_eq!(next_photo_number(dir.path()), Some(1));
        let first = save_new_photo(dir.path(), &frame).unwrap();
        assert!(first.ends_with("photo-001.png"), "{}", first.display());
        std::fs::write(dir.path().join("photo-041.png"), b"mine").unwrap();
        let next = save_new_photo(dir.path(), &frame).unwrap();
        assert!(next.ends_with("photo-042.png"), "{}", next.display());
        assert_eq!(std::fs::read(dir.path().join("photo-041.png")).unwrap(), b"mine");
        // The last number there is: the next would wrap onto photo-000 or photo-001.
        let last = dir.path().join("photo-4294967295.png");
        std::fs::write(&last, b"the last").unwrap();
        assert_eq!(next_photo_number(dir.path()), None);
        let err = save_new_photo(dir.path(), &frame).unwrap_err();
        assert!(err.to_string().contains("photo numbers run out"), "{err}");
        assert_eq!(std::fs::read(&last).unwrap(), b"the last");
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            4,
            "nothing else written"
        );
    }
}
