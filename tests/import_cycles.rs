//! The house has no import circles: among the files of `src/` (each file a node, an arrow for every
//! `crate::…` or `super::…` path it names, resolved through the modules' `pub use` re-exports), and
//! among the top-level modules (`model`, `solver`, `sweep` …); every top-level module imports only
//! from the layers below its own (`LAYERS`, the order of `ARCHITECTURE.md`). Also: `calibrate/`,
//! `plot/` and `output/` import nothing from `sweep/`.
//!
//! Test modules (`#[cfg(test)] mod tests` at the end of a file) are left out: a test may reach anywhere.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// A module path (`["sweep", "spec"]`; empty for the crate root) and its text.
struct Module {
    path: Vec<String>,
    text: String,
}

fn modules(src: &Path) -> Vec<Module> {
    let mut out = Vec::new();
    let mut stack = vec![src.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let p = entry.unwrap().path();
            if p.is_dir() {
                stack.push(p);
                continue;
            }
            if p.extension().is_none_or(|e| e != "rs") {
                continue;
            }
            let rel: Vec<String> = p
                .strip_prefix(src)
                .unwrap()
                .iter()
                .map(|c| c.to_string_lossy().trim_end_matches(".rs").to_string())
                .collect();
            let path = match rel.last().map(String::as_str) {
                Some("mod") | Some("lib") | Some("main") => rel[..rel.len() - 1].to_vec(),
                _ => rel,
            };
            if p.ends_with("main.rs") {
                continue;
            }
            let text = std::fs::read_to_string(&p).unwrap();
            let text = match text.find("#[cfg(test)]\nmod tests") {
                Some(k) => text[..k].to_string(),
                None => text,
            };
            out.push(Module { path, text: strip_comments(&text) });
        }
    }
    out
}

/// The text without `//` comments (doc comments name paths that are not imports).
fn strip_comments(text: &str) -> String {
    text.lines().map(|l| l.find("//").map_or(l, |k| &l[..k])).collect::<Vec<_>>().join("\n")
}

