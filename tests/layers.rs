//! The dependency rule of the crate's modules (ARCHITECTURE.md, issue 16),
//! read from the `crate::` paths of every source file under `src/`:
//!
//! ```text
//! cli → run → {plan, binning, carry, output} → {slicing, geometry, record, source} → base
//! ```
//!
//! where the base layer is `error` and the leaf utilities every layer uses
//! (`hint`, `numfmt`, `memory`, `progress`, `signals`: none imports anything
//! above it). A module may use its own layer and the layers below, never
//! one above; nothing uses `cli`; the modules' graph has no cycle; and
//! `geometry` uses nothing of the crate outside itself (it stays pure).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Every top-level module of the library and its layer (0 = base).
const LAYERS: &[(&str, u8)] = &[
    ("error", 0),
    ("hint", 0),
    ("numfmt", 0),
    ("memory", 0),
    ("progress", 0),
    ("signals", 0),
    ("slicing", 1),
    ("geometry", 1),
    ("record", 1),
    ("source", 1),
    ("plan", 2),
    ("binning", 2),
    ("carry", 2),
    ("output", 2),
    ("run", 3),
    ("cli", 4),
];

/// Imports out of `geometry` that break its rule today, by file and target
/// (the geometry is edited elsewhere; each entry says what to do). The test
/// accepts them, and accepts them gone.
const GEOMETRY_EXCEPTIONS: &[(&str, &str)] = &[
    // crate::hint::prefetch in the ε-grid's lookup: a copy of the
    // three-line prefetch inside geometry (or hint moved under it) removes it
    ("src/geometry/grid.rs", "hint"),
];

/// The `.rs` files under `dir`.
fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// `text` without comments: `//` to the end of the line (outside string
/// literals) and `/* … */`.
fn strip_comments(text: &str) -> String {
    let b = text.as_bytes();
    let mut out = String::with_capacity(text.len());
    let (mut i, mut in_str) = (0, false);
    while i < b.len() {
        let c = b[i];
        if in_str {
            if c == b'\\' {
                i += 2;
                continue;
            }
            if c == b'"' {
                in_str = false;
            }
            out.push(c as char);
            i += 1;
        } else if c == b'"' && !(i > 0 && b[i - 1] == b'\'') {
            in_str = true;
            out.push('"');
            i += 1;
        } else if b[i..].starts_with(b"//") {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
        } else if b[i..].starts_with(b"/*") {
            while i < b.len() && !b[i..].starts_with(b"*/") {
                i += 1;
            }
            i += 2;
        } else {
            // multi-byte characters are copied whole
            let ch = text[i..].chars().next().unwrap();
            out.push(ch);
            i += ch.len_utf8();
        }
    }
    out
}

/// The first path segment of every `crate::` path in `code`, with
/// `crate::{a, b::c}` groups expanded.
fn crate_targets(code: &str) -> Vec<String> {
    let ident = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect()
    };
    let mut out = Vec::new();
    let mut rest = code;
    while let Some(k) = rest.find("crate::") {
        let before = rest[..k].chars().last();
        rest = &rest[k + "crate::".len()..];
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == '$') {
            continue; // `xsect_crate::`, `$crate::`
        }
        let r = rest.trim_start();
        if let Some(group) = r.strip_prefix('{') {
            // top-level items of the group: split at depth-0 commas
            let (mut depth, mut item) = (0, String::new());
            for c in group.chars() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => break,
                    '}' => depth -= 1,
                    ',' if depth == 0 => {
                        out.push(ident(item.trim()));
                        item.clear();
                        continue;
                    }
                    _ => {}
                }
                item.push(c);
            }
            out.push(ident(item.trim()));
        } else {
            out.push(ident(r));
        }
    }
    out.retain(|t| !t.is_empty());
    out
}

