//! Texture trees through the C ABI: build from caller pixels or a file,
//! query, free. A `FragtexTree` holds a [`Texture`]: the tree and the
//! prefix tables lookups use.

use std::ffi::{c_char, c_int, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};

use fragtex_core::load::{LoadOptions, load_texture};
use fragtex_core::{Texels, Texture, build_texture};

use crate::convert;
use crate::error::{Fail, FragtexStatus};
use crate::panic::guard;
use crate::ptr::{clear_out, non_null_aligned, path_arg, read_versioned, sample_slice, try_ref};

/// How 8- and 16-bit code values relate to light.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[allow(clippy::enum_variant_names)]
pub enum FragtexColourSpace {
    /// sRGB-encoded colour (the usual 8-bit image): decoded to linear.
    /// Alpha is never decoded.
    FragtexColourSpaceSrgb = 0,
    /// Already linear, or data (masks, normal maps): `code / max`.
    FragtexColourSpaceLinear = 1,
}

/// A texture tree: created by a `fragtex_tree_from_*` function, released
/// with `fragtex_tree_free`. Immutable once built: any number of threads may
/// filter against one tree at the same time without locks.
pub struct FragtexTree {
    pub(crate) texture: Texture,
}

/// Tree-build progress callback: `fraction` in [0, 1]; return 0 to cancel
/// the build (it then fails with `FRAGTEX_ERR_CANCELLED`), non-zero to go on.
/// Called on the building thread. It must not unwind (C++ exceptions) into
/// fragtex.
pub type FragtexProgressFn =
    Option<unsafe extern "C" fn(fraction: f64, user_data: *mut c_void) -> c_int>;

/// Options for building a tree. Initialise with
/// `fragtex_tree_options_default`, or zero it and set `struct_size =
/// sizeof(FragtexTreeOptions)` (all-zero fields are the defaults). Passing
/// NULL instead of a pointer to this struct means all defaults.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct FragtexTreeOptions {
    /// `sizeof(FragtexTreeOptions)` as the caller compiled it: lets the
    /// struct grow without breaking older callers.
    pub struct_size: u32,
    /// A `FragtexColourSpace` for 8- and 16-bit image files (ignored for
    /// float data, which is always linear). Default sRGB.
    pub colour_space: u32,
    /// Tree depth for vector (SVG) files; 0 = the library default.
    pub vector_depth: u32,
    /// Reserved, must be 0.
    pub reserved: u32,
    /// Progress callback, or NULL.
    pub progress: FragtexProgressFn,
    /// Passed to `progress` unchanged.
    pub progress_user_data: *mut c_void,
}

/// Every field at its default, `struct_size` set.
pub(crate) fn default_tree_options() -> FragtexTreeOptions {
    FragtexTreeOptions {
        struct_size: size_of::<FragtexTreeOptions>() as u32,
        colour_space: 0,
        vector_depth: 0,
        reserved: 0,
        progress: None,
        progress_user_data: std::ptr::null_mut(),
    }
}

/// Borrow the texture behind a tree handle.
///
/// # Safety
/// `p` is NULL or a live handle from `fragtex_tree_from_*`.
pub(crate) unsafe fn texture_ref<'a>(p: *const FragtexTree) -> Result<&'a Texture, Fail> {
    // SAFETY: forwarded contract.
    Ok(unsafe { &try_ref(p, "tree")?.texture })
}

/// The default tree options (sRGB files, default vector depth, no progress
/// callback), with `struct_size` set.
///
/// # Safety
/// `out` is NULL (then `FRAGTEX_ERR_NULL_POINTER`) or points to writable
/// memory for one `FragtexTreeOptions`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_tree_options_default(
    out: *mut FragtexTreeOptions,
) -> FragtexStatus {
    guard(|| {
        non_null_aligned(out, "out")?;
        // SAFETY: non-NULL and aligned (checked); the caller guarantees it
        // points to a writable FragtexTreeOptions.
        unsafe { out.write(default_tree_options()) };
        Ok(())
    })
}

