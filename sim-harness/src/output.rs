//! Output files that no reader ever sees half-written: every file is written to a temporary
//! file in the same folder, flushed to disk, then renamed over its name (and the folder is
//! flushed), so a crash or a kill leaves either the old file or the new one. A lock held
//! during each write lets a signal handler wait for the write in progress before exiting.

use std::fs::{self, File};
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// A file or folder that could not be written: which, what failed, and the system's error.
#[derive(Debug, thiserror::Error)]
#[error("{}: cannot {op}: {source}", path.display())]
pub struct OutputError {
    /// The file or folder.
    pub path: PathBuf,
    /// What failed.
    pub op: Op,
    /// The system's error.
    pub source: std::io::Error,
}

/// The step of an output that failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Op {
    /// Writing the temporary file.
    Write,
    /// Renaming it into place.
    Rename,
    /// Creating the output folder.
    CreateDir,
    /// Writing a probe file into the output folder (it is not writable).
    Probe,
    /// Removing a file.
    Remove,
}

impl std::fmt::Display for Op {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Write => "write",
            Self::Rename => "rename into place",
            Self::CreateDir => "create the output folder",
            Self::Probe => "write into the output folder",
            Self::Remove => "remove",
        })
    }
}

/// A file this program wrote that cannot be read back.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ReadError {
    /// The file cannot be read.
    #[error("{}: cannot read: {reason}", file.display())]
    Io {
        /// The file.
        file: PathBuf,
        /// The system's reason.
        reason: String,
    },
    /// It is not such a file.
    #[error("{}: not a {what}: {reason}", file.display())]
    Format {
        /// The file.
        file: PathBuf,
        /// What it should be (`results.json`, ...).
        what: &'static str,
        /// The parser's reason (line and column).
        reason: String,
    },
    /// Its content no longer matches its checksum.
    #[error("{}: its content does not match its checksum (edited after it was written?)", file.display())]
    Edited {
        /// The file.
        file: PathBuf,
    },
}

/// Reads the JSON file `path`, a `what`.
///
/// # Errors
/// [`ReadError::Io`] or [`ReadError::Format`], naming the file.
pub fn read_json<T: serde::de::DeserializeOwned>(path: &Path, what: &'static str) -> Result<T, ReadError> {
    let text = fs::read_to_string(path).map_err(|e| ReadError::Io {
        file: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    serde_json::from_str(&text).map_err(|e| ReadError::Format {
        file: path.to_path_buf(),
        what,
        reason: e.to_string(),
    })
}

/// `value` as pretty JSON, for the file `path`.
///
/// # Errors
/// [`OutputError`] with [`Op::Write`] (never for data this program made).
pub fn to_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<String, OutputError> {
    serde_json::to_string_pretty(value).map_err(|e| OutputError {
        path: path.to_path_buf(),
        op: Op::Write,
        source: e.into(),
    })
}

/// Removes `path`; a file that is not there is not an error.
///
/// # Errors
/// [`OutputError`] with [`Op::Remove`].
pub fn remove_file(path: &Path) -> Result<(), OutputError> {
    match fs::remove_file(path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(OutputError {
            path: path.to_path_buf(),
            op: Op::Remove,
            source: e,
        }),
        _ => Ok(()),
    }
}

/// Held while a file is being written and renamed (see [`hold_writes`]).
static WRITING: Mutex<()> = Mutex::new(());

/// Waits for the write in progress, if any, and keeps further writes from starting while the
/// guard lives (for an orderly exit on a signal).
pub fn hold_writes() -> std::sync::MutexGuard<'static, ()> {
    WRITING.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// Test hook: `CAUSAL_PROBE_WRITE_DELAY_MS` widens the window between writing a temporary file
/// and renaming it, so the kill tests can land in the middle of a write.
fn write_delay() {
    if let Some(ms) = std::env::var("CAUSAL_PROBE_WRITE_DELAY_MS").ok().and_then(|v| v.parse().ok()) {
        std::thread::sleep(std::time::Duration::from_millis(ms));
    }
}

/// The temporary name of `path` while it is written (hidden, same folder, same extension, so
/// writers that pick a format by extension still do).
fn temp_path(path: &Path) -> PathBuf {
    let stem = path.file_stem().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let ext = path.extension().map(|e| format!(".{}", e.to_string_lossy())).unwrap_or_default();
    path.with_file_name(format!(".{stem}.tmp-{}{ext}", std::process::id()))
}

/// Writes `bytes` to `path` atomically (temp file, fsync, rename, fsync of the folder).
///
/// # Errors
/// [`OutputError`]: the file and what failed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    write_with(path, |tmp| {
        let mut f = File::create(tmp)?;
        f.write_all(bytes)?;
        f.sync_all()
    })
}

