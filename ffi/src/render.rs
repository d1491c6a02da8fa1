//! Renders through the C ABI (feature `render`, on by
//! default): render a [`FragtexScene`] (see [`crate::scene`])
//! with [`FragtexRenderOptions`] into a caller buffer or a file, and read
//! what the render did in [`FragtexRenderStats`]. Thin like the rest of the
//! crate: check and convert, then call `fragtex_render::scene::usd::load`,
//! `fragtex_render::frame::render` and `fragtex_render::output::write_image`.
//!
//! Image conventions are the renderer's: pixel `(0, 0)` is top-left, rows
//! top first; 4 floats RGBA per pixel, linear RGB premultiplied by coverage,
//! alpha = coverage (0 where every ray missed).

use std::ffi::c_char;

use fragtex_render::frame::{DEFAULT_RENDER_BUDGET, Filter, RenderOptions, Stats, render};
use fragtex_render::scene::Scene;

use crate::error::{Fail, FragtexStatus};
use crate::panic::guard;
use crate::ptr::{
    non_null_aligned, out_struct_size_from, path_arg, read_versioned_from, write_out_prefix,
    write_size,
};
use crate::scene::{FragtexScene, scene_ref};

/// Texture filter of a render (`FragtexRenderOptions.filter`).
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[allow(clippy::enum_variant_names)]
pub enum FragtexRenderFilter {
    /// The fragment method over each pixel's corner-ray quad (the default).
    FragtexRenderFilterFragment = 0,
    /// Trilinear MIP-map lookup over each pixel's quad (baseline).
    FragtexRenderFilterMip = 1,
    /// One bilinear lookup at each pixel centre.
    FragtexRenderFilterBilinear = 2,
    /// One point sample at each pixel centre.
    FragtexRenderFilterPoint = 3,
    /// `supersample x supersample` stratified jittered point samples per
    /// pixel, box filter (the reference).
    FragtexRenderFilterSupersample = 4,
}

/// Options of a render. Initialise with `fragtex_render_options_default`,
/// or zero it and set `struct_size = sizeof(FragtexRenderOptions)` (all-zero
/// fields are the defaults). NULL means all defaults: the scene's image
/// size, delta 0.05, the fragment filter, the whole image, all cores.
/// Version 2 appended `no_curvature_split`, version 3 `no_shared_sides`; a
/// caller compiled against an older version (`struct_size` =
/// `offsetof(FragtexRenderOptions, no_curvature_split)` for version 1,
/// `offsetof(FragtexRenderOptions, no_shared_sides)` for version 2) gets
/// the defaults of the fields it lacks.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FragtexRenderOptions {
    /// `sizeof(FragtexRenderOptions)` as the caller compiled it.
    pub struct_size: u32,
    /// Full image width in pixels, 1..=65536; 0 = from the scene (see
    /// `fragtex_scene_image_size`; with only `height` set, the scene's
    /// aspect).
    pub width: u32,
    /// Full image height in pixels, 1..=65536; 0 = from the scene.
    pub height: u32,
    /// A `FragtexRenderFilter`.
    pub filter: u32,
    /// Samples per pixel side of `FRAGTEX_RENDER_FILTER_SUPERSAMPLE`,
    /// 1..=1024; 0 = 4. Must be 0 for the other filters.
    pub supersample: u32,
    /// Crop window `[region_x0, region_x1) x [region_y0, region_y1)` in
    /// pixels of the full image; the output is the window only. All four 0
    /// = the whole image.
    pub region_x0: u32,
    pub region_y0: u32,
    pub region_x1: u32,
    pub region_y1: u32,
    /// Worker threads; 0 = one per core.
    pub threads: u32,
    /// Deepest 2 x 2 subdivision of a pixel that is not one quad, 1..=8;
    /// 0 = 3.
    pub max_depth: u32,
    /// Lookup work budget per whole-pixel quad (see `FragtexFilterOptions`);
    /// 0 = the renderer's default.
    pub budget: u32,
    /// Relative accuracy of the fragment cover (> 0); 0 = 0.05.
    pub delta: f32,
    /// A `FragtexWeighting` for the fragment filter's quads; 0 = projective
    /// (the pixel's own box filter under perspective, the renderer's
    /// default). It was a reserved field that had to be 0, so version-1
    /// callers keep the default.
    pub weighting: u32,
    // ---- version 2 (appended; a version-1 caller's struct ends above and
    // gets the defaults of the fields below) ----
    /// 0 = the curvature split (the renderer's default): on a curved
    /// surface, one probe ray through the centre of each part tells how
    /// far its corner quad misplaces it, and a part that misplaces more
    /// than `delta` of its area is split 2 x 2. 1 = one quad a pixel
    /// (`fragtex render --no-curvature-split`): faster, the quad's error
    /// left in. Anything else is refused.
    pub no_curvature_split: u32,
    // ---- version 3 ----
    /// 0 = a row's pixels share the side between them (the renderer's
    /// default: the outline integral of pixel `i`'s side `b c` is pixel
    /// `i + 1`'s side `d a`, computed once; the same colours to f64
    /// rounding, and a region the whole frame's pixels bit for bit). 1 =
    /// every lookup integrates all its sides (`fragtex render
    /// --no-shared-sides`): for side-by-side timing. Anything else is
    /// refused.
    pub no_shared_sides: u32,
}

