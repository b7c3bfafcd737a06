//! Whole-or-nothing output: atomic single files, a staging directory for a run's results, and a
//! small CSV writer.
//!
//! A run either leaves its complete results in the final directory or leaves nothing there at all:
//!
//! * [`write_atomic`] writes one file to a temporary name in the same directory, flushes it to disk
//!   and renames it into place, so a reader sees the old file or the new one, never half of one.
//! * [`OutputDir::create`] returns a [`Staging`] directory, hidden beside the final one
//!   (`.<name>.partial-<pid>-<n>`). A run writes its many files there; [`Staging::commit`] moves
//!   them into the final directory. A `Staging` dropped without a commit (a failed run, a panic
//!   that unwinds, an early `?`) deletes itself. A process killed outright cannot clean up; what
//!   it leaves is a hidden `.partial-` directory, never a half-written result.
//! * [`CsvWriter`] formats a header and rows of numbers (and 0/1 flags) with full precision.

use std::fmt::Write as _;
use std::fs::{self, File};
use std::io::{self, Write as _};
use std::path::{Component, Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Distinguishes temporary names made by this process.
static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// The directory holding `path`: its parent, or `.` for a bare file name.
fn parent_dir(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// The last component of `path` as text, or an `InvalidInput` error for paths such as `/` or `..`.
fn file_name(path: &Path) -> io::Result<String> {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .ok_or_else(|| {
            io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("{} does not name a file", path.display()),
            )
        })
}

/// A fresh hidden name beside `path`: `.<name>.tmp-<pid>-<n><suffix>`.
///
/// `suffix` lets a caller keep an extension that a writer inspects (the PNG encoder picks its
/// format from the file name).
pub(crate) fn temp_sibling(path: &Path, suffix: &str) -> io::Result<PathBuf> {
    let name = file_name(path)?;
    let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
    let tmp = format!(".{name}.tmp-{}-{n}{suffix}", std::process::id());
    Ok(parent_dir(path).join(tmp))
}

/// Flushes a directory's entries (new names, renames) to disk.
///
/// Not every platform lets a directory be opened and synced; there the rename is still atomic,
/// only its durability across a power cut is left to the operating system, so failures here are
/// ignored.
fn sync_dir(dir: &Path) {
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
}

/// Moves the finished temporary file `tmp` onto `dest`: flushes `tmp` to disk, renames it over
/// `dest` (replacing any old file atomically) and flushes the directory. On failure `tmp` is
/// removed.
pub(crate) fn persist(tmp: &Path, dest: &Path) -> io::Result<()> {
    let result = File::open(tmp)
        .and_then(|f| f.sync_all())
        .and_then(|()| fs::rename(tmp, dest));
    match result {
        Ok(()) => {
            sync_dir(parent_dir(dest));
            Ok(())
        }
        Err(e) => {
            let _ = fs::remove_file(tmp);
            Err(e)
        }
    }
}

/// Writes `bytes` to `path` whole or not at all.
///
/// The bytes go to a hidden temporary file in the same directory (so the rename never crosses
/// file systems), which is flushed to disk and then renamed over `path`. A reader sees either the
/// previous file or the complete new one. On any error the temporary file is removed and `path`
/// is left as it was. The directory must exist.
pub fn write_atomic(path: impl AsRef<Path>, bytes: &[u8]) -> io::Result<()> {
    let path = path.as_ref();
    let tmp = temp_sibling(path, "")?;
    let written = File::create_new(&tmp).and_then(|mut f| {
        f.write_all(bytes)?;
        f.sync_all()
    });
    if let Err(e) = written {
        let _ = fs::remove_file(&tmp);
        return Err(e);
    }
    persist(&tmp, path)
}

/// Entry point for whole-or-nothing result directories: `OutputDir::create(dir)` gives the
/// [`Staging`] directory in which a run writes its results before they appear in `dir`.
#[derive(Debug)]
pub enum OutputDir {}

impl OutputDir {
    /// Makes a hidden, empty staging directory beside `final_dir` (named
    /// `.<final_dir name>.partial-<pid>-<n>`), creating `final_dir`'s parent if needed.
    /// `final_dir` itself is not touched until [`Staging::commit`].
    pub fn create(final_dir: impl AsRef<Path>) -> io::Result<Staging> {
        let final_dir = final_dir.as_ref().to_path_buf();
        let name = file_name(&final_dir)?;
        let parent = parent_dir(&final_dir).to_path_buf();
        fs::create_dir_all(&parent)?;
        loop {
            let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
            let dir = parent.join(format!(".{name}.partial-{}-{n}", std::process::id()));
            match fs::create_dir(&dir) {
                Ok(()) => {
                    return Ok(Staging {
                        dir,
                        final_dir,
                        committed: false,
                    })
                }
                // Left by an earlier process with the same pid: pick the next name.
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists => continue,
                Err(e) => return Err(e),
            }
        }
    }
}

/// A hidden directory collecting one run's result files until they are committed.
///
/// Dropping it without [`commit`](Staging::commit) deletes it and everything in it.
#[derive(Debug)]
#[must_use = "a Staging directory is deleted when dropped; call commit() to keep its files"]
pub struct Staging {
    /// The hidden staging directory.
    dir: PathBuf,
    /// Where the files go on commit.
    final_dir: PathBuf,
    /// Set once the files have been moved, so that drop leaves the result alone.
    committed: bool,
}

impl Staging {
    /// The staging directory, into which a run writes its files.
    pub fn path(&self) -> &Path {
        &self.dir
    }

    /// The directory the files will be moved into by [`commit`](Staging::commit).
    pub fn final_dir(&self) -> &Path {
        &self.final_dir
    }

    /// The staging path of a file with relative name `name`, e.g. `staging.file("run.csv")`.
    ///
    /// Returns an `InvalidInput` error if `name` is absolute or climbs out with `..`.
    pub fn file(&self, name: impl AsRef<Path>) -> io::Result<PathBuf> {
        let name = name.as_ref();
        let inside = name.components().all(|c| matches!(c, Component::Normal(_)));
        if !inside || name.as_os_str().is_empty() {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!(
                    "{} is not a relative path inside the output directory",
                    name.display()
                ),
            ));
        }
        Ok(self.dir.join(name))
    }

    /// Writes `bytes` as the file `name` of the staging directory (creating subdirectories as
    /// needed) and returns its staging path.
    pub fn write(&self, name: impl AsRef<Path>, bytes: &[u8]) -> io::Result<PathBuf> {
        let path = self.file(name)?;
        fs::create_dir_all(parent_dir(&path))?;
        write_atomic(&path, bytes)?;
        Ok(path)
    }

    /// Moves every staged file into the final directory and returns that directory.
    ///
    /// If the final directory does not exist yet, the whole staging directory is renamed to it in
    /// one step. Otherwise each file is renamed into place (creating subdirectories as needed),
    /// atomically replacing an existing file of the same name; files already in the final
    /// directory that the run did not write are kept. On error the files not yet moved are
    /// deleted with the staging directory.
    pub fn commit(mut self) -> io::Result<PathBuf> {
        if !self.final_dir.exists() {
            match fs::rename(&self.dir, &self.final_dir) {
                Ok(()) => {
                    self.committed = true;
                    sync_dir(parent_dir(&self.final_dir));
                    return Ok(self.final_dir.clone());
                }
                // Someone created the final directory meanwhile: merge file by file instead.
                Err(_) if self.final_dir.is_dir() => {}
                Err(e) => return Err(e),
            }
        }
        move_tree(&self.dir, &self.final_dir)?;
        self.committed = true;
        let _ = fs::remove_dir_all(&self.dir);
        Ok(self.final_dir.clone())
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if !self.committed {
            let _ = fs::remove_dir_all(&self.dir);
        }
    }
}

