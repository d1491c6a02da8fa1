//! USD scenes through the C ABI (feature `render`, on by default): load a
//! scene into an opaque [`FragtexScene`], ask its image size and the
//! loader's warnings, free it. Renders are [`crate::render`]'s.
//!
//! Loading is `fragtex_render::scene::isolate::load`: by default in a child
//! process (the `fragtex-scene-loader` executable installed beside the
//! library) under memory and time limits, so a hostile file costs the host
//! an error, never its process.

use std::ffi::{CString, c_char};
use std::path::{Path, PathBuf};
use std::time::Duration;

use fragtex_render::scene::Scene;
use fragtex_render::scene::isolate::{self, Isolation, LoadError, LoadOptions};

use crate::error::{Fail, FragtexStatus};
use crate::panic::guard;
use crate::ptr::{clear_out, non_null_aligned, path_arg, read_versioned, try_ref, write_size};

/// A loaded scene: created by `fragtex_scene_from_file`, released with
/// `fragtex_scene_free`. Immutable: any number of threads may render one
/// scene at the same time.
pub struct FragtexScene {
    pub(crate) scene: Scene,
    /// The loader's warnings, NUL-terminated, for `fragtex_scene_warning`.
    warnings: Vec<CString>,
}

/// Borrow the scene behind a handle.
///
/// # Safety
/// `p` is NULL or a live handle from `fragtex_scene_from_file`.
pub(crate) unsafe fn scene_ref<'a>(p: *const FragtexScene) -> Result<&'a Scene, Fail> {
    // SAFETY: forwarded contract.
    Ok(unsafe { &try_ref(p, "scene")?.scene })
}

/// Where a scene is loaded (`FragtexSceneLoadOptions.isolation`).
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[allow(clippy::enum_variant_names)]
pub enum FragtexSceneIsolation {
    /// In a child process, the `fragtex-scene-loader` executable, under
    /// memory and time limits: a file that would crash, hang or exhaust
    /// the loader is an error, and the host process goes on. The default.
    FragtexSceneIsolated = 0,
    /// In the calling process, with the in-process checks only (every layer
    /// checked before the USD reader sees it): for trusted files; saves a
    /// process start (a few milliseconds).
    FragtexSceneInProcess = 1,
}

/// How `fragtex_scene_from_file_ex` loads a scene. Zero it and set
/// `struct_size = sizeof(FragtexSceneLoadOptions)`, or use
/// `fragtex_scene_load_options_default`; all-zero fields are the defaults.
/// NULL means all defaults.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FragtexSceneLoadOptions {
    /// `sizeof(FragtexSceneLoadOptions)` as the caller compiled it.
    pub struct_size: u32,
    /// A `FragtexSceneIsolation`. The environment variable
    /// `FRAGTEX_SCENE_ISOLATION=off` also selects in-process loading.
    pub isolation: u32,
    /// Memory limit of the isolated loader (address space), bytes; 0 = 4
    /// GiB, or three quarters of physical memory if that is less.
    pub memory_limit: u64,
    /// Wall-clock limit of the isolated loader, milliseconds (its CPU limit
    /// is one second more); 0 = 120000.
    pub time_limit_ms: u32,
    /// Must be 0.
    pub reserved: u32,
    /// Most prim-index nodes one layer's own references, payloads,
    /// inherits and specializes may compose (an in-process check, also in
    /// the child); 0 = 524288.
    pub max_prim_index_nodes: u64,
    /// The `fragtex-scene-loader` executable, a NUL-terminated path; NULL =
    /// the `FRAGTEX_SCENE_LOADER` environment variable, else beside the
    /// shared library, else `../libexec/fragtex/` from it, else the
    /// `libexec` directory `ffi/install.sh` built the library for. `PATH`
    /// is never searched.
    pub loader_path: *const c_char,
}

fn default_load_options() -> FragtexSceneLoadOptions {
    FragtexSceneLoadOptions {
        struct_size: size_of::<FragtexSceneLoadOptions>() as u32,
        isolation: FragtexSceneIsolation::FragtexSceneIsolated as u32,
        memory_limit: 0,
        time_limit_ms: 0,
        reserved: 0,
        max_prim_index_nodes: 0,
        loader_path: std::ptr::null(),
    }
}

/// The default scene load options (isolated, default limits, loader looked
/// up), with `struct_size` set.
///
/// # Safety
/// `out` NULL (then `FRAGTEX_ERR_NULL_POINTER`) or writable for one
/// `FragtexSceneLoadOptions`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_scene_load_options_default(
    out: *mut FragtexSceneLoadOptions,
) -> FragtexStatus {
    guard(|| {
        non_null_aligned(out, "out")?;
        // SAFETY: non-NULL, aligned, writable per the contract.
        unsafe { out.write(default_load_options()) };
        Ok(())
    })
}

