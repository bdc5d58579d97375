//! Reading user files safely: regular files only, under a size cap, decoded as text.
//!
//! Every file gemfire reads on a user's behalf (sequences, meshes, GemCAD designs, EXR
//! frames, statistics) goes through here, so that a FIFO, a device such as `/dev/zero` or a
//! directory is refused at once instead of being read until memory runs out, and a file
//! larger than its kind can sensibly be is refused before it is read. The check is made on
//! the opened handle (`fstat`), not on the path, so a file swapped for a FIFO between a
//! check and the read cannot slip through.

use std::fs::File;
use std::io::Read;
use std::path::Path;

/// Largest sequence file read, bytes.
pub const MAX_SEQUENCE_BYTES: u64 = 16 << 20;
/// Largest mesh (OBJ) or design (`.asc`) file read, bytes.
pub const MAX_MESH_BYTES: u64 = 256 << 20;
/// Largest statistics file read, bytes.
pub const MAX_STATS_BYTES: u64 = 256 << 20;
/// Largest EXR frame read, bytes (a 32768² frame of eight float channels is 32 GiB
/// uncompressed; real frames are far smaller).
pub const MAX_EXR_BYTES: u64 = 4 << 30;

/// Largest environment map (EXR) read, bytes.
pub const MAX_ENVIRONMENT_BYTES: u64 = 1 << 30;

/// Why a file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    /// Opening or reading failed.
    #[error("{0}")]
    Io(#[from] std::io::Error),
    /// Not a regular file.
    #[error("is {0}, not a regular file")]
    NotRegular(&'static str),
    /// Larger than the cap.
    #[error("is {size} bytes, more than the {cap} a {kind} may have")]
    TooLarge {
        /// The file's size.
        size: u64,
        /// The cap.
        cap: u64,
        /// What kind of file.
        kind: &'static str,
    },
    /// Not UTF-8 text.
    #[error("is not UTF-8 text (byte {0})")]
    NotUtf8(usize),
}

/// What `metadata` describes, when it is not a regular file.
fn kind_of(meta: &std::fs::Metadata) -> Option<&'static str> {
    use std::os::unix::fs::FileTypeExt;
    let t = meta.file_type();
    if t.is_file() {
        None
    } else if t.is_dir() {
        Some("a directory")
    } else if t.is_fifo() {
        Some("a FIFO")
    } else if t.is_char_device() || t.is_block_device() {
        Some("a device")
    } else if t.is_socket() {
        Some("a socket")
    } else {
        Some("not a file")
    }
}

/// Opens `path` for reading if it is a regular file of at most `cap` bytes. Opening a FIFO
/// for reading would block until a writer appears, so the path is checked first (without
/// following the open) and the opened handle is checked again.
pub fn open_regular(path: &Path, cap: u64, kind: &'static str) -> Result<File, InputError> {
    if let Some(k) = kind_of(&std::fs::metadata(path)?) {
        return Err(InputError::NotRegular(k));
    }
    let f = open_nonblocking(path)?;
    let meta = f.metadata()?;
    if let Some(k) = kind_of(&meta) {
        return Err(InputError::NotRegular(k));
    }
    if meta.len() > cap {
        return Err(InputError::TooLarge {
            size: meta.len(),
            cap,
            kind,
        });
    }
    Ok(f)
}

/// Opens with `O_NONBLOCK`, so that a path swapped for a FIFO after the check does not
/// block the open; regular files ignore the flag.
fn open_nonblocking(path: &Path) -> std::io::Result<File> {
    use std::os::unix::fs::OpenOptionsExt;
    const O_NONBLOCK: i32 = 0o4000;
    std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(O_NONBLOCK)
        .open(path)
}

/// Reads a regular file of at most `cap` bytes. The read itself is bounded too, in case
/// the file grows while it is read.
pub fn read_regular(path: &Path, cap: u64, kind: &'static str) -> Result<Vec<u8>, InputError> {
    let f = open_regular(path, cap, kind)?;
    let mut bytes = Vec::new();
    f.take(cap + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > cap {
        return Err(InputError::TooLarge {
            size: bytes.len() as u64,
            cap,
            kind,
        });
    }
    Ok(bytes)
}

/// Reads a regular text file of at most `cap` bytes as UTF-8, dropping a leading
/// byte-order mark.
pub fn read_text(path: &Path, cap: u64, kind: &'static str) -> Result<String, InputError> {
    let bytes = read_regular(path, cap, kind)?;
    let text =
        String::from_utf8(bytes).map_err(|e| InputError::NotUtf8(e.utf8_error().valid_up_to()))?;
    Ok(match text.strip_prefix('\u{feff}') {
        Some(rest) => rest.to_string(),
        None => text,
    })
}
