//! Builds the table of bundled files (`src/bundled.rs`): every scenario, sweep and robot model of the
//! source tree (`scenarios/`, `sweeps/`, `models/`, with their subfolders), embedded by `include_str!`, so
//! that an installed `tiptoe` finds them without the tree. Outside the tree (a packaged crate) the
//! table is empty.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The folders of the tree that are bundled, relative to the workspace root.
const FOLDERS: &[&str] = &["scenarios", "sweeps", "models"];
/// The kinds of file bundled: scenarios, sweeps and models (TOML or JSON), URDF robots.
const EXTENSIONS: &[&str] = &["toml", "json", "urdf"];

fn collect(dir: &Path, rel: &str, out: &mut Vec<(String, PathBuf)>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let path = e.path();
        let Some(name) = path.file_name().and_then(|n| n.to_str()).map(String::from) else {
            continue;
        };
        if name.starts_with('.') {
            continue;
        }
        let key = format!("{rel}/{name}");
        if path.is_dir() {
            collect(&path, &key, out);
        } else if path
            .extension()
            .and_then(|x| x.to_str())
            .is_some_and(|x| EXTENSIONS.contains(&x))
        {
            out.push((key, path));
        }
    }
}

fn main() {
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("set by cargo"));
    let root = manifest.join("../..");
    let mut files = Vec::new();
    for f in FOLDERS {
        let dir = root.join(f);
        // a folder is scanned whole for changes, so an added or removed file rebuilds the table
        println!("cargo:rerun-if-changed={}", dir.display());
        collect(&dir, f, &mut files);
    }
    files.sort();
    let mut table = String::from("&[\n");
    for (key, path) in &files {
        let path = path.canonicalize().expect("a file just listed");
        writeln!(
            table,
            "    BundledFile {{ path: {key:?}, text: include_str!({:?}) }},",
            path.display().to_string()
        )
        .expect("writing to a String");
    }
    table.push_str("]\n");
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("set by cargo")).join("bundled.rs");
    std::fs::write(&out, table).expect("writing the bundled-file table");
    println!("cargo:rerun-if-changed=build.rs");
}