/// The file this library was loaded from (`dladdr` of one of its
/// functions): the shared library, or the host executable when linked
/// statically.
#[cfg(unix)]
fn library_file() -> Option<PathBuf> {
    use std::os::unix::ffi::OsStrExt;
    // SAFETY: Dl_info is plain data; all-zero is a valid value.
    let mut info: libc::Dl_info = unsafe { std::mem::zeroed() };
    let addr = fragtex_scene_from_file as *const std::ffi::c_void;
    // SAFETY: dladdr only reads the address and writes `info`.
    if unsafe { libc::dladdr(addr, &mut info) } == 0 || info.dli_fname.is_null() {
        return None;
    }
    // SAFETY: dladdr set dli_fname to a NUL-terminated string.
    let name = unsafe { std::ffi::CStr::from_ptr(info.dli_fname) };
    let p = Path::new(std::ffi::OsStr::from_bytes(name.to_bytes()));
    std::fs::canonicalize(p).ok()
}

#[cfg(not(unix))]
fn library_file() -> Option<PathBuf> {
    None
}

/// The caller's options as the loader's.
///
/// # Safety
/// `o.loader_path` NULL or a NUL-terminated string.
unsafe fn load_options(o: &FragtexSceneLoadOptions) -> Result<LoadOptions, Fail> {
    let isolation = match o.isolation {
        0 if isolate::isolation_off_in_env() => Isolation::InProcess,
        0 => Isolation::Child,
        1 => Isolation::InProcess,
        v => {
            return Err(Fail::invalid(format!(
                "isolation {v} is not a FragtexSceneIsolation"
            )));
        }
    };
    let mut lo = LoadOptions {
        isolation,
        ..LoadOptions::default()
    };
    if o.reserved != 0 {
        return Err(Fail::invalid("FragtexSceneLoadOptions.reserved must be 0"));
    }
    if o.memory_limit != 0 {
        lo.memory_limit = o.memory_limit;
    }
    if o.time_limit_ms != 0 {
        lo.time_limit = Duration::from_millis(u64::from(o.time_limit_ms));
    }
    if o.max_prim_index_nodes != 0 {
        lo.limits.max_nodes = o.max_prim_index_nodes;
    }
    if lo.isolation == Isolation::Child {
        let explicit = if o.loader_path.is_null() {
            None
        } else {
            // SAFETY: forwarded contract.
            Some(unsafe { path_arg(o.loader_path, "loader_path")? })
        };
        let loader = isolate::find_loader(explicit.as_deref(), library_file().as_deref())
            .map_err(|e| Fail::new(FragtexStatus::FragtexErrIo, e))?;
        lo.loader = Some(loader);
    }
    Ok(lo)
}

/// Load a USD scene (`.usda`, `.usdc`, `.usdz`): geometry, camera,
/// materials and lights as `fragtex render` understands them (textures are
/// read at render time). Unsupported prims are skipped with a warning
/// (`fragtex_scene_warning`). `path` is a NUL-terminated UTF-8 file name.
///
/// Loads with the default `FragtexSceneLoadOptions`: in an isolated child
/// process (see `fragtex_scene_from_file_ex`).
///
/// A missing or unreadable file, or no isolated loader found, gives
/// `FRAGTEX_ERR_IO`; a file that is not a usable scene (not USD, refused by
/// the checks, malformed data, no camera, or the loader crashed on it)
/// `FRAGTEX_ERR_DECODE`; a load over its time or memory limit
/// `FRAGTEX_ERR_LIMIT`.
///
/// On success `*out_scene` is a new scene (free it with
/// `fragtex_scene_free`); on failure it is set to NULL.
///
/// # Safety
/// `path` NULL or a NUL-terminated string; `out_scene` NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_scene_from_file(
    path: *const c_char,
    out_scene: *mut *mut FragtexScene,
) -> FragtexStatus {
    // SAFETY: forwarded contract; NULL options are the defaults.
    unsafe { fragtex_scene_from_file_ex(path, std::ptr::null(), out_scene) }
}

