//! Packed tree files (`.ftree`) through the C ABI: open in place, save.

use std::ffi::{CStr, c_char};

use fragtex_core::packed;

use super::{FragtexStatus, FragtexTree, convert, emit, guard, null, query};

/// Read a NUL-terminated path argument.
///
/// # Safety
/// `path` NULL or a NUL-terminated string.
unsafe fn path_arg(path: *const c_char) -> Result<std::path::PathBuf, convert::Fail> {
    if path.is_null() {
        return Err(null("path"));
    }
    // SAFETY: non-NULL; the caller guarantees a NUL-terminated string.
    let bytes = unsafe { CStr::from_ptr(path) }.to_bytes();
    convert::path_from_bytes(bytes)
}

/// Open a packed tree file (`.ftree`, written by `fragtex pack` or
/// `fragtex_tree_save_packed`) in place: the file is memory-mapped read-only
/// and validated (header and node checksums, every child offset, counts)
/// before use, then lookups read its nodes where they lie, so only the
/// pages a lookup touches become resident and processes opening one file
/// share its page cache. The file must not be modified or truncated while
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
        if out_tree.is_null() {
            return Err(null("out_tree"));
        }
        convert::check_aligned(out_tree, "out_tree")?;
        // SAFETY: non-NULL, aligned, writable per the contract.
        unsafe { out_tree.write(std::ptr::null_mut()) };
        // SAFETY: forwarded contract.
        let path = unsafe { path_arg(path)? };
        let tree = packed::open(&path)?;
        // SAFETY: out_tree checked above.
        unsafe { emit(out_tree, tree) };
        Ok(())
    })
}

/// Write a tree to `path` in the packed format (created or replaced), for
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
        let tree = unsafe { convert::tree_ref(tree)? };
        // SAFETY: forwarded contract.
        let path = unsafe { path_arg(path)? };
        packed::save(tree, packed::Encoding::Unknown, &path)?;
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
    unsafe { query(tree, out, |t| u32::from(t.is_mapped())) }
}