/// Moves the files under `from` into `to`, recursively, each by an atomic rename.
fn move_tree(from: &Path, to: &Path) -> io::Result<()> {
    fs::create_dir_all(to)?;
    for entry in fs::read_dir(from)? {
        let entry = entry?;
        let src = entry.path();
        let dest = to.join(entry.file_name());
        if entry.file_type()?.is_dir() {
            move_tree(&src, &dest)?;
        } else {
            File::open(&src)?.sync_all()?;
            fs::rename(&src, &dest)?;
        }
    }
    sync_dir(to);
    Ok(())
}

/// One CSV field: a number, or a flag written as `0`/`1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Cell {
    /// A number, written in the shortest form that reads back to the same `f64`.
    Num(f64),
    /// A flag, written as `1` (true) or `0` (false).
    Flag(bool),
}

impl From<f64> for Cell {
    fn from(v: f64) -> Self {
        Cell::Num(v)
    }
}

impl From<bool> for Cell {
    fn from(b: bool) -> Self {
        Cell::Flag(b)
    }
}

/// Errors of [`CsvWriter`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum CsvError {
    /// A data row has a different number of fields than the header.
    #[error("CSV row {row} has {found} fields, the header has {expected}")]
    RowLength {
        /// The row's index, counting data rows from 0.
        row: usize,
        /// The number of header columns.
        expected: usize,
        /// The number of fields given.
        found: usize,
    },
}

