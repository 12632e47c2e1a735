//! Changing one setting of a user's `hephaestus.toml` in place, keeping their comments, order
//! and layout (`toml_edit`): what `arm teach` and `calibrate board-to-robot` measure on the
//! user's own arm. The result is checked as a whole before it is handed back, so a value that
//! would make the file invalid (a home out of reach) is refused and the file stays as it was.

use std::path::Path;

use hephaestus_vision::{BallColor, ColorClass};
use toml_edit::{Array, ArrayOfTables, DocumentMut, Item, Table, value};

use crate::files::FileError;
use crate::{Config, ConfigError, files};

/// One measured setting.
#[derive(Debug, Clone, PartialEq)]
pub enum Setting {
    /// `[sorter] home_mm`.
    Home([f64; 3]),
    /// `drop_mm` of the `[[sorter.bins]]` entry of this colour (added when there is none).
    BinDrop(BallColor, [f64; 3]),
    /// `[workspace.board_to_robot] matrix`.
    BoardToRobot([[f64; 4]; 4]),
    /// The `[[vision.classes]]` (tuned at the console): each class's band and floors changed in
    /// its own table, tables of classes no longer given removed, new ones added.
    VisionClasses(Vec<ColorClass>),
    /// `offset_deg` of each of the three `[[arm.joints]]` (degrees).
    JointOffsets([f64; 3]),
}

impl Setting {
    /// Its key as the file spells it (`sorter.home_mm`, `sorter.bins[red].drop_mm`, …).
    pub fn key(&self) -> String {
        match self {
            Setting::Home(_) => "sorter.home_mm".into(),
            Setting::BinDrop(color, _) => format!("sorter.bins[{color}].drop_mm"),
            Setting::BoardToRobot(_) => "workspace.board_to_robot.matrix".into(),
            Setting::VisionClasses(_) => "vision.classes".into(),
            Setting::JointOffsets(_) => "arm.joints[].offset_deg".into(),
        }
    }
}

/// Change `setting` in the configuration file at `path`: its comments and layout kept, the
/// whole checked first, then written whole or not at all. The one path every command that
/// writes a configuration takes.
///
/// Through a symlink to the file it names (the link stays); never into a file marked read-only
/// or one the user could not write; one writer at a time (a lock file beside it, so concurrent
/// `teach`es each keep the other's change); the file's mode and owner kept; its byte-order mark
/// and line ends kept; refused when the result would pass the size every command reads.
pub fn write(path: &Path, setting: &Setting) -> Result<(), ConfigError> {
    write_all(path, std::slice::from_ref(setting))
}

/// Change every one of `settings` in the configuration file at `path` at once, as [`write`]
/// changes one: all of them or none.
pub fn write_all(path: &Path, settings: &[Setting]) -> Result<(), ConfigError> {
    let target = std::fs::canonicalize(path).map_err(|source| FileError::Io {
        path: path.to_owned(),
        source,
    })?;
    let refuse = |why: &str| {
        ConfigError::Read(FileError::Write {
            path: target.clone(),
            source: std::io::Error::new(std::io::ErrorKind::PermissionDenied, why.to_owned()),
        })
    };
    let meta = std::fs::metadata(&target).map_err(|source| FileError::Io {
        path: target.clone(),
        source,
    })?;
    // A directory, a device, a FIFO: no configuration, and nothing to lock or write beside it.
    if !meta.is_file() {
        return Err(ConfigError::Read(FileError::NotRegular {
            path: target.clone(),
            kind: files::kind_of(&meta),
        }));
    }
    // Marked read-only (even for a user the system would let write it), or not writable.
    if meta.permissions().readonly() || std::fs::OpenOptions::new().append(true).open(&target).is_err() {
        return Err(refuse("the file is read-only to you; nothing written"));
    }
    let _lock = lock_beside(&target)?;
    let text = set_all(&target, settings)?;
    if text.len() as u64 > files::TOML_LIMIT {
        return Err(refuse(&format!(
            "the result would be larger than the {} bytes a configuration may be; nothing written",
            files::TOML_LIMIT
        )));
    }
    files::write_atomic(&target, text.as_bytes())?;
    // Written by another user (root at the bench), the file stays its owner's.
    use std::os::unix::fs::MetadataExt;
    let _ = std::os::unix::fs::chown(&target, Some(meta.uid()), Some(meta.gid()));
    Ok(())
}