/// `sizeof(FragtexRenderOptions)` of version 1 (up to `weighting`): the
/// smallest `struct_size` accepted.
pub const RENDER_OPTIONS_V1_SIZE: usize =
    std::mem::offset_of!(FragtexRenderOptions, no_curvature_split);

/// What a render did. The caller sets `struct_size =
/// sizeof(FragtexRenderStats)` before the call; the library fills the rest
/// (and leaves `struct_size`). Times are wall-clock seconds. Version 2
/// appended the fields from `rays_continuation` on (the effects that ran),
/// version 3 those from `rays_probe` on (the curvature split's work),
/// version 4 those from `rays_region_edge` on (the shared sides' work); a
/// caller compiled against an older version (`struct_size` =
/// `offsetof(FragtexRenderStats, rays_continuation)` for version 1,
/// `offsetof(FragtexRenderStats, rays_probe)` for version 2,
/// `offsetof(FragtexRenderStats, rays_region_edge)` for version 3) gets its
/// version's fields and nothing is written past its struct.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FragtexRenderStats {
    /// `sizeof(FragtexRenderStats)` as the caller compiled it.
    pub struct_size: u32,
    /// Size of the image written (the region), pixels.
    pub width: u32,
    pub height: u32,
    /// Worker threads used.
    pub threads: u32,
    /// Lights in the scene.
    pub lights: u32,
    /// 1 when Lambert shading ran (the scene has lights), else 0.
    pub shading: u32,
    /// 1 when some light casts shadows (shadow rays may be traced), else 0.
    pub shadows: u32,
    /// Warnings: the scene loader's (`fragtex_scene_warning`) plus textures
    /// that could not be read (their fallback colour was used).
    pub warnings: u32,
    /// Reading texture files into trees.
    pub time_load_textures: f64,
    /// Building the mesh BVH.
    pub time_build_bvh: f64,
    /// Tracing the shared corner-ray grid.
    pub time_corner_rays: f64,
    /// Pixels: lookups, subdivision, shading.
    pub time_pixels: f64,
    /// The whole render call.
    pub time_total: f64,
    /// Rays of the shared `(w+1) x (h+1)` corner grid.
    pub rays_corner: u64,
    /// Extra corner and centre rays of subdivided pixels.
    pub rays_subdivision: u64,
    /// Centre / jittered rays of the point, bilinear and supersample filters.
    pub rays_sample: u64,
    /// Shadow rays (0 for a scene without lights or shadows).
    pub rays_shadow: u64,
    /// Texture lookups (one per quad or per sample).
    pub lookups: u64,
    /// Fragments integrated by fragment-filter lookups.
    pub fragments: u64,
    /// `fragments / lookups` (0 without lookups).
    pub mean_fragments: f64,
    /// Pixels rendered.
    pub pixels: u64,
    /// Pixels that were not one quad and were subdivided.
    pub pixels_subdivided: u64,
    /// Lookups the filter refused (non-finite quads), answered by a point
    /// sample instead.
    pub lookup_fallbacks: u64,
    /// Triangles in the BVH.
    pub triangles: u64,
    // ---- version 2 (fields appended; a version-1 caller's struct ends
    // above and is written only that far) ----
    /// Rays traced on behind partly covered surfaces (cutouts,
    /// transparency).
    pub rays_continuation: u64,
    /// Occlusion rays of the dome's ambient light.
    pub rays_ambient: u64,
    /// Instances traced through their prototypes' BVHs.
    pub instances: u64,
    /// Sphere, rect and disk lights (soft shadows by sampling).
    pub area_lights: u32,
    /// Samples per area light and shaded point (0 without area lights).
    pub light_samples: u32,
    /// 1 when a dome light lights the scene and is its background.
    pub dome: u32,
    /// 1 when the dome has a lat-long map.
    pub dome_texture: u32,
    /// Occlusion rays of the dome per shaded point (0: unoccluded, no dome).
    pub dome_samples: u32,
    /// 1 when some material is a cutout (`opacityThreshold > 0`).
    pub cutouts: u32,
    /// 1 when some material is partly transparent.
    pub transparency: u32,
    /// 1 when some material emits.
    pub emission: u32,
    /// 1 when some material has a normal map.
    pub normal_maps: u32,
    /// 1 when the scene has no Camera prim and the default framing camera
    /// was used.
    pub default_camera: u32,
    /// Prototypes of the instances.
    pub prototypes: u32,
    /// Reserved, written as 0.
    pub reserved: u32,
    // ---- version 3 ----
    /// Probe rays through the centres of parts on curved surfaces (the
    /// curvature split's test; 0 with `no_curvature_split` or on planes).
    pub rays_probe: u64,
    /// Pixels split because their quad misplaced more than `delta` of
    /// their area on a curved surface (counted in `pixels_subdivided`
    /// too).
    pub pixels_split_for_curvature: u64,
    // ---- version 4 ----
    /// Corner rays of the pixel column left of a region (x0 > 0) traced so
    /// that the region's first pixels share their side `d a` as in the
    /// whole frame; their colours are dropped. Not in `rays_corner`.
    pub rays_region_edge: u64,
    /// Outline pieces of pixel sides taken from the left neighbour's
    /// lookup instead of integrated (0 with `no_shared_sides`).
    pub shared_side_pieces: u64,
}