/// Box a built tree into `*out_tree`.
///
/// # Safety
/// `out_tree` must be non-NULL, aligned and writable (checked by callers).
pub(crate) unsafe fn emit(out_tree: *mut *mut FragtexTree, texture: Texture) {
    let handle = Box::into_raw(Box::new(FragtexTree { texture }));
    // SAFETY: the caller checked out_tree is non-NULL and aligned, and the
    // C caller guarantees it is writable.
    unsafe { out_tree.write(handle) };
}

/// Common prologue of the builders: check `out_tree`, clear it, read options.
///
/// # Safety
/// `out_tree` NULL or a writable `FragtexTree *`; `options` NULL or a valid
/// `FragtexTreeOptions` of at least its `struct_size` bytes.
unsafe fn begin_build(
    out_tree: *mut *mut FragtexTree,
    options: *const FragtexTreeOptions,
) -> Result<FragtexTreeOptions, Fail> {
    // SAFETY: forwarded contract.
    unsafe { clear_out(out_tree, "out_tree")? };
    // SAFETY: options is NULL or valid for struct_size bytes per the contract.
    let opts = unsafe { read_versioned(options, default_tree_options(), "options")? };
    if opts.reserved != 0 {
        return Err(Fail::invalid("options.reserved must be 0"));
    }
    Ok(opts)
}

fn build_with_progress(texels: &Texels, opts: &FragtexTreeOptions) -> Result<Texture, Fail> {
    match opts.progress {
        None => Ok(build_texture(texels, None)?),
        Some(cb) => {
            let user = opts.progress_user_data;
            let mut p = |f: f64| {
                // SAFETY: the caller supplied this callback and user data for
                // exactly this use; it is called on this thread.
                unsafe { cb(f, user) != 0 }
            };
            Ok(build_texture(texels, Some(&mut p))?)
        }
    }
}

/// Build a tree from linear float pixels in caller memory (copied; the
/// caller keeps ownership of `pixels`).
///
/// - `channels`: 1 grey, 2 grey+alpha, 3 RGB, 4 RGBA; straight alpha in,
///   premultiplied inside.
/// - `row_stride_bytes`: bytes from one row's start to the next; a multiple
///   of 4, at least `width * channels * 4`; 0 means tightly packed.
/// - Rows are top first: row 0 is t in [0, 1/height).
/// - NaN or infinite samples give `FRAGTEX_ERR_NON_FINITE`.
///
/// On success `*out_tree` is a new tree (free it with `fragtex_tree_free`);
/// on failure it is set to NULL.
///
/// # Safety
/// `pixels` points to `row_stride_bytes * (height - 1) + width * channels * 4`
/// readable, 4-byte-aligned bytes; `options` is NULL or a valid options
/// struct; `out_tree` is NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_tree_from_f32(
    pixels: *const f32,
    width: u32,
    height: u32,
    channels: u32,
    row_stride_bytes: usize,
    options: *const FragtexTreeOptions,
    out_tree: *mut *mut FragtexTree,
) -> FragtexStatus {
    guard(|| {
        // SAFETY: forwarded caller contract.
        let opts = unsafe { begin_build(out_tree, options)? };
        // SAFETY: forwarded caller contract on pixels.
        let (data, stride) =
            unsafe { sample_slice(pixels, width, height, channels, row_stride_bytes)? };
        convert::check_finite_rows(data, width, height, channels, stride)?;
        let texels = Texels::from_f32(data, width, height, channels, stride)?;
        let tree = build_with_progress(&texels, &opts)?;
        // SAFETY: out_tree checked in begin_build.
        unsafe { emit(out_tree, tree) };
        Ok(())
    })
}

