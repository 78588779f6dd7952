//! The tree shows the layers (docs/architecture.md): `src/` holds only lib.rs, main.rs,
//! error.rs and build.rs beside the layer folders; every `crate::` path in the library names a
//! folder of its own layer or one below (never a root re-export, which would hide the layer);
//! and no modules import each other in a circle, inside a folder or across. The README stays a
//! user's page of at most 200 lines.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The library's layer folders, lowest first; a module may import its own folder and those
/// before it (and `crate::error`, beneath them all).
const LAYERS: [&str; 9] = ["util", "engine", "kernels", "cpu", "image", "net", "io", "quality", "train"];

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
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

/// The module path of a file under src/: `net/model.rs` -> [net, model], `net/mod.rs` -> [net].
fn module_of(file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src()).unwrap();
    let mut parts: Vec<String> = rel.iter().map(|c| c.to_string_lossy().trim_end_matches(".rs").to_string()).collect();
    if parts.last().is_some_and(|p| p == "mod") {
        parts.pop();
    }
    parts
}

/// Code without comments (line comments and doc comments: intra-doc links are not imports).
fn code(text: &str) -> String {
    text.lines().map(|l| l.find("//").map_or(l, |i| &l[..i])).collect::<Vec<_>>().join("\n")
}

/// The `crate::a::b::...` and `super::...` paths of `text`, as module paths (segments that are
/// modules only: the longest prefix that names a file of `modules`).
fn imports(module: &[String], text: &str, modules: &BTreeSet<Vec<String>>) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let t = code(text);
    let b = t.as_bytes();
    let is_ident = |c: u8| c.is_ascii_alphanumeric() || c == b'_';
    let mut i = 0;
    while i < b.len() {
        let rest = &t[i..];
        let start = i == 0 || !is_ident(b[i - 1]) && b[i - 1] != b':';
        let (base, skip): (Vec<String>, usize) = if start && rest.starts_with("crate::") {
            (Vec::new(), 7)
        } else if start && rest.starts_with("super::") {
            // `super` of a file module is its folder's module.
            let mut m = module.to_vec();
            m.pop();
            let mut k = 7;
            while t[i + k..].starts_with("super::") {
                m.pop();
                k += 7;
            }
            (m, k)
        } else {
            i += 1;
            continue;
        };
        let mut path = base;
        let mut j = i + skip;
        loop {
            let s = j;
            while j < b.len() && is_ident(b[j]) {
                j += 1;
            }
            if s == j {
                break;
            }
            path.push(t[s..j].to_string());
            if t[j..].starts_with("::") {
                j += 2;
            } else {
                break;
            }
        }
        while !path.is_empty() && !modules.contains(&path) {
            path.pop();
        }
        if !path.is_empty() {
            out.push(path);
        }
        i = j.max(i + 1);
    }
    out
}

#[test]
fn src_root_holds_only_the_crate_files_and_the_layer_folders() {
    let mut extra = Vec::new();
    for e in std::fs::read_dir(src()).unwrap().flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        let ok = if e.path().is_dir() {
            LAYERS.contains(&name.as_str()) || name == "cli"
        } else {
            ["lib.rs", "main.rs", "error.rs", "build.rs"].contains(&name.as_str())
        };
        if !ok {
            extra.push(name);
        }
    }
    assert!(extra.is_empty(), "src/ holds {extra:?}: a module belongs in the folder of its layer (docs/architecture.md)");
}

#[test]
fn imports_run_down_the_layers_and_never_in_a_circle() {
    let mut files = Vec::new();
    rust_files(&src(), &mut files);
    files.retain(|f| {
        let m = module_of(f);
        m.first().is_some_and(|top| LAYERS.contains(&top.as_str()) || top == "cli")
    });
    let modules: BTreeSet<Vec<String>> = files.iter().map(|f| module_of(f)).collect();
    let rank = |top: &str| LAYERS.iter().position(|l| *l == top);
    let mut edges: BTreeMap<Vec<String>, BTreeSet<Vec<String>>> = BTreeMap::new();
    let mut wrong = Vec::new();
    for f in &files {
        let m = module_of(f);
        let text = std::fs::read_to_string(f).unwrap();
        let own = rank(&m[0]);
        // Root re-exports (crate::model and the like) would let a module skip the rule.
        for line in code(&text).lines() {
            for (i, _) in line.match_indices("crate::") {
                let before = line[..i].chars().last();
                if before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':' || c == '$') {
                    continue;
                }
                let name: String = line[i + 7..].chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
                if m[0] != "cli" && name != "error" && rank(&name).is_none() {
                    wrong.push(format!("{}: `crate::{name}` is not a layer folder", f.display()));
                }
            }
        }
        for target in imports(&m, &text, &modules) {
            if target[0] == "cli" && m[0] != "cli" {
                wrong.push(format!("{}: the library imports the CLI ({})", f.display(), target.join("::")));
            }
            if let (Some(a), Some(b)) = (own, rank(&target[0])) {
                if b > a {
                    wrong.push(format!("{}: {} imports {} from a higher layer", f.display(), m.join("::"), target.join("::")));
                }
            }
            // A module using its ancestors' items (a child using `super::`) is not a circle.
            if target != m && !m.starts_with(&target) {
                edges.entry(m.clone()).or_default().insert(target);
            }
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
    // Depth-first search for a circle.
    fn visit(
        n: &Vec<String>,
        edges: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>,
        state: &mut BTreeMap<Vec<String>, u8>,
        stack: &mut Vec<Vec<String>>,
    ) -> Option<Vec<Vec<String>>> {
        match state.get(n) {
            Some(2) => return None,
            Some(1) => {
                let at = stack.iter().position(|s| s == n).unwrap_or(0);
                return Some(stack[at..].to_vec());
            }
            _ => {}
        }
        state.insert(n.clone(), 1);
        stack.push(n.clone());
        for t in edges.get(n).into_iter().flatten() {
            if let Some(c) = visit(t, edges, state, stack) {
                return Some(c);
            }
        }
        stack.pop();
        state.insert(n.clone(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for n in edges.keys() {
        if let Some(c) = visit(n, &edges, &mut state, &mut Vec::new()) {
            let names: Vec<String> = c.iter().map(|m| m.join("::")).collect();
            panic!("modules import each other in a circle: {}", names.join(" -> "));
        }
    }
    assert!(modules.len() > 40, "only {} modules found under src/", modules.len());
}

/// The README is for users (what, the two commands, usage, current results): at most 200 lines;
/// reference material goes into docs/.
#[test]
fn readme_stays_within_200_lines() {
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap();
    let n = text.lines().count();
    assert!(n <= 200, "README.md has {n} lines (at most 200): move reference material into docs/");
}

/// weights/README.md is the shipped models' card (what each is, its figures, which runs when):
/// at most 150 lines; how they were made, run by run, lives in docs/training.md.
#[test]
fn model_card_stays_within_150_lines() {
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("weights/README.md")).unwrap();
    let n = text.lines().count();
    assert!(n <= 150, "weights/README.md has {n} lines (at most 150): move the history into docs/training.md");
}
