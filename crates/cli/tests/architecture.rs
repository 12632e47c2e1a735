//! ARCHITECTURE.md's crate table is the dependency graph as it is: each crate's row lists its
//! workspace dependencies exactly, and every crate has a row.
// Helpers outside #[test] functions unwrap too: a failure there is the test failing.
#![allow(clippy::unwrap_used)]

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

fn root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

/// Each crate's workspace dependencies, from its Cargo.toml.
fn manifests() -> BTreeMap<String, BTreeSet<String>> {
    let mut graph = BTreeMap::new();
    for entry in std::fs::read_dir(root().join("crates")).unwrap() {
        let manifest = entry.unwrap().path().join("Cargo.toml");
        let Ok(text) = std::fs::read_to_string(&manifest) else {
            continue;
        };
        let toml: toml::Table = text.parse().unwrap();
        let name = toml["package"]["name"].as_str().unwrap();
        let deps = toml
            .get("dependencies")
            .and_then(|d| d.as_table())
            .map(|d| {
                d.keys()
                    .filter_map(|k| k.strip_prefix("hephaestus-"))
                    .map(str::to_owned)
                    .collect()
            })
            .unwrap_or_default();
        graph.insert(name.strip_prefix("hephaestus-").unwrap().to_owned(), deps);
    }
    graph
}

/// The crate table of ARCHITECTURE.md: crate → its "depends on" column.
fn documented() -> BTreeMap<String, BTreeSet<String>> {
    let text = std::fs::read_to_string(root().join("ARCHITECTURE.md")).unwrap();
    let mut graph = BTreeMap::new();
    for line in text.lines() {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        let [_, krate, deps, _, _, _] = cells.as_slice() else {
            continue;
        };
        let Some(name) = krate.strip_prefix('`').and_then(|k| k.strip_suffix('`')) else {
            continue;
        };
        let deps = deps
            .split(',')
            .map(str::trim)
            .filter(|d| !d.is_empty() && *d != "—")
            .map(str::to_owned)
            .collect();
        graph.insert(name.to_owned(), deps);
    }
    graph
}

#[test]
fn the_crate_table_is_the_dependency_graph() {
    let (real, doc) = (manifests(), documented());
    assert_eq!(
        real.keys().collect::<Vec<_>>(),
        doc.keys().collect::<Vec<_>>(),
        "every crate has one row"
    );
    for (name, deps) in &real {
        assert_eq!(&doc[name], deps, "ARCHITECTURE.md's row for `{name}`");
    }
}

#[test]
fn nothing_below_the_scenario_depends_on_the_simulator() {
    let graph = manifests();
    // Everything a crate pulls in, transitively.
    fn reach(graph: &BTreeMap<String, BTreeSet<String>>, from: &str, seen: &mut BTreeSet<String>) {
        for d in &graph[from] {
            if seen.insert(d.clone()) {
                reach(graph, d, seen);
            }
        }
    }
    for name in ["sorter", "viz", "config", "arm", "link", "record", "bench"] {
        let mut seen = BTreeSet::new();
        reach(&graph, name, &mut seen);
        assert!(!seen.contains("sim"), "`{name}` reaches the simulator: {seen:?}");
    }
}

#[test]
fn the_readme_points_inside_the_repository() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    assert!(
        !readme.contains("../shared"),
        "README.md points outside the repository"
    );
    assert!(readme.contains("ARCHITECTURE.md"));
}

/// A source file's lines above its `#[cfg(test)]` module (all of them when it has none).
fn code_lines(text: &str) -> usize {
    text.lines()
        .take_while(|l| !l.starts_with("#[cfg(test)]"))
        .count()
}

/// Every `.rs` file under `dir`.
fn rust_files(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut files = Vec::new();
    let mut todo = vec![dir.to_owned()];
    while let Some(d) = todo.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let p = entry.unwrap().path();
            if p.is_dir() {
                todo.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                files.push(p);
            }
        }
    }
    files
}

#[test]
fn no_library_file_is_over_600_lines() {
    let mut long = Vec::new();
    for krate in std::fs::read_dir(root().join("crates")).unwrap() {
        let src = krate.unwrap().path().join("src");
        if !src.is_dir() {
            continue;
        }
        for file in rust_files(&src) {
            let n = code_lines(&std::fs::read_to_string(&file).unwrap());
            if n > 600 {
                long.push(format!("{} ({n} lines)", file.display()));
            }
        }
    }
    assert!(long.is_empty(), "split these by what their parts do: {long:?}");
}

/// The detector's image primitives are a crate of their own, which knows nothing of balls:
/// `hephaestus-imgproc` depends on no crate of the workspace, and `hephaestus-vision` keeps none
/// of the primitives' modules (it reads them from imgproc) and no file over 400 lines of code.
#[test]
fn the_image_primitives_live_apart_from_the_judging() {
    let graph = manifests();
    assert!(graph["imgproc"].is_empty(), "{:?}", graph["imgproc"]);
    assert!(graph["vision"].contains("imgproc"));
    let vision = root().join("crates/vision/src");
    for module in [
        "regions",
        "mask",
        "distance",
        "denoise",
        "white_balance",
        "bands/mod",
    ] {
        assert!(
            root().join(format!("crates/imgproc/src/{module}.rs")).exists(),
            "imgproc/src/{module}.rs"
        );
    }
    // The classifying pass and its lanes too: no primitive, and no SIMD of the pass, in vision.
    for module in [
        "regions",
        "distance",
        "denoise",
        "white_balance",
        "lanes",
        "pass",
        "bands",
    ] {
        assert!(
            !vision.join(format!("{module}.rs")).exists(),
            "vision/src/{module}.rs"
        );
    }
    // The judge dispatches: no strategy judges a region itself (only the judge's files call
    // `evaluate`).
    for file in rust_files(&vision) {
        let text = std::fs::read_to_string(&file).unwrap();
        let name = file.file_name().unwrap().to_string_lossy().into_owned();
        if !["judge.rs", "verdict.rs", "detect.rs"].contains(&name.as_str()) {
            assert!(
                !text.contains(".evaluate("),
                "{} judges a region itself",
                file.display()
            );
        }
    }
    // The judge's files, and the primitives', are short enough to read one at a time.
    for file in rust_files(&vision)
        .into_iter()
        .chain(rust_files(&root().join("crates/imgproc/src")))
    {
        let n = code_lines(&std::fs::read_to_string(&file).unwrap());
        assert!(
            n <= 400,
            "{} has {n} lines of code (the bound is 400)",
            file.display()
        );
    }
    // No primitive speaks of what it finds.
    for file in rust_files(&root().join("crates/imgproc/src")) {
        let text = std::fs::read_to_string(&file).unwrap();
        let code = &text[..text.find("#[cfg(test)]").unwrap_or(text.len())];
        assert!(
            !code.contains("hephaestus_vision") && !code.contains("BallColor"),
            "{}",
            file.display()
        );
    }
}

