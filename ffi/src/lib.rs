//! # fragtex C ABI
//!
//! A thin C interface to the `fragtex` crate: it checks and converts
//! arguments, calls the Rust API and turns every outcome into a
//! [`FragtexStatus`]. The header `include/fragtex.h` is generated from this
//! file by cbindgen 0.29.4 (`ffi/cbindgen.toml`, checked by
//! `ffi/check-header.sh`); the doc comments on the items below are the
//! header's documentation. Conventions, ownership and threading are described
//! in the header preamble and in `docs/c-abi.md`.
//!
//! Every entry point runs its body inside [`guard`], which catches panics, so
//! no unwinding ever crosses the boundary.

use std::cell::RefCell;
use std::ffi::{CStr, CString, c_char, c_int, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};

use fragtex_core::load::{LoadOptions, load_tree};
use fragtex_core::{
    Error, Family, FilterOptions, Filtered, Kind, Texels, Tree, build_tree, filter_footprint,
};

mod convert;
use convert::{Fail, read_versioned, sample_slice};
mod packed;

#[cfg(feature = "render")]
mod render;
#[cfg(feature = "render")]
pub use render::*;

#[cfg(test)]
mod tests;

/// Version of this ABI: bumped only on incompatible changes. Compare it with
/// `fragtex_abi_version()` to detect a header/library mismatch.
pub const FRAGTEX_ABI_VERSION: u32 = 1;

/// Status of every call. `FRAGTEX_OK` (0) is success; any other value is a
/// failure whose details are in `fragtex_last_error()`. New codes may be
/// added at the end; treat unknown non-zero values as failures.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[allow(clippy::enum_variant_names)]
pub enum FragtexStatus {
    /// Success.
    FragtexOk = 0,
    /// A required pointer argument was NULL.
    FragtexErrNullPointer = 1,
    /// A coordinate, derivative or delta was NaN or infinite, or float texel
    /// data contained NaN or infinity.
    FragtexErrNonFinite = 2,
    /// An argument is outside its documented range (delta <= 0, unknown
    /// wrap / mode / colour-space value, misaligned pointer, ...).
    FragtexErrInvalidArgument = 3,
    /// Image size, channel count or row stride does not fit (zero or too
    /// large a side, channels not 1..4, stride shorter than a row or not a
    /// multiple of the sample size, size overflow).
    FragtexErrBadSize = 4,
    /// An options or stats struct has a `struct_size` this library does not
    /// support (smaller than version 1, or larger with unknown fields set).
    FragtexErrStructSize = 5,
    /// A file could not be opened or read.
    FragtexErrIo = 6,
    /// A file was read but is not a texture (or, for `fragtex_scene_from_file`,
    /// a scene) fragtex can decode.
    FragtexErrDecode = 7,
    /// The tree build was cancelled by the progress callback.
    FragtexErrCancelled = 8,
    /// An internal error (a caught panic): a bug in fragtex, please report
    /// it with the message.
    FragtexErrPanic = 9,
}

/// Wrap mode of one texture axis: what lies outside the unit texture.
/// Names follow OpenImageIO (`periodic` is `FRAGTEX_WRAP_REPEAT`).
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[allow(clippy::enum_variant_names)]
pub enum FragtexWrap {
    /// The texture tiles the plane (the default).
    FragtexWrapRepeat = 0,
    /// Edge texels extend to infinity.
    FragtexWrapClamp = 1,
    /// Tiles alternate with their mirror images.
    FragtexWrapMirror = 2,
    /// Transparent black outside the unit texture.
    FragtexWrapBlack = 3,
}

/// Fragment construction used by a lookup.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[allow(clippy::enum_variant_names)]
pub enum FragtexMode {
    /// The default: exact row strips integrated along the outline where the
    /// tree has prefix tables for the level, the descent elsewhere.
    FragtexModeAdaptive = 0,
    /// The paper's literal GX/GZ strips and daughter fragments (reference).
    FragtexModeStrips = 1,
    /// The footprint cut by the tree's own squares (no prefix tables):
    /// exact coverage, same integral as adaptive.
    FragtexModeDescent = 2,
}