/// Runs `make` to produce the file at a temporary path, then moves it into place atomically
/// (for writers that want a path, such as the plotting library).
///
/// # Errors
/// [`OutputError`]: the file and what failed.
pub fn write_with(path: &Path, make: impl FnOnce(&Path) -> std::io::Result<()>) -> Result<(), OutputError> {
    let err = |op, source| OutputError {
        path: path.to_path_buf(),
        op,
        source,
    };
    let tmp = temp_path(path);
    let _guard = hold_writes();
    let made = make(&tmp).and_then(|()| File::open(&tmp)?.sync_all());
    write_delay();
    if let Err(e) = made {
        let _ = fs::remove_file(&tmp);
        return Err(err(Op::Write, e));
    }
    fs::rename(&tmp, path).map_err(|e| {
        let _ = fs::remove_file(&tmp);
        err(Op::Rename, e)
    })?;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        // Flush the rename itself; a folder that cannot be opened for this is not an error.
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
    }
    Ok(())
}

/// Creates `dir` (and its parents) and checks that a file can be written there, before any
/// computing starts.
///
/// # Errors
/// [`OutputError`]: the folder and why it cannot be used.
pub fn prepare_dir(dir: &Path) -> Result<(), OutputError> {
    let err = |path: &Path, op, source| OutputError {
        path: path.to_path_buf(),
        op,
        source,
    };
    fs::create_dir_all(dir).map_err(|e| err(dir, Op::CreateDir, e))?;
    remove_stale_temporaries(dir);
    let probe = dir.join(format!(".write-test-{}", std::process::id()));
    write_atomic(&probe, b"ok").map_err(|e| err(dir, Op::Probe, e.source))?;
    fs::remove_file(&probe).map_err(|e| err(&probe, Op::Remove, e))
}

/// Removes temporary files a killed process left in `dir` (hidden `.NAME.tmp-PID.EXT` files of
/// other processes that no longer run).
fn remove_stale_temporaries(dir: &Path) {
    let Ok(entries) = fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let pid = name
            .strip_prefix('.')
            .and_then(|n| n.split(".tmp-").nth(1))
            .and_then(|rest| rest.split('.').next())
            .and_then(|p| p.parse::<u32>().ok());
        if let Some(pid) = pid
            && pid != std::process::id()
            && !Path::new(&format!("/proc/{pid}")).exists()
        {
            let _ = fs::remove_file(e.path());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_replace_whole_files_and_leave_no_temporary() {
        let dir = std::env::temp_dir().join(format!("cp-out-{}", std::process::id()));
        prepare_dir(&dir).unwrap();
        let p = dir.join("a.json");
        write_atomic(&p, b"first").unwrap();
        write_atomic(&p, b"second").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"second");
        let names: Vec<String> = fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["a.json"], "no temporary file is left");
        let failed = write_with(&p, |_| Err(std::io::Error::other("disk full")));
        let e = failed.unwrap_err();
        assert_eq!((e.path.as_path(), e.op), (p.as_path(), Op::Write));
        assert_eq!(fs::read(&p).unwrap(), b"second", "a failed write leaves the old file");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn an_unwritable_folder_is_refused_before_any_work() {
        let file = std::env::temp_dir().join(format!("cp-out-file-{}", std::process::id()));
        fs::write(&file, b"x").unwrap();
        let e = prepare_dir(&file.join("sub")).unwrap_err();
        assert_eq!((e.path, e.op), (file.join("sub"), Op::CreateDir), "matched by kind");
        fs::remove_file(&file).unwrap();
    }
}