/// `fragtex_scene_from_file` with load options (NULL: the defaults).
///
/// Isolated loading (the default) runs the `fragtex-scene-loader`
/// executable as a child process limited to `memory_limit` bytes and
/// `time_limit_ms` of wall-clock time; it is killed when the limit
/// passes. A crash, hang or memory blow-up of the USD reader on a hostile
/// file is then an error, never the host's. The child is started with
/// `posix_spawn` (no fork of the host) and inherits no descriptors but
/// its pipes. Hosts that reap every child (`SIGCHLD` ignored, or
/// `waitpid(-1)`) still get the scene: a complete reply is enough.
///
/// # Safety
/// `path` NULL or a NUL-terminated string; `options` NULL or valid for
/// its `struct_size` bytes, its `loader_path` NULL or a NUL-terminated
/// string; `out_scene` NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_scene_from_file_ex(
    path: *const c_char,
    options: *const FragtexSceneLoadOptions,
    out_scene: *mut *mut FragtexScene,
) -> FragtexStatus {
    guard(|| {
        // SAFETY: forwarded contract.
        unsafe { clear_out(out_scene, "out_scene")? };
        // SAFETY: forwarded contract.
        let path = unsafe { path_arg(path, "path")? };
        if path.to_str().is_none() {
            return Err(Fail::invalid(format!(
                "{}: scene paths must be UTF-8",
                path.display()
            )));
        }
        // SAFETY: forwarded contract.
        let o = unsafe { read_versioned(options, default_load_options(), "options")? };
        if let Err(e) = std::fs::File::open(&path) {
            return Err(Fail::new(
                FragtexStatus::FragtexErrIo,
                format!("{}: {e}", path.display()),
            ));
        }
        // SAFETY: forwarded contract.
        let lo = unsafe { load_options(&o)? };
        let scene = isolate::load(&path, &lo).map_err(|e| {
            let status = match &e {
                LoadError::Io(_) | LoadError::Loader(_) => FragtexStatus::FragtexErrIo,
                LoadError::Scene(_) => FragtexStatus::FragtexErrDecode,
                LoadError::Limit(_) => FragtexStatus::FragtexErrLimit,
            };
            Fail::new(status, e.to_string())
        })?;
        let warnings = scene
            .warnings
            .iter()
            .map(|w| CString::new(w.replace('\0', "?")).unwrap_or_default())
            .collect();
        let handle = Box::into_raw(Box::new(FragtexScene { scene, warnings }));
        // SAFETY: checked above.
        unsafe { out_scene.write(handle) };
        Ok(())
    })
}

/// Release a scene. NULL is a no-op. It must not be in use by another
/// thread, nor used after this call.
///
/// # Safety
/// `scene` is NULL or a scene from `fragtex_scene_from_file` not freed yet.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_scene_free(scene: *mut FragtexScene) {
    if scene.is_null() {
        return;
    }
    let _ = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        // SAFETY: a non-NULL scene came from Box::into_raw in
        // fragtex_scene_from_file and is freed once, per the contract.
        drop(unsafe { Box::from_raw(scene) });
    }));
}

/// The image size a render with `width = height = 0` uses: the scene's
/// `RenderSettings.resolution`, else 512 wide at the camera aperture's
/// aspect.
///
/// # Safety
/// `scene` NULL or live; `out_width`, `out_height` NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_scene_image_size(
    scene: *const FragtexScene,
    out_width: *mut u32,
    out_height: *mut u32,
) -> FragtexStatus {
    guard(|| {
        // SAFETY: forwarded contract.
        let s = unsafe { scene_ref(scene)? };
        // SAFETY: forwarded contract.
        unsafe { write_size(s.image_size(None, None), out_width, out_height) }
    })
}

/// Number of warnings the loader gave for this scene (things it skipped or
/// approximated, each naming its prim).
///
/// # Safety
/// `scene` NULL or live; `out_count` NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_scene_warning_count(
    scene: *const FragtexScene,
    out_count: *mut u32,
) -> FragtexStatus {
    guard(|| {
        // SAFETY: forwarded contract.
        let s = unsafe { try_ref(scene, "scene")? };
        non_null_aligned(out_count, "out_count")?;
        let n = u32::try_from(s.warnings.len()).unwrap_or(u32::MAX);
        // SAFETY: non-NULL, aligned, writable per the contract.
        unsafe { out_count.write(n) };
        Ok(())
    })
}

/// Warning `index` (0-based, below `fragtex_scene_warning_count`) of the
/// scene loader. `*out_message` is a NUL-terminated string owned by the
/// scene, valid until `fragtex_scene_free`; never free it. An index out of
/// range gives `FRAGTEX_ERR_INVALID_ARGUMENT` and sets it to NULL.
///
/// # Safety
/// `scene` NULL or live; `out_message` NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_scene_warning(
    scene: *const FragtexScene,
    index: u32,
    out_message: *mut *const c_char,
) -> FragtexStatus {
    guard(|| {
        non_null_aligned(out_message, "out_message")?;
        // SAFETY: non-NULL, aligned, writable per the contract.
        unsafe { out_message.write(std::ptr::null()) };
        // SAFETY: forwarded contract.
        let s = unsafe { try_ref(scene, "scene")? };
        let w = s.warnings.get(index as usize).ok_or_else(|| {
            Fail::invalid(format!(
                "warning {index}: the scene has {}",
                s.warnings.len()
            ))
        })?;
        // SAFETY: as above; the string lives as long as the scene.
        unsafe { out_message.write(w.as_ptr()) };
        Ok(())
    })
}
