//! The shape of the source tree (issue 15's "done when"), checked on every CI run so that it
//! stays true: no file of `src/` over 800 lines, no function over 120, no circle in the
//! import graph of the library's files, and `ARCHITECTURE.md` under 10 kB. Each check is
//! also run on a small made-up tree that breaks it, so a check that could never fail is
//! caught.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const MAX_FILE_LINES: usize = 800;
const MAX_FN_LINES: usize = 120;
const MAX_ARCHITECTURE_BYTES: usize = 10_000;

/// Every `.rs` file under `dir`, with its text.
fn sources(dir: &Path) -> Vec<(PathBuf, String)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let p = entry.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                let text = std::fs::read_to_string(&p).unwrap();
                out.push((p, text));
            }
        }
    }
    out.sort();
    out
}

/// The functions of `text` longer than `max` lines, from the line of `fn` to its closing
/// brace at the same indentation (the tree is `rustfmt`-formatted): (name, lines).
fn long_functions(text: &str, max: usize) -> Vec<(String, usize)> {
    let lines: Vec<&str> = text.lines().collect();
    let mut long = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        let trimmed = line.trim_start();
        let indent = &line[..line.len() - trimmed.len()];
        let Some(at) = trimmed.find("fn ") else { continue };
        let head = &trimmed[..at];
        let is_fn = head.split_whitespace().all(|w| {
            w == "pub" || w.starts_with("pub(") || ["const", "async", "unsafe", "extern", "\"C\""].contains(&w)
        });
        if !is_fn || trimmed.starts_with("//") {
            continue;
        }
        let name: String = trimmed[at + 3..].chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
        // The body opens on the signature's last line; a declaration ends with `;`.
        let Some(open) = (i..lines.len()).find(|&k| lines[k].trim_end().ends_with('{') || lines[k].ends_with(';'))
        else {
            continue;
        };
        if lines[open].ends_with(';') {
            continue;
        }
        let close = format!("{indent}}}");
        if let Some(end) = (open + 1..lines.len()).find(|&k| lines[k] == close) {
            let n = end - i + 1;
            if n > max {
                long.push((name, n));
            }
        }
    }
    long
}

/// The module path of a file under `src/` (`src/world/city/mod.rs` → `world::city`).
fn module_of(src: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src).unwrap().with_extension("");
    let mut parts: Vec<String> = rel.iter().map(|s| s.to_string_lossy().into_owned()).collect();
    if parts.last().is_some_and(|l| l == "mod" || l == "lib") {
        parts.pop();
    }
    parts
}

/// The `use` paths of `text` outside its test modules, braces expanded.
fn use_paths(text: &str) -> Vec<Vec<String>> {
    // Test modules may import what they like: cut at the first one at the top level.
    let code = text.split("\n#[cfg(test)]\n").next().unwrap_or(text);
    let mut out = Vec::new();
    let mut rest = code;
    while let Some(at) = rest.find("use ") {
        let before = &rest[..at];
        let line_start = before.rfind('\n').map_or(0, |k| k + 1);
        let prefix = before[line_start..].trim();
        let after = &rest[at + 4..];
        let Some(end) = after.find(';') else { break };
        if prefix.is_empty() || prefix == "pub" || prefix.starts_with("pub(") {
            expand("", &after[..end].replace(['\n', ' '], ""), &mut out);
        }
        rest = &after[end..];
    }
    out
}

/// `a::{b, c::{d}}` as the paths `a::b` and `a::c::d`.
fn expand(prefix: &str, tree: &str, out: &mut Vec<Vec<String>>) {
    let Some(open) = tree.find('{') else {
        let path = format!("{prefix}{tree}");
        let path = path.split(" as ").next().unwrap_or(&path).to_owned();
        out.push(path.split("::").filter(|s| !s.is_empty()).map(str::to_owned).collect());
        return;
    };
    let head = format!("{prefix}{}", &tree[..open]);
    let inner = &tree[open + 1..tree.rfind('}').unwrap_or(tree.len())];
    let (mut depth, mut start) = (0, 0);
    for (k, c) in inner.char_indices() {
        match c {
            '{' => depth += 1,
            '}' => depth -= 1,
            ',' if depth == 0 => {
                expand(&head, &inner[start..k], out);
                start = k + 1;
            }
            _ => {}
        }
    }
    if start < inner.len() {
        expand(&head, &inner[start..], out);
    }
}

/// The import graph of the files under `src`: each file's module → the modules (files) its
/// `use`s name (the longest module path that is a file; a name a folder's `mod.rs` re-exports
/// counts as that `mod.rs`, which is why siblings import straight from the defining file).
fn import_graph(src: &Path, files: &[(PathBuf, String)]) -> BTreeMap<Vec<String>, BTreeSet<Vec<String>>> {
    let modules: BTreeSet<Vec<String>> = files.iter().map(|(p, _)| module_of(src, p)).collect();
    let resolve = |path: &[String]| (0..=path.len()).rev().map(|k| path[..k].to_vec()).find(|m| modules.contains(m));
    let mut graph = BTreeMap::new();
    for (p, text) in files {
        let me = module_of(src, p);
        let mut deps = BTreeSet::new();
        for path in use_paths(text) {
            let Some(first) = path.first() else { continue };
            let full: Vec<String> = match first.as_str() {
                "crate" => path[1..].to_vec(),
                "self" => me.iter().chain(&path[1..]).cloned().collect(),
                "super" => {
                    let ups = path.iter().take_while(|s| *s == "super").count();
                    let base = &me[..me.len().saturating_sub(ups)];
                    base.iter().chain(&path[ups..]).cloned().collect()
                }
                child if modules.contains(&me.iter().cloned().chain([child.to_owned()]).collect::<Vec<_>>()) => {
                    me.iter().chain(&path).cloned().collect()
                }
                _ => continue,
            };
            if let Some(m) = resolve(&full)
                && m != me
            {
                deps.insert(m);
            }
        }
        graph.insert(me, deps);
    }
    graph
}

