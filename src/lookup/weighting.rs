//! How the footprint is weighted: uniformly over the quad (the paper), or by
//! the pixel's own measure under perspective ([`Weighting::Projective`]).
//!
//! # The pixel's measure on the quad
//! A pixel is a box filter on **screen**: its value is the mean of the
//! texture over the unit pixel square `P = [0,1]²` (pixel units, `x` right,
//! `y` down, corner `k` of the square at `(0,0), (1,0), (1,1), (0,1)`). For a
//! planar patch with an affine texture mapping the map from `P` to the
//! texture plane is the homography `H` fixed by the four corner
//! correspondences (`P`'s corner `k` to the quad's corner `k`):
//!
//! ```text
//! H(x, y) = ((A x + B y) / ω, (D x + E y) / ω) + a,   ω(x, y) = 1 + g x + h y
//! ```
//!
//! (Heckbert's square-to-quad map, written about corner `a` so it keeps its
//! precision far from the origin.) Its Jacobian determinant is
//! `det DH = K / ω³` (`K` a constant), so the quad's uniform measure, pulled
//! back to the pixel, has density `∝ ω⁻³` there, while the pixel's box
//! filter is uniform on `P`. The two agree only when `ω` is constant (an
//! affine map: parallelogram quads).
//!
//! # Integration: cells along the level lines of `ω`
//! `P` is cut into `n` bands between level lines `ω = ω_0 < ω_1 < ... < ω_n`
//! (geometric, `ω_i = ω_min R^(i/n)`, `R = ω_max / ω_min`); each band is a
//! convex polygon of `P`, its image under `H` a convex polygon of the quad
//! (a homography with `ω > 0` maps lines to lines and keeps convexity).
//! Each image is integrated uniformly and the bands' means are summed with
//! their exact **screen** areas as weights: `Σ_i W_i ∫∫_(B_i) f` with
//! `W_i` band `i`'s screen area over its texture-plane area. Where the
//! texture has prefix tables this is one outline pass over every band's
//! boundary (the lines between bands once, weighted by the difference of
//! their weights); elsewhere each band is an ordinary lookup.
//!
//! # The bound
//! Within a band the pulled-back density `w` (normalised to mean 1 over the
//! band's screen area) is `φ(ω) / mean φ`, `φ = ω⁻³`, with `ω` in
//! `[ω_i, ω_(i+1)]`. For any constant `c`, the band's uniform mean on the
//! quad and its mean on the pixel differ by
//!
//! ```text
//! |∫ (f - c)(w - 1)| <= sup |f - c| · ∫ |w - 1| <= (range f / 2) · ∫ |w - 1|
//! ```
//!
//! (take `c` mid-range; `w` depends on `ω` only, so `f` may be replaced by
//! its mean along each level line first). What `∫ |w - 1|` can be depends
//! on how `ω` is spread over the band:
//!
//! - **Any spread:** among all densities with mean 1 and values in
//!   `[m, ρ m]`, `ρ = (ω_(i+1) / ω_i)³`, `∫ |w - 1|` is largest for the
//!   two-point one at `m` and `ρ m`, which gives
//!   `2 (ρm - 1)(1 - m) / ((ρ - 1) m)`, maximal at `m = 1/√ρ`:
//!   `∫ |w - 1| <= 2 (√ρ - 1) / (√ρ + 1)`.
//! - **A band's spread:** a band is a convex polygon of the pixel square
//!   and `ω` is affine on it, so `ω` is spread over `[ω_i, ω_(i+1)]` with a
//!   density proportional to the length of the band's chord along the
//!   level line: a **concave** density (Brunn's theorem in the plane). It
//!   cannot put its mass at the two ends. A concave density on an interval
//!   is a mixture of tent densities (its linear part is a mix of the two
//!   end tents, its curvature a mix of interior ones), and for each value
//!   of `mean φ` the objective is linear in the density, so the supremum
//!   is over mixtures of two tents. A search over all such pairs finds it
//!   at the **linear** densities (mixtures of the two end tents), at
//!   0.500 of the two-point bound for `r = ω_(i+1) / ω_i` near 1, 0.512 at
//!   `r = 1.5`, 0.534 at 2, 0.579 at 3, and tending to 1 as `r` grows.
//!   [`weight_error`] takes `κ(r) = min(1, 0.5 + 0.1 (r - 1))` of the
//!   two-point bound, above that curve everywhere; the unit tests check it
//!   against the linear family and against random concave densities.
//!
//! So the band's weighting error is at most
//! [`weight_error`]`(ρ) = κ(ρ^(1/3)) (√ρ - 1) / (√ρ + 1)` of the channel's
//! range over it, about `(ρ - 1) / 8` for `ρ` near 1, whatever the band's
//! shape. The same holds for any convex piece of a band (the joint
//! descent's pieces), and for the whole pixel square when it is one band.
//! The pixel's error is the screen-area-weighted sum of its bands', at most
//! the largest.
//!
//! Bands are cut until that is at most [`WEIGHT_SHARE`]` · δ`, and each is
//! looked up at `δ` minus its bound (at least `(1 - WEIGHT_SHARE) δ`):
//! formula (8)'s estimate is linear in `δ`, so cover and weighting
//! together stay within what `δ` promises a uniform lookup. Where the work
//! budget caps the bands ([`MAX_CELLS`], or fewer when the budget split
//! would starve them) the bound is reported ([`Filtered::weight_error`])
//! and the result is flagged [`Filtered::coarsened`], as a budget-coarsened
//! uniform lookup is.
//!
//! # Levels
//! A band is thin across the level lines, so formula (9) on its own
//! outline would cut it at a much finer level than the quad. It is cut at
//! the quad's level instead (its perimeter for formula (9) and its work
//! budget are the quad's, scaled by its share of the quad's area). That
//! keeps the cover's error the quad's: summed over the bands with their
//! weights, a level-`g` square crossing the line between bands `i` and
//! `i + 1` contributes `(W_i - W_(i+1))` times its smearing error, since its
//! level-`g` mean and its texels have the same integral over the whole
//! square; the adjacent bands' weights `W` differ by at most the factor
//! `ρ`, so the interior lines add `O(ρ - 1)` of what the quad's outline
//! does.
//!
//! # One pass for all bands
//! The bands' sum needs no lookup a band. Where the texture has prefix
//! tables for the level and the outline suits the quad, one outline pass
//! integrates every band (`banded_outline`), giving the bands' own lookups'
//! sum at the quad's level. Where the bands would descend, one descent of
//! the tree does (`banded_descent`, [`crate::lookup::band`]): each piece a
//! square adds counts with its exact screen area (the inverse homography
//! maps it to a polygon of the pixel square), and a square is taken whole
//! only where the weight varies across it as little as across one band, so
//! the bound above holds for it; a uniform square (a leaf) is exact
//! whatever its size. Where a thin band's own budget (its floor,
//! [`MIN_CELL_BUDGET`]) would cut it finer than the quad, the descent runs
//! under the bands' summed budget. Elsewhere (clamp and black wraps,
//! bilinear magnification, the strips mode, bands whose own outlines are
//! cheaper) the bands are looked up one by one, each in its own frame.
//!
//! # Two bands where one would do
//! The bound is worst-case: a texture at its extremes on either side of
//! a level line. Most of a pixel's actual weighting error is its first
//! order, the texture's gradient along `ω`'s, and that a second band takes
//! out. So a pixel the bound lets be one band is cut in two at
//! `ω = √(ω_min ω_max)` where one outline pass takes both
//! (`two_band_edges`: the square's four sides, the two the line crosses
//! integrated in one pass each with one evaluation at the crossing, and
//! the line once; a line through a corner takes the general cut), and is
//! looked up at `δ` minus the two bands' bound; elsewhere (no prefix
//! tables, other wraps, modes and magnifications, bands too thin for the
//! outline) it stays one band. A quad inside one texel sees a constant
//! texture and takes no bands at all. On the horizon scene at
//! δ = 0.05 (`fragtex study --quick`): zoneplate RMSE below the horizon
//! 0.00053 → 0.00020 (0.00060 → 0.00021 in its middle rows), photo 0.00031
//! → 0.00023; the lookups' time against the uniform weighting's, 1.15x →
//! 1.2-1.25x on both (`cargo bench --bench horizon -- --weighting both`,
//! `docs/benchmarks.md`). The descent's textures (the checker's uniform
//! squares) keep one band: there a second would cost a second descent.
//!
//! # When the pixel's measure is not defined
//! Bow-ties, non-convex and degenerate quads (lines, points) have no
//! homography from the square with `ω > 0` everywhere: the pixel does not
//! map one-to-one onto them. They fall back to the uniform weight, flagged
//! by [`Filtered::weighting`] being [`Weighting::Uniform`].
//!
//! The derivative (parallelogram) footprints of `fragtex_filter_derivatives`
//! are affine: their weight is constant, and both weightings give the same
//! result there.

