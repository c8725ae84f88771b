//! Where outputs go, safely.
//!
//! - A command's output folder is an [`OutputSet`]: every file is written into a fresh staging
//!   folder beside the target (created exclusively, with an unpredictable name) and the whole
//!   folder is swapped in at the end, atomically where the file system can exchange two folders
//!   (Linux `renameat2(RENAME_EXCHANGE)`), so a reader sees the previous complete set or the new
//!   one, never half of each. A run that does not finish leaves the previous set untouched; its
//!   staging folder is removed on every exit path that runs code.
//! - A single output file ([`write_file`]) is written to an exclusive temporary file beside it
//!   and renamed over it.
//! - No write follows a symlink or replaces a device, a folder or another kind of file: such a
//!   target is bad input (exit 2), as is an output folder holding files bumpyield did not write.
//! - One command at a time writes an output folder: [`OutputSet::begin`] takes a lock beside it
//!   (`.NAME.lock`, holding the writer's process id), so a second command is refused naming the
//!   first, and staging folders that a killed command left there are removed under that lock.
//! - A new set keeps the mode and group of the folder it replaces; new files and folders are
//!   created with the process's umask.

use anyhow::{anyhow, bail, Context, Result};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// The file that marks a folder as a bumpyield output set (so a later run may replace it).
pub const MARKER: &str = ".bumpyield-output";

/// Every file a bumpyield command writes into an output set: a folder holding only these (and
/// what is [`CARRIED`]) is bumpyield's to replace. [`OutputSet::create`] writes no other name.
const KNOWN_OUTPUTS: &[&str] = &[
    MARKER,
    "crossings.csv",
    "crossings.parquet",
    "site_days.csv",
    "sites_yearly.csv",
    "summary.json",
    "errors.txt",
    "report.html",
    "compare.csv",
    "compare-designs.csv",
    "compare-sites.csv",
    "compare-designs.html",
    "compare-sites.html",
    "worth.csv",
    "scan.csv",
    "scan.geojson",
    "optimize.csv",
    "optimize.json",
    "manifest.json",
    "units.bin",
];

/// What an output folder may hold that is not the set's own and that outlives it: the shards
/// it is merged from, the scheduler's scripts and logs. A new set takes them over as they are.
pub const CARRIED: &[&str] = &["shards", "slurm-logs", "run.sbatch", "merge.sbatch"];

/// Refuses an output folder (for single files) that is a symlink or not a folder; creates it
/// when it is missing.
pub fn prepare_folder(path: &Path, flag: &str) -> Result<()> {
    match std::fs::symlink_metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => std::fs::create_dir_all(path)
            .with_context(|| format!("{flag} {}: cannot create the folder", path.display())),
        Err(e) => Err(anyhow!("{flag} {}: {e}", path.display())),
        Ok(meta) if meta.file_type().is_dir() => Ok(()),
        Ok(meta) => bail!(
            "{flag} {}: is {}, not a folder: refusing to write through it",
            path.display(),
            if meta.file_type().is_file() {
                "a file"
            } else {
                kind(&meta)
            }
        ),
    }
}

/// Refuses a target that is a symlink, a device, a folder or anything but a regular file.
pub fn check_file_target(path: &Path, flag: &str) -> Result<()> {
    match std::fs::symlink_metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(anyhow!("{flag} {}: {e}", path.display())),
        Ok(meta) if meta.file_type().is_file() => Ok(()),
        Ok(meta) => bail!(
            "{flag} {}: is {}, not a regular file: refusing to replace it",
            path.display(),
            kind(&meta)
        ),
    }
}

fn kind(meta: &std::fs::Metadata) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    let t = meta.file_type();
    if t.is_symlink() {
        "a symbolic link"
    } else if t.is_dir() {
        "a folder"
    } else if t.is_block_device() || t.is_char_device() {
        "a device"
    } else if t.is_fifo() {
        "a pipe"
    } else if t.is_socket() {
        "a socket"
    } else {
        "a special file"
    }
}

