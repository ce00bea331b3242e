//! The library's layers import only downwards, and no two source files import each
//! other (directly or round a loop). The layers, lowest first, are listed in `lib.rs`
//! and `docs/architecture.md`; this test reads every source file and checks each
//! `crate::` path outside the unit-test modules (which may use any layer to build
//! their fixtures).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Layer of a top-level module, lowest first.
const LAYERS: &[(&str, usize)] = &[
    ("limits", 0),
    ("integrate", 0),
    ("G_MPS2", 0),
    ("random", 0),
    ("request", 0),
    ("formats", 1),
    ("models", 2),
    ("analysis", 3),
    ("control", 4),
    ("sim", 5),
    ("pipeline", 6),
    ("lab", 7),
    ("studies", 8),
];

fn layer(top: &str) -> Option<usize> {
    LAYERS.iter().find(|(n, _)| *n == top).map(|(_, l)| *l)
}

fn src_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

fn cli_src_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../ornithopter-cli/src")
}

fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// Module path of a file: `models/aero/table.rs` is `["models", "aero", "table"]`.
fn module_of(root: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(root).unwrap().with_extension("");
    let mut parts: Vec<String> = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if parts
        .last()
        .is_some_and(|p| p == "mod" || p == "lib" || p == "main")
    {
        parts.pop();
    }
    parts
}

/// The source without its `#[cfg(test)] mod tests { .. }` block.
fn without_tests(src: &str) -> &str {
    match src.find("#[cfg(test)]") {
        Some(i) if src[i..].lines().take(3).any(|l| l.contains("mod tests")) => &src[..i],
        _ => src,
    }
}

/// Every `crate::a::b::..` path in the text, as its segments.
fn crate_paths(src: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let mut rest = src;
    while let Some(i) = rest.find("crate::") {
        let before = rest[..i].chars().last();
        rest = &rest[i + "crate::".len()..];
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
            continue;
        }
        let end = rest
            .find(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':'))
            .unwrap_or(rest.len());
        let segs: Vec<String> = rest[..end]
            .split("::")
            .filter(|s| !s.is_empty())
            .map(str::to_owned)
            .collect();
        if !segs.is_empty() {
            out.push(segs);
        }
    }
    out
}

#[test]
fn every_import_points_down_and_no_files_import_each_other() {
    let mut all = Vec::new();
    files(&src_dir(), &mut all);
    all.sort();
    let modules: BTreeMap<Vec<String>, PathBuf> = all
        .iter()
        .map(|f| (module_of(&src_dir(), f), f.clone()))
        .collect();
    assert!(
        modules.len() > 40,
        "found only {} source files",
        modules.len()
    );

    let mut wrong_way = Vec::new();
    let mut edges: BTreeMap<Vec<String>, BTreeSet<Vec<String>>> = BTreeMap::new();
    for (module, file) in &modules {
        let text = std::fs::read_to_string(file).unwrap();
        let Some(top) = module.first() else { continue };
        let from = layer(top).unwrap_or_else(|| {
            panic!(
                "{}: top-level module `{top}` has no layer in LAYERS",
                file.display()
            )
        });
        let code: String = without_tests(&text)
            .lines()
            .filter(|l| !l.trim_start().starts_with("//"))
            .collect::<Vec<_>>()
            .join("\n");
        for path in crate_paths(&code) {
            let to = layer(&path[0]).unwrap_or_else(|| {
                panic!(
                    "{}: `crate::{}` has no layer",
                    file.display(),
                    path.join("::")
                )
            });
            if to > from {
                wrong_way.push(format!(
                    "{} (layer {from}) imports crate::{} (layer {to})",
                    file.display(),
                    path.join("::")
                ));
            }
            // The file the path lands in: its longest prefix that is a module. Paths
            // through a folder's `mod.rs` (re-exports) are followed to no file.
            let target = (1..=path.len())
                .rev()
                .map(|n| path[..n].to_vec())
                .find(|p| modules.contains_key(p));
            if let Some(t) = target {
                let is_folder = modules[&t].ends_with("mod.rs");
                if &t != module && !is_folder && !t.starts_with(module) {
                    edges.entry(module.clone()).or_default().insert(t);
                }
            }
        }
    }
    assert!(
        wrong_way.is_empty(),
        "imports that point up:\n{}",
        wrong_way.join("\n")
    );

    let loops = loops_in(&edges);
    assert!(
        loops.is_empty(),
        "files that import each other:\n{}",
        loops.join("\n")
    );
}