use crate::lookup::adaptive;
use crate::lookup::band::Bands;
use crate::lookup::filter::{
    FilterOptions, Filtered, Magnification, Mode, filter_normalised, filter_normalised_with,
};
use crate::lookup::level::{estimated_error, level_within_budget, split_level};
use crate::lookup::outline::{self, Outline, WeightedEdge};
use crate::lookup::quad::{DEGENERATE_AREA, Footprint, Kind, Quad};
use crate::lookup::shared_sides::{SharedSides, Side};
use crate::lookup::wrap::Wrap;
use crate::polygon::{MAX_CLIPPED, Poly, Pt, Rect, crossing, signed_area};
use crate::texture::Texture;
use crate::texture::tree::Tree;
use arrayvec::ArrayVec;

/// Which measure a lookup averages the texture under.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Hash)]
#[repr(u8)]
pub enum Weighting {
    /// Uniform over the quad, the paper's footprint model. The default.
    #[default]
    Uniform = 0,
    /// The pixel's own box filter: uniform on the pixel square, i.e. the
    /// quad weighted by `|det D(H⁻¹)| = K / (c·u + d)³` for the homography
    /// `H` the four corners fix (see the module documentation). Corner `k`
    /// of the quad must be the image of pixel corner `k`, `(0,0), (1,0),
    /// (1,1), (0,1)`, or of the corners in any rotation or reflection of
    /// that order (the square's symmetries keep its uniform measure).
    Projective = 1,
}

/// Most bands a projective lookup cuts a pixel into. Past it the weighting
/// error bound exceeds `WEIGHT_SHARE · δ` and the lookup is flagged
/// coarsened: at δ = 0.05 only pixels whose `ω` varies by more than a factor
/// of 2.9 across them need more. The default budget allows 16 bands, a
/// factor of 1.7 (on the horizon scene, the two rows nearest the horizon,
/// where `ω` varies by factors of 8 and 1.9).
pub const MAX_CELLS: u32 = 32;

/// Share of `δ` the weighting error may take; the bands are looked up at
/// the rest (at least `(1 - WEIGHT_SHARE) δ`). A fifth: the weighting
/// bound is worst-case (a texture at its extremes on either side of a band)
/// while the cover's errors are usually far below `δ`, so the weighting
/// gets the finer tolerance. Measured on the horizon scene at δ = 0.05
/// (`fragtex study --quick` and `cargo bench --bench horizon -- --weighting
/// both`, `docs/benchmarks.md`), checker RMSE below the horizon and
/// lookups' time against the uniform weighting's: a quarter 0.00158 (1.26x
/// before the summed-budget descent), a fifth 0.00121 (1.18x), 0.15
/// 0.00077 (1.19x, the zoneplate 1.22x), a tenth 0.00035 (1.29x).
pub const WEIGHT_SHARE: f64 = 0.2;

/// Bound on the weighting error of one band, as a fraction of the
/// channel's range over it, when the pulled-back weight varies by at most
/// the factor `ρ` across it: `κ(r) (√ρ - 1) / (√ρ + 1)`, `r = ρ^(1/3)` the
/// band's ratio of `ω`, `κ(r) = min(1, 0.5 + 0.1 (r - 1))` (see "The
/// bound" in the module documentation), about `(ρ - 1) / 8` for `ρ` near 1.
pub fn weight_error(rho: f64) -> f64 {
    band_error(rho.cbrt())
}

/// [`weight_error`] of a band whose `ω` varies by the factor `r` (`>= 1`).
#[inline]
fn band_error(r: f64) -> f64 {
    let s = r * r.sqrt(); // √ρ
    (0.5 + 0.1 * (r - 1.0)).min(1.0) * (s - 1.0) / (s + 1.0)
}

/// Fewest bands `n`, at most `cap`, for which a pixel whose `ω` varies by
/// the factor `ratio` has [`band_error`] at most `e_max` in every band
/// (bands of equal ratio `ratio^(1/n)`), and that bound at `n` (above
/// `e_max` when the cap binds).
fn bands_needed(ratio: f64, e_max: f64, cap: u32) -> (u32, f64) {
    let e1 = band_error(ratio);
    if e1 <= e_max {
        return (1, e1);
    }
    // κ >= 1/2, so the two-point bound at 2 e_max gives a lower bound on n:
    // (√ρ - 1) / (√ρ + 1) <= e  <=>  ln ρ <= 2 ln((1 + e) / (1 - e))
    let e2 = 2.0 * e_max;
    let mut n = if e2 >= 1.0 {
        1
    } else {
        let ln_rho = 2.0 * (e2.ln_1p() - (-e2).ln_1p());
        (3.0 * ratio.ln() / ln_rho)
            .ceil()
            .clamp(1.0, f64::from(cap)) as u32
    };
    let at = |n: u32| band_error(ratio.powf(1.0 / f64::from(n)));
    let mut e = if n == 1 { e1 } else { at(n) };
    while n < cap && e > e_max {
        n += 1;
        e = at(n);
    }
    (n, e)
}

/// Least work budget a band is given: below it the band's level would be
/// coarsened into the texture's mean.
const MIN_CELL_BUDGET: u32 = 64;

/// `R = ω_max / ω_min` beyond which the homography is treated as
/// degenerate (a corner at the vanishing line): the pixel's measure on the
/// quad is then concentrated in a vanishing sliver that no band split
/// resolves, and the uniform weight is used, flagged.
const MAX_OMEGA_RATIO: f64 = 1e12;

/// The square-to-quad homography about corner `a` (local coordinates):
/// `H(x, y) = ((A x + B y) / ω, (D x + E y) / ω)`, `ω = 1 + g x + h y`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Homography {
    /// `[A, B, D, E]`.
    pub m: [f64; 4],
    /// `[g, h]`.
    pub w: [f64; 2],
}

impl Homography {
    /// The homography taking unit-square corner `k` to `local[k]`
    /// (`local[0]` must be the origin). `None` when the four points are not
    /// a strictly convex quad (then no homography maps the square onto it
    /// with `ω > 0`), or when the result is not finite.
    pub fn from_square(local: &[Pt; 4]) -> Option<Homography> {
        let [_, p1, p2, p3] = *local;
        if !strictly_convex(local) {
            return None;
        }
        let sx = -p1[0] + p2[0] - p3[0];
        let sy = -p1[1] + p2[1] - p3[1];
        let (dx1, dy1) = (p1[0] - p2[0], p1[1] - p2[1]);
        let (dx2, dy2) = (p3[0] - p2[0], p3[1] - p2[1]);
        let den = dx1 * dy2 - dx2 * dy1;
        let g = (sx * dy2 - sy * dx2) / den;
        let h = (dx1 * sy - dy1 * sx) / den;
        let hm = Homography {
            m: [
                (1.0 + g) * p1[0],
                (1.0 + h) * p3[0],
                (1.0 + g) * p1[1],
                (1.0 + h) * p3[1],
            ],
            w: [g, h],
        };
        let ok = hm.m.iter().chain(&hm.w).all(|v| v.is_finite())
            && [[1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]
                .iter()
                .all(|&p| hm.omega(p) > 0.0);
        ok.then_some(hm)
    }

    /// `ω(x, y) = 1 + g x + h y` at a point of the pixel square.
    #[inline]
    pub fn omega(&self, p: Pt) -> f64 {
        1.0 + self.w[0] * p[0] + self.w[1] * p[1]
    }

    /// The image of a pixel-square point (local texture-plane coordinates).
    #[inline]
    pub fn map(&self, p: Pt) -> Pt {
        let o = self.omega(p);
        let [a, b, d, e] = self.m;
        [(a * p[0] + b * p[1]) / o, (d * p[0] + e * p[1]) / o]
    }

    /// `ω_max / ω_min` over the pixel square (a linear function takes its
    /// extremes at the corners).
    pub fn omega_ratio(&self) -> f64 {
        let (lo, hi) = omega_range(self);
        hi / lo
    }
}

fn omega_range(hm: &Homography) -> (f64, f64) {
    let c = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]].map(|p| hm.omega(p));
    let lo = c.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = c.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (lo, hi)
}

