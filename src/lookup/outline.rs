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
use crate::lookup::shared_sides::{Key, Matched, Piece, SharedSides, Side, Snap, near, on_line};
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

    /// [`Eval::along`] of `sigma`, from `slot` when filled, else computed
    /// into it (spelled out: `Option::get_or_insert_with` was left out of
    /// line, a call a step).
    #[inline(always)]
    fn along_cached(&self, sigma: f64, slot: &mut Option<Along>) -> Along {
        match *slot {
            Some(a) => a,
            None => {
                let a = self.along(sigma);
                *slot = Some(a);
                a
            }
        }
    }

    /// `[F, G]` at plane coordinate `sigma` (tile units from the origin
    /// tile's left edge), row `r`.
    #[inline(always)]
    fn plane(&self, r: usize, sigma: f64) -> ([f64; CH], [f64; CH]) {
        self.plane_at(r, &self.along(sigma))
    }

    /// Left edge (plane coordinate) of the cell holding `sigma`.
    #[inline(always)]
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
            let (_, ga) = self.plane_at(r, &self.along_cached(sa, aa));
            let (_, gb) = self.plane_at(r, &self.along_cached(sb, ab));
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
    #[inline(always)]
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
        let (_, ga) = self.plane_at(r, &self.along_cached(sa, aa));
        let (_, gx) = self.plane(r, sx);
        let (_, gb) = self.plane_at(r, &self.along_cached(sb, ab));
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
        // (kept in three locals, not one `Option` of a tuple: the step's
        // hottest loads then read whole values the last step stored)
        let (mut carry_t, mut carry_s, mut carry_a) = (f64::NAN, 0.0, None);
        loop {
            let (b0, b1, r) = self.band(mt, i);
            let (ta, tb) = (b0.max(lo), b1.min(hi));
            if tb > ta {
                let (sa, mut aa) = if carry_t == ta {
                    (carry_s, carry_a)
                } else {
                    (at(ta), None)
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
                (carry_t, carry_s, carry_a) = (tb, sb, ab);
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

    /// [`Eval::edge_split`] of `a -> b` (split at `x`) from a neighbour's
    /// recorded piece `p` of the same line, either direction: `p`'s values,
    /// plus the gaps from `a` to its start and from its end to `b`, plus
    /// the part between the two split points moved across the split (see
    /// [`crate::lookup::shared_sides`]). Every added piece runs along the
    /// line, so the sum is the edge's own integral (Green's theorem on a
    /// path that only doubles back along itself). `None` where `p` is not
    /// on this edge's line (`on_line`), the splits do not both lie inside
    /// both pieces, or the additions would cost about what the edge does.
    fn edge_from(
        &self,
        p: &Piece,
        (a, b, x): (Pt, Pt, Option<Pt>),
        on_line: fn(Pt, Pt, Pt) -> bool,
        acc: &mut Outline,
    ) -> Option<([f64; CH], [f64; CH])> {
        let dt = b[1] - a[1];
        if dt == 0.0 || !(on_line(a, b, p.a) && on_line(a, b, p.b)) {
            return None;
        }
        // `p` in this edge's direction: from `start` to `end`, sign `dir`
        let dir = p.direction(a, b);
        let (start, end) = if dir > 0.0 { (p.a, p.b) } else { (p.b, p.a) };
        // both splits strictly inside both pieces (in `t`), or neither
        let inside = |v: f64| {
            let (lo, hi) = (a[1].min(b[1]), a[1].max(b[1]));
            let (plo, phi) = (start[1].min(end[1]), start[1].max(end[1]));
            v > lo.max(plo) && v < hi.min(phi)
        };
        let shift = match (x, p.split) {
            (None, None) => None,
            (Some(x), Some(px)) if inside(x[1]) && inside(px[1]) => Some((x, px)),
            _ => return None,
        };
        // the additions' share of the edge across the strips, and so of its
        // steps: worth it only well below the recorded piece's cost
        let extra = (a[1] - start[1]).abs()
            + (end[1] - b[1]).abs()
            + shift.map_or(0.0, |(x, px)| (x[1] - px[1]).abs());
        let share = extra / dt.abs();
        // (false for a NaN share: a degenerate piece is integrated afresh)
        let worth = share * f64::from(p.steps) + 4.0 < f64::from(p.steps);
        if !worth {
            return None;
        }
        let (mut low, mut high) = p.values::<CH>(dir);
        // `low` is the part below the split in `t`: the gap at the lower
        // end goes there, the other above it (all in `low` without a split)
        let up = dt > 0.0;
        let g0 = self.edge(a, start, acc);
        let g1 = self.edge(end, b, acc);
        for c in 0..CH {
            match (shift.is_some(), up) {
                (false, _) => low[c] += g0[c] + g1[c],
                (true, true) => {
                    low[c] += g0[c];
                    high[c] += g1[c];
                }
                (true, false) => {
                    high[c] += g0[c];
                    low[c] += g1[c];
                }
            }
        }
        if let Some((x, px)) = shift
            && x[1] != px[1]
        {
            // the part between the split points, in this edge's direction,
            // lies below this split and was above the recorded one (or the
            // reverse)
            let (lo, hi) = if px[1] < x[1] { (px, x) } else { (x, px) };
            let j = if up {
                self.edge(lo, hi, acc)
            } else {
                self.edge(hi, lo, acc)
            };
            let s = if px[1] < x[1] { 1.0 } else { -1.0 };
            for c in 0..CH {
                low[c] += s * j[c];
                high[c] -= s * j[c];
            }
        }
        Some((low, high))
    }

    /// `∫ F dt` along `a -> b` (no split) from a neighbour's recorded
    /// pieces of its side `b c` (none split), which run end to end along
    /// the same line but are cut elsewhere (the pixels' band lines cross
    /// the side at different heights): the recorded pieces between the end
    /// points nearest `a` and `b`, each in this edge's direction, plus the
    /// pieces from `a` to the first and from the last to `b`. `None` where
    /// a used piece is off this edge's line (`on_line`), the pieces do not
    /// cover the span between them, or the additions would cost about what
    /// the edge does.
    fn edge_from_chain(
        &self,
        pieces: &[Piece],
        (a, b): (Pt, Pt),
        on_line: fn(Pt, Pt, Pt) -> bool,
        acc: &mut Outline,
    ) -> Option<[f64; CH]> {
        let dt = b[1] - a[1];
        if dt == 0.0 {
            return None;
        }
        // the recorded end points nearest `a` and `b` (in `t`)
        let nearest = |q: Pt| {
            pieces
                .iter()
                .filter(|p| p.split.is_none())
                .flat_map(|p| [p.a, p.b])
                .min_by(|u, v| (u[1] - q[1]).abs().total_cmp(&(v[1] - q[1]).abs()))
        };
        let (e0, e1) = (nearest(a)?, nearest(b)?);
        let (lo, hi) = (e0[1].min(e1[1]), e0[1].max(e1[1]));
        if !(on_line(a, b, e0) && on_line(a, b, e1)) || hi == lo {
            return None;
        }
        let mut sum = [0.0; CH];
        let (mut covered, mut steps) = (0.0, 0u32);
        for p in pieces.iter().filter(|p| p.split.is_none()) {
            let (plo, phi) = (p.a[1].min(p.b[1]), p.a[1].max(p.b[1]));
            if plo < lo || phi > hi {
                continue;
            }
            if !(on_line(a, b, p.a) && on_line(a, b, p.b)) {
                return None;
            }
            let (low, _) = p.values::<CH>(p.direction(a, b));
            for (v, l) in sum.iter_mut().zip(low) {
                *v += l;
            }
            covered += phi - plo;
            steps = steps.saturating_add(p.steps);
        }
        // the pieces must cover `[lo, hi]` end to end (rounding aside)
        if (covered - (hi - lo)).abs() > 1e-9 * (hi - lo) {
            return None;
        }
        // `e0 -> e1` in this edge's direction: the sum is oriented by `dt`,
        // so it runs from the lower end when `dt > 0`
        let (start, end) = if (e1[1] - e0[1]) * dt > 0.0 {
            (e0, e1)
        } else {
            (e1, e0)
        };
        let extra = (a[1] - start[1]).abs() + (end[1] - b[1]).abs();
        let worth = extra / dt.abs() * f64::from(steps) + 4.0 < f64::from(steps);
        if !worth {
            return None;
        }
        let g0 = self.edge(a, start, acc);
        let g1 = self.edge(end, b, acc);
        for c in 0..CH {
            sum[c] += g0[c] + g1[c];
        }
        Some(sum)
    }
}

/// One lookup's use of [`SharedSides`]: the last lookup's side `b c` in
/// the same frame, and this one's, recorded as its edges are integrated.
struct Sharing<'s> {
    shared: Option<&'s mut SharedSides>,
    key: Key,
    /// Index of the last lookup's record with `key`.
    prev: Option<usize>,
    /// This lookup's pieces of side `b c` (a recycled buffer).
    pending: Vec<Piece>,
    taken: u64,
    /// This lookup's points of side `d a` moved onto the recorded ones
    /// they are to rounding ([`Sharing::plan`]): `(own, recorded)`.
    snaps: Vec<Snap>,
    /// Pieces of side `d a` (own end points) that are a recorded piece
    /// once snapped: its index and direction.
    matched: Vec<Matched>,
}

/// Snapped points and matched pieces a lookup keeps: a side's pieces, one
/// per band, with their ends and splits.
const MAX_MATCHED: usize = crate::lookup::weighting::MAX_CELLS as usize;
const MAX_SNAPS: usize = 3 * MAX_MATCHED;

/// Bit-exact point equality (`-0.0` and `0.0` apart, as their uses are).
#[inline]
fn same_bits(p: Pt, q: Pt) -> bool {
    p[0].to_bits() == q[0].to_bits() && p[1].to_bits() == q[1].to_bits()
}

impl<'s> Sharing<'s> {
    fn start(
        shared: Option<&'s mut SharedSides>,
        tables: &PrefixTables,
        g: usize,
        family: Family,
        origin: &Origin,
        wrap: [Wrap; 2],
    ) -> Sharing<'s> {
        let key = Key {
            tables: tables.uid,
            level: g,
            family,
            tile: origin.tile,
            mirror: wrap.map(|w| w == Wrap::Mirror),
        };
        let mut shared = shared;
        let (pending, snaps, matched) = shared
            .as_deref_mut()
            .map(SharedSides::take_buffers)
            .unwrap_or_default();
        let prev = shared.as_deref().and_then(|s| s.find(&key));
        Sharing {
            shared,
            key,
            prev,
            pending,
            taken: 0,
            snaps,
            matched,
        }
    }

    /// Match this lookup's pieces of side `d a` (strip frame) to the last
    /// lookup's recorded pieces of its side `b c`: where a piece's ends and
    /// split are the recorded ones to rounding ([`near`]), those points are
    /// snapped to the recorded ones (in every edge through them, so every
    /// outline stays closed) and the piece is the recorded one, reversed,
    /// with nothing to add. That moves this quad's corners by rounding, as
    /// its own frame's arithmetic does. A point two recorded pieces would
    /// move differently is left alone, with its pieces.
    fn plan(&mut self, left: impl Iterator<Item = (Pt, Pt, Option<Pt>)>) {
        let Some(r) = self
            .shared
            .as_deref()
            .zip(self.prev)
            .and_then(|(s, i)| s.record(i))
        else {
            return;
        };
        for (a, b, x) in left {
            let found = r.pieces.iter().enumerate().find_map(|(k, p)| {
                let ends = if near(a, p.a) && near(b, p.b) {
                    (p.a, p.b, 1.0)
                } else if near(a, p.b) && near(b, p.a) {
                    (p.b, p.a, -1.0)
                } else {
                    return None;
                };
                match (x, p.split) {
                    (None, None) => Some((k, ends, None)),
                    (Some(x), Some(px)) if near(x, px) => Some((k, ends, Some((x, px)))),
                    _ => None,
                }
            });
            let Some((k, (ra, rb, dir), split)) = found else {
                continue;
            };
            let moves = [Some((a, ra)), Some((b, rb)), split];
            // a point already moved elsewhere: keep this piece as it is
            let clash = moves.iter().flatten().any(|&(from, to)| {
                self.snaps
                    .iter()
                    .any(|&(f, t)| same_bits(f, from) && !same_bits(t, to))
            });
            if clash || self.matched.len() >= MAX_MATCHED || self.snaps.len() + 3 > MAX_SNAPS {
                continue;
            }
            for (from, to) in moves.into_iter().flatten() {
                if !self.snaps.iter().any(|&(f, _)| same_bits(f, from)) {
                    self.snaps.push((from, to));
                }
            }
            self.matched.push((a, b, k, dir));
        }
    }

    /// `p`, snapped where [`Sharing::plan`] moved it.
    #[inline]
    fn snap(&self, p: Pt) -> Pt {
        self.snaps
            .iter()
            .find(|&&(f, _)| same_bits(f, p))
            .map_or(p, |&(_, t)| t)
    }

    /// [`Eval::edge_split`] of the edge (strip frame), taken from the last
    /// lookup's record where `side` is a piece of `d a` it holds, and
    /// recorded where `side` is a piece of `b c`.
    #[inline(always)]
    fn edge<const CH: usize>(
        &mut self,
        ev: &Eval<'_, CH>,
        side: Side,
        (a, b, x): (Pt, Pt, Option<Pt>),
        acc: &mut Outline,
    ) -> ([f64; CH], [f64; CH]) {
        let Some(shared) = self.shared.as_deref() else {
            return ev.edge_split(a, b, x, acc);
        };
        let record = self.prev.and_then(|r| shared.record(r));
        if let (Side::Left(_), Some(r)) = (side, record)
            && let Some(&(_, _, k, dir)) = self
                .matched
                .iter()
                .find(|m| same_bits(m.0, a) && same_bits(m.1, b))
            && let Some(p) = r.pieces.get(k)
        {
            self.taken += 1;
            return p.values::<CH>(dir);
        }
        let (a, b, x) = if self.snaps.is_empty() {
            (a, b, x)
        } else {
            (self.snap(a), self.snap(b), x.map(|x| self.snap(x)))
        };
        let from_prev = match (side, record) {
            // a split piece: the recorded piece of the same band
            (Side::Left(i), Some(r)) if x.is_some() => r
                .pieces
                .iter()
                .find(|p| p.band == i)
                .and_then(|p| ev.edge_from(p, (a, b, x), on_line, acc)),
            // unsplit pieces: whichever recorded pieces span it
            (Side::Left(_), Some(r)) => ev
                .edge_from_chain(&r.pieces, (a, b), on_line, acc)
                .map(|v| (v, [0.0; CH])),
            _ => None,
        };
        let steps = acc.steps;
        let (low, high) = match from_prev {
            Some(v) => {
                self.taken += 1;
                v
            }
            None => ev.edge_split(a, b, x, acc),
        };
        if let Side::Right(band) = side {
            let pad = |v: [f64; CH]| std::array::from_fn(|c| if c < CH { v[c] } else { 0.0 });
            self.pending.push(Piece {
                band,
                a,
                b,
                split: x,
                low: pad(low),
                high: pad(high),
                steps: acc.steps - steps,
            });
        }
        (low, high)
    }

    /// Keep this lookup's side `b c` for the next.
    fn finish(self) {
        if let Some(s) = self.shared {
            s.reused += self.taken;
            s.store(self.key, self.pending);
            s.give_back(self.snaps, self.matched);
        }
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
///
/// With `shared`, the quad's side `d a` is taken from the last lookup and
/// its side `b c` recorded, as in [`integrate_edges`].
#[allow(clippy::too_many_arguments)]
pub fn integrate(
    tables: &PrefixTables,
    tree: &Tree,
    g: usize,
    family: Family,
    fp: &Footprint,
    wrap: [Wrap; 2],
    weight: f64,
    shared: Option<&mut SharedSides>,
    acc: &mut Outline,
) {
    per_channel_count!(
        tables.channels,
        integrate_n(tables, tree, g, family, fp, wrap, weight, shared, acc)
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
    shared: Option<&mut SharedSides>,
    acc: &mut Outline,
) {
    let (ev, ax, sign) = evaluator::<CH>(tables, tree, g, family, &fp.origin, wrap);
    let frac = ax.map(|a| fp.origin.frac[a]);
    // the quad's sides, where it is one polygon of its own corners
    let corners = fp
        .corners
        .filter(|_| shared.is_some() && fp.polys().len() == 1);
    let side = |p: &Pt, q: &Pt| match corners {
        Some(c) if (*p, *q) == (c[1], c[2]) || (*p, *q) == (c[2], c[1]) => Side::Right(0),
        Some(c) if (*p, *q) == (c[3], c[0]) || (*p, *q) == (c[0], c[3]) => Side::Left(0),
        _ => Side::Inner,
    };
    let own = |p: &Pt| [p[ax[0]] + frac[0], p[ax[1]] + frac[1]];
    let mut sharing = Sharing::start(shared, tables, g, family, &fp.origin, wrap);
    if let (Some(_), [poly]) = (corners, fp.polys()) {
        let pts = poly.points();
        sharing.plan((0..pts.len()).filter_map(|k| {
            let (p, q) = (&pts[k], &pts[(k + 1) % pts.len()]);
            matches!(side(p, q), Side::Left(_)).then(|| (own(p), own(q), None))
        }));
    }
    let mut sum = [0.0; CH];
    for poly in fp.polys() {
        let pts = poly.points();
        let (mut tmin, mut tmax) = (f64::INFINITY, f64::NEG_INFINITY);
        let (mut smin, mut smax) = (f64::INFINITY, f64::NEG_INFINITY);
        for (k, p) in pts.iter().enumerate() {
            let q = &pts[(k + 1) % pts.len()];
            let (a, b) = (own(p), own(q));
            (tmin, tmax) = (tmin.min(a[1]), tmax.max(a[1]));
            (smin, smax) = (smin.min(a[0]), smax.max(a[0]));
            let (e, _) = sharing.edge(&ev, side(p, q), (a, b, None), acc);
            for c in 0..CH {
                sum[c] += e[c];
            }
        }
        ev.count(tmin, tmax, smin, smax, acc);
    }
    sharing.finish();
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
    /// Which pixel side the edge lies on, for [`SharedSides`].
    pub side: Side,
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
            side: self.side,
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
///
/// With `shared`, edges on the pixel's side `d a` ([`Side::Left`]) take
/// the last lookup's side `b c` where it is the same side, and this
/// lookup's side `b c` ([`Side::Right`]) is recorded for the next
/// ([`crate::lookup::shared_sides`]).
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
    shared: Option<&mut SharedSides>,
    acc: &mut Outline,
) {
    per_channel_count!(
        tables.channels,
        integrate_edges_n(
            tables, tree, g, family, origin, edges, bbox, wrap, shared, acc
        )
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
    shared: Option<&mut SharedSides>,
    acc: &mut Outline,
) {
    let (ev, ax, sign) = evaluator::<CH>(tables, tree, g, family, origin, wrap);
    let frac = ax.map(|a| origin.frac[a]);
    let own = |p: &Pt| [p[ax[0]] + frac[0], p[ax[1]] + frac[1]];
    let mut sharing = Sharing::start(shared, tables, g, family, origin, wrap);
    sharing.plan(
        edges
            .iter()
            .filter(|e| matches!(e.side, Side::Left(_)))
            .map(|e| (own(&e.a), own(&e.b), e.split.map(|(x, _)| own(&x)))),
    );
    let mut sum = [0.0; CH];
    for e in edges {
        let (a, b) = (own(&e.a), own(&e.b));
        let x = e.split.map(|(x, _)| own(&x));
        let (low, high) = sharing.edge(&ev, e.side, (a, b, x), acc);
        match e.split {
            None => {
                for c in 0..CH {
                    sum[c] += e.w * low[c];
                }
            }
            Some((_, w_after)) => {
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
    sharing.finish();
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

    /// A recorded side taken from a neighbour equals the side integrated
    /// afresh, both directions, with and without a split, when the
    /// recorded points are off this edge's own (moved along it, split
    /// moved too): the gaps and the split's shift are integrated, not
    /// dropped. (The lookups' own gaps are rounding-sized; these are
    /// 10^-4 of the edge, so a dropped correction shows; the splits may be
    /// far apart, here a tenth of the edge.)
    #[test]
    fn recorded_side_equals_the_side_integrated() {
        let t = tree(16, 16);
        let tables = PrefixTables::build(&t, usize::MAX).unwrap();
        // the test's points are exactly on the edge's line but for rounding
        let loose: fn(Pt, Pt, Pt) -> bool = |a, b, p| {
            let cross = (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]);
            cross.abs() <= 1e-12
        };
        let mut checked = 0;
        for g in [2usize, 4] {
            for family in [Family::Gz, Family::Gx] {
                for wrap in [Wrap::Repeat, Wrap::Mirror] {
                    let origin = Origin {
                        tile: [3, -2],
                        frac: [0.0; 2],
                    };
                    let (ev, _, _) = evaluator::<3>(&tables, &t, g, family, &origin, [wrap; 2]);
                    let (a, b) = ([0.13, 0.07], [0.41, 1.93]);
                    let at = |u: f64| [a[0] + u * (b[0] - a[0]), a[1] + u * (b[1] - a[1])];
                    for split in [None, Some(0.37)] {
                        let x = split.map(at);
                        let mut acc = Outline::default();
                        let want = ev.edge_split(a, b, x, &mut acc);
                        // the neighbour's points: 10^-4 of the edge off
                        let (pa, pb) = (at(-1e-4), at(1.0 + 2e-4));
                        let px = split.map(|u| at(u + 0.1));
                        let mut rec = Outline::default();
                        for (dir, (ra, rb)) in [(1.0, (pa, pb)), (-1.0, (pb, pa))] {
                            let (low, high) = ev.edge_split(ra, rb, px, &mut rec);
                            let pad = |v: [f64; 3]| [v[0], v[1], v[2], 0.0];
                            let p = Piece {
                                band: 0,
                                a: ra,
                                b: rb,
                                split: px,
                                low: pad(low),
                                high: pad(high),
                                steps: 100,
                            };
                            let mut acc = Outline::default();
                            let (low, high) = ev.edge_from(&p, (a, b, x), loose, &mut acc).unwrap();
                            for c in 0..3 {
                                for (got, w) in [(low[c], want.0[c]), (high[c], want.1[c])] {
                                    assert!(
                                        (got - w).abs() < 1e-12,
                                        "g {g} {family:?} {wrap:?} split {split:?} dir {dir}: {got} vs {w}"
                                    );
                                }
                            }
                            checked += 1;
                        }
                        // reversed edge: the same piece, read backwards
                        let mut acc = Outline::default();
                        let back = ev.edge_split(b, a, x, &mut acc);
                        let (low, high) = ev.edge_split(pa, pb, px, &mut rec);
                        let pad = |v: [f64; 3]| [v[0], v[1], v[2], 0.0];
                        let p = Piece {
                            band: 0,
                            a: pa,
                            b: pb,
                            split: px,
                            low: pad(low),
                            high: pad(high),
                            steps: 100,
                        };
                        let (l2, h2) = ev.edge_from(&p, (b, a, x), loose, &mut acc).unwrap();
                        for c in 0..3 {
                            assert!(
                                (l2[c] - back.0[c]).abs() < 1e-12
                                    && (h2[c] - back.1[c]).abs() < 1e-12
                            );
                        }
                        // a piece of another side, or split where this edge is not
                        assert!(
                            ev.edge_from(&p, (a, [0.9, 1.5], x), loose, &mut acc)
                                .is_none()
                        );
                        let other = if x.is_some() { None } else { Some(at(0.5)) };
                        assert!(ev.edge_from(&p, (a, b, other), loose, &mut acc).is_none());
                    }
                }
            }
        }
        assert_eq!(checked, 2 * 2 * 2 * 2 * 2);
    }

    /// A side cut into pieces elsewhere than this edge's ends (a rolled
    /// camera's bands) is rebuilt from the recorded pieces between its
    /// nearest recorded points plus the two pieces out to its own ends,
    /// either direction.
    #[test]
    fn chained_pieces_equal_the_edge_integrated() {
        let t = tree(16, 16);
        let tables = PrefixTables::build(&t, usize::MAX).unwrap();
        let exact: fn(Pt, Pt, Pt) -> bool = |a, b, p| {
            let cross = (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]);
            cross.abs() <= 1e-12
        };
        let origin = Origin {
            tile: [0, 0],
            frac: [0.0; 2],
        };
        let mut checked = 0;
        for family in [Family::Gz, Family::Gx] {
            let (ev, _, _) = evaluator::<3>(&tables, &t, 4, family, &origin, [Wrap::Repeat; 2]);
            let (a, b) = ([0.11, 0.05], [0.47, 1.95]);
            let at = |u: f64| [a[0] + u * (b[0] - a[0]), a[1] + u * (b[1] - a[1])];
            // the neighbour's pieces, cut at its own band lines
            let cuts = [-0.05, 0.21, 0.38, 0.62, 0.81, 1.04];
            for reversed in [false, true] {
                let mut rec = Outline::default();
                let pieces: Vec<Piece> = cuts
                    .windows(2)
                    .enumerate()
                    .map(|(i, w)| {
                        let (pa, pb) = if reversed {
                            (at(w[1]), at(w[0]))
                        } else {
                            (at(w[0]), at(w[1]))
                        };
                        let steps = rec.steps;
                        let v = ev.edge(pa, pb, &mut rec);
                        Piece {
                            band: i as u8,
                            a: pa,
                            b: pb,
                            split: None,
                            low: [v[0], v[1], v[2], 0.0],
                            high: [0.0; 4],
                            steps: rec.steps - steps + 20,
                        }
                    })
                    .collect();
                // this lookup's pieces, cut elsewhere, both directions
                for (u0, u1) in [(0.0, 0.3), (0.3, 0.7), (0.7, 1.0), (1.0, 0.0), (0.66, 0.12)] {
                    let (p, q) = (at(u0), at(u1));
                    let mut acc = Outline::default();
                    let want = ev.edge(p, q, &mut acc);
                    let got = ev
                        .edge_from_chain(&pieces, (p, q), exact, &mut acc)
                        .unwrap();
                    for c in 0..3 {
                        assert!(
                            (got[c] - want[c]).abs() < 1e-12,
                            "{family:?} reversed {reversed} {u0}..{u1}: {got:?} vs {want:?}"
                        );
                    }
                    checked += 1;
                }
                // off the line: nothing to take
                let mut acc = Outline::default();
                assert!(
                    ev.edge_from_chain(&pieces, (a, [0.9, 1.2]), exact, &mut acc)
                        .is_none()
                );
            }
        }
        assert_eq!(checked, 20);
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
