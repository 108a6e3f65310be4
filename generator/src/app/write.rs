//! Writing generated files: the one place that touches the output folders.
//!
//! A command's files are all new or all old. [`write_files`] first writes
//! every file in full into a staging folder inside the target
//! (`.gantrycomp-staging`, so that every move is a rename on one file
//! system), then moves them into place; a file it replaces and a file of its
//! previous run that it no longer writes go to the staging folder first, so
//! that a failure on the way (a full disk, a read-only subfolder, a file
//! where a folder must go) puts every old file back and removes the new
//! ones. Nothing is moved before every file is complete.
//!
//! Which files a command wrote is recorded in the folder's manifest
//! ([`MANIFEST`]: one `command path` line per file, sorted). The next run of
//! the same command removes the files of the manifest that it no longer
//! writes, so stale outputs (a fill function of a table the plan no longer
//! has) never survive; a file that no manifest lists was not written by
//! gantrycomp and is never touched. Several commands may share a folder:
//! each only removes its own files.

use crate::backend::OutputFile;
use crate::core::error::{Error, Result};
use std::collections::{BTreeMap, BTreeSet};
use std::fmt;
use std::path::{Path, PathBuf};

/// Name of the manifest in an output folder.
pub const MANIFEST: &str = ".gantrycomp-manifest";
/// Name of the staging folder inside an output folder while files are written.
pub const STAGING: &str = ".gantrycomp-staging";
/// Name of the lock file inside an output folder while a command writes
/// there (removed at the end; a run that was killed leaves it unlocked,
/// and the next run takes it).
pub const LOCK: &str = ".gantrycomp-lock";

const MANIFEST_HEADER: &str = "\
# Files that gantrycomp commands wrote in this folder, one `command path` per line.
# The next run of a command replaces its files and removes those it no longer
# writes; files not listed here are never touched.
";

/// Files written to a folder.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Written {
    /// How many files.
    pub files: usize,
    /// The folder.
    pub dir: PathBuf,
    /// Files of the command's previous run that it no longer writes, removed.
    pub removed: Vec<String>,
    /// Entries of the manifest that it no longer writes but that are not
    /// regular files inside the folder (a symbolic link on the way, a FIFO):
    /// left alone, each with the reason.
    pub refused: Vec<String>,
}

impl fmt::Display for Written {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "wrote {} files to {}", self.files, self.dir.display())?;
        if !self.removed.is_empty() {
            write!(
                f,
                " (removed {} stale: {})",
                self.removed.len(),
                self.removed.join(", ")
            )?;
        }
        if !self.refused.is_empty() {
            write!(
                f,
                " (left {} manifest entries alone, not regular files inside the folder: {})",
                self.refused.len(),
                self.refused.join(", ")
            )?;
        }
        Ok(())
    }
}

/// How [`write_files`] treats what is already in the folder.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct WriteOptions {
    /// Replace regular files at the outputs' paths that no manifest lists
    /// (files gantrycomp did not write; without it they are an error).
    pub force: bool,
}

/// Write the files of `command` (`generate`, `simulate`, `report`) under
/// `dir`, all or none, and remove the files of its previous run there that
/// it no longer writes (module documentation). A regular file at an
/// output's path that no manifest lists is an error naming it unless
/// `options.force`. The folder is locked ([`LOCK`]) for the whole run: a
/// second run into it meanwhile is an error saying so.
pub fn write_files(
    dir: &Path,
    command: &str,
    files: &[OutputFile],
    options: WriteOptions,
) -> Result<Written> {
    let new: BTreeSet<&str> = files.iter().map(|f| f.path.as_str()).collect();
    check_paths(dir, files)?;
    if new.len() != files.len() {
        return Err(io_error(dir, "two outputs have the same path"));
    }
    if dir.exists() && !dir.is_dir() {
        return Err(io_error(
            dir,
            "is a file, not a folder: cannot write the outputs there",
        ));
    }
    let mut created = Vec::new();
    create_dirs(dir, &mut created)?;
    let result = match Lock::acquire(dir) {
        Ok(lock) => {
            let r = write_locked(dir, command, files, &new, options);
            lock.release();
            r
        }
        Err(e) => Err(e),
    };
    if result.is_err() {
        for d in created.iter().rev() {
            let _ = std::fs::remove_dir(d);
        }
    }
    result
}