/// Reconstruction used for footprints about a texel across or smaller.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[allow(clippy::enum_variant_names)]
pub enum FragtexMagnification {
    /// Box reconstruction (texels constant over their cells), integrated
    /// exactly (the default).
    FragtexMagnificationBox = 0,
    /// Bilinear reconstruction blended in for small footprints (smooth
    /// under magnification, as hosts expect from a MIP lookup).
    FragtexMagnificationBilinear = 1,
}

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

/// Kind of footprint a quad turned out to be.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[allow(clippy::enum_variant_names)]
pub enum FragtexKind {
    /// A proper area footprint.
    FragtexKindArea = 0,
    /// All corners collinear: filtered as a line sample.
    FragtexKindLine = 1,
    /// All corners coincide: filtered as a point sample.
    FragtexKindPoint = 2,
}

/// Strip family of strips mode.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[allow(clippy::enum_variant_names)]
pub enum FragtexFamily {
    /// Not applicable (the descent: squares, not strips).
    FragtexFamilyNone = 0,
    /// Strips between lines of constant s (the paper's GX).
    FragtexFamilyGx = 1,
    /// Strips between lines of constant t (the paper's GZ).
    FragtexFamilyGz = 2,
}

/// A texture tree: created by a `fragtex_tree_from_*` function, released
/// with `fragtex_tree_free`. Immutable once built: any number of threads may
/// filter against one tree at the same time without locks.
pub struct FragtexTree {
    tree: Tree,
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

/// Options for a lookup. Initialise with `fragtex_filter_options_default`,
/// or zero it and set `struct_size = sizeof(FragtexFilterOptions)` (all-zero
/// fields are the defaults). Passing NULL means all defaults: repeat on both
/// axes, adaptive mode, box magnification, default budget.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FragtexFilterOptions {
    /// `sizeof(FragtexFilterOptions)` as the caller compiled it.
    pub struct_size: u32,
    /// A `FragtexWrap` for the s axis.
    pub wrap_s: u32,
    /// A `FragtexWrap` for the t axis.
    pub wrap_t: u32,
    /// A `FragtexMode`.
    pub mode: u32,
    /// A `FragtexMagnification`.
    pub magnification: u32,
    /// Work budget: most tree squares (adaptive) or strips (strips mode) one
    /// lookup may use before its level is coarsened; 0 = the default
    /// (16384).
    pub budget: u32,
}

/// What a lookup did. The caller sets `struct_size = sizeof(FragtexFilterStats)`
/// before the call; the library fills the rest (and leaves `struct_size`).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FragtexFilterStats {
    /// `sizeof(FragtexFilterStats)` as the caller compiled it.
    pub struct_size: u32,
    /// A `FragtexKind`: area, line or point footprint.
    pub kind: u32,
    /// Split level k from formula (9) for this footprint and delta.
    pub level: i32,
    /// Level the fragments were actually cut at (below `level` when the
    /// budget coarsened it).
    pub level_used: i32,
    /// Deepest tree level the traversal used.
    pub traversal_level: i32,
    /// 1 when the budget forced a coarser level than formula (9) asked for.
    pub coarsened: u32,
    /// Fragments integrated.
    pub fragments: u32,
    /// A `FragtexFamily`: the strips kept in strips mode, or the exact
    /// strips of adaptive mode's outline path (rows GZ, columns GX); else
    /// `FRAGTEX_FAMILY_NONE` (the descent).
    pub family: u32,
    /// Daughter fragments (pieces of fragments in each unit tile).
    pub daughter_fragments: u64,
    /// Total fragment area / footprint area (formula (5) plus one); exactly
    /// 1 in adaptive mode.
    pub area_ratio: f64,
    /// Footprint area in tile units squared.
    pub area: f64,
    /// Estimate (8) of the relative area error at `level_used`.
    pub estimated_error: f64,
    /// Tree squares whose overlap was computed.
    pub nodes_visited: u32,
    /// Edge pieces integrated along the outline (adaptive mode with prefix
    /// tables), else 0.
    pub outline_steps: u32,
}

// ---------------------------------------------------------------------------
// last error and the panic guard

