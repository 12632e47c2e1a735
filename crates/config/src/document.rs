//! A TOML document as the user wrote it: where a key sits (its line), and what serde quietly
//! dropped. Every TOML file the toolkit reads (configuration, camera, extrinsics) goes through
//! [`parse`] so the same errors come out for all of them.

use serde::Serialize;
use serde::de::DeserializeOwned;
use toml::Spanned;
use toml::de::{DeTable, DeValue};

use crate::ConfigError;

/// 1-based line and column of a byte offset.
pub(crate) fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
    (line, column)
}

/// The key whose value is at byte `offset`, as a dotted path from its section
/// (`webcam.controls.gain`): what a type error is about, from the line it is on.
fn key_at(text: &str, offset: usize) -> Option<String> {
    let offset = offset.min(text.len());
    let start = text[..offset].rfind('\n').map_or(0, |i| i + 1);
    let before = &text[start..offset];
    let name = |s: &str| {
        let key = s.rsplit(['{', ',']).next().unwrap_or(s).trim().trim_matches('"');
        (!key.is_empty()).then(|| key.to_owned())
    };
    let mut keys = Vec::new();
    let mut rest = before;
    while let Some(eq) = rest.find('=') {
        keys.extend(name(&rest[..eq]));
        rest = &rest[eq + 1..];
    }
    // Inside an inline table only the first key and the one the value belongs to.
    if keys.len() > 2 {
        keys.drain(1..keys.len() - 1);
    }
    if keys.is_empty() {
        return None;
    }
    let section = text[..start]
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| l.starts_with('['))
        .map(|l| l.trim_matches(['[', ']']).trim().to_owned());
    Some(section.into_iter().chain(keys).collect::<Vec<_>>().join("."))
}

/// One step of a key path: a table key or an array index.
enum Step<'a> {
    Key(&'a str),
    Index(usize),
}

/// `sorter.bins[1].drop_mm` → sorter, bins, 1, drop_mm.
fn steps(path: &str) -> Option<Vec<Step<'_>>> {
    let mut out = Vec::new();
    for part in path.split('.') {
        let (name, mut rest) = part.split_at(part.find('[').unwrap_or(part.len()));
        if !name.is_empty() {
            out.push(Step::Key(name));
        }
        while let Some(r) = rest.strip_prefix('[') {
            let end = r.find(']')?;
            out.push(Step::Index(r[..end].parse().ok()?));
            rest = &r[end + 1..];
        }
        if !rest.is_empty() {
            return None;
        }
    }
    Some(out)
}

/// The new name of a section renamed from `old` ([`crate::RENAMED_SECTIONS`]).
fn renamed(old: &str) -> Option<&'static str> {
    crate::RENAMED_SECTIONS
        .iter()
        .find(|(o, _)| *o == old)
        .map(|(_, new)| *new)
}

/// The line of the deepest part of `path` written in `text` (a key left to its default has
/// no line of its own: its table's is given). A section's key is found under the section's old
/// name too, where the file still uses it.
pub fn line_of(text: &str, path: &str) -> Option<usize> {
    line_as_written(text, path).or_else(|| {
        let (section, rest) = path.split_once('.').unwrap_or((path, ""));
        let (old, _) = crate::RENAMED_SECTIONS.iter().find(|(_, new)| *new == section)?;
        line_as_written(text, format!("{old}.{rest}").trim_end_matches('.'))
    })
}

fn line_as_written(text: &str, path: &str) -> Option<usize> {
    let doc = DeTable::parse(text).ok()?;
    let steps = steps(path)?;
    let mut at: Option<std::ops::Range<usize>> = None;
    let mut value: Option<&DeValue> = None;
    let mut table = Some(doc.get_ref());
    for step in &steps {
        let next = match (step, table, value) {
            (Step::Key(k), Some(t), _) => t.iter().find(|(name, _)| name.get_ref() == k).map(|(n, v)| {
                at = Some(n.span());
                v
            }),
            (Step::Index(i), _, Some(DeValue::Array(a))) => a.get(*i).inspect(|v| at = Some(v.span())),
            _ => None,
        };
        let Some(next) = next else { break };
        value = Some(next.get_ref());
        table = match next.get_ref() {
            DeValue::Table(t) => Some(t),
            _ => None,
        };
    }
    at.map(|span| line_column(text, span.start).0)
}