/// Writes CSV text in memory: one header row, then rows of numbers and flags.
///
/// Numbers are written with Rust's shortest round-trip formatting (`{:?}` of `f64`: `0.1`,
/// `1.0`, `1e-7`, `NaN`, `inf`), so reading the file back gives exactly the computed values.
/// Header fields containing a comma, quote or line break are quoted. Lines end with `\n`.
///
/// ```
/// use tiptoe_sim::output::{Cell, CsvWriter};
/// let mut csv = CsvWriter::new(&["t", "q1", "saturated"]);
/// csv.row_cells(&[Cell::Num(0.0), Cell::Num(0.1), Cell::Flag(true)]).unwrap();
/// assert_eq!(csv.as_str(), "t,q1,saturated\n0.0,0.1,1\n");
/// ```
#[derive(Debug, Clone)]
pub struct CsvWriter {
    /// The text so far.
    out: String,
    /// Number of header columns.
    columns: usize,
    /// Number of data rows written.
    rows: usize,
}

impl CsvWriter {
    /// Starts a CSV text with the given header row.
    pub fn new<S: AsRef<str>>(header: &[S]) -> Self {
        let mut out = String::new();
        for (i, h) in header.iter().enumerate() {
            if i > 0 {
                out.push(',');
            }
            push_text_field(&mut out, h.as_ref());
        }
        out.push('\n');
        Self {
            out,
            columns: header.len(),
            rows: 0,
        }
    }

    /// Appends a row of numbers; it must have one value per header column.
    pub fn row(&mut self, values: &[f64]) -> Result<(), CsvError> {
        self.check_len(values.len())?;
        for (i, v) in values.iter().enumerate() {
            if i > 0 {
                self.out.push(',');
            }
            // Writing to a String cannot fail.
            let _ = write!(self.out, "{v:?}");
        }
        self.end_row();
        Ok(())
    }

    /// Appends a row of numbers and flags; it must have one cell per header column.
    pub fn row_cells(&mut self, cells: &[Cell]) -> Result<(), CsvError> {
        self.check_len(cells.len())?;
        for (i, c) in cells.iter().enumerate() {
            if i > 0 {
                self.out.push(',');
            }
            let _ = match c {
                Cell::Num(v) => write!(self.out, "{v:?}"),
                Cell::Flag(b) => write!(self.out, "{}", u8::from(*b)),
            };
        }
        self.end_row();
        Ok(())
    }

    /// Number of header columns.
    pub fn columns(&self) -> usize {
        self.columns
    }

    /// Number of data rows written so far.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// The CSV text so far.
    pub fn as_str(&self) -> &str {
        &self.out
    }

    /// The CSV text.
    pub fn into_string(self) -> String {
        self.out
    }

    /// The CSV text as bytes, ready for [`write_atomic`] or [`Staging::write`].
    pub fn into_bytes(self) -> Vec<u8> {
        self.out.into_bytes()
    }

    fn check_len(&self, found: usize) -> Result<(), CsvError> {
        if found == self.columns {
            Ok(())
        } else {
            Err(CsvError::RowLength {
                row: self.rows,
                expected: self.columns,
                found,
            })
        }
    }

    fn end_row(&mut self) {
        self.out.push('\n');
        self.rows += 1;
    }
}

