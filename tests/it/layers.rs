//! The layer rules of `docs/architecture.md`, checked on the source: each
//! layer imports only the layers below it, and no module imports one that
//! (through others) imports it back.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// What each top-level module may import (the crate root's own items, such
/// as `crate::report`, are open to all).
fn allowed(layer: &str) -> Option<&'static [&'static str]> {
    Some(match layer {
        "bullet" => &[],
        "rock" => &["bullet"],
        "env" | "single_drop" | "render" => &["bullet", "rock", "env"],
        "policy" => &["bullet", "rock", "env"],
        "plan" => &["bullet", "rock", "env", "policy"],
        "learn" => &["bullet", "rock", "env", "policy", "plan"],
        "capi" => &[
            "bullet",
            "rock",
            "env",
            "policy",
            "plan",
            "learn",
            "single_drop",
            "render",
        ],
        _ => return None,
    })
}

fn src() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("src")
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            if p.file_name().is_some_and(|n| n != "bin") {
                rust_files(&p, out);
            }
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The code of a file without its comments (line comments only: the crate
/// has no block comments) and without its `#[cfg(test)]` tail.
fn code(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    let text = text.split("#[cfg(test)]").next().unwrap_or("").to_string();
    text.lines()
        .map(|l| match l.find("//") {
            Some(k) => &l[..k],
            None => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// Paths named after `prefix` (`crate::` or `super::`), braces expanded one
/// level: `crate::env::{Action, observe::X}` gives `env::Action` and
/// `env::observe::X`.
fn paths_after(code: &str, prefix: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let ident = |c: char| c.is_alphanumeric() || c == '_';
    for (k, _) in code.match_indices(prefix) {
        if k > 0 && code[..k].ends_with(|c: char| ident(c) || c == ':') {
            continue;
        }
        let rest = &code[k + prefix.len()..];
        let head: String = rest.chars().take_while(|&c| ident(c) || c == ':').collect();
        let head: Vec<String> = head
            .split("::")
            .filter(|s| !s.is_empty())
            .map(String::from)
            .collect();
        let after = &rest[rest
            .find(|c: char| !(ident(c) || c == ':'))
            .unwrap_or(rest.len())..];
        if after.starts_with('{') {
            let inner = &after[1..after.find('}').unwrap_or(after.len())];
            for item in inner.split(',') {
                let mut p = head.clone();
                p.extend(
                    item.trim()
                        .split("::")
                        .map(|s| s.trim().to_string())
                        .filter(|s| !s.is_empty() && s != "self" && !s.contains('{')),
                );
                out.push(p);
            }
        } else {
            out.push(head);
        }
    }
    out
}

/// The file a path inside the crate names: the deepest module file along it.
fn file_of(segments: &[String]) -> Option<PathBuf> {
    let mut best = None;
    let mut dir = src();
    for s in segments {
        let file = dir.join(format!("{s}.rs"));
        let module = dir.join(s).join("mod.rs");
        if module.is_file() {
            best = Some(module);
            dir = dir.join(s);
        } else if file.is_file() {
            best = Some(file);
            break;
        } else {
            break;
        }
    }
    best
}

fn layer_of(file: &Path) -> String {
    let rel = file.strip_prefix(src()).unwrap();
    let first = rel
        .components()
        .next()
        .unwrap()
        .as_os_str()
        .to_string_lossy();
    first.trim_end_matches(".rs").to_string()
}

/// Every file and the files it imports from (a `mod.rs` re-exporting its
/// own children is not an import).
fn graph() -> BTreeMap<PathBuf, BTreeSet<PathBuf>> {
    let mut files = Vec::new();
    rust_files(&src(), &mut files);
    let mut g = BTreeMap::new();
    for f in &files {
        let code = code(f);
        let here: Vec<String> = f
            .strip_prefix(src())
            .unwrap()
            .with_extension("")
            .components()
            .map(|c| c.as_os_str().to_string_lossy().to_string())
            .filter(|c| c != "mod")
            .collect();
        let mut targets = BTreeSet::new();
        for p in paths_after(&code, "crate::") {
            if let Some(t) = file_of(&p) {
                targets.insert(t);
            }
        }
        // super:: is the parent module of a file (of a mod.rs: its parent's parent).
        let parent: Vec<String> = here[..here.len().saturating_sub(1)].to_vec();
        for p in paths_after(&code, "super::") {
            let mut full = parent.clone();
            full.extend(p);
            if let Some(t) = file_of(&full) {
                targets.insert(t);
            }
        }
        targets.remove(f);
        if f.ends_with("mod.rs") {
            let own = f.parent().unwrap().to_path_buf();
            targets.retain(|t| !(t.starts_with(&own) && t != f));
        }
        g.insert(f.clone(), targets);
    }
    g
}

#[test]
fn layers_import_only_the_layers_below() {
    let mut wrong = Vec::new();
    for (f, targets) in graph() {
        let layer = layer_of(&f);
        let Some(ok) = allowed(&layer) else {
            continue; // lib.rs
        };
        for t in targets {
            let tl = layer_of(&t);
            if tl != layer && tl != "lib" && !ok.contains(&tl.as_str()) {
                wrong.push(format!("{} imports {}", f.display(), t.display()));
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "imports against the layers:\n{}",
        wrong.join("\n")
    );
}

#[test]
fn no_module_imports_itself_through_others() {
    let g = graph();
    // Depth-first search with colours: 1 on the stack, 2 done.
    fn visit(
        n: &PathBuf,
        g: &BTreeMap<PathBuf, BTreeSet<PathBuf>>,
        colour: &mut BTreeMap<PathBuf, u8>,
        stack: &mut Vec<PathBuf>,
    ) -> Option<Vec<PathBuf>> {
        colour.insert(n.clone(), 1);
        stack.push(n.clone());
        for t in g.get(n).into_iter().flatten() {
            match colour.get(t).copied().unwrap_or(0) {
                1 => {
                    let k = stack.iter().position(|s| s == t).unwrap();
                    let mut cycle = stack[k..].to_vec();
                    cycle.push(t.clone());
                    return Some(cycle);
                }
                0 => {
                    if let Some(c) = visit(t, g, colour, stack) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        stack.pop();
        colour.insert(n.clone(), 2);
        None
    }
    let mut colour = BTreeMap::new();
    for n in g.keys() {
        if colour.get(n).copied().unwrap_or(0) == 0 {
            let cycle = visit(n, &g, &mut colour, &mut Vec::new());
            assert!(
                cycle.is_none(),
                "import circle: {}",
                cycle
                    .unwrap()
                    .iter()
                    .map(|p| p.strip_prefix(src()).unwrap().display().to_string())
                    .collect::<Vec<_>>()
                    .join(" → ")
            );
        }
    }
}

#[test]
fn the_checker_sees_imports() {
    let g = graph();
    let env = src().join("env/stack/mod.rs");
    assert!(
        g[&env].contains(&src().join("bullet/mod.rs")),
        "{:?}",
        g[&env]
    );
    assert!(g[&src().join("plan/lookahead.rs")].contains(&src().join("policy/baselines.rs")));
}