/// The first array in `written` longer than the same array in `kept` (serde fills a
/// fixed-size array and ignores what follows): its key path, length and kept length.
fn dropped(written: &DeValue, kept: &toml::Value, path: &str) -> Option<(String, usize, usize)> {
    match (written, kept) {
        (DeValue::Table(w), toml::Value::Table(k)) => w.iter().find_map(|(name, v)| {
            let name = name.get_ref();
            let inner = if path.is_empty() {
                name.to_string()
            } else {
                format!("{path}.{name}")
            };
            // A section under its old name is the same section (kept under the new one).
            let kept = k.get(name.as_ref()).or_else(|| {
                let renamed = path.is_empty().then(|| renamed(name))??;
                k.get(renamed)
            });
            kept.and_then(|kv| dropped(v.get_ref(), kv, &inner))
        }),
        (DeValue::Array(w), toml::Value::Array(k)) => {
            if w.len() > k.len() {
                return Some((path.to_owned(), w.len(), k.len()));
            }
            w.iter()
                .zip(k)
                .enumerate()
                .find_map(|(i, (wv, kv))| dropped(wv.get_ref(), kv, &format!("{path}[{i}]")))
        }
        _ => None,
    }
}

/// Deserialise `text` as a `T`: syntax and type errors with their line and column, and an
/// array with more elements than its key takes refused (naming the key and line) instead of
/// cut short.
pub fn parse<T: DeserializeOwned + Serialize>(text: &str, origin: &str) -> Result<T, ConfigError> {
    let value: T = toml::from_str(text).map_err(|e| match e.span() {
        Some(span) => {
            let (line, column) = line_column(text, span.start);
            let message = e.message().trim();
            ConfigError::Syntax {
                origin: origin.to_owned(),
                line,
                column,
                message: match key_at(text, span.start) {
                    Some(key) => format!("{key}: {message}"),
                    None => message.to_owned(),
                },
            }
        }
        // A check inside a type's deserialiser: its message names the key.
        None => invalid(text, origin, e.message().trim().to_owned()),
    })?;
    let written: Spanned<DeTable> = DeTable::parse(text).map_err(|e| ConfigError::Syntax {
        origin: origin.to_owned(),
        line: 0,
        column: 0,
        message: e.message().trim().to_owned(),
    })?;
    // A value that does not serialise back (none of ours) has nothing to compare against.
    if let Ok(kept) = toml::Value::try_from(&value)
        && let Some((key, got, takes)) = dropped(&DeValue::Table(written.into_inner()), &kept, "")
    {
        return Err(invalid(
            text,
            origin,
            format!("{key}: takes {takes} values, {got} given"),
        ));
    }
    Ok(value)
}

/// A validation message of the form `key.path: what is wrong` as an error naming the line the
/// key is on.
pub fn invalid(text: &str, origin: &str, message: String) -> ConfigError {
    let key = message
        .split_once(": ")
        .map(|(k, _)| k)
        .filter(|k| !k.contains(' '));
    ConfigError::Invalid {
        origin: origin.to_owned(),
        line: key.and_then(|k| line_of(text, k)),
        message,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "[arm]\nx = 1\n\n[[sorter.bins]]\ncolor = \"red\"\n\n[[sorter.bins]]\ncolor = \"green\"\ndrop_mm = [1, 2, 3]\n";

    #[test]
    fn keys_are_found_on_their_lines() {
        assert_eq!(line_of(TEXT, "arm.x"), Some(2));
        assert_eq!(line_of(TEXT, "sorter.bins[1].color"), Some(8));
        assert_eq!(line_of(TEXT, "sorter.bins[1].drop_mm"), Some(9));
        assert_eq!(line_of(TEXT, "sorter.bins[1].drop_mm[2]"), Some(9));
        // A key left out: its table's line.
        assert_eq!(line_of(TEXT, "sorter.bins[0].drop_mm"), Some(4));
        assert_eq!(line_of(TEXT, "nothing.here"), None);
    }

    #[derive(Debug, serde::Deserialize, Serialize)]
    struct Pair {
        hue: [f64; 2],
        rows: Vec<[f64; 2]>,
    }

    #[test]
    fn extra_array_elements_are_an_error_naming_key_and_line() {
        let ok: Pair = parse("hue = [1, 2]\nrows = [[1, 2]]\n", "t").unwrap();
        assert_eq!(ok.hue, [1.0, 2.0]);
        let err = parse::<Pair>("hue = [1, 2, 3]\nrows = []\n", "t")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("line 1") && err.contains("hue: takes 2 values, 3 given"),
            "{err}"
        );
        let err = parse::<Pair>("hue = [1, 2]\nrows = [[1, 2], [3, 4, 5]]\n", "t")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("line 2") && err.contains("rows[1]: takes 2"),
            "{err}"
        );
    }
}
