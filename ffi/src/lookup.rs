//! Lookups through the C ABI: a footprint quad (or OpenImageIO-style
//! derivatives) and a tree in, the integral colour and what it cost out.

use fragtex_core::{
    Family, FilterOptions, Filtered, Kind, SharedSides, Texture, Weighting, filter_footprint,
    filter_footprint_shared,
};

use crate::convert;
use crate::error::{Fail, FragtexStatus};
use crate::panic::guard;
use crate::ptr::{
    check_aligned, non_null_aligned, null, out_struct_size_from, read_versioned_from,
    write_out_prefix,
};
use crate::tree::{FragtexTree, texture_ref};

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

/// The measure a lookup averages the texture under.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[allow(clippy::enum_variant_names)]
pub enum FragtexWeighting {
    /// The struct's default: uniform for `FragtexFilterOptions` (the
    /// library's lookups), projective for `FragtexRenderOptions` (the
    /// renderer's).
    FragtexWeightingDefault = 0,
    /// Uniform over the quad: the paper's footprint model.
    FragtexWeightingUniform = 1,
    /// The pixel's own box filter under perspective: the quad weighted by
    /// the homography its corners fix, corner k the image of pixel corner
    /// k = (0,0), (1,0), (1,1), (0,1) (any rotation or reflection of that
    /// order gives the same result). Bow-tie, non-convex and degenerate
    /// quads fall back to uniform (reported in `FragtexFilterStats`).
    /// Parallelograms (derivative footprints) are affine: both weightings
    /// agree there.
    FragtexWeightingProjective = 2,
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
    /// lookup may use before its level is coarsened (strips mode: at least
    /// 2); 0 = the default (1024).
    pub budget: u32,
    /// A `FragtexWeighting`; 0 = uniform. Version 2 (absent from a
    /// version-1 struct, whose `struct_size` is 24: uniform).
    pub weighting: u32,
}

/// `sizeof(FragtexFilterOptions)` of version 1 (up to `budget`).
pub const FILTER_OPTIONS_V1_SIZE: usize = std::mem::offset_of!(FragtexFilterOptions, weighting);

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
    /// The `FragtexWeighting` applied (never the default): uniform for a
    /// projective request means the quad has no projective measure
    /// (bow-tie, non-convex, degenerate, or a corner at the vanishing
    /// line). Version 2, as are the fields after it.
    pub weighting: u32,
    /// Bands of the pixel a projective lookup integrated (1 otherwise).
    pub weight_cells: u32,
    /// Projective lookups: bound on the weighting error as a fraction of
    /// the channel's range over the footprint; 0 for uniform ones.
    pub weight_error: f64,
}

/// `sizeof(FragtexFilterStats)` of version 1 (up to `outline_steps`).
pub const FILTER_STATS_V1_SIZE: usize = std::mem::offset_of!(FragtexFilterStats, weighting);

/// Every field at its default, `struct_size` set.
pub(crate) fn default_filter_options() -> FragtexFilterOptions {
    FragtexFilterOptions {
        struct_size: size_of::<FragtexFilterOptions>() as u32,
        wrap_s: 0,
        wrap_t: 0,
        mode: 0,
        magnification: 0,
        budget: 0,
        weighting: 0,
    }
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
        non_null_aligned(out, "out")?;
        // SAFETY: non-NULL and aligned (checked); the caller guarantees it
        // points to a writable FragtexFilterOptions.
        unsafe { out.write(default_filter_options()) };
        Ok(())
    })
}

/// Check an optional stats output: `None` for NULL, else its element size
/// (`struct_size`), at least version 1 and a multiple of the alignment (it
/// is the stride of `fragtex_filter_batch`'s array).
///
/// # Safety
/// `p` is NULL or points to a readable `struct_size` field.
unsafe fn stats_size(p: *mut FragtexFilterStats) -> Result<Option<u32>, Fail> {
    // SAFETY: forwarded contract.
    let size = unsafe { out_struct_size_from(p, "FragtexFilterStats", FILTER_STATS_V1_SIZE)? };
    if let Some(size) = size
        && !(size as usize).is_multiple_of(align_of::<FragtexFilterStats>())
    {
        return Err(Fail::struct_size(format!(
            "out_stats->struct_size {size} is not a multiple of {}",
            align_of::<FragtexFilterStats>()
        )));
    }
    Ok(size)
}

/// Checked, converted lookup state shared by the filter entry points.
struct Lookup<'a> {
    texture: &'a Texture,
    delta: f64,
    options: FilterOptions,
}

