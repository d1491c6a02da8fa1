//! Argument checking and conversion between the C types and the Rust API.
//! Nothing here is visible from C.

use std::path::PathBuf;

use fragtex_core::tree::MAX_GRID_SIDE;
use fragtex_core::{ColourSpace, FilterOptions, Magnification, Mode, Tree, Wrap};

use crate::{
    FragtexFilterOptions, FragtexFilterStats, FragtexStatus, FragtexTree, FragtexTreeOptions,
};

/// A failed call: its status and the message for `fragtex_last_error`.
#[derive(Debug)]
pub(crate) struct Fail {
    pub status: FragtexStatus,
    pub message: String,
}

impl Fail {
    pub fn new(status: FragtexStatus, message: impl Into<String>) -> Fail {
        Fail {
            status,
            message: message.into(),
        }
    }

    pub fn invalid(message: impl Into<String>) -> Fail {
        Fail::new(FragtexStatus::FragtexErrInvalidArgument, message)
    }

    pub fn bad_size(message: impl Into<String>) -> Fail {
        Fail::new(FragtexStatus::FragtexErrBadSize, message)
    }

    fn struct_size(message: impl Into<String>) -> Fail {
        Fail::new(FragtexStatus::FragtexErrStructSize, message)
    }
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
    if p.is_null() {
        return Ok(default);
    }
    check_aligned(p, what)?;
    // SAFETY: non-NULL and aligned for T (hence for its leading u32); the
    // caller guarantees at least the struct_size field is readable.
    let size = unsafe { p.cast::<u32>().read() };
    let ours = size_of::<T>();
    if (size as usize) < ours {
        return Err(Fail::struct_size(format!(
            "{what}.struct_size is {size}, at least {ours} expected (set it to sizeof the struct)"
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
    // SAFETY: aligned, and at least size_of::<T>() bytes readable (checked
    // above against the caller's struct_size); every field is a plain
    // integer, float or nullable pointer, so any bit pattern is valid.
    Ok(unsafe { p.read() })
}

/// Check an optional stats output: `None` for NULL, else its element size
/// (`struct_size`), at least version 1 and a multiple of the alignment.
///
/// # Safety
/// `p` is NULL or points to a readable `struct_size` field.
pub(crate) unsafe fn stats_size(p: *mut FragtexFilterStats) -> Result<Option<u32>, Fail> {
    if p.is_null() {
        return Ok(None);
    }
    check_aligned(p, "out_stats")?;
    // SAFETY: non-NULL, aligned; the caller set struct_size.
    let size = unsafe { p.cast::<u32>().read() };
    let ours = size_of::<FragtexFilterStats>();
    if (size as usize) < ours || size > MAX_STRUCT_SIZE {
        return Err(Fail::struct_size(format!(
            "out_stats->struct_size is {size}, expected sizeof(FragtexFilterStats) = {ours}"
        )));
    }
    if !(size as usize).is_multiple_of(align_of::<FragtexFilterStats>()) {
        return Err(Fail::struct_size(format!(
            "out_stats->struct_size {size} is not a multiple of {}",
            align_of::<FragtexFilterStats>()
        )));
    }
    Ok(Some(size))
}

/// Borrow the tree behind a handle.
///
/// # Safety
/// `p` is NULL or a live handle from `fragtex_tree_from_*`.
pub(crate) unsafe fn tree_ref<'a>(p: *const FragtexTree) -> Result<&'a Tree, Fail> {
    if p.is_null() {
        return Err(Fail::new(
            FragtexStatus::FragtexErrNullPointer,
            "tree is NULL",
        ));
    }
    check_aligned(p, "tree")?;
    // SAFETY: non-NULL, aligned; a live handle is a Box<FragtexTree> that is
    // only ever read (shared) until fragtex_tree_free.
    Ok(unsafe { &(*p).tree })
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

/// Float texels must be finite: report the first offender precisely.
pub(crate) fn check_finite_rows(
    data: &[f32],
    width: u32,
    height: u32,
    channels: u32,
    stride: usize,
) -> Result<(), Fail> {
    let row = width as usize * channels as usize;
    for y in 0..height as usize {
        let r = &data[y * stride..y * stride + row];
        if let Some(i) = r.iter().position(|v| !v.is_finite()) {
            return Err(Fail::new(
                FragtexStatus::FragtexErrNonFinite,
                format!(
                    "pixel ({}, {y}) channel {} is {}",
                    i / channels as usize,
                    i % channels as usize,
                    r[i]
                ),
            ));
        }
    }
    Ok(())
}

pub(crate) fn colour_space(v: u32) -> Result<ColourSpace, Fail> {
    match v {
        0 => Ok(ColourSpace::Srgb),
        1 => Ok(ColourSpace::Linear),
        _ => Err(Fail::invalid(format!(
            "colour space {v} (0 sRGB, 1 linear)"
        ))),
    }
}

pub(crate) fn vector_depth(v: u32) -> Result<Option<u8>, Fail> {
    match v {
        0 => Ok(None),
        1..=255 => Ok(Some(v as u8)),
        _ => Err(Fail::invalid(format!(
            "vector depth {v} (0 default, 1..255)"
        ))),
    }
}

#[cfg(unix)]
pub(crate) fn path_from_bytes(b: &[u8]) -> Result<PathBuf, Fail> {
    use std::os::unix::ffi::OsStrExt;
    Ok(PathBuf::from(std::ffi::OsStr::from_bytes(b)))
}

#[cfg(not(unix))]
pub(crate) fn path_from_bytes(b: &[u8]) -> Result<PathBuf, Fail> {
    std::str::from_utf8(b)
        .map(PathBuf::from)
        .map_err(|_| Fail::invalid("path is not UTF-8"))
}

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

pub(crate) fn default_filter_options() -> FragtexFilterOptions {
    FragtexFilterOptions {
        struct_size: size_of::<FragtexFilterOptions>() as u32,
        wrap_s: 0,
        wrap_t: 0,
        mode: 0,
        magnification: 0,
        budget: 0,
    }
}

fn wrap(v: u32, axis: &str) -> Result<Wrap, Fail> {
    match v {
        0 => Ok(Wrap::Repeat),
        1 => Ok(Wrap::Clamp),
        2 => Ok(Wrap::Mirror),
        3 => Ok(Wrap::Black),
        _ => Err(Fail::invalid(format!(
            "{axis} {v} (0 repeat, 1 clamp, 2 mirror, 3 black)"
        ))),
    }
}

pub(crate) fn filter_options(o: &FragtexFilterOptions) -> Result<FilterOptions, Fail> {
    let d = FilterOptions::default();
    Ok(FilterOptions {
        wrap: [wrap(o.wrap_s, "wrap_s")?, wrap(o.wrap_t, "wrap_t")?],
        mode: match o.mode {
            0 => Mode::Adaptive,
            1 => Mode::Strips,
            2 => Mode::Descent,
            v => {
                return Err(Fail::invalid(format!(
                    "mode {v} (0 adaptive, 1 strips, 2 descent)"
                )));
            }
        },
        magnification: match o.magnification {
            0 => Magnification::Box,
            1 => Magnification::Bilinear,
            v => {
                return Err(Fail::invalid(format!(
                    "magnification {v} (0 box, 1 bilinear)"
                )));
            }
        },
        budget: if o.budget == 0 { d.budget } else { o.budget },
    })
}

/// The tree's channels as 4 floats RGBA: grey `g` gives `(g, g, g, 1)`,
/// grey+alpha `(g, a)` gives `(g, g, g, a)`, RGB gives `(r, g, b, 1)`.
pub(crate) fn to_rgba(c: [f32; 4], channels: u8) -> [f32; 4] {
    match channels {
        1 => [c[0], c[0], c[0], 1.0],
        2 => [c[0], c[0], c[0], c[1]],
        3 => [c[0], c[1], c[2], 1.0],
        _ => c,
    }
}

/// The parallelogram footprint of an OpenImageIO-style lookup, corners in
/// order around: `p - hx - hy, p + hx - hy, p + hx + hy, p - hx + hy`.
pub(crate) fn derivatives_quad(
    s: f64,
    t: f64,
    dsdx: f64,
    dtdx: f64,
    dsdy: f64,
    dtdy: f64,
) -> [[f64; 2]; 4] {
    let (hxs, hxt) = (0.5 * dsdx, 0.5 * dtdx);
    let (hys, hyt) = (0.5 * dsdy, 0.5 * dtdy);
    [
        [s - hxs - hys, t - hxt - hyt],
        [s + hxs - hys, t + hxt - hyt],
        [s + hxs + hys, t + hxt + hyt],
        [s - hxs + hys, t - hxt + hyt],
    ]
}
