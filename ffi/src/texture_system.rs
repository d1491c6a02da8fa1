//! Textures by file name through the C ABI: a `FragtexTextureSystem`
//! (`fragtex_core::system::TextureSystem`) answers lookups by name or by
//! handle, from OpenImageIO-style derivatives or a footprint quad, the way an
//! OpenImageIO `TextureSystem` does (search path, UDIM patterns, wrap from
//! file metadata, channels and fill, missing colour), with invalidation,
//! stats and an error log.

use std::collections::HashMap;
use std::ffi::{CStr, CString, c_char, c_int};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Mutex;

use fragtex_core::system::{
    Channels, FileStats, Gradient, Handle, LookupOptions, PixelFootprint, SystemOptions,
    TextureSystem, Widen, names,
};

use crate::convert;
use crate::error::{Fail, FragtexStatus};
use crate::panic::guard;
use crate::ptr::{
    check_aligned, clear_out, non_null_aligned, null, out_struct_size, read_versioned, try_ref,
};

/// A texture system: textures by file name, opened on first use and kept
/// until invalidated. Created by `fragtex_texture_system_new`, released by
/// `fragtex_texture_system_free`. Thread-safe: any number of threads may
/// look up, resolve handles, invalidate and read stats at once.
pub struct FragtexTextureSystem {
    system: TextureSystem,
    /// Handles handed out, one per name, alive until the system is freed.
    handles: Mutex<HashMap<String, Box<FragtexTextureHandle>>>,
    /// C copies of the names and paths stats return, one per distinct
    /// string, alive until the system is freed.
    strings: Mutex<HashMap<String, CString>>,
}

/// A file name resolved once by `fragtex_texture_system_handle`: lookups by
/// handle skip the name's hashing. Owned by its system (never freed by the
/// caller), valid until `fragtex_texture_system_free`.
pub struct FragtexTextureHandle {
    handle: Handle,
}

/// How a texture system turns integer-coded files into values.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[allow(clippy::enum_variant_names)]
pub enum FragtexColourRule {
    /// Values as stored (the default), as OpenImageIO's TextureSystem
    /// returns them: 8-bit codes / 255, 16-bit codes / 65535, floats as
    /// they are; no colour conversion.
    FragtexColourAsStored = 0,
    /// Integer colour channels decoded from sRGB to linear (alpha never);
    /// floats as stored.
    FragtexColourSrgb = 1,
}

/// Wrap mode of a texture-system lookup, numbered as OpenImageIO's
/// `TextureOpt::Wrap`.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[allow(clippy::enum_variant_names)]
pub enum FragtexTextureWrap {
    /// The file's own wrap modes (the `wrapmodes` metadata `maketx` writes;
    /// black for files without it), as OpenImageIO's `WrapDefault`.
    FragtexTextureWrapDefault = 0,
    /// Transparent black outside the texture.
    FragtexTextureWrapBlack = 1,
    /// Edge texels extend outwards.
    FragtexTextureWrapClamp = 2,
    /// The texture repeats.
    FragtexTextureWrapPeriodic = 3,
    /// The texture repeats mirrored.
    FragtexTextureWrapMirror = 4,
}

/// Options of a texture system. Initialise with
/// `fragtex_texture_system_options_default`, or zero it and set
/// `struct_size` (all-zero fields are the defaults). NULL means all
/// defaults.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct FragtexTextureSystemOptions {
    /// `sizeof(FragtexTextureSystemOptions)` as the caller compiled it.
    pub struct_size: u32,
    /// A `FragtexColourRule`; default values as stored.
    pub colour_rule: u32,
    /// Non-zero: lookups on missing or unreadable files (that bring no
    /// missing colour of their own) return `missing_colour` (channels past 4
    /// the lookup's fill); 0: they return the fill in every channel.
    pub has_missing_colour: u32,
    /// Tree depth for SVG files; 0 = the library default.
    pub vector_depth: u32,
    /// See `has_missing_colour`.
    pub missing_colour: [f32; 4],
    /// Default delta of lookups (> 0); 0 = 0.05.
    pub delta: f32,
    /// Reserved, must be 0.
    pub reserved: u32,
    /// Texture memory cap in MB (OpenImageIO's `max_memory_MB`); 0 keeps
    /// the cap in force (1024 unless set). Files load through the process's
    /// one bounded texture cache, so the cap is the process's, shared with
    /// every texture system and render (the last value set wins; see
    /// `fragtex_texture_cache_set_max_memory_mb`). Below 4 is an error.
    pub max_memory_mb: u64,
    /// Directories searched for relative names that do not exist as given,
    /// `"dir1:dir2"` (OpenImageIO's `searchpath`; `;` also separates), or
    /// NULL. Copied.
    pub search_path: *const c_char,
}

