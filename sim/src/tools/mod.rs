//! Host tools on labelled frames: dataset loading ([`images`]), training ([`train`]), the paper's
//! evaluation ([`eval`]) and detection on image files ([`detect`]).
//!
//! These run on a PC with `std` and floats; the detector they drive is `goji-core`, integer-only.
//! Every error names the file it concerns, so a grower with a folder of hand-labelled photos can
//! find the one that is broken.

pub mod calibration;
pub mod detect;
pub mod eval;
pub mod images;
pub mod photometric;
pub mod plot;
pub mod train;

// Its own file so the fuzz crate can compile the loaders ([`images`] and this) without the rest of
// the simulator.
mod error;
pub use error::ToolError;

use std::path::{Path, PathBuf};

/// Writes `bytes` to `path` atomically: a temporary file in the same folder, flushed, then
/// renamed over `path`, so a reader never sees a half-written file (and an interrupted run leaves
/// the old file intact).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ToolError> {
    write_atomic_io(path, bytes).map_err(|e| ToolError::io(path, e))
}

/// [`write_atomic`] with the system's error, for writers outside the tools (the simulator's
/// dataset export, `goji sweep --json`).
pub fn write_atomic_io(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .ok_or_else(|| std::io::Error::new(std::io::ErrorKind::InvalidInput, "not a file name"))?;
    // Unique per process and call, so threads writing side by side never share a temporary.
    static SEQ: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let seq = SEQ.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(format!(".tmp{}-{seq}", std::process::id()));
    let tmp = dir.join(tmp_name);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}