impl Lookup<'_> {
    fn run(&self, quad: &[[f64; 2]; 4]) -> Result<Filtered, Fail> {
        Ok(filter_footprint(
            quad,
            self.texture,
            self.delta,
            &self.options,
        )?)
    }

    fn run_shared(&self, quad: &[[f64; 2]; 4], shared: &mut SharedSides) -> Result<Filtered, Fail> {
        Ok(filter_footprint_shared(
            quad,
            self.texture,
            self.delta,
            &self.options,
            shared,
        )?)
    }

    fn rgba(&self, f: &Filtered) -> [f32; 4] {
        convert::to_rgba(f.colour, self.texture.tree().channels())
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
    let texture = unsafe { texture_ref(tree)? };
    // SAFETY: forwarded contract.
    let o = unsafe {
        read_versioned_from(
            options,
            default_filter_options(),
            "options",
            FILTER_OPTIONS_V1_SIZE,
        )?
    };
    let options = convert::filter_options(&o)?;
    if !delta.is_finite() {
        return Err(Fail::new(
            FragtexStatus::FragtexErrNonFinite,
            format!("delta is {delta}"),
        ));
    }
    Ok(Lookup {
        texture,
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
        weighting: match f.weighting {
            Weighting::Uniform => FragtexWeighting::FragtexWeightingUniform,
            Weighting::Projective => FragtexWeighting::FragtexWeightingProjective,
        } as u32,
        weight_cells: f.weight_cells,
        weight_error: f.weight_error,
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
    non_null_aligned(out_rgba, "out_rgba")?;
    // defined output even on failure
    // SAFETY: non-NULL, aligned; writable for 4 floats per the contract.
    unsafe { write_rgba(out_rgba, [0.0; 4]) };
    // SAFETY: forwarded contract.
    let size = unsafe { stats_size(out_stats)? };
    // SAFETY: forwarded contract.
    let lookup = unsafe { begin_lookup(tree, delta, options)? };
    let f = lookup.run(&quad)?;
    // SAFETY: as above.
    unsafe { write_rgba(out_rgba, lookup.rgba(&f)) };
    if let Some(size) = size {
        // SAFETY: out_stats non-NULL, aligned and at least v1-sized
        // (checked by stats_size), writable for `size` bytes per the
        // contract; the struct has no padding.
        unsafe { write_out_prefix(out_stats, &stats_of(&f, size), size) };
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
            if !out_rgba.is_null() && check_aligned(out_rgba, "out_rgba").is_ok() {
                // SAFETY: non-NULL, aligned, writable per the contract.
                unsafe { write_rgba(out_rgba, [0.0; 4]) };
            }
            return Err(null("quad"));
        }
        check_aligned(quad, "quad")?;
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
        non_null_aligned(out_quad, "out_quad")?;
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
///   version 1's size, a multiple of 8).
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
        check_aligned(quads, "quads")?;
        check_aligned(out_rgba, "out_rgba")?;
        if count
            .checked_mul(size_of::<[f64; 8]>())
            .is_none_or(|b| b > isize::MAX as usize)
        {
            return Err(Fail::bad_size(format!("count {count} too large")));
        }
        // SAFETY: non-NULL, aligned, `count` quads readable per the contract,
        // total size checked to fit isize.
        let qs = unsafe { std::slice::from_raw_parts(quads.cast::<[f64; 8]>(), count) };
        let quad = |i: usize| {
            let q = &qs[i];
            [[q[0], q[1]], [q[2], q[3]], [q[4], q[5]], [q[6], q[7]]]
        };
        let lookups = Lookups {
            tree,
            delta,
            options,
            count,
        };
        // SAFETY: `out_rgba` checked, `count` RGBA outputs half the size of
        // `qs`; the rest forwarded.
        unsafe { lookups.each(quad, None, out_rgba, out_stats) }
    })
}

/// `count` lookups of one tree, for [`Lookups::each`].
struct Lookups {
    tree: *const FragtexTree,
    delta: f32,
    options: *const FragtexFilterOptions,
    count: usize,
}