/// Every turn of `a b c d` strictly the same way, and the quad simple
/// (a convex polygon's turns all agree; a bow-tie's do not).
fn strictly_convex(q: &[Pt; 4]) -> bool {
    let turn = |i: usize| {
        let (a, b, c) = (q[(i + 3) % 4], q[i], q[(i + 1) % 4]);
        (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0])
    };
    let t = [turn(0), turn(1), turn(2), turn(3)];
    (t.iter().all(|&v| v > 0.0) || t.iter().all(|&v| v < 0.0)) && signed_area(q) != 0.0
}

/// The part of convex polygon `p` where `ω(x) >= c` (`keep_above`) or
/// `<= c` (the square cut twice has at most 6 vertices).
fn clip_omega(p: &Poly, hm: &Homography, c: f64, keep_above: bool) -> Poly {
    p.clip_side(|q| {
        let v = hm.omega(q) - c;
        if keep_above { v } else { -v }
    })
}

/// The pixel square `P` (pixel units), corner `k` the image of the quad's
/// corner `k`.
const SQUARE: [Pt; 4] = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];

/// Band `i` of the pixel square between the level lines `ω = bounds[i]`
/// and `bounds[i + 1]`; the outer bands keep the square's own sides, so no
/// sliver is lost to rounding at `ω_min` and `ω_max`.
fn band(hm: &Homography, bounds: &[f64], i: usize) -> Poly {
    let mut b = Poly::new(&SQUARE);
    if i > 0 {
        b = clip_omega(&b, hm, bounds[i], true);
    }
    if i + 2 < bounds.len() {
        b = clip_omega(&b, hm, bounds[i + 1], false);
    }
    b
}

/// Band `i`'s image in the texture plane, counter-clockwise (the quad may
/// be clockwise there).
fn band_image(hm: &Homography, band: &Poly) -> Poly {
    let mut image = band.map(|p| hm.map(p));
    if image.signed_area() < 0.0 {
        image.pts[..image.len].reverse();
    }
    image
}

/// A band's work budget as its own lookup has it: its share of the quad's,
/// but at least [`MIN_CELL_BUDGET`] (or the whole budget, if smaller).
fn band_budget(options: &FilterOptions, share: f64) -> u32 {
    ((f64::from(options.budget) * share) as u32).max(MIN_CELL_BUDGET.min(options.budget))
}

/// A projective lookup, or `None` when the quad has no projective measure
/// (the caller then takes the uniform lookup of `fp` and flags it).
///
/// `quad` is the caller's quad; `fp` its normalisation (same origin).
pub(crate) fn filter_projective(
    quad: &Quad,
    fp: &Footprint,
    texture: &Texture,
    delta: f64,
    options: &FilterOptions,
    mut shared: Option<&mut SharedSides>,
) -> Option<Filtered> {
    if fp.kind != Kind::Area {
        return None;
    }
    let a = quad[0];
    let local: [Pt; 4] = quad.map(|p| [p[0] - a[0], p[1] - a[1]]);
    let hm = Homography::from_square(&local)?;
    let (lo, hi) = omega_range(&hm);
    let ratio = hi / lo;
    if !(ratio.is_finite() && ratio <= MAX_OMEGA_RATIO) {
        return None;
    }
    let uniform = FilterOptions {
        weighting: Weighting::Uniform,
        ..*options
    };
    if options.magnification == Magnification::Box && in_one_texel(fp, texture.tree(), options.wrap)
    {
        // the texture is constant on the quad: every weighting gives the
        // same value, and the uniform lookup has no weighting error
        let mut out = filter_normalised(fp, texture, delta, &uniform);
        out.weighting = Weighting::Projective;
        out.weight_cells = 1;
        out.weight_error = 0.0;
        return Some(out);
    }
    let e_max = WEIGHT_SHARE * delta;
    let by_budget = (options.budget / MIN_CELL_BUDGET).max(1);
    let (n, e) = bands_needed(ratio, e_max, MAX_CELLS.min(by_budget));
    let cell_delta = (delta - e).max((1.0 - WEIGHT_SHARE) * delta);
    if n == 1 {
        // Two bands where one outline pass takes them (see "Two bands
        // where one would do"), unless one band's bound is below an f32
        // colour's precision
        if e > f64::from(f32::EPSILON) {
            let e2 = band_error(ratio.sqrt());
            let two_delta = (delta - e2).max((1.0 - WEIGHT_SHARE) * delta);
            let bounds = [lo, (lo * hi).sqrt(), hi];
            if let Some(mut out) = banded_outline(
                fp,
                &hm,
                &bounds,
                texture,
                two_delta,
                options,
                shared.as_deref_mut(),
            ) {
                out.weight_cells = 2;
                out.weight_error = e2;
                return Some(out);
            }
        }
        // one band: the quad itself
        let mut out = filter_normalised_with(fp, texture, cell_delta, &uniform, shared);
        out.weighting = Weighting::Projective;
        out.weight_cells = 1;
        out.weight_error = e;
        out.coarsened |= e > e_max;
        return Some(out);
    }
    let mut all = [0.0; MAX_CELLS as usize + 1];
    let bounds = &mut all[..=n as usize];
    for (i, b) in bounds.iter_mut().enumerate() {
        *b = match i as u32 {
            0 => lo,
            i if i == n => hi,
            i => lo * ratio.powf(f64::from(i) / f64::from(n)),
        };
    }
    let bounds = &*bounds;
    // one pass for all bands where the texture and options allow it, the
    // bands one by one everywhere else
    let mut out = banded_outline(fp, &hm, bounds, texture, cell_delta, options, shared)
        .or_else(|| banded_descent(fp, &hm, bounds, texture, cell_delta, options))
        .or_else(|| bands_one_by_one(fp, &hm, bounds, texture, cell_delta, options))?;
    out.weight_cells = n;
    out.weight_error = e;
    out.coarsened |= e > e_max;
    Some(out)
}

/// Whether the footprint lies inside one texel within its origin tile,
/// for the repeat and mirror wraps: the box-reconstructed texture (box
/// magnification), and so every level's means, is then constant on it,
/// and every weighting gives the same value (a magnified texture: the
/// curved objects scene's 256² grid on a 480 x 320 frame). Tested on the
/// footprint's bounding box in the texel grid (`s` to columns, `t` to
/// rows, a reflected tile read backwards); a box on a texel edge counts
/// as crossing it. (Larger uniform squares would need a descent of the
/// tree a lookup; on the horizon scene's textures it cost more than the
/// second bands it saved.)
fn in_one_texel(fp: &Footprint, tree: &Tree, wrap: [Wrap; 2]) -> bool {
    let cells = [f64::from(tree.width()), f64::from(tree.height())];
    let mut span = [[0u32; 2]; 2];
    for a in 0..2 {
        let (lo, hi) = match a {
            0 => (fp.bbox.x0, fp.bbox.x1),
            _ => (fp.bbox.y0, fp.bbox.y1),
        };
        let (mut lo, mut hi) = (lo + fp.origin.frac[a], hi + fp.origin.frac[a]);
        if !(lo >= 0.0 && hi < 1.0 && wrap[a].is_tiled()) {
            return false; // across a tile edge (or not finite)
        }
        if wrap[a] == Wrap::Mirror && fp.origin.tile[a].rem_euclid(2) == 1 {
            (lo, hi) = (1.0 - hi, 1.0 - lo);
        }
        span[a] = [(lo * cells[a]) as u32, (hi * cells[a]) as u32];
    }
    span[0][0] == span[0][1] && span[1][0] == span[1][1]
}

