//! Changing one setting of a user's `hephaestus.toml` in place, keeping their comments, order
//! and layout (`toml_edit`): what `arm teach` and `calibrate board-to-robot` measure on the
//! user's own arm. The result is checked as a whole before it is handed back, so a value that
//! would make the file invalid (a home out of reach) is refused and the file stays as it was.

use std::path::Path;

use hephaestus_vision::BallColor;
use toml_edit::{Array, ArrayOfTables, DocumentMut, Item, Table, value};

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
}

impl Setting {
    /// Its key as the file spells it (`sorter.home_mm`, `sorter.bins[red].drop_mm`, …).
    pub fn key(&self) -> String {
        match self {
            Setting::Home(_) => "sorter.home_mm".into(),
            Setting::BinDrop(color, _) => format!("sorter.bins[{color}].drop_mm"),
            Setting::BoardToRobot(_) => "workspace.board_to_robot.matrix".into(),
        }
    }
}

/// Change `setting` in the configuration file at `path`: its comments and layout kept, the
/// whole checked first, then written whole or not at all. The one path every command that
/// writes a configuration takes.
pub fn write(path: &Path, setting: &Setting) -> Result<(), ConfigError> {
    let text = set(path, setting)?;
    Ok(files::write_atomic(path, text.as_bytes())?)
}

/// The text of the configuration file at `path` with `setting` changed, checked as a whole.
pub fn set(path: &Path, setting: &Setting) -> Result<String, ConfigError> {
    let text = files::read_text(path, files::TOML_LIMIT)?;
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
    match setting {
        Setting::Home(p) => {
            section(&mut doc, "sorter")?;
            doc["sorter"]["home_mm"] = value(numbers(p));
        }
        Setting::BinDrop(color, p) => {
            section(&mut doc, "sorter")?;
            let sorter = doc["sorter"].as_table_mut().expect("checked to be a table");
            let bins = sorter
                .entry("bins")
                .or_insert(Item::ArrayOfTables(ArrayOfTables::new()))
                .as_array_of_tables_mut()
                .ok_or_else(|| {
                    crate::document::invalid(
                        &text,
                        &origin,
                        "sorter.bins: must be [[sorter.bins]] tables".into(),
                    )
                })?;
            let entry = bins
                .iter_mut()
                .find(|t| t.get("color").and_then(Item::as_str) == Some(color.as_str()));
            match entry {
                Some(bin) => bin["drop_mm"] = value(numbers(p)),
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
            doc[name]["board_to_robot"]["matrix"] = value(rows);
        }
    }
    let new = doc.to_string();
    Config::parse(&new, &origin)?;
    Ok(new)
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
        let purple = BallColor::from("purple");
        let path = file("added", &new);
        let new = set(&path, &Setting::BinDrop(purple.clone(), [40.0, 120.0, 70.0])).expect("valid");
        let loaded = Config::from_toml_str(&new).expect("valid");
        assert_eq!(loaded.sorter.bins.len(), Config::default().sorter.bins.len() + 1);
        assert!(loaded.sorter.bin(&purple).is_some());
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