/// [`write_files`] with the folder existing and locked.
fn write_locked(
    dir: &Path,
    command: &str,
    files: &[OutputFile],
    new: &BTreeSet<&str>,
    options: WriteOptions,
) -> Result<Written> {
    let mut manifest = Manifest::read(dir)?;
    // A manifest is only text in the folder: whoever can write there can
    // make it name anything. A stale entry is removed only when it is a
    // regular file reached through real folders inside `dir`; a symbolic
    // link anywhere on its way (or at its end), a FIFO or a device is left
    // alone, so the clean-up can never delete outside the folder.
    let mut stale = Vec::new();
    let mut refused = Vec::new();
    for p in manifest.of(command) {
        if new.contains(p.as_str()) {
            continue;
        }
        match entry_kind(dir, &p) {
            Entry::Regular => stale.push(p),
            Entry::Missing => {}
            other => refused.push(format!("{p} ({})", other.why())),
        }
    }
    // Every conflict is found before anything is written.
    for f in files {
        check_target(dir, &f.path, &stale)?;
    }
    if !options.force {
        check_unlisted(dir, files, &manifest)?;
    }
    let staging = dir.join(STAGING);
    // A staging folder of a run that was killed (the lock says no run is
    // using it): ours by its name.
    if staging.exists() {
        remove_dir_all(&staging)?;
    }
    let result = stage_and_commit(dir, &staging, command, files, &stale, &mut manifest);
    let cleanup = remove_dir_all(&staging);
    result?;
    cleanup?;
    for p in &stale {
        prune_empty_parents(dir, p);
    }
    Ok(Written {
        files: files.len(),
        dir: dir.to_path_buf(),
        removed: stale,
        refused,
    })
}

/// What a relative path of the folder leads to, without following any
/// symbolic link.
#[derive(Debug, PartialEq, Eq)]
enum Entry {
    /// A regular file, every folder on the way a real folder inside `dir`.
    Regular,
    /// Nothing there (or a part of the way is missing).
    Missing,
    /// A symbolic link on the way or at the end (that part of the path).
    Link(String),
    /// A folder at the end, or a file where a folder of the way must be.
    Folder(String),
    /// A FIFO, device or socket on the way or at the end, or a part that
    /// cannot be looked at (that part, and why).
    Special(String),
}

impl Entry {
    /// Why the clean-up leaves it alone (for entries other than
    /// `Regular` and `Missing`).
    fn why(&self) -> String {
        match self {
            Entry::Regular | Entry::Missing => String::new(),
            Entry::Link(p) => format!("`{p}` is a symbolic link"),
            Entry::Folder(p) => format!("`{p}` is a folder or a file where a folder must be"),
            Entry::Special(p) => format!("`{p}` is not a regular file"),
        }
    }
}

/// The kind of `dir/rel`, each part looked at with `symlink_metadata` so
/// that no link is followed.
fn entry_kind(dir: &Path, rel: &str) -> Entry {
    let parts: Vec<&str> = rel.split('/').collect();
    let mut p = dir.to_path_buf();
    for (i, part) in parts.iter().enumerate() {
        p.push(part);
        let prefix = || parts[..=i].join("/");
        let meta = match std::fs::symlink_metadata(&p) {
            Ok(m) => m,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Entry::Missing,
            Err(e) => return Entry::Special(format!("{}: {e}", prefix())),
        };
        let ft = meta.file_type();
        let last = i + 1 == parts.len();
        if ft.is_symlink() {
            return Entry::Link(prefix());
        }
        match (last, ft.is_file(), ft.is_dir()) {
            (true, true, _) => return Entry::Regular,
            (_, _, true) if !last => {}
            (_, true, _) | (_, _, true) => return Entry::Folder(prefix()),
            _ => return Entry::Special(prefix()),
        }
    }
    Entry::Missing
}

