//! Checks on the pointers C callers pass: NULL, alignment, versioned
//! structs, handles, strings and pixel memory. Each turns a bad pointer
//! into a [`Fail`] before anything reads through it.

use std::ffi::{CStr, c_char};
use std::path::PathBuf;

use fragtex_core::texture::tree::MAX_GRID_SIDE;

use crate::convert::path_from_bytes;
use crate::error::{Fail, FragtexStatus};

pub(crate) fn null(what: &str) -> Fail {
    Fail::new(
        FragtexStatus::FragtexErrNullPointer,
        format!("{what} is NULL"),
    )
}

/// Pointers must be aligned for their type before we read or write through
/// them; a misaligned pointer is an invalid argument, not a crash.
pub(crate) fn check_aligned<T>(p: *const T, what: &str) -> Result<(), Fail> {
    if p.is_aligned() {
        Ok(())
    } else {
        Err(Fail::invalid(format!(
            "{what} is not aligned to {} bytes",
            align_of::<T>()
        )))
    }
}

/// A pointer argument that must be given: NULL is
/// `FRAGTEX_ERR_NULL_POINTER`, a misaligned one an invalid argument
/// ([`check_aligned`]), in that order.
pub(crate) fn non_null_aligned<T>(p: *const T, what: &str) -> Result<(), Fail> {
    if p.is_null() {
        return Err(null(what));
    }
    check_aligned(p, what)
}

/// Largest `struct_size` accepted from a caller: far above any version.
const MAX_STRUCT_SIZE: u32 = 4096;

/// Read a size-versioned input struct (its first field is a `u32`
/// `struct_size`). NULL gives `default`. A caller struct smaller than
/// version 1 is refused; a larger one (a newer header) is accepted when the
/// fields this library does not know are all zero (the Linux
/// `copy_struct_from_user` rule), so a newer caller asking for a feature this
/// library lacks gets an error rather than silently losing it.
///
/// # Safety
/// `p` is NULL or points to at least `struct_size` readable bytes.
pub(crate) unsafe fn read_versioned<T: Copy>(
    p: *const T,
    default: T,
    what: &str,
) -> Result<T, Fail> {
    // SAFETY: forwarded contract.
    unsafe { read_versioned_from(p, default, what, size_of::<T>()) }
}

/// [`read_versioned`] for a struct that has grown: any `struct_size` from
/// `v1` (its first version's size) up is accepted, and the fields past the
/// caller's `struct_size` (an older header's caller does not know them)
/// keep their values in `default`.
///
/// # Safety
/// `p` is NULL or points to at least `struct_size` readable bytes; `T`'s
/// fields are plain integers, floats or nullable pointers (any bit pattern
/// is valid) and it has no padding.
pub(crate) unsafe fn read_versioned_from<T: Copy>(
    p: *const T,
    default: T,
    what: &str,
    v1: usize,
) -> Result<T, Fail> {
    if p.is_null() {
        return Ok(default);
    }
    check_aligned(p, what)?;
    // SAFETY: non-NULL and aligned for T (hence for its leading u32); the
    // caller guarantees at least the struct_size field is readable.
    let size = unsafe { p.cast::<u32>().read() };
    let ours = size_of::<T>();
    if (size as usize) < v1 {
        let at_least = if v1 == ours {
            format!("at least {ours} expected")
        } else {
            format!("{ours} expected, or at least {v1} (its first version)")
        };
        return Err(Fail::struct_size(format!(
            "{what}.struct_size is {size}, {at_least} (set it to sizeof the struct)"
        )));
    }
    if size > MAX_STRUCT_SIZE {
        return Err(Fail::struct_size(format!(
            "{what}.struct_size is {size}, more than {MAX_STRUCT_SIZE}"
        )));
    }
    if size as usize > ours {
        // SAFETY: the caller guarantees `size` readable bytes at p.
        let tail =
            unsafe { std::slice::from_raw_parts(p.cast::<u8>().add(ours), size as usize - ours) };
        if tail.iter().any(|&b| b != 0) {
            return Err(Fail::struct_size(format!(
                "{what} has fields beyond the {ours} bytes this library knows set: \
                 the library is older than the header"
            )));
        }
    }
    let mut out = default;
    let n = (size as usize).min(ours);
    // SAFETY: the caller guarantees `size >= n` readable bytes at p; `out`
    // is a T (n <= size_of::<T>() writable bytes); they don't overlap; any
    // bit pattern is a valid T per the contract.
    unsafe {
        std::ptr::copy_nonoverlapping(p.cast::<u8>(), (&raw mut out).cast::<u8>(), n);
    }
    Ok(out)
}

/// Borrow the object behind a handle (`what` names it in the message).
///
/// # Safety
/// `p` is NULL or a live handle: a `Box<T>` leaked by this library and only
/// read (shared) until it is freed.
pub(crate) unsafe fn try_ref<'a, T>(p: *const T, what: &str) -> Result<&'a T, Fail> {
    non_null_aligned(p, what)?;
    // SAFETY: non-NULL, aligned; a live handle is only ever read (shared)
    // until it is freed, per the contract.
    Ok(unsafe { &*p })
}

/// Clear an output handle slot (`*out = NULL`) after checking it, so a
/// failed constructor leaves a defined value.
///
/// # Safety
/// `out` is NULL or writable for one pointer.
pub(crate) unsafe fn clear_out<T>(out: *mut *mut T, what: &str) -> Result<(), Fail> {
    non_null_aligned(out, what)?;
    // SAFETY: non-NULL, aligned, writable per the contract.
    unsafe { out.write(std::ptr::null_mut()) };
    Ok(())
}