thread_local! {
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

fn set_last_error(message: &str) {
    let c = CString::new(message.replace('\0', "?")).unwrap_or_default();
    // try_with: during thread teardown the slot may be gone; then the
    // message is simply dropped.
    let _ = LAST_ERROR.try_with(|e| *e.borrow_mut() = c);
}

/// Run an entry point's body: `Ok` is `FRAGTEX_OK`; a failure or a caught
/// panic sets this thread's last error and returns its status.
fn guard(body: impl FnOnce() -> Result<(), Fail>) -> FragtexStatus {
    let outcome = catch_unwind(AssertUnwindSafe(body));
    let fail = match outcome {
        Ok(Ok(())) => return FragtexStatus::FragtexOk,
        Ok(Err(fail)) => fail,
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| (*s).to_owned())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".to_owned());
            Fail::new(
                FragtexStatus::FragtexErrPanic,
                format!("internal error (panic): {what}"),
            )
        }
    };
    // Formatting the message cannot reasonably panic, but stay safe anyway.
    let _ = catch_unwind(AssertUnwindSafe(|| set_last_error(&fail.message)));
    fail.status
}

/// Map a core error to a status and message.
impl From<Error> for Fail {
    fn from(e: Error) -> Fail {
        use FragtexStatus as S;
        let status = match &e {
            Error::NonFinite(_) => S::FragtexErrNonFinite,
            Error::InvalidArgument(_) => S::FragtexErrInvalidArgument,
            Error::InvalidTexels(_) => S::FragtexErrBadSize,
            Error::Io { .. } => S::FragtexErrIo,
            Error::Decode { .. } | Error::InvalidShapes(_) => S::FragtexErrDecode,
            Error::Cancelled => S::FragtexErrCancelled,
        };
        Fail::new(status, e.to_string())
    }
}

fn null(what: &str) -> Fail {
    Fail::new(
        FragtexStatus::FragtexErrNullPointer,
        format!("{what} is NULL"),
    )
}

// ---------------------------------------------------------------------------
// version and errors

/// The library version, e.g. "0.1.0": a static NUL-terminated string, never
/// NULL, never to be freed.
#[unsafe(no_mangle)]
pub extern "C" fn fragtex_version() -> *const c_char {
    // Nothing here can panic; the guard keeps the every-entry-point rule.
    catch_unwind(|| {
        static VERSION: &CStr =
            match CStr::from_bytes_with_nul(concat!(env!("CARGO_PKG_VERSION"), "\0").as_bytes()) {
                Ok(v) => v,
                Err(_) => c"unknown",
            };
        VERSION.as_ptr()
    })
    .unwrap_or(c"unknown".as_ptr())
}

/// The ABI version the library was built with (`FRAGTEX_ABI_VERSION` of its
/// header). A host may refuse to run when it differs from the header's.
#[unsafe(no_mangle)]
pub extern "C" fn fragtex_abi_version() -> u32 {
    catch_unwind(|| FRAGTEX_ABI_VERSION).unwrap_or(FRAGTEX_ABI_VERSION)
}

/// 1 when this library was built with the renderer's entry points
/// (`fragtex_scene_*`, `fragtex_render*`, `fragtex_image_write`: the ffi
/// crate's default `render` feature), 0 when it was built without them.
#[unsafe(no_mangle)]
pub extern "C" fn fragtex_has_render() -> c_int {
    catch_unwind(|| c_int::from(cfg!(feature = "render"))).unwrap_or(0)
}

/// The message of the last failed call on this thread ("" if none yet).
/// Successful calls leave it unchanged. The pointer stays valid until the
/// next fragtex call on this thread; never NULL, never to be freed.
#[unsafe(no_mangle)]
pub extern "C" fn fragtex_last_error() -> *const c_char {
    let p = catch_unwind(|| {
        LAST_ERROR
            .try_with(|e| e.borrow().as_ptr())
            .unwrap_or(c"".as_ptr())
    });
    p.unwrap_or(c"".as_ptr())
}

/// A short constant name for a status ("FRAGTEX_OK", ...; "unknown status"
/// for values this library does not know). Never NULL, never to be freed.
#[unsafe(no_mangle)]
pub extern "C" fn fragtex_status_name(status: c_int) -> *const c_char {
    catch_unwind(|| {
        let s: &CStr = match status {
            0 => c"FRAGTEX_OK",
            1 => c"FRAGTEX_ERR_NULL_POINTER",
            2 => c"FRAGTEX_ERR_NON_FINITE",
            3 => c"FRAGTEX_ERR_INVALID_ARGUMENT",
            4 => c"FRAGTEX_ERR_BAD_SIZE",
            5 => c"FRAGTEX_ERR_STRUCT_SIZE",
            6 => c"FRAGTEX_ERR_IO",
            7 => c"FRAGTEX_ERR_DECODE",
            8 => c"FRAGTEX_ERR_CANCELLED",
            9 => c"FRAGTEX_ERR_PANIC",
            _ => c"unknown status",
        };
        s.as_ptr()
    })
    .unwrap_or(c"unknown status".as_ptr())
}

