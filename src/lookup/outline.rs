//! The outline integrator: the level-`g` squares' integral over a
//! footprint, computed along its outline from [`PrefixTables`].
//!
//! # What is computed
//! The descent ([`crate::lookup::descent`]) returns
//!
//! ```text
//! Σ over level-g squares Q of  mean(Q) · area(footprint ∩ Q)
//! ```
//!
//! (uniform leaves above `g` standing for all their level-`g` squares). That
//! is the integral over the footprint of `f_g`, the texture replaced by its
//! level-`g` means: a piecewise-constant function on the level-`g` grid. This
//! module computes the same number another way. Cut the footprint into
//! horizontal strips one level-`g` row high: the method's GX strips, with
//! their ends exactly on the outline instead of rounded out to whole squares
//! (so the area ratio is exactly 1). Along row `r`, with the row prefix
//! integrals `F_r` and `G_r` of [`PrefixTables`], by Green's theorem, for a
//! counter-clockwise polygon `P`, `∫∫_P f_g = ∮_∂P F_r(s) dt`. On an edge
//! piece inside one row, from `(s_a, t_a)` to `(s_b, t_b)`, `s` is linear in
//! `t`, so
//!
//! ```text
//! ∫ F_r(s(t)) dt = (t_b - t_a) · (G_r(s_b) - G_r(s_a)) / (s_b - s_a)
//! ```
//!
//! exactly. A strip's cost is therefore O(1) however many squares it spans,
//! and a footprint costs O(rows its outline crosses), not O(squares it
//! touches). Uniform regions give no saving here (the descent's advantage),
//! but no clipping is done at all (its cost).
//!
//! # Space and units
//! Points are in the footprint's local frame, tile units. Beyond the unit
//! tile the tables' functions continue over the tiled plane (repeat, or
//! mirror with reflected odd tiles), relative to the footprint's own origin
//! tile, so values stay small however far the footprint lies from the
//! origin.
//!
//! # Precision
//! In f64: the `G` difference divided by `s_b - s_a` is used only when the
//! piece spans at least one column (so the division amplifies rounding by at
//! most `1 / column width` relative to `G`'s own magnitude); shorter pieces
//! cross at most one column edge and are integrated cell by cell with the
//! exact midpoint rule (`F` is linear inside a cell). The caller keeps
//! footprints narrower than [`MIN_EXTENT`] and wider than [`MAX_TILES`]
//! on the descent ([`crate::lookup::adaptive`]).

use crate::lookup::fragment::Family;
use crate::lookup::quad::{Footprint, Origin};
use crate::lookup::wrap::Wrap;
use crate::polygon::Pt;
use crate::texture::prefix_tables::{Cells, PrefixTables, StripBytes, Strips};
use crate::texture::tree::Tree;

/// Footprints narrower than this (tile units, on either axis) are left to
/// the descent: their outline integral would cancel most of its digits.
pub const MIN_EXTENT: f64 = 1e-6;

/// Footprints wider than this many tiles are left to the descent, which
/// takes whole tiles (and `2^m x 2^m` blocks of them) at once.
pub const MAX_TILES: f64 = 64.0;

/// What one outline integration gathered.
#[derive(Clone, Copy, Debug, Default)]
pub struct Outline {
    /// `Σ colour × area × weight`, per channel.
    pub sum: [f64; 4],
    /// Row strips (the footprint's fragments at level `g`).
    pub strips: u32,
    /// Strip pieces in distinct tiles along `s` (daughter fragments).
    pub daughters: u64,
    /// Edge pieces evaluated (the cost).
    pub steps: u32,
    /// The family of the last footprint integrated.
    pub family: Option<Family>,
}

/// `x.floor()` for the plane coordinates here (`|x| <= MAX_TILES + 2`,
/// finite): a truncating cast and one compare, where `f64::floor` is a libm
/// call on the x86-64 baseline (no SSE4.1 `roundsd`), a tenth of a step's
/// time.
#[inline]
fn floor(x: f64) -> f64 {
    let t = (x as i64) as f64;
    if t > x { t - 1.0 } else { t }
}

