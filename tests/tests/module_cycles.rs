//! No modules of a crate import each other in a cycle (README, "Architecture"), each module
//! taken with its sub-modules: read from the `use` lines and `crate::`/`super::` paths of
//! every source file, comments left out.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Every `.rs` file below `dir`.
fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The module path of a source file: `maps::generate` for `src/maps/generate.rs`, `maps` for
/// `src/maps/mod.rs`, the empty path for `src/lib.rs`.
fn module_of(src: &Path, file: &Path) -> Vec<String> {
    let mut parts: Vec<String> = file
        .strip_prefix(src)
        .unwrap()
        .with_extension("")
        .iter()
        .map(|p| p.to_string_lossy().into_owned())
        .collect();
    if matches!(parts.last().map(String::as_str), Some("mod" | "lib" | "main")) {
        parts.pop();
    }
    parts
}

/// The paths a file names, `crate::a::b` and `super::c` with `{...}` groups expanded, each
/// as its segments (the first is `crate` or `super`).
fn named_paths(text: &str) -> Vec<Vec<String>> {
    // A unit-test module (`#[cfg(test)] mod ...`, by the crates' convention the file's last
    // item) may build its cases from any module: it is not part of the library's imports.
    let lines: Vec<&str> = text.lines().collect();
    let tests = lines
        .windows(2)
        .position(|w| w[0].trim() == "#[cfg(test)]" && w[1].trim_start().starts_with("mod "))
        .unwrap_or(lines.len());
    let code: String = lines[..tests]
        .iter()
        .filter(|l| !l.trim_start().starts_with("//"))
        .map(|l| format!("{l}\n"))
        .collect();
    let mut out = Vec::new();
    let bytes: Vec<char> = code.chars().collect();
    let mut i = 0;
    while i < bytes.len() {
        let rest: String = bytes[i..bytes.len().min(i + 8)].iter().collect();
        let boundary =
            i == 0 || !(bytes[i - 1].is_alphanumeric() || bytes[i - 1] == '_' || bytes[i - 1] == ':');
        let root = ["crate::", "super::"].into_iter().find(|r| rest.starts_with(r));
        let (Some(root), true) = (root, boundary) else {
            i += 1;
            continue;
        };
        // Read `root::seg::seg...` and, at a `{`, each item of the group.
        let mut j = i + root.len();
        let mut segments = vec![root.trim_end_matches("::").to_string()];
        loop {
            let start = j;
            while j < bytes.len() && (bytes[j].is_alphanumeric() || bytes[j] == '_') {
                j += 1;
            }
            if j > start {
                segments.push(bytes[start..j].iter().collect());
            }
            if j + 1 < bytes.len() && bytes[j] == ':' && bytes[j + 1] == ':' {
                j += 2;
                if j < bytes.len() && bytes[j] == '{' {
                    let end = (j..bytes.len()).find(|&k| bytes[k] == '}').unwrap_or(bytes.len());
                    let group: String = bytes[j + 1..end].iter().collect();
                    for item in group.split(',') {
                        let first = item.trim().split("::").next().unwrap_or("").trim();
                        let first = first.split_whitespace().next().unwrap_or("");
                        if !first.is_empty() && first != "self" {
                            let mut s = segments.clone();
                            s.push(first.to_string());
                            out.push(s);
                        }
                    }
                    j = end;
                    break;
                }
                continue;
            }
            break;
        }
        out.push(segments);
        i = j.max(i + 1);
    }
    out
}

/// The module of `modules` that `segments` (starting with `crate` or `super`) names from
/// `current`: the longest known prefix.
fn resolve(modules: &BTreeSet<Vec<String>>, current: &[String], segments: &[String]) -> Option<Vec<String>> {
    let mut base: Vec<String> = Vec::new();
    let mut rest = segments;
    if rest.first().map(String::as_str) == Some("crate") {
        rest = &rest[1..];
    } else {
        // `super` of module a::b is a, whether a::b is `a/b.rs` or `a/b/mod.rs`.
        base = current.to_vec();
        while rest.first().map(String::as_str) == Some("super") {
            base.pop();
            rest = &rest[1..];
        }
    }
    (1..=rest.len()).rev().map(|k| [base.clone(), rest[..k].to_vec()].concat()).find(|m| modules.contains(m))
}

