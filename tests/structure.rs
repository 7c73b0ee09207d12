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
    let code = code_only(text);
    let lines: Vec<&str> = code.lines().map(str::trim_end).collect();
    let mut long = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        let trimmed = line.trim_start();
        let indent = &line[..line.len() - trimmed.len()];
        let Some(at) = trimmed.find("fn ") else { continue };
        let head = &trimmed[..at];
        // `pub(in crate::x)` is one visibility: drop what its parentheses hold first.
        let head = match (head.find('('), head.rfind(')')) {
            (Some(a), Some(b)) if a < b => format!("{}{}", &head[..a], &head[b + 1..]),
            _ => head.to_owned(),
        };
        let is_fn = head.split_whitespace().all(|w| ["pub", "const", "async", "unsafe", "extern"].contains(&w));
        if !is_fn {
            continue;
        }
        let name: String = trimmed[at + 3..].chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
        // The body opens on the signature's last line; a declaration ends with `;`.
        let Some(open) = (i..lines.len()).find(|&k| lines[k].ends_with('{') || lines[k].ends_with(';')) else {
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

/// `text` with its comments, string and character literals blanked out (newlines kept), so
/// that only code is read: a word like "because" in a comment is not a `use`, a path in a doc
/// link is not an import.
fn code_only(text: &str) -> String {
    let c: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    let blank = |ch: char| if ch == '\n' { '\n' } else { ' ' };
    while i < c.len() {
        if c[i] == '/' && c.get(i + 1) == Some(&'/') {
            while i < c.len() && c[i] != '\n' {
                out.push(' ');
                i += 1;
            }
        } else if c[i] == '/' && c.get(i + 1) == Some(&'*') {
            let mut depth = 0;
            while i < c.len() {
                if c[i] == '/' && c.get(i + 1) == Some(&'*') {
                    depth += 1;
                    out.push_str("  ");
                    i += 2;
                } else if c[i] == '*' && c.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    out.push_str("  ");
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    out.push(blank(c[i]));
                    i += 1;
                }
            }
        } else if c[i] == 'r'
            && (c.get(i + 1) == Some(&'"') || c.get(i + 1) == Some(&'#'))
            && (i == 0 || !c[i - 1].is_alphanumeric() && c[i - 1] != '_')
        {
            // A raw string: r"…" or r#"…"#.
            let hashes = c[i + 1..].iter().take_while(|&&ch| ch == '#').count();
            if c.get(i + 1 + hashes) != Some(&'"') {
                out.push(c[i]);
                i += 1;
                continue;
            }
            let end: String = std::iter::once('"').chain(std::iter::repeat_n('#', hashes)).collect();
            let start = i + 2 + hashes;
            let rest: String = c[start..].iter().collect();
            let len = rest.find(&end).map_or(rest.chars().count(), |b| rest[..b].chars().count() + end.len());
            for &ch in &c[i..(start + len).min(c.len())] {
                out.push(blank(ch));
            }
            i = start + len;
        } else if c[i] == '"' {
            out.push(' ');
            i += 1;
            while i < c.len() && c[i] != '"' {
                if c[i] == '\\' {
                    out.push(' ');
                    i += 1;
                }
                if i < c.len() {
                    out.push(blank(c[i]));
                    i += 1;
                }
            }
            out.push(' ');
            i += 1;
        } else if c[i] == '\'' && (c.get(i + 2) == Some(&'\'') || c.get(i + 1) == Some(&'\\')) {
            // A character literal ('x', '\n', '\''); a lifetime has no closing quote.
            let close = (i + 2..c.len().min(i + 12)).find(|&k| c[k] == '\'' && (k != i + 2 || c[i + 1] != '\\'));
            let end = close.unwrap_or(i);
            for _ in i..=end {
                out.push(' ');
            }
            i = end + 1;
        } else {
            out.push(c[i]);
            i += 1;
        }
    }
    out
}

/// `text` (trimmed at its start) without a leading visibility: `pub`, `pub(crate)`, `pub(in …)`.
fn without_visibility(text: &str) -> &str {
    text.strip_prefix("pub").map_or(text, |a| {
        let a = a.trim_start();
        if a.starts_with('(') { a.find(')').map_or(a, |k| a[k + 1..].trim_start()) } else { a }
    })
}

/// The code of `text` before its first top-level test module (`#[cfg(test)]` then
/// `mod`, `pub mod` or `pub(…) mod`): test modules may import what they like.
fn before_tests(code: &str) -> &str {
    let mut from = 0;
    while let Some(at) = code[from..].find("\n#[cfg(test)]") {
        let start = from + at + 1;
        let after = code[start + "#[cfg(test)]".len()..].trim_start();
        let after = without_visibility(after);
        if after.starts_with("mod ") {
            return &code[..start];
        }
        from = start;
    }
    code
}