/// `$f::<CH>(args)` with `CH` the tables' channel count `$ch` (1 to 4), so
/// the evaluation's per-channel loops are unrolled for it.
macro_rules! per_channel_count {
    ($ch:expr, $f:ident($($arg:expr),* $(,)?)) => {
        match $ch {
            1 => $f::<1>($($arg),*),
            2 => $f::<2>($($arg),*),
            3 => $f::<3>($($arg),*),
            _ => $f::<4>($($arg),*),
        }
    };
}

/// One level's evaluation context for a footprint.
///
/// Axes are the strips' own: `[along, across]` (`[s, t]` for rows, `[t, s]`
/// for columns), and so are the points passed in. `CH` is the tables'
/// channel count: a constant, so every per-channel loop unrolls and the
/// values live in registers (`integrate` and `integrate_edges` pick it).
struct Eval<'a, const CH: usize> {
    st: &'a Strips,
    /// `st`'s stored values.
    stored: StripBytes<'a>,
    /// The level's means, which the strips' checkpoints are completed from.
    cells: Cells<'a>,
    /// Mirror, and the origin tile's parity, per axis `[along, across]`.
    mirror: [bool; 2],
    odd: [bool; 2],
}

/// A plane coordinate along the strips, resolved ([`Eval::along`]).
#[derive(Clone, Copy)]
struct Along {
    /// Its tile (relative to the origin tile), and the offset in it.
    mf: f64,
    u: f64,
    /// Whether that tile is reflected.
    refl: bool,
    /// The cell holding it inside the unit tile, and the distance from the
    /// cell's low edge.
    j: usize,
    d: f64,
    /// [`Eval::reflected_before`] of its tile.
    nref: f64,
}