/// `sizeof(FragtexRenderStats)` of version 1 (up to `triangles`): the
/// smallest `struct_size` accepted.
pub const RENDER_STATS_V1_SIZE: usize = std::mem::offset_of!(FragtexRenderStats, rays_continuation);

/// Largest image side accepted (as `RenderSettings.resolution`).
const MAX_RENDER_SIDE: u32 = 65536;

fn default_render_options() -> FragtexRenderOptions {
    FragtexRenderOptions {
        struct_size: size_of::<FragtexRenderOptions>() as u32,
        width: 0,
        height: 0,
        filter: FragtexRenderFilter::FragtexRenderFilterFragment as u32,
        supersample: 0,
        region_x0: 0,
        region_y0: 0,
        region_x1: 0,
        region_y1: 0,
        threads: 0,
        max_depth: 0,
        budget: 0,
        delta: 0.0,
        weighting: 0,
        no_curvature_split: 0,
        no_shared_sides: 0,
    }
}

/// The caller's options, checked, as the renderer's, for this scene.
///
/// # Safety
/// `options` is NULL or valid for its `struct_size` bytes.
unsafe fn render_options(
    scene: &Scene,
    options: *const FragtexRenderOptions,
) -> Result<RenderOptions, Fail> {
    // SAFETY: forwarded contract.
    let o = unsafe {
        read_versioned_from(
            options,
            default_render_options(),
            "options",
            RENDER_OPTIONS_V1_SIZE,
        )?
    };
    let weighting = crate::convert::weighting(o.weighting, RenderOptions::default().weighting)
        .map_err(|e| Fail::invalid(format!("options.{}", e.message)))?;
    for (v, n) in [(o.width, "width"), (o.height, "height")] {
        if v > MAX_RENDER_SIDE {
            return Err(Fail::bad_size(format!(
                "options.{n} {v}: at most {MAX_RENDER_SIDE} (0 = from the scene)"
            )));
        }
    }
    let (width, height) = scene.image_size(
        (o.width > 0).then_some(o.width),
        (o.height > 0).then_some(o.height),
    );
    if width > MAX_RENDER_SIDE || height > MAX_RENDER_SIDE {
        return Err(Fail::bad_size(format!(
            "image {width}x{height} (from the scene's aspect): each side at most {MAX_RENDER_SIDE}"
        )));
    }
    let filter = match o.filter {
        0 => Filter::Fragment,
        1 => Filter::Mip,
        2 => Filter::Bilinear,
        3 => Filter::Point,
        4 => match o.supersample {
            0 => Filter::Supersample(4),
            n @ 1..=1024 => Filter::Supersample(n),
            n => {
                return Err(Fail::invalid(format!(
                    "options.supersample {n}: 1..=1024 (0 = 4)"
                )));
            }
        },
        v => {
            return Err(Fail::invalid(format!(
                "options.filter {v} (0 fragment, 1 mip, 2 bilinear, 3 point, 4 supersample)"
            )));
        }
    };
    if o.filter != 4 && o.supersample != 0 {
        return Err(Fail::invalid(
            "options.supersample is set but the filter is not FRAGTEX_RENDER_FILTER_SUPERSAMPLE",
        ));
    }
    if !o.delta.is_finite() {
        return Err(Fail::new(
            FragtexStatus::FragtexErrNonFinite,
            format!("options.delta is {}", o.delta),
        ));
    }
    if o.delta < 0.0 {
        return Err(Fail::invalid(format!(
            "options.delta {} must be > 0 (0 = 0.05)",
            o.delta
        )));
    }
    let r = [o.region_x0, o.region_y0, o.region_x1, o.region_y1];
    let region = if r == [0; 4] {
        None
    } else {
        let [x0, y0, x1, y1] = r;
        if x0 >= x1 || y0 >= y1 || x1 > width || y1 > height {
            return Err(Fail::bad_size(format!(
                "region [{x0}, {x1}) x [{y0}, {y1}) is not a non-empty window of the \
                 {width}x{height} image"
            )));
        }
        Some(r)
    };
    if o.no_curvature_split > 1 {
        return Err(Fail::invalid(format!(
            "options.no_curvature_split {}: 0 (the curvature split) or 1 (one quad a pixel)",
            o.no_curvature_split
        )));
    }
    if o.no_shared_sides > 1 {
        return Err(Fail::invalid(format!(
            "options.no_shared_sides {}: 0 (shared sides) or 1 (every lookup alone)",
            o.no_shared_sides
        )));
    }
    if o.max_depth > 8 {
        return Err(Fail::invalid(format!(
            "options.max_depth {}: 1..=8 (0 = 3)",
            o.max_depth
        )));
    }
    let d = RenderOptions::default();
    Ok(RenderOptions {
        width,
        height,
        delta: if o.delta == 0.0 {
            d.delta
        } else {
            f64::from(o.delta)
        },
        filter,
        region,
        max_depth: if o.max_depth == 0 {
            d.max_depth
        } else {
            o.max_depth
        },
        threads: (o.threads > 0).then_some(o.threads as usize),
        seed: d.seed,
        light_samples: d.light_samples,
        dome_samples: d.dome_samples,
        weighting,
        split_curved: d.split_curved && o.no_curvature_split == 0,
        shared_sides: d.shared_sides && o.no_shared_sides == 0,
        budget: if o.budget == 0 {
            DEFAULT_RENDER_BUDGET
        } else {
            o.budget
        },
    })
}