type Graph = BTreeMap<Vec<String>, BTreeSet<Vec<String>>>;

/// Every loop a depth-first search of the file graph meets.
fn loops_in(edges: &Graph) -> Vec<String> {
    fn visit(
        n: &Vec<String>,
        edges: &Graph,
        state: &mut BTreeMap<Vec<String>, u8>,
        stack: &mut Vec<Vec<String>>,
        loops: &mut Vec<String>,
    ) {
        state.insert(n.clone(), 1);
        stack.push(n.clone());
        for m in edges.get(n).into_iter().flatten() {
            match state.get(m).copied().unwrap_or(0) {
                0 => visit(m, edges, state, stack, loops),
                1 => {
                    let i = stack.iter().position(|s| s == m).unwrap();
                    let names: Vec<String> = stack[i..].iter().map(|s| s.join("::")).collect();
                    loops.push(format!("{} -> {}", names.join(" -> "), m.join("::")));
                }
                _ => {}
            }
        }
        stack.pop();
        state.insert(n.clone(), 2);
    }
    let mut state = BTreeMap::new();
    let mut loops = Vec::new();
    for n in edges.keys() {
        if state.get(n).copied().unwrap_or(0) == 0 {
            visit(n, edges, &mut state, &mut Vec::new(), &mut loops);
        }
    }
    loops
}

/// The command-line crate has no layers of its own (every command sits on the shared
/// helpers: `args`, `checks`, `output`, `plot`, `report`, `shared`), but no two of its
/// files may import each other, directly or round a loop, and nothing imports from
/// `main.rs`, which only declares the modules and dispatches (the command tree is
/// `cli.rs`, the shared arguments `args.rs`).
#[test]
fn no_two_command_line_files_import_each_other() {
    let root = cli_src_dir();
    let mut all = Vec::new();
    files(&root, &mut all);
    let modules: BTreeMap<Vec<String>, PathBuf> = all
        .iter()
        .map(|f| (module_of(&root, f), f.clone()))
        .collect();
    assert!(
        modules.len() > 10,
        "found only {} source files",
        modules.len()
    );
    let mut edges: Graph = BTreeMap::new();
    let mut from_main = Vec::new();
    for (module, file) in &modules {
        if module.is_empty() {
            continue; // main.rs declares every module
        }
        let text = std::fs::read_to_string(file).unwrap();
        let code: String = without_tests(&text)
            .lines()
            .filter(|l| !l.trim_start().starts_with("//"))
            .collect::<Vec<_>>()
            .join("\n");
        for path in crate_paths(&code) {
            let target = (1..=path.len())
                .rev()
                .map(|n| path[..n].to_vec())
                .find(|p| modules.contains_key(p));
            match target {
                Some(t) => {
                    if &t != module && !t.starts_with(module) && !module.starts_with(&t) {
                        edges.entry(module.clone()).or_default().insert(t);
                    }
                }
                // A path that names no module names an item of main.rs.
                None => from_main.push(format!(
                    "{} uses crate::{}",
                    file.display(),
                    path.join("::")
                )),
            }
        }
    }
    assert!(
        from_main.is_empty(),
        "command-line files that import from main.rs (move it to args.rs or cli.rs):\n{}",
        from_main.join("\n")
    );
    let loops = loops_in(&edges);
    assert!(
        loops.is_empty(),
        "command-line files that import each other:\n{}",
        loops.join("\n")
    );
}

/// No source file of the workspace holds more than 1,000 lines before its unit tests:
/// a file past that is split by role.
#[test]
fn no_source_file_has_more_than_1000_lines_before_its_tests() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut all = Vec::new();
    for krate in [
        "ornithopter",
        "ornithopter-plot",
        "ornithopter-cli",
        "ornithopter-py",
    ] {
        files(&root.join(krate).join("src"), &mut all);
    }
    assert!(all.len() > 100, "found only {} source files", all.len());
    let long: Vec<String> = all
        .iter()
        .filter_map(|f| {
            let text = std::fs::read_to_string(f).unwrap();
            let n = without_tests(&text).lines().count();
            (n > 1000).then(|| format!("{}: {n} lines", f.display()))
        })
        .collect();
    assert!(
        long.is_empty(),
        "files over 1,000 lines:\n{}",
        long.join("\n")
    );
}