/// A NUL-terminated path argument (bytes as the OS takes them).
///
/// # Safety
/// `p` is NULL or a NUL-terminated string.
pub(crate) unsafe fn path_arg(p: *const c_char, what: &str) -> Result<PathBuf, Fail> {
    if p.is_null() {
        return Err(null(what));
    }
    // SAFETY: non-NULL; the caller guarantees a NUL-terminated string.
    let bytes = unsafe { CStr::from_ptr(p) }.to_bytes();
    path_from_bytes(bytes)
}

/// The caller's pixel memory as a slice of samples, after checking shape
/// and stride; returns the slice and the stride in samples.
///
/// # Safety
/// `p` is NULL or points to `stride * (height - 1) + row` readable bytes
/// (as documented on the builders).
pub(crate) unsafe fn sample_slice<'a, T>(
    p: *const T,
    width: u32,
    height: u32,
    channels: u32,
    row_stride_bytes: usize,
) -> Result<(&'a [T], usize), Fail> {
    if p.is_null() {
        return Err(Fail::new(
            FragtexStatus::FragtexErrNullPointer,
            "pixels is NULL",
        ));
    }
    check_aligned(p, "pixels")?;
    if width == 0 || height == 0 || width > MAX_GRID_SIDE || height > MAX_GRID_SIDE {
        return Err(Fail::bad_size(format!(
            "image {width} x {height}: each side must be 1..={MAX_GRID_SIDE}"
        )));
    }
    if !(1..=4).contains(&channels) {
        return Err(Fail::bad_size(format!(
            "{channels} channels (1 to 4 supported)"
        )));
    }
    let sample = size_of::<T>();
    // width, channels are bounded above: no overflow in u64 (nor in usize
    // on 64-bit targets; checked anyway).
    let row_bytes = (width as usize)
        .checked_mul(channels as usize * sample)
        .ok_or_else(|| Fail::bad_size("row size overflows"))?;
    let stride = if row_stride_bytes == 0 {
        row_bytes
    } else {
        row_stride_bytes
    };
    if !stride.is_multiple_of(sample) {
        return Err(Fail::bad_size(format!(
            "row stride {stride} bytes is not a multiple of the sample size {sample}"
        )));
    }
    if stride < row_bytes {
        return Err(Fail::bad_size(format!(
            "row stride {stride} bytes is less than a row ({row_bytes} bytes = \
             {width} x {channels} x {sample})"
        )));
    }
    let total = stride
        .checked_mul(height as usize - 1)
        .and_then(|v| v.checked_add(row_bytes))
        .filter(|&v| v <= isize::MAX as usize)
        .ok_or_else(|| Fail::bad_size("image size overflows"))?;
    // SAFETY: non-NULL, aligned for T, `total` bytes (a multiple of the
    // sample size) readable per the caller contract, total <= isize::MAX.
    let data = unsafe { std::slice::from_raw_parts(p, total / sample) };
    Ok((data, stride / sample))
}

/// Write a `(width, height)` pair through two checked pointers.
///
/// # Safety
/// Both NULL or writable.
pub(crate) unsafe fn write_size(
    (w, h): (u32, u32),
    out_width: *mut u32,
    out_height: *mut u32,
) -> Result<(), Fail> {
    if out_width.is_null() {
        return Err(null("out_width"));
    }
    if out_height.is_null() {
        return Err(null("out_height"));
    }
    check_aligned(out_width, "out_width")?;
    check_aligned(out_height, "out_height")?;
    // SAFETY: non-NULL, aligned, writable per the contract.
    unsafe {
        out_width.write(w);
        out_height.write(h);
    }
    Ok(())
}

/// Check an optional versioned output struct (its first field a `u32`
/// `struct_size` the caller set): `None` for NULL, else the caller's
/// `struct_size`, at least this library's `size_of::<T>()` (`name` is the C
/// type's, for the message).
///
/// # Safety
/// `p` is NULL or points to a readable `struct_size` field.
pub(crate) unsafe fn out_struct_size<T>(p: *mut T, name: &str) -> Result<Option<u32>, Fail> {
    // SAFETY: forwarded contract.
    unsafe { out_struct_size_from(p, name, size_of::<T>()) }
}

/// [`out_struct_size`] for a struct that has grown: any `struct_size` from
/// `v1` (its first version's size) up is accepted; write it with
/// [`write_out_prefix`].
///
/// # Safety
/// `p` is NULL or points to a readable `struct_size` field.
pub(crate) unsafe fn out_struct_size_from<T>(
    p: *mut T,
    name: &str,
    v1: usize,
) -> Result<Option<u32>, Fail> {
    if p.is_null() {
        return Ok(None);
    }
    check_aligned(p, "out_stats")?;
    // SAFETY: non-NULL, aligned; the caller set struct_size.
    let size = unsafe { p.cast::<u32>().read() };
    if (size as usize) < v1 || size > MAX_STRUCT_SIZE {
        return Err(Fail::struct_size(format!(
            "out_stats->struct_size is {size}, expected sizeof({name}) = {} (or at least {v1}, its first version)",
            size_of::<T>()
        )));
    }
    Ok(Some(size))
}

/// Write the first `min(size, sizeof(T))` bytes of `value` to `p`: the
/// fields a caller compiled against an older (smaller) header knows, and
/// nothing past its `struct_size`.
///
/// # Safety
/// `p` non-NULL, aligned and writable for `size` bytes; `T` has no padding
/// (every byte of `value` initialised).
pub(crate) unsafe fn write_out_prefix<T: Copy>(p: *mut T, value: &T, size: u32) {
    let n = (size as usize).min(size_of::<T>());
    // SAFETY: `value` is n initialised bytes (no padding, per the
    // contract); `p` is writable for n <= size bytes; they don't overlap.
    unsafe {
        std::ptr::copy_nonoverlapping((value as *const T).cast::<u8>(), p.cast::<u8>(), n);
    }
}