/// The bands looked up one by one, each in its own frame at the quad's
/// level, and summed by their screen areas: the general path (any wrap,
/// mode and magnification), and the one a band too thin for the quad's
/// frame needs.
fn bands_one_by_one(
    fp: &Footprint,
    hm: &Homography,
    bounds: &[f64],
    texture: &Texture,
    cell_delta: f64,
    options: &FilterOptions,
) -> Option<Filtered> {
    let mut sum = [0.0f64; 4];
    let mut total_area = 0.0;
    let mut out: Option<Filtered> = None;
    for i in 0..bounds.len() - 1 {
        let band = band(hm, bounds, i);
        let screen_area = band.signed_area().abs();
        if band.len < 3 || screen_area <= 0.0 {
            continue;
        }
        let image = band_image(hm, &band);
        // Every band at the quad's own level: its perimeter for formula (9)
        // and its budget are the quad's, scaled by its share of the quad's
        // area (see "Levels" in the module documentation).
        let share = (image.signed_area() / fp.area).clamp(0.0, 1.0);
        // Every band is looked up in its own frame: one far from corner `a`
        // (a huge quad's far end, 1e7 texels away) had its fragments'
        // clipped areas rounded to 1e-9, a thin band's whole area there, and
        // its mean left the texels' range (`fuzz/regressions/filter_extreme/
        // far-thin-band`, `ci-fresh-2`: no distance threshold held for all
        // band widths).
        let b = Rect::bounding(image.points());
        let extent = (b.x1 - b.x0).max(b.y1 - b.y0);
        let d = image.pts[0];
        let origin = fp.origin.shifted(d);
        let image = image.map(|p| [p[0] - d[0], p[1] - d[1]]);
        // A band that is a sliver in the texture plane (next to a vanishing
        // line: thin there, wide on screen) is a line sample, as a sliver
        // quad is: clipped as an area, its fragments' rounding was of the
        // order of its area, and its mean left the texels' range
        // (fuzz/regressions/filter/sliver-band-moved, ci-fresh-1; the first
        // showed once bands were moved to their own frame, which moved the
        // sliver's rounding).
        let cell = if image.signed_area() <= DEGENERATE_AREA * extent * extent {
            Some(Footprint::line(origin, image.points()))
        } else {
            Footprint::from_polys(origin, [image], fp.perimeter * share, Kind::Area)
        };
        let Some(cell) = cell else {
            continue;
        };
        let cell_options = FilterOptions {
            budget: band_budget(options, share),
            weighting: Weighting::Uniform,
            ..*options
        };
        let f = filter_normalised(&cell, texture, cell_delta, &cell_options);
        for (s, v) in sum.iter_mut().zip(f.colour) {
            *s += screen_area * f64::from(v);
        }
        total_area += screen_area;
        out = Some(match out {
            None => f,
            Some(acc) => merge(acc, &f),
        });
    }
    let mut out = out?;
    if total_area <= 0.0 || !total_area.is_finite() {
        return None;
    }
    for (c, s) in out.colour.iter_mut().zip(sum) {
        *c = (s / total_area) as f32;
    }
    out.kind = fp.kind;
    out.area = fp.area;
    out.weighting = Weighting::Projective;
    Some(out)
}

/// Most edges of a banded outline: a band has at most six sides (the
/// square cut by two level lines), and each line comes once.
const MAX_BAND_EDGES: usize = 6 * MAX_CELLS as usize;

/// A banded outline's weighted edges, counter-clockwise in the texture
/// plane (the quad's local frame).
type BandEdges = ArrayVec<WeightedEdge, MAX_BAND_EDGES>;

/// The bands' weighted outline ([`banded_outline`]) for any number of
/// bands `bounds` gives: the square cut one level line at a time (each
/// cut's crossing points shared by the bands either side, the outer bands
/// keeping the square's own sides as `band` does), every band's sides
/// weighted by its weight `W_i` (screen area over texture-plane area) and
/// each line between bands once, from the band below, weighted by the
/// difference. `None` for a degenerate band or one narrower than the
/// outline's precision floor.
fn band_edges(hm: &Homography, bounds: &[f64], edges: &mut BandEdges) -> Option<()> {
    let n = bounds.len() - 1;
    let square = Poly::new(&SQUARE);
    let mut bands: ArrayVec<(Poly, f64), { MAX_CELLS as usize }> = ArrayVec::new();
    let mut rest = square;
    for i in 0..n {
        let b = if i + 1 < n {
            let (below, above) = rest.split_side(|p| hm.omega(p) - bounds[i + 1]);
            rest = above;
            below
        } else {
            rest
        };
        let a = b.signed_area().abs();
        let image: ArrayVec<Pt, MAX_CLIPPED> = b.points().iter().map(|&p| hm.map(p)).collect();
        let area = signed_area(&image).abs();
        if b.len < 3
            || !(a > 0.0 && area > 0.0 && area.is_finite())
            || too_thin(area, l1_perimeter(&image))
        {
            return None;
        }
        bands.try_push((b, a / area)).ok()?;
    }
    // the integrator wants counter-clockwise outlines in the texture plane
    let flip = square.mapped_signed_area(|p| hm.map(p)) < 0.0;
    let on = |p: Pt, c: f64| (hm.omega(p) - c).abs() <= 1e-12 * c;
    for (i, (b, w)) in bands.iter().enumerate() {
        let pts = b.points();
        for j in 0..pts.len() {
            let (p, q) = (pts[j], pts[(j + 1) % pts.len()]);
            let weight = if i > 0 && on(p, bounds[i]) && on(q, bounds[i]) {
                continue; // the line below: band i-1 takes it
            } else if i + 1 < n && on(p, bounds[i + 1]) && on(q, bounds[i + 1]) {
                w - bands[i + 1].1
            } else {
                *w
            };
            let (a, c) = (hm.map(p), hm.map(q));
            let (a, b) = if flip { (c, a) } else { (a, c) };
            // pieces of the pixel's sides `b c` (x = 1) and `d a` (x = 0):
            // the cuts put their points exactly on them
            let side = match (p[0], q[0]) {
                (1.0, 1.0) => Side::Right(i as u8),
                (0.0, 0.0) => Side::Left(i as u8),
                _ => Side::Inner,
            };
            edges
                .try_push(WeightedEdge {
                    a,
                    b,
                    w: weight,
                    split: None,
                    side,
                })
                .ok()?;
        }
    }
    Some(())
}

/// [`band_edges`] for two bands, cut at the level line `ω = c`, straight
/// from the pixel square: its four sides, the two the line crosses split
/// there ([`WeightedEdge::split`]: one pass along each, one evaluation at
/// the crossing), and the line once. The same integral for two edge passes
/// fewer, and the bands' areas from the same six points: this is every
/// projective lookup the bound lets be one band (see "Two bands where one
/// would do" in the module documentation). `None` where the line does not
/// cross two sides strictly (through a corner: the general cut takes it)
/// or a band is degenerate or too thin.
fn two_band_edges(hm: &Homography, c: f64, edges: &mut BandEdges) -> Option<()> {
    // per band (0: ω < c): twice the screen and texture-plane areas and the
    // texture-plane L1 perimeter, summed side piece by side piece
    let mut screen = [0.0; 2];
    let mut plane = [0.0; 2];
    let mut length = [0.0; 2];
    let mut add = |band: usize, (p, q): (Pt, Pt), (a, b): (Pt, Pt)| {
        screen[band] += cross(p, q);
        plane[band] += cross(a, b);
        length[band] += l1_length(a, b);
    };
    // (side's start, end, crossing, band at the start)
    let mut sides = [([0.0; 2], [0.0; 2], None, 0usize); 4];
    let (mut exit, mut entry) = (None, None);
    for (k, side) in sides.iter_mut().enumerate() {
        let (p, q) = (SQUARE[k], SQUARE[(k + 1) % 4]);
        let (fp, fq) = (hm.omega(p) - c, hm.omega(q) - c);
        if fp == 0.0 || fq == 0.0 || !(fp.is_finite() && fq.is_finite()) {
            return None;
        }
        let (bp, bq) = (usize::from(fp > 0.0), usize::from(fq > 0.0));
        let (a, b) = (hm.map(p), hm.map(q));
        let mut x = None;
        if bp != bq {
            // the crossing `Poly::split_side` computes for the bands
            let xs = crossing(p, q, fp, fq);
            let xm = hm.map(xs);
            add(bp, (p, xs), (a, xm));
            add(bq, (xs, q), (xm, b));
            if bp == 0 {
                exit = Some((xs, xm));
            } else {
                entry = Some((xs, xm));
            }
            x = Some(xm);
        } else {
            add(bp, (p, q), (a, b));
        }
        *side = (a, b, x, bp);
    }
    let ((x1s, x1), (x2s, x2)) = (exit?, entry?);
    add(0, (x1s, x2s), (x1, x2));
    add(1, (x2s, x1s), (x2, x1));
    let mut w = [0.0; 2];
    for i in 0..2 {
        let (a, area) = (0.5 * screen[i].abs(), 0.5 * plane[i].abs());
        if !(a > 0.0 && area > 0.0 && area.is_finite()) || too_thin(area, length[i]) {
            return None;
        }
        w[i] = a / area;
    }
    // the integrator wants counter-clockwise outlines in the texture plane
    let flip = plane[0] + plane[1] < 0.0;
    for (k, (a, b, x, bp)) in sides.into_iter().enumerate() {
        let e = WeightedEdge {
            a,
            b,
            w: w[bp],
            split: x.map(|x| (x, w[1 - bp])),
            // the square's sides in order: `a b`, `b c`, `c d`, `d a`
            side: match k {
                1 => Side::Right(0),
                3 => Side::Left(0),
                _ => Side::Inner,
            },
        };
        edges.push(if flip { e.reversed() } else { e });
    }
    let line = WeightedEdge {
        a: x1,
        b: x2,
        w: w[0] - w[1],
        split: None,
        side: Side::Inner,
    };
    edges.push(if flip { line.reversed() } else { line });
    Some(())
}

