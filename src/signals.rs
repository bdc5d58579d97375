//! Stopping on a signal, and the temporary files that make stopping safe: the one
//! mechanism every command that writes uses (`render`, `movie`, and `profile`, which writes
//! nothing but must stop alike).
//!
//! The two belong together because a stop must leave nothing behind. A command calls
//! [`install`] once; the first SIGINT or SIGTERM then raises the process's stop flag (to the
//! signal number) and a second one exits at once. Long loops poll the flag — the tracer per
//! ray through [`crate::render::Hooks::stop`], the convex clipper per plane, the environment
//! loader per row, `movie` per frame — through [`raised`], and the command exits 128 + the
//! signal ([`exit_code`]): 130 for SIGINT, 143 for SIGTERM.
//!
//! Every file is written under a temporary name in its own directory
//! (`.<name>.<host>.<pid>.tmp`, [`temp_path`]) and renamed into place when complete, so a
//! final name only ever holds a complete file. A [`TempFile`] removes its file when dropped
//! unless it was [`TempFile::persist`]ed, so an error or a stop removes it; a process killed
//! outright (SIGKILL, or the second signal) leaves it, and the next run in that directory
//! removes it ([`remove_stale_temps`]) once its process is gone.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, OnceLock};

/// The process's stop flag, once [`install`] has run.
static STOP: OnceLock<Arc<AtomicUsize>> = OnceLock::new();

/// Installs the SIGINT and SIGTERM handlers (once per process; later calls return the same
/// flag): the first signal sets the returned flag to its number, a second one exits at once
/// with 128 + the signal.
pub fn install() -> Arc<AtomicUsize> {
    STOP.get_or_init(|| {
        use signal_hook::consts::{SIGINT, SIGTERM};
        let stop = Arc::new(AtomicUsize::new(0));
        let seen = Arc::new(AtomicBool::new(false));
        for sig in [SIGINT, SIGTERM] {
            let _ = signal_hook::flag::register_conditional_shutdown(sig, 128 + sig, seen.clone());
            let _ = signal_hook::flag::register(sig, seen.clone());
            let _ = signal_hook::flag::register_usize(sig, stop.clone(), sig as usize);
        }
        stop
    })
    .clone()
}

/// The signal that asked the process to stop, or 0 (also before [`install`]).
pub fn raised() -> usize {
    STOP.get().map_or(0, |s| s.load(Ordering::Relaxed))
}

/// The exit code of a process stopped by `signal`: 128 + its number.
pub fn exit_code(signal: usize) -> u8 {
    (128 + signal.min(127)) as u8
}

/// This machine's host name (for temporary file names that farm tasks can tell apart).
pub fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| h.trim().replace(['/', '.'], "_"))
        .ok()
        .filter(|h| !h.is_empty())
        .unwrap_or_else(|| "host".into())
}

/// The temporary name a file is written under before it is renamed into place:
/// `.<name>.<host>.<pid>.tmp` in the same directory.
pub fn temp_path(final_path: &Path) -> PathBuf {
    let name = final_path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    final_path.with_file_name(format!(
        ".{name}.{}.{}.tmp",
        host_name(),
        std::process::id()
    ))
}

/// Whether `file_name` is a temporary file of `final_name` (any host, any process).
pub fn is_temp_of(file_name: &str, final_name: &str) -> bool {
    file_name.starts_with(&format!(".{final_name}.")) && file_name.ends_with(".tmp")
}

/// Whether a temporary file was left by a process that is gone: one of this host whose
/// process no longer runs, or any older than a day (its owner on another host is surely
/// dead by then).
pub fn is_stale_temp(path: &Path) -> bool {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let parts: Vec<&str> = name.trim_end_matches(".tmp").rsplitn(3, '.').collect();
    if let [pid, host, _] = parts.as_slice() {
        if *host == host_name() {
            if let Ok(pid) = pid.parse::<u32>() {
                return pid != std::process::id() && !Path::new(&format!("/proc/{pid}")).exists();
            }
        }
    }
    std::fs::metadata(path)
        .and_then(|m| m.modified())
        .ok()
        .and_then(|t| t.elapsed().ok())
        .is_some_and(|age| age.as_secs() > 24 * 3600)
}

/// Removes the temporary files in `dir` of the files named `finals` that dead processes
/// left behind ([`is_stale_temp`]); returns the paths removed.
pub fn remove_stale_temps(dir: &Path, finals: &[String]) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut removed = Vec::new();
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if !name.ends_with(".tmp") || !finals.iter().any(|f| is_temp_of(&name, f)) {
            continue;
        }
        if is_stale_temp(&e.path()) && std::fs::remove_file(e.path()).is_ok() {
            removed.push(e.path());
        }
    }
    removed
}

/// Writes `bytes` to `path` and syncs it to disk.
pub fn write_synced(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut f = File::create(path)?;
    f.write_all(bytes)?;
    f.sync_all()
}

/// Writes `bytes` to `path` atomically: a temporary file in the same directory, synced,
/// then renamed. On failure the temporary file is removed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = TempFile::beside(path);
    write_synced(tmp.path(), bytes)?;
    tmp.persist(path)
}

/// A temporary file beside its final name ([`temp_path`]), removed when dropped unless
/// [`persist`](TempFile::persist)ed: an error or a stop between its creation and its rename
/// leaves nothing.
#[derive(Debug)]
pub struct TempFile {
    path: PathBuf,
    kept: bool,
}

impl TempFile {
    /// The temporary name of `final_path`; nothing is created yet.
    pub fn beside(final_path: &Path) -> TempFile {
        TempFile {
            path: temp_path(final_path),
            kept: false,
        }
    }

    /// Its path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Renames it to `final_path`.
    pub fn persist(mut self, final_path: &Path) -> std::io::Result<()> {
        std::fs::rename(&self.path, final_path)?;
        self.kept = true;
        Ok(())
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        if !self.kept {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_dropped_temp_file_is_removed_and_a_persisted_one_renamed() {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("a.gif");
        let t = TempFile::beside(&out);
        std::fs::write(t.path(), b"x").unwrap();
        let p = t.path().to_path_buf();
        drop(t);
        assert!(!p.exists());
        let t = TempFile::beside(&out);
        std::fs::write(t.path(), b"y").unwrap();
        t.persist(&out).unwrap();
        assert_eq!(std::fs::read(&out).unwrap(), b"y");
        assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 1);
    }

    #[test]
    fn exit_codes_are_128_plus_the_signal() {
        assert_eq!(exit_code(2), 130);
        assert_eq!(exit_code(15), 143);
    }
}