impl<const CH: usize> Eval<'_, CH> {
    /// Whether plane tile `m` (relative to the origin tile) on `axis` is
    /// reflected.
    #[inline]
    fn reflected(&self, axis: usize, m: i64) -> bool {
        self.mirror[axis] && (self.odd[axis] ^ (m.rem_euclid(2) == 1))
    }

    /// Reflected tiles among `[min(0, m), max(0, m))`, signed like `m`.
    #[inline]
    fn reflected_before(&self, m: i64) -> f64 {
        if !self.mirror[0] {
            return 0.0;
        }
        let odd_in = |x: i64| x.div_euclid(2); // odd integers in [0, x), signed
        let odd = (odd_in(m) - odd_in(0)) as f64; // signed count of odd i
        // absolute tile = origin + i: reflected when that is odd
        if self.odd[0] { m as f64 - odd } else { odd }
    }

    /// Where plane coordinate `sigma` (tile units from the origin tile's
    /// left edge) falls along the strips: all [`Eval::plane`] needs of it
    /// whatever the strip. An edge leaves one strip where it enters the
    /// next, so consecutive steps share it.
    #[inline(always)]
    fn along(&self, sigma: f64) -> Along {
        let mf = floor(sigma);
        let m = mf as i64;
        let u = sigma - mf;
        let refl = self.reflected(0, m);
        // inside the unit tile: `u`, or `1 - u` in a reflected tile
        let w = if refl { 1.0 - u } else { u };
        let x = &self.st.along;
        let j = x.cell(w);
        Along {
            mf,
            u,
            refl,
            j,
            d: w - x.edges[j],
            nref: self.reflected_before(m),
        }
    }

    /// `[F, G]` at `a` along strip `r`, for every channel.
    #[inline(always)]
    fn plane_at(&self, r: usize, a: &Along) -> ([f64; CH], [f64; CH]) {
        let Along {
            mf,
            u,
            refl,
            j,
            d,
            nref,
        } = *a;
        // [F, G] inside the unit tile, from the edge below the point
        let (f0, g0, v) = self.st.at_edge::<CH>(self.cells, self.stored, r, j);
        let (mut fu, mut gu) = ([0.0; CH], [0.0; CH]);
        for c in 0..CH {
            fu[c] = f0[c] + v[c] * d;
            gu[c] = g0[c] + d * (f0[c] + 0.5 * v[c] * d);
        }
        let (mut f, mut g) = ([0.0; CH], [0.0; CH]);
        let (ts, g1s) = self.stored.totals::<CH>(r);
        for c in 0..CH {
            let (t, g1) = (ts[c], g1s[c]);
            let gm = t * mf * (mf - 1.0) * 0.5 + mf * g1 + nref * (t - 2.0 * g1);
            if refl {
                f[c] = mf * t + t - fu[c];
                g[c] = gm + mf * t * u + t * u - (g1 - gu[c]);
            } else {
                f[c] = mf * t + fu[c];
                g[c] = gm + mf * t * u + gu[c];
            }
        }
        (f, g)
    }

    /// `[F, G]` at plane coordinate `sigma` (tile units from the origin
    /// tile's left edge), row `r`.
    #[inline(always)]
    fn plane(&self, r: usize, sigma: f64) -> ([f64; CH], [f64; CH]) {
        self.plane_at(r, &self.along(sigma))
    }

    /// Left edge (plane coordinate) of the cell holding `sigma`.
    fn cell_left(&self, sigma: f64) -> f64 {
        let mf = floor(sigma);
        let u = sigma - mf;
        let x = &self.st.along;
        if self.reflected(0, mf as i64) {
            let j = x.cell(1.0 - u);
            mf + 1.0 - x.edges[j + 1]
        } else {
            mf + x.edges[x.cell(u)]
        }
    }

    /// Mean of `F` over `[sa, sb]` along row `r`, per channel. `aa` and
    /// `ab` cache [`Eval::along`] of `sa` and `sb` (filled where needed).
    #[inline(always)]
    fn mean_f(
        &self,
        r: usize,
        sa: f64,
        aa: &mut Option<Along>,
        sb: f64,
        ab: &mut Option<Along>,
    ) -> [f64; CH] {
        let d = sb - sa;
        let mut out = [0.0; CH];
        if d.abs() >= self.st.along.min_width {
            let (_, ga) = self.plane_at(r, aa.get_or_insert_with(|| self.along(sa)));
            let (_, gb) = self.plane_at(r, ab.get_or_insert_with(|| self.along(sb)));
            for c in 0..CH {
                out[c] = (gb[c] - ga[c]) / d;
            }
            return out;
        }
        let (lo, hi) = if sa <= sb { (sa, sb) } else { (sb, sa) };
        let b = self.cell_left(hi);
        if b > lo && b < hi {
            // one column edge inside: F is linear on each side of it
            let (f1, _) = self.plane(r, 0.5 * (lo + b));
            let (f2, _) = self.plane(r, 0.5 * (b + hi));
            let (w1, w2) = (b - lo, hi - b);
            for c in 0..CH {
                out[c] = (w1 * f1[c] + w2 * f2[c]) / (w1 + w2);
            }
        } else {
            out = self.plane(r, 0.5 * (lo + hi)).0;
        }
        out
    }

    /// Row edges (plane-relative, within tile `mt`) of band `i`: band `i`
    /// counts from the tile's low `t` side, reflected tiles included.
    #[inline]
    fn band(&self, mt: i64, i: usize) -> (f64, f64, usize) {
        let y = &self.st.across;
        let ny = y.cells();
        let m = mt as f64;
        if self.reflected(1, mt) {
            let r = ny - 1 - i;
            (m + 1.0 - y.edges[r + 1], m + 1.0 - y.edges[r], r)
        } else {
            (m + y.edges[i], m + y.edges[i + 1], i)
        }
    }

    /// The band holding plane coordinate `tau`.
    #[inline]
    fn band_of(&self, tau: f64) -> (i64, usize) {
        let mf = floor(tau);
        let mt = mf as i64;
        let v = tau - mf;
        let y = &self.st.across;
        if self.reflected(1, mt) {
            (mt, y.cells() - 1 - y.cell(1.0 - v))
        } else {
            (mt, y.cell(v))
        }
    }

    /// `∫ F dt` along the edge `p -> q` (plane coordinates).
    fn edge(&self, p: Pt, q: Pt, acc: &mut Outline) -> [f64; CH] {
        self.edge_split(p, q, None, acc).0
    }

    /// Mean of `F` over `[sa, sx]` and over `[sx, sb]` along row `r`: the
    /// two halves of an edge piece cut at `sx`, sharing `G(sx)` where both
    /// are long enough for the `G` difference. `aa`, `ab` as in
    /// [`Eval::mean_f`].
    fn mean_f_split(
        &self,
        r: usize,
        sa: f64,
        aa: &mut Option<Along>,
        sx: f64,
        sb: f64,
        ab: &mut Option<Along>,
    ) -> ([f64; CH], [f64; CH]) {
        let w = self.st.along.min_width;
        if (sx - sa).abs() < w || (sb - sx).abs() < w {
            let mut ax = None;
            let m1 = self.mean_f(r, sa, aa, sx, &mut ax);
            return (m1, self.mean_f(r, sx, &mut ax, sb, ab));
        }
        let (_, ga) = self.plane_at(r, aa.get_or_insert_with(|| self.along(sa)));
        let (_, gx) = self.plane(r, sx);
        let (_, gb) = self.plane_at(r, ab.get_or_insert_with(|| self.along(sb)));
        let (mut m1, mut m2) = ([0.0; CH], [0.0; CH]);
        for c in 0..CH {
            m1[c] = (gx[c] - ga[c]) / (sx - sa);
            m2[c] = (gb[c] - gx[c]) / (sb - sx);
        }
        (m1, m2)
    }

    /// `∫ F dt` along the edge `p -> q` (plane coordinates), as two sums:
    /// over `t < x_t` and over `t > x_t` for the point `x = (x_s, x_t)` of
    /// the edge `split` gives (all in the first sum without one). The piece
    /// holding `x` is cut there, at `x` itself.
    #[inline(always)]
    fn edge_split(
        &self,
        p: Pt,
        q: Pt,
        split: Option<Pt>,
        acc: &mut Outline,
    ) -> ([f64; CH], [f64; CH]) {
        let (mut low, mut high) = ([0.0; CH], [0.0; CH]);
        let dt = q[1] - p[1];
        if dt == 0.0 {
            return (low, high);
        }
        let (lo, hi, sign) = if dt > 0.0 {
            (p[1], q[1], 1.0)
        } else {
            (q[1], p[1], -1.0)
        };
        // s at t by the edge parameter (t - p_t) / dt in [0, 1], not by a
        // slope ds / dt: that overflows to infinity when dt is subnormal
        // (or below |ds| / f64::MAX), and (t - p_t) * slope is then
        // 0 * inf = NaN at the edge's own end
        let ds = q[0] - p[0];
        let at = |t: f64| {
            if t == p[1] {
                p[0]
            } else if t == q[1] {
                q[0]
            } else {
                p[0] + ds * ((t - p[1]) / dt).clamp(0.0, 1.0)
            }
        };
        let ny = self.st.across.cells();
        let (mut mt, mut i) = self.band_of(lo);
        // the previous piece's far end `(t, s)` and its `along`: where the
        // edge leaves a strip it enters the next, at the same `s`
        let mut carry: Option<(f64, f64, Option<Along>)> = None;
        loop {
            let (b0, b1, r) = self.band(mt, i);
            let (ta, tb) = (b0.max(lo), b1.min(hi));
            if tb > ta {
                let (sa, mut aa) = match carry {
                    Some((t, s, a)) if t == ta => (s, a),
                    _ => (at(ta), None),
                };
                let (sb, mut ab) = (at(tb), None);
                match split {
                    Some(x) if ta < x[1] && x[1] < tb => {
                        acc.steps = acc.steps.saturating_add(2);
                        let (m1, m2) = self.mean_f_split(r, sa, &mut aa, x[0], sb, &mut ab);
                        for c in 0..CH {
                            low[c] += sign * (x[1] - ta) * m1[c];
                            high[c] += sign * (tb - x[1]) * m2[c];
                        }
                    }
                    _ => {
                        acc.steps = acc.steps.saturating_add(1);
                        let m = self.mean_f(r, sa, &mut aa, sb, &mut ab);
                        let side = match split {
                            Some(x) if ta >= x[1] => &mut high,
                            _ => &mut low,
                        };
                        for c in 0..CH {
                            side[c] += sign * (tb - ta) * m[c];
                        }
                    }
                }
                carry = Some((tb, sb, ab));
            }
            if b1 >= hi {
                break;
            }
            i += 1;
            if i == ny {
                i = 0;
                mt += 1;
            }
        }
        (low, high)
    }
}

