//! Files written atomically: every file goes to a temporary name in the same directory and is
//! renamed, so a reader never sees a half-written file. A leaf of the crate (it knows only
//! [`crate::Error`]), shared by the outputs and the Monte Carlo records.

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
    let written = f.write_all(bytes).and_then(|_| f.sync_all());
    drop(f);
    // A failed write or rename leaves the earlier file as it was and no temporary behind.
    let done = written
        .map_err(|source| Error::Io {
            path: tmp.clone(),
            source,
        })
        .and_then(|()| std::fs::rename(&tmp, path).map_err(io));
    if done.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    done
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_writes_replace_whole_files_and_leave_no_temporary() {
        let dir = std::env::temp_dir().join(format!("slap-atomic-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let file = dir.join("sub").join("a.json");
        write_atomic(&file, b"first").unwrap();
        write_atomic(&file, b"second, longer").unwrap();
        assert_eq!(std::fs::read(&file).unwrap(), b"second, longer");
        let names = |d: &Path| -> Vec<String> {
            let mut v: Vec<String> = std::fs::read_dir(d)
                .unwrap()
                .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect();
            v.sort();
            v
        };
        assert_eq!(names(&dir.join("sub")), ["a.json"]);
        // A target that cannot be replaced (a non-empty directory of that name): an error
        // naming it, the directory untouched, no temporary left.
        let blocked = dir.join("sub").join("b.json");
        std::fs::create_dir_all(blocked.join("inner")).unwrap();
        match write_atomic(&blocked, b"x") {
            Err(Error::Io { path, .. }) => assert_eq!(path, blocked),
            other => panic!("{other:?}"),
        }
        assert_eq!(names(&dir.join("sub")), ["a.json", "b.json"]);
        assert_eq!(names(&blocked), ["inner"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