/// The folder a path lives in ("." for a bare file name).
fn parent_of(path: &Path) -> &Path {
    path.parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

/// What a new file or folder asks for: the umask takes its share.
const NEW_FILE_MODE: u32 = 0o666;
const NEW_FOLDER_MODE: u32 = 0o777;

fn mode(bits: u32) -> std::fs::Permissions {
    use std::os::unix::fs::PermissionsExt;
    std::fs::Permissions::from_mode(bits)
}

/// Writes `bytes` to `path` through an exclusive temporary file beside it, renamed over it.
/// `flag` names the option or file the path came from, for errors.
pub fn write_file(path: &Path, bytes: &[u8], flag: &str) -> Result<()> {
    check_file_target(path, flag)?;
    let dir = parent_of(path);
    let mut tmp = tempfile::Builder::new()
        .prefix(".bumpyield-")
        .suffix(".tmp")
        .permissions(mode(NEW_FILE_MODE))
        .tempfile_in(dir)
        .with_context(|| {
            format!(
                "{flag} {}: cannot write in {}",
                path.display(),
                dir.display()
            )
        })?;
    tmp.write_all(bytes)
        .and_then(|()| tmp.as_file().sync_all())
        .with_context(|| format!("{flag} {}: cannot write", path.display()))?;
    // The mode of the file it replaces (a new one has the umask's).
    if let Ok(previous) = std::fs::metadata(path) {
        tmp.as_file()
            .set_permissions(previous.permissions())
            .with_context(|| format!("{flag} {}: cannot write", path.display()))?;
    }
    tmp.persist(path)
        .map_err(|e| anyhow!("{flag} {}: cannot write: {}", path.display(), e.error))?;
    Ok(())
}

/// An output folder being written: files go into a staging folder, swapped in by
/// [`OutputSet::commit`]. Dropped without a commit, the staging folder is removed and the
/// target is untouched.
pub struct OutputSet {
    target: PathBuf,
    flag: String,
    staging: tempfile::TempDir,
    /// Held until the set is committed or dropped.
    _lock: FolderLock,
}

impl OutputSet {
    /// Checks that `target` can take an output set (absent, empty, or an earlier set: never a
    /// symlink or a folder of other files) and opens a staging folder beside it. Runs before
    /// any simulation, so an unwritable folder is said at once.
    pub fn begin(target: &Path, flag: &str) -> Result<Self> {
        let name = folder_name(target, flag)?;
        check_set_target(target, flag)?;
        let parent = parent_of(target);
        std::fs::create_dir_all(parent).with_context(|| {
            format!(
                "{flag} {}: cannot create {}",
                target.display(),
                parent.display()
            )
        })?;
        let lock = FolderLock::take(target, &name, flag)?;
        let staging = tempfile::Builder::new()
            .prefix(&staging_prefix(&name))
            .permissions(mode(NEW_FOLDER_MODE))
            .tempdir_in(parent)
            .with_context(|| {
                format!(
                    "{flag} {}: cannot write in {}",
                    target.display(),
                    parent.display()
                )
            })?;
        crate::cancel::register_temporary(staging.path());
        Ok(Self {
            target: target.to_path_buf(),
            flag: flag.to_string(),
            staging,
            _lock: lock,
        })
    }

    /// The final folder.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// The same staging folder, to be swapped in as `DIR.partial` instead of `DIR`: what a run
    /// that did not finish computed, never over a complete set.
    pub fn into_partial(mut self) -> Result<Self> {
        let partial = partial_of(&self.target);
        check_set_target(&partial, &self.flag)?;
        self.target = partial;
        Ok(self)
    }

    /// A new file of the set, created exclusively in the staging folder. Only the names of
    /// [`KNOWN_OUTPUTS`]: a set of other names could not be replaced by the next run.
    pub fn create(&self, name: &str) -> Result<BufWriter<File>> {
        if !KNOWN_OUTPUTS.contains(&name) {
            bail!(
                "{}: `{name}` is not among the files an output set may hold (a bug of bumpyield's)",
                self.target.display()
            );
        }
        let path = self.staging.path().join(name);
        let file = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&path)
            .with_context(|| format!("cannot create {} in {}", name, self.target.display()))?;
        Ok(BufWriter::new(file))
    }

    /// A whole file of the set.
    pub fn write(&self, name: &str, bytes: &[u8]) -> Result<()> {
        let mut file = self.create(name)?;
        file.write_all(bytes)
            .and_then(|()| file.flush())
            .with_context(|| format!("cannot write {} in {}", name, self.target.display()))
    }

    /// Swaps the staging folder in for the target: atomically where the file system exchanges
    /// folders, else by two renames (a reader may then briefly find no folder, never a mixed
    /// one). The previous set is removed afterwards.
    pub fn commit(self) -> Result<()> {
        self.write(
            MARKER,
            b"bumpyield output set: replaced as a whole by the next run\n",
        )?;
        sync_folder(self.staging.path())?;
        keep_mode_and_group(&self.target, self.staging.path())
            .with_context(|| format!("cannot write {}", self.target.display()))?;
        let staging = self.staging.keep();
        crate::cancel::unregister_temporary(&staging);
        let failed = |e: std::io::Error| {
            let _ = std::fs::remove_dir_all(&staging);
            anyhow!(
                "{} {}: cannot replace the output folder: {e}",
                self.flag,
                self.target.display()
            )
        };
        if std::fs::symlink_metadata(&self.target).is_err() {
            return std::fs::rename(&staging, &self.target).map_err(failed);
        }
        // The earlier set is checked again: it may have changed since `begin`.
        check_set_target(&self.target, &self.flag).inspect_err(|_| {
            let _ = std::fs::remove_dir_all(&staging);
        })?;
        match exchange(&staging, &self.target) {
            Ok(()) => {}
            Err(e)
                if e.raw_os_error() == Some(rustix::io::Errno::INVAL.raw_os_error())
                    || e.raw_os_error() == Some(rustix::io::Errno::NOSYS.raw_os_error()) =>
            {
                // No RENAME_EXCHANGE here: move the old set aside, then the new one in.
                let aside = staging.with_extension("old");
                std::fs::rename(&self.target, &aside).map_err(failed)?;
                std::fs::rename(&staging, &self.target).map_err(failed)?;
                return carry_over(&aside, &self.target);
            }
            Err(e) => return Err(failed(e)),
        }
        // `staging` now holds the previous set.
        carry_over(&staging, &self.target)
    }
}

