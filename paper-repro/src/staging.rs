//! Output that never looks complete, nor destroys what was there, when a run
//! fails: every file is written into a hidden staging directory
//! `.paper-repro-staging-<pid>-<start>` inside the target directory, and only
//! when all of them are written are they renamed into place (the manifest of a
//! study last). On an error (or a panic) the staging directory is removed, and
//! so are the directories that were created for the output and are still empty.
//!
//! A run killed outright (a signal, an allocation abort) cannot clean up; the
//! next run that stages into the same directory removes the staging directories
//! of processes that no longer exist. A directory is taken for stale only when
//! its name is exactly ours and the process it names is gone: no process with
//! that pid, or one that started at another time (the pid was reused). Where
//! processes cannot be inspected (no `/proc`), nothing is removed.
//!
//! Writes respect the file-size limit (`ulimit -f`): a file that would exceed it
//! is refused with an error before the limit is reached, because reaching it
//! kills the process with `SIGXFSZ` (which the CLI cannot catch without unsafe
//! code), and a killed run could report nothing.

use crate::exit::{bad, CliError};
use std::ffi::OsStr;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Name prefix of every staging directory.
pub const PREFIX: &str = ".paper-repro-staging-";

/// A staging directory in `out` and the files staged in it.
#[derive(Debug)]
pub struct Staging {
    out: PathBuf,
    tmp: PathBuf,
    files: Vec<String>,
    /// Directories created for `out`, deepest first (removed on failure if empty).
    created: Vec<PathBuf>,
    committed: bool,
}

fn io(path: &Path, source: std::io::Error) -> CliError {
    CliError::Io { path: path.to_path_buf(), source }
}

impl Staging {
    /// For a study: creates `out` (and its parents) if needed, and the staging
    /// directory in it.
    ///
    /// # Errors
    /// Bad input (exit 2): `out` is empty or exists and is not a directory, or it
    /// or the staging directory cannot be created (e.g. no permission).
    pub fn new(out: &Path) -> Result<Self, CliError> {
        if out.as_os_str().is_empty() {
            return Err(bad("--out: the output directory must not be empty"));
        }
        if out.exists() && !out.is_dir() {
            return Err(bad(format!("--out {}: exists and is not a directory", out.display())));
        }
        let created: Vec<PathBuf> =
            out.ancestors().take_while(|a| !a.as_os_str().is_empty() && !a.exists()).map(Path::to_path_buf).collect();
        if let Err(e) = std::fs::create_dir_all(out) {
            remove_empty(&created);
            return Err(bad(format!("--out {}: cannot create the output directory: {e}", out.display())));
        }
        Self::open(out, created, "--out")
    }

    /// For single files in the existing directory `dir` (as `simulate --csv`).
    ///
    /// # Errors
    /// Bad input (exit 2): the staging directory cannot be created in `dir`.
    pub fn beside(dir: &Path) -> Result<Self, CliError> {
        Self::open(dir, Vec::new(), "--csv")
    }

    fn open(out: &Path, created: Vec<PathBuf>, option: &str) -> Result<Self, CliError> {
        remove_stale(out);
        let tmp = out.join(format!("{PREFIX}{}", own_tag()));
        if tmp.exists() {
            let _ = std::fs::remove_dir_all(&tmp);
        }
        if let Err(e) = std::fs::create_dir(&tmp) {
            remove_empty(&created);
            return Err(bad(format!("{option} {}: directory is not writable: {e}", out.display())));
        }
        Ok(Self { out: out.to_path_buf(), tmp, files: Vec::new(), created, committed: false })
    }

    /// The path of staged file `name` (recorded for [`commit`](Staging::commit)).
    pub fn path(&mut self, name: &str) -> PathBuf {
        if !self.files.iter().any(|f| f == name) {
            self.files.push(name.to_string());
        }
        self.tmp.join(name)
    }

    /// Creates staged file `name` for writing.
    ///
    /// # Errors
    /// [`CliError::Io`].
    pub fn create(&mut self, name: &str) -> Result<StagedFile, CliError> {
        let path = self.path(name);
        let file = File::create(&path).map_err(|e| io(&path, e))?;
        Ok(StagedFile { file: BufWriter::new(file), path, written: 0, limit: file_size_limit() })
    }