/// Options of one texture-system lookup (OpenImageIO's `TextureOpt`).
/// Initialise with `fragtex_texture_opt_default`, or zero it and set
/// `struct_size` (all-zero fields are the defaults). NULL means all
/// defaults.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct FragtexTextureOpt {
    /// `sizeof(FragtexTextureOpt)` as the caller compiled it.
    pub struct_size: u32,
    /// A `FragtexTextureWrap` for s; default: the file's.
    pub wrap_s: u32,
    /// A `FragtexTextureWrap` for t; default: the file's.
    pub wrap_t: u32,
    /// File channel of result channel 0 (OpenImageIO's `firstchannel`).
    pub first_channel: u32,
    /// Value of result channels past the file's (OpenImageIO's `fill`).
    pub fill: f32,
    /// Delta of this lookup (> 0); 0 = the system's default.
    pub delta: f32,
    /// Footprint width multiplier in s (OpenImageIO's `swidth`: it scales
    /// `dsdx` and `dsdy`, or a quad about its centre along s); 0 = 1. A tiny
    /// positive value gives a line footprint.
    pub swidth: f32,
    /// The same in t (`twidth`, scaling `dtdx` and `dtdy`).
    pub twidth: f32,
    /// Blur in s, in fractions of the texture (OpenImageIO's `sblur`): the
    /// footprint grows by it along s (each corner moves out by half).
    pub sblur: f32,
    /// The same in t (`tblur`).
    pub tblur: f32,
    /// Non-zero: t counts up from the bottom of each texture (of each UDIM
    /// tile, after the tile is chosen), OpenImageIO's `flip_t`.
    pub flip_t: u32,
    /// Non-zero: grey files answer channels 0..2 with their grey and 3 with
    /// their alpha (OpenImageIO's `gray_to_rgb`).
    pub grey_to_rgb: u32,
    /// A `FragtexMode`.
    pub mode: u32,
    /// A `FragtexMagnification`.
    pub magnification: u32,
    /// Work budget (as `FragtexFilterOptions.budget`); 0 = the default.
    pub budget: u32,
    /// Reserved, must be 0.
    pub reserved: u32,
    /// NULL, or `nchannels` floats returned for a missing or unreadable
    /// file instead of the system's missing colour.
    pub missing_colour: *const f32,
}

/// Totals of a texture system, filled by `fragtex_texture_system_stats`.
/// The caller sets `struct_size = sizeof(FragtexTextureSystemStats)`.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct FragtexTextureSystemStats {
    /// `sizeof(FragtexTextureSystemStats)` as the caller compiled it.
    pub struct_size: u32,
    /// Reserved (0).
    pub reserved: u32,
    /// Files named so far (UDIM tiles counted as files).
    pub files: u64,
    /// Files open (resident) now.
    pub files_open: u64,
    /// Files whose last open failed (missing or unreadable).
    pub files_failed: u64,
    /// UDIM patterns named so far.
    pub udim_patterns: u64,
    /// Lookups answered.
    pub lookups: u64,
    /// Lookups that met a missing or unreadable file.
    pub failed_lookups: u64,
    /// Files opened (read and built).
    pub opens: u64,
    /// Seconds the opens took, in total.
    pub open_seconds: f64,
    /// Bytes held by open textures (trees and tables).
    pub bytes: u64,
    /// Files invalidated.
    pub invalidations: u64,
    /// The memory cap in force, bytes (not enforced yet; see
    /// `FragtexTextureSystemOptions.max_memory_mb`).
    pub max_memory_bytes: u64,
}

/// Figures of one file, filled by `fragtex_texture_system_file_stats`.
/// The caller sets `struct_size = sizeof(FragtexTextureFileStats)`.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct FragtexTextureFileStats {
    /// `sizeof(FragtexTextureFileStats)` as the caller compiled it.
    pub struct_size: u32,
    /// 1 if the file is open (resident) now.
    pub open: u32,
    /// 1 if its last open failed.
    pub failed: u32,
    /// Width of the open texture in texels (0 if not open).
    pub width: u32,
    /// Height of the open texture in texels (0 if not open).
    pub height: u32,
    /// Channels of the open texture (0 if not open).
    pub channels: u32,
    /// The name as looked up (a UDIM tile: the pattern with its tile
    /// substituted). Owned by the system, valid until it is freed.
    pub name: *const c_char,
    /// The file it resolved to when last opened, or NULL. Owned by the
    /// system, valid until it is freed.
    pub path: *const c_char,
    /// Format read ("tiff", "png", "jpeg", "exr", "svg", "ftree", "image";
    /// "" if not open). Static.
    pub format: *const c_char,
    /// Lookups answered from this file.
    pub lookups: u64,
    /// Lookups that found it missing or unreadable.
    pub failed_lookups: u64,
    /// Times it was opened, and the seconds that took in total.
    pub opens: u64,
    pub open_seconds: f64,
    /// Bytes its open texture holds (tree and tables).
    pub bytes: u64,
    /// Times it was invalidated.
    pub invalidations: u64,
}