/// The command line parses, prints and picks exit codes; whatever grows past this belongs in a
/// library, where the console and the Python package can call it too. Counted: the lines of
/// code, not the blank ones nor the doc comments (`--help`'s text, which should grow). Raised
/// from 2,200 to 2,300 with `console` (its arguments, and its two ways in: the bench named or
/// the simulated one), whose every part below the arguments is the console's and scenario's;
/// to 2,400 with the ROS 2 options (`--mcap`, `--ros-namespace`: their arguments, the
/// recorder's start and finish on each way a run goes), whose every part is `hephaestus-ros2`'s;
/// to 2,500 with the live ones (`--ros2`, `--foxglove`, `--ros-domain`, `--ros2-commands`) on
/// `sort`, `console` and `emulate --world`: their arguments and, per command, what a stop from
/// ROS stops and where what the session says goes; the sessions, servers and the world's
/// mirroring are `hephaestus-ros2`'s (`run`); to 2,600 with `calibrate arm-by-camera` (its
/// arguments, the Enter it waits for with Ctrl-C heard, the bound it writes under), whose poses,
/// sightings and fit are `hephaestus-bench`'s.
#[test]
fn the_cli_stays_a_thin_layer() {
    let lines: usize = rust_files(&root().join("crates/cli/src"))
        .iter()
        .map(|f| {
            let text = std::fs::read_to_string(f).unwrap();
            text.lines()
                .map(str::trim)
                .filter(|l| !l.is_empty() && !l.starts_with("///") && !l.starts_with("//!"))
                .count()
        })
        .sum();
    assert!(
        lines < 2600,
        "crates/cli/src has {lines} lines of code (the bound is 2,600)"
    );
}

#[test]
fn the_cli_modules_import_no_cycle_and_no_unsafe() {
    let src = root().join("crates/cli/src");
    let mut uses: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for file in rust_files(&src) {
        let name = file.file_stem().unwrap().to_string_lossy().into_owned();
        let text = std::fs::read_to_string(&file).unwrap();
        let code = &text[..text.find("#[cfg(test)]").unwrap_or(text.len())];
        assert!(!code.contains("unsafe "), "{name}.rs has `unsafe`");
        let named: BTreeSet<String> = code
            .match_indices("crate::")
            .filter_map(|(i, _)| {
                let rest = &code[i + "crate::".len()..];
                let module: String = rest
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                (!module.is_empty() && module != name).then_some(module)
            })
            .collect();
        uses.insert(name, named);
    }
    // Depth-first: a module met again on the path is a cycle.
    fn visit(
        uses: &BTreeMap<String, BTreeSet<String>>,
        m: &str,
        path: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) {
        if done.contains(m) {
            return;
        }
        assert!(!path.iter().any(|p| p == m), "a cycle: {path:?} → {m}");
        path.push(m.to_owned());
        for next in uses.get(m).into_iter().flatten() {
            visit(uses, next, path, done);
        }
        path.pop();
        done.insert(m.to_owned());
    }
    let mut done = BTreeSet::new();
    for m in uses.keys() {
        visit(&uses, m, &mut Vec::new(), &mut done);
    }
    assert!(uses.contains_key("main") && uses.len() > 5, "{uses:?}");
}

/// Errors keep their type: no function of any crate returns `Result<_, String>`, but for the
/// command line's value parsers (clap wants a message there), each named as a `value_parser`.
#[test]
fn no_result_of_a_bare_string_outside_the_value_parsers() {
    let cli: String = rust_files(&root().join("crates/cli/src"))
        .iter()
        .map(|f| std::fs::read_to_string(f).unwrap())
        .collect();
    let mut bare = Vec::new();
    for krate in std::fs::read_dir(root().join("crates")).unwrap() {
        let src = krate.unwrap().path().join("src");
        if !src.is_dir() {
            continue;
        }
        for file in rust_files(&src) {
            let text = std::fs::read_to_string(&file).unwrap();
            let code = &text[..text.find("#[cfg(test)]").unwrap_or(text.len())];
            for line in code
                .lines()
                .filter(|l| l.contains("fn ") && l.contains(", String>"))
            {
                let name: String = line[line.find("fn ").unwrap() + 3..]
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                let parser = cli.contains(&format!("value_parser = {name}"))
                    || cli.contains(&format!("value_parser = crate::units::{name}"));
                if !parser {
                    bare.push(format!("{}: {}", file.display(), line.trim()));
                }
            }
        }
    }
    assert!(bare.is_empty(), "give these a typed error: {bare:?}");
}
