//! The paper's scenarios, sweeps and robot models, built into tiptoe, so that an installed `tiptoe` finds
//! them without the source tree.
//!
//! Every file under the tree's `scenarios/` (with `scenarios/tradeoff/`), `sweeps/` and `models/` (with
//! `models/urdf/`) is embedded when tiptoe is compiled (`build.rs`), under its path from the tree's root,
//! e.g. `models/flywheel.toml`. Whenever tiptoe reads a file (a scenario, the model a scenario names, a
//! sweep, a trade-off study, a URDF), it looks in this order:
//!
//! 1. the file on disk, at the path as given (relative to the working directory, or, for a file named
//!    inside another, such as a scenario's `model = "../models/flywheel.toml"`, relative to that file's
//!    folder): a file on disk always wins;
//! 2. only when there is none, the bundled file whose path the given one ends with, `..` taken
//!    lexically: `scenarios/fig05-tracking.toml`, `/any/where/models/flywheel.toml`, or
//!    `scenarios/../models/flywheel.toml` (a bundled scenario's model) all find a bundled file.
//!
//! So in an empty folder `tiptoe run scenarios/fig05-tracking.toml` runs the bundled scenario with its
//! bundled model, and a folder holding a `scenarios/` of its own runs that instead. `tiptoe reproduce`
//! reads `--scenarios DIR` when given, else `./scenarios` when it is a folder, else the bundled ones.

use std::io;
use std::path::{Component, Path, PathBuf};
use tiptoe_core::Model;

/// One file of the source tree, embedded.
#[derive(Debug, Clone, Copy)]
pub struct BundledFile {
    /// Its path from the tree's root, with `/` separators, e.g. `models/flywheel.toml`.
    pub path: &'static str,
    /// Its contents.
    pub text: &'static str,
}

/// Every bundled file, sorted by path.
pub static FILES: &[BundledFile] = include!(concat!(env!("OUT_DIR"), "/bundled.rs"));

/// The path's named components, `..` removing the one before it and `.`, the root and any prefix dropped
/// (a lexical form, for matching against bundled paths only).
fn lexical(path: &Path) -> Vec<String> {
    let mut parts: Vec<String> = Vec::new();
    for c in path.components() {
        match c {
            Component::Normal(s) => parts.push(s.to_string_lossy().into_owned()),
            Component::ParentDir => {
                parts.pop();
            }
            Component::CurDir | Component::RootDir | Component::Prefix(_) => {}
        }
    }
    parts
}

/// The bundled file a path stands for when nothing is on disk there: the one whose path the given path
/// ends with. `None` when a file exists on disk at `path` (it takes precedence) or none matches.
pub fn find(path: &Path) -> Option<&'static BundledFile> {
    if path.exists() {
        return None;
    }
    let parts = lexical(path);
    FILES.iter().find(|f| {
        let key: Vec<&str> = f.path.split('/').collect();
        parts.len() >= key.len()
            && parts[parts.len() - key.len()..]
                .iter()
                .zip(&key)
                .all(|(a, b)| a == b)
    })
}

/// Whether a file is on disk at `path` or bundled under it.
pub fn exists(path: &Path) -> bool {
    path.exists() || find(path).is_some()
}

/// Read a file as text: from disk, or, when nothing is on disk there, the bundled file it stands for
/// (see the module's lookup order). The error is the disk's.
pub fn read_to_string(path: &Path) -> io::Result<String> {
    match std::fs::read_to_string(path) {
        Err(e) if e.kind() == io::ErrorKind::NotFound => match find(path) {
            Some(f) => Ok(f.text.to_string()),
            None => Err(e),
        },
        other => other,
    }
}

/// The bundled files directly in a folder of the tree (`"scenarios"`, `"scenarios/tradeoff"`,
/// `"sweeps"`), as paths relative to the working directory (`scenarios/fig05-tracking.toml`), sorted.
pub fn files_in(folder: &str) -> Vec<PathBuf> {
    let folder = folder.trim_end_matches('/');
    FILES
        .iter()
        .filter(|f| {
            f.path
                .strip_prefix(folder)
                .and_then(|rest| rest.strip_prefix('/'))
                .is_some_and(|name| !name.contains('/'))
        })
        .map(|f| PathBuf::from(f.path))
        .collect()
}

/// A bare name for a bundled file: `flywheel` for `models/flywheel.toml` when `folder` is `"models"`.
/// An argument that is a file on disk, or has a folder or an extension, is returned as it is; so is a
/// name that is not bundled (its error then comes from reading it).
pub fn by_name(arg: &Path, folder: &str, extension: &str) -> PathBuf {
    let bare = arg.components().count() == 1 && arg.extension().is_none() && !arg.exists();
    if bare {
        let candidate = format!("{folder}/{}.{extension}", arg.display());
        if FILES.iter().any(|f| f.path == candidate) {
            return PathBuf::from(candidate);
        }
    }
    arg.to_path_buf()
}

