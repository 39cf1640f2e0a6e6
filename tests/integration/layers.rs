//! The layering of ARCHITECTURE.md, checked on the source: each top-level
//! module of the library imports (`crate::<module>`) only modules of its own
//! layer or below, the modules of one layer form no import cycle, the report
//! and analysis layers do not import each other, and nothing below `run`
//! touches the file system except `ingest`. Test code (`#[cfg(test)]` onward)
//! is not checked.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use crate::common::root;

/// Layer of each top-level module, bottom = 0.
const LAYERS: [(&str, u8); 16] = [
    ("signal", 0),
    ("model", 0),
    ("units", 0),
    ("config", 0),
    ("format", 0),
    ("stats", 1),
    ("emg", 1),
    ("kinematics", 1),
    ("dynamics", 1),
    ("ingest", 1),
    ("pipeline", 2),
    ("outcome", 3),
    ("analysis", 4),
    ("report", 4),
    ("synth", 4),
    ("run", 5),
];

/// Modules of the same layer that must not import each other.
const APART: [(&str, &str); 3] = [
    ("report", "analysis"),
    ("analysis", "report"),
    ("synth", "report"),
];

fn layer(m: &str) -> Option<u8> {
    LAYERS.iter().find(|(n, _)| *n == m).map(|(_, l)| *l)
}

/// The non-test code of a source file, comments (and so doc links) left out.
fn code(text: &str) -> String {
    let body = text.find("#[cfg(test)]").map_or(text, |i| &text[..i]);
    body.lines()
        .filter(|l| !l.trim_start().starts_with("//"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// Top-level modules named after `crate::` (plain paths and `crate::{a, b::c}`).
fn imports(text: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let ident = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect()
    };
    for (i, _) in text.match_indices("crate::") {
        let rest = &text[i + 7..];
        if let Some(group) = rest.strip_prefix('{') {
            let mut depth = 1;
            let mut item = String::new();
            for c in group.chars() {
                match c {
                    '{' => depth += 1,
                    '}' => depth -= 1,
                    _ => {}
                }
                if depth == 0 || (depth == 1 && c == ',') {
                    out.insert(ident(item.trim()));
                    item.clear();
                    if depth == 0 {
                        break;
                    }
                } else if depth == 1 {
                    item.push(c);
                }
            }
        } else {
            out.insert(ident(rest));
        }
    }
    out.retain(|m| !m.is_empty());
    out
}

fn sources(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// module -> (modules it imports, does it touch the file system)
fn graph() -> BTreeMap<String, (BTreeSet<String>, Vec<String>)> {
    let src = root().join("src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    let mut g: BTreeMap<String, (BTreeSet<String>, Vec<String>)> = BTreeMap::new();
    for f in files {
        let rel = f.strip_prefix(&src).unwrap();
        let top = rel
            .components()
            .next()
            .unwrap()
            .as_os_str()
            .to_string_lossy();
        let module = top.trim_end_matches(".rs").to_string();
        if ["lib", "main", "progress"].contains(&module.as_str()) {
            continue; // the crate root and the binary
        }
        let text = std::fs::read_to_string(&f).unwrap();
        let body = &code(&text);
        let entry = g.entry(module.clone()).or_default();
        entry
            .0
            .extend(imports(body).into_iter().filter(|m| *m != module));
        for needle in ["std::fs", "File::open", "read_dir("] {
            if body.contains(needle) {
                entry.1.push(format!("{} uses {needle}", rel.display()));
            }
        }
    }
    g
}

#[test]
fn the_import_parser_reads_grouped_paths() {
    let got =
        imports("use crate::{dynamics, emg::{self, X}, ingest};\nlet x = crate::units::parse(1);");
    let want: BTreeSet<String> = ["dynamics", "emg", "ingest", "units"]
        .map(String::from)
        .into();
    assert_eq!(got, want);
}

#[test]
fn modules_import_only_their_layer_and_below() {
    let g = graph();
    let mut wrong = Vec::new();
    for (m, (deps, _)) in &g {
        let Some(lm) = layer(m) else {
            wrong.push(format!("`{m}` has no layer in ARCHITECTURE.md / this test"));
            continue;
        };
        for d in deps {
            match layer(d) {
                Some(ld) if ld > lm => {
                    wrong.push(format!("{m} (layer {lm}) imports {d} (layer {ld})"))
                }
                None => wrong.push(format!("{m} imports unknown module {d}")),
                _ => {}
            }
            if APART.contains(&(m.as_str(), d.as_str())) {
                wrong.push(format!("{m} imports {d}"));
            }
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
    // the graph in words, for the architecture notes
    for (m, (deps, _)) in &g {
        println!(
            "{m} -> {}",
            deps.iter().cloned().collect::<Vec<_>>().join(", ")
        );
    }
}

#[test]
fn no_import_cycles() {
    let g = graph();
    fn visit<'a>(
        m: &'a str,
        g: &'a BTreeMap<String, (BTreeSet<String>, Vec<String>)>,
        stack: &mut Vec<&'a str>,
        done: &mut BTreeSet<&'a str>,
    ) -> Option<String> {
        if let Some(i) = stack.iter().position(|s| *s == m) {
            return Some(format!("{} -> {m}", stack[i..].join(" -> ")));
        }
        if done.contains(m) {
            return None;
        }
        stack.push(m);
        for d in g.get(m).map(|(d, _)| d.iter()).into_iter().flatten() {
            if let Some(c) = visit(d, g, stack, done) {
                return Some(c);
            }
        }
        stack.pop();
        done.insert(m);
        None
    }
    let mut done = BTreeSet::new();
    for m in g.keys() {
        let cycle = visit(m, &g, &mut Vec::new(), &mut done);
        assert!(cycle.is_none(), "import cycle: {}", cycle.unwrap());
    }
}

#[test]
fn only_ingest_and_run_touch_the_file_system() {
    let g = graph();
    let touching: Vec<&String> = g
        .iter()
        .filter(|(m, _)| !["ingest", "run"].contains(&m.as_str()))
        .flat_map(|(_, (_, fs))| fs)
        .collect();
    assert!(touching.is_empty(), "{touching:?}");
}