/// The evaluator of level `g`'s `family` strips for a footprint whose
/// local frame sits at `origin`: with the axes `[along, across]` the strips
/// run on, and the sign of the swap (columns reverse the outline's
/// orientation).
fn evaluator<'a, const CH: usize>(
    tables: &'a PrefixTables,
    tree: &'a Tree,
    g: usize,
    family: Family,
    origin: &Origin,
    wrap: [Wrap; 2],
) -> (Eval<'a, CH>, [usize; 2], f64) {
    let lv = &tables.levels[g];
    // strips' own axes: rows run along s, columns along t; swapping the
    // axes reverses the outline's orientation, hence the sign
    let (st, ax, sign) = match family {
        Family::Gz => (&lv.rows, [0, 1], 1.0),
        Family::Gx => (&lv.cols, [1, 0], -1.0),
    };
    let ev = Eval {
        st,
        stored: st.resolved(),
        cells: tables.cells(tree, g),
        mirror: ax.map(|a| wrap[a] == Wrap::Mirror),
        odd: ax.map(|a| origin.tile[a].rem_euclid(2) == 1),
    };
    (ev, ax, sign)
}

impl<const CH: usize> Eval<'_, CH> {
    /// Count the strips (and their pieces in distinct tiles) of a
    /// footprint spanning `[tmin, tmax]` across and `[smin, smax]` along
    /// the strips (own coordinates).
    fn count(&self, tmin: f64, tmax: f64, smin: f64, smax: f64, acc: &mut Outline) {
        let (m0, i0) = self.band_of(tmin);
        let (m1, i1) = self.band_of(tmax);
        let strips = (m1 - m0) * self.st.across.cells() as i64 + i1 as i64 - i0 as i64 + 1;
        let tiles = smax.floor() - smin.floor() + 1.0;
        acc.strips = acc
            .strips
            .saturating_add(strips.clamp(0, u32::MAX as i64) as u32);
        acc.daughters = acc
            .daughters
            .saturating_add((strips as f64 * tiles).min(u64::MAX as f64) as u64);
    }
}