/// The bundled paths in a folder, comma separated, for error messages.
pub fn list(folder: &str) -> String {
    files_in(folder)
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

/// Read a robot model file as [`Model::from_file`] does (`.json` as JSON, anything else as TOML), from
/// disk or, when nothing is on disk there, bundled.
pub fn load_model(path: &Path) -> tiptoe_core::Result<Model> {
    let text = read_to_string(path).map_err(|e| tiptoe_core::Error::Io {
        path: path.to_path_buf(),
        reason: if e.kind() == io::ErrorKind::NotFound {
            format!(
                "{e} (nor is it one of the models built into tiptoe: {})",
                list("models")
            )
        } else {
            e.to_string()
        },
    })?;
    let source = path.display().to_string();
    if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("json"))
    {
        Model::from_json_str(&text, &source)
    } else {
        Model::from_toml_str(&text, &source)
    }
}

/// A model file with `[[loop]]` joints (on disk, or bundled) read as a [`tiptoe_core::LoopModel`];
/// `None` for any other file, a tree's or one that cannot be read ([`load_model`] says why).
pub fn load_loop_model(path: &Path) -> Option<tiptoe_core::Result<tiptoe_core::LoopModel>> {
    let text = read_to_string(path).ok()?;
    let json = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("json"));
    if !tiptoe_core::LoopModel::text_has_loops(&text, json) {
        return None;
    }
    let source = path.display().to_string();
    Some(if json {
        tiptoe_core::LoopModel::from_json_str(&text, &source)
    } else {
        tiptoe_core::LoopModel::from_toml_str(&text, &source)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_files_are_bundled_with_their_text() {
        for (key, folder) in [
            ("scenarios/fig05-tracking.toml", "scenarios"),
            ("scenarios/tradeoff/fig12-speed.toml", "scenarios/tradeoff"),
            ("sweeps/fig10-rate-delay.toml", "sweeps"),
            ("models/flywheel.toml", "models"),
            ("models/urdf/acrobot.urdf", "models/urdf"),
        ] {
            let f = FILES
                .iter()
                .find(|f| f.path == key)
                .unwrap_or_else(|| panic!("{key} is not bundled"));
            let on_disk = std::fs::read_to_string(
                Path::new(env!("CARGO_MANIFEST_DIR"))
                    .join("../..")
                    .join(key),
            )
            .unwrap();
            assert_eq!(f.text, on_disk, "{key}");
            assert!(files_in(folder).contains(&PathBuf::from(key)), "{key}");
        }
        // a folder's listing does not reach into its subfolders
        assert!(!files_in("scenarios")
            .iter()
            .any(|p| p.starts_with("scenarios/tradeoff")));
        assert!(!files_in("models")
            .iter()
            .any(|p| p.starts_with("models/urdf")));
    }

    #[test]
    fn a_path_finds_the_bundled_file_it_ends_with_only_when_nothing_is_on_disk() {
        let missing = Path::new("/nonexistent/tiptoe/scenarios/../models/flywheel.toml");
        assert_eq!(find(missing).map(|f| f.path), Some("models/flywheel.toml"));
        let from_tradeoff =
            Path::new("no-such-dir/scenarios/tradeoff/../fig12-step-comparison.toml");
        assert_eq!(
            find(from_tradeoff).map(|f| f.path),
            Some("scenarios/fig12-step-comparison.toml")
        );
        // a file on disk takes precedence
        let real = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/flywheel.toml");
        assert!(find(&real).is_none());
        // a name alone, an unknown file or a bundled name in the wrong folder is not a match
        assert!(find(Path::new("flywheel.toml")).is_none());
        assert!(find(Path::new("/nonexistent/models/no-such-robot.toml")).is_none());
        assert!(find(Path::new("/nonexistent/sweeps/flywheel.toml")).is_none());
        let e = read_to_string(Path::new("/nonexistent/models/no-such-robot.toml")).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::NotFound);
    }

    #[test]
    fn a_bare_name_is_a_bundled_file_of_the_folder() {
        assert_eq!(
            by_name(Path::new("flywheel"), "models", "toml"),
            PathBuf::from("models/flywheel.toml")
        );
        for kept in ["no-such-robot", "flywheel.toml", "x/flywheel"] {
            assert_eq!(
                by_name(Path::new(kept), "models", "toml"),
                PathBuf::from(kept)
            );
        }
        let m = load_model(Path::new("/nonexistent/models/triple-pendulum.toml")).unwrap();
        assert_eq!(m.dof(), 3);
        let e = load_model(Path::new("/nonexistent/robot.toml")).unwrap_err();
        assert!(e.to_string().contains("models/flywheel.toml"), "{e}");
    }
}