/// The cycles among sibling modules, each module with all its sub-modules: `a` imports `b`
/// when any file in `a`'s tree names anything in `b`'s. Each cycle as its modules, in order.
fn cycles_of(src: &Path) -> Vec<String> {
    let mut files = Vec::new();
    sources(src, &mut files);
    let modules: BTreeSet<Vec<String>> = files.iter().map(|f| module_of(src, f)).collect();
    let mut edges: BTreeMap<Vec<String>, BTreeSet<Vec<String>>> = BTreeMap::new();
    for file in &files {
        let current = module_of(src, file);
        let text = std::fs::read_to_string(file).unwrap();
        for segments in named_paths(&text) {
            let Some(target) = resolve(&modules, &current, &segments) else { continue };
            // A module and its own ancestors or descendants are one unit.
            if target.starts_with(&current) || current.starts_with(&target) {
                continue;
            }
            // The two sibling subtrees the import crosses: below the deepest common ancestor.
            let common = current.iter().zip(&target).take_while(|(a, b)| a == b).count();
            edges.entry(current[..=common].to_vec()).or_default().insert(target[..=common].to_vec());
        }
    }
    let mut cycles = BTreeSet::new();
    for start in edges.keys() {
        if let Some(path) = path_back(&edges, start) {
            // One rotation of each cycle: starting from its least module.
            let least = path.iter().enumerate().min_by_key(|(_, m)| *m).map_or(0, |(k, _)| k);
            let rotated: Vec<String> =
                path[least..].iter().chain(&path[..least]).map(|m| m.join("::")).collect();
            cycles.insert(rotated.join(" -> "));
        }
    }
    cycles.into_iter().collect()
}

/// A shortest path of imports from `start` back to itself (breadth first), without `start`
/// repeated at the end.
fn path_back(
    edges: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>,
    start: &Vec<String>,
) -> Option<Vec<Vec<String>>> {
    let mut previous: BTreeMap<&Vec<String>, &Vec<String>> = BTreeMap::new();
    let mut queue = std::collections::VecDeque::from([start]);
    while let Some(module) = queue.pop_front() {
        for next in edges.get(module).into_iter().flatten() {
            if next == start {
                let mut path = vec![module.clone()];
                let mut at = module;
                while at != start {
                    at = previous[at];
                    path.push(at.clone());
                }
                path.reverse();
                return Some(path);
            }
            if !previous.contains_key(next) && next != start {
                previous.insert(next, module);
                queue.push_back(next);
            }
        }
    }
    None
}

#[test]
fn no_two_modules_of_any_crate_import_each_other() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut found = Vec::new();
    for krate in [
        "policy-core",
        "drivers/kobuki-protocol",
        "drivers/scip2",
        "controller",
        "navsim",
        "trainer",
        "firmware-sim",
        "ros",
    ] {
        let cycles = cycles_of(&root.join(krate).join("src"));
        if !cycles.is_empty() {
            found.push(format!("{krate}: {cycles:?}"));
        }
    }
    assert!(found.is_empty(), "{found:#?}");
}

#[test]
fn the_reader_finds_a_planted_cycle() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path();
    std::fs::create_dir_all(src.join("maps")).unwrap();
    std::fs::write(src.join("lib.rs"), "pub mod maps;\npub mod sim;\n").unwrap();
    std::fs::write(src.join("sim.rs"), "use crate::maps::{load, Map};\n// crate::nothing\n").unwrap();
    std::fs::write(src.join("maps/mod.rs"), "pub mod load;\n").unwrap();
    std::fs::write(src.join("maps/load.rs"), "fn f() { super::super::sim::g() }\n").unwrap();
    assert_eq!(cycles_of(src), ["maps -> sim"]);
}

#[test]
fn the_reader_finds_a_cycle_between_modules_that_no_two_files_have() {
    // sim -> maps::load, maps::render -> sim: no file imports a file that imports it back.
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path();
    std::fs::create_dir_all(src.join("maps")).unwrap();
    std::fs::write(src.join("lib.rs"), "pub mod maps;\npub mod sim;\npub mod io;\n").unwrap();
    std::fs::write(src.join("sim.rs"), "use crate::maps::load::Map;\n").unwrap();
    std::fs::write(src.join("maps/mod.rs"), "pub mod load;\npub mod render;\n").unwrap();
    std::fs::write(src.join("maps/load.rs"), "use crate::io::read;\n").unwrap();
    std::fs::write(src.join("maps/render.rs"), "use crate::sim::Pose;\n").unwrap();
    std::fs::write(src.join("io.rs"), "").unwrap();
    assert_eq!(cycles_of(src), ["maps -> sim"]);
}
