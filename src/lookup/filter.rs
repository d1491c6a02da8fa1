//! `filter_footprint`: the lookup. A quad in, its integral colour out
//! (formulas (3)-(4)), with what it cost and how exact it was.
//!
//! Steps:
//! 1. [`Footprint::new`] checks the quad and normalises it (bow-ties split,
//!    degenerate quads become line or point samples);
//! 2. formula (9) gives the split level `k` ([`level::split_level`]), lowered
//!    if needed so the work fits [`FilterOptions::budget`];
//! 3. [`wrap::pieces`] reduces clamp and black to a tiled plane;
//! 4. the fragments are integrated against the tree, either
//!    - [`Mode::Adaptive`] (default, [`crate::lookup::adaptive`]): exact row
//!      strips at level `g`, each integrated in O(1) from prefix tables along
//!      the outline ([`crate::lookup::outline`]) when the texture carries
//!      tables for `g`, otherwise as [`Mode::Descent`];
//!    - [`Mode::Descent`]: the footprint cut by the tree's own squares
//!      ([`crate::lookup::descent`]); exact coverage, the same integral; or
//!    - [`Mode::Strips`] ([`crate::lookup::strips`]): the paper's literal
//!      GX/GZ construction ([`crate::lookup::fragment`]) and daughter
//!      fragments ([`crate::lookup::daughter`]);
//! 5. with [`Magnification::Bilinear`], footprints a few texels across blend
//!    in the exact bilinear integral ([`crate::lookup::magnify`]);
//! 6. with [`Weighting::Projective`], steps 1-5 run on bands of the pixel
//!    cut along the level lines of the perspective weight, summed by their
//!    screen areas ([`crate::lookup::weighting`]).
//!
//! Colours are linear, premultiplied, in the tree's channels.

use crate::error::{Error, Result};
use crate::lookup::fragment::Family;
use crate::lookup::level::{LEVEL_RANGE, estimated_error, split_level};
use crate::lookup::magnify::{bilinear_integral, bilinear_weight};
use crate::lookup::quad::{Footprint, Kind, Quad};
use crate::lookup::shared_sides::SharedSides;
use crate::lookup::weighting::{Weighting, filter_projective};
use crate::lookup::wrap::Wrap;
use crate::lookup::{adaptive, strips};
use crate::texture::Texture;

/// Which fragment construction to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Hash)]
#[repr(u8)]
pub enum Mode {
    /// The default. Where the texture carries prefix tables for the level
    /// (see [`Texture::with_prefix_tables`]), exact row strips integrated
    /// along the outline ([`crate::lookup::outline`]): cost O(rows the
    /// outline crosses);
    /// elsewhere as [`Mode::Descent`]. Both give the same integral (the
    /// texture's level-`g` means over the footprint, exact coverage).
    #[default]
    Adaptive = 0,
    /// The paper's construction, literally: GX/GZ strips at level `k`,
    /// daughter fragments at tile borders. The reference mode.
    ///
    /// A footprint that needs a level past [`LEVEL_RANGE`] (under about
    /// 2^-60 tiles across, far inside one texel of any texture) gets the
    /// limit the strips converge to as `k` grows, exact coverage at the
    /// tree's depth, which [`Mode::Descent`] computes: at level 60 its
    /// strips would be one bounding box (fuzzing,
    /// `fuzz/regressions/filter_extreme/strips-wrong-below-level-60`).
    Strips = 1,
    /// Fragments are the footprint cut by the tree's squares: exact
    /// coverage (area ratio 1), whole squares inside the footprint, work
    /// proportional to the outline in squares ([`crate::lookup::descent`]).
    Descent = 2,
}

/// Reconstruction for footprints about a texel or smaller.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Hash)]
#[repr(u8)]
pub enum Magnification {
    /// Box reconstruction (texels constant over their cells), integrated
    /// exactly. The default: it is the texture the tree stores and the one
    /// the method integrates, results are exact against it at every size, and
    /// it is what the benchmark reference measures.
    #[default]
    Box = 0,
    /// Bilinear reconstruction, integrated exactly over footprints up to
    /// [`crate::lookup::magnify::BILINEAR_FULL`] texels across and blended into the
    /// box integral up to [`crate::lookup::magnify::BILINEAR_NONE`]: smooth under
    /// magnification, as hosts expect from a MIP lookup.
    Bilinear = 1,
}

/// Default work budget: level-`k` squares the outline may cross, or strips
/// in [`Mode::Strips`]. A descent visits a few times this many squares at
/// 15-50 ns each, which bounds a lookup near 0.1 ms even for extreme
/// anisotropy at a tiny delta. Footprints that would need more are coarsened
/// and flagged: on the horizon scene at delta 0.05 these are the slivers
/// nearest the horizon, hundreds of tiles long, whose mean has converged
/// (budgets 16384, 4096 and 1024 give the same frame RMSE to four decimals
/// there, in 7.7, 2.4 and 1.0 s; `render/src/frame.rs`).
pub const DEFAULT_BUDGET: u32 = 1024;