/// An exclusive lock on `.NAME.lock` beside the file, held while the guard lives.
fn lock_beside(target: &Path) -> Result<std::fs::File, ConfigError> {
    let name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let lock_path = target.with_file_name(format!(".{name}.lock"));
    let failed = |source| {
        ConfigError::Read(FileError::Write {
            path: lock_path.clone(),
            source,
        })
    };
    let lock = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&lock_path)
        .map_err(failed)?;
    lock.lock().map_err(failed)?;
    Ok(lock)
}

/// `item`'s value replaced by `new`, keeping what surrounds it (an inline comment after it).
fn replace(item: &mut Item, new: impl Into<toml_edit::Value>) {
    let mut new = new.into();
    if let Some(old) = item.as_value() {
        *new.decor_mut() = old.decor().clone();
    }
    *item = Item::Value(new);
}

/// The text of the configuration file at `path` with `setting` changed, checked as a whole.
pub fn set(path: &Path, setting: &Setting) -> Result<String, ConfigError> {
    set_all(path, std::slice::from_ref(setting))
}

/// The text of the configuration file at `path` with each of `settings` changed, checked as a
/// whole.
pub fn set_all(path: &Path, settings: &[Setting]) -> Result<String, ConfigError> {
    let whole = files::read_text(path, files::TOML_LIMIT)?;
    // A byte-order mark and Windows line ends are the user's: kept as they were.
    let (bom, text) = match whole.strip_prefix('\u{feff}') {
        Some(rest) => ("\u{feff}", rest.to_owned()),
        None => ("", whole.clone()),
    };
    let crlf = text.contains("\r\n");
    let origin = path.display().to_string();
    let mut doc: DocumentMut = text
        .parse()
        .map_err(|e: toml_edit::TomlError| ConfigError::Syntax {
            origin: origin.clone(),
            line: 0,
            column: 0,
            message: e.to_string(),
        })?;
    // Sections left out of the file are the built-in defaults; one is written out whole before
    // a key in it changes (a section in the file must be complete).
    let defaults: DocumentMut =
        Config::default()
            .to_toml_string()
            .parse()
            .map_err(|e: toml_edit::TomlError| ConfigError::Syntax {
                origin: "the built-in configuration".into(),
                line: 0,
                column: 0,
                message: e.to_string(),
            })?;
    let section = |doc: &mut DocumentMut, name: &str| -> Result<(), ConfigError> {
        if !doc.contains_key(name)
            && let Some(table) = defaults.get(name)
        {
            doc.insert(name, table.clone());
        }
        match doc.get(name) {
            Some(item) if item.is_table() => Ok(()),
            _ => Err(crate::document::invalid(
                &text,
                &origin,
                format!("{name}: must be a table"),
            )),
        }
    };
    for setting in settings {
        match setting {
            Setting::Home(p) => {
                section(&mut doc, "sorter")?;
                replace(&mut doc["sorter"]["home_mm"], numbers(p));
            }
            Setting::BinDrop(color, p) => {
                section(&mut doc, "sorter")?;
                let bins = tables(&mut doc, "sorter", "bins", &text, &origin)?;
                let entry = bins
                    .iter_mut()
                    .find(|t| t.get("color").and_then(Item::as_str) == Some(color.as_str()));
                match entry {
                    Some(bin) => replace(&mut bin["drop_mm"], numbers(p)),
                    None => {
                        let mut bin = Table::new();
                        bin["color"] = value(color.as_str());
                        bin["drop_mm"] = value(numbers(p));
                        bins.push(bin);
                    }
                }
            }
            Setting::BoardToRobot(m) => {
                // Into the section as the file names it: its old name, where it still uses that.
                let name = if doc.contains_key("camera") {
                    "camera"
                } else {
                    "workspace"
                };
                section(&mut doc, name)?;
                let mut rows = Array::new();
                for row in m {
                    // Exact: a rotation rounded would no longer be one.
                    rows.push(row.iter().copied().collect::<Array>());
                }
                replace(&mut doc[name]["board_to_robot"]["matrix"], rows);
            }
            Setting::VisionClasses(classes) => {
                section(&mut doc, "vision")?;
                let tables = tables(&mut doc, "vision", "classes", &text, &origin)?;
                tables.retain(|t| {
                    let name = t.get("name").and_then(Item::as_str);
                    classes.iter().any(|c| Some(c.name.as_str()) == name)
                });
                for class in classes {
                    let hue: Array = class.hue_deg.iter().map(|h| (h * 10.0).round() / 10.0).collect();
                    let floor = |v: f64| (v * 1000.0).round() / 1000.0;
                    let entry = tables
                        .iter_mut()
                        .find(|t| t.get("name").and_then(Item::as_str) == Some(class.name.as_str()));
                    match entry {
                        Some(table) => {
                            replace(&mut table["hue_deg"], hue);
                            replace(&mut table["min_saturation"], floor(class.min_saturation));
                            replace(&mut table["min_value"], floor(class.min_value));
                            if class.target {
                                table.remove("target");
                            } else {
                                replace(&mut table["target"], false);
                            }
                        }
                        None => {
                            let mut table = Table::new();
                            table["name"] = value(class.name.as_str());
                            table["hue_deg"] = value(hue);
                            table["min_saturation"] = value(floor(class.min_saturation));
                            table["min_value"] = value(floor(class.min_value));
                            if !class.target {
                                table["target"] = value(false);
                            }
                            tables.push(table);
                        }
                    }
                }
            }
            Setting::JointOffsets(offsets) => {
                section(&mut doc, "arm")?;
                let joints = tables(&mut doc, "arm", "joints", &text, &origin)?;
                if joints.len() != offsets.len() {
                    return Err(crate::document::invalid(
                        &text,
                        &origin,
                        format!(
                            "arm.joints: {} [[arm.joints]] tables, the arm has 3",
                            joints.len()
                        ),
                    ));
                }
                for (joint, offset) in joints.iter_mut().zip(offsets) {
                    // A thousandth of a degree: finer than a servo's step.
                    replace(&mut joint["offset_deg"], (offset * 1000.0).round() / 1000.0);
                }
            }
        }
    }
    let mut new = doc.to_string();
    if crlf {
        new = new.replace("\r\n", "\n").replace('\n', "\r\n");
    }
    let new = format!("{bom}{new}");
    Config::parse(&new, &origin)?;
    Ok(new)
}