/// Build a tree from 8-bit pixels in caller memory (`code / 255`), decoded
/// from `colour_space` (a `FragtexColourSpace`; alpha is never decoded).
/// `row_stride_bytes`: at least `width * channels`; 0 means packed. Other
/// arguments as for `fragtex_tree_from_f32`.
///
/// # Safety
/// `pixels` points to `row_stride_bytes * (height - 1) + width * channels`
/// readable bytes; `options` NULL or valid; `out_tree` NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_tree_from_u8(
    pixels: *const u8,
    width: u32,
    height: u32,
    channels: u32,
    row_stride_bytes: usize,
    colour_space: u32,
    options: *const FragtexTreeOptions,
    out_tree: *mut *mut FragtexTree,
) -> FragtexStatus {
    guard(|| {
        // SAFETY: forwarded caller contract.
        let opts = unsafe { begin_build(out_tree, options)? };
        let space = convert::colour_space(colour_space)?;
        // SAFETY: forwarded caller contract on pixels.
        let (data, stride) =
            unsafe { sample_slice(pixels, width, height, channels, row_stride_bytes)? };
        let texels = Texels::from_u8(data, width, height, channels, stride, space)?;
        let tree = build_with_progress(&texels, &opts)?;
        // SAFETY: out_tree checked in begin_build.
        unsafe { emit(out_tree, tree) };
        Ok(())
    })
}

/// Build a tree from 16-bit pixels in caller memory (`code / 65535`),
/// decoded from `colour_space`. `row_stride_bytes`: a multiple of 2, at
/// least `width * channels * 2`; 0 means packed. Other arguments as for
/// `fragtex_tree_from_f32`.
///
/// # Safety
/// `pixels` points to `row_stride_bytes * (height - 1) + width * channels * 2`
/// readable, 2-byte-aligned bytes; `options` NULL or valid; `out_tree` NULL
/// or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_tree_from_u16(
    pixels: *const u16,
    width: u32,
    height: u32,
    channels: u32,
    row_stride_bytes: usize,
    colour_space: u32,
    options: *const FragtexTreeOptions,
    out_tree: *mut *mut FragtexTree,
) -> FragtexStatus {
    guard(|| {
        // SAFETY: forwarded caller contract.
        let opts = unsafe { begin_build(out_tree, options)? };
        let space = convert::colour_space(colour_space)?;
        // SAFETY: forwarded caller contract on pixels.
        let (data, stride) =
            unsafe { sample_slice(pixels, width, height, channels, row_stride_bytes)? };
        let texels = Texels::from_u16(data, width, height, channels, stride, space)?;
        let tree = build_with_progress(&texels, &opts)?;
        // SAFETY: out_tree checked in begin_build.
        unsafe { emit(out_tree, tree) };
        Ok(())
    })
}

/// Build a tree from a texture file: PNG, JPEG, OpenEXR or SVG (chosen by
/// content and extension), or open a packed `.ftree` file in place (as
/// `fragtex_tree_open_packed` does; the options then do not apply). 8- and 16-bit images are decoded from
/// `options->colour_space` (default sRGB); EXR is linear. `path` is a
/// NUL-terminated file name (bytes as the OS takes them). A missing or
/// unreadable file gives `FRAGTEX_ERR_IO`, undecodable content
/// `FRAGTEX_ERR_DECODE`.
///
/// # Safety
/// `path` NULL or a NUL-terminated string; `options` NULL or valid;
/// `out_tree` NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_tree_from_file(
    path: *const c_char,
    options: *const FragtexTreeOptions,
    out_tree: *mut *mut FragtexTree,
) -> FragtexStatus {
    guard(|| {
        // SAFETY: forwarded caller contract.
        let opts = unsafe { begin_build(out_tree, options)? };
        // SAFETY: forwarded contract.
        let path = unsafe { path_arg(path, "path")? };
        let load = LoadOptions {
            colour_space: convert::colour_space(opts.colour_space)?,
            vector_depth: convert::vector_depth(opts.vector_depth)?,
        };
        let tree = match opts.progress {
            None => load_texture(&path, &load, None)?,
            Some(cb) => {
                let user = opts.progress_user_data;
                let mut p = |f: f64| {
                    // SAFETY: caller-supplied callback and user data, called
                    // on this thread as documented.
                    unsafe { cb(f, user) != 0 }
                };
                load_texture(&path, &load, Some(&mut p))?
            }
        };
        // SAFETY: out_tree checked in begin_build.
        unsafe { emit(out_tree, tree) };
        Ok(())
    })
}