/// Appends a text field, quoted (with quotes doubled) if it needs to be.
fn push_text_field(out: &mut String, s: &str) {
    if s.contains([',', '"', '\n', '\r']) {
        out.push('"');
        out.push_str(&s.replace('"', "\"\""));
        out.push('"');
    } else {
        out.push_str(s);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fresh empty directory under the system temp dir, removed by the caller.
    fn scratch(name: &str) -> PathBuf {
        let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
        let dir = std::env::temp_dir().join(format!(
            "tiptoe-output-test-{name}-{}-{n}",
            std::process::id()
        ));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn write_atomic_replaces_and_leaves_no_temp_files() {
        let dir = scratch("atomic");
        let path = dir.join("result.json");
        write_atomic(&path, b"first").unwrap();
        write_atomic(&path, b"second").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"second");
        assert_eq!(names(&dir), vec!["result.json".to_string()]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn write_atomic_failure_leaves_nothing() {
        let dir = scratch("atomic-fail");
        // The target is an existing directory: the rename fails, and the temp file must go.
        fs::create_dir(dir.join("taken")).unwrap();
        assert!(write_atomic(dir.join("taken"), b"x").is_err());
        assert_eq!(names(&dir), vec!["taken".to_string()]);
        // A missing directory is an error, not a panic.
        assert!(write_atomic(dir.join("missing/file"), b"x").is_err());
        assert!(write_atomic(Path::new("/"), b"x").is_err());
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn staging_is_removed_on_drop() {
        let dir = scratch("drop");
        let final_dir = dir.join("run");
        let staged_path;
        {
            let staging = OutputDir::create(&final_dir).unwrap();
            staged_path = staging.path().to_path_buf();
            assert!(staging
                .path()
                .file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with(".run.partial-"));
            staging.write("a.csv", b"1,2\n").unwrap();
            staging.write("sub/b.csv", b"3\n").unwrap();
            assert!(staged_path.join("sub/b.csv").exists());
        }
        assert!(!staged_path.exists());
        assert!(!final_dir.exists());
        assert!(names(&dir).is_empty());
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn commit_moves_files_into_a_new_directory() {
        let dir = scratch("commit-new");
        let final_dir = dir.join("results/fig05");
        let staging = OutputDir::create(&final_dir).unwrap();
        staging.write("a.csv", b"a").unwrap();
        staging.write("plots/b.svg", b"b").unwrap();
        let out = staging.commit().unwrap();
        assert_eq!(out, final_dir);
        assert_eq!(fs::read(final_dir.join("a.csv")).unwrap(), b"a");
        assert_eq!(fs::read(final_dir.join("plots/b.svg")).unwrap(), b"b");
        assert_eq!(names(&dir.join("results")), vec!["fig05".to_string()]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn commit_replaces_files_in_an_existing_directory() {
        let dir = scratch("commit-existing");
        let final_dir = dir.join("run");
        fs::create_dir_all(final_dir.join("plots")).unwrap();
        fs::write(final_dir.join("a.csv"), b"old").unwrap();
        fs::write(final_dir.join("keep.txt"), b"keep").unwrap();
        let staging = OutputDir::create(&final_dir).unwrap();
        staging.write("a.csv", b"new").unwrap();
        staging.write("plots/b.svg", b"b").unwrap();
        staging.commit().unwrap();
        assert_eq!(fs::read(final_dir.join("a.csv")).unwrap(), b"new");
        assert_eq!(fs::read(final_dir.join("keep.txt")).unwrap(), b"keep");
        assert_eq!(fs::read(final_dir.join("plots/b.svg")).unwrap(), b"b");
        assert_eq!(names(&dir), vec!["run".to_string()]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn staging_rejects_names_outside_it() {
        let dir = scratch("names");
        let staging = OutputDir::create(dir.join("run")).unwrap();
        assert!(staging.file("../escape").is_err());
        assert!(staging.file("/etc/passwd").is_err());
        assert!(staging.file("").is_err());
        assert!(staging.file("ok/fine.csv").is_ok());
        drop(staging);
        assert!(OutputDir::create("/").is_err());
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn csv_round_trips_full_precision() {
        let values = [0.1, 1.0 / 3.0, -0.0, 1e-300, 6.02214076e23, f64::MAX];
        let mut csv = CsvWriter::new(&["a", "b", "c", "d", "e", "f"]);
        csv.row(&values).unwrap();
        let text = csv.into_string();
        let line = text.lines().nth(1).unwrap();
        let back: Vec<f64> = line.split(',').map(|s| s.parse().unwrap()).collect();
        for (a, b) in values.iter().zip(&back) {
            assert_eq!(a.to_bits(), b.to_bits());
        }
    }

    #[test]
    fn csv_flags_quotes_and_row_length() {
        let mut csv = CsvWriter::new(&["t", "tau, saturated", "say \"hi\""]);
        csv.row_cells(&[1.5.into(), true.into(), false.into()])
            .unwrap();
        csv.row_cells(&[f64::NAN.into(), f64::INFINITY.into(), Cell::Flag(true)])
            .unwrap();
        assert_eq!(
            csv.row(&[1.0]),
            Err(CsvError::RowLength {
                row: 2,
                expected: 3,
                found: 1
            })
        );
        assert_eq!(csv.rows(), 2);
        assert_eq!(csv.columns(), 3);
        assert_eq!(
            csv.as_str(),
            "t,\"tau, saturated\",\"say \"\"hi\"\"\"\n1.5,1,0\nNaN,inf,1\n"
        );
    }
}
