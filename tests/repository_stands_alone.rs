//! A clone of stride must stand on its own: no tracked file outside `docs/` may name a path
//! into the developers' private shared folder (specifications, design notes and the thesis
//! citation live in `docs/`).

use std::path::{Path, PathBuf};
use std::process::Command;

/// The forbidden prefix, assembled so that this file does not contain it.
fn forbidden() -> String {
    ["sha", "red/"].concat()
}

/// Tracked files (by `git ls-files`), or, without git, every file below the root except
/// build output and hidden folders.
fn repository_files(root: &Path) -> Vec<PathBuf> {
    let listed = Command::new("git")
        .args(["ls-files", "-z"])
        .current_dir(root)
        .output()
        .ok()
        .filter(|o| o.status.success() && !o.stdout.is_empty());
    if let Some(out) = listed {
        return out
            .stdout
            .split(|&b| b == 0)
            .filter(|p| !p.is_empty())
            .map(|p| root.join(String::from_utf8_lossy(p).as_ref()))
            .collect();
    }
    let mut files = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        for entry in entries.flatten() {
            let path = entry.path();
            let name = entry.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') || name == "target" {
                continue;
            }
            if path.is_dir() {
                stack.push(path);
            } else {
                files.push(path);
            }
        }
    }
    files
}

/// `(file, line number, line)` of every mention of the forbidden prefix outside `docs/`.
fn mentions(root: &Path, files: &[PathBuf]) -> Vec<(String, usize, String)> {
    let needle = forbidden();
    let docs = root.join("docs");
    let mut found = Vec::new();
    for file in files {
        if file.starts_with(&docs) {
            continue;
        }
        let Ok(bytes) = std::fs::read(file) else {
            continue;
        };
        let text = String::from_utf8_lossy(&bytes);
        for (i, line) in text.lines().enumerate() {
            if line.contains(&needle) {
                let rel = file.strip_prefix(root).unwrap_or(file);
                found.push((rel.display().to_string(), i + 1, line.trim().to_string()));
            }
        }
    }
    found
}

#[test]
fn no_file_outside_docs_points_into_the_private_shared_folder() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let files = repository_files(root);
    assert!(
        files.len() > 100,
        "only {} files found: the scan cannot be trusted",
        files.len()
    );
    let found = mentions(root, &files);
    assert!(
        found.is_empty(),
        "files point into the developers' private folder (users do not have it; move what they \
         need into docs/):\n{}",
        found
            .iter()
            .map(|(f, n, l)| format!("  {f}:{n}: {l}"))
            .collect::<Vec<_>>()
            .join("\n")
    );
}

#[test]
fn the_documents_the_repository_points_to_exist() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for doc in [
        "docs/README.md",
        "docs/five_link_nlp.md",
        "docs/architecture.md",
    ] {
        let text = std::fs::read_to_string(root.join(doc)).unwrap_or_default();
        assert!(text.len() > 500, "{doc} is missing or nearly empty");
    }
    let index = std::fs::read_to_string(root.join("docs/README.md")).unwrap_or_default();
    assert!(
        index.contains("## The thesis") && index.contains("Bipedal Walking"),
        "docs/README.md lacks the thesis citation"
    );
}
