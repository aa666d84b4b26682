//! Outputs that a killed run cannot leave half-written, and one run per
//! output folder.
//!
//! Every output (results.json, matrix.md, junit.xml, an MCAP, an SVG, a
//! golden) is written to a temporary file beside its target
//! (`.<name>.tmp-<pid>`, same folder, so the same file system) and renamed
//! over it when complete: `rename(2)` replaces the target in one step, so a
//! reader sees the old file or the new one, never a truncated one. A run
//! killed mid-write leaves at most a `.tmp-` file, which the next write of
//! the same target replaces.
//!
//! [`OutLock`] keeps two runs out of one `--out` folder: the first creates
//! `<out>/.lock` (with its process id) exclusively, a second is refused with
//! a message naming the first. A lock whose process is gone (a killed run)
//! is taken over.

use std::io::Write;
use std::path::{Path, PathBuf};

/// The temporary file beside `target` for this process.
fn temp_path(target: &Path) -> PathBuf {
    let name = target.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    target.with_file_name(format!(".{name}.tmp-{}", std::process::id()))
}

/// Write `bytes` to `target` atomically (temporary file, then rename).
pub fn write(target: &Path, bytes: impl AsRef<[u8]>) -> std::io::Result<()> {
    write_with(target, |f| f.write_all(bytes.as_ref()))
}

/// Write `target` atomically through `fill`, which gets a buffered writer
/// of the temporary file. On any error the target is left as it was.
pub fn write_with<F>(target: &Path, fill: F) -> std::io::Result<()>
where
    F: FnOnce(&mut std::io::BufWriter<std::fs::File>) -> std::io::Result<()>,
{
    let tmp = temp_path(target);
    let result = (|| {
        let mut w = std::io::BufWriter::new(std::fs::File::create(&tmp)?);
        fill(&mut w)?;
        let f = w.into_inner().map_err(|e| e.into_error())?;
        f.sync_all()?;
        std::fs::rename(&tmp, target)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// `<out>/.lock`, held while a run writes into `out`; removed on drop.
#[derive(Debug)]
pub struct OutLock {
    path: PathBuf,
}

impl OutLock {
    /// Create `out` if needed and take its lock, or say which run holds it.
    pub fn acquire(out: &Path) -> Result<OutLock, String> {
        std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
        let path = out.join(".lock");
        for _ in 0..2 {
            match std::fs::OpenOptions::new().write(true).create_new(true).open(&path) {
                Ok(mut f) => {
                    let _ = writeln!(f, "{}", std::process::id());
                    return Ok(OutLock { path });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let holder = std::fs::read_to_string(&path).ok().and_then(|s| s.trim().parse::<u32>().ok());
                    match holder {
                        Some(pid) if process_alive(pid) => {
                            return Err(format!(
                            "{}: another run (process {pid}) is writing into {}; wait for it or give another `--out`",
                            path.display(),
                            out.display()
                        ))
                        }
                        // A killed run's lock (or one being written this instant: retry once).
                        _ => {
                            let _ = std::fs::remove_file(&path);
                        }
                    }
                }
                Err(e) => return Err(format!("{}: {e}", path.display())),
            }
        }
        Err(format!("{}: cannot take the lock of {}", path.display(), out.display()))
    }
}

impl Drop for OutLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// Whether process `pid` exists (Linux: `/proc/<pid>`; elsewhere assume it does).
fn process_alive(pid: u32) -> bool {
    if pid == std::process::id() {
        return true;
    }
    if Path::new("/proc/self").exists() {
        Path::new(&format!("/proc/{pid}")).exists()
    } else {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("rns-atomic-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn a_failed_write_leaves_the_old_file_and_no_temporary() {
        let d = dir("write");
        let target = d.join("results.json");
        write(&target, "old").unwrap();
        let e = write_with(&target, |w| {
            w.write_all(b"half of the new")?;
            Err(std::io::Error::other("killed"))
        });
        assert!(e.is_err());
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "old", "the target is untouched");
        let left: Vec<_> = std::fs::read_dir(&d).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(left, [std::ffi::OsString::from("results.json")], "no temporary file is left");
        write(&target, "new").unwrap();
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "new");
        let _ = std::fs::remove_dir_all(d);
    }

    #[test]
    fn a_second_run_into_the_same_out_is_refused_until_the_first_ends() {
        let d = dir("lock");
        let first = OutLock::acquire(&d).unwrap();
        let e = OutLock::acquire(&d).unwrap_err();
        assert!(e.contains("another run") && e.contains(&std::process::id().to_string()), "{e}");
        drop(first);
        let again = OutLock::acquire(&d).expect("free after the first run ends");
        drop(again);
        // A killed run's lock (a process that no longer exists) is taken over.
        std::fs::write(d.join(".lock"), format!("{}\n", u32::MAX - 1)).unwrap();
        assert!(Path::new("/proc/self").exists(), "the test runs where liveness can be checked");
        let taken = OutLock::acquire(&d);
        assert!(taken.is_ok(), "{taken:?}");
        drop(taken);
        let _ = std::fs::remove_dir_all(d);
    }
}