/// In strips mode, tree squares the daughter fragments may visit per
/// fragment of the budget; a pass that needs more is run again with a
/// shallower traversal ([`crate::lookup::strips`]).
pub const STRIPS_VISITS_PER_FRAGMENT: u32 = 64;

/// Options of a lookup.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilterOptions {
    /// Wrap mode per axis `[s, t]`.
    pub wrap: [Wrap; 2],
    pub mode: Mode,
    pub magnification: Magnification,
    /// Most squares (adaptive) or strips (strips mode) one lookup may use;
    /// past it the level is coarsened and [`Filtered::coarsened`] says so.
    /// The strips mode works with at least
    /// [`MIN_STRIPS`](crate::lookup::strips::MIN_STRIPS).
    pub budget: u32,
    /// The measure the texture is averaged under: uniform over the quad (the
    /// default, the paper) or the pixel's own under perspective
    /// ([`crate::lookup::weighting`]).
    pub weighting: Weighting,
}

impl Default for FilterOptions {
    fn default() -> Self {
        FilterOptions {
            wrap: [Wrap::Repeat; 2],
            mode: Mode::Adaptive,
            magnification: Magnification::Box,
            budget: DEFAULT_BUDGET,
            weighting: Weighting::Uniform,
        }
    }
}

/// The result of a lookup.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Filtered {
    /// Integral (mean) colour over the footprint: linear, premultiplied
    /// alpha, the tree's channels used, the rest 0.
    pub colour: [f32; 4],
    /// Area, line or point footprint.
    pub kind: Kind,
    /// Split level from formula (9) for this footprint and delta.
    pub level: i32,
    /// Level the fragments were actually cut at (lower than `level` when the
    /// budget coarsened it).
    pub level_used: i32,
    /// Deepest tree level the traversal used: `min(level_used, depth)`.
    pub traversal_level: i32,
    /// The budget forced a coarser level than formula (9) asked for.
    pub coarsened: bool,
    /// Fragments integrated.
    pub fragments: u32,
    /// Daughter fragments (tile pieces); whole tiles taken at once are
    /// counted by their number.
    pub daughter_fragments: u64,
    /// The strip family kept: strips mode, and adaptive mode's exact strips
    /// along the outline (rows are GZ, columns GX); `None` for the descent.
    pub family: Option<Family>,
    /// Total fragment area / footprint area, formula (5) plus one; exactly 1
    /// in adaptive mode, whose fragments are the footprint's own pieces.
    pub area_ratio: f64,
    /// Footprint area `S_pp` (tile units squared).
    pub area: f64,
    /// Estimate (8) of the relative area error at `level_used`.
    pub estimated_error: f64,
    /// Tree squares whose overlap was computed (descent and strips).
    pub nodes_visited: u32,
    /// Edge pieces integrated along the outline (adaptive mode with prefix
    /// tables); its fragments are then row strips, counted in `fragments`.
    pub outline_steps: u32,
    /// The weighting applied: [`Weighting::Uniform`] for a projective
    /// request means the quad has no projective measure (bow-tie,
    /// non-convex, degenerate, or a corner at the vanishing line) and the
    /// uniform weight was used instead.
    pub weighting: Weighting,
    /// Bands the pixel was cut into along the level lines of `ω` (1 for a
    /// uniform lookup).
    pub weight_cells: u32,
    /// Projective lookups: bound on the weighting error, as a fraction of
    /// the channel's range over the footprint (the largest band's
    /// [`crate::lookup::weighting::weight_error`]); 0 for uniform ones,
    /// which average over the quad and make no claim about the pixel's
    /// measure.
    pub weight_error: f64,
}

/// Integrate the texture over the footprint quad.
///
/// - `quad`: corners `a, b, c, d` in texture-plane coordinates (tile units,
///   `(s, t)` with `t` down), in order around the pixel, either winding.
/// - `delta`: the relative accuracy of the fragment cover, `> 0` (the paper's
///   `delta`; 0.05 is a good default).
///
/// Errors: non-finite corners or delta, `delta <= 0`, a zero budget.
/// Never panics; time and memory are bounded by `options.budget`.
pub fn filter_footprint(
    quad: &Quad,
    texture: &Texture,
    delta: f64,
    options: &FilterOptions,
) -> Result<Filtered> {
    filter_with(quad, texture, delta, options, None)
}

/// [`filter_footprint`] for the pixels of a row, left to right: the quad's
/// side `d a` (corners 3, 0) takes the integral the last quad computed
/// along its side `b c` (corners 1, 2) where they are the same side, and
/// this quad's side `b c` is kept in `shared` for the next
/// ([`crate::lookup::shared_sides`]). The result is
/// [`filter_footprint`]'s to f64 rounding, for about half the outline's
/// steps on anisotropic footprints. Applies where the outline takes the
/// quad in one pass on a repeat or mirror wrap (a convex quad under the
/// uniform weighting, the projective weighting's bands); elsewhere (the
/// descent, clamp and black wraps, bow-ties) the lookup is
/// [`filter_footprint`]'s exactly. Tiles: see
/// [`crate::lookup::shared_sides`], "Use".
pub fn filter_footprint_shared(
    quad: &Quad,
    texture: &Texture,
    delta: f64,
    options: &FilterOptions,
    shared: &mut SharedSides,
) -> Result<Filtered> {
    filter_with(quad, texture, delta, options, Some(shared))
}

