//! USD scenes through the C ABI (feature `render`, on by default): load a
//! scene into an opaque [`FragtexScene`], ask its image size and the
//! loader's warnings, free it. Renders are [`crate::render`]'s.

use std::ffi::{CString, c_char};

use fragtex_render::scene::Scene;

use crate::error::{Fail, FragtexStatus};
use crate::panic::guard;
use crate::ptr::{check_aligned, clear_out, null, path_arg, try_ref, write_size};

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

/// Load a USD scene (`.usda`, `.usdc`, `.usdz`): geometry, camera,
/// materials and lights as `fragtex render` understands them (textures are
/// read at render time). Unsupported prims are skipped with a warning
/// (`fragtex_scene_warning`). `path` is a NUL-terminated UTF-8 file name.
/// A missing or unreadable file gives `FRAGTEX_ERR_IO`; a file that is not a
/// usable scene (not USD, malformed data, no camera) `FRAGTEX_ERR_DECODE`.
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
        if let Err(e) = std::fs::File::open(&path) {
            return Err(Fail::new(
                FragtexStatus::FragtexErrIo,
                format!("{}: {e}", path.display()),
            ));
        }
        let scene = fragtex_render::scene::usd::load(&path)
            .map_err(|e| Fail::new(FragtexStatus::FragtexErrDecode, e))?;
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
        if out_count.is_null() {
            return Err(null("out_count"));
        }
        check_aligned(out_count, "out_count")?;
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
        if out_message.is_null() {
            return Err(null("out_message"));
        }
        check_aligned(out_message, "out_message")?;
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