/// Width and height of the output of `opts` (the region, or the image).
fn output_size(opts: &RenderOptions) -> (u32, u32) {
    match opts.region {
        Some([x0, y0, x1, y1]) => (x1 - x0, y1 - y0),
        None => (opts.width, opts.height),
    }
}

/// Check an optional render-stats output: `None` for NULL, else the
/// caller's `struct_size` (at least version 1).
///
/// # Safety
/// `p` is NULL or points to a readable `struct_size` field.
unsafe fn render_stats_size(p: *mut FragtexRenderStats) -> Result<Option<u32>, Fail> {
    // SAFETY: forwarded contract.
    unsafe { out_struct_size_from(p, "FragtexRenderStats", RENDER_STATS_V1_SIZE) }
}

fn stats_of(s: &Stats, struct_size: u32, width: u32, height: u32) -> FragtexRenderStats {
    let sat = |v: usize| u32::try_from(v).unwrap_or(u32::MAX);
    FragtexRenderStats {
        struct_size,
        width,
        height,
        threads: sat(s.threads),
        lights: sat(s.effects.lights),
        shading: u32::from(s.effects.shading),
        shadows: u32::from(s.effects.shadows),
        warnings: sat(s.warnings.len()),
        time_load_textures: s.time_s.load_textures,
        time_build_bvh: s.time_s.build_bvh,
        time_corner_rays: s.time_s.corner_rays,
        time_pixels: s.time_s.pixels,
        time_total: s.time_s.total,
        rays_corner: s.rays.corner,
        rays_subdivision: s.rays.subdivision,
        rays_sample: s.rays.sample,
        rays_shadow: s.rays.shadow,
        lookups: s.lookups,
        fragments: s.fragments,
        mean_fragments: s.mean_fragments,
        pixels: s.pixels,
        pixels_subdivided: s.pixels_subdivided,
        lookup_fallbacks: s.lookup_fallbacks,
        triangles: s.triangles as u64,
        rays_continuation: s.rays.continuation,
        rays_ambient: s.rays.ambient,
        instances: s.effects.instances as u64,
        area_lights: sat(s.effects.area_lights),
        light_samples: s.effects.light_samples,
        dome: u32::from(s.effects.dome),
        dome_texture: u32::from(s.effects.dome_texture),
        dome_samples: s.effects.dome_samples,
        cutouts: u32::from(s.effects.cutouts),
        transparency: u32::from(s.effects.transparency),
        emission: u32::from(s.effects.emission),
        normal_maps: u32::from(s.effects.normal_maps),
        default_camera: u32::from(s.effects.default_camera),
        prototypes: sat(s.effects.prototypes),
        reserved: 0,
        rays_probe: s.rays.probe,
        pixels_split_for_curvature: s.pixels_curved,
        rays_region_edge: s.rays.region_edge,
        shared_side_pieces: s.shared_side_pieces,
    }
}

