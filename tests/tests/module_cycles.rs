//! No crate of the workspace has a cycle among its top-level modules (the files and folders
//! directly under `src/`): module A depends on B when A's code names `crate::B` (or, at the top
//! level, `super::B`), directly, inside a `use crate::{…}` group, or through a re-export of the
//! crate root (`pub use B::Item` in lib.rs, then `crate::Item`). Unit tests at the end of a file
//! (`#[cfg(test)] mod tests`) and comments are not dependencies. A new cycle fails this test with
//! the modules that form it.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// A crate's top-level modules and, for each, the top-level modules it names.
type Graph = BTreeMap<String, BTreeSet<String>>;

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// `src/` of every workspace crate, by crate folder name.
fn crate_sources() -> Vec<(String, PathBuf)> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(workspace_root()).unwrap() {
        let dir = e.unwrap().path();
        let src = dir.join("src");
        if dir.join("Cargo.toml").is_file()
            && (src.join("lib.rs").is_file() || src.join("main.rs").is_file())
        {
            out.push((dir.file_name().unwrap().to_string_lossy().into(), src));
        }
    }
    out.sort();
    out
}

/// The Rust files of `dir`, recursively.
fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The code of a file without comments and without its trailing unit-test module.
fn code(text: &str) -> String {
    let mut out = String::new();
    let mut lines = text.lines().peekable();
    while let Some(line) = lines.next() {
        let t = line.trim_start();
        if line.starts_with("#[cfg(test)]")
            && lines.peek().is_some_and(|n| n.starts_with("mod tests"))
        {
            break;
        }
        if t.starts_with("//") {
            continue;
        }
        out.push_str(line.split(" // ").next().unwrap_or(line));
        out.push('\n');
    }
    out
}

fn ident(s: &str) -> &str {
    let end = s
        .find(|c: char| !(c.is_alphanumeric() || c == '_'))
        .unwrap_or(s.len());
    &s[..end]
}

/// The first path segments after each `prefix` (`crate::`, `super::`) in `code`: `crate::a::X`
/// gives `a`, `crate::{a::X, b}` gives `a` and `b`.
fn named_after(code: &str, prefix: &str, out: &mut BTreeSet<String>) {
    let mut rest = code;
    while let Some(i) = rest.find(prefix) {
        let before = rest[..i].chars().last();
        rest = &rest[i + prefix.len()..];
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':') {
            continue;
        }
        if let Some(group) = rest.strip_prefix('{') {
            let mut depth = 1;
            let mut start = true;
            for (j, c) in group.char_indices() {
                match c {
                    '{' => depth += 1,
                    '}' => depth -= 1,
                    ',' if depth == 1 => start = true,
                    c if start && depth == 1 && !c.is_whitespace() => {
                        out.insert(ident(&group[j..]).to_string());
                        start = false;
                    }
                    _ => {}
                }
                if depth == 0 {
                    break;
                }
            }
        } else {
            out.insert(ident(rest).to_string());
        }
    }
}

/// The top-level module of a file under `src` (None for the crate root).
fn top_module(src: &Path, file: &Path) -> Option<String> {
    let rel = file.strip_prefix(src).unwrap();
    let first = rel.components().next()?.as_os_str().to_string_lossy();
    match first.strip_suffix(".rs") {
        Some("lib" | "main") => None,
        Some(m) => Some(m.to_string()),
        None => Some(first.to_string()),
    }
}

/// Items the crate root re-exports, by name, with the top-level module they come from.
fn root_reexports(root: &str, modules: &BTreeSet<String>) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    for stmt in code(root).split(';') {
        let Some(path) = stmt.trim().strip_prefix("pub use ") else {
            continue;
        };
        let module = ident(path);
        if !modules.contains(module) {
            continue;
        }
        let tail = &path[module.len()..];
        let names: Vec<&str> = match tail.find('{') {
            Some(i) => tail[i + 1..]
                .split([',', '}'])
                .map(|n| n.trim().rsplit("::").next().unwrap_or("").trim())
                .collect(),
            None => vec![tail.rsplit("::").next().unwrap_or("").trim()],
        };
        for n in names {
            let n = n.rsplit(" as ").next().unwrap_or(n).trim();
            if !n.is_empty() && n != "self" && n != "*" {
                out.insert(n.to_string(), module.to_string());
            }
        }
    }
    out
}