fn default_system_options() -> FragtexTextureSystemOptions {
    FragtexTextureSystemOptions {
        struct_size: size_of::<FragtexTextureSystemOptions>() as u32,
        colour_rule: 0,
        has_missing_colour: 0,
        vector_depth: 0,
        missing_colour: [0.0; 4],
        delta: 0.0,
        reserved: 0,
        max_memory_mb: 0,
        search_path: std::ptr::null(),
    }
}

fn default_texture_opt() -> FragtexTextureOpt {
    FragtexTextureOpt {
        struct_size: size_of::<FragtexTextureOpt>() as u32,
        wrap_s: 0,
        wrap_t: 0,
        first_channel: 0,
        fill: 0.0,
        delta: 0.0,
        swidth: 0.0,
        twidth: 0.0,
        sblur: 0.0,
        tblur: 0.0,
        flip_t: 0,
        grey_to_rgb: 0,
        mode: 0,
        magnification: 0,
        budget: 0,
        reserved: 0,
        missing_colour: std::ptr::null(),
    }
}

/// The default texture-system options (values as stored, no missing
/// colour, delta 0.05, no search path), with `struct_size` set.
///
/// # Safety
/// `out` NULL or writable for one `FragtexTextureSystemOptions`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_texture_system_options_default(
    out: *mut FragtexTextureSystemOptions,
) -> FragtexStatus {
    guard(|| {
        non_null_aligned(out, "out")?;
        // SAFETY: non-NULL, aligned, writable per the contract.
        unsafe { out.write(default_system_options()) };
        Ok(())
    })
}

/// The default lookup options (the file's wrap, channel 0 first, fill 0,
/// the system's delta, width 1, no blur), with `struct_size` set.
///
/// # Safety
/// `out` NULL or writable for one `FragtexTextureOpt`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_texture_opt_default(out: *mut FragtexTextureOpt) -> FragtexStatus {
    guard(|| {
        non_null_aligned(out, "out")?;
        // SAFETY: non-NULL, aligned, writable per the contract.
        unsafe { out.write(default_texture_opt()) };
        Ok(())
    })
}

/// Create a texture system. On success `*out_ts` is a new system (release
/// it with `fragtex_texture_system_free`); on failure it is set to NULL.
///
/// # Safety
/// `options` NULL or valid for its `struct_size`, its `search_path` NULL or
/// a NUL-terminated string; `out_ts` NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_texture_system_new(
    options: *const FragtexTextureSystemOptions,
    out_ts: *mut *mut FragtexTextureSystem,
) -> FragtexStatus {
    guard(|| {
        // SAFETY: forwarded contract.
        unsafe { clear_out(out_ts, "out_ts")? };
        // SAFETY: forwarded contract.
        let o = unsafe { read_versioned(options, default_system_options(), "options")? };
        if o.reserved != 0 {
            return Err(Fail::invalid("options.reserved must be 0"));
        }
        let colour_space = convert::colour_rule(o.colour_rule)?;
        let delta = match o.delta {
            0.0 => fragtex_core::system::DEFAULT_DELTA,
            d if !d.is_finite() => {
                return Err(Fail::new(
                    FragtexStatus::FragtexErrNonFinite,
                    format!("options.delta is {d}"),
                ));
            }
            d if d < 0.0 => return Err(Fail::invalid(format!("options.delta {d} must be > 0"))),
            d => f64::from(d),
        };
        let missing_colour = if o.has_missing_colour != 0 {
            if o.missing_colour.iter().any(|v| !v.is_finite()) {
                return Err(Fail::new(
                    FragtexStatus::FragtexErrNonFinite,
                    "options.missing_colour holds NaN or infinity",
                ));
            }
            Some(o.missing_colour)
        } else {
            None
        };
        let search_path = if o.search_path.is_null() {
            Vec::new()
        } else {
            // SAFETY: non-NULL, NUL-terminated per the contract.
            let s = unsafe { CStr::from_ptr(o.search_path) };
            names::parse_search_path(&s.to_string_lossy())
        };
        let system = TextureSystem::new(SystemOptions {
            search_path,
            delta,
            colour_space,
            missing_colour,
            max_memory_bytes: o.max_memory_mb.saturating_mul(1 << 20),
            vector_depth: convert::vector_depth(o.vector_depth)?,
        })?;
        let ts = Box::new(FragtexTextureSystem {
            system,
            handles: Mutex::new(HashMap::new()),
            strings: Mutex::new(HashMap::new()),
        });
        // SAFETY: checked by clear_out.
        unsafe { out_ts.write(Box::into_raw(ts)) };
        Ok(())
    })
}

/// Release a texture system, its textures and its handles. NULL is a
/// no-op. No other thread may use it (or its handles) any more.
///
/// # Safety
/// `ts` NULL or a system from `fragtex_texture_system_new`, not freed yet.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_texture_system_free(ts: *mut FragtexTextureSystem) {
    if ts.is_null() {
        return;
    }
    let _ = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: from Box::into_raw in fragtex_texture_system_new, freed
        // once per the contract.
        drop(unsafe { Box::from_raw(ts) });
    }));
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// # Safety
/// `ts` NULL or live.
unsafe fn system_ref<'a>(
    ts: *const FragtexTextureSystem,
) -> Result<&'a FragtexTextureSystem, Fail> {
    // SAFETY: forwarded contract.
    unsafe { try_ref(ts, "ts") }
}