/// Render with checked options; write the stats if asked.
///
/// # Safety
/// `out_stats` NULL or a writable stats struct of its `struct_size` bytes
/// (checked by `render_stats_size`, whose result is `stats_size`).
unsafe fn run(
    scene: &Scene,
    opts: &RenderOptions,
    out_stats: *mut FragtexRenderStats,
    stats_size: Option<u32>,
) -> Result<fragtex_render::frame::Image, Fail> {
    let (img, stats) = render(scene, opts, None).map_err(Fail::invalid)?;
    if let Some(size) = stats_size {
        // SAFETY: non-NULL, aligned, at least v1-sized (render_stats_size),
        // the struct has no padding; only `size` bytes are written.
        // writable per the contract.
        unsafe {
            write_out_prefix(
                out_stats,
                &stats_of(&stats, size, img.width, img.height),
                size,
            )
        };
    }
    Ok(img)
}

/// The default render options (scene image size, fragment filter, delta
/// 0.05, whole image, all cores), with `struct_size` set.
///
/// # Safety
/// `out` NULL (then `FRAGTEX_ERR_NULL_POINTER`) or writable for one
/// `FragtexRenderOptions`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_render_options_default(
    out: *mut FragtexRenderOptions,
) -> FragtexStatus {
    guard(|| {
        non_null_aligned(out, "out")?;
        // SAFETY: non-NULL, aligned, writable per the contract.
        unsafe { out.write(default_render_options()) };
        Ok(())
    })
}

/// Width and height of the image a render with these options produces (the
/// region if one is set, else the full image), after checking the options:
/// `fragtex_render` needs `4 * width * height` floats.
///
/// # Safety
/// `scene` NULL or live; `options` NULL or valid; `out_width`, `out_height`
/// NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_render_output_size(
    scene: *const FragtexScene,
    options: *const FragtexRenderOptions,
    out_width: *mut u32,
    out_height: *mut u32,
) -> FragtexStatus {
    guard(|| {
        // SAFETY: forwarded contract.
        let s = unsafe { scene_ref(scene)? };
        // SAFETY: forwarded contract.
        let opts = unsafe { render_options(s, options)? };
        // SAFETY: forwarded contract.
        unsafe { write_size(output_size(&opts), out_width, out_height) }
    })
}