/// Integrate `f_g` over the footprint along its outline with strips of
/// `family`, adding `weight × Σ colour × area` to `acc`. `wrap` is per axis
/// `[s, t]`; only mirror vs anything else matters (clamp and black must
/// have been reduced to a tiled plane by [`crate::lookup::wrap::pieces`], whose
/// pieces lie in one tile). The caller picks `family` with [`family`].
#[allow(clippy::too_many_arguments)]
pub fn integrate(
    tables: &PrefixTables,
    tree: &Tree,
    g: usize,
    family: Family,
    fp: &Footprint,
    wrap: [Wrap; 2],
    weight: f64,
    acc: &mut Outline,
) {
    per_channel_count!(
        tables.channels,
        integrate_n(tables, tree, g, family, fp, wrap, weight, acc)
    )
}

/// [`integrate`] for `CH` channels (the evaluation's loops unrolled).
#[allow(clippy::too_many_arguments)]
fn integrate_n<const CH: usize>(
    tables: &PrefixTables,
    tree: &Tree,
    g: usize,
    family: Family,
    fp: &Footprint,
    wrap: [Wrap; 2],
    weight: f64,
    acc: &mut Outline,
) {
    let (ev, ax, sign) = evaluator::<CH>(tables, tree, g, family, &fp.origin, wrap);
    let frac = ax.map(|a| fp.origin.frac[a]);
    let mut sum = [0.0; CH];
    for poly in fp.polys() {
        let pts = poly.points();
        let (mut tmin, mut tmax) = (f64::INFINITY, f64::NEG_INFINITY);
        let (mut smin, mut smax) = (f64::INFINITY, f64::NEG_INFINITY);
        let own = |p: &Pt| [p[ax[0]] + frac[0], p[ax[1]] + frac[1]];
        for (k, p) in pts.iter().enumerate() {
            let a = own(p);
            let b = own(&pts[(k + 1) % pts.len()]);
            (tmin, tmax) = (tmin.min(a[1]), tmax.max(a[1]));
            (smin, smax) = (smin.min(a[0]), smax.max(a[0]));
            let e = ev.edge(a, b, acc);
            for c in 0..CH {
                sum[c] += e[c];
            }
        }
        ev.count(tmin, tmax, smin, smax, acc);
    }
    for (a, v) in acc.sum.iter_mut().zip(sum) {
        *a += sign * weight * v;
    }
}