/// The folder name of an output set's target; `DIR/.` and `DIR/..` are refused at once, as
/// `.` is, since no folder can be swapped in for them.
fn folder_name(target: &Path, flag: &str) -> Result<String> {
    let text = target.as_os_str().to_string_lossy();
    let last = text.trim_end_matches('/').rsplit('/').next().unwrap_or("");
    match target.file_name() {
        Some(name) if last != "." && last != ".." => Ok(name.to_string_lossy().into_owned()),
        _ => bail!(
            "{flag} {}: expected a folder name (not `.` or `..`): a run replaces its output folder as a whole",
            target.display()
        ),
    }
}

fn staging_prefix(name: &str) -> String {
    format!(".{name}.staging-")
}

/// Gives `staging` the mode and group of `target`, the folder it replaces, if there is one
/// (a new set keeps the mode the umask gave it).
fn keep_mode_and_group(target: &Path, staging: &Path) -> std::io::Result<()> {
    use std::os::unix::fs::MetadataExt;
    let Ok(previous) = std::fs::symlink_metadata(target) else {
        return Ok(());
    };
    if !previous.is_dir() {
        return Ok(());
    }
    // Only the owner or root may change a group; a set that cannot keep it keeps the process's.
    let gid = rustix::fs::Gid::from_raw(previous.gid());
    let _ = rustix::fs::chown(staging, None, Some(gid));
    std::fs::set_permissions(staging, previous.permissions())
}

/// `.NAME.lock` beside an output folder, locked (flock) by the command writing the folder, with
/// its process id in it; removed when the command is done.
struct FolderLock {
    /// Open, it holds the lock.
    _file: File,
    path: PathBuf,
}

