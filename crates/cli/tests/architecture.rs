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
