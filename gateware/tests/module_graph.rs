//! The crate's modules import each other without circles, at file level (issue 11: `emit.rs`
//! and `project.rs` once imported each other). Only code outside `#[cfg(test)]` counts;
//! `lib.rs` and `mod.rs` files only declare modules and re-export, so a path through the crate
//! root (`crate::GatewareParams`) is followed to the module it re-exports from.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Module path (`blocks::framer`) of every source file under `src/`.
fn modules(src: &Path) -> BTreeMap<String, PathBuf> {
    let mut out = BTreeMap::new();
    let mut stack = vec![src.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
                continue;
            }
            if path.extension().is_none_or(|e| e != "rs") {
                continue;
            }
            let rel = path.strip_prefix(src).unwrap().with_extension("");
            let mut parts: Vec<String> = rel.iter().map(|p| p.to_string_lossy().into_owned()).collect();
            if parts.last().is_some_and(|p| p == "mod" || p == "lib") {
                parts.pop();
            }
            out.insert(parts.join("::"), path);
        }
    }
    out
}

/// The text before the first `#[cfg(test)]`, without comment lines.
fn non_test_code(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    let code = text.split("#[cfg(test)]").next().unwrap_or("");
    code.lines()
        .filter(|l| !l.trim_start().starts_with("//"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// Every path that starts at `crate::` or `super::`; a group (`use crate::{a, b::C}`) gives
/// one path per member.
fn paths(code: &str) -> Vec<String> {
    let is_path = |c: char| c.is_alphanumeric() || c == '_' || c == ':';
    let mut out = Vec::new();
    for start in ["crate::", "super::"] {
        let mut rest = code;
        while let Some(i) = rest.find(start) {
            let tail = &rest[i..];
            let end = tail.find(|c: char| !is_path(c)).unwrap_or(tail.len());
            let prefix = &tail[..end];
            if prefix.ends_with("::") && tail[end..].starts_with('{') {
                let group = &tail[end + 1..tail[end..].find('}').map_or(tail.len(), |j| end + j)];
                for member in group.split(',') {
                    let member: String = member.trim().chars().take_while(|&c| is_path(c)).collect();
                    out.push(format!("{prefix}{member}"));
                }
            } else {
                out.push(prefix.to_string());
            }
            rest = &tail[end..];
        }
    }
    out
}

/// The module a path refers to: the longest prefix that is a module file, the root's
/// re-exports followed.
fn target(
    path: &str,
    from: &str,
    mods: &BTreeMap<String, PathBuf>,
    reexports: &BTreeMap<String, String>,
) -> Option<String> {
    let parent = from.rsplit_once("::").map_or("", |(p, _)| p);
    let full = if let Some(r) = path.strip_prefix("super::") {
        if parent.is_empty() {
            r.to_string()
        } else {
            format!("{parent}::{r}")
        }
    } else {
        path.strip_prefix("crate::").unwrap_or(path).to_string()
    };
    let segs: Vec<&str> = full.split("::").filter(|s| !s.is_empty()).collect();
    for n in (1..=segs.len()).rev() {
        let m = segs[..n].join("::");
        if mods.contains_key(&m) {
            // A module that only declares submodules (blocks/mod.rs) is no node of its own.
            return Some(m);
        }
    }
    segs.first().and_then(|s| reexports.get(*s).cloned())
}

#[test]
fn no_module_imports_one_that_imports_it_back() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mods = modules(&src);
    // `pub use module::{A, B}` in lib.rs: A and B are found in `module`.
    let mut reexports = BTreeMap::new();
    for line in non_test_code(&mods[""]).lines() {
        let Some(rest) = line.trim().strip_prefix("pub use ") else {
            continue;
        };
        let (module, names) = rest.split_once("::").unwrap();
        for name in names.trim_matches(|c| "{};".contains(c)).split(',') {
            reexports.insert(name.trim().to_string(), module.to_string());
        }
    }
    assert!(reexports.contains_key("GatewareParams"), "{reexports:?}");
    let mut edges = Edges::new();
    for (m, path) in &mods {
        if m.is_empty() || path.ends_with("mod.rs") {
            continue;
        }
        for p in paths(&non_test_code(path)) {
            if let Some(t) = target(&p, m, &mods, &reexports) {
                if t != *m && !t.is_empty() && !mods[&t].ends_with("mod.rs") {
                    edges.entry(m.clone()).or_default().insert(t);
                }
            }
        }
    }
    // The known edges that matter: project uses emit, not the reverse.
    assert!(edges["project"].contains("emit"), "{edges:?}");
    assert!(
        !edges.get("emit").is_some_and(|e| e.contains("project")),
        "{edges:?}"
    );
    assert!(edges["emit"].contains("params"), "{edges:?}");
    if let Some(circle) = find_circle(&edges) {
        panic!("import circle: {}", circle.join(" -> "));
    }
    // The search does find one.
    let mut looped = edges.clone();
    looped.entry("emit".into()).or_default().insert("project".into());
    assert!(find_circle(&looped).is_some());
    eprintln!("{edges:#?}");
}

type Edges = BTreeMap<String, BTreeSet<String>>;

/// A circle of imports, if there is one (depth-first search for a back edge).
fn find_circle(edges: &Edges) -> Option<Vec<String>> {
    fn visit(
        m: &str,
        edges: &Edges,
        done: &mut BTreeSet<String>,
        trail: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        if let Some(i) = trail.iter().position(|t| t == m) {
            let mut circle = trail[i..].to_vec();
            circle.push(m.to_string());
            return Some(circle);
        }
        if done.contains(m) {
            return None;
        }
        trail.push(m.to_string());
        for t in edges.get(m).into_iter().flatten() {
            if let Some(c) = visit(t, edges, done, trail) {
                return Some(c);
            }
        }
        trail.pop();
        done.insert(m.to_string());
        None
    }
    let mut done = BTreeSet::new();
    edges
        .keys()
        .find_map(|m| visit(m, edges, &mut done, &mut Vec::new()))
}