/// # Safety
/// `p` NULL or a NUL-terminated string.
unsafe fn name_arg<'a>(p: *const c_char, what: &str) -> Result<&'a str, Fail> {
    if p.is_null() {
        return Err(null(what));
    }
    // SAFETY: non-NULL, NUL-terminated per the contract.
    unsafe { CStr::from_ptr(p) }
        .to_str()
        .map_err(|_| Fail::invalid(format!("{what} is not UTF-8")))
}

/// Replace the search path (`"dir1:dir2"`, or NULL for none) for files
/// opened from now on.
///
/// # Safety
/// `ts` NULL or live; `search_path` NULL or a NUL-terminated string.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_texture_system_set_search_path(
    ts: *const FragtexTextureSystem,
    search_path: *const c_char,
) -> FragtexStatus {
    guard(|| {
        // SAFETY: forwarded contract.
        let ts = unsafe { system_ref(ts)? };
        let dirs = if search_path.is_null() {
            Vec::new()
        } else {
            // SAFETY: non-NULL, NUL-terminated per the contract.
            names::parse_search_path(&unsafe { CStr::from_ptr(search_path) }.to_string_lossy())
        };
        ts.system.set_search_path(dirs);
        Ok(())
    })
}

/// Resolve `filename` once: `*out_handle` is the system's handle for it
/// (the same pointer for the same name every time), owned by the system
/// and valid until `fragtex_texture_system_free`. A missing file still
/// gets a handle: lookups on it report the file.
///
/// # Safety
/// `ts` NULL or live; `filename` NULL or a NUL-terminated string;
/// `out_handle` NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_texture_system_handle(
    ts: *const FragtexTextureSystem,
    filename: *const c_char,
    out_handle: *mut *mut FragtexTextureHandle,
) -> FragtexStatus {
    guard(|| {
        // SAFETY: forwarded contract.
        unsafe { clear_out(out_handle, "out_handle")? };
        // SAFETY: forwarded contract.
        let ts = unsafe { system_ref(ts)? };
        // SAFETY: forwarded contract.
        let name = unsafe { name_arg(filename, "filename")? };
        let mut handles = lock(&ts.handles);
        let h = handles.entry(name.to_owned()).or_insert_with(|| {
            Box::new(FragtexTextureHandle {
                handle: ts.system.handle(name),
            })
        });
        let p: *mut FragtexTextureHandle = &mut **h;
        // SAFETY: checked by clear_out; the box lives until the system is
        // freed (boxes do not move when the map grows).
        unsafe { out_handle.write(p) };
        Ok(())
    })
}

/// 1 if `handle` names a UDIM pattern (a texture per tile), else 0 (also
/// for NULL).
///
/// # Safety
/// `handle` NULL or a handle of a live system.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_texture_handle_is_udim(
    handle: *const FragtexTextureHandle,
) -> c_int {
    catch_unwind(|| {
        // SAFETY: forwarded contract.
        unsafe { try_ref(handle, "handle") }.map_or(0, |h| c_int::from(h.handle.is_udim()))
    })
    .unwrap_or(0)
}

/// Checked, converted options of one lookup.
struct Lookup<'a> {
    ts: &'a FragtexTextureSystem,
    options: LookupOptions<'a>,
    out: &'a mut [f32],
    gradient: Gradient<'a>,
}

