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

/// Write a file so that readers see either the old or the new content, never a torn one.
pub fn atomic_write(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("out");
    let tmp = dir.join(format!(".{name}.tmp"));
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path)
}