/// A directed edge of a weighted outline, in a footprint's local frame
/// (tile units): from `a` to `b`, weighted `w`; with `split`, weighted `w`
/// from `a` up to the point `x` of the segment and `w_after` from `x` on
/// (one edge the projective weighting's line between two bands crosses,
/// integrated in one pass with one evaluation at `x`).
#[derive(Clone, Copy, Debug)]
pub struct WeightedEdge {
    pub a: Pt,
    pub b: Pt,
    pub w: f64,
    pub split: Option<(Pt, f64)>,
}

impl WeightedEdge {
    /// The same edge traversed from `b` to `a`.
    pub fn reversed(self) -> WeightedEdge {
        let (w, split) = match self.split {
            None => (self.w, None),
            Some((x, w_after)) => (w_after, Some((x, self.w))),
        };
        WeightedEdge {
            a: self.b,
            b: self.a,
            w,
            split,
        }
    }
}

/// `Σ_e w_e ∮_e F dt` over weighted, directed edges in the local frame of
/// `origin` (tile units), added to `acc.sum` like [`integrate`]: with the
/// edges of polygons `P_i` each weighted `w_i`, `Σ_i w_i ∫∫_(P_i) f_g`. An
/// edge two polygons share can come once, weighted by the difference of
/// their weights (the projective weighting's bands, in
/// [`crate::lookup::weighting`]). `bbox` bounds the edges: it counts the
/// strips and daughters as [`integrate`] does for one footprint.
#[allow(clippy::too_many_arguments)]
pub fn integrate_edges(
    tables: &PrefixTables,
    tree: &Tree,
    g: usize,
    family: Family,
    origin: &Origin,
    edges: &[WeightedEdge],
    bbox: &crate::polygon::Rect,
    wrap: [Wrap; 2],
    acc: &mut Outline,
) {
    per_channel_count!(
        tables.channels,
        integrate_edges_n(tables, tree, g, family, origin, edges, bbox, wrap, acc)
    )
}

