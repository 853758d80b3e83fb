//! The library's layering (stated in `src/lib.rs`): a top-level module may use only modules on
//! lower floors, never one on its own floor or above. Read from the source text: every
//! `crate::<module>` path outside comments and outside the `#[cfg(test)]` modules at the end of
//! a file (tests may load a problem file to get a walker, whatever their floor).

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// The floors, bottom first. `src/lib.rs` states the same order.
const FLOORS: &[&[&str]] = &[
    &["check", "gait", "mechanics"],
    &["models"],
    &["hybrid", "planning"],
    &["studies"],
    &["problem"],
    &["solver_suite", "walker"],
    &["report"],
    &["error"],
];

fn floor(module: &str) -> Option<usize> {
    FLOORS.iter().position(|f| f.contains(&module))
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The top-level module a library file belongs to (`src/studies/sweep/grid.rs` → `studies`).
fn module_of(path: &Path) -> String {
    let rel = path.strip_prefix("src").unwrap();
    let first = rel
        .components()
        .next()
        .unwrap()
        .as_os_str()
        .to_string_lossy();
    first.trim_end_matches(".rs").to_string()
}

/// `(line number, used module)` for every `crate::<module>` path in the library code of `text`.
fn uses(text: &str) -> Vec<(usize, String)> {
    let mut found = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim_start().starts_with("#[cfg(test)]") {
            break;
        }
        let code = line.split("//").next().unwrap();
        let mut rest = code;
        while let Some(k) = rest.find("crate::") {
            let tail = &rest[k + "crate::".len()..];
            let name: String = tail
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            let preceded_by_ident = rest[..k]
                .chars()
                .last()
                .is_some_and(|c| c.is_alphanumeric() || c == '_');
            if !preceded_by_ident {
                // `crate::{a, b}` is reported as `{`, on no floor: write one path per module.
                let name = if name.is_empty() {
                    tail.chars().take(1).collect()
                } else {
                    name
                };
                found.push((i + 1, name));
            }
            rest = tail;
        }
    }
    found
}

/// The violations of the floors in the library's source tree.
fn violations() -> Vec<String> {
    let mut files = Vec::new();
    rust_files(Path::new("src"), &mut files);
    files.sort();
    let mut bad = Vec::new();
    for path in files {
        let module = module_of(&path);
        if module == "main" || module == "commands" || module == "lib" {
            continue; // the binary sits on top; lib.rs only declares
        }
        let Some(own) = floor(&module) else {
            bad.push(format!(
                "{}: module `{module}` is on no floor",
                path.display()
            ));
            continue;
        };
        let text = std::fs::read_to_string(&path).unwrap();
        for (line, used) in uses(&text) {
            if used == module {
                continue;
            }
            match floor(&used) {
                Some(f) if f < own => {}
                Some(_) => bad.push(format!(
                    "{}:{line}: `{module}` (floor {own}) uses `{used}` (floor {})",
                    path.display(),
                    floor(&used).unwrap()
                )),
                None => bad.push(format!(
                    "{}:{line}: uses `crate::{used}`, which is on no floor",
                    path.display()
                )),
            }
        }
    }
    bad
}

#[test]
fn every_module_uses_only_lower_floors() {
    let bad = violations();
    assert!(bad.is_empty(), "layering violations:\n{}", bad.join("\n"));
}

#[test]
fn every_top_level_module_has_a_floor_and_lib_rs_states_them() {
    let lib = std::fs::read_to_string("src/lib.rs").unwrap();
    let declared: BTreeSet<&str> = lib
        .lines()
        .filter_map(|l| l.strip_prefix("pub mod "))
        .map(|l| l.trim_end_matches(';'))
        .collect();
    let placed: BTreeSet<&str> = FLOORS.iter().flat_map(|f| f.iter().copied()).collect();
    assert_eq!(
        declared, placed,
        "src/lib.rs's modules and the floors differ"
    );
    for (i, modules) in FLOORS.iter().enumerate() {
        let line = format!(
            "//! {}. {}",
            i + 1,
            modules
                .iter()
                .map(|m| format!("[`{m}`]"))
                .collect::<Vec<_>>()
                .join(", ")
        );
        assert!(
            lib.lines().any(|l| l.starts_with(&line)),
            "src/lib.rs does not state floor {}: expected a line starting `{line}`",
            i + 1
        );
    }
}

#[test]
fn the_reader_finds_uses_and_skips_comments_and_tests() {
    let text = "use crate::models::kneed;\n// crate::report\nlet x = crate::hybrid::f(); // crate::walker\nstride_crate::x;\n#[cfg(test)]\nuse crate::problem;\n";
    assert_eq!(
        uses(text),
        vec![(1, "models".to_string()), (3, "hybrid".to_string())]
    );
}