// ---------------------------------------------------------------------------
// options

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
        if out.is_null() {
            return Err(null("out"));
        }
        convert::check_aligned(out, "out")?;
        // SAFETY: non-NULL and aligned (checked); the caller guarantees it
        // points to a writable FragtexTreeOptions.
        unsafe { out.write(convert::default_tree_options()) };
        Ok(())
    })
}

/// The default filter options (repeat, adaptive, box, default budget), with
/// `struct_size` set.
///
/// # Safety
/// `out` is NULL (then `FRAGTEX_ERR_NULL_POINTER`) or points to writable
/// memory for one `FragtexFilterOptions`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_filter_options_default(
    out: *mut FragtexFilterOptions,
) -> FragtexStatus {
    guard(|| {
        if out.is_null() {
            return Err(null("out"));
        }
        convert::check_aligned(out, "out")?;
        // SAFETY: non-NULL and aligned (checked); the caller guarantees it
        // points to a writable FragtexFilterOptions.
        unsafe { out.write(convert::default_filter_options()) };
        Ok(())
    })
}

// ---------------------------------------------------------------------------
// building trees

/// Box a built tree into `*out_tree`.
///
/// # Safety
/// `out_tree` must be non-NULL, aligned and writable (checked by callers).
unsafe fn emit(out_tree: *mut *mut FragtexTree, tree: Tree) {
    let handle = Box::into_raw(Box::new(FragtexTree { tree }));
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
    if out_tree.is_null() {
        return Err(null("out_tree"));
    }
    convert::check_aligned(out_tree, "out_tree")?;
    // SAFETY: non-NULL, aligned, writable per the contract.
    unsafe { out_tree.write(std::ptr::null_mut()) };
    // SAFETY: options is NULL or valid for struct_size bytes per the contract.
    let opts = unsafe { read_versioned(options, convert::default_tree_options(), "options")? };
    if opts.reserved != 0 {
        return Err(Fail::invalid("options.reserved must be 0"));
    }
    Ok(opts)
}