/// Whether a band's image (texture plane, area `area`, L1 perimeter
/// `length`) is narrower than
/// the outline's precision floor (the uniform outline's `MIN_EXTENT`): its
/// edges would integrate prefix sums whose rounding is that of the table
/// values, not of the band, and divided by its tiny area left the texels'
/// range (a band 4e-8 wide at a quad's collapsed edge read 1.0018:
/// fuzz/regressions/filter_extreme/collapsed-edge-band). Such a band goes
/// to the descent. The L1 perimeter (at least the true one) keeps the
/// test conservative without a square root an edge.
fn too_thin(area: f64, length: f64) -> bool {
    2.0 * area < outline::MIN_EXTENT * length
}

/// Sum of `|dx| + |dy|` over a closed polygon's edges: at least its
/// perimeter, at most `√2` times it.
fn l1_perimeter(pts: &[Pt]) -> f64 {
    let n = pts.len();
    (0..n).map(|i| l1_length(pts[i], pts[(i + 1) % n])).sum()
}

/// `|dx| + |dy|` of the segment `a -> b`.
#[inline]
fn l1_length(a: Pt, b: Pt) -> f64 {
    (b[0] - a[0]).abs() + (b[1] - a[1]).abs()
}

/// `a × b`, twice the signed area of the triangle `(0, a, b)`: a shoelace
/// term.
#[inline]
fn cross(a: Pt, b: Pt) -> f64 {
    a[0] * b[1] - b[0] * a[1]
}

/// The bands' sum `Σ_i W_i ∫∫_(B_i) f_g` in one outline integration, `W_i`
/// band `i`'s screen area over its texture-plane area: Green's theorem on
/// every band's boundary, each line between two bands integrated once with
/// the difference of their weights. The same number as integrating the
/// bands one by one at the quad's level, for the cost of the quad's
/// outline plus the lines between bands (which run along the level lines
/// of `ω`: across few rows where the perspective is along the rows).
///
/// `None` where the outline does not apply (no prefix tables for the level,
/// clamp or black wrap, bilinear magnification, a mode other than adaptive,
/// [`adaptive::family`] preferring the descent, a degenerate band): the
/// caller then looks the bands up one by one.
fn banded_outline(
    fp: &Footprint,
    hm: &Homography,
    bounds: &[f64],
    texture: &Texture,
    delta: f64,
    options: &FilterOptions,
    shared: Option<&mut SharedSides>,
) -> Option<Filtered> {
    let tables = texture.prefix_tables()?;
    if options.mode != Mode::Adaptive
        || options.magnification != Magnification::Box
        || !(options.wrap[0].is_tiled() && options.wrap[1].is_tiled())
    {
        return None;
    }
    let tree = texture.tree();
    let depth = i32::from(tree.depth());
    let k = split_level(delta, fp.area, fp.perimeter);
    let g_wanted = k.min(depth);
    let g = level_within_budget(g_wanted, fp.perimeter, options.budget);
    // the outline suits the quad (else the descent does)
    adaptive::family(fp, tables, g)?;
    // filled in place: the edges are a 10 KB array
    let mut edges = BandEdges::new();
    let built = match bounds {
        &[_, c, _] => two_band_edges(hm, c, &mut edges),
        _ => None,
    };
    if built.is_none() {
        edges.clear();
        band_edges(hm, bounds, &mut edges)?;
    }
    let shoelace: f64 = edges
        .iter()
        .map(|e| match e.split {
            None => e.w * cross(e.a, e.b),
            Some((x, w_after)) => e.w * cross(e.a, x) + w_after * cross(x, e.b),
        })
        .sum();
    // Σ_i W_i · area(B_i) is the square's screen area, 1: an edge taken
    // twice or lost would show here
    if (0.5 * shoelace - 1.0).abs() > 1e-9 {
        return None;
    }
    // The family by every edge's cost, the lines between bands included
    // ([`adaptive::cheaper_family`]'s model): the lines run along `ω`'s
    // level lines, across the columns where the quad's long side is along
    // `t`, and can tip the choice.
    let (ds, dt) = edges.iter().fold((0.0, 0.0), |(ds, dt), e| {
        (ds + (e.b[0] - e.a[0]).abs(), dt + (e.b[1] - e.a[1]).abs())
    });
    let (family, _) = adaptive::cheaper_of(&tables.levels[g as usize], ds, dt);
    let mut line = Outline::default();
    outline::integrate_edges(
        tables,
        tree,
        g as usize,
        family,
        &fp.origin,
        &edges,
        &fp.bbox,
        options.wrap,
        shared,
        &mut line,
    );
    let ch = usize::from(tree.channels());
    let mut colour = [0.0f32; 4];
    for (c, v) in colour.iter_mut().zip(line.sum).take(ch) {
        *c = v as f32;
    }
    texture.touch();
    let level_used = if g < g_wanted { g } else { k };
    Some(Filtered {
        colour,
        kind: fp.kind,
        level: k,
        level_used,
        traversal_level: g,
        coarsened: g < g_wanted,
        fragments: line.strips,
        daughter_fragments: line.daughters,
        family: Some(family),
        area_ratio: 1.0,
        area: fp.area,
        estimated_error: estimated_error(level_used, fp.area, fp.perimeter),
        nodes_visited: 0,
        outline_steps: line.steps,
        weighting: Weighting::Projective,
        weight_cells: 1,
        weight_error: 0.0,
    })
}