/// The top-level module a file under `src/` belongs to.
fn module_of(src: &Path, file: &Path) -> String {
    let rel = file.strip_prefix(src).unwrap();
    let first = rel
        .components()
        .next()
        .unwrap()
        .as_os_str()
        .to_string_lossy();
    first.trim_end_matches(".rs").to_string()
}

#[test]
fn imports_follow_the_layers() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let layer: BTreeMap<&str, u8> = LAYERS.iter().copied().collect();
    // every module lib.rs declares has a layer
    let lib = std::fs::read_to_string(src.join("lib.rs")).unwrap();
    for line in strip_comments(&lib).lines() {
        let l = line.trim();
        let Some(name) = l
            .strip_prefix("pub mod ")
            .or_else(|| l.strip_prefix("mod "))
            .or_else(|| l.strip_prefix("pub(crate) mod "))
        else {
            continue;
        };
        let name = name.trim_end_matches(';');
        assert!(
            layer.contains_key(name),
            "src/lib.rs declares module `{name}`, which has no layer in tests/layers.rs: place it"
        );
    }
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let mut problems = Vec::new();
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for file in &files {
        let from = module_of(&src, file);
        if from == "lib" || from == "main" {
            continue;
        }
        let Some(&from_layer) = layer.get(from.as_str()) else {
            problems.push(format!("{}: module `{from}` has no layer", file.display()));
            continue;
        };
        let code = strip_comments(&std::fs::read_to_string(file).unwrap());
        let rel = file.strip_prefix(src.parent().unwrap()).unwrap();
        let rel = rel.to_string_lossy();
        for target in crate_targets(&code) {
            // the crate root re-exports error's Error and Result
            let to = match target.as_str() {
                "Error" | "Result" => "error".to_string(),
                t => t.to_string(),
            };
            if to == from {
                continue;
            }
            let Some(&to_layer) = layer.get(to.as_str()) else {
                problems.push(format!(
                    "{rel}: `crate::{target}` is not a module with a layer"
                ));
                continue;
            };
            graph.entry(from.clone()).or_default().insert(to.clone());
            if to == "cli" {
                problems.push(format!("{rel}: uses cli (nothing may)"));
            } else if from == "geometry" {
                if !GEOMETRY_EXCEPTIONS.contains(&(rel.as_ref(), to.as_str())) {
                    problems.push(format!(
                        "{rel}: geometry uses crate::{to} (geometry uses nothing outside itself)"
                    ));
                }
            } else if to_layer > from_layer {
                problems.push(format!(
                    "{rel}: {from} (layer {from_layer}) uses {to} (layer {to_layer}): an import up a layer"
                ));
            }
        }
    }
    // no cycle among the modules (imports within a layer are allowed)
    fn visit(
        m: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        path: &mut Vec<String>,
        done: &mut BTreeSet<String>,
        problems: &mut Vec<String>,
    ) {
        if let Some(k) = path.iter().position(|p| p == m) {
            let mut cycle = path[k..].to_vec();
            cycle.push(m.to_string());
            problems.push(format!("import cycle: {}", cycle.join(" → ")));
            return;
        }
        if !done.insert(m.to_string()) {
            return;
        }
        path.push(m.to_string());
        for next in graph.get(m).into_iter().flatten() {
            visit(next, graph, path, done, problems);
        }
        path.pop();
    }
    let mut done = BTreeSet::new();
    for m in graph.keys() {
        visit(m, &graph, &mut Vec::new(), &mut done, &mut problems);
    }
    assert!(
        problems.is_empty(),
        "the module layers are broken:\n  {}",
        problems.join("\n  ")
    );
}

#[test]
fn the_reader_of_imports_sees_groups_and_skips_comments() {
    let code = strip_comments(
        "use crate::{geometry::Loop2, source::{a, b}, Error};\n\
         // use crate::cli::Outcome;\n\
         /* crate::run */ let x = crate::numfmt::num(1.0); let s = \"// crate::x\";\n",
    );
    assert_eq!(
        crate_targets(&code),
        ["geometry", "source", "Error", "numfmt", "x"]
    );
}