/// The exclusive lock of an output folder: an OS lock (`flock`, or
/// `LockFileEx` on Windows) on [`LOCK`] inside it, which the system
/// releases when the process ends however it ends, so a killed run never
/// leaves the folder locked.
struct Lock {
    file: std::fs::File,
    path: PathBuf,
}

impl Lock {
    /// Lock `dir` (which exists), or an error saying that another run is
    /// writing there. A run that ends removes the file while it still
    /// holds the lock, so the lock taken here counts only if the path
    /// still names the file locked; else the path is opened again.
    fn acquire(dir: &Path) -> Result<Lock> {
        let path = dir.join(LOCK);
        for _ in 0..64 {
            if let Ok(m) = std::fs::symlink_metadata(&path) {
                if !m.file_type().is_file() {
                    return Err(io_error(
                        &path,
                        "the lock file of the output folder is not a regular file (a symbolic \
                         link?): remove it",
                    ));
                }
            }
            let file = std::fs::OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .open(&path)
                .map_err(|source| Error::Io {
                    path: path.clone(),
                    source,
                })?;
            match file.try_lock() {
                Ok(()) => {}
                Err(std::fs::TryLockError::WouldBlock) => return Err(busy(dir)),
                Err(std::fs::TryLockError::Error(source)) => {
                    return Err(Error::Io { path, source })
                }
            }
            if same_file(&file, &path) {
                return Ok(Lock { file, path });
            }
        }
        Err(busy(dir))
    }

    /// Remove the lock file, then unlock it (closing it).
    fn release(self) {
        let _ = std::fs::remove_file(&self.path);
        drop(self.file);
    }
}

/// Whether `path` (not followed) is the file `file` has open.
#[cfg(unix)]
fn same_file(file: &std::fs::File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (file.metadata(), std::fs::symlink_metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

/// Whether `path` is the file `file` has open: on Windows an open file
/// cannot be removed under another process's handle, so it still is when
/// it exists.
#[cfg(not(unix))]
fn same_file(_file: &std::fs::File, path: &Path) -> bool {
    std::fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_file())
}

fn busy(dir: &Path) -> Error {
    io_error(
        dir,
        &format!(
            "another gantrycomp run is writing to this folder now (it holds {LOCK}): nothing was \
             written; run again when it has finished, or write to another --out folder"
        ),
    )
}

/// Write one file (its folder must exist), never replacing what is at the
/// path by something else. Nothing there or a regular file: written in
/// full to a temporary file beside it, then renamed over it, so that it is
/// never half-written. A symbolic link: the same for the file it leads to
/// (the link stays). A FIFO or a character device (`/dev/stdout`, a pipe
/// to a viewer): written into. A folder, a block device, a socket or a
/// link that leads nowhere: an error, nothing written.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    if name.is_empty() {
        return Err(io_error(path, "is a folder, not a file"));
    }
    let link = match std::fs::symlink_metadata(path) {
        Ok(m) => m.file_type().is_symlink(),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return write_replacing(path, bytes, None)
        }
        Err(source) => {
            return Err(Error::Io {
                path: path.to_path_buf(),
                source,
            })
        }
    };
    // What the path leads to (through any links).
    let meta = std::fs::metadata(path).map_err(|e| {
        io_error(
            path,
            &format!("is a symbolic link that leads nowhere ({e}): not written; remove the link or write to its target"),
        )
    })?;
    let ft = meta.file_type();
    if ft.is_file() {
        // The rename must replace the target, not the link.
        let target = if link {
            std::fs::canonicalize(path).map_err(|source| Error::Io {
                path: path.to_path_buf(),
                source,
            })?
        } else {
            path.to_path_buf()
        };
        return write_replacing(&target, bytes, Some(meta.permissions()));
    }
    if ft.is_dir() {
        return Err(io_error(path, "is a folder, not a file"));
    }
    if writable_in_place(&ft) {
        return write_into(path, bytes);
    }
    Err(io_error(
        path,
        "is a block device or a socket, not a file: not written (gantrycomp writes regular \
         files, FIFOs and character devices)",
    ))
}