fn build_with_progress(texels: &Texels, opts: &FragtexTreeOptions) -> Result<Tree, Fail> {
    match opts.progress {
        None => Ok(build_tree(texels, None)?),
        Some(cb) => {
            let user = opts.progress_user_data;
            let mut p = |f: f64| {
                // SAFETY: the caller supplied this callback and user data for
                // exactly this use; it is called on this thread.
                unsafe { cb(f, user) != 0 }
            };
            Ok(build_tree(texels, Some(&mut p))?)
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
        if path.is_null() {
            return Err(null("path"));
        }
        // SAFETY: non-NULL; the caller guarantees a NUL-terminated string.
        let bytes = unsafe { CStr::from_ptr(path) }.to_bytes();
        let path = convert::path_from_bytes(bytes)?;
        let load = LoadOptions {
            colour_space: convert::colour_space(opts.colour_space)?,
            vector_depth: convert::vector_depth(opts.vector_depth)?,
        };
        let tree = match opts.progress {
            None => load_tree(&path, &load, None)?,
            Some(cb) => {
                let user = opts.progress_user_data;
                let mut p = |f: f64| {
                    // SAFETY: caller-supplied callback and user data, called
                    // on this thread as documented.
                    unsafe { cb(f, user) != 0 }
                };
                load_tree(&path, &load, Some(&mut p))?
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
    // Dropping a Tree only frees vectors; still, never unwind into C.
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
unsafe fn query<T>(
    tree: *const FragtexTree,
    out: *mut T,
    get: impl FnOnce(&Tree) -> T,
) -> FragtexStatus {
    guard(|| {
        // SAFETY: forwarded contract (NULL checked inside).
        let tree = unsafe { convert::tree_ref(tree)? };
        if out.is_null() {
            return Err(null("out"));
        }
        convert::check_aligned(out, "out")?;
        let v = get(tree);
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
    unsafe { query(tree, out, Tree::width) }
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
    unsafe { query(tree, out, Tree::height) }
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
    unsafe { query(tree, out, |t| u32::from(t.channels())) }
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
    unsafe { query(tree, out, |t| u32::from(t.depth())) }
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
    unsafe { query(tree, out, |t| t.node_count() as u64) }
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

// ---------------------------------------------------------------------------
// lookups

/// Checked, converted lookup state shared by the filter entry points.
struct Lookup<'a> {
    tree: &'a Tree,
    delta: f64,
    options: FilterOptions,
}

impl Lookup<'_> {
    fn run(&self, quad: &[[f64; 2]; 4]) -> Result<Filtered, Fail> {
        Ok(filter_footprint(
            quad,
            self.tree,
            self.delta,
            &self.options,
        )?)
    }

    fn rgba(&self, f: &Filtered) -> [f32; 4] {
        convert::to_rgba(f.colour, self.tree.channels())
    }
}

/// # Safety
/// `tree` NULL or live; `options` NULL or valid for its `struct_size`.
unsafe fn begin_lookup<'a>(
    tree: *const FragtexTree,
    delta: f32,
    options: *const FragtexFilterOptions,
) -> Result<Lookup<'a>, Fail> {
    // SAFETY: forwarded contract.
    let tree = unsafe { convert::tree_ref(tree)? };
    // SAFETY: forwarded contract.
    let o = unsafe { read_versioned(options, convert::default_filter_options(), "options")? };
    let options = convert::filter_options(&o)?;
    if !delta.is_finite() {
        return Err(Fail::new(
            FragtexStatus::FragtexErrNonFinite,
            format!("delta is {delta}"),
        ));
    }
    Ok(Lookup {
        tree,
        delta: f64::from(delta),
        options,
    })
}

fn stats_of(f: &Filtered, struct_size: u32) -> FragtexFilterStats {
    FragtexFilterStats {
        struct_size,
        kind: match f.kind {
            Kind::Area => FragtexKind::FragtexKindArea,
            Kind::Line => FragtexKind::FragtexKindLine,
            Kind::Point => FragtexKind::FragtexKindPoint,
        } as u32,
        level: f.level,
        level_used: f.level_used,
        traversal_level: f.traversal_level,
        coarsened: u32::from(f.coarsened),
        fragments: f.fragments,
        family: match f.family {
            None => FragtexFamily::FragtexFamilyNone,
            Some(Family::Gx) => FragtexFamily::FragtexFamilyGx,
            Some(Family::Gz) => FragtexFamily::FragtexFamilyGz,
        } as u32,
        daughter_fragments: f.daughter_fragments,
        area_ratio: f.area_ratio,
        area: f.area,
        estimated_error: f.estimated_error,
        nodes_visited: f.nodes_visited,
        outline_steps: f.outline_steps,
    }
}

/// Write `rgba` into `out` (4 floats).
///
/// # Safety
/// `out` non-NULL, aligned, writable for 4 floats.
unsafe fn write_rgba(out: *mut f32, rgba: [f32; 4]) {
    // SAFETY: per the function contract.
    unsafe { out.cast::<[f32; 4]>().write(rgba) };
}

/// Common body of the single lookups once the quad is known.
///
/// # Safety
/// As for `fragtex_filter_footprint`, `quad` aside.
unsafe fn filter_quad(
    tree: *const FragtexTree,
    quad: [[f64; 2]; 4],
    delta: f32,
    options: *const FragtexFilterOptions,
    out_rgba: *mut f32,
    out_stats: *mut FragtexFilterStats,
) -> Result<(), Fail> {
    if out_rgba.is_null() {
        return Err(null("out_rgba"));
    }
    convert::check_aligned(out_rgba, "out_rgba")?;
    // defined output even on failure
    // SAFETY: non-NULL, aligned; writable for 4 floats per the contract.
    unsafe { write_rgba(out_rgba, [0.0; 4]) };
    // SAFETY: forwarded contract.
    let size = unsafe { convert::stats_size(out_stats)? };
    // SAFETY: forwarded contract.
    let lookup = unsafe { begin_lookup(tree, delta, options)? };
    let f = lookup.run(&quad)?;
    // SAFETY: as above.
    unsafe { write_rgba(out_rgba, lookup.rgba(&f)) };
    if let Some(size) = size {
        // SAFETY: out_stats non-NULL, aligned and at least v1-sized
        // (checked by stats_size), writable per the contract.
        unsafe { out_stats.write(stats_of(&f, size)) };
    }
    Ok(())
}

/// Integrate the texture over a pixel footprint quad: the mean colour over
/// the quad (box filter over its exact shape), to the relative accuracy
/// `delta` of the fragment cover (0.05 is a good default; > 0).
///
/// - `quad`: corners `s0,t0, s1,t1, s2,t2, s3,t3` in order around the pixel
///   (either winding; bow-ties are split into their lobes, collinear or
///   coincident corners give line and point samples), in texture
///   coordinates (one unit texture per unit square, t down).
/// - `options`: NULL means repeat on both axes, adaptive, box, default
///   budget.
/// - `out_rgba`: linear premultiplied RGBA (grey g gives g,g,g,1). Set to 0
///   on failure.
/// - `out_stats`: NULL, or stats with `struct_size` set by the caller.
///
/// Thread-safe: any number of threads may call this on one tree at once.
///
/// # Safety
/// `tree` NULL or a live tree; `quad` NULL or 8 readable doubles; `options`
/// NULL or valid; `out_rgba` NULL or 4 writable floats; `out_stats` NULL or
/// a writable stats struct of at least its `struct_size` bytes.
///
/// cbindgen:ptrs-as-arrays=[[quad;8], [out_rgba;4]]
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_filter_footprint(
    tree: *const FragtexTree,
    quad: *const f64,
    delta: f32,
    options: *const FragtexFilterOptions,
    out_rgba: *mut f32,
    out_stats: *mut FragtexFilterStats,
) -> FragtexStatus {
    guard(|| {
        if quad.is_null() {
            if !out_rgba.is_null() && convert::check_aligned(out_rgba, "out_rgba").is_ok() {
                // SAFETY: non-NULL, aligned, writable per the contract.
                unsafe { write_rgba(out_rgba, [0.0; 4]) };
            }
            return Err(null("quad"));
        }
        convert::check_aligned(quad, "quad")?;
        // SAFETY: non-NULL, aligned, 8 readable doubles per the contract.
        let q = unsafe { quad.cast::<[f64; 8]>().read() };
        let corners = [[q[0], q[1]], [q[2], q[3]], [q[4], q[5]], [q[6], q[7]]];
        // SAFETY: forwarded contract.
        unsafe { filter_quad(tree, corners, delta, options, out_rgba, out_stats) }
    })
}

/// The footprint of an OpenImageIO-style lookup: the parallelogram spanned
/// by the screen-space derivatives around (s, t), corners in order
/// `(s,t) - hx - hy, + hx - hy, + hx + hy, - hx + hy` with
/// `hx = (dsdx, dtdx) / 2`, `hy = (dsdy, dtdy) / 2`. Writes 8 doubles.
///
/// # Safety
/// `out_quad` NULL or 8 writable doubles.
///
/// cbindgen:ptrs-as-arrays=[[out_quad;8]]
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_derivatives_quad(
    s: f64,
    t: f64,
    dsdx: f64,
    dtdx: f64,
    dsdy: f64,
    dtdy: f64,
    out_quad: *mut f64,
) -> FragtexStatus {
    guard(|| {
        if out_quad.is_null() {
            return Err(null("out_quad"));
        }
        convert::check_aligned(out_quad, "out_quad")?;
        let q = convert::derivatives_quad(s, t, dsdx, dtdx, dsdy, dtdy);
        let flat = [
            q[0][0], q[0][1], q[1][0], q[1][1], q[2][0], q[2][1], q[3][0], q[3][1],
        ];
        // SAFETY: non-NULL, aligned, 8 writable doubles per the contract.
        unsafe { out_quad.cast::<[f64; 8]>().write(flat) };
        Ok(())
    })
}

/// Drop-in for `TextureSystem::texture(filename, opt, s, t, dsdx, dtdx,
/// dsdy, dtdy, ...)`: filters the parallelogram footprint built from the
/// screen-space derivatives (see `fragtex_derivatives_quad`), exactly as
/// `fragtex_filter_footprint` would with that quad. Other arguments as for
/// `fragtex_filter_footprint`.
///
/// # Safety
/// As for `fragtex_filter_footprint`.
///
/// cbindgen:ptrs-as-arrays=[[out_rgba;4]]
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_filter_derivatives(
    tree: *const FragtexTree,
    s: f64,
    t: f64,
    dsdx: f64,
    dtdx: f64,
    dsdy: f64,
    dtdy: f64,
    delta: f32,
    options: *const FragtexFilterOptions,
    out_rgba: *mut f32,
    out_stats: *mut FragtexFilterStats,
) -> FragtexStatus {
    guard(|| {
        let quad = convert::derivatives_quad(s, t, dsdx, dtdx, dsdy, dtdy);
        // SAFETY: forwarded contract.
        unsafe { filter_quad(tree, quad, delta, options, out_rgba, out_stats) }
    })
}

/// Filter `count` quads at once (for hosts that shade in batches).
///
/// - `quads`: `8 * count` doubles, quad i at `quads + 8 i` (as for
///   `fragtex_filter_footprint`).
/// - `out_rgba`: `4 * count` floats, colour i at `out_rgba + 4 i`.
/// - `out_stats`: NULL, or an array of `count` stats structs whose element
///   size is `out_stats[0].struct_size` (set by the caller, at least
///   `sizeof(FragtexFilterStats)`).
///
/// Every quad is filtered even if some fail; a failed quad's colour is 0.
/// Returns `FRAGTEX_OK` when all succeeded, else the status of the first
/// failure (its index is in the last-error message). `count` 0 is a no-op.
///
/// # Safety
/// `quads` and `out_rgba` NULL or valid for `count` items as above;
/// `out_stats` NULL or valid for `count` elements of its stride.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_filter_batch(
    tree: *const FragtexTree,
    count: usize,
    quads: *const f64,
    delta: f32,
    options: *const FragtexFilterOptions,
    out_rgba: *mut f32,
    out_stats: *mut FragtexFilterStats,
) -> FragtexStatus {
    guard(|| {
        if count == 0 {
            return Ok(());
        }
        if quads.is_null() {
            return Err(null("quads"));
        }
        if out_rgba.is_null() {
            return Err(null("out_rgba"));
        }
        convert::check_aligned(quads, "quads")?;
        convert::check_aligned(out_rgba, "out_rgba")?;
        if count
            .checked_mul(size_of::<[f64; 8]>())
            .is_none_or(|b| b > isize::MAX as usize)
        {
            return Err(Fail::bad_size(format!("count {count} too large")));
        }
        // SAFETY: non-NULL, aligned, `count` quads readable per the contract,
        // total size checked to fit isize.
        let qs = unsafe { std::slice::from_raw_parts(quads.cast::<[f64; 8]>(), count) };
        // SAFETY: as above for `count` RGBA outputs (half the size of qs).
        let outs = unsafe { std::slice::from_raw_parts_mut(out_rgba.cast::<[f32; 4]>(), count) };
        outs.fill([0.0; 4]);
        // SAFETY: forwarded contract.
        let stride = unsafe { convert::stats_size(out_stats)? };
        // SAFETY: forwarded contract.
        let lookup = unsafe { begin_lookup(tree, delta, options)? };
        let mut first_fail: Option<Fail> = None;
        for (i, (q, out)) in qs.iter().zip(outs.iter_mut()).enumerate() {
            let corners = [[q[0], q[1]], [q[2], q[3]], [q[4], q[5]], [q[6], q[7]]];
            match lookup.run(&corners) {
                Ok(f) => {
                    *out = lookup.rgba(&f);
                    if let Some(size) = stride {
                        // SAFETY: element i of `count` elements of `size`
                        // bytes (>= sizeof, a multiple of its alignment:
                        // checked by stats_size), writable per the contract.
                        unsafe {
                            out_stats
                                .cast::<u8>()
                                .add(i * size as usize)
                                .cast::<FragtexFilterStats>()
                                .write(stats_of(&f, size));
                        }
                    }
                }
                Err(mut e) => {
                    if first_fail.is_none() {
                        e.message = format!("quad {i}: {}", e.message);
                        first_fail = Some(e);
                    }
                }
            }
        }
        match first_fail {
            None => Ok(()),
            Some(e) => Err(e),
        }
    })
}

// Compile-time guarantees the ABI relies on.
const _: () = {
    const fn sync<T: Sync + Send>() {}
    sync::<FragtexTree>();
    assert!(size_of::<FragtexFilterOptions>() == 24);
    assert!(size_of::<FragtexFilterStats>() == 72);
    assert!(size_of::<FragtexStatus>() == size_of::<c_int>());
};
