//! The edges that write results: timeseries CSV, JSON summary. They see only observations
//! and outcomes, never the integrator.

pub mod clock;
pub mod geometry;
pub mod lock;
pub mod run_dir;
pub mod summary;
pub mod timeseries;

use std::io::Write;
use std::path::Path;

/// Write a file so that readers see either the old or the new content, never a torn one, and
/// the new content is on the disk before it replaces the old (it survives a crash of the
/// machine).
pub fn atomic_write(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    replace(path, bytes, true)
}

/// [`atomic_write`] without waiting for the disk: a reader, and a run that stops or fails
/// partway, still see the old content or the new whole, but a crash of the machine itself
/// may lose the last ones. For the VTK snapshots, which nothing resumes from: the two
/// `fsync`s of a snapshot took 1-10 ms on this project's machine, more than the formatting of
/// a 100-tether sail's 1,700 nodes (BENCHMARKS.md, "Large sails").
pub fn replace_unsynced(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    replace(path, bytes, false)
}

fn replace(path: &Path, bytes: &[u8], sync: bool) -> std::io::Result<()> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("out");
    let tmp = dir.join(format!(".{name}.tmp"));
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        if sync {
            f.sync_all()?;
        }
    }
    std::fs::rename(&tmp, path)
}
