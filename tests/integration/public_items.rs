//! The crate docs' list of public items (`src/lib.rs`, "Public items") against what each
//! top-level module exports: its `pub use` re-exports and its own `pub` items, read from
//! the module's root file. A name exported but not listed, or listed but not exported,
//! fails the test, so the list is the library's surface and stays it.

use std::collections::{BTreeMap, BTreeSet};

use crate::common;
use common::repo;

const MODULES: &[&str] = &[
    "model",
    "geometry",
    "error",
    "files",
    "belief",
    "planner",
    "world",
    "import",
    "scenario",
    "controller",
    "sim",
    "eval",
    "output",
    "protocol",
];

/// The source without `//` comments and without the unit tests at its end.
fn code_only(source: &str) -> String {
    let source = source
        .find("#[cfg(test)]\nmod tests")
        .map_or(source, |i| &source[..i]);
    source
        .lines()
        .map(|l| l.find("//").map_or(l, |i| &l[..i]))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The names a module's root file exports (not those marked `#[doc(hidden)]`).
fn exports(module: &str) -> BTreeSet<String> {
    let dir = repo(&format!("src/{module}/mod.rs"));
    let path = if dir.exists() {
        dir
    } else {
        repo(&format!("src/{module}.rs"))
    };
    let code = code_only(&std::fs::read_to_string(&path).unwrap());
    let mut out = BTreeSet::new();
    let mut hidden = false;
    let mut rest = code.as_str();
    while let Some(line) = rest.lines().next() {
        let start = line.trim_start();
        if start.starts_with("#[doc(hidden)]") {
            hidden = true;
        } else if line.starts_with("pub use ") {
            // A `pub use` may span lines: up to its `;`.
            let end = rest.find(';').unwrap();
            let stmt = &rest["pub use ".len()..end];
            if !hidden {
                for name in stmt.split(',') {
                    let clean = |s: &str| {
                        s.trim_matches(|c: char| c.is_whitespace() || c == '{' || c == '}')
                            .to_string()
                    };
                    let name = clean(name);
                    let name = name.rsplit(" as ").next().unwrap();
                    let name = clean(name.rsplit("::").next().unwrap());
                    if !name.is_empty() && name != "self" {
                        out.insert(name);
                    }
                }
            }
            hidden = false;
            rest = &rest[end + 1..];
            rest = rest.strip_prefix('\n').unwrap_or(rest);
            continue;
        } else if let Some(decl) = line.strip_prefix("pub ") {
            for kind in [
                "struct ", "enum ", "trait ", "fn ", "const ", "static ", "type ", "mod ",
            ] {
                if let Some(name) = decl.strip_prefix(kind) {
                    let name: String = name
                        .chars()
                        .take_while(|c| c.is_alphanumeric() || *c == '_')
                        .collect();
                    if !hidden {
                        out.insert(name);
                    }
                }
            }
            hidden = false;
        } else if !start.starts_with("#[") && !start.is_empty() {
            hidden = false;
        }
        rest = &rest[line.len()..];
        rest = rest.strip_prefix('\n').unwrap_or(rest);
    }
    out
}

/// `module → names` of the crate docs' list: every `` [`Name`](module::Name) `` link.
fn listed() -> BTreeMap<String, BTreeSet<String>> {
    let lib = std::fs::read_to_string(repo("src/lib.rs")).unwrap();
    let start = lib
        .find("//! ## Public items")
        .expect("a Public items section");
    let section: String = lib[start..]
        .lines()
        .take_while(|l| l.starts_with("//!"))
        .map(|l| l.trim_start_matches("//!"))
        .collect::<Vec<_>>()
        .join(" ");
    let mut out: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for link in section.split("`](").skip(1) {
        let target = &link[..link.find(')').unwrap()];
        // `crate::import::…`: `import` is a keyword, so its links are spelled from the root.
        // `fn@`/`mod@` disambiguate a name that is both (`sim::record`).
        let target = target.split_once('@').map_or(target, |(_, t)| t);
        let target = target.trim_start_matches("crate::");
        if let Some((module, name)) = target.split_once("::") {
            out.entry(module.to_string())
                .or_default()
                .insert(name.to_string());
        }
    }
    out
}

#[test]
fn the_crate_docs_list_every_public_item_and_nothing_else() {
    let listed = listed();
    let mut problems = Vec::new();
    for m in MODULES {
        let have = exports(m);
        let doc = listed.get(*m).cloned().unwrap_or_default();
        for n in have.difference(&doc) {
            problems.push(format!(
                "`{m}::{n}` is exported but not in lib.rs's Public items"
            ));
        }
        for n in doc.difference(&have) {
            problems.push(format!(
                "lib.rs's Public items lists `{m}::{n}`, which {m} does not export"
            ));
        }
    }
    for m in listed.keys() {
        if !MODULES.contains(&m.as_str()) {
            problems.push(format!(
                "lib.rs's Public items lists module `{m}`, not a module of the crate here"
            ));
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    let total: usize = listed.values().map(BTreeSet::len).sum();
    assert!(total > 200, "only {total} items read from the list");
}

#[test]
fn the_reader_sees_multi_line_re_exports_and_skips_hidden_ones() {
    let planner = exports("planner");
    assert!(planner.contains("Planner") && planner.contains("SolverSettings"));
    assert!(planner.contains("homotopy"), "a `pub mod` counts");
    assert!(!planner.contains("derivatives") && !planner.contains("terminal_from_last_rollout"));
    assert!(
        !planner.contains("barrier"),
        "a private `mod` does not count"
    );
}

#[test]
fn every_library_module_is_listed_here() {
    let lib = code_only(&std::fs::read_to_string(repo("src/lib.rs")).unwrap());
    let declared: BTreeSet<&str> = lib
        .lines()
        .filter_map(|l| l.strip_prefix("pub mod "))
        .map(|l| l.trim_end_matches(';'))
        .collect();
    assert_eq!(declared, MODULES.iter().copied().collect());
}