/// Render the scene into caller memory.
///
/// - `out_rgba`: `out_rgba_len` floats, at least `4 * width * height` for
///   the output size (`fragtex_render_output_size`); pixel `(x, y)` of the
///   output at `out_rgba + 4 (y width + x)`, linear RGB premultiplied by
///   coverage, alpha = coverage. A shorter buffer gives
///   `FRAGTEX_ERR_BAD_SIZE` (nothing rendered); floats past the image are
///   left untouched. On any other failure the image part is set to 0.
/// - `out_stats`: NULL, or stats with `struct_size` set by the caller.
///
/// Runs on `options->threads` worker threads (0: one per core) and returns
/// when the image is done. Texture files are read on every call. Texture
/// files that cannot be read give their `fallback` colour and count in
/// `out_stats->warnings`; they are not a failure.
///
/// # Safety
/// `scene` NULL or live; `options` NULL or valid; `out_rgba` NULL or
/// `out_rgba_len` writable, 4-byte-aligned floats; `out_stats` NULL or a
/// writable stats struct of at least its `struct_size` bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_render(
    scene: *const FragtexScene,
    options: *const FragtexRenderOptions,
    out_rgba: *mut f32,
    out_rgba_len: usize,
    out_stats: *mut FragtexRenderStats,
) -> FragtexStatus {
    guard(|| {
        // SAFETY: forwarded contract.
        let s = unsafe { scene_ref(scene)? };
        // SAFETY: forwarded contract.
        let opts = unsafe { render_options(s, options)? };
        non_null_aligned(out_rgba, "out_rgba")?;
        let (w, h) = output_size(&opts);
        let need = (w as usize)
            .checked_mul(h as usize)
            .and_then(|n| n.checked_mul(4))
            .ok_or_else(|| Fail::bad_size(format!("a {w}x{h} image does not fit in memory")))?;
        if out_rgba_len < need {
            return Err(Fail::bad_size(format!(
                "out_rgba_len {out_rgba_len} floats: the {w}x{h} image needs {need}"
            )));
        }
        // SAFETY: non-NULL, aligned, at least `need` writable floats (the
        // caller's length, checked against it).
        let out = unsafe { std::slice::from_raw_parts_mut(out_rgba, need) };
        out.fill(0.0);
        // SAFETY: forwarded contract.
        let size = unsafe { render_stats_size(out_stats)? };
        // SAFETY: forwarded contract, size from render_stats_size.
        let img = unsafe { run(s, &opts, out_stats, size)? };
        for (o, p) in out.chunks_exact_mut(4).zip(&img.pixels) {
            o.copy_from_slice(p);
        }
        Ok(())
    })
}

/// Render the scene and write the image to `path`: `.png` (8-bit,
/// sRGB-encoded RGB, premultiplied over black) or `.exr` (linear float
/// RGBA), by extension. Options and stats as for `fragtex_render`. An
/// unknown extension gives `FRAGTEX_ERR_INVALID_ARGUMENT` before rendering;
/// a file that cannot be written `FRAGTEX_ERR_IO`.
///
/// # Safety
/// `scene` NULL or live; `options` NULL or valid; `path` NULL or a
/// NUL-terminated string; `out_stats` NULL or writable as above.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_render_to_file(
    scene: *const FragtexScene,
    options: *const FragtexRenderOptions,
    path: *const c_char,
    out_stats: *mut FragtexRenderStats,
) -> FragtexStatus {
    guard(|| {
        // SAFETY: forwarded contract.
        let s = unsafe { scene_ref(scene)? };
        // SAFETY: forwarded contract.
        let path = unsafe { path_arg(path, "path")? };
        check_image_path(&path, 8)?;
        // SAFETY: forwarded contract.
        let opts = unsafe { render_options(s, options)? };
        // SAFETY: forwarded contract.
        let size = unsafe { render_stats_size(out_stats)? };
        // SAFETY: forwarded contract, size from render_stats_size.
        let img = unsafe { run(s, &opts, out_stats, size)? };
        fragtex_render::output::write_image(&img.pixels, img.width, img.height, &path, 8)
            .map_err(|e| Fail::new(FragtexStatus::FragtexErrIo, e))
    })
}