/// FIFOs and character devices take the bytes as a stream.
#[cfg(unix)]
fn writable_in_place(ft: &std::fs::FileType) -> bool {
    use std::os::unix::fs::FileTypeExt;
    ft.is_fifo() || ft.is_char_device()
}

#[cfg(not(unix))]
fn writable_in_place(_ft: &std::fs::FileType) -> bool {
    false
}

/// Write `bytes` into the FIFO or device at `path` (opened, never created
/// or replaced).
fn write_into(path: &Path, bytes: &[u8]) -> Result<()> {
    use std::io::Write;
    let err = |source| Error::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .open(path)
        .map_err(err)?;
    f.write_all(bytes).map_err(err)?;
    f.flush().map_err(err)
}

/// Write `path` (a regular file or nothing, not a link) through a temporary
/// file beside it, renamed over it; the old file's permissions kept.
fn write_replacing(
    path: &Path,
    bytes: &[u8],
    permissions: Option<std::fs::Permissions>,
) -> Result<()> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.gantrycomp-tmp"));
    let err = |source| Error::Io {
        path: path.to_path_buf(),
        source,
    };
    // A temporary file of a run that was killed (or a link someone put
    // there): removed, never written through.
    match std::fs::remove_file(&tmp) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(err(e)),
        _ => {}
    }
    let written = (|| {
        use std::io::Write;
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)
            .map_err(err)?;
        f.write_all(bytes).map_err(err)?;
        if let Some(p) = permissions {
            f.set_permissions(p).map_err(err)?;
        }
        Ok(())
    })();
    let renamed = written.and_then(|()| rename(&tmp, path));
    if renamed.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    renamed
}

/// Stage every file, then move the stale and replaced files out and the new
/// ones in; on an error every move is undone in reverse order.
fn stage_and_commit(
    dir: &Path,
    staging: &Path,
    command: &str,
    files: &[OutputFile],
    stale: &[String],
    manifest: &mut Manifest,
) -> Result<()> {
    let (new_dir, old_dir) = (staging.join("new"), staging.join("old"));
    let mut scratch = Vec::new();
    for f in files {
        let p = new_dir.join(&f.path);
        create_parent(&p, &mut scratch)?;
        std::fs::write(&p, &f.bytes).map_err(|source| Error::Io {
            path: dir.join(&f.path),
            source,
        })?;
    }
    manifest.set(command, files.iter().map(|f| f.path.clone()).collect());
    let manifest_text = manifest.to_text();
    std::fs::write(new_dir.join(MANIFEST), &manifest_text).map_err(|source| Error::Io {
        path: dir.join(MANIFEST),
        source,
    })?;
    let mut moves: Vec<(PathBuf, PathBuf)> = Vec::new();
    let mut created = Vec::new();
    let mut commit = || -> Result<()> {
        let mut move_file = |from: PathBuf, to: PathBuf, created: &mut Vec<PathBuf>| {
            create_parent(&to, created)?;
            rename(&from, &to)?;
            moves.push((from, to));
            Ok::<(), Error>(())
        };
        for p in stale {
            move_file(dir.join(p), old_dir.join(p), &mut scratch)?;
        }
        let targets = files
            .iter()
            .map(|f| f.path.as_str())
            .chain(std::iter::once(MANIFEST));
        for p in targets {
            let target = dir.join(p);
            if entry_kind(dir, p) == Entry::Regular {
                move_file(target.clone(), old_dir.join(p), &mut scratch)?;
            }
            move_file(new_dir.join(p), target, &mut created)?;
        }
        Ok(())
    };
    let result = commit();
    if result.is_err() {
        for (from, to) in moves.iter().rev() {
            let _ = std::fs::rename(to, from);
        }
        for d in created.iter().rev() {
            let _ = std::fs::remove_dir(d);
        }
    }
    result
}