/// # Safety
/// As for `fragtex_texture`.
unsafe fn begin<'a>(
    ts: *const FragtexTextureSystem,
    opts: *const FragtexTextureOpt,
    nchannels: c_int,
    out: *mut f32,
    out_dresultds: *mut f32,
    out_dresultdt: *mut f32,
) -> Result<Lookup<'a>, Fail> {
    if !(1..=4096).contains(&nchannels) {
        return Err(Fail::invalid(format!("nchannels {nchannels} (1 to 4096)")));
    }
    let n = nchannels as usize;
    non_null_aligned(out, "out")?;
    // SAFETY: non-NULL, aligned, nchannels writable floats per the contract.
    let out = unsafe { std::slice::from_raw_parts_mut(out, n) };
    out.fill(0.0);
    let gradient = match (out_dresultds.is_null(), out_dresultdt.is_null()) {
        (true, true) => None,
        (false, false) => {
            check_aligned(out_dresultds, "out_dresultds")?;
            check_aligned(out_dresultdt, "out_dresultdt")?;
            // SAFETY: non-NULL, aligned, nchannels writable floats each per
            // the contract.
            unsafe {
                Some((
                    std::slice::from_raw_parts_mut(out_dresultds, n),
                    std::slice::from_raw_parts_mut(out_dresultdt, n),
                ))
            }
        }
        _ => {
            return Err(Fail::invalid(
                "out_dresultds and out_dresultdt must both be NULL or both be set",
            ));
        }
    };
    // SAFETY: forwarded contract.
    let ts = unsafe { system_ref(ts)? };
    // SAFETY: forwarded contract.
    let o = unsafe { read_versioned(opts, default_texture_opt(), "opts")? };
    if o.reserved != 0 {
        return Err(Fail::invalid("opts.reserved must be 0"));
    }
    let missing = if o.missing_colour.is_null() {
        None
    } else {
        check_aligned(o.missing_colour, "opts.missing_colour")?;
        // SAFETY: non-NULL, aligned, nchannels readable floats per the
        // contract.
        Some(unsafe { std::slice::from_raw_parts(o.missing_colour, n) })
    };
    let filter = convert::filter_options(&crate::lookup::FragtexFilterOptions {
        struct_size: 0,
        wrap_s: 0,
        wrap_t: 0,
        mode: o.mode,
        magnification: o.magnification,
        budget: o.budget,
        // derivative footprints are parallelograms: affine, uniform
        weighting: 0,
    })?;
    let finite = |v: f32, what: &str| -> Result<f64, Fail> {
        if v.is_finite() {
            Ok(f64::from(v))
        } else {
            Err(Fail::new(
                FragtexStatus::FragtexErrNonFinite,
                format!("opts.{what} is {v}"),
            ))
        }
    };
    let width = |v: f32, what: &str| -> Result<f64, Fail> {
        let v = finite(v, what)?;
        if v < 0.0 {
            return Err(Fail::invalid(format!("opts.{what} {v} must be >= 0")));
        }
        Ok(if v == 0.0 { 1.0 } else { v })
    };
    let blur = |v: f32, what: &str| -> Result<f64, Fail> {
        let v = finite(v, what)?;
        if v < 0.0 {
            return Err(Fail::invalid(format!("opts.{what} {v} must be >= 0")));
        }
        Ok(v)
    };
    let delta = match o.delta {
        0.0 => None,
        d => Some(finite(d, "delta")?),
    };
    let options = LookupOptions {
        wrap: [
            convert::texture_wrap(o.wrap_s, "opts.wrap_s")?,
            convert::texture_wrap(o.wrap_t, "opts.wrap_t")?,
        ],
        channels: Channels {
            first: o.first_channel as usize,
            fill: o.fill,
            grey_to_rgb: o.grey_to_rgb != 0,
        },
        missing_colour: missing,
        delta,
        widen: Widen {
            width: [width(o.swidth, "swidth")?, width(o.twidth, "twidth")?],
            blur: [blur(o.sblur, "sblur")?, blur(o.tblur, "tblur")?],
        },
        flip_t: o.flip_t != 0,
        mode: filter.mode,
        magnification: filter.magnification,
        budget: filter.budget,
    };
    Ok(Lookup {
        ts,
        options,
        out,
        gradient,
    })
}

enum Target<'a> {
    Name(&'a str),
    Handle(&'a FragtexTextureHandle),
}

impl Lookup<'_> {
    fn run(self, target: Target<'_>, at: PixelFootprint) -> Result<(), Fail> {
        let sys = &self.ts.system;
        let r = match target {
            Target::Name(n) => sys.texture(n, &self.options, &at, self.out, self.gradient),
            Target::Handle(h) => {
                sys.texture_handle(&h.handle, &self.options, &at, self.out, self.gradient)
            }
        };
        Ok(r?)
    }
}

/// # Safety
/// `quad` NULL or 8 readable doubles.
unsafe fn quad_arg(quad: *const f64) -> Result<[[f64; 2]; 4], Fail> {
    non_null_aligned(quad, "quad")?;
    // SAFETY: non-NULL, aligned, 8 readable doubles per the contract.
    let q = unsafe { quad.cast::<[f64; 8]>().read() };
    Ok([[q[0], q[1]], [q[2], q[3]], [q[4], q[5]], [q[6], q[7]]])
}

/// # Safety
/// `handle` NULL or a handle of a live system.
unsafe fn handle_arg<'a>(
    handle: *const FragtexTextureHandle,
) -> Result<&'a FragtexTextureHandle, Fail> {
    // SAFETY: forwarded contract.
    unsafe { try_ref(handle, "handle") }
}

