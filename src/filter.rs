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
//!    - [`Mode::Adaptive`] (default): exact row strips at level `g`, each
//!      integrated in O(1) from row prefix tables along the outline
//!      ([`crate::prefix`]) when the tree carries tables for `g`, otherwise
//!      as [`Mode::Descent`];
//!    - [`Mode::Descent`]: the footprint cut by the tree's own squares
//!      ([`crate::adaptive`]); exact coverage, the same integral; or
//!    - [`Mode::Strips`]: the paper's literal GX/GZ construction
//!      ([`crate::fragment`]) and daughter fragments
//!      ([`crate::daughter`]);
//! 5. with [`Magnification::Bilinear`], footprints a few texels across blend
//!    in the exact bilinear integral ([`crate::magnify`]).
//!
//! Colours are linear, premultiplied, in the tree's channels.

use crate::adaptive::{Accum, Descent};
use crate::daughter::{axis_parts, integrate_rect};
use crate::error::{Error, Result};
use crate::fragment::{Family, fragments, strip_count, total_area};
use crate::level::{self, estimated_error, level_within_budget, split_level};
use crate::magnify::{bilinear_integral, bilinear_weight};
use crate::polygon::Rect;
use crate::prefix::{self, Outline};
use crate::quad::{Footprint, Kind, Quad};
use crate::tree::Tree;
use crate::wrap::{self, Wrap};

/// Which fragment construction to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Hash)]
#[repr(u8)]
pub enum Mode {
    /// The default. Where the tree carries prefix tables for the level
    /// (see [`Tree::with_prefix_tables`]), exact row strips integrated along
    /// the outline ([`crate::prefix`]): cost O(rows the outline crosses);
    /// elsewhere as [`Mode::Descent`]. Both give the same integral (the
    /// texture's level-`g` means over the footprint, exact coverage).
    #[default]
    Adaptive = 0,
    /// The paper's construction, literally: GX/GZ strips at level `k`,
    /// daughter fragments at tile borders. The reference mode.
    Strips = 1,
    /// Fragments are the footprint cut by the tree's squares: exact
    /// coverage (area ratio 1), whole squares inside the footprint, work
    /// proportional to the outline in squares ([`crate::adaptive`]).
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
    /// [`crate::magnify::BILINEAR_FULL`] texels across and blended into the
    /// box integral up to [`crate::magnify::BILINEAR_NONE`]: smooth under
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
/// there, in 7.7, 2.4 and 1.0 s; `src/render.rs`).
pub const DEFAULT_BUDGET: u32 = 1024;

/// In strips mode, tree squares visited per fragment of the budget before
/// the remaining daughter fragments fall back to tile means.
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
    pub budget: u32,
}