impl FolderLock {
    /// Takes the lock of `target` (named `name`), or says which process holds it; then removes
    /// the staging folders of commands that were killed while writing `target`.
    fn take(target: &Path, name: &str, flag: &str) -> Result<Self> {
        use rustix::fs::{flock, FlockOperation};
        use std::os::unix::fs::{MetadataExt, OpenOptionsExt};
        let parent = parent_of(target);
        let path = parent.join(format!(".{name}.lock"));
        let cannot = |e: std::io::Error| {
            anyhow!(
                "{flag} {}: cannot lock {}: {e}",
                target.display(),
                path.display()
            )
        };
        let file = loop {
            let file = std::fs::OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .mode(NEW_FILE_MODE)
                .custom_flags(rustix::fs::OFlags::NOFOLLOW.bits() as i32)
                .open(&path)
                .map_err(cannot)?;
            match flock(&file, FlockOperation::NonBlockingLockExclusive) {
                Ok(()) => {}
                Err(e) if e == rustix::io::Errno::WOULDBLOCK => {
                    let holder = std::fs::read_to_string(&path).unwrap_or_default();
                    bail!(
                        "{flag} {}: another bumpyield (process {}) is writing this folder: wait for it to finish, or choose another folder",
                        target.display(),
                        holder.trim()
                    );
                }
                Err(e) => return Err(cannot(e.into())),
            }
            // The previous holder removes the file as it lets go: locked, it must still be
            // the file at `path`, else lock the new one.
            let held = file.metadata().map_err(cannot)?;
            let now = std::fs::symlink_metadata(&path);
            if now.is_ok_and(|m| m.ino() == held.ino() && m.dev() == held.dev()) {
                break file;
            }
        };
        file.set_len(0)
            .and_then(|()| (&file).write_all(std::process::id().to_string().as_bytes()))
            .map_err(cannot)?;
        remove_stale_staging(parent, name);
        Ok(Self { _file: file, path })
    }
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        // Removed while still locked: a command waiting for it then sees a new file.
        let _ = std::fs::remove_file(&self.path);
    }
}

/// Staging folders of `name` left in `parent` by commands that were killed (SIGKILL runs no
/// code): with the folder's lock held, none is in use.
fn remove_stale_staging(parent: &Path, name: &str) {
    let prefix = staging_prefix(name);
    let Ok(entries) = std::fs::read_dir(parent) else {
        return;
    };
    for entry in entries.flatten() {
        let stale = entry.file_name().to_string_lossy().starts_with(&prefix);
        if stale && entry.file_type().is_ok_and(|t| t.is_dir()) {
            let _ = std::fs::remove_dir_all(entry.path());
        }
    }
}

/// Moves what is [`CARRIED`] from the previous set `old` into the new one `target`, then
/// removes `old`; if an entry cannot be moved, `old` stays, and the error says where.
fn carry_over(old: &Path, target: &Path) -> Result<()> {
    for name in CARRIED {
        let from = old.join(name);
        if std::fs::symlink_metadata(&from).is_ok_and(|m| m.is_dir() || m.is_file()) {
            std::fs::rename(&from, target.join(name)).with_context(|| {
                format!(
                    "{}: cannot move `{name}` from the previous set, kept in {}",
                    target.display(),
                    old.display()
                )
            })?;
        }
    }
    let _ = std::fs::remove_dir_all(old);
    Ok(())
}

fn exchange(a: &Path, b: &Path) -> std::io::Result<()> {
    use rustix::fs::{renameat_with, RenameFlags, CWD};
    renameat_with(CWD, a, CWD, b, RenameFlags::EXCHANGE).map_err(std::io::Error::from)
}

fn sync_folder(dir: &Path) -> Result<()> {
    for entry in std::fs::read_dir(dir)? {
        let path = entry?.path();
        File::open(&path)
            .and_then(|f| f.sync_all())
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(())
}

/// An output folder may be replaced when it is absent, empty, or an output set of bumpyield's.
fn check_set_target(target: &Path, flag: &str) -> Result<()> {
    let meta = match std::fs::symlink_metadata(target) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => bail!("{flag} {}: {e}", target.display()),
        Ok(meta) => meta,
    };
    if !meta.file_type().is_dir() {
        bail!(
            "{flag} {}: is {}, not a folder: refusing to replace it",
            target.display(),
            if meta.file_type().is_file() {
                "a file"
            } else {
                kind(&meta)
            }
        );
    }
    let entries = std::fs::read_dir(target)
        .with_context(|| format!("{flag} {}: cannot read the folder", target.display()))?;
    // Every entry must be a file of an output set (the marker alone proves nothing: a user's
    // file put beside an earlier set would go with it).
    let mut others = Vec::new();
    for entry in entries {
        let entry = entry?;
        let name = entry.file_name().to_string_lossy().into_owned();
        let regular = entry.file_type().is_ok_and(|t| t.is_file());
        let folder = entry.file_type().is_ok_and(|t| t.is_dir());
        let carried = (folder || regular) && CARRIED.contains(&name.as_str());
        let known = regular && KNOWN_OUTPUTS.contains(&name.as_str());
        if !(carried || known) {
            others.push(name);
        }
    }
    others.sort();
    if let Some(other) = others.first() {
        bail!(
            "{flag} {}: the folder holds files bumpyield did not write (`{other}`), and a run replaces its output folder as a whole: choose a new or empty folder",
            target.display()
        );
    }
    Ok(())
}