/// Drop-in for OpenImageIO's `TextureSystem::texture(filename, opt, s, t,
/// dsdx, dtdx, dsdy, dtdy, nchannels, result, dresultds, dresultdt)`: the
/// texture `filename` integrated over the pixel footprint those
/// derivatives span (the parallelogram `(s,t) ± ½(dsdx,dtdx) ±
/// ½(dsdy,dtdy)`, as `fragtex_filter_derivatives`), to the lookup's delta.
///
/// - `filename`: absolute, relative to the working directory, or found
///   through the search path; a UDIM pattern (`<UDIM>`, `<u>`, `<v>`,
///   `<U>`, `<V>`, `<uvtile>`, `<UVTILE>`, `%(UDIM)d`) reads tile 1001 + u +
///   10 v, `u = max(0, int(s))`, `v = max(0, int(t))`, in its own
///   coordinates `s - floor(s)`, `t - floor(t)`, as OpenImageIO. Opened on
///   first use.
/// - `out`: `nchannels` floats, channel c = file channel `first_channel +
///   c` (values as stored, or sRGB-decoded per the system's colour rule;
///   alpha premultiplied as files store it), `fill` past the file's.
/// - `out_dresultds`, `out_dresultdt`: both NULL, or `nchannels` floats
///   each for the result's derivatives in s and t (central differences of
///   the same filter shifted by half the footprint's extent: 4 more
///   lookups; 0 for fill channels and on failure).
///
/// A missing or unreadable file (or UDIM tile) gives `FRAGTEX_ERR_IO` /
/// `FRAGTEX_ERR_DECODE` with `out` = the missing colour (`opts->missing_colour`,
/// else the system's, else the fill), and one line per file in the system's error
/// log; bad arguments give their status with `out` = 0 (`fill` for bad
/// coordinates). Thread-safe.
///
/// # Safety
/// `ts` NULL or live; `filename` NULL or NUL-terminated; `opts` NULL or
/// valid for its `struct_size` (its `missing_colour` NULL or `nchannels`
/// floats); `out` NULL or `nchannels` writable floats; the derivative
/// outputs NULL or `nchannels` writable floats each.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_texture(
    ts: *const FragtexTextureSystem,
    filename: *const c_char,
    opts: *const FragtexTextureOpt,
    s: f32,
    t: f32,
    dsdx: f32,
    dtdx: f32,
    dsdy: f32,
    dtdy: f32,
    nchannels: c_int,
    out: *mut f32,
    out_dresultds: *mut f32,
    out_dresultdt: *mut f32,
) -> FragtexStatus {
    guard(|| {
        // SAFETY: forwarded contract.
        let l = unsafe { begin(ts, opts, nchannels, out, out_dresultds, out_dresultdt)? };
        // SAFETY: forwarded contract.
        let name = unsafe { name_arg(filename, "filename")? };
        l.run(
            Target::Name(name),
            derivatives(s, t, dsdx, dtdx, dsdy, dtdy),
        )
    })
}

fn derivatives(s: f32, t: f32, dsdx: f32, dtdx: f32, dsdy: f32, dtdy: f32) -> PixelFootprint {
    PixelFootprint::Derivatives {
        s: f64::from(s),
        t: f64::from(t),
        dsdx: f64::from(dsdx),
        dtdx: f64::from(dtdx),
        dsdy: f64::from(dsdy),
        dtdy: f64::from(dtdy),
    }
}

/// `fragtex_texture` on a handle from `fragtex_texture_system_handle` of
/// this system (a handle of another system is `FRAGTEX_ERR_INVALID_ARGUMENT`).
///
/// # Safety
/// As for `fragtex_texture`, `handle` NULL or a handle of `ts`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_texture_by_handle(
    ts: *const FragtexTextureSystem,
    handle: *const FragtexTextureHandle,
    opts: *const FragtexTextureOpt,
    s: f32,
    t: f32,
    dsdx: f32,
    dtdx: f32,
    dsdy: f32,
    dtdy: f32,
    nchannels: c_int,
    out: *mut f32,
    out_dresultds: *mut f32,
    out_dresultdt: *mut f32,
) -> FragtexStatus {
    guard(|| {
        // SAFETY: forwarded contract.
        let l = unsafe { begin(ts, opts, nchannels, out, out_dresultds, out_dresultdt)? };
        // SAFETY: forwarded contract.
        let h = unsafe { handle_arg(handle)? };
        l.run(Target::Handle(h), derivatives(s, t, dsdx, dtdx, dsdy, dtdy))
    })
}

/// `fragtex_texture` over a footprint quad: `quad` = `s0,t0, s1,t1, s2,t2,
/// s3,t3`, the pixel's corners in order around it (either winding), as for
/// `fragtex_filter_footprint`. A UDIM tile is chosen by the quad's centre
/// (the mean of its corners).
///
/// # Safety
/// As for `fragtex_texture`; `quad` NULL or 8 readable doubles.
///
/// cbindgen:ptrs-as-arrays=[[quad;8]]
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_texture_quad(
    ts: *const FragtexTextureSystem,
    filename: *const c_char,
    opts: *const FragtexTextureOpt,
    quad: *const f64,
    nchannels: c_int,
    out: *mut f32,
) -> FragtexStatus {
    guard(|| {
        // SAFETY: forwarded contract.
        let l = unsafe {
            begin(
                ts,
                opts,
                nchannels,
                out,
                std::ptr::null_mut(),
                std::ptr::null_mut(),
            )?
        };
        // SAFETY: forwarded contract.
        let name = unsafe { name_arg(filename, "filename")? };
        // SAFETY: forwarded contract.
        let q = unsafe { quad_arg(quad)? };
        l.run(Target::Name(name), PixelFootprint::Quad(q))
    })
}