/// The pixel's measure in one descent of the tree at the quad's level
/// ([`crate::lookup::band`]): every piece a square adds weighted by its
/// exact screen area, squares taken whole only where the weight varies as
/// little as across one band. Within the bands' bound of the exact
/// weighted integral, as the bands' own descents are (closer: their
/// pieces carry their band's mean weight), for one traversal and no cut
/// along the band lines. Where a thin band's own lookup would stop at a
/// finer level (its budget's floor) the descent runs under the bands'
/// summed budget. `None` where it does not apply
/// (clamp or black wrap, bilinear magnification, the strips mode, bands
/// that would take their own outlines) or where
/// the covered weighted area strays from the bands' screen area by more
/// than rounding (a band too thin for the local frame's precision, far from
/// corner `a`): the caller then looks the bands up one by one, each in its
/// own frame.
fn banded_descent(
    fp: &Footprint,
    hm: &Homography,
    bounds: &[f64],
    texture: &Texture,
    delta: f64,
    options: &FilterOptions,
) -> Option<Filtered> {
    if options.mode == Mode::Strips
        || options.magnification != Magnification::Box
        || !(options.wrap[0].is_tiled() && options.wrap[1].is_tiled())
    {
        return None;
    }
    let n = bounds.len() - 1;
    let mut areas = [(0.0, 0.0); MAX_CELLS as usize];
    for (i, a) in areas.iter_mut().enumerate().take(n) {
        let b = band(hm, bounds, i);
        *a = (
            b.signed_area().abs(),
            b.mapped_signed_area(|p| hm.map(p)).abs(),
        );
    }
    let depth = i32::from(texture.tree().depth());
    let k = split_level(delta, fp.area, fp.perimeter);
    let g = level_within_budget(k.min(depth), fp.perimeter, options.budget);
    // Each band's own lookup has the quad's level, but a thin band's work
    // budget has a floor (`MIN_CELL_BUDGET`): where the quad's budget binds
    // (next to the horizon) such a band is cut finer than the quad. Those
    // bands are thin in the texture plane and wide on screen, the part of
    // the pixel nearest the eye. There the descent runs under the bands'
    // summed budget, the work their own lookups would be allowed, at the
    // level that budget gives the quad. Against the bands one by one (their
    // own levels) on the horizon scene at δ = 0.05: the checker's lookups
    // 1.27x → 1.18x the uniform ones' time, its near-horizon RMSE 0.00018 →
    // 0.00011, the photo's 0.00052 → 0.00078. (At the quad's own budget the
    // photo's doubled; stopping each square at the finest level of the
    // bands it meets cost the checker 3.4x the uniform lookups.)
    let mut summed = 0u32;
    let mut finer = false;
    for &(_, area) in &areas[..n] {
        let share = (area / fp.area).clamp(0.0, 1.0);
        let b = band_budget(options, share);
        summed = summed.saturating_add(b);
        finer |= level_within_budget(k.min(depth), fp.perimeter * share, b) != g;
    }
    let options = &FilterOptions {
        budget: if finer { summed } else { options.budget },
        ..*options
    };
    let g = level_within_budget(k.min(depth), fp.perimeter, options.budget);
    if options.mode == Mode::Adaptive
        && let Some(tables) = texture.prefix_tables()
    {
        // Tables for the level: the bands one by one may each take their
        // own outline, cheaper than descending where the texture has
        // detail (bands cut across the quad's long side, so a band's
        // strips are few even where the quad's are many). The middle band
        // stands for them in the cost model.
        let mid = band_image(hm, &band(hm, bounds, n / 2));
        let share = (mid.signed_area() / fp.area).clamp(0.0, 1.0);
        if let Some(cell) =
            Footprint::from_polys(fp.origin, [mid], fp.perimeter * share, Kind::Area)
            && adaptive::family(&cell, tables, g).is_some()
        {
            return None;
        }
    }
    let total: f64 = areas[..n].iter().map(|a| a.0).sum();
    let bands = Bands::new(hm, bounds, total)?;
    let mut out = Filtered::start(fp, k, depth);
    let uniform = FilterOptions {
        weighting: Weighting::Uniform,
        ..*options
    };
    let (sum, covered) = adaptive::integrate(
        fp,
        texture,
        k,
        &uniform,
        false,
        Some(&bands),
        None,
        &mut out,
    );
    if !(covered > 0.0 && (covered - bands.total).abs() <= 1e-9 * bands.total) {
        return None;
    }
    let ch = usize::from(texture.tree().channels());
    for (c, v) in out.colour.iter_mut().zip(sum).take(ch) {
        *c = (v / covered) as f32;
    }
    texture.touch();
    out.weighting = Weighting::Projective;
    Some(out)
}