/// The `[[SECTION.KEY]]` tables of `doc` (made when there are none); the section is a table.
fn tables<'d>(
    doc: &'d mut DocumentMut,
    section: &str,
    key: &str,
    text: &str,
    origin: &str,
) -> Result<&'d mut ArrayOfTables, ConfigError> {
    doc[section]
        .as_table_mut()
        .ok_or_else(|| crate::document::invalid(text, origin, format!("{section}: must be a table")))?
        .entry(key)
        .or_insert(Item::ArrayOfTables(ArrayOfTables::new()))
        .as_array_of_tables_mut()
        .ok_or_else(|| {
            crate::document::invalid(
                text,
                origin,
                format!("{section}.{key}: must be [[{section}.{key}]] tables"),
            )
        })
}

/// A measured position (mm) as a TOML array, to a hundredth of a millimetre: finer than the
/// arm can place its tool, so no digit of noise is written.
fn numbers(values: &[f64]) -> Array {
    values.iter().map(|v| (v * 100.0).round() / 100.0).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A configuration file holding `text`, removed when dropped.
    fn file(name: &str, text: &str) -> tempfile::TempPath {
        let f = tempfile::Builder::new()
            .prefix(&format!("hephaestus-edit-{name}-"))
            .suffix(".toml")
            .tempfile()
            .expect("a temporary file");
        std::fs::write(f.path(), text).expect("writes");
        f.into_temp_path()
    }

    fn home(path: &Path) -> [f64; 3] {
        Config::load(path).unwrap().sorter.home_mm
    }

    #[test]
    fn vision_classes_change_in_place_keeping_comments_and_a_bad_band_is_refused() {
        let text = Config::default()
            .to_commented_toml()
            .replace("name = \"orange\"", "name = \"orange\" # mine");
        let path = file("classes", &text);
        let mut classes = Config::default().vision.classes;
        classes[1].hue_deg = [18.0, 37.0];
        classes[1].min_saturation = 0.45;
        write(&path, &Setting::VisionClasses(classes.clone())).unwrap();
        let after = std::fs::read_to_string(&path).unwrap();
        assert!(after.contains("name = \"orange\" # mine"), "{after}");
        assert!(after.contains("# Hue band [from, to]"), "{after}");
        // The class recognised only to be rejected (pink) stays one.
        assert!(after.contains("target = false"), "{after}");
        assert_eq!(Config::load(&path).unwrap().vision.classes, classes);
        // Bands that overlap make no valid file: refused, the file as it was.
        let mut overlapping = classes.clone();
        overlapping[0].hue_deg = [335.0, 30.0];
        let refused = write(&path, &Setting::VisionClasses(overlapping));
        assert!(refused.is_err());
        // So does a class left out that a bin still takes.
        let refused = write(&path, &Setting::VisionClasses(classes[..3].to_vec()));
        assert!(refused.unwrap_err().to_string().contains("green"));
        assert_eq!(std::fs::read_to_string(&path).unwrap(), after);
    }

    #[test]
    fn the_board_and_the_joints_zero_change_together_even_in_a_file_without_an_arm() {
        let path = file("arm", "# my bench\n");
        let board = hephaestus_camera::BoardToRobot::default()
            .moved(12.0, -7.0, 0.05)
            .matrix;
        let settings = [
            Setting::BoardToRobot(board),
            Setting::JointOffsets([0.0, -1.5004, 1.0]),
        ];
        write_all(&path, &settings).unwrap();
        let after = Config::load(&path).unwrap();
        let offsets: Vec<f64> = after.arm.joints.iter().map(|j| j.offset_deg).collect();
        assert_eq!(offsets, [0.0, -1.5, 1.0]);
        assert_eq!(after.workspace.board_to_robot.matrix, board);
        assert!(std::fs::read_to_string(&path).unwrap().contains("# my bench"));
        // A file whose arm has two joints is refused whole: the board stays too.
        let two = Config::default()
            .to_toml_string()
            .replacen("[[arm.joints]]", "[[arm.gone]]", 1);
        let path = file("arm-two", &two);
        let err = write_all(&path, &settings).unwrap_err();
        assert!(err.to_string().contains("arm"), "{err}");
        assert_eq!(std::fs::read_to_string(&path).unwrap(), two);
    }

    #[test]
    fn through_a_symlink_into_the_file_it_names_keeping_mode_owner_bom_crlf_and_comments() {
        use std::os::unix::fs::{MetadataExt, PermissionsExt};
        let dir = tempfile::tempdir().unwrap();
        let real = dir.path().join("real.toml");
        let text = Config::default()
            .to_toml_string()
            .lines()
            .map(|l| {
                if l.starts_with("home_mm") {
                    format!("{l} # my home")
                } else {
                    l.to_owned()
                }
            })
            .collect::<Vec<_>>()
            .join("\r\n");
        std::fs::write(&real, format!("\u{feff}{text}\r\n")).unwrap();
        std::fs::set_permissions(&real, std::fs::Permissions::from_mode(0o600)).unwrap();
        // Owned by nobody (when the test runs as root, as CI does); a write keeps that.
        let nobody = std::os::unix::fs::chown(&real, Some(65534), Some(65534)).is_ok();
        let link = dir.path().join("hephaestus.toml");
        std::os::unix::fs::symlink(&real, &link).unwrap();
        write(&link, &Setting::Home([110.0, 5.0, 120.0])).unwrap();
        assert!(
            std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink(),
            "the link stays"
        );
        assert_eq!(home(&real), [110.0, 5.0, 120.0]);
        let written = std::fs::read_to_string(&real).unwrap();
        assert!(written.starts_with('\u{feff}'), "the BOM kept");
        assert!(!written.replace("\r\n", "").contains('\n'), "every line end CRLF");
        assert!(
            written.contains("home_mm = [110.0, 5.0, 120.0] # my home"),
            "{written}"
        );
        let meta = std::fs::metadata(&real).unwrap();
        assert_eq!(meta.permissions().mode() & 0o777, 0o600);
        if nobody {
            assert_eq!((meta.uid(), meta.gid()), (65534, 65534));
        }
    }

    #[test]
    fn a_read_only_file_or_one_that_would_pass_the_size_limit_is_left_as_it_was() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("ro.toml");
        std::fs::write(&path, Config::default().to_toml_string()).unwrap();
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o444)).unwrap();
        let err = write(&path, &Setting::Home([110.0, 5.0, 120.0])).unwrap_err();
        assert!(err.to_string().contains("read-only"), "{err}");
        assert_eq!(home(&path), Config::default().sorter.home_mm);
        // Just under the limit: a taught bin would carry it over, so nothing is written.
        let big = dir.path().join("big.toml");
        let base = Config::default().to_toml_string();
        // One byte under the limit; the new home is three characters longer than the old.
        let pad = files::TOML_LIMIT as usize - base.len() - 3;
        std::fs::write(&big, format!("#{}\n{base}", "x".repeat(pad))).unwrap();
        let before = std::fs::read(&big).unwrap();
        let err = write(&big, &Setting::Home([110.12, 5.37, 120.55])).unwrap_err();
        assert!(err.to_string().contains("larger than"), "{err}");
        assert_eq!(std::fs::read(&big).unwrap(), before);
    }

    #[test]
    fn a_link_to_a_device_fifo_or_directory_is_refused_and_nothing_is_made_beside_it() {
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("fifo");
        assert!(
            std::process::Command::new("mkfifo")
                .arg(&fifo)
                .status()
                .unwrap()
                .success()
        );
        let folder = dir.path().join("folder");
        std::fs::create_dir(&folder).unwrap();
        for (target, kind) in [
            (Path::new("/dev/null"), "character device"),
            (&fifo, "FIFO"),
            (&folder, "directory"),
        ] {
            let link = dir.path().join("hephaestus.toml");
            let _ = std::fs::remove_file(&link);
            std::os::unix::fs::symlink(target, &link).unwrap();
            let err = write(&link, &Setting::Home([110.0, 5.0, 120.0])).unwrap_err();
            assert!(err.to_string().contains(kind), "{err}");
        }
        // No lock file beside what the link named (`/dev/.null.lock`, `.fifo.lock`).
        assert!(!Path::new("/dev/.null.lock").exists());
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 3, "{names:?}");
    }

    #[test]
    fn concurrent_writers_each_keep_the_others_change() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("hephaestus.toml");
        let no_bins = Config::default().to_toml_string();
        let cut = no_bins.find("[[sorter.bins]]").unwrap();
        std::fs::write(&path, &no_bins[..cut]).unwrap();
        let threads: Vec<_> = ["red", "orange", "yellow", "green"]
            .into_iter()
            .enumerate()
            .map(|(k, color)| {
                let path = path.clone();
                std::thread::spawn(move || {
                    let p = [60.0 + 10.0 * k as f64, -140.0, 70.0];
                    write(&path, &Setting::BinDrop(color.into(), p)).unwrap();
                })
            })
            .collect();
        for t in threads {
            t.join().unwrap();
        }
        let bins = Config::load(&path).unwrap().sorter.bins;
        assert_eq!(bins.len(), 4, "{bins:?}");
    }

    #[test]
    fn a_fit_goes_into_the_section_as_the_file_names_it() {
        let old = Config::default()
            .to_toml_string()
            .replace("[workspace", "[camera");
        let path = file("renamed", &format!("# mine\n{old}"));
        let mut m = hephaestus_camera::BoardToRobot::default().matrix;
        m[0][3] += 5.0;
        let text = set(&path, &Setting::BoardToRobot(m)).unwrap();
        assert!(
            text.contains("[camera]") && !text.contains("[workspace]"),
            "{text}"
        );
        assert_eq!(
            Config::from_toml_str(&text)
                .unwrap()
                .workspace
                .board_to_robot
                .matrix,
            m
        );
    }

    #[test]
    fn comments_and_layout_stay_and_the_value_changes() {
        let config = Config::default().to_toml_string();
        let text = format!("# my bench\n{}", config.replace("[sorter]", "[sorter] # taught"));
        let path = file("keep", &text);
        let new = set(&path, &Setting::Home([120.0, 5.5, 90.25])).expect("a valid home");
        assert!(
            new.starts_with("# my bench\n") && new.contains("[sorter] # taught"),
            "{new}"
        );
        let loaded = Config::from_toml_str(&new).expect("valid");
        assert_eq!(loaded.sorter.home_mm, [120.0, 5.5, 90.25]);
        // Everything else as it was.
        let mut expected = Config::default();
        expected.sorter.home_mm = [120.0, 5.5, 90.25];
        assert_eq!(loaded, expected);
    }

    #[test]
    fn a_missing_section_is_written_whole_and_a_new_bin_added() {
        let path = file("missing", "# only a comment\n");
        let red = BallColor::from("red");
        let new = set(&path, &Setting::BinDrop(red.clone(), [60.0, -130.0, 70.0])).expect("valid");
        let loaded = Config::from_toml_str(&new).expect("valid");
        assert_eq!(
            loaded.sorter.bin(&red).map(|b| b.drop_mm),
            Some([60.0, -130.0, 70.0])
        );
        // A colour with a class and no bin gets one; a colour no class produces does not.
        let mut without_green = Config::default();
        without_green.sorter.bins.retain(|b| b.color.as_str() != "green");
        let path = file("added", &without_green.to_toml_string());
        let green = BallColor::from("green");
        let new = set(&path, &Setting::BinDrop(green.clone(), [40.0, 120.0, 70.0])).expect("valid");
        let loaded = Config::from_toml_str(&new).expect("valid");
        assert_eq!(loaded.sorter.bins.len(), Config::default().sorter.bins.len());
        assert!(loaded.sorter.bin(&green).is_some());
        let purple = Setting::BinDrop(BallColor::from("purple"), [40.0, 120.0, 70.0]);
        let err = set(&path, &purple).unwrap_err().to_string();
        assert!(err.contains("is no [vision] class"), "{err}");
    }

    #[test]
    fn a_value_that_breaks_the_file_is_refused() {
        let path = file("reach", &Config::default().to_toml_string());
        let err = set(&path, &Setting::Home([900.0, 0.0, 50.0])).expect_err("out of reach");
        assert!(err.to_string().contains("sorter.home_mm"), "{err}");
        let path = file("not-toml", "[sorter\n");
        assert!(matches!(
            set(&path, &Setting::Home([1.0, 2.0, 3.0])),
            Err(ConfigError::Syntax { .. })
        ));
    }
}