    /// Writes `bytes` to staged file `name`.
    ///
    /// # Errors
    /// [`CliError::Io`].
    pub fn write(&mut self, name: &str, bytes: &[u8]) -> Result<(), CliError> {
        let mut f = self.create(name)?;
        let path = f.path.clone();
        f.write_all(bytes).map_err(|e| io(&path, e))?;
        f.finish()
    }

    /// Size in bytes of staged file `name` (0 if it is not there).
    #[must_use]
    pub fn size(&self, name: &str) -> usize {
        std::fs::metadata(self.tmp.join(name)).map_or(0, |m| m.len() as usize)
    }

    /// The names staged so far, in order.
    #[must_use]
    pub fn files(&self) -> &[String] {
        &self.files
    }

    /// Moves every staged file into the output directory and removes the staging
    /// directory. With a `manifest`, it goes last, and an old manifest is removed
    /// first, so a half-finished commit never looks complete; every other file
    /// replaces its old version atomically (a rename within one directory).
    ///
    /// # Errors
    /// [`CliError::Io`].
    pub fn commit(mut self, manifest: Option<&str>) -> Result<(), CliError> {
        let mut names: Vec<String> = self.files.iter().filter(|f| Some(f.as_str()) != manifest).cloned().collect();
        if let Some(m) = manifest.filter(|m| self.files.iter().any(|f| f == m)) {
            let final_manifest = self.out.join(m);
            if final_manifest.exists() {
                std::fs::remove_file(&final_manifest).map_err(|e| io(&final_manifest, e))?;
            }
            names.push(m.to_string());
        }
        for name in &names {
            let (from, to) = (self.tmp.join(name), self.out.join(name));
            std::fs::rename(&from, &to).map_err(|e| io(&to, e))?;
        }
        std::fs::remove_dir(&self.tmp).map_err(|e| io(&self.tmp, e))?;
        self.committed = true;
        Ok(())
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.tmp);
            remove_empty(&self.created);
        }
    }
}

/// Removes the directories `dirs` (deepest first) as long as they are empty.
fn remove_empty(dirs: &[PathBuf]) {
    for d in dirs {
        if std::fs::remove_dir(d).is_err() {
            break;
        }
    }
}

/// A staged file being written, within the file-size limit.
#[derive(Debug)]
pub struct StagedFile {
    file: BufWriter<File>,
    path: PathBuf,
    written: u64,
    limit: Option<u64>,
}

impl StagedFile {
    /// Flushes the file and its data to disk (before the rename makes it visible).
    ///
    /// # Errors
    /// [`CliError::Io`].
    pub fn finish(self) -> Result<(), CliError> {
        let path = self.path;
        let file = self.file.into_inner().map_err(|e| io(&path, e.into_error()))?;
        file.sync_all().map_err(|e| io(&path, e))
    }
}

impl Write for StagedFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        if let Some(limit) = self.limit {
            if self.written + buf.len() as u64 > limit {
                return Err(std::io::Error::other(format!(
                    "the file would exceed the file-size limit (ulimit -f) of {limit} bytes"
                )));
            }
        }
        let n = self.file.write(buf)?;
        self.written += n as u64;
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.file.flush()
    }
}

/// The soft limit on the size of files this process may write, in bytes
/// (`RLIMIT_FSIZE`, read from `/proc/self/limits`); `None` if unlimited or unknown.
fn file_size_limit() -> Option<u64> {
    let limits = std::fs::read_to_string("/proc/self/limits").ok()?;
    let line = limits.lines().find(|l| l.starts_with("Max file size"))?;
    line["Max file size".len()..].split_whitespace().next()?.parse().ok()
}

/// Start time of process `pid` (clock ticks after boot, field 22 of
/// `/proc/<pid>/stat`), `None` if there is no such process (or no `/proc`).
fn start_time(pid: u32) -> Option<u64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // The command name (field 2) is in parentheses and may contain spaces.
    let rest = &stat[stat.rfind(')')? + 1..];
    rest.split_whitespace().nth(19)?.parse().ok()
}

/// `<pid>-<start>` of this process (`<pid>` alone without `/proc`).
fn own_tag() -> String {
    let pid = std::process::id();
    start_time(pid).map_or_else(|| pid.to_string(), |s| format!("{pid}-{s}"))
}

