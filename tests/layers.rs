//! The module layers of docs/architecture.md: a module of `src/` may name (`crate::x`) only
//! modules of a lower layer, so that every arrow points down and there are no cycles. Modules
//! of one layer (physics and control, say) may not name each other either.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// Bottom first. `lib.rs` and `main.rs` sit above everything and are not checked.
const LAYERS: &[&[&str]] = &[
    &["time", "frames", "config"],
    &["model"],
    &["msg"],
    &["world"],
    &["physics", "control"],
    &["vehicle", "log", "plot"],
    &["autopilot", "ident"],
    &["sim"],
    &["link"],
    &["bench"],
];

fn layer_of(module: &str) -> Option<usize> {
    LAYERS.iter().position(|l| l.contains(&module))
}

/// The source without comments (a doc link to a higher module is not a dependency) and without
/// string literals.
fn code_only(src: &str) -> String {
    let mut out = String::with_capacity(src.len());
    let b = src.as_bytes();
    let mut i = 0;
    while i < b.len() {
        if b[i..].starts_with(b"//") {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
        } else if b[i..].starts_with(b"/*") {
            i += 2;
            while i < b.len() && !b[i..].starts_with(b"*/") {
                i += 1;
            }
            i += 2;
        } else if b[i] == b'"' {
            i += 1;
            while i < b.len() && b[i] != b'"' {
                i += if b[i] == b'\\' { 2 } else { 1 };
            }
            i += 1;
        } else {
            out.push(b[i] as char);
            i += 1;
        }
    }
    out
}

fn ident_at(s: &str) -> String {
    s.trim_start()
        .chars()
        .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
        .collect()
}

/// The top-level modules a source file names through `crate::x` or `crate::{x, y::z}`.
fn crate_modules(src: &str) -> BTreeSet<String> {
    let code = code_only(src);
    let mut found = BTreeSet::new();
    let mut rest = code.as_str();
    while let Some(k) = rest.find("crate::") {
        let preceded_by_ident = rest[..k]
            .chars()
            .next_back()
            .is_some_and(|c| c.is_ascii_alphanumeric() || c == '_' || c == ':');
        rest = &rest[k + "crate::".len()..];
        if preceded_by_ident {
            continue; // `tiltsim::...::crate::` cannot happen; `$crate::` is a macro's own crate
        }
        if let Some(group) = rest.trim_start().strip_prefix('{') {
            let mut depth = 0;
            let mut item_start = true;
            for (i, c) in group.char_indices() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => break,
                    '}' => depth -= 1,
                    ',' if depth == 0 => item_start = true,
                    _ if item_start && !c.is_whitespace() => {
                        found.insert(ident_at(&group[i..]));
                        item_start = false;
                    }
                    _ => {}
                }
            }
        } else {
            found.insert(ident_at(rest));
        }
    }
    found.remove("");
    found
}

/// (module, file) for every .rs file under `src/`: `src/x.rs` and `src/x/**` belong to `x`.
fn sources(src: &Path) -> Vec<(String, PathBuf)> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(dir).expect("src/ is readable").flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p);
            }
        }
    }
    let mut files = Vec::new();
    walk(src, &mut files);
    files.sort();
    files
        .into_iter()
        .filter_map(|p| {
            let rel = p.strip_prefix(src).ok()?;
            let first = rel.components().next()?.as_os_str().to_str()?;
            let module = first.strip_suffix(".rs").unwrap_or(first).to_string();
            (module != "lib" && module != "main").then_some((module, p))
        })
        .collect()
}

/// Every import that points up or sideways, and every module without a layer.
fn violations(files: &[(String, String, String)]) -> Vec<String> {
    let mut bad = Vec::new();
    for (module, file, text) in files {
        let Some(own) = layer_of(module) else {
            bad.push(format!("{file}: module `{module}` has no layer in LAYERS"));
            continue;
        };
        for used in crate_modules(text) {
            if used == *module {
                continue;
            }
            match layer_of(&used) {
                Some(l) if l < own => {}
                Some(l) => bad.push(format!(
                    "{file}: `{module}` (layer {own}) uses `crate::{used}` (layer {l}); \
                     only lower layers may be named"
                )),
                None => bad.push(format!(
                    "{file}: uses `crate::{used}`, which has no layer in LAYERS"
                )),
            }
        }
    }
    bad
}

#[test]
fn every_import_points_down() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let files: Vec<(String, String, String)> = sources(&src)
        .into_iter()
        .map(|(m, p)| {
            let text = std::fs::read_to_string(&p).expect("source is readable");
            (m, p.display().to_string(), text)
        })
        .collect();
    assert!(files.len() > 50, "found only {} files", files.len());
    let bad = violations(&files);
    assert!(bad.is_empty(), "upward imports:\n{}", bad.join("\n"));
}

#[test]
fn the_check_catches_an_upward_or_sideways_import() {
    let file = |m: &str, text: &str| (m.to_string(), format!("src/{m}.rs"), text.to_string());
    let ok = [
        file(
            "control",
            "use crate::model::Vec3;\nuse crate::msg::{Reference, StateEstimate};",
        ),
        file(
            "log",
            "// see [`crate::sim::Runner`]\nlet s = \"crate::sim\";",
        ),
    ];
    assert_eq!(violations(&ok), Vec::<String>::new());
    for bad in [
        file("log", "use crate::sim::Telemetry;"),
        file("plot", "use crate::{config::Setup, sim::scenario::Sample};"),
        file("control", "let p = crate::physics::Plant::new();"),
        file("link", "use crate::{\n    bench::run,\n};"),
        file("msg", "use crate::newthing::X;"),
        file("newthing", "use crate::model::Vec3;"),
    ] {
        assert_eq!(violations(std::slice::from_ref(&bad)).len(), 1, "{bad:?}");
    }
}