/// Work counters of two cells added; levels kept at their extremes (the
/// finest asked, the coarsest used).
fn merge(mut a: Filtered, b: &Filtered) -> Filtered {
    a.level = a.level.max(b.level);
    a.level_used = a.level_used.min(b.level_used);
    a.traversal_level = a.traversal_level.max(b.traversal_level);
    a.coarsened |= b.coarsened;
    a.fragments = a.fragments.saturating_add(b.fragments);
    a.daughter_fragments = a.daughter_fragments.saturating_add(b.daughter_fragments);
    a.family = if a.family == b.family { a.family } else { None };
    a.area_ratio = a.area_ratio.max(b.area_ratio);
    a.estimated_error = a.estimated_error.max(b.estimated_error);
    a.nodes_visited = a.nodes_visited.saturating_add(b.nodes_visited);
    a.outline_steps = a.outline_steps.saturating_add(b.outline_steps);
    a
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lookup::filter::filter_footprint;
    use crate::lookup::fragment::Family;
    use crate::lookup::wrap::Wrap;
    use crate::texture::raster::{Texels, build_texture};

    /// Pixel `(i, j)`'s quad on a ground plane seen from height 1 (screen
    /// rows `j > 0` below the horizon, 40 pixels a unit of screen), about
    /// texture point `(s0, t0)`: quads of a few to hundreds of texels.
    fn ground(i: f64, j: f64, s0: f64, t0: f64) -> Quad {
        let uv = |x: f64, y: f64| {
            let (x, y) = (x / 40.0 - 0.4, y / 40.0);
            [s0 + x / y / 4.0, t0 + 1.0 / y / 16.0]
        };
        [
            uv(i, j),
            uv(i + 1.0, j),
            uv(i + 1.0, j + 1.0),
            uv(i, j + 1.0),
        ]
    }

    /// The pixel's exact box-filtered value over texels `f` (64 x 64,
    /// repeated): every texel square clipped against the quad, mapped back
    /// to the pixel square by the inverse homography (`p = M⁻¹ u / λ(u)`,
    /// written out here on its own) and weighted by its screen area.
    fn exact_pixel(q: &Quad, hm: &Homography, f: &[f32]) -> f64 {
        let [a, b, d, e] = hm.m;
        let det = a * e - b * d;
        let [g, h] = hm.w;
        let to_screen = |u: Pt| {
            let u = [u[0] - q[0][0], u[1] - q[0][1]];
            let (x, y) = ((e * u[0] - b * u[1]) / det, (a * u[1] - d * u[0]) / det);
            let l = 1.0 - g * x - h * y;
            [x / l, y / l]
        };
        let poly = Poly::new(q);
        let bb = Rect::bounding(q);
        let (mut sum, mut area) = (0.0, 0.0);
        for j in (bb.y0 * 64.0).floor() as i64..=(bb.y1 * 64.0).floor() as i64 {
            for i in (bb.x0 * 64.0).floor() as i64..=(bb.x1 * 64.0).floor() as i64 {
                let r = Rect {
                    x0: i as f64 / 64.0,
                    y0: j as f64 / 64.0,
                    x1: (i + 1) as f64 / 64.0,
                    y1: (j + 1) as f64 / 64.0,
                };
                let c = poly.clip_rect(&r);
                if c.len < 3 {
                    continue;
                }
                let s = c.map(to_screen).signed_area().abs();
                sum += s * f64::from(f[(j.rem_euclid(64) * 64 + i.rem_euclid(64)) as usize]);
                area += s;
            }
        }
        assert!((area - 1.0).abs() < 1e-9, "screen areas add up to {area}");
        sum
    }

    /// The joint descent ([`banded_descent`]) and the bands one by one
    /// ([`bands_one_by_one`]) both stay within the weighting bound of the
    /// pixel's exact value where the cover is exact (the stop level at the
    /// texels), the joint descent closer (its pieces carry their exact
    /// screen areas); on a texture with uniform squares and one of texels,
    /// for quads from the horizon to the foreground. Where the budget binds
    /// the joint descent runs under the bands' summed budget, never coarser
    /// than the quad's own.
    #[test]
    fn banded_descent_is_within_the_bound_of_the_exact_pixel() {
        let checker: Vec<f32> = (0..64 * 64u32)
            .map(|i| (((i % 64) / 8 + (i / 64) / 8) % 2) as f32)
            .collect();
        let noise: Vec<f32> = (0..64 * 64u32)
            .map(|i| (i.wrapping_mul(2_654_435_761) >> 24) as f32 / 255.0)
            .collect();
        let (mut compared, mut weighted, mut finer) = (0, 0, 0);
        let (mut sq_joint, mut sq_bands) = (0.0, 0.0);
        for texels in [checker, noise] {
            let t = build_texture(
                &Texels::from_linear_premultiplied(texels.clone(), 64, 64, 1).unwrap(),
                None,
            )
            .unwrap();
            for (j, s0, t0) in [
                (1.0, 0.3, 0.1),
                (2.5, 1e3 + 0.7, -2.2),
                (7.0, 0.0, 0.0),
                (40.0, 0.5, 0.5),
            ] {
                for i in [0.0, 3.5, 16.0, 39.0] {
                    let q = ground(i, j, s0, t0);
                    let fp = Footprint::new(&q).unwrap();
                    let a = q[0];
                    let hm =
                        Homography::from_square(&q.map(|p| [p[0] - a[0], p[1] - a[1]])).unwrap();
                    let exact = exact_pixel(&q, &hm, &texels);
                    let (lo, hi) = omega_range(&hm);
                    for n in [6u32, 24] {
                        let bounds: Vec<f64> = (0..=n)
                            .map(|k| lo * (hi / lo).powf(f64::from(k) / f64::from(n)))
                            .collect();
                        let bound = weight_error((hi / lo).powf(3.0 / f64::from(n)));
                        // the descent mode (the adaptive one may leave
                        // textured bands to their own outlines); a budget
                        // that never binds, and one that coarsens the quad
                        for (delta, budget) in [(1e-3, 1 << 24), (0.05, 1 << 20), (0.01, 96)] {
                            let o = FilterOptions {
                                mode: Mode::Descent,
                                budget,
                                ..FilterOptions::default()
                            };
                            let b = bands_one_by_one(&fp, &hm, &bounds, &t, delta, &o).unwrap();
                            let d = banded_descent(&fp, &hm, &bounds, &t, delta, &o)
                                .unwrap_or_else(|| panic!("({i}, {j}) n {n}: declined"));
                            let u = filter_normalised(&fp, &t, delta, &o);
                            if budget < 1 << 20 {
                                // where thin bands' floors would cut them finer,
                                // the summed budget: never coarser than the quad's
                                assert!(d.traversal_level >= u.traversal_level);
                                finer += usize::from(d.traversal_level > u.traversal_level);
                            } else {
                                assert_eq!(d.coarsened, b.coarsened);
                                assert!(!d.coarsened);
                            }
                            let (ed, eb) = (
                                (f64::from(d.colour[0]) - exact).abs(),
                                (f64::from(b.colour[0]) - exact).abs(),
                            );
                            if delta == 1e-3 {
                                // the cover is exact: only the weighting's error
                                for (what, err) in [("joint", ed), ("one by one", eb)] {
                                    assert!(
                                        err <= bound + 2e-6,
                                        "({i}, {j}) n {n}: {what} off by {err}, bound {bound}"
                                    );
                                }
                                sq_joint += ed * ed;
                                sq_bands += eb * eb;
                            }
                            weighted += usize::from((u.colour[0] - d.colour[0]).abs() > 1e-4);
                            compared += 1;
                        }
                    }
                }
            }
        }
        assert_eq!(compared, 192);
        // the weighting shows: most of these are not the uniform mean
        assert!(
            weighted >= 100,
            "{weighted} of {compared} differ from uniform"
        );
        // the small budget's summed budget is exercised
        assert!(finer >= 8, "only {finer} cut finer");
        // exact screen areas beat the bands' mean weights
        assert!(
            sq_joint < 0.1 * sq_bands,
            "joint {sq_joint:e} vs one by one {sq_bands:e}"
        );
    }

    /// The banded outline (one Green's-theorem pass over every band, the
    /// lines between bands taken once) and the bands looked up one by one
    /// by the descent integrate the same level-`g` means: they agree.
    #[test]
    fn banded_outline_matches_the_bands_one_by_one() {
        let noise: Vec<f32> = (0..256 * 256u32)
            .map(|i| (i.wrapping_mul(2_654_435_761) >> 24) as f32 / 255.0)
            .collect();
        let t = build_texture(
            &Texels::from_linear_premultiplied(noise, 256, 256, 1).unwrap(),
            None,
        )
        .unwrap();
        assert!(t.prefix_tables().is_some());
        let mut checked = 0;
        for (j, s0, t0) in [(1.0, 0.3, 0.1), (2.5, 0.7, 0.2), (7.0, 0.0, 0.0)] {
            for i in [0.0, 3.5, 16.0, 39.0] {
                let q = ground(i, j, s0, t0);
                let fp = Footprint::new(&q).unwrap();
                let hm = Homography::from_square(&local(&q)).unwrap();
                let (lo, hi) = omega_range(&hm);
                for (n, delta) in [(2u32, 0.05), (2, 0.01), (6, 0.05), (17, 0.05), (6, 0.01)] {
                    let bounds: Vec<f64> = (0..=n)
                        .map(|k| lo * (hi / lo).powf(f64::from(k) / f64::from(n)))
                        .collect();
                    let o = FilterOptions::default();
                    let Some(a) = banded_outline(&fp, &hm, &bounds, &t, delta, &o, None) else {
                        continue;
                    };
                    let d = FilterOptions {
                        mode: Mode::Descent,
                        ..o
                    };
                    let b = bands_one_by_one(&fp, &hm, &bounds, &t, delta, &d).unwrap();
                    if a.coarsened || b.coarsened {
                        // a binding budget: the bands' own budget floors
                        // may cut them at other levels
                        continue;
                    }
                    assert!(
                        (a.colour[0] - b.colour[0]).abs() < 2e-5,
                        "({i}, {j}) n {n} delta {delta}: {a:?} {b:?}"
                    );
                    checked += 1;
                }
            }
        }
        assert!(checked >= 10, "only {checked} banded outlines compared");
    }

    /// Two bands straight from the square (the split sides, one pass
    /// each) integrate what the general cut's bands do, to rounding, for
    /// both strip families and any perspective.
    #[test]
    fn two_band_edges_are_the_general_cut() {
        let noise: Vec<f32> = (0..128 * 128u32)
            .map(|i| (i.wrapping_mul(2_654_435_761) >> 24) as f32 / 255.0)
            .collect();
        let t = build_texture(
            &Texels::from_linear_premultiplied(noise, 128, 128, 1).unwrap(),
            None,
        )
        .unwrap();
        let tables = t.prefix_tables().unwrap();
        let mut checked = 0;
        for (j, s0, t0) in [
            (1.0, 0.3, 0.1),
            (2.5, 0.7, 0.2),
            (7.0, 0.0, 0.0),
            (30.0, 0.4, 0.9),
        ] {
            for i in [0.0, 3.5, 16.0, 39.0] {
                for q in [
                    ground(i, j, s0, t0),
                    ground(i, j, s0, t0).map(|p| [p[1], p[0]]),
                ] {
                    let fp = Footprint::new(&q).unwrap();
                    let hm = Homography::from_square(&local(&q)).unwrap();
                    let (lo, hi) = omega_range(&hm);
                    let bounds = [lo, (lo * hi).sqrt(), hi];
                    let (mut fast, mut general) = (BandEdges::new(), BandEdges::new());
                    if two_band_edges(&hm, bounds[1], &mut fast).is_none() {
                        continue;
                    }
                    band_edges(&hm, &bounds, &mut general).unwrap();
                    assert_eq!(fast.len(), 5);
                    for g in [3usize, 7] {
                        for family in [Family::Gz, Family::Gx] {
                            let run = |edges: &BandEdges| {
                                let mut acc = Outline::default();
                                outline::integrate_edges(
                                    tables,
                                    t.tree(),
                                    g,
                                    family,
                                    &fp.origin,
                                    edges,
                                    &fp.bbox,
                                    [Wrap::Repeat; 2],
                                    None,
                                    &mut acc,
                                );
                                acc.sum[0]
                            };
                            let (a, b) = (run(&fast), run(&general));
                            assert!(
                                (a - b).abs() <= 1e-9 * b.abs().max(1e-3),
                                "({i}, {j}) g {g} {family:?}: {a} vs {b}"
                            );
                            checked += 1;
                        }
                    }
                }
            }
        }
        assert!(checked >= 100, "only {checked} compared");
    }

    /// A perspective quad inside one texel is the texel's value, exactly,
    /// with no weighting error and one band, whatever its perspective; a
    /// quad the bound lets be one band takes two over many texels. In
    /// either tile parity of the mirror wrap.
    #[test]
    fn a_quad_inside_one_texel_is_one_band_and_exact() {
        let noise: Vec<f32> = (0..64 * 64u32)
            .map(|i| (i.wrapping_mul(2_654_435_761) >> 24) as f32 / 255.0)
            .collect();
        let t = build_texture(
            &Texels::from_linear_premultiplied(noise.clone(), 64, 64, 1).unwrap(),
            None,
        )
        .unwrap();
        // a trapezoid (perspective: no parallelogram) about `c`, `r` wide,
        // its far side `k` times its near one
        let quad = |c: Pt, r: f64, k: f64| -> Quad {
            [
                [c[0] - r, c[1] - r],
                [c[0] + r, c[1] - r],
                [c[0] + k * r, c[1] + r],
                [c[0] - k * r, c[1] + r],
            ]
        };
        for wrap in [Wrap::Repeat, Wrap::Mirror] {
            let o = FilterOptions {
                weighting: Weighting::Projective,
                wrap: [wrap; 2],
                ..FilterOptions::default()
            };
            for tile in [0.0, 1.0] {
                // texel (19, 40) of tile `tile` (reflected when odd and mirrored)
                let (x, y) = (19.5 / 64.0 + tile, 40.5 / 64.0 + tile);
                let f = filter_footprint(&quad([x, y], 0.3 / 64.0, 0.6), &t, 0.05, &o).unwrap();
                let (ix, iy) = if wrap == Wrap::Mirror && tile == 1.0 {
                    (63 - 19, 63 - 40)
                } else {
                    (19, 40)
                };
                assert_eq!(f.weighting, Weighting::Projective);
                assert_eq!((f.weight_cells, f.weight_error), (1, 0.0), "{f:?}");
                assert!((f.colour[0] - noise[iy * 64 + ix]).abs() < 1e-6, "{f:?}");
                let f = filter_footprint(&quad([x, y], 4.0 / 64.0, 0.98), &t, 0.05, &o).unwrap();
                assert_eq!(f.weight_cells, 2, "{wrap:?} {tile}: {f:?}");
                assert!(f.weight_error > 0.0);
            }
        }
    }

    fn local(q: &Quad) -> [Pt; 4] {
        q.map(|p| [p[0] - q[0][0], p[1] - q[0][1]])
    }

    #[test]
    fn homography_maps_the_corners() {
        let q: Quad = [[0.0, 0.0], [3.0, 0.5], [2.5, 2.0], [-0.5, 1.0]];
        let hm = Homography::from_square(&local(&q)).unwrap();
        for (s, c) in [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]
            .iter()
            .zip(q)
        {
            let p = hm.map(*s);
            assert!(
                (p[0] - c[0]).abs() < 1e-12 && (p[1] - c[1]).abs() < 1e-12,
                "{p:?} {c:?}"
            );
        }
    }

    #[test]
    fn parallelograms_are_affine() {
        let q: Quad = [[0.0, 0.0], [2.0, 1.0], [3.0, 3.0], [1.0, 2.0]];
        let hm = Homography::from_square(&local(&q)).unwrap();
        assert_eq!(hm.w, [0.0, 0.0]);
        assert_eq!(hm.omega_ratio(), 1.0);
    }

    #[test]
    fn bow_ties_and_non_convex_quads_have_none() {
        let bow: Quad = [[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]];
        assert!(Homography::from_square(&local(&bow)).is_none());
        let dart: Quad = [[0.0, 0.0], [2.0, 0.0], [0.5, 0.5], [0.0, 2.0]];
        assert!(Homography::from_square(&local(&dart)).is_none());
        let line: Quad = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]];
        assert!(Homography::from_square(&local(&line)).is_none());
    }

    /// The bound holds for the real densities of bands, and is not loose
    /// (the whole square of a strong perspective, `ω` from 1 to 2: 0.88 of
    /// it).
    #[test]
    fn weight_error_bounds_the_weight_spread_of_a_band() {
        for q in [
            [[0.0, 0.0], [4.0, 0.0], [3.0, 1.0], [1.0, 1.0]],
            [[0.0, 0.0], [2.0, 0.3], [1.6, 1.9], [-0.2, 0.8]],
        ] {
            let hm = Homography::from_square(&local(&q)).unwrap();
            let (lo, hi) = omega_range(&hm);
            let n = 256;
            let pts: Vec<Pt> = (0..n * n)
                .map(|k| {
                    let (i, j) = (k % n, k / n);
                    [
                        (f64::from(i) + 0.5) / f64::from(n),
                        (f64::from(j) + 0.5) / f64::from(n),
                    ]
                })
                .collect();
            let w: Vec<f64> = pts.iter().map(|&p| hm.omega(p).powi(-3)).collect();
            let mean = w.iter().sum::<f64>() / w.len() as f64;
            let spread = w.iter().map(|v| (v / mean - 1.0).abs()).sum::<f64>() / w.len() as f64;
            let bound = 2.0 * weight_error((hi / lo).powi(3));
            assert!(spread <= bound, "{spread} > {bound}");
            assert!(spread >= 0.8 * bound, "{spread} vs {bound}");
        }
        // (ρ - 1) / 8 near 1
        assert!((weight_error(1.0 + 1e-6) - 0.125e-6).abs() < 1e-12);
    }

    /// `∫ |w - 1|` for `ω` spread over `[1, r]` with density `p` (midpoint
    /// rule), `w = ω⁻³ / mean`.
    fn spread_1d(r: f64, p: impl Fn(f64) -> f64) -> f64 {
        let m = 4000;
        let dt = (r - 1.0) / f64::from(m);
        let ts: Vec<f64> = (0..m).map(|k| 1.0 + (f64::from(k) + 0.5) * dt).collect();
        let mass: f64 = ts.iter().map(|&t| p(t)).sum();
        let phi: f64 = ts.iter().map(|&t| p(t) * t.powi(-3)).sum::<f64>() / mass;
        ts.iter()
            .map(|&t| p(t) * (t.powi(-3) / phi - 1.0).abs())
            .sum::<f64>()
            / mass
    }

    /// The bound's `κ` holds for the densities a band's `ω` can have
    /// (concave: mixtures of tents) and is tight where bands live: the
    /// linear densities, where the supremum is, come within 5% of it for
    /// `r <= 1.2`.
    #[test]
    fn weight_error_bounds_every_concave_spread() {
        let tent = |c: f64, r: f64, t: f64| {
            // t > c only where c < r, so neither side divides by zero
            if t <= c && c > 1.0 {
                (t - 1.0) / (c - 1.0)
            } else {
                (r - t) / (r - c)
            }
        };
        let mut seed = 0x2545_F491_4F6C_DD1Du64;
        let mut uniform = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for r in [1.001, 1.01, 1.05, 1.2, 1.5, 2.0, 3.0, 5.0, 10.0, 100.0, 1e4] {
            let bound = 2.0 * weight_error(r * r * r);
            // the linear family: a mix of the two end tents
            let linear = (0..=100)
                .map(|k| {
                    let a = f64::from(k) / 100.0;
                    spread_1d(r, |t| a * (r - t) + (1.0 - a) * (t - 1.0))
                })
                .fold(0.0, f64::max);
            assert!(linear <= bound * (1.0 + 1e-6), "r {r}: {linear} > {bound}");
            if r <= 1.2 {
                assert!(linear >= 0.95 * bound, "r {r}: {linear} vs {bound}");
            }
            // random concave densities: mixtures of five tents (each of
            // unit mass, so the mixture's weights are the tents' shares)
            for _ in 0..100 {
                let tents: Vec<(f64, f64)> = (0..5)
                    .map(|_| (1.0 + (r - 1.0) * uniform(), uniform()))
                    .collect();
                let got = spread_1d(r, |t| {
                    tents.iter().map(|&(c, a)| a * tent(c, r, t)).sum::<f64>()
                });
                assert!(got <= bound * (1.0 + 1e-6), "r {r}: {got} > {bound}");
            }
        }
    }

    #[test]
    fn bands_tile_the_square() {
        // a trapezoid: ω varies along y only
        let q: Quad = [[0.0, 0.0], [4.0, 0.0], [3.0, 1.0], [1.0, 1.0]];
        let hm = Homography::from_square(&local(&q)).unwrap();
        let (lo, hi) = omega_range(&hm);
        let n = 7;
        let sq = Poly::new(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
        let mut total = 0.0;
        for i in 0..n {
            let c0 = lo * (hi / lo).powf(f64::from(i) / f64::from(n));
            let c1 = lo * (hi / lo).powf(f64::from(i + 1) / f64::from(n));
            let b = clip_omega(&clip_omega(&sq, &hm, c0, true), &hm, c1, false);
            total += b.signed_area();
        }
        assert!((total - 1.0).abs() < 1e-12, "{total}");
    }
}