fn filter_with(
    quad: &Quad,
    texture: &Texture,
    delta: f64,
    options: &FilterOptions,
    shared: Option<&mut SharedSides>,
) -> Result<Filtered> {
    if !delta.is_finite() {
        return Err(Error::NonFinite("delta"));
    }
    if delta <= 0.0 {
        return Err(Error::InvalidArgument(format!(
            "delta must be > 0, got {delta}"
        )));
    }
    if options.budget == 0 {
        return Err(Error::InvalidArgument("budget must be > 0".into()));
    }
    let fp = Footprint::new(quad)?;
    let mut shared = shared;
    if options.weighting == Weighting::Projective
        && let Some(f) =
            filter_projective(quad, &fp, texture, delta, options, shared.as_deref_mut())
    {
        return Ok(f);
    }
    Ok(filter_normalised_with(&fp, texture, delta, options, shared))
}

/// Whether formula (9) asks for a level finer than [`LEVEL_RANGE`] allows
/// (`k` is the clamped level): footprints under about 2^-60 tiles.
fn beyond_level_range(delta: f64, fp: &Footprint, k: i32) -> bool {
    k == *LEVEL_RANGE.end() && estimated_error(k, fp.area, fp.perimeter) > delta
}

impl Filtered {
    /// A uniform result at split level `k` before anything is integrated.
    pub(crate) fn start(fp: &Footprint, k: i32, depth: i32) -> Filtered {
        Filtered {
            colour: [0.0; 4],
            kind: fp.kind,
            level: k,
            level_used: k,
            traversal_level: k.min(depth),
            coarsened: false,
            fragments: 0,
            daughter_fragments: 0,
            family: None,
            area_ratio: 1.0,
            area: fp.area,
            estimated_error: estimated_error(k, fp.area, fp.perimeter),
            nodes_visited: 0,
            outline_steps: 0,
            weighting: Weighting::Uniform,
            weight_cells: 1,
            weight_error: 0.0,
        }
    }
}

/// [`filter_footprint`] on an already normalised footprint.
pub fn filter_normalised(
    fp: &Footprint,
    texture: &Texture,
    delta: f64,
    options: &FilterOptions,
) -> Filtered {
    filter_normalised_with(fp, texture, delta, options, None)
}

/// [`filter_normalised`] with the row's [`SharedSides`] (the adaptive
/// mode's outline on a tiled plane uses them).
pub(crate) fn filter_normalised_with(
    fp: &Footprint,
    texture: &Texture,
    delta: f64,
    options: &FilterOptions,
    shared: Option<&mut SharedSides>,
) -> Filtered {
    let tree = texture.tree();
    let depth = i32::from(tree.depth());
    let k = split_level(delta, fp.area, fp.perimeter);
    let mut out = Filtered::start(fp, k, depth);
    let cells = [tree.width(), tree.height()];
    let ext_texels = ((fp.bbox.x1 - fp.bbox.x0) * f64::from(cells[0]))
        .max((fp.bbox.y1 - fp.bbox.y0) * f64::from(cells[1]));
    let wb = if options.magnification == Magnification::Bilinear {
        bilinear_weight(ext_texels)
    } else {
        0.0
    };

    let mut sum = [0.0f64; 4];
    if wb < 1.0 {
        let (s, denom) = match options.mode {
            Mode::Adaptive => {
                adaptive::integrate(fp, texture, k, options, true, None, shared, &mut out)
            }
            Mode::Descent => {
                adaptive::integrate(fp, texture, k, options, false, None, None, &mut out)
            }
            // past the finest level the strips converge to exact coverage,
            // which the descent computes (see `Mode::Strips`)
            Mode::Strips if beyond_level_range(delta, fp, k) => {
                adaptive::integrate(fp, texture, k, options, false, None, None, &mut out)
            }
            Mode::Strips => strips::integrate(fp, tree, k, options, &mut out),
        };
        for (a, v) in sum.iter_mut().zip(s) {
            *a += (1.0 - wb) * v / denom;
        }
    }
    if wb > 0.0 {
        let s = bilinear_integral(tree, fp, options.wrap);
        for (a, v) in sum.iter_mut().zip(s) {
            *a += wb * v / fp.area;
        }
    }
    let ch = usize::from(tree.channels());
    for (c, v) in out.colour.iter_mut().zip(sum).take(ch) {
        *c = v as f32;
    }
    // after the reads: a cache trim that started while they faulted pages
    // back in sees this use (see `texture::cache`)
    texture.touch();
    out
}
