//! Writing outputs safely.
//!
//! - **Atomically**: every output (results.json, matrix, MCAP, SVG, goldens)
//!   is written to a temporary file beside its destination and renamed over
//!   it when complete, so a run that is killed leaves the previous file or
//!   the new one, never a truncated one. A killed run may leave its
//!   temporary file (`.<name>.<pid>.tmp`, ignored by git) behind.
//! - **One writer per output folder**: [`OutLock`] holds an exclusive OS
//!   lock on `<out>/.lock` for the whole command, so a second run into the
//!   same folder is refused with a clear message instead of interleaving its
//!   files with the first one's. The OS releases the lock when the process
//!   ends, however it ends, so a killed run leaves no stale lock.

use std::fs::File;
use std::io::{self, BufWriter, Read, Seek, Write};
use std::path::{Path, PathBuf};

fn tmp_path(dest: &Path) -> PathBuf {
    let name = dest.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    dest.with_file_name(format!(".{name}.{}.tmp", std::process::id()))
}

fn with_path(path: &Path, e: io::Error) -> io::Error {
    io::Error::new(e.kind(), format!("{}: {e}", path.display()))
}

/// Write `bytes` to `path` atomically (temporary file, then rename).
pub fn write_atomic(path: &Path, bytes: impl AsRef<[u8]>) -> io::Result<()> {
    let mut f = AtomicFile::create(path)?;
    f.write_all(bytes.as_ref()).map_err(|e| with_path(path, e))?;
    f.commit()
}

/// A file written in place of `dest` and renamed over it by [`AtomicFile::commit`];
/// dropped without a commit, it is removed and `dest` is untouched.
pub struct AtomicFile {
    dest: PathBuf,
    tmp: PathBuf,
    file: Option<BufWriter<File>>,
}

impl AtomicFile {
    pub fn create(dest: &Path) -> io::Result<AtomicFile> {
        let tmp = tmp_path(dest);
        let file = File::create(&tmp).map_err(|e| with_path(&tmp, e))?;
        Ok(AtomicFile { dest: dest.to_path_buf(), tmp, file: Some(BufWriter::new(file)) })
    }

    /// Flush and rename over the destination.
    pub fn commit(mut self) -> io::Result<()> {
        let file = self.file.take().expect("committed once");
        file.into_inner().map_err(|e| with_path(&self.tmp, e.into_error()))?;
        std::fs::rename(&self.tmp, &self.dest).map_err(|e| with_path(&self.dest, e))
    }

    fn inner(&mut self) -> &mut BufWriter<File> {
        self.file.as_mut().expect("not committed")
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.inner().write(buf)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.inner().flush()
    }
}

impl Seek for AtomicFile {
    fn seek(&mut self, pos: io::SeekFrom) -> io::Result<u64> {
        self.inner().seek(pos)
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.file.take().is_some() {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// An exclusive lock on an output folder, held until dropped.
#[derive(Debug)]
pub struct OutLock {
    _file: File,
    path: PathBuf,
}

impl OutLock {
    /// Lock `<dir>/.lock` (creating `dir`); refused while another process holds it.
    pub fn acquire(dir: &Path) -> Result<OutLock, String> {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let path = dir.join(".lock");
        let mut file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        match file.try_lock() {
            Ok(()) => {
                file.set_len(0)
                    .and_then(|_| file.write_all(format!("{}\n", std::process::id()).as_bytes()))
                    .map_err(|e| format!("{}: {e}", path.display()))?;
                Ok(OutLock { _file: file, path })
            }
            Err(std::fs::TryLockError::WouldBlock) => {
                let mut holder = String::new();
                let _ = file.read_to_string(&mut holder);
                let who = match holder.trim() {
                    "" => String::new(),
                    pid => format!(" (process {pid})"),
                };
                Err(format!(
                    "{} is in use by another run{who}: wait for it to finish, or give this run its own `--out DIR`",
                    dir.display()
                ))
            }
            Err(std::fs::TryLockError::Error(e)) => Err(format!("{}: cannot lock: {e}", path.display())),
        }
    }

    pub fn path(&self) -> &Path {
        &self.path
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("rns-output-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn an_uncommitted_file_leaves_the_old_one() {
        let d = scratch("atomic");
        let p = d.join("results.json");
        write_atomic(&p, "old").unwrap();
        {
            let mut f = AtomicFile::create(&p).unwrap();
            f.write_all(b"half of the new").unwrap();
            // Dropped without commit, as when a write fails half-way.
        }
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "old");
        assert_eq!(std::fs::read_dir(&d).unwrap().count(), 1, "the temporary file is removed");
        let mut f = AtomicFile::create(&p).unwrap();
        f.write_all(b"new").unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "old", "nothing replaces the file before the commit");
        f.commit().unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "new");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_second_lock_on_the_folder_is_refused_until_the_first_is_dropped() {
        let d = scratch("lock");
        let first = OutLock::acquire(&d).unwrap();
        let e = OutLock::acquire(&d).unwrap_err();
        assert!(e.contains("in use by another run") && e.contains(&std::process::id().to_string()), "{e}");
        drop(first);
        OutLock::acquire(&d).unwrap();
        let _ = std::fs::remove_dir_all(&d);
    }
}