impl Lookups {
    /// Filter quads `quad(0..count)` into `out_rgba` (zeroed first) and
    /// `out_stats`, each failure leaving its colour 0; with `shared`, a
    /// row's pixels left to right.
    ///
    /// # Safety
    /// `out_rgba` non-NULL, aligned and valid for `4 * count` floats, the
    /// size checked to fit `isize`; `tree`, `options` and `out_stats` as
    /// for `fragtex_filter_batch`.
    unsafe fn each(
        &self,
        quad: impl Fn(usize) -> [[f64; 2]; 4],
        mut shared: Option<&mut SharedSides>,
        out_rgba: *mut f32,
        out_stats: *mut FragtexFilterStats,
    ) -> Result<(), Fail> {
        // SAFETY: per the contract above.
        let outs =
            unsafe { std::slice::from_raw_parts_mut(out_rgba.cast::<[f32; 4]>(), self.count) };
        outs.fill([0.0; 4]);
        // SAFETY: forwarded contract.
        let stride = unsafe { stats_size(out_stats)? };
        // SAFETY: forwarded contract.
        let lookup = unsafe { begin_lookup(self.tree, self.delta, self.options)? };
        let mut first_fail: Option<Fail> = None;
        for (i, out) in outs.iter_mut().enumerate() {
            let corners = quad(i);
            let f = match shared.as_deref_mut() {
                Some(s) => lookup.run_shared(&corners, s),
                None => lookup.run(&corners),
            };
            match f {
                Ok(f) => {
                    *out = lookup.rgba(&f);
                    if let Some(size) = stride {
                        // SAFETY: element i of `count` elements of `size`
                        // bytes (>= version 1, a multiple of its alignment:
                        // checked by stats_size), writable per the contract.
                        unsafe {
                            let p = out_stats
                                .cast::<u8>()
                                .add(i * size as usize)
                                .cast::<FragtexFilterStats>();
                            write_out_prefix(p, &stats_of(&f, size), size);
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
    }
}

/// Filter a row of `count` pixels from its corners, as a corner-ray
/// renderer traces them: `top` holds the `count + 1` corners along the
/// pixels' upper edge (`s, t` pairs, left to right), `bottom` the
/// `count + 1` along the lower edge; pixel `i` is the quad
/// `top[i], top[i + 1], bottom[i + 1], bottom[i]`. Each result is what
/// `fragtex_filter_footprint` gives for that quad, to f64 rounding (in
/// this library's tests, the same f32 colours): neighbouring pixels share
/// a side, and its outline integral is computed once, which saves about
/// half the work of anisotropic footprints (perspective towards a
/// horizon).
///
/// - `out_rgba`: `4 * count` floats, as for `fragtex_filter_batch`;
/// - `out_stats`: NULL, or `count` stats structs as for
///   `fragtex_filter_batch`.
///
/// Every pixel is filtered even if some fail; a failed pixel's colour is
/// 0. Returns `FRAGTEX_OK` when all succeeded, else the status of the
/// first failure (its index is in the last-error message). `count` 0 is a
/// no-op. Thread-safe like `fragtex_filter_footprint`: rows may be
/// filtered on many threads at once.
///
/// # Safety
/// `top` and `bottom` NULL or `2 * (count + 1)` readable doubles each;
/// `out_rgba` NULL or `4 * count` writable floats; `out_stats` NULL or
/// valid for `count` elements of its stride.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fragtex_filter_row(
    tree: *const FragtexTree,
    count: usize,
    top: *const f64,
    bottom: *const f64,
    delta: f32,
    options: *const FragtexFilterOptions,
    out_rgba: *mut f32,
    out_stats: *mut FragtexFilterStats,
) -> FragtexStatus {
    guard(|| {
        if count == 0 {
            return Ok(());
        }
        for (p, name) in [(top, "top"), (bottom, "bottom")] {
            non_null_aligned(p, name)?;
        }
        non_null_aligned(out_rgba, "out_rgba")?;
        let corners = count.checked_add(1).filter(|n| {
            n.checked_mul(size_of::<[f64; 2]>())
                .is_some_and(|b| b <= isize::MAX as usize)
        });
        let Some(corners) = corners else {
            return Err(Fail::bad_size(format!("count {count} too large")));
        };
        // SAFETY: non-NULL, aligned, `count + 1` corners readable per the
        // contract, total size checked to fit isize.
        let (top, bottom) = unsafe {
            (
                std::slice::from_raw_parts(top.cast::<[f64; 2]>(), corners),
                std::slice::from_raw_parts(bottom.cast::<[f64; 2]>(), corners),
            )
        };
        let quad = |i: usize| [top[i], top[i + 1], bottom[i + 1], bottom[i]];
        let lookups = Lookups {
            tree,
            delta,
            options,
            count,
        };
        let mut shared = SharedSides::new();
        // SAFETY: `out_rgba` checked, `count` RGBA outputs the size of
        // `count` corners; the rest forwarded.
        unsafe { lookups.each(quad, Some(&mut shared), out_rgba, out_stats) }
    })
}

// Compile-time guarantees the ABI relies on.
const _: () = {
    // version 1, then version 2's appended fields, no padding anywhere
    assert!(FILTER_OPTIONS_V1_SIZE == 24);
    assert!(size_of::<FragtexFilterOptions>() == 28);
    assert!(FILTER_STATS_V1_SIZE == 72);
    assert!(size_of::<FragtexFilterStats>() == 88);
};
