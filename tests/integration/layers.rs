//! The crate's layer order (ARCHITECTURE.md): a module may use modules of its own layer or
//! below, never above, and the graph of top-level modules has no circle. Read from the
//! sources: every `crate::…` path outside comments, including `use crate::{a, b::c}` groups.

use std::collections::{BTreeMap, BTreeSet};

use crate::common;

/// Layers, bottom first. The binary (`src/bin`) is a client of the library and not listed.
const LAYERS: &[&[&str]] = &[
    &["geometry", "model"],
    &["error", "files"],
    &["belief", "planner"],
    &["world"],
    &["import"],
    &["scenario"],
    &["controller"],
    &["sim"],
    &["eval"],
    &["output"],
    &["protocol"],
];

fn layer(module: &str) -> Option<usize> {
    LAYERS.iter().position(|l| l.contains(&module))
}

/// The top-level module a `crate::` path names (`Error`/`Result` are `error`'s re-exports).
fn module_of(name: &str) -> String {
    match name {
        "Error" | "Result" => "error".into(),
        other => other.to_string(),
    }
}

/// Source without `//` comments (doc comments link upward freely) and string literals.
fn code_only(source: &str) -> String {
    let mut out = String::with_capacity(source.len());
    for line in source.lines() {
        let mut in_str = false;
        let mut prev = ' ';
        let mut kept = String::new();
        let chars: Vec<char> = line.chars().collect();
        let mut i = 0;
        while i < chars.len() {
            let c = chars[i];
            if !in_str && c == '/' && chars.get(i + 1) == Some(&'/') {
                break;
            }
            if c == '"' && prev != '\\' {
                in_str = !in_str;
            } else if !in_str {
                kept.push(c);
            }
            prev = c;
            i += 1;
        }
        out.push_str(&kept);
        out.push('\n');
    }
    out
}

/// Every top-level module named by a `crate::` path in `source`.
fn crate_imports(source: &str) -> BTreeSet<String> {
    let code = code_only(source);
    let mut found = BTreeSet::new();
    let mut rest = code.as_str();
    while let Some(at) = rest.find("crate::") {
        let before = rest[..at].chars().last();
        rest = &rest[at + "crate::".len()..];
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
            continue; // `my_crate::` is another crate
        }
        if let Some(group) = rest.strip_prefix('{') {
            // Top-level names of the group, skipping nested braces.
            let mut depth = 0;
            let mut name = String::new();
            let mut at_start = true;
            for c in group.chars() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => break,
                    '}' => depth -= 1,
                    ',' if depth == 0 => at_start = true,
                    c if depth == 0 && at_start && (c.is_alphanumeric() || c == '_') => {
                        name.push(c)
                    }
                    _ if depth == 0 && !name.is_empty() => {
                        found.insert(module_of(&name));
                        name.clear();
                        at_start = false;
                    }
                    _ => {}
                }
            }
            if !name.is_empty() {
                found.insert(module_of(&name));
            }
        } else {
            let name: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            if !name.is_empty() {
                found.insert(module_of(&name));
            }
        }
    }
    found
}

/// `(module, source)` of every library file: `src/x.rs` and `src/x/**.rs` are module `x`.
fn library_sources() -> Vec<(String, String)> {
    let src = common::repo("src");
    let mut out = Vec::new();
    for file in common::files_under(&src)
        .into_iter()
        .filter(|f| f.extension().is_some_and(|e| e == "rs"))
    {
        let rel = file.as_path();
        let first = rel
            .components()
            .next()
            .unwrap()
            .as_os_str()
            .to_string_lossy();
        let module = first.trim_end_matches(".rs").to_string();
        if module == "bin" || module == "lib" {
            continue;
        }
        out.push((module, std::fs::read_to_string(src.join(rel)).unwrap()));
    }
    out
}

/// The upward imports and module circles of `sources`, one message each.
fn violations(sources: &[(String, String)]) -> Vec<String> {
    let mut problems = Vec::new();
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (module, source) in sources {
        let Some(own) = layer(module) else {
            problems.push(format!(
                "module `{module}` is in no layer of tests/integration/layers.rs"
            ));
            continue;
        };
        for used in crate_imports(source) {
            if used == *module {
                continue;
            }
            match layer(&used) {
                Some(l) if l > own => problems.push(format!(
                    "`{module}` (layer {own}) uses `{used}` (layer {l}): an upward import"
                )),
                None => problems.push(format!("`{module}` uses `{used}`, which is in no layer")),
                _ => {}
            }
            graph.entry(module.clone()).or_default().insert(used);
        }
    }
    // Circles: depth-first search for a back edge.
    fn visit(
        node: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        stack: &mut Vec<String>,
        done: &mut BTreeSet<String>,
        problems: &mut Vec<String>,
    ) {
        if let Some(at) = stack.iter().position(|n| n == node) {
            let mut circle = stack[at..].to_vec();
            circle.push(node.to_string());
            problems.push(format!("module circle: {}", circle.join(" → ")));
            return;
        }
        if !done.insert(node.to_string()) {
            return;
        }
        stack.push(node.to_string());
        for next in graph.get(node).into_iter().flatten() {
            visit(next, graph, stack, done, problems);
        }
        stack.pop();
    }
    let mut done = BTreeSet::new();
    for node in graph.keys() {
        visit(node, &graph, &mut Vec::new(), &mut done, &mut problems);
    }
    problems
}