/// [`integrate_edges`] for `CH` channels.
#[allow(clippy::too_many_arguments)]
fn integrate_edges_n<const CH: usize>(
    tables: &PrefixTables,
    tree: &Tree,
    g: usize,
    family: Family,
    origin: &Origin,
    edges: &[WeightedEdge],
    bbox: &crate::polygon::Rect,
    wrap: [Wrap; 2],
    acc: &mut Outline,
) {
    let (ev, ax, sign) = evaluator::<CH>(tables, tree, g, family, origin, wrap);
    let frac = ax.map(|a| origin.frac[a]);
    let own = |p: &Pt| [p[ax[0]] + frac[0], p[ax[1]] + frac[1]];
    let mut sum = [0.0; CH];
    for e in edges {
        let (a, b) = (own(&e.a), own(&e.b));
        match e.split {
            None => {
                let v = ev.edge(a, b, acc);
                for c in 0..CH {
                    sum[c] += e.w * v[c];
                }
            }
            Some((x, w_after)) => {
                let (low, high) = ev.edge_split(a, b, Some(own(&x)), acc);
                // `low` is the side of the edge's lower end across the strips
                let (wl, wh) = if a[1] <= b[1] {
                    (e.w, w_after)
                } else {
                    (w_after, e.w)
                };
                for c in 0..CH {
                    sum[c] += wl * low[c] + wh * high[c];
                }
            }
        }
    }
    let lo = own(&[bbox.x0, bbox.y0]);
    let hi = own(&[bbox.x1, bbox.y1]);
    ev.count(
        lo[1].min(hi[1]),
        lo[1].max(hi[1]),
        lo[0].min(hi[0]),
        lo[0].max(hi[0]),
        acc,
    );
    for (a, v) in acc.sum.iter_mut().zip(sum) {
        *a += sign * v;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::texture::Texture;
    use crate::texture::raster::{Texels, build_tree};
    use crate::texture::tree::Tree;

    fn tree(w: u32, h: u32) -> Tree {
        let mut v = Vec::new();
        for y in 0..h {
            for x in 0..w {
                let a = ((x * 7 + y * 13) % 11) as f32 / 10.0;
                v.extend([a, 1.0 - a, 0.5 * a]);
            }
        }
        build_tree(
            &Texels::from_linear_premultiplied(v, w, h, 3).unwrap(),
            None,
        )
        .unwrap()
    }

    #[test]
    fn fast_floor_is_floor() {
        for x in [
            -70.5, -3.0, -2.999, -1e-300, -0.0, 0.0, 1e-300, 0.5, 1.0, 2.75, 66.0,
        ] {
            assert_eq!(floor(x), x.floor(), "{x}");
        }
    }

    #[test]
    fn mirror_reflected_tile_counts() {
        let t = tree(2, 2);
        let lv = PrefixTables::build(&t, usize::MAX).unwrap();
        for odd in [false, true] {
            let ev = Eval::<3> {
                st: &lv.levels[0].rows,
                stored: lv.levels[0].rows.resolved(),
                cells: lv.cells(&t, 0),
                mirror: [true, true],
                odd: [odd, odd],
            };
            for m in -5i64..6 {
                let (lo, hi) = (m.min(0), m.max(0));
                let n = (lo..hi).filter(|&i| ev.reflected(0, i)).count() as f64;
                let want = if m < 0 { -n } else { n };
                assert_eq!(ev.reflected_before(m), want, "m {m} odd {odd}");
            }
        }
    }

    /// The outline integral equals the descent's (same level-g means, same
    /// exact coverage) for every wrap mode, level, size and position.
    #[test]
    fn outline_matches_descent() {
        use crate::lookup::filter::{FilterOptions, Mode, filter_footprint};
        use crate::yardstick::reference::SplitMix;
        let trees = [tree(16, 16), tree(13, 7)];
        let mut rng = SplitMix(7);
        let wraps = [Wrap::Repeat, Wrap::Mirror, Wrap::Clamp, Wrap::Black];
        let mut outlined = 0;
        let mut families = [0, 0];
        for n in 0..4000 {
            let t = Texture::new(trees[n % 2].clone()).with_prefix_tables(usize::MAX);
            let far = [0.0, 3.0, -7.0, 1e7][n % 4];
            let c = [far + 4.0 * rng.next_f64() - 2.0, 4.0 * rng.next_f64() - 2.0];
            let size = [0.02, 0.3, 1.5][n % 3];
            let q: crate::Quad = std::array::from_fn(|i| {
                let a = i as f64 * std::f64::consts::FRAC_PI_2 + 0.3 * rng.next_f64();
                let r = size * (0.2 + rng.next_f64());
                [
                    c[0] + r * a.cos(),
                    c[1] + r * (1.0 + 3.0 * rng.next_f64()) * a.sin(),
                ]
            });
            let wrap = [wraps[n % 4], wraps[(n / 4) % 4]];
            let delta = [0.5, 0.05, 0.001][n % 3];
            let o = |mode| FilterOptions {
                wrap,
                mode,
                ..FilterOptions::default()
            };
            let a = filter_footprint(&q, &t, delta, &o(Mode::Adaptive)).unwrap();
            let d = filter_footprint(&q, &t, delta, &o(Mode::Descent)).unwrap();
            outlined += usize::from(a.outline_steps > 0);
            families[usize::from(a.family == Some(Family::Gx))] += usize::from(a.outline_steps > 0);
            for c in 0..3 {
                let err = (a.colour[c] - d.colour[c]).abs();
                assert!(
                    err < 1e-6,
                    "{n}: {q:?} {wrap:?} delta {delta}: {a:?} vs {d:?}"
                );
            }
        }
        assert!(outlined > 2000, "outline path taken {outlined} times");
        assert!(
            families[0] > 500 && families[1] > 500,
            "rows, columns: {families:?}"
        );
    }
}