/// `fragtex_texture_quad` on a handle of this system.
///
/// # Safety
/// As for `fragtex_texture_quad`, `handle` NULL or a handle of `ts`.
///
/// cbindgen:ptrs-as-arrays=[[quad;8]]
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_texture_quad_by_handle(
    ts: *const FragtexTextureSystem,
    handle: *const FragtexTextureHandle,
    opts: *const FragtexTextureOpt,
    quad: *const f64,
    nchannels: c_int,
    out: *mut f32,
) -> FragtexStatus {
    guard(|| {
        // SAFETY: forwarded contract.
        let l = unsafe {
            begin(
                ts,
                opts,
                nchannels,
                out,
                std::ptr::null_mut(),
                std::ptr::null_mut(),
            )?
        };
        // SAFETY: forwarded contract.
        let h = unsafe { handle_arg(handle)? };
        // SAFETY: forwarded contract.
        let q = unsafe { quad_arg(quad)? };
        l.run(Target::Handle(h), PixelFootprint::Quad(q))
    })
}

/// Forget what was read of `filename` (a file by its name or resolved
/// path, or a UDIM pattern's tiles) so the next lookup reads it from disk
/// again, e.g. after the file was rewritten. Handles stay valid. `*out_count`
/// (if not NULL) gets the number of files invalidated.
///
/// # Safety
/// `ts` NULL or live; `filename` NULL or NUL-terminated; `out_count` NULL
/// or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_texture_system_invalidate(
    ts: *const FragtexTextureSystem,
    filename: *const c_char,
    out_count: *mut u64,
) -> FragtexStatus {
    guard(|| {
        // SAFETY: forwarded contract.
        let ts = unsafe { system_ref(ts)? };
        // SAFETY: forwarded contract.
        let name = unsafe { name_arg(filename, "filename")? };
        let n = ts.system.invalidate(name, true) as u64;
        // SAFETY: forwarded contract.
        unsafe { write_count(out_count, n) }
    })
}

/// # Safety
/// `out` NULL or writable.
unsafe fn write_count(out: *mut u64, n: u64) -> Result<(), Fail> {
    if !out.is_null() {
        check_aligned(out, "out_count")?;
        // SAFETY: non-NULL, aligned, writable per the contract.
        unsafe { out.write(n) };
    }
    Ok(())
}

/// Invalidate every file; with `force` 0 only those changed on disk since
/// they were read (modification time) or that failed. `*out_count` (if not
/// NULL) gets the number invalidated.
///
/// # Safety
/// `ts` NULL or live; `out_count` NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_texture_system_invalidate_all(
    ts: *const FragtexTextureSystem,
    force: c_int,
    out_count: *mut u64,
) -> FragtexStatus {
    guard(|| {
        // SAFETY: forwarded contract.
        let ts = unsafe { system_ref(ts)? };
        let n = ts.system.invalidate_all(force != 0) as u64;
        // SAFETY: forwarded contract.
        unsafe { write_count(out_count, n) }
    })
}

/// The system's totals into `*out_stats` (whose `struct_size` the caller
/// set).
///
/// # Safety
/// `ts` NULL or live; `out_stats` NULL or a writable stats struct of its
/// `struct_size`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_texture_system_stats(
    ts: *const FragtexTextureSystem,
    out_stats: *mut FragtexTextureSystemStats,
) -> FragtexStatus {
    guard(|| {
        // SAFETY: forwarded contract.
        let ts = unsafe { system_ref(ts)? };
        // SAFETY: forwarded contract.
        let Some(size) = (unsafe { out_struct_size(out_stats, "FragtexTextureSystemStats")? })
        else {
            return Err(null("out_stats"));
        };
        let s = ts.system.stats();
        let v = FragtexTextureSystemStats {
            struct_size: size,
            reserved: 0,
            files: s.files,
            files_open: s.files_loaded,
            files_failed: s.files_failed,
            udim_patterns: s.udim_patterns,
            lookups: s.lookups,
            failed_lookups: s.failed_lookups,
            opens: s.opens,
            open_seconds: s.open_seconds,
            bytes: s.bytes,
            invalidations: s.invalidations,
            max_memory_bytes: s.max_memory_bytes,
        };
        // SAFETY: non-NULL, aligned, at least version-1 sized (checked).
        unsafe { out_stats.write(v) };
        Ok(())
    })
}

impl FragtexTextureSystem {
    /// A C copy of `s` that lives as long as the system.
    fn c_string(&self, s: &str) -> *const c_char {
        let mut m = lock(&self.strings);
        m.entry(s.to_owned())
            .or_insert_with(|| CString::new(s.replace('\0', "?")).unwrap_or_default())
            .as_ptr()
    }
}

fn format_name(f: &str) -> &'static CStr {
    match f {
        "tiff" => c"tiff",
        "png" => c"png",
        "jpeg" => c"jpeg",
        "exr" => c"exr",
        "svg" => c"svg",
        "ftree" => c"ftree",
        "image" => c"image",
        _ => c"",
    }
}