#[test]
fn no_module_imports_upward_and_there_is_no_circle() {
    let sources = library_sources();
    assert!(sources.len() > 40, "found only {} files", sources.len());
    let problems = violations(&sources);
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn an_upward_import_and_a_circle_are_caught() {
    let mut sources = library_sources();
    // The motion models reaching for the simulator: upward, and a circle (sim uses model).
    sources.push((
        "model".into(),
        "use crate::{error::Error, sim::{Environment, Simulation}};\n".into(),
    ));
    let problems = violations(&sources);
    assert!(
        problems
            .iter()
            .any(|p| p.starts_with("`model` (layer 0) uses `sim` (layer 7)")),
        "{problems:?}"
    );
    assert!(
        problems.iter().any(|p| p.starts_with("module circle:")),
        "{problems:?}"
    );
    // Comments and strings do not count; a plain path does.
    let quiet = crate_imports("// use crate::sim;\nlet s = \"crate::eval\";\n");
    assert!(quiet.is_empty(), "{quiet:?}");
    let loud = crate_imports("let r: crate::Result<()> = crate::planner::plan(&x);");
    assert_eq!(
        loud,
        BTreeSet::from(["error".to_string(), "planner".to_string()])
    );
    assert!(common::repo("ARCHITECTURE.md").exists());
}

/// Longest function body allowed in `src/` (lines from `fn` to its closing brace).
const MAX_FUNCTION_LINES: usize = 150;

/// Functions over the limit that stay, with why (`file:name`).
const LONG_FUNCTIONS: &[(&str, &str)] = &[];

/// `(name, first line, lines)` of every `fn` in `source` longer than `limit` lines.
fn long_functions(source: &str, limit: usize) -> Vec<(String, usize, usize)> {
    // Strings and comments out, then the brace character literals.
    let code = code_only(source)
        .replace("'{'", "' '")
        .replace("'}'", "' '");
    let lines: Vec<&str> = code.lines().collect();
    let mut out = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        let Some(at) = line.find("fn ") else { continue };
        if at > 0 && !line[..at].ends_with([' ', '(', '>']) {
            continue;
        }
        let name: String = line[at + 3..]
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        if name.is_empty() {
            continue;
        }
        let (mut depth, mut opened) = (0i64, false);
        for (j, l) in lines.iter().enumerate().skip(i) {
            for c in l.chars() {
                match c {
                    '{' => {
                        depth += 1;
                        opened = true;
                    }
                    '}' => depth -= 1,
                    _ => {}
                }
            }
            if !opened && l.trim_end().ends_with(';') {
                break; // a declaration without a body (a trait method)
            }
            if opened && depth <= 0 {
                if j - i + 1 > limit {
                    out.push((name.clone(), i + 1, j - i + 1));
                }
                break;
            }
        }
    }
    out
}

#[test]
fn no_function_in_src_is_longer_than_the_limit() {
    let src = common::repo("src");
    let mut problems = Vec::new();
    let mut used = BTreeSet::new();
    for file in common::files_under(&src)
        .into_iter()
        .filter(|f| f.extension().is_some_and(|e| e == "rs"))
    {
        let source = std::fs::read_to_string(src.join(&file)).unwrap();
        for (name, line, n) in long_functions(&source, MAX_FUNCTION_LINES) {
            let key = format!("{}:{name}", file.display());
            if LONG_FUNCTIONS.iter().any(|(k, _)| *k == key) {
                used.insert(key);
            } else {
                problems.push(format!(
                    "src/{}:{line}: `{name}` has {n} lines (at most {MAX_FUNCTION_LINES})",
                    file.display()
                ));
            }
        }
    }
    for (k, _) in LONG_FUNCTIONS {
        if !used.contains(*k) {
            problems.push(format!(
                "LONG_FUNCTIONS lists `{k}`, which is no longer long"
            ));
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn a_long_function_is_found_and_braces_in_strings_do_not_count() {
    let body = "    let x = 1;\n".repeat(10);
    let source = format!(
        "fn short() {{}}\npub(crate) fn long(a: &str) -> usize {{\n    let s = \"{{{{\";\n    let c = '}}';\n{body}    0\n}}\ntrait T {{ fn m(&self); }}\n"
    );
    let found = long_functions(&source, 10);
    assert_eq!(found, vec![("long".to_string(), 2, 15)]);
    assert!(long_functions(&source, 15).is_empty());
}
