//! Output folders owned by one process at a time: an OS advisory lock (`flock`, through the
//! standard library's `File::try_lock`) on `DIR/.dhis.lock`, held for the whole run, merge or
//! analysis. The tasks of one sharded study share the folder (shared lock) and each holds its
//! own shard lock; whoever takes the folder exclusively (an unsharded run, a merge, an
//! analysis) is refused while any of them runs. A lock never outlives its process, so a
//! killed run leaves nothing to clean up.

use std::fs::{self, File, OpenOptions, TryLockError};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

/// File name of the folder lock.
pub const LOCK_FILE: &str = ".dhis.lock";

/// Why a folder could not be taken.
#[derive(Debug, thiserror::Error)]
pub enum LockError {
    /// Another process holds the folder.
    #[error("{}: in use by {holder}; wait for it to finish or choose another --out", .dir.display())]
    Held {
        /// The folder.
        dir: PathBuf,
        /// Who holds it, as it recorded itself.
        holder: String,
    },
    /// The lock file could not be created or locked.
    #[error("{}: cannot lock: {cause}", .path.display())]
    Io {
        /// The lock file.
        path: PathBuf,
        /// The OS error.
        cause: std::io::Error,
    },
}

/// A held lock; released when dropped (or when the process ends, however it ends).
#[derive(Debug)]
pub struct Lock {
    _file: File,
}

/// How a lock is held.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Alone: an unsharded run, a merge, an analysis, a shard lock.
    Exclusive,
    /// Together with the other tasks of a sharded study.
    Shared,
}

fn holder_line(what: &str) -> String {
    let host = fs::read_to_string("/proc/sys/kernel/hostname")
        .or_else(|_| fs::read_to_string("/etc/hostname"))
        .map(|h| h.trim().to_string())
        .unwrap_or_else(|_| "an unknown host".to_string());
    let since = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs());
    format!("{what} (pid {} on {host}, started at unix time {since})", std::process::id())
}

fn describe(recorded: &str) -> String {
    let recorded = recorded.trim();
    if recorded.is_empty() { "another dhis process".to_string() } else { recorded.to_string() }
}

/// Takes `path` (created if missing) in `mode`, recording `what` as the holder of an exclusive
/// lock. Never waits: a held lock is an error naming its holder.
pub fn lock_file(path: &Path, mode: Mode, what: &str) -> Result<Lock, LockError> {
    let io = |cause| LockError::Io { path: path.to_path_buf(), cause };
    if let Some(dir) = path.parent() {
        fs::create_dir_all(dir).map_err(io)?;
    }
    let mut file = OpenOptions::new().read(true).write(true).create(true).truncate(false).open(path).map_err(io)?;
    let taken = match mode {
        Mode::Exclusive => file.try_lock(),
        Mode::Shared => file.try_lock_shared(),
    };
    match taken {
        Ok(()) => {
            if mode == Mode::Exclusive {
                let line = holder_line(what);
                file.set_len(0)
                    .and_then(|_| file.rewind())
                    .and_then(|_| file.write_all(line.as_bytes()))
                    .map_err(io)?;
            }
            Ok(Lock { _file: file })
        }
        Err(TryLockError::WouldBlock) => {
            let mut recorded = String::new();
            let _ = file.read_to_string(&mut recorded);
            let dir = path.parent().map_or_else(|| path.to_path_buf(), Path::to_path_buf);
            Err(LockError::Held { dir, holder: describe(&recorded) })
        }
        Err(TryLockError::Error(e)) => Err(io(e)),
    }
}

/// Takes the folder lock of `dir`. An exclusive request refused because shard tasks share the
/// folder names them.
pub fn lock_folder(dir: &Path, mode: Mode, what: &str) -> Result<Lock, LockError> {
    match lock_file(&dir.join(LOCK_FILE), mode, what) {
        Err(LockError::Held { dir: d, holder }) if mode == Mode::Exclusive => {
            let shards = held_shard_locks(dir);
            let holder = if shards.is_empty() { holder } else { shards.join("; ") };
            Err(LockError::Held { dir: d, holder })
        }
        other => other,
    }
}

/// The lock file of shard `k` of `n` under `dir/parts`.
pub fn shard_lock_path(dir: &Path, k: usize, n: usize) -> PathBuf {
    dir.join("parts").join(format!(".shard-{k}-of-{n}.lock"))
}

/// The holders of the shard locks under `dir/parts` that are held right now.
pub fn held_shard_locks(dir: &Path) -> Vec<String> {
    let Ok(entries) = fs::read_dir(dir.join("parts")) else { return Vec::new() };
    let mut out: Vec<String> = entries
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with(".shard-"))
        .filter_map(|e| {
            let mut f = File::open(e.path()).ok()?;
            match f.try_lock_shared() {
                Err(TryLockError::WouldBlock) => {
                    let mut s = String::new();
                    let _ = f.read_to_string(&mut s);
                    Some(describe(&s))
                }
                _ => None,
            }
        })
        .collect();
    out.sort();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_exclusive_lock_is_refused_naming_the_holder() {
        let dir = std::env::temp_dir().join(format!("dhis-lock-test-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        let first = lock_folder(&dir, Mode::Exclusive, "dhis run a.toml").unwrap();
        let err = lock_folder(&dir, Mode::Exclusive, "dhis run b.toml").unwrap_err().to_string();
        assert!(err.contains("in use by dhis run a.toml (pid"), "{err}");
        assert!(lock_folder(&dir, Mode::Shared, "shard").is_err());
        drop(first);
        let a = lock_folder(&dir, Mode::Shared, "shard 1").unwrap();
        let b = lock_folder(&dir, Mode::Shared, "shard 2").unwrap();
        let _s1 = lock_file(&shard_lock_path(&dir, 1, 2), Mode::Exclusive, "dhis run --shard 1/2").unwrap();
        let err = lock_folder(&dir, Mode::Exclusive, "dhis merge").unwrap_err().to_string();
        assert!(err.contains("dhis run --shard 1/2 (pid"), "{err}");
        drop((a, b));
        let _ = fs::remove_dir_all(&dir);
    }
}