/// Figures of file `index` into `*out_stats` (whose `struct_size` the
/// caller set). Files are numbered from 0 in the order they were first
/// named, up to the `files` count of `fragtex_texture_system_stats`; UDIM
/// tiles are files, patterns are not. An index past the last is
/// `FRAGTEX_ERR_INVALID_ARGUMENT`.
///
/// # Safety
/// `ts` NULL or live; `out_stats` NULL or a writable stats struct of its
/// `struct_size`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_texture_system_file_stats(
    ts: *const FragtexTextureSystem,
    index: u64,
    out_stats: *mut FragtexTextureFileStats,
) -> FragtexStatus {
    guard(|| {
        // SAFETY: forwarded contract.
        let ts = unsafe { system_ref(ts)? };
        // SAFETY: forwarded contract.
        let Some(size) = (unsafe { out_struct_size(out_stats, "FragtexTextureFileStats")? }) else {
            return Err(null("out_stats"));
        };
        let f: FileStats = usize::try_from(index)
            .ok()
            .and_then(|i| ts.system.file_stats(i))
            .ok_or_else(|| Fail::invalid(format!("file index {index} past the last file")))?;
        let v = FragtexTextureFileStats {
            struct_size: size,
            open: u32::from(f.loaded),
            failed: u32::from(f.failed),
            width: f.width,
            height: f.height,
            channels: u32::from(f.channels),
            name: ts.c_string(&f.name),
            path: f
                .path
                .as_ref()
                .map_or(std::ptr::null(), |p| ts.c_string(&p.to_string_lossy())),
            format: format_name(f.format).as_ptr(),
            lookups: f.lookups,
            failed_lookups: f.failed_lookups,
            opens: f.opens,
            open_seconds: f.open_seconds,
            bytes: f.bytes,
            invalidations: f.invalidations,
        };
        // SAFETY: non-NULL, aligned, at least version-1 sized (checked).
        unsafe { out_stats.write(v) };
        Ok(())
    })
}

/// Zero the lookup, open and invalidation counters (files stay open).
///
/// # Safety
/// `ts` NULL or live.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_texture_system_reset_stats(
    ts: *const FragtexTextureSystem,
) -> FragtexStatus {
    guard(|| {
        // SAFETY: forwarded contract.
        unsafe { system_ref(ts)? }.system.reset_stats();
        Ok(())
    })
}

/// The system's error log: one line per missing or unreadable file (and
/// per UDIM pattern looked up outside its tiles), `\n`-separated, into
/// `buf` (NUL-terminated, cut to `buf_size - 1` bytes; `buf` may be NULL
/// when `buf_size` is 0). `*out_len` (if not NULL) gets the whole log's
/// length without the NUL. With `clear` non-zero the log is emptied, but
/// only when it fitted in `buf`. (Each failed call also sets this thread's
/// `fragtex_last_error()`, every time.)
///
/// # Safety
/// `ts` NULL or live; `buf` NULL or `buf_size` writable bytes; `out_len`
/// NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_texture_system_errors(
    ts: *const FragtexTextureSystem,
    buf: *mut c_char,
    buf_size: usize,
    out_len: *mut usize,
    clear: c_int,
) -> FragtexStatus {
    guard(|| {
        // SAFETY: forwarded contract.
        let ts = unsafe { system_ref(ts)? };
        if buf.is_null() && buf_size != 0 {
            return Err(null("buf"));
        }
        if !out_len.is_null() {
            check_aligned(out_len, "out_len")?;
        }
        let log = ts.system.errors(false);
        let lines = log.len();
        let text = log.join("\n");
        let bytes = text.as_bytes();
        if buf_size > 0 {
            let n = bytes.len().min(buf_size - 1);
            // SAFETY: buf non-NULL (checked) with buf_size writable bytes;
            // n + 1 <= buf_size.
            unsafe {
                std::ptr::copy_nonoverlapping(bytes.as_ptr().cast::<c_char>(), buf, n);
                buf.add(n).write(0);
            }
        }
        if !out_len.is_null() {
            // SAFETY: non-NULL, aligned, writable per the contract.
            unsafe { out_len.write(bytes.len()) };
        }
        if clear != 0 && bytes.len() < buf_size {
            // drop exactly the lines returned (more may have come meanwhile)
            ts.system.drain_errors(lines);
        }
        Ok(())
    })
}

// Compile-time guarantees the ABI relies on.
const _: () = {
    assert!(size_of::<FragtexTextureSystemOptions>() == 56);
    assert!(size_of::<FragtexTextureOpt>() == 72);
    assert!(size_of::<FragtexTextureSystemStats>() == 96);
    assert!(size_of::<FragtexTextureFileStats>() == 96);
    const fn sync<T: Sync + Send>() {}
    sync::<FragtexTextureSystem>();
    sync::<FragtexTextureHandle>();
};