/// Removes a folder that is an earlier output set (say `DIR.partial` after a run that
/// finished); anything else there is left alone.
pub fn remove_set(target: &Path) {
    if target.join(MARKER).is_file() && !target.is_symlink() {
        let _ = std::fs::remove_dir_all(target);
    }
}

/// `DIR.partial`: where a run that did not finish puts what it computed.
pub fn partial_of(target: &Path) -> PathBuf {
    let mut name = target.file_name().unwrap_or_default().to_os_string();
    name.push(".partial");
    target.with_file_name(name)
}

/// Significant digits of every float an output writes. A sum of many terms carries rounding
/// noise in its last digits (85 510.19 vehicles a year, summed over the day types, comes out
/// as 85510.18999999999); 12 digits keep every digit the model resolves and drop that noise.
const DIGITS: usize = 12;

/// `x` rounded to [`DIGITS`] significant digits.
pub fn clean(x: f64) -> f64 {
    if !x.is_finite() || x == 0.0 {
        return x;
    }
    format!("{:.*e}", DIGITS - 1, x).parse().unwrap_or(x)
}

/// A float to 12 significant digits, in the shortest form that reads back to that value
/// (stable across platforms): `85510.19`, `0.1`, `1e-7` as `0.0000001`.
pub fn num(x: f64) -> String {
    format!("{}", clean(x))
}

/// `n` and its noun, singular or plural as `n` asks: "1 replication", "5 replications".
pub fn count(n: impl Into<u64>, noun: &str) -> String {
    let n = n.into();
    format!("{n} {}", plural(n, noun))
}

/// The noun alone, singular or plural as `n` asks: "shard 1", "shards 0, 2".
pub fn plural(n: impl Into<u64>, noun: &str) -> String {
    match n.into() {
        1 => noun.to_string(),
        _ => format!("{noun}s"),
    }
}

/// A float written as [`num`] writes it, for serde rows (CSV).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Num(pub f64);

impl serde::Serialize for Num {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.collect_str(&clean(self.0))
    }
}

/// A float in the shortest form that reads back to the very same bits: crossings.csv's
/// figures, which crossings.parquet holds as computed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Exact(pub f64);

impl serde::Serialize for Exact {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.collect_str(&self.0)
    }
}

/// `value` as pretty JSON, every float in it to 12 significant digits (see [`clean`]).
pub fn json_text(value: &impl serde::Serialize) -> Result<String> {
    let mut value = serde_json::to_value(value)?;
    clean_json(&mut value);
    Ok(serde_json::to_string_pretty(&value)?)
}