/// One circle of `graph`, if it has any (depth-first search).
fn a_circle(graph: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>) -> Option<Vec<String>> {
    fn visit<'g>(
        v: &'g Vec<String>,
        graph: &'g BTreeMap<Vec<String>, BTreeSet<Vec<String>>>,
        state: &mut BTreeMap<&'g Vec<String>, u8>,
        stack: &mut Vec<&'g Vec<String>>,
    ) -> Option<Vec<String>> {
        state.insert(v, 1);
        stack.push(v);
        for w in graph.get(v).into_iter().flatten() {
            match state.get(w) {
                Some(1) => {
                    let from = stack.iter().position(|s| *s == w).unwrap_or(0);
                    return Some(stack[from..].iter().map(|m| m.join("::")).collect());
                }
                Some(_) => {}
                None => {
                    if let Some(c) = visit(w, graph, state, stack) {
                        return Some(c);
                    }
                }
            }
        }
        stack.pop();
        state.insert(v, 2);
        None
    }
    let mut state = BTreeMap::new();
    graph.keys().find_map(|v| if state.contains_key(v) { None } else { visit(v, graph, &mut state, &mut Vec::new()) })
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn no_source_file_is_over_800_lines_and_no_function_over_120() {
    let files = sources(&root().join("src"));
    assert!(files.len() > 100, "read {} files", files.len());
    let mut problems = Vec::new();
    for (p, text) in &files {
        let n = text.lines().count();
        if n > MAX_FILE_LINES {
            problems.push(format!("{}: {n} lines", p.display()));
        }
        for (name, lines) in long_functions(text, MAX_FN_LINES) {
            problems.push(format!("{}: fn {name} is {lines} lines", p.display()));
        }
    }
    assert!(
        problems.is_empty(),
        "over {MAX_FILE_LINES} lines a file or {MAX_FN_LINES} a function:\n{}",
        problems.join("\n")
    );
}

#[test]
fn the_library_has_no_import_circle() {
    let src = root().join("src");
    let files: Vec<(PathBuf, String)> =
        sources(&src).into_iter().filter(|(p, _)| !p.starts_with(src.join("bin"))).collect();
    let graph = import_graph(&src, &files);
    let edges: usize = graph.values().map(BTreeSet::len).sum();
    assert!(edges > 300, "only {edges} imports found: the parser misses them");
    assert_eq!(a_circle(&graph), None, "an import circle");
}

#[test]
fn the_architecture_map_is_short() {
    let bytes = std::fs::read(root().join("ARCHITECTURE.md")).unwrap().len();
    assert!(bytes < MAX_ARCHITECTURE_BYTES, "ARCHITECTURE.md is {bytes} bytes");
}

/// The checks on a made-up tree that breaks each of them.
#[test]
fn each_check_finds_what_it_checks_for() {
    let body = "    let x = 1;\n".repeat(130);
    let text = format!("pub(crate) fn long() {{\n{body}}}\n\nfn short() {{\n}}\n\nfn decl();\n");
    assert_eq!(long_functions(&text, MAX_FN_LINES), [("long".to_owned(), 132)]);

    let dir = tempfile::tempdir().unwrap();
    let src = dir.path();
    std::fs::create_dir_all(src.join("a")).unwrap();
    let write = |p: &str, t: &str| std::fs::write(src.join(p), t).unwrap();
    write("lib.rs", "mod a;\nmod b;\n");
    write("a/mod.rs", "mod x;\nmod y;\npub use x::X;\npub use self::y::Y;\n");
    write("a/x.rs", "use super::y::Y;\npub struct X;\n");
    write("a/y.rs", "pub struct Y;\n#[cfg(test)]\nmod tests {\n    use super::super::X;\n}\n");
    write("b.rs", "use crate::a::{X, y::{Y}};\n");
    let files = sources(src);
    let graph = import_graph(src, &files);
    let m = |s: &str| s.split("::").filter(|x| !x.is_empty()).map(str::to_owned).collect::<Vec<_>>();
    assert_eq!(graph[&m("a")], [m("a::x"), m("a::y")].into());
    assert_eq!(graph[&m("b")], [m("a"), m("a::y")].into());
    assert_eq!(a_circle(&graph), None, "a test module's imports do not count");
    // y importing the name through its folder's face: a circle a → y → a.
    write("a/y.rs", "use super::X;\npub struct Y;\n");
    let graph = import_graph(src, &sources(src));
    let circle = a_circle(&graph).expect("the circle through the face");
    assert!(circle.contains(&"a".to_owned()) && circle.contains(&"a::y".to_owned()), "{circle:?}");
}
