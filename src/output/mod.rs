//! Outputs: JSON records and plots. Writers read run and plan records only; they never
//! reach back into the algorithms. Every file is written to a temporary name in the same
//! directory and renamed, so a reader never sees a half-written file.

pub mod charts;
pub mod compare;
pub mod html;
pub mod plot;

use crate::{Error, Result};
use serde::Serialize;
use std::io::Write;
use std::path::Path;

/// Writes `bytes` to `path` atomically (temporary file in the same directory, then rename).
///
/// # Errors
/// [`Error::Io`] naming the path.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let io = |source| Error::Io {
        path: path.to_path_buf(),
        source,
    };
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(io)?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    let mut f = std::fs::File::create(&tmp).map_err(|source| Error::Io {
        path: tmp.clone(),
        source,
    })?;
    f.write_all(bytes)
        .and_then(|_| f.sync_all())
        .map_err(|source| Error::Io {
            path: tmp.clone(),
            source,
        })?;
    drop(f);
    std::fs::rename(&tmp, path).map_err(io)
}

/// Serialises `value` as pretty JSON to `path` atomically.
///
/// # Errors
/// [`Error::Io`]; serialisation of non-finite numbers writes `null` (serde_json's rule).
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<()> {
    let text = serde_json::to_vec_pretty(value).map_err(|e| Error::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(e),
    })?;
    write_atomic(path, &text)
}