/// No output replaces a regular file that no manifest of the folder lists:
/// such a file was not written by gantrycomp (a user's notes, a plan
/// edited by hand), and the contract leaves those alone. All of them are
/// named; nothing is written.
fn check_unlisted(dir: &Path, files: &[OutputFile], manifest: &Manifest) -> Result<()> {
    let unlisted: Vec<&str> = files
        .iter()
        .map(|f| f.path.as_str())
        .filter(|p| entry_kind(dir, p) == Entry::Regular && !manifest.lists(p))
        .collect();
    if unlisted.is_empty() {
        return Ok(());
    }
    let shown: Vec<&str> = unlisted.iter().take(8).copied().collect();
    Err(io_error(
        dir,
        &format!(
            "{} file{} here that no {MANIFEST} lists (not written by gantrycomp) would be \
             overwritten: {}{}; nothing was written. Move {} away, or pass --force to replace {}",
            unlisted.len(),
            if unlisted.len() == 1 { "" } else { "s" },
            shown.join(", "),
            if unlisted.len() > shown.len() {
                ", …"
            } else {
                ""
            },
            if unlisted.len() == 1 { "it" } else { "them" },
            if unlisted.len() == 1 { "it" } else { "them" },
        ),
    ))
}

/// Output paths: relative, `/`-separated names of letters, digits, `_`,
/// `-` and `.` (not starting with a dot), unique even where file systems
/// ignore case.
fn check_paths(dir: &Path, files: &[OutputFile]) -> Result<()> {
    let mut folded: BTreeMap<String, &str> = BTreeMap::new();
    for f in files {
        let ok = !f.path.is_empty()
            && f.path.split('/').all(|part| {
                !part.is_empty()
                    && !part.starts_with('.')
                    && part.len() <= 128
                    && part
                        .bytes()
                        .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'_' | b'-' | b'.'))
            });
        if !ok {
            return Err(io_error(
                dir,
                &format!(
                    "output file name `{}` is not a safe file name (letters, digits, `_`, `-`, \
                     `.`, not starting with a dot, at most 128 characters per part)",
                    f.path
                ),
            ));
        }
        if let Some(other) = folded.insert(f.path.to_ascii_lowercase(), &f.path) {
            return Err(io_error(
                dir,
                &format!(
                    "output files `{other}` and `{}` differ only in case (one file on Windows \
                     and macOS)",
                    f.path
                ),
            ));
        }
    }
    Ok(())
}

/// The target of `rel` can take a file: not a folder, and no part of its
/// folder is a file (unless that file is a stale output about to go).
fn check_target(dir: &Path, rel: &str, stale: &[String]) -> Result<()> {
    let target = dir.join(rel);
    if target.is_dir() {
        return Err(io_error(
            &target,
            "is a folder: cannot write the output file there (nothing was written)",
        ));
    }
    // An output goes only into real folders inside `dir` and replaces only a
    // regular file: through a link, the old file moved aside and removed
    // would be one outside the folder.
    if let e @ (Entry::Link(_) | Entry::Special(_)) = entry_kind(dir, rel) {
        return Err(io_error(
            &target,
            &format!(
                "cannot write the output file there: {}; gantrycomp writes only regular files \
                 in real folders inside the output folder (nothing was written)",
                e.why()
            ),
        ));
    }
    let mut prefix = String::new();
    let parts: Vec<&str> = rel.split('/').collect();
    for part in &parts[..parts.len().saturating_sub(1)] {
        if !prefix.is_empty() {
            prefix.push('/');
        }
        prefix.push_str(part);
        let p = dir.join(&prefix);
        if p.exists() && !p.is_dir() && !stale.contains(&prefix) {
            return Err(io_error(
                &p,
                &format!("is a file where the folder of {rel} must go (nothing was written)"),
            ));
        }
    }
    Ok(())
}

