//! Files a command writes. Each file is written whole to a temporary name beside its target
//! and renamed into place, so a failure never leaves half a file behind.

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::Error;

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |e| Error::Io { path: path.display().to_string(), why: e.to_string() }
}

/// A temporary name in the same directory that keeps the extension (the PNG encoder picks
/// the format from it).
fn temp_path(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".partial-{}-{name}", std::process::id()))
}

pub fn create_dir(dir: &Path) -> Result<(), Error> {
    std::fs::create_dir_all(dir).map_err(io_err(dir))
}

/// Writes through `write` into a temporary file, then renames it onto `path`.
pub fn write_with(path: &Path, write: impl FnOnce(&Path) -> Result<(), Error>) -> Result<(), Error> {
    let tmp = temp_path(path);
    match write(&tmp) {
        Ok(()) => std::fs::rename(&tmp, path).map_err(io_err(path)),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(e)
        }
    }
}

pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    write_with(path, |tmp| std::fs::write(tmp, bytes).map_err(io_err(path)))
}

pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), Error> {
    let mut text = serde_json::to_string_pretty(value)
        .map_err(|e| Error::Io { path: path.display().to_string(), why: e.to_string() })?;
    text.push('\n');
    write_bytes(path, text.as_bytes())
}

/// CSV with a header from the row type's field names; floats are written in the shortest
/// form that reads back to the same bits, so files can be compared exactly.
pub fn write_csv<T: Serialize>(path: &Path, rows: &[T]) -> Result<(), Error> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r).map_err(|e| Error::Io { path: path.display().to_string(), why: e.to_string() })?;
    }
    let bytes = w.into_inner().map_err(|e| Error::Io { path: path.display().to_string(), why: e.to_string() })?;
    write_bytes(path, &bytes)
}
