//! Provenance of a Monte Carlo record: which code, where and when (SPEC §6; OMPL's
//! `CompleteExperiment` habit).

use serde::Serialize;
use std::path::Path;

/// Who produced a summary, and how.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Provenance {
    /// `slap` version (`CARGO_PKG_VERSION`).
    pub version: String,
    /// `git rev-parse HEAD` of the source tree the binary was built from, with `-dirty` when
    /// it has uncommitted changes; `"unknown"` when git or the tree is not available.
    pub git_revision: String,
    /// Host name (`/etc/hostname`, else `$HOSTNAME`, else `"unknown"`), OS and architecture.
    pub host: String,
    /// Time the summary was written, UTC, ISO 8601 (`2025-01-31T12:00:00Z`).
    pub date: String,
}

impl Provenance {
    /// Provenance of the running process, now.
    pub fn now() -> Self {
        Self {
            version: env!("CARGO_PKG_VERSION").to_string(),
            git_revision: git_revision(Path::new(env!("CARGO_MANIFEST_DIR"))),
            host: host(),
            date: utc_now(),
        }
    }
}

fn git(dir: &Path, args: &[&str]) -> Option<String> {
    let out = std::process::Command::new("git")
        .arg("-C")
        .arg(dir)
        .args(args)
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

fn git_revision(dir: &Path) -> String {
    match git(dir, &["rev-parse", "HEAD"]) {
        Some(rev) if !rev.is_empty() => {
            let dirty = git(dir, &["status", "--porcelain", "--untracked-files=no"])
                .is_some_and(|s| !s.is_empty());
            if dirty {
                format!("{rev}-dirty")
            } else {
                rev
            }
        }
        _ => "unknown".into(),
    }
}

fn host() -> String {
    let name = std::fs::read_to_string("/etc/hostname")
        .ok()
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok().filter(|s| !s.is_empty()))
        .unwrap_or_else(|| "unknown".into());
    format!(
        "{name} ({}-{})",
        std::env::consts::OS,
        std::env::consts::ARCH
    )
}

/// `YYYY-MM-DDThh:mm:ssZ` of the current time (civil-from-days, Hinnant's algorithm).
fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    utc_date(secs)
}

fn utc_date(secs: u64) -> String {
    let (days, rem) = ((secs / 86_400) as i64, secs % 86_400);
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem / 60 % 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    #[test]
    fn utc_dates() {
        assert_eq!(super::utc_date(0), "1970-01-01T00:00:00Z");
        assert_eq!(super::utc_date(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(super::utc_date(1_700_000_000), "2023-11-14T22:13:20Z");
    }
}