/// The manifest of a folder: the files of each command.
#[derive(Debug, Default)]
struct Manifest {
    entries: BTreeMap<String, BTreeSet<String>>,
}

impl Manifest {
    /// The manifest of `dir` (empty when there is none). Lines that do not
    /// name a safe relative path are ignored: a manifest never leads to a
    /// file outside the folder.
    fn read(dir: &Path) -> Result<Manifest> {
        let path = dir.join(MANIFEST);
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Manifest::default()),
            Err(source) => return Err(Error::Io { path, source }),
        };
        let mut m = Manifest::default();
        for line in text.lines().map(str::trim) {
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let Some((command, rel)) = line.split_once(' ') else {
                continue;
            };
            let safe = rel
                .split('/')
                .all(|p| !p.is_empty() && p != "." && p != ".." && !p.contains('\\'))
                && !rel.starts_with('/');
            if safe {
                m.entries
                    .entry(command.to_string())
                    .or_default()
                    .insert(rel.to_string());
            }
        }
        Ok(m)
    }

    /// Whether any command's entries hold `rel`.
    fn lists(&self, rel: &str) -> bool {
        self.entries.values().any(|s| s.contains(rel))
    }

    fn of(&self, command: &str) -> Vec<String> {
        self.entries
            .get(command)
            .map(|s| s.iter().cloned().collect())
            .unwrap_or_default()
    }

    /// `command` now owns `files`; another command's claim on one of them ends.
    fn set(&mut self, command: &str, files: BTreeSet<String>) {
        for (c, set) in self.entries.iter_mut() {
            if c != command {
                set.retain(|p| !files.contains(p));
            }
        }
        self.entries.insert(command.to_string(), files);
        self.entries.retain(|_, s| !s.is_empty());
    }

    fn to_text(&self) -> String {
        let mut s = MANIFEST_HEADER.to_string();
        for (command, files) in &self.entries {
            for f in files {
                s.push_str(command);
                s.push(' ');
                s.push_str(f);
                s.push('\n');
            }
        }
        s
    }
}

/// Remove the folders of `rel` under `dir` that are empty now, deepest first.
fn prune_empty_parents(dir: &Path, rel: &str) {
    let mut p = Path::new(rel).parent();
    while let Some(parent) = p.filter(|p| !p.as_os_str().is_empty()) {
        if std::fs::remove_dir(dir.join(parent)).is_err() {
            break;
        }
        p = parent.parent();
    }
}

fn create_parent(path: &Path, created: &mut Vec<PathBuf>) -> Result<()> {
    match path.parent() {
        Some(parent) => create_dirs(parent, created),
        None => Ok(()),
    }
}

/// `create_dir_all`, remembering the folders it made (to remove them again).
fn create_dirs(dir: &Path, created: &mut Vec<PathBuf>) -> Result<()> {
    let mut missing = Vec::new();
    let mut p = Some(dir);
    while let Some(d) = p.filter(|d| !d.as_os_str().is_empty() && !d.exists()) {
        missing.push(d.to_path_buf());
        p = d.parent();
    }
    for d in missing.into_iter().rev() {
        match std::fs::create_dir(&d) {
            Ok(()) => created.push(d),
            // Made meanwhile by another run: a folder is what is wanted.
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && d.is_dir() => {}
            Err(source) => return Err(Error::Io { path: d, source }),
        }
    }
    Ok(())
}

fn rename(from: &Path, to: &Path) -> Result<()> {
    std::fs::rename(from, to).map_err(|source| Error::Io {
        path: to.to_path_buf(),
        source,
    })
}

fn remove_dir_all(dir: &Path) -> Result<()> {
    match std::fs::remove_dir_all(dir) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(source) => Err(Error::Io {
            path: dir.to_path_buf(),
            source,
        }),
    }
}

fn io_error(path: &Path, message: &str) -> Error {
    Error::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(message.to_string()),
    }
}
