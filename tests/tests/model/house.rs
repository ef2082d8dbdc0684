//! The code's own shape: inside every crate, data flows one way between
//! modules (no module uses another that uses it back, directly or through
//! others). Read from the sources: each `crate::…` path in code (not in
//! comments) names a top-level module, or an item `lib.rs` re-exports from one.

use handopt_tests::repo;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The top-level module of a source file under `src/` (`bridge/types.rs`
/// is in `bridge`); None for the crate root.
fn module_of(src: &Path, file: &Path) -> Option<String> {
    let rel = file.strip_prefix(src).ok()?;
    let first = rel.components().next()?.as_os_str().to_str()?;
    let name = first.trim_end_matches(".rs");
    (!matches!(name, "lib" | "main")).then(|| name.to_string())
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The first names of every `crate::` path in `text` (`crate::{a, b::C}` gives a, b).
fn crate_paths(text: &str) -> Vec<String> {
    let ident = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect()
    };
    let mut names = Vec::new();
    for (i, _) in text.match_indices("crate::") {
        let rest = &text[i + 7..];
        if let Some(group) = rest.strip_prefix('{') {
            let (mut depth, mut start) = (0, 0);
            for (j, c) in group.char_indices() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => {
                        names.push(ident(group[start..j].trim()));
                        break;
                    }
                    '}' => depth -= 1,
                    ',' if depth == 0 => {
                        names.push(ident(group[start..j].trim()));
                        start = j + 1;
                    }
                    _ => {}
                }
            }
        } else {
            names.push(ident(rest));
        }
    }
    names
}

/// Module → the modules it uses, for the crate whose sources are `src`.
fn module_graph(src: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let mut files = Vec::new();
    rust_files(src, &mut files);
    let modules: BTreeSet<String> = files.iter().filter_map(|f| module_of(src, f)).collect();
    // Items the root re-exports from a module (`pub use panel::Panel;`).
    let mut owner: BTreeMap<String, String> =
        modules.iter().map(|m| (m.clone(), m.clone())).collect();
    if let Ok(lib) = std::fs::read_to_string(src.join("lib.rs")) {
        for line in lib
            .lines()
            .filter_map(|l| l.trim().strip_prefix("pub use "))
        {
            let Some((m, items)) = line.split_once("::") else {
                continue;
            };
            if !modules.contains(m) {
                continue;
            }
            let items = items
                .trim_end_matches(';')
                .trim_matches(|c| c == '{' || c == '}');
            for it in items.split(',') {
                let name = it.trim().rsplit("::").next().unwrap_or("").to_string();
                owner.insert(name, m.to_string());
            }
        }
    }
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for f in &files {
        let Some(from) = module_of(src, f) else {
            continue;
        };
        // Code only: a doc link to another module is no dependency.
        let text: String = std::fs::read_to_string(f)
            .unwrap()
            .lines()
            .map(|l| l.split("//").next().unwrap_or(""))
            .collect::<Vec<_>>()
            .join("\n");
        let uses = graph.entry(from.clone()).or_default();
        for name in crate_paths(&text) {
            if let Some(to) = owner.get(&name).filter(|&to| *to != from) {
                uses.insert(to.clone());
            }
        }
    }
    graph
}

/// A cycle of the graph, if it has one.
fn cycle(graph: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        g: &BTreeMap<String, BTreeSet<String>>,
        n: &str,
        path: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(i) = path.iter().position(|p| p == n) {
            let mut c = path[i..].to_vec();
            c.push(n.to_string());
            return Some(c);
        }
        if done.contains(n) {
            return None;
        }
        path.push(n.to_string());
        for m in g.get(n).into_iter().flatten() {
            if let Some(c) = visit(g, m, path, done) {
                return Some(c);
            }
        }
        path.pop();
        done.insert(n.to_string());
        None
    }
    let mut done = BTreeSet::new();
    graph
        .keys()
        .find_map(|n| visit(graph, n, &mut Vec::new(), &mut done))
}

#[test]
fn modules_depend_on_each_other_one_way() {
    let mut crates = Vec::new();
    for top in ["engine", "plugins", "tests"] {
        for e in std::fs::read_dir(repo().join(top)).unwrap().flatten() {
            if e.path().join("src").is_dir() {
                crates.push(e.path().join("src"));
            }
        }
    }
    assert!(crates.len() >= 10, "{crates:?}");
    for src in &crates {
        if let Some(c) = cycle(&module_graph(src)) {
            panic!("{}: modules in a cycle: {}", src.display(), c.join(" → "));
        }
    }
}

/// The check finds a cycle where there is one.
#[test]
fn a_cycle_is_found() {
    let g: BTreeMap<String, BTreeSet<String>> = [
        ("run", vec!["stages"]),
        ("stages", vec!["plot", "run"]),
        ("plot", vec![]),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v.into_iter().map(String::from).collect()))
    .collect();
    assert_eq!(cycle(&g).unwrap(), ["run", "stages", "run"]);
    assert_eq!(
        crate_paths("use crate::{Shard, io, plot::{a, b}};\nlet x = crate::stages::run();"),
        ["Shard", "io", "plot", "stages"]
    );
}