fn clean_json(value: &mut serde_json::Value) {
    use serde_json::Value;
    match value {
        Value::Number(n) if n.is_f64() => {
            if let Some(x) = n
                .as_f64()
                .and_then(|x| serde_json::Number::from_f64(clean(x)))
            {
                *n = x;
            }
        }
        Value::Array(items) => items.iter_mut().for_each(clean_json),
        Value::Object(map) => map.values_mut().for_each(clean_json),
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_output_set_replaces_the_previous_one_whole() {
        let dir = tempfile::tempdir().expect("temp dir");
        let out = dir.path().join("out");
        let set = OutputSet::begin(&out, "--out").expect("begin");
        set.write("crossings.csv", b"1").expect("write");
        set.commit().expect("commit");
        let set = OutputSet::begin(&out, "--out").expect("begin again");
        set.write("summary.json", b"2").expect("write");
        // Not committed yet: the first set is there, whole.
        assert!(out.join("crossings.csv").is_file() && !out.join("summary.json").exists());
        set.commit().expect("commit");
        assert!(!out.join("crossings.csv").exists() && out.join("summary.json").is_file());
        let left: Vec<_> = std::fs::read_dir(dir.path()).expect("list").collect();
        assert_eq!(left.len(), 1, "no staging folder left behind");
    }

    #[test]
    fn a_set_that_is_dropped_leaves_no_trace() {
        let dir = tempfile::tempdir().expect("temp dir");
        let out = dir.path().join("out");
        let set = OutputSet::begin(&out, "--out").expect("begin");
        set.write("crossings.csv", b"1").expect("write");
        let err = set
            .write("notes.txt", b"2")
            .expect_err("not a file of a set");
        assert!(
            err.to_string().contains("`notes.txt` is not among"),
            "{err}"
        );
        drop(set);
        assert_eq!(std::fs::read_dir(dir.path()).expect("list").count(), 0);
    }

    #[test]
    fn a_folder_of_other_files_is_never_replaced() {
        let dir = tempfile::tempdir().expect("temp dir");
        std::fs::write(dir.path().join("thesis.pdf"), b"mine").expect("write");
        let err = OutputSet::begin(dir.path(), "--out")
            .err()
            .expect("refused");
        assert!(err.to_string().contains("thesis.pdf"), "{err}");
    }

    #[test]
    fn one_command_at_a_time_writes_a_folder() {
        let dir = tempfile::tempdir().expect("temp dir");
        let out = dir.path().join("out");
        let first = OutputSet::begin(&out, "--out").expect("begin");
        let err = OutputSet::begin(&out, "--out")
            .err()
            .expect("the second is refused");
        let said = format!("another bumpyield (process {})", std::process::id());
        assert!(err.to_string().contains(&said), "{err}");
        first.commit().expect("commit");
        // Let go with the commit, and the lock file is gone.
        OutputSet::begin(&out, "--out").expect("free again");
        assert!(!dir.path().join(".out.lock").exists());
    }

    #[test]
    fn staging_left_by_a_killed_command_is_removed_by_the_next() {
        let dir = tempfile::tempdir().expect("temp dir");
        let stale = dir.path().join(".out.staging-killed");
        std::fs::create_dir(&stale).expect("stale staging");
        std::fs::write(stale.join("crossings.csv"), b"1").expect("write");
        let other = dir.path().join(".outer.staging-x");
        std::fs::create_dir(&other).expect("another folder's staging");
        let set = OutputSet::begin(&dir.path().join("out"), "--out").expect("begin");
        assert!(!stale.exists(), "stale staging removed");
        assert!(other.exists(), "another target's staging is not this one's");
        drop(set);
    }

    #[test]
    fn dot_and_dot_dot_are_no_folder_names() {
        let dir = tempfile::tempdir().expect("temp dir");
        for name in [".", "..", "./", "../"] {
            let target = dir.path().join("out").join(name);
            let err = OutputSet::begin(&target, "--out")
                .err()
                .expect("refused at once");
            assert!(err.to_string().contains("expected a folder name"), "{err}");
        }
    }

    #[test]
    fn a_new_set_keeps_the_mode_and_group_of_the_folder_it_replaces() {
        use std::os::unix::fs::{MetadataExt, PermissionsExt};
        let dir = tempfile::tempdir().expect("temp dir");
        let out = dir.path().join("out");
        OutputSet::begin(&out, "--out")
            .and_then(OutputSet::commit)
            .expect("first set");
        std::fs::set_permissions(&out, std::fs::Permissions::from_mode(0o710)).expect("chmod");
        let gid = std::fs::metadata(&out).expect("meta").gid();
        OutputSet::begin(&out, "--out")
            .and_then(OutputSet::commit)
            .expect("second set");
        let meta = std::fs::metadata(&out).expect("meta");
        assert_eq!(meta.permissions().mode() & 0o7777, 0o710);
        assert_eq!(meta.gid(), gid);
    }

    #[test]
    fn numbers_serialize_as_they_print() {
        let mut w = csv::Writer::from_writer(Vec::new());
        w.serialize((Num(100.0), Num(0.1), Num(1e-7))).expect("row");
        let text = String::from_utf8(w.into_inner().expect("bytes")).expect("utf-8");
        assert_eq!(text, "100,0.1,0.0000001\n");
        assert_eq!(num(85510.18999999999), "85510.19");
        assert_eq!(num(49.550000000000004), "49.55");
        assert_eq!(num(588.2134567890123), "588.213456789");
        assert_eq!(count(1u32, "replication"), "1 replication");
        assert_eq!(count(5u32, "replication"), "5 replications");
        let noisy = serde_json::json!({"a": [237.39999999999995, 3], "b": "x"});
        let text = json_text(&noisy).expect("json");
        assert!(text.contains("237.4,") && text.contains("3\n"), "{text}");
    }
}