/// Expands a `use` tree (`a::{b, c::{d, e}}`) into its paths.
fn expand_use(tree: &str) -> Vec<String> {
    let tree = tree.trim();
    let Some(open) = tree.find('{') else { return vec![tree.split(" as ").next().unwrap().trim().to_string()] };
    let prefix = tree[..open].trim_end_matches("::");
    let inner = &tree[open + 1..tree.rfind('}').unwrap()];
    let mut parts = Vec::new();
    let (mut depth, mut start) = (0, 0);
    for (i, ch) in inner.char_indices() {
        match ch {
            '{' => depth += 1,
            '}' => depth -= 1,
            ',' if depth == 0 => {
                parts.push(&inner[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    parts.push(&inner[start..]);
    parts
        .into_iter()
        .filter(|p| !p.trim().is_empty())
        .flat_map(expand_use)
        .map(|p| if p == "self" { prefix.to_string() } else { format!("{prefix}::{p}") })
        .collect()
}

/// Every `crate::…`/`super::…` path a module names: its `use` trees expanded, and inline paths.
fn named_paths(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(k) = rest.find("use ") {
        let boundary = k == 0 || !rest.as_bytes()[k - 1].is_ascii_alphanumeric() && rest.as_bytes()[k - 1] != b'_';
        let end = rest[k..].find(';').map_or(rest.len(), |e| k + e);
        if boundary {
            out.extend(expand_use(&rest[k + 4..end]));
        }
        rest = &rest[(k + 4).min(end)..];
    }
    for start in ["crate::", "super::"] {
        let mut from = 0;
        while let Some(k) = text[from..].find(start) {
            let k = from + k;
            let end =
                text[k..].find(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':')).map_or(text.len(), |e| k + e);
            out.push(text[k..end].trim_end_matches(':').to_string());
            from = end.max(k + 1);
        }
    }
    out.into_iter()
        .filter(|p| p.starts_with("crate::") || p.starts_with("super::") || p.starts_with("self::"))
        .collect()
}

/// The module a path names from module `here` (a file module's path), through re-exports.
fn resolve(
    here: &[String],
    path: &str,
    known: &BTreeSet<Vec<String>>,
    reexports: &BTreeMap<(Vec<String>, String), Vec<String>>,
) -> Option<Vec<String>> {
    let mut segments: Vec<&str> = path.split("::").collect();
    let mut base: Vec<String> = match segments[0] {
        "crate" => vec![],
        "self" => here.to_vec(),
        "super" => {
            // `super` of module `a::b` (a/b.rs or a/b/mod.rs) is `a`.
            let mut b = here.to_vec();
            b.pop();
            b
        }
        _ => return None,
    };
    segments.remove(0);
    while segments.first() == Some(&"super") {
        base.pop();
        segments.remove(0);
    }
    for s in segments {
        let mut next = base.clone();
        next.push(s.to_string());
        if known.contains(&next) {
            base = next;
        } else if let Some(target) = reexports.get(&(base.clone(), s.to_string())) {
            base = target.clone();
        } else {
            break;
        }
    }
    Some(base)
}

/// `pub use child::{X, Y}` in a module: X and Y of that module are child's.
fn reexports(mods: &[Module], known: &BTreeSet<Vec<String>>) -> BTreeMap<(Vec<String>, String), Vec<String>> {
    let mut out = BTreeMap::new();
    for m in mods {
        let mut rest = m.text.as_str();
        while let Some(k) = rest.find("pub use ") {
            let end = rest[k..].find(';').map_or(rest.len(), |e| k + e);
            for p in expand_use(&rest[k + 8..end]) {
                let segs: Vec<&str> = p.split("::").collect();
                let item = segs.last().unwrap().to_string();
                let mut target = m.path.clone();
                let segs = match segs[0] {
                    "crate" => {
                        target.clear();
                        &segs[1..]
                    }
                    "self" => &segs[1..],
                    _ => &segs[..],
                };
                for s in &segs[..segs.len() - 1] {
                    target.push(s.to_string());
                }
                if known.contains(&target) {
                    out.insert((m.path.clone(), item), target);
                }
            }
            rest = &rest[end..];
        }
    }
    out
}

/// The arrows between modules (a module's own path and its ancestors are not arrows: a folder's
/// `mod.rs` declares its children, and a child reaching its folder's items is no circle of files).
fn arrows(mods: &[Module]) -> BTreeMap<Vec<String>, BTreeSet<Vec<String>>> {
    let known: BTreeSet<Vec<String>> = mods.iter().map(|m| m.path.clone()).collect();
    let re = reexports(mods, &known);
    let mut out: BTreeMap<Vec<String>, BTreeSet<Vec<String>>> = BTreeMap::new();
    for m in mods {
        let entry = out.entry(m.path.clone()).or_default();
        for p in named_paths(&m.text) {
            let Some(target) = resolve(&m.path, &p, &known, &re) else { continue };
            if target != m.path && !target.is_empty() {
                entry.insert(target);
            }
        }
    }
    out
}

/// One circle in `graph`, if any (depth-first search for a back edge).
fn find_cycle<N: Ord + Clone>(graph: &BTreeMap<N, BTreeSet<N>>) -> Option<Vec<N>> {
    fn visit<N: Ord + Clone>(
        n: &N,
        graph: &BTreeMap<N, BTreeSet<N>>,
        state: &mut BTreeMap<N, u8>,
        stack: &mut Vec<N>,
    ) -> Option<Vec<N>> {
        state.insert(n.clone(), 1);
        stack.push(n.clone());
        for m in graph.get(n).into_iter().flatten() {
            match state.get(m).copied().unwrap_or(0) {
                1 => {
                    let k = stack.iter().position(|s| s == m).unwrap();
                    let mut cycle = stack[k..].to_vec();
                    cycle.push(m.clone());
                    return Some(cycle);
                }
                0 => {
                    if let Some(c) = visit(m, graph, state, stack) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        stack.pop();
        state.insert(n.clone(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for n in graph.keys() {
        if state.get(n).copied().unwrap_or(0) == 0 {
            let mut stack = Vec::new();
            if let Some(c) = visit(n, graph, &mut state, &mut stack) {
                return Some(c);
            }
        }
    }
    None
}

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

fn show(cycle: &[Vec<String>]) -> String {
    cycle.iter().map(|p| if p.is_empty() { "crate".to_string() } else { p.join("::") }).collect::<Vec<_>>().join(" → ")
}

/// Arrows between files, where a file's arrows to its own ancestors (a child using its folder's
/// re-exports) are kept only when they resolve to another file.
#[test]
fn no_circle_among_files() {
    let mods = modules(&src());
    let mut graph = arrows(&mods);
    for (from, to) in graph.iter_mut() {
        to.retain(|t| !from.starts_with(t));
    }
    if let Some(c) = find_cycle(&graph) {
        panic!("an import circle among files: {}", show(&c));
    }
}

#[test]
fn no_circle_among_top_level_modules() {
    let mods = modules(&src());
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (from, to) in arrows(&mods) {
        let Some(top) = from.first() else { continue };
        let entry = graph.entry(top.clone()).or_default();
        entry.extend(to.iter().filter_map(|t| t.first()).filter(|t| *t != top).cloned());
    }
    if let Some(c) = find_cycle(&graph) {
        panic!("an import circle among top-level modules: {}", c.join(" → "));
    }
}

#[test]
fn calibration_plots_and_outputs_import_nothing_from_sweeps() {
    let mods = modules(&src());
    for (from, to) in arrows(&mods) {
        if matches!(from.first().map(String::as_str), Some("calibrate" | "plot" | "output")) {
            let into_sweep: Vec<String> =
                to.iter().filter(|t| t.first().is_some_and(|s| s == "sweep")).map(|t| t.join("::")).collect();
            assert!(into_sweep.is_empty(), "{} imports {into_sweep:?}", from.join("::"));
        }
    }
}

/// The checker itself finds a circle and resolves re-exports and `super`.
#[test]
fn the_checker_sees_a_planted_circle() {
    let m = |path: &[&str], _file: &str, text: &str| Module {
        path: path.iter().map(|s| s.to_string()).collect(),
        text: text.to_string(),
    };
    let mods = vec![
        m(&["a"], "a/mod.rs", "pub mod x;\npub use x::Thing;"),
        m(&["a", "x"], "a/x.rs", "use crate::b::Other;\npub struct Thing;"),
        m(&["b"], "b.rs", "pub fn other() { let _ = crate::a::Thing; }"),
        m(&["c"], "c.rs", "use super::b::{self, Other as O};"),
    ];
    let graph = arrows(&mods);
    assert!(graph[&vec!["b".to_string()]].contains(&vec!["a".to_string(), "x".to_string()]), "{graph:?}");
    assert!(graph[&vec!["c".to_string()]].contains(&vec!["b".to_string()]), "{graph:?}");
    assert!(find_cycle(&graph).is_some());
}

/// The layers of `ARCHITECTURE.md`, bottom first: a top-level module imports only from layers below
/// its own.
const LAYERS: [&[&str]; 12] = [
    &["math", "input"],
    &["model"],
    &["metrics"],
    &["excitation"],
    &["solver"],
    &["output"],
    &["plot", "population"],
    &["sweep"],
    &["calibrate", "study", "biofidelity"],
    &["diagnose", "report"],
    &["export", "gapbench"],
    &["cli"],
];

fn layer_of(module: &str) -> Option<usize> {
    LAYERS.iter().position(|layer| layer.contains(&module))
}

/// The arrows between top-level modules that go to the same or a higher layer, or to a module of no
/// layer.
fn layer_violations(graph: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>) -> BTreeSet<String> {
    let mut wrong = BTreeSet::new();
    for (from, to) in graph {
        let Some(top) = from.first() else { continue };
        let Some(own) = layer_of(top) else { continue };
        for t in to.iter().filter_map(|t| t.first()).filter(|t| *t != top) {
            match layer_of(t) {
                Some(layer) if layer < own => {}
                Some(_) => {
                    wrong.insert(format!("{} → {t}", from.join("::")));
                }
                None => {
                    wrong.insert(format!(
                        "{} → {t} (a module of no layer: add it to LAYERS and ARCHITECTURE.md)",
                        from.join("::")
                    ));
                }
            }
        }
    }
    wrong
}

#[test]
fn every_module_imports_only_from_the_layers_below_it() {
    let mods = modules(&src());
    let wrong = layer_violations(&arrows(&mods));
    for m in &mods {
        if let Some(top) = m.path.first() {
            assert!(
                layer_of(top).is_some() || top == "main",
                "src/{top} is in no layer; add it to LAYERS and ARCHITECTURE.md"
            );
        }
    }
    assert!(
        wrong.is_empty(),
        "imports against the layer order of ARCHITECTURE.md:\n{}",
        wrong.into_iter().collect::<Vec<_>>().join("\n")
    );
    // The check sees an import upwards.
    let planted: BTreeMap<Vec<String>, BTreeSet<Vec<String>>> =
        [(vec!["model".to_string()], [vec!["sweep".to_string(), "spec".to_string()]].into())].into();
    assert_eq!(layer_violations(&planted).len(), 1);
}