/// Release a tree. NULL is a no-op. The tree must not be in use by any
/// other thread, and must not be used after this call.
///
/// # Safety
/// `tree` is NULL or a tree returned by a `fragtex_tree_from_*` call and not
/// freed yet.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_tree_free(tree: *mut FragtexTree) {
    if tree.is_null() {
        return;
    }
    // Dropping a texture only frees vectors and maps; still, never unwind
    // into C.
    let _ = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: a non-NULL tree came from Box::into_raw in `emit` and is
        // freed once, per the contract.
        drop(unsafe { Box::from_raw(tree) });
    }));
}

// ---------------------------------------------------------------------------
// queries

/// Borrow the tree behind a handle and write one query answer.
///
/// # Safety
/// `tree` NULL or a live handle; `out` NULL or writable.
pub(crate) unsafe fn query<T>(
    tree: *const FragtexTree,
    out: *mut T,
    get: impl FnOnce(&Texture) -> T,
) -> FragtexStatus {
    guard(|| {
        // SAFETY: forwarded contract (NULL checked inside).
        let texture = unsafe { texture_ref(tree)? };
        non_null_aligned(out, "out")?;
        let v = get(texture);
        // SAFETY: non-NULL, aligned, writable per the contract.
        unsafe { out.write(v) };
        Ok(())
    })
}

/// Grid width in cells (texels for a raster tree).
///
/// # Safety
/// `tree` NULL or a live tree; `out` NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_tree_width(
    tree: *const FragtexTree,
    out: *mut u32,
) -> FragtexStatus {
    // SAFETY: forwarded contract.
    unsafe { query(tree, out, |t| t.tree().width()) }
}

/// Grid height in cells (texels for a raster tree).
///
/// # Safety
/// `tree` NULL or a live tree; `out` NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_tree_height(
    tree: *const FragtexTree,
    out: *mut u32,
) -> FragtexStatus {
    // SAFETY: forwarded contract.
    unsafe { query(tree, out, |t| t.tree().height()) }
}

/// Channels stored: 1 grey, 2 grey+alpha, 3 RGB, 4 RGBA (lookups always
/// return 4).
///
/// # Safety
/// `tree` NULL or a live tree; `out` NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_tree_channels(
    tree: *const FragtexTree,
    out: *mut u32,
) -> FragtexStatus {
    // SAFETY: forwarded contract.
    unsafe { query(tree, out, |t| u32::from(t.tree().channels())) }
}

/// Full depth: the level at which every node is one cell.
///
/// # Safety
/// `tree` NULL or a live tree; `out` NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_tree_depth(
    tree: *const FragtexTree,
    out: *mut u32,
) -> FragtexStatus {
    // SAFETY: forwarded contract.
    unsafe { query(tree, out, |t| u32::from(t.tree().depth())) }
}

/// Number of stored nodes.
///
/// # Safety
/// `tree` NULL or a live tree; `out` NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_tree_node_count(
    tree: *const FragtexTree,
    out: *mut u64,
) -> FragtexStatus {
    // SAFETY: forwarded contract.
    unsafe { query(tree, out, |t| t.tree().node_count() as u64) }
}

/// Bytes the tree occupies in memory.
///
/// # Safety
/// `tree` NULL or a live tree; `out` NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_tree_bytes(
    tree: *const FragtexTree,
    out: *mut u64,
) -> FragtexStatus {
    // SAFETY: forwarded contract.
    unsafe { query(tree, out, |t| t.bytes() as u64) }
}