/// The module paths `text` names outside its test modules: every `use` (braces expanded,
/// aliases dropped) and every path written out in the code (`crate::…`, `super::…`,
/// `self::…`), comments and literals left out.
fn use_paths(text: &str) -> Vec<Vec<String>> {
    let stripped = code_only(text);
    let code = before_tests(&stripped);
    let mut out = Vec::new();
    // `use` statements: a line whose first word (after a visibility) is `use`.
    let mut offset = 0;
    for line in code.split_inclusive('\n') {
        let t = line.trim_start();
        let t = without_visibility(t);
        if let Some(rest) = t.strip_prefix("use ") {
            let start = offset + (line.len() - rest.len());
            if let Some(end) = code[start..].find(';') {
                let tree: String = code[start..start + end]
                    .split(',')
                    .map(|item| item.split(" as ").next().unwrap_or(item))
                    .collect::<Vec<_>>()
                    .join(",");
                let tree: String = tree.chars().filter(|c| !c.is_whitespace()).collect();
                expand("", &tree, &mut out);
            }
        }
        offset += line.len();
    }
    // Paths written out in the code.
    let bytes = code.as_bytes();
    for root in ["crate::", "super::", "self::"] {
        let mut from = 0;
        while let Some(at) = code[from..].find(root) {
            let start = from + at;
            from = start + root.len();
            if start > 0
                && (bytes[start - 1].is_ascii_alphanumeric() || bytes[start - 1] == b'_' || bytes[start - 1] == b':')
            {
                continue;
            }
            let path: String =
                code[start..].chars().take_while(|c| c.is_alphanumeric() || *c == '_' || *c == ':').collect();
            out.push(path.split("::").filter(|s| !s.is_empty()).map(str::to_owned).collect());
        }
    }
    out
}

/// `a::{b, c::{d}}` as the paths `a::b` and `a::c::d`.
fn expand(prefix: &str, tree: &str, out: &mut Vec<Vec<String>>) {
    let Some(open) = tree.find('{') else {
        let path = format!("{prefix}{tree}");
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

/// What breaks the size limits: files over [`MAX_FILE_LINES`], functions over [`MAX_FN_LINES`].
fn over_limits(files: &[(PathBuf, String)]) -> Vec<String> {
    let mut problems = Vec::new();
    for (p, text) in files {
        let n = text.lines().count();
        if n > MAX_FILE_LINES {
            problems.push(format!("{}: {n} lines", p.display()));
        }
        for (name, lines) in long_functions(text, MAX_FN_LINES) {
            problems.push(format!("{}: fn {name} is {lines} lines", p.display()));
        }
    }
    problems
}

#[test]
fn no_source_file_is_over_800_lines_and_no_function_over_120() {
    let files = sources(&root().join("src"));
    assert!(files.len() > 100, "read {} files", files.len());
    let problems = over_limits(&files);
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
    let text = format!(
        "pub(crate) fn long() {{\n{body}}}\n\nfn short() {{\n}}\n\nfn decl();\n\npub(in crate::a) fn scoped() {{ // a comment\n{body}}}\n\nfn in_a_string() {{\n    let s = \"\n}}\n\";\n{body}}}\n"
    );
    let long: Vec<String> = long_functions(&text, MAX_FN_LINES).into_iter().map(|(n, _)| n).collect();
    assert_eq!(long, ["long", "scoped", "in_a_string"]);
    let big = (PathBuf::from("big.rs"), "// a line\n".repeat(MAX_FILE_LINES + 1));
    assert_eq!(over_limits(&[big]), ["big.rs: 801 lines"]);

    let dir = tempfile::tempdir().unwrap();
    let src = dir.path();
    std::fs::create_dir_all(src.join("a")).unwrap();
    let write = |p: &str, t: &str| std::fs::write(src.join(p), t).unwrap();
    write("lib.rs", "mod a;\nmod b;\n");
    write("a/mod.rs", "mod x;\nmod y;\npub use x::X;\npub use self::y::Y;\n");
    // A comment that says "because" is no `use`; a doc link is no import.
    write("a/x.rs", "// because of this\nuse super::y::Y;\n/// [`super::X`]\npub struct X;\n");
    write("a/y.rs", "pub struct Y;\n#[cfg(test)]\npub(super) mod tests {\n    use super::super::X;\n}\n");
    write("b.rs", "use crate::a::{X, y::{Y}};\nuse crate::a::x as renamed;\n");
    let files = sources(src);
    let graph = import_graph(src, &files);
    let m = |s: &str| s.split("::").filter(|x| !x.is_empty()).map(str::to_owned).collect::<Vec<_>>();
    assert_eq!(graph[&m("a")], [m("a::x"), m("a::y")].into());
    assert_eq!(graph[&m("a::x")], [m("a::y")].into());
    assert_eq!(graph[&m("b")], [m("a"), m("a::x"), m("a::y")].into());
    assert_eq!(a_circle(&graph), None, "a test module's imports and a doc link do not count");
    // y importing the name through its folder's face: a circle a → y → a.
    write("a/y.rs", "use super::X;\npub struct Y;\n");
    let circle = a_circle(&import_graph(src, &sources(src))).expect("the circle through the face");
    assert!(circle.contains(&"a".to_owned()) && circle.contains(&"a::y".to_owned()), "{circle:?}");
    // The same written as a path in the code, with no `use`.
    write("a/y.rs", "pub struct Y(pub super::X);\n");
    assert!(a_circle(&import_graph(src, &sources(src))).is_some(), "a path in the code is an import too");
}