fn graph(src: &Path) -> Graph {
    let mut files = Vec::new();
    rust_files(src, &mut files);
    let modules: BTreeSet<String> = files.iter().filter_map(|f| top_module(src, f)).collect();
    let root = ["lib.rs", "main.rs"]
        .iter()
        .find_map(|r| std::fs::read_to_string(src.join(r)).ok())
        .unwrap_or_default();
    let reexports = root_reexports(&root, &modules);
    let mut g: Graph = modules
        .iter()
        .map(|m| (m.clone(), BTreeSet::new()))
        .collect();
    for f in &files {
        let Some(from) = top_module(src, f) else {
            continue;
        };
        let text = code(&std::fs::read_to_string(f).unwrap());
        let mut named = BTreeSet::new();
        named_after(&text, "crate::", &mut named);
        // `super::` of a top-level file is the crate root.
        if f.parent() == Some(src) || f.file_name().is_some_and(|n| n == "mod.rs") {
            let depth = f.strip_prefix(src).unwrap().components().count();
            if depth == 1 || (depth == 2 && f.file_name().is_some_and(|n| n == "mod.rs")) {
                named_after(&text, "super::", &mut named);
            }
        }
        for n in named {
            let to = if modules.contains(&n) {
                Some(n)
            } else {
                reexports.get(&n).cloned()
            };
            if let Some(to) = to.filter(|t| *t != from) {
                g.get_mut(&from).unwrap().insert(to);
            }
        }
    }
    g
}

/// The strongly connected components of more than one module (Tarjan).
fn cycles(g: &Graph) -> Vec<Vec<String>> {
    struct T<'a> {
        g: &'a Graph,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        on: BTreeSet<&'a str>,
        out: Vec<Vec<String>>,
    }
    fn visit<'a>(t: &mut T<'a>, v: &'a str) {
        let i = t.index.len();
        t.index.insert(v, i);
        t.low.insert(v, i);
        t.stack.push(v);
        t.on.insert(v);
        for w in &t.g[v] {
            let w = w.as_str();
            if !t.index.contains_key(w) {
                visit(t, w);
                let lw = t.low[w];
                let lv = t.low.get_mut(v).unwrap();
                *lv = (*lv).min(lw);
            } else if t.on.contains(w) {
                let iw = t.index[w];
                let lv = t.low.get_mut(v).unwrap();
                *lv = (*lv).min(iw);
            }
        }
        if t.low[v] == t.index[v] {
            let mut comp = Vec::new();
            while let Some(w) = t.stack.pop() {
                t.on.remove(w);
                comp.push(w.to_string());
                if w == v {
                    break;
                }
            }
            if comp.len() > 1 {
                comp.sort();
                t.out.push(comp);
            }
        }
    }
    let mut t = T {
        g,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on: BTreeSet::new(),
        out: Vec::new(),
    };
    for v in g.keys() {
        if !t.index.contains_key(v.as_str()) {
            visit(&mut t, v);
        }
    }
    t.out
}

#[test]
fn the_checker_finds_a_cycle_through_a_group_and_a_reexport() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path().join("src");
    std::fs::create_dir_all(src.join("c")).unwrap();
    std::fs::write(
        src.join("lib.rs"),
        "pub mod a;\npub mod b;\npub mod c;\npub mod d;\npub use c::{Thing, Other as O};\n",
    )
    .unwrap();
    std::fs::write(src.join("a.rs"), "use crate::{b::X, d};\n").unwrap();
    std::fs::write(src.join("b.rs"), "pub fn f() -> crate::Thing { todo!() }\n").unwrap();
    std::fs::write(src.join("c/mod.rs"), "use super::a; // c names a\n").unwrap();
    std::fs::write(
        src.join("d.rs"),
        "// crate::a in a comment\n#[cfg(test)]\nmod tests {\n    use crate::a;\n}\n",
    )
    .unwrap();
    let g = graph(&src);
    assert_eq!(g["a"], BTreeSet::from(["b".to_string(), "d".to_string()]));
    assert_eq!(g["b"], BTreeSet::from(["c".to_string()]));
    assert!(g["d"].is_empty(), "{g:?}");
    assert_eq!(cycles(&g), vec![vec!["a", "b", "c"]]);
}

#[test]
fn no_crate_has_a_module_cycle() {
    let crates = crate_sources();
    assert!(crates.len() >= 10, "{crates:?}");
    let mut found = Vec::new();
    for (name, src) in &crates {
        for c in cycles(&graph(src)) {
            found.push(format!("{name}: {}", c.join(" ↔ ")));
        }
    }
    assert!(
        found.is_empty(),
        "module cycles (break each by moving the shared items into a module both use):\n{}",
        found.join("\n")
    );
}
