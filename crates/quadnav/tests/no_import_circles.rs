//! The house stays in order: in no crate of the workspace does a module import another that
//! imports it back, directly or through others; crates point one way (core → sim, plan, control
//! → autonomy → quadnav → python), `quadnav-sim` knows nothing of the controllers, control and
//! plan never import each other, and `serve` does not reach into the command line.
//!
//! Modules are the top-level ones of each crate (`src/x.rs` or `src/x/`); a reference is any
//! `crate::x` in the code outside comments.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Every `.rs` file under `dir`.
fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The code of a file without its comments (line comments, doc comments, block comments).
fn code(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut block = 0usize;
    for line in text.lines() {
        let mut rest = line;
        let mut kept = String::new();
        loop {
            if block > 0 {
                match rest.find("*/") {
                    Some(i) => {
                        block -= 1;
                        rest = &rest[i + 2..];
                    }
                    None => break,
                }
            } else {
                let lc = rest.find("//");
                let bc = rest.find("/*");
                match (lc, bc) {
                    (Some(l), Some(b)) if b < l => {
                        kept.push_str(&rest[..b]);
                        block += 1;
                        rest = &rest[b + 2..];
                    }
                    (Some(l), _) => {
                        kept.push_str(&rest[..l]);
                        break;
                    }
                    (None, Some(b)) => {
                        kept.push_str(&rest[..b]);
                        block += 1;
                        rest = &rest[b + 2..];
                    }
                    (None, None) => {
                        kept.push_str(rest);
                        break;
                    }
                }
            }
        }
        out.push_str(&kept);
        out.push('\n');
    }
    out
}

/// Top-level module of a file of `src/`.
fn module_of(src: &Path, file: &Path) -> Option<String> {
    let rel = file.strip_prefix(src).ok()?;
    let first = rel.components().next()?.as_os_str().to_str()?.to_string();
    let name = first.trim_end_matches(".rs").to_string();
    (name != "lib" && name != "main" && name != "mod").then_some(name)
}

/// Module → the other top-level modules of its crate it names.
fn graph(src: &Path, prefix: &str) -> BTreeMap<String, BTreeSet<String>> {
    let mut files = Vec::new();
    sources(src, &mut files);
    let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for f in &files {
        let Some(m) = module_of(src, f) else {
            continue;
        };
        let text = code(&std::fs::read_to_string(f).expect("readable source"));
        let deps = g.entry(m.clone()).or_default();
        for (i, _) in text.match_indices(prefix) {
            // `$crate::` in a macro is the crate root, as `crate::` is.
            let name: String = text[i + prefix.len()..]
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            if !name.is_empty() && name != m {
                deps.insert(name);
            }
        }
    }
    // Only references to modules of this crate (not re-exported items at the root).
    let modules: BTreeSet<String> = g.keys().cloned().collect();
    for deps in g.values_mut() {
        deps.retain(|d| modules.contains(d));
    }
    g
}

/// A cycle of `g`, if it has one.
fn cycle(g: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        n: &str,
        g: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        stack: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        state.insert(n.to_string(), 1);
        stack.push(n.to_string());
        for d in g.get(n).into_iter().flatten() {
            match state.get(d.as_str()).copied().unwrap_or(0) {
                1 => {
                    let start = stack.iter().position(|s| s == d).unwrap_or(0);
                    let mut c = stack[start..].to_vec();
                    c.push(d.clone());
                    return Some(c);
                }
                0 => {
                    if let Some(c) = visit(d, g, state, stack) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        stack.pop();
        state.insert(n.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for n in g.keys() {
        if state.get(n.as_str()).copied().unwrap_or(0) == 0 {
            if let Some(c) = visit(n, g, &mut state, &mut Vec::new()) {
                return Some(c);
            }
        }
    }
    None
}

/// Each crate's sources with the path that names its modules; the command line's modules name
/// each other through `super::`.
const CRATES: &[(&str, &str)] = &[
    ("crates/quadnav-core/src", "crate::"),
    ("crates/quadnav-sim/src", "crate::"),
    ("crates/quadnav-plan/src", "crate::"),
    ("crates/quadnav-control/src", "crate::"),
    ("crates/quadnav-autonomy/src", "crate::"),
    ("crates/quadnav/src", "crate::"),
    ("crates/quadnav/src/cli", "super::"),
    ("crates/quadnav/src/scenario", "super::"),
];

/// Directory modules whose children must not import one another in a circle either.
#[test]
fn no_directory_module_has_an_import_circle() {
    for (c, prefix) in [
        ("crates/quadnav-sim/src/crowd", "super::"),
        ("crates/quadnav-core/src/world", "super::"),
    ] {
        let g = graph(&root().join(c), prefix);
        if let Some(cy) = cycle(&g) {
            panic!("{c}: import circle {}", cy.join(" → "));
        }
    }
}

#[test]
fn no_crate_has_an_import_circle() {
    for (c, prefix) in CRATES {
        let g = graph(&root().join(c), prefix);
        assert!(g.len() > 1, "{c}: modules found");
        if let Some(cy) = cycle(&g) {
            panic!("{c}: import circle {}", cy.join(" → "));
        }
    }
}

#[test]
fn the_circle_finder_finds_a_planted_circle() {
    let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (a, b) in [("a", "b"), ("b", "c"), ("c", "a"), ("d", "a")] {
        g.entry(a.into()).or_default().insert(b.into());
        g.entry(b.into()).or_default();
    }
    let c = cycle(&g).expect("a → b → c → a");
    assert_eq!(c.first(), c.last());
    assert_eq!(c.len(), 4);
    g.get_mut("c").expect("c").clear();
    assert!(cycle(&g).is_none());
}

fn manifest_deps(krate: &str) -> BTreeSet<String> {
    let text = std::fs::read_to_string(root().join(krate).join("Cargo.toml")).expect("manifest");
    let mut deps = BTreeSet::new();
    let mut section = String::new();
    for line in text.lines() {
        let line = line.trim();
        if line.starts_with('[') {
            section = line.to_string();
            continue;
        }
        if section == "[dependencies]" || section == "[dev-dependencies]" {
            if let Some(name) = line.split(['.', ' ', '=']).next() {
                if name.starts_with("quadnav") {
                    deps.insert(name.to_string());
                }
            }
        }
    }
    deps
}

#[test]
fn crates_point_one_way() {
    let set = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<BTreeSet<_>>();
    assert_eq!(manifest_deps("crates/quadnav-core"), set(&[]));
    assert_eq!(manifest_deps("crates/quadnav-sim"), set(&["quadnav-core"]));
    assert_eq!(manifest_deps("crates/quadnav-plan"), set(&["quadnav-core"]));
    assert_eq!(
        manifest_deps("crates/quadnav-control"),
        set(&["quadnav-core"])
    );
    assert_eq!(
        manifest_deps("crates/quadnav-autonomy"),
        set(&[
            "quadnav-core",
            "quadnav-sim",
            "quadnav-plan",
            "quadnav-control"
        ])
    );
}

#[test]
fn serve_does_not_reach_into_the_command_line() {
    let g = graph(&root().join("crates/quadnav/src"), "crate::");
    let serve = g.get("serve").expect("serve module");
    assert!(!serve.contains("cli"), "serve imports {serve:?}");
}