/// Whether `name` is a staging directory name of a process that is gone.
fn is_stale(name: &OsStr) -> bool {
    let Some(rest) = name.to_str().and_then(|n| n.strip_prefix(PREFIX)) else {
        return false;
    };
    let (pid, start) = match rest.split_once('-') {
        Some((p, s)) => match s.parse::<u64>() {
            Ok(s) => (p, Some(s)),
            Err(_) => return false,
        },
        None => (rest, None),
    };
    let Ok(pid) = pid.parse::<u32>() else {
        return false;
    };
    if start_time(std::process::id()).is_none() {
        // Processes cannot be inspected here: keep everything.
        return false;
    }
    match (start_time(pid), start) {
        (None, _) => true,
        // The pid now belongs to a process that started at another time.
        (Some(now), Some(then)) => now != then,
        // An old-style name (pid only) of a live process: keep it.
        (Some(_), None) => false,
    }
}

/// Removes the stale staging directories in `dir` (errors ignored: another
/// run may be removing the same ones).
fn remove_stale(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let is_dir = e.file_type().is_ok_and(|t| t.is_dir());
        if is_dir && is_stale(&e.file_name()) {
            let _ = std::fs::remove_dir_all(e.path());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("paper-repro-staging-test-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn own_and_live_names_are_not_stale() {
        // This process is alive: its own tag, and its pid with its start time, are kept.
        assert!(!is_stale(OsStr::new(&format!("{PREFIX}{}", own_tag()))));
        assert!(!is_stale(OsStr::new(&format!("{PREFIX}{}", std::process::id()))));
        // Not ours at all.
        for n in ["fig5.png", ".paper-repro-staging-", ".paper-repro-staging-x", ".paper-repro-staging-1-y"] {
            assert!(!is_stale(OsStr::new(n)), "{n}");
        }
    }

    #[test]
    fn stale_directories_are_removed_and_live_ones_kept() {
        let d = scratch("stale");
        // pid_max on Linux is at most 2^22, so this pid cannot exist.
        let dead = d.join(format!("{PREFIX}4999999-123"));
        let dead_old = d.join(format!("{PREFIX}4999998"));
        // This process's pid with another start time: a reused pid.
        let reused = d.join(format!("{PREFIX}{}-1", std::process::id()));
        let live = d.join(format!("{PREFIX}{}", own_tag()));
        let other = d.join("keep-me");
        for p in [&dead, &dead_old, &reused, &live, &other] {
            std::fs::create_dir(p).unwrap();
            std::fs::write(p.join("f"), b"x").unwrap();
        }
        if start_time(std::process::id()).is_none() {
            return; // no /proc: nothing can be judged stale
        }
        remove_stale(&d);
        assert!(!dead.exists() && !dead_old.exists() && !reused.exists());
        assert!(live.exists() && other.exists());
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_failed_run_leaves_no_directory_it_created() {
        let d = scratch("created");
        let out = d.join("a").join("b");
        {
            let mut s = Staging::new(&out).unwrap();
            s.write("x.csv", b"1").unwrap();
            assert!(out.is_dir());
        }
        assert!(!d.join("a").exists(), "the directories created for the output are removed");
        // An existing directory stays, with its contents.
        std::fs::create_dir(d.join("keep")).unwrap();
        std::fs::write(d.join("keep").join("old.csv"), b"old").unwrap();
        drop(Staging::new(&d.join("keep")).unwrap());
        assert_eq!(std::fs::read(d.join("keep").join("old.csv")).unwrap(), b"old");
        assert_eq!(std::fs::read_dir(d.join("keep")).unwrap().count(), 1);
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn commit_replaces_files_and_removes_the_staging_directory() {
        let d = scratch("commit");
        std::fs::write(d.join("x.csv"), b"old").unwrap();
        let mut s = Staging::beside(&d).unwrap();
        s.write("x.csv", b"new").unwrap();
        s.write("manifest.json", b"{}").unwrap();
        s.commit(Some("manifest.json")).unwrap();
        assert_eq!(std::fs::read(d.join("x.csv")).unwrap(), b"new");
        let names: Vec<_> = std::fs::read_dir(&d).unwrap().flatten().map(|e| e.file_name()).collect();
        assert_eq!(names.len(), 2, "{names:?}");
        let _ = std::fs::remove_dir_all(&d);
    }
}