impl Default for FilterOptions {
    fn default() -> Self {
        FilterOptions {
            wrap: [Wrap::Repeat; 2],
            mode: Mode::Adaptive,
            magnification: Magnification::Box,
            budget: DEFAULT_BUDGET,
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
}

/// Integrate the tree's texture over the footprint quad.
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
    tree: &Tree,
    delta: f64,
    options: &FilterOptions,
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
    Ok(filter_normalised(&fp, tree, delta, options))
}

/// [`filter_footprint`] on an already normalised footprint.
pub fn filter_normalised(
    fp: &Footprint,
    tree: &Tree,
    delta: f64,
    options: &FilterOptions,
) -> Filtered {
    let depth = i32::from(tree.depth());
    let k = split_level(delta, fp.area, fp.perimeter);
    let mut out = Filtered {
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
    };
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
            Mode::Adaptive => adaptive(fp, tree, k, options, cells, true, &mut out),
            Mode::Descent => adaptive(fp, tree, k, options, cells, false, &mut out),
            Mode::Strips => strips(fp, tree, k, options, cells, &mut out),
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
    out
}

/// Adaptive and descent modes (`outline`: use prefix tables where they
/// apply); returns `(Σ colour x area, footprint area)`.
#[allow(clippy::too_many_arguments)]
fn adaptive(
    fp: &Footprint,
    tree: &Tree,
    k: i32,
    o: &FilterOptions,
    cells: [u32; 2],
    outline: bool,
    out: &mut Filtered,
) -> ([f64; 4], f64) {
    let depth = i32::from(tree.depth());
    // squares finer than the tree's cells add nothing: cells are exact
    let g_wanted = k.min(depth);
    let g = level_within_budget(g_wanted, fp.perimeter, o.budget);
    let mut acc = Accum::default();
    let mut line = Outline::default();
    let tables = tree.prefix_tables().filter(|_| outline);
    let descend = |fp: &Footprint, weight: f64, acc: &mut Accum, line: &mut Outline| {
        if let Some(t) = tables
            && let Some(fam) = prefix::family(fp, t, g)
        {
            prefix::integrate(t, g as usize, fam, fp, o.wrap, weight, line);
            line.family = Some(fam);
            return;
        }
        Descent {
            tree,
            fp,
            wrap: o.wrap,
            stop: g,
            cap: o.budget.saturating_mul(8),
            weight,
        }
        .run(acc)
    };
    if o.wrap[0].is_tiled() && o.wrap[1].is_tiled() {
        descend(fp, 1.0, &mut acc, &mut line);
    } else {
        for piece in wrap::pieces(fp, o.wrap, cells) {
            descend(&piece.footprint, piece.weight, &mut acc, &mut line);
        }
    }
    for (a, v) in acc.sum.iter_mut().zip(line.sum) {
        *a += v;
    }
    out.coarsened = g < g_wanted || acc.capped;
    out.level_used = if g < g_wanted { g } else { k };
    out.traversal_level = g;
    out.estimated_error = estimated_error(out.level_used, fp.area, fp.perimeter);
    out.fragments = acc.fragments.saturating_add(line.strips);
    out.daughter_fragments = acc.daughters.saturating_add(line.daughters);
    out.nodes_visited = acc.visited;
    out.outline_steps = line.steps;
    out.family = line.family;
    (acc.sum, fp.area)
}

/// Strips mode; returns `(Σ colour x area, total fragment area)`.
fn strips(
    fp: &Footprint,
    tree: &Tree,
    k: i32,
    o: &FilterOptions,
    cells: [u32; 2],
    out: &mut Filtered,
) -> ([f64; 4], f64) {
    let mut k_used = k;
    let fits = |k: i32| {
        strip_count(fp, Family::Gx, k).min(strip_count(fp, Family::Gz, k)) <= f64::from(o.budget)
    };
    while !fits(k_used) && k_used > *level::LEVEL_RANGE.start() {
        k_used -= 1;
    }
    let Some((family, frags)) = fragments(fp, k_used, o.budget) else {
        // cannot happen once `fits` holds; fall back to the tile mean
        let m = tree.mean();
        return (m.map(|v| f64::from(v) * fp.area), fp.area);
    };
    let stop = k_used.min(i32::from(tree.depth()));
    // Each daughter fragment's traversal is bounded by its outline in
    // level-`stop` squares; this caps their total, so even `budget` long
    // strips cannot take unbounded time: past it, daughters use tile means.
    let cap = o.budget.saturating_mul(STRIPS_VISITS_PER_FRAGMENT);
    let mut capped = false;
    let mut sum = [0.0f64; 4];
    let mut visited = 0u32;
    let mut dfs = 0u64;
    let org = fp.origin;
    for f in &frags {
        let (ps, ns) = axis_parts(o.wrap[0], org.tile[0], org.frac[0], f.x0, f.x1, cells[0]);
        let (pt, nt) = axis_parts(o.wrap[1], org.tile[1], org.frac[1], f.y0, f.y1, cells[1]);
        for a in &ps[..ns] {
            for b in &pt[..nt] {
                let r = Rect {
                    x0: a.lo,
                    y0: b.lo,
                    x1: a.hi,
                    y1: b.hi,
                };
                let st = if visited >= cap {
                    capped = true;
                    0
                } else {
                    stop
                };
                // formula (3): the daughter's mean colour C* (a ratio of two
                // quantities in tile coordinates, so their rounding cancels)
                // times its area S measured in the local frame
                let mean: [f64; 4] = if r.area() > 0.0 {
                    let (s, v) = integrate_rect(tree, &r, st);
                    visited = visited.saturating_add(v);
                    s.map(|x| x / r.area())
                } else {
                    tree.point(a.lo, b.lo).map(f64::from)
                };
                let area = a.length * b.length;
                for (acc, x) in sum.iter_mut().zip(mean) {
                    *acc += x * area;
                }
                dfs = dfs.saturating_add(a.tiles.saturating_mul(b.tiles));
            }
        }
    }
    let frag_area = total_area(&frags);
    out.coarsened = k_used < k || capped;
    out.level_used = k_used;
    out.traversal_level = stop;
    out.estimated_error = estimated_error(k_used, fp.area, fp.perimeter);
    out.family = Some(family);
    out.fragments = frags.len() as u32;
    out.daughter_fragments = dfs;
    out.nodes_visited = visited;
    out.area_ratio = frag_area / fp.area;
    (sum, frag_area)
}
