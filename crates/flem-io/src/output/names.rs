//! Names and paths shared by the writer, the reader and the XDMF index.

use std::path::{Path, PathBuf};

/// `frames/NNNNNN` (no leading `/`).
pub(crate) fn frame_group_path(index: u64) -> String {
    format!("frames/{index:06}")
}

/// A dataset or attribute name: ASCII letters, digits, `_` and `-`, starting
/// with a letter or `_`, at most 64 bytes.
pub(crate) fn valid_name(name: &str) -> bool {
    let mut chars = name.chars();
    match chars.next() {
        Some(c) if c.is_ascii_alphabetic() || c == '_' => {}
        _ => return false,
    }
    name.len() <= 64 && chars.all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

/// `<path>.tmp` (the extension is appended, not replaced).
pub(crate) fn tmp_path(path: &Path) -> PathBuf {
    let mut name = path.as_os_str().to_os_string();
    name.push(".tmp");
    PathBuf::from(name)
}