/// The checks `write_image` makes before touching the file, as statuses.
fn check_image_path(path: &std::path::Path, png_bits: u32) -> Result<(), Fail> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    match ext.as_str() {
        "exr" => Ok(()),
        "png" if png_bits == 8 || png_bits == 16 => Ok(()),
        "png" => Err(Fail::invalid(format!(
            "png_bits {png_bits}: 8 or 16 for a PNG"
        ))),
        _ => Err(Fail::invalid(format!(
            "{}: the file name must end in .png or .exr",
            path.display()
        ))),
    }
}

/// Write an image in the renderer's layout (`width x height` pixels of 4
/// floats, rows top first, linear premultiplied RGBA, `4 * width * height`
/// floats at `rgba`) to `path`: `.png` with `png_bits` 8 or 16 per channel
/// (sRGB-encoded RGB, over black) or `.exr` (linear float RGBA; `png_bits`
/// ignored). Bad names or bit depths give `FRAGTEX_ERR_INVALID_ARGUMENT`, a
/// zero or oversized side `FRAGTEX_ERR_BAD_SIZE`, a file that cannot be
/// written `FRAGTEX_ERR_IO`.
///
/// # Safety
/// `path` NULL or a NUL-terminated string; `rgba` NULL or `4 * width *
/// height` readable, 4-byte-aligned floats.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_image_write(
    path: *const c_char,
    rgba: *const f32,
    width: u32,
    height: u32,
    png_bits: u32,
) -> FragtexStatus {
    guard(|| {
        // SAFETY: forwarded contract.
        let path = unsafe { path_arg(path, "path")? };
        check_image_path(&path, png_bits)?;
        non_null_aligned(rgba, "rgba")?;
        if width == 0 || height == 0 || width > MAX_RENDER_SIDE || height > MAX_RENDER_SIDE {
            return Err(Fail::bad_size(format!(
                "image {width}x{height}: each side must be 1..={MAX_RENDER_SIDE}"
            )));
        }
        let n = width as usize * height as usize;
        // SAFETY: non-NULL, aligned; `n` pixels of 4 floats readable per the
        // contract ([f32; 4] has the alignment of f32); n * 16 bytes <=
        // 2^36 fits isize on 64-bit targets.
        let px = unsafe { std::slice::from_raw_parts(rgba.cast::<[f32; 4]>(), n) };
        fragtex_render::output::write_image(px, width, height, &path, png_bits as u8)
            .map_err(|e| Fail::new(FragtexStatus::FragtexErrIo, e))
    })
}

// Compile-time guarantees the ABI relies on.
const _: () = {
    const fn sync<T: Sync + Send>() {}
    sync::<FragtexScene>();
    // options: 14 u32 in version 1, one more in versions 2 and 3 each, no
    // padding (read_versioned_from copies the caller's bytes over the
    // defaults)
    assert!(RENDER_OPTIONS_V1_SIZE == 56);
    assert!(size_of::<FragtexRenderOptions>() == 64);
    // stats version 1; version 2 appends 3 u64 and 12 u32, versions 3 and
    // 4 two u64 each, no padding anywhere (write_out_prefix copies the
    // struct's bytes)
    assert!(RENDER_STATS_V1_SIZE == 32 + 5 * 8 + 11 * 8);
    assert!(
        std::mem::offset_of!(FragtexRenderStats, rays_probe)
            == RENDER_STATS_V1_SIZE + 3 * 8 + 12 * 4
    );
    assert!(
        std::mem::offset_of!(FragtexRenderStats, rays_region_edge)
            == std::mem::offset_of!(FragtexRenderStats, rays_probe) + 2 * 8
    );
    assert!(
        size_of::<FragtexRenderStats>()
            == std::mem::offset_of!(FragtexRenderStats, rays_region_edge) + 2 * 8
    );
};
