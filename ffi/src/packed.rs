//! Packed tree files (`.ftree`) through the C ABI: open in place, save.

use std::ffi::c_char;

use fragtex_core::packed;

use crate::error::FragtexStatus;
use crate::panic::guard;
use crate::ptr::{clear_out, path_arg};
use crate::tree::{FragtexTree, emit, query, texture_ref};

/// Open a packed tree file (`.ftree`, written by `fragtex pack` or
/// `fragtex_tree_save_packed`) in place: the file is memory-mapped read-only
/// and validated (header and section checksums, the tree's structure and
/// means, the prefix tables recomputed and compared) before use, then
/// lookups read the tree and tables where they lie, so only the pages a
/// lookup touches become resident and processes opening one file share its
/// page cache. The file must not be modified or truncated while
/// the tree is alive. A missing file gives `FRAGTEX_ERR_IO`; a truncated,
/// corrupt or crafted one `FRAGTEX_ERR_DECODE` with the reason in
/// `fragtex_last_error()`. (`fragtex_tree_from_file` also opens `.ftree`
/// files this way.) On failure `*out_tree` is set to NULL.
///
/// # Safety
/// `path` NULL or a NUL-terminated string; `out_tree` NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_tree_open_packed(
    path: *const c_char,
    out_tree: *mut *mut FragtexTree,
) -> FragtexStatus {
    guard(|| {
        // SAFETY: forwarded contract.
        unsafe { clear_out(out_tree, "out_tree")? };
        // SAFETY: forwarded contract.
        let path = unsafe { path_arg(path, "path")? };
        let tree = packed::open(&path)?;
        // SAFETY: out_tree checked above.
        unsafe { emit(out_tree, tree) };
        Ok(())
    })
}

/// Write a tree (and its prefix tables, if it has them) to `path` in the
/// packed format, version 3 (created or replaced), for
/// `fragtex_tree_open_packed` to open later. A file that cannot be written
/// gives `FRAGTEX_ERR_IO`.
///
/// # Safety
/// `tree` NULL or a live tree; `path` NULL or a NUL-terminated string.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_tree_save_packed(
    tree: *const FragtexTree,
    path: *const c_char,
) -> FragtexStatus {
    guard(|| {
        // SAFETY: forwarded contract (NULL checked inside).
        let texture = unsafe { texture_ref(tree)? };
        // SAFETY: forwarded contract.
        let path = unsafe { path_arg(path, "path")? };
        packed::save(texture, packed::Encoding::Unknown, &path)?;
        Ok(())
    })
}

/// Whether the tree's nodes are read in place from a memory-mapped packed
/// file (1) or held in memory (0).
///
/// # Safety
/// `tree` NULL or a live tree; `out` NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_tree_is_mapped(
    tree: *const FragtexTree,
    out: *mut u32,
) -> FragtexStatus {
    // SAFETY: forwarded contract.
    unsafe { query(tree, out, |t| u32::from(t.tree().is_mapped())) }
}
