//! Row prefix tables: the level-`g` squares' integral over a footprint,
//! computed along its outline.
//!
//! # What is computed
//! The adaptive descent ([`crate::adaptive`]) returns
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
//! (so the area ratio is exactly 1). Along row `r`, let
//!
//! ```text
//! F_r(s) = ∫_0^s f_g(u, r) du          (the row prefix integral)
//! G_r(s) = ∫_0^s F_r(u) du              (its prefix integral)
//! ```
//!
//! By Green's theorem, for a counter-clockwise polygon `P`,
//! `∫∫_P f_g = ∮_∂P F_r(s) dt`. On an edge piece inside one row, from
//! `(s_a, t_a)` to `(s_b, t_b)`, `s` is linear in `t`, so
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
//! Tables hold `F` and `G` at each level-`g` column edge, per row and
//! channel, in **tile units** (`s` from 0 to 1 across the unit texture, the
//! colour in linear premultiplied values): `F` at the right edge is the row's
//! integral `T` over one tile, `G` at most `T / 2`. Beyond the unit tile the
//! functions continue over the tiled plane (repeat, or mirror with reflected
//! odd tiles), relative to the footprint's own origin tile, so values stay
//! small however far the footprint lies from the origin.
//!
//! # Precision
//! In f64: the `G` difference divided by `s_b - s_a` is used only when the
//! piece spans at least one column (so the division amplifies rounding by at
//! most `1 / column width` relative to `G`'s own magnitude); shorter pieces
//! cross at most one column edge and are integrated cell by cell with the
//! exact midpoint rule (`F` is linear inside a cell). The caller keeps
//! footprints narrower than [`MIN_EXTENT`] and wider than [`MAX_TILES`]
//! on the descent.
//!
//! # Memory
//! 32 bytes per cell and channel and level (`F` and `G` in f64, for rows
//! and for columns), about 4/3 of the finest level's share over all levels:
//! 45 MB for a 1024² grey texture, 134 MB for RGB. [`PrefixTables::build`]
//! includes levels from 0 down while they fit a byte limit
//! ([`DEFAULT_PREFIX_BYTES`] by default) and are not mostly covered by
//! uniform squares ([`MAX_UNIFORM_SHARE`]); lookups at finer levels use the
//! descent.

use crate::fragment::Family;
use crate::polygon::Pt;
use crate::quad::Footprint;
use crate::tree::{Tree, split_point};
use crate::wrap::Wrap;

/// Default limit on the bytes of prefix tables built with a tree.
pub const DEFAULT_PREFIX_BYTES: usize = 256 << 20;

/// Footprints narrower than this (tile units, on either axis) are left to
/// the descent: their outline integral would cancel most of its digits.
pub const MIN_EXTENT: f64 = 1e-6;

/// Footprints wider than this many tiles are left to the descent, which
/// takes whole tiles (and `2^m x 2^m` blocks of them) at once.
pub const MAX_TILES: f64 = 64.0;

/// Cell edges of one axis at one level, in tile units, ascending from 0 to 1.
#[derive(Clone, Debug)]
struct Axis {
    edges: Vec<f64>,
    /// Edges are `j / n` (a power-of-two grid): the cell is found by one
    /// multiplication.
    uniform: bool,
    /// Narrowest cell.
    min_width: f64,
}

impl Axis {
    fn new(ranges: &[(u32, u32)], inv: f64) -> Axis {
        let mut edges: Vec<f64> = ranges.iter().map(|r| f64::from(r.0) * inv).collect();
        edges.push(1.0);
        let n = ranges.len();
        let uniform = edges
            .iter()
            .enumerate()
            .all(|(j, e)| *e == j as f64 / n as f64);
        let min_width = edges
            .windows(2)
            .map(|w| w[1] - w[0])
            .fold(f64::INFINITY, f64::min);
        Axis {
            edges,
            uniform,
            min_width,
        }
    }

    #[inline]
    fn cells(&self) -> usize {
        self.edges.len() - 1
    }

    /// The cell `j` with `edges[j] <= u < edges[j + 1]`, for `u` in `[0, 1]`
    /// (1 and anything beyond fall in the last cell, below 0 in the first).
    #[inline]
    fn cell(&self, u: f64) -> usize {
        let n = self.cells();
        if self.uniform {
            let mut j = ((u * n as f64) as usize).min(n - 1);
            // guard the product's rounding at an edge
            if j > 0 && self.edges[j] > u {
                j -= 1;
            } else if j + 1 < n && self.edges[j + 1] <= u {
                j += 1;
            }
            j
        } else {
            self.edges
                .partition_point(|e| *e <= u)
                .saturating_sub(1)
                .min(n - 1)
        }
    }
}

/// Side of the square blocks (strips x edges) the tables are stored in.
const BLOCK: usize = 8;

/// Prefix integrals along one family of strips at one level: `along` is
/// the axis a strip runs along, `across` the one it is stacked on.
///
/// Layout: an outline steps from strip to strip, moving a little along
/// each, so entries are stored in `BLOCK x BLOCK` blocks of (strip, edge):
/// consecutive steps stay in one block (one page, neighbouring cache lines)
/// instead of jumping a whole strip's length in memory each time, which
/// made every step a cache and TLB miss on a 1024² texture.
#[derive(Clone, Debug)]
struct Strips {
    along: Axis,
    across: Axis,
    /// Blocks per strip group (`ceil((n_along + 1) / BLOCK)`).
    blocks: usize,
    /// `[F, G]` at edge `j` of the `along` axis in strip `r`, channel `c`,
    /// at [`Strips::index`].
    fg: Vec<[f64; 2]>,
    /// `[F, G]` at the strip's far end (one tile along), at `r * ch + c`.
    total: Vec<[f64; 2]>,
    ch: usize,
}

impl Strips {
    /// Prefix integrals of `means` (row-major, `nx x ny x ch`), along `s`
    /// (`rows`) or along `t`.
    fn new(x: &Axis, y: &Axis, means: &[f32], ch: usize, rows: bool) -> Strips {
        let nx = x.cells();
        let (along, across) = if rows { (x, y) } else { (y, x) };
        let (na, nc) = (along.cells(), across.cells());
        let blocks = (na + 1).div_ceil(BLOCK);
        let mut st = Strips {
            along: along.clone(),
            across: across.clone(),
            blocks,
            fg: vec![[0.0; 2]; nc.div_ceil(BLOCK) * blocks * BLOCK * BLOCK * ch],
            total: vec![[0.0; 2]; nc * ch],
            ch,
        };
        for r in 0..nc {
            for c in 0..ch {
                let (mut f, mut gg) = (0.0f64, 0.0f64);
                for j in 0..=na {
                    let i = st.index(r, j) + c;
                    st.fg[i] = [f, gg];
                    if j < na {
                        let w = along.edges[j + 1] - along.edges[j];
                        let cell = if rows { r * nx + j } else { j * nx + r };
                        let v = f64::from(means[cell * ch + c]);
                        gg += f * w + 0.5 * v * w * w;
                        f += v * w;
                    }
                }
                st.total[r * ch + c] = [f, gg];
            }
        }
        st
    }

    /// Index of channel 0 of edge `j` in strip `r`.
    #[inline]
    fn index(&self, r: usize, j: usize) -> usize {
        let block = (r / BLOCK) * self.blocks + j / BLOCK;
        (block * BLOCK * BLOCK + (r % BLOCK) * BLOCK + j % BLOCK) * self.ch
    }

    fn bytes(&self) -> usize {
        (self.fg.len() + self.total.len()) * 16
            + (self.along.edges.len() + self.across.edges.len()) * 8
    }
}

/// The tables of one level: rows (strips between lines of constant `t`,
/// the paper's GZ) and columns (constant `s`, GX).
#[derive(Clone, Debug)]
struct Level {
    rows: Strips,
    cols: Strips,
    /// Share of this level's cells that lie in uniform leaves of a coarser
    /// level (where the descent takes whole squares and the outline saves
    /// nothing).
    uniform: f64,
}

/// Prefix tables for levels `0..=finest` of one tree. Immutable, shared.
#[derive(Clone, Debug)]
pub struct PrefixTables {
    channels: usize,
    levels: Vec<Level>,
}

/// The next level's cell ranges on one axis: every range split at
/// [`split_point`], empty halves dropped.
fn split_ranges(prev: &[(u32, u32)]) -> Vec<(u32, u32)> {
    prev.iter()
        .flat_map(|&(lo, hi)| {
            let m = split_point(lo, hi);
            [(lo, m), (m, hi)]
        })
        .filter(|(lo, hi)| hi > lo)
        .collect()
}

/// Index of each grid cell's range in a level's range list.
fn range_index(ranges: &[(u32, u32)], n: u32) -> Vec<u32> {
    let mut idx = vec![0u32; n as usize];
    for (i, &(lo, hi)) in ranges.iter().enumerate() {
        for v in &mut idx[lo as usize..hi as usize] {
            *v = i as u32;
        }
    }
    idx
}

/// Bytes of a level with `nx x ny` cells and `ch` channels (both families).
fn level_bytes(nx: usize, ny: usize, ch: usize) -> usize {
    (nx + 1)
        .saturating_mul(ny + 1)
        .saturating_mul(ch)
        .saturating_mul(32)
        .saturating_add((nx + ny + 2) * 16)
}

/// Levels whose uniform share (see [`uniform_shares`]) reaches this get no
/// tables: the descent takes their uniform squares whole and is the faster
/// path there, so the tables would be memory spent for nothing (a checker's
/// tree would carry 45 MB of them).
pub const MAX_UNIFORM_SHARE: f64 = 0.5;

/// Per level `0..=depth`, the share of the texture's area lying in leaves
/// of a coarser level (uniform squares, exact over all their finer squares).
/// Non-decreasing with the level.
pub fn uniform_shares(tree: &Tree) -> Vec<f64> {
    let depth = usize::from(tree.depth());
    let mut area = vec![0u64; depth + 2];
    let mut stack = vec![tree.root()];
    while let Some(n) = stack.pop() {
        match tree.children(&n) {
            Some(c) => stack.extend(c.into_iter().filter(|c| !c.rect.is_empty())),
            // counts for every level finer than the leaf's
            None => area[usize::from(n.level) + 1] += n.rect.cells(),
        }
    }
    let total = (u64::from(tree.width()) * u64::from(tree.height())) as f64;
    let mut acc = 0u64;
    area[..=depth]
        .iter()
        .map(|a| {
            acc += a;
            acc as f64 / total
        })
        .collect()
}

impl PrefixTables {
    /// Tables for levels from 0 down to the tree's depth, as many as fit in
    /// `max_bytes` and are not mostly uniform ([`MAX_UNIFORM_SHARE`]).
    /// `None` when not even level 0 fits (`max_bytes` tiny).
    pub fn build(tree: &Tree, max_bytes: usize) -> Option<PrefixTables> {
        Self::build_with(tree, max_bytes, MAX_UNIFORM_SHARE)
    }

    /// [`PrefixTables::build`] with another uniform-share limit (`> 1`:
    /// every level that fits).
    pub fn build_with(tree: &Tree, max_bytes: usize, max_uniform: f64) -> Option<PrefixTables> {
        let ch = usize::from(tree.channels());
        let shares = uniform_shares(tree);
        let depth = shares.iter().rposition(|&u| u < max_uniform).unwrap_or(0);
        // per-axis cell ranges of each level that fits
        let mut xr = vec![vec![(0, tree.width())]];
        let mut yr = vec![vec![(0, tree.height())]];
        let mut total = level_bytes(1, 1, ch);
        if total > max_bytes {
            return None;
        }
        while xr.len() <= depth {
            let (x, y) = (
                split_ranges(&xr[xr.len() - 1]),
                split_ranges(&yr[yr.len() - 1]),
            );
            total = total.saturating_add(level_bytes(x.len(), y.len(), ch));
            if total > max_bytes {
                break;
            }
            xr.push(x);
            yr.push(y);
        }
        let finest = xr.len() - 1;
        let xi: Vec<Vec<u32>> = (0..=finest)
            .map(|g| range_index(&xr[g], tree.width()))
            .collect();
        let yi: Vec<Vec<u32>> = (0..=finest)
            .map(|g| range_index(&yr[g], tree.height()))
            .collect();
        // level-g means, then prefix integrals row by row
        let mut means: Vec<Vec<f32>> = (0..=finest)
            .map(|g| vec![0.0; xr[g].len() * yr[g].len() * ch])
            .collect();
        let mut stack = vec![tree.root()];
        while let Some(n) = stack.pop() {
            let g0 = usize::from(n.level);
            if g0 > finest || n.rect.is_empty() {
                continue;
            }
            let mean = tree.node(n.index).mean;
            let children = tree.children(&n);
            // a leaf stands for all its squares at every finer level
            let last = if children.is_none() { finest } else { g0 };
            for g in g0..=last {
                let nx = xr[g].len();
                let (x0, x1) = (xi[g][n.rect.x0 as usize], xi[g][n.rect.x1 as usize - 1]);
                let (y0, y1) = (yi[g][n.rect.y0 as usize], yi[g][n.rect.y1 as usize - 1]);
                for y in y0..=y1 {
                    for x in x0..=x1 {
                        let i = (y as usize * nx + x as usize) * ch;
                        means[g][i..i + ch].copy_from_slice(&mean[..ch]);
                    }
                }
            }
            if let Some(c) = children {
                stack.extend(c);
            }
        }
        let [iw, ih] = [
            1.0 / f64::from(tree.width()),
            1.0 / f64::from(tree.height()),
        ];
        let levels = (0..=finest)
            .map(|g| {
                let x = Axis::new(&xr[g], iw);
                let y = Axis::new(&yr[g], ih);
                let uniform = shares[g];
                Level {
                    rows: Strips::new(&x, &y, &means[g], ch, true),
                    cols: Strips::new(&x, &y, &means[g], ch, false),
                    uniform,
                }
            })
            .collect();
        Some(PrefixTables {
            channels: ch,
            levels,
        })
    }

    /// Finest level with tables.
    #[inline]
    pub fn finest(&self) -> usize {
        self.levels.len() - 1
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        std::mem::size_of::<Self>()
            + self
                .levels
                .iter()
                .map(|l| l.rows.bytes() + l.cols.bytes())
                .sum::<usize>()
    }
}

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

/// Which family of exact strips to integrate this footprint with at level
/// `g`, or `None` when the descent suits it better.
///
/// Cost model: rows (GZ) take about `Σ|Δt| n_g` steps, columns (GX)
/// `Σ|Δs| n_g` (`n_g` level-`g` strips per tile; for a convex footprint the
/// sums are twice its height and width): the family with fewer steps is
/// kept, as the paper keeps the one with less area. The descent clips about
/// `sqrt 2 P / l(g)` squares along the outline (formula (6)), except where
/// uniform leaves cover it, which it takes whole. With the level's uniform
/// share `u`, the outline is chosen when its steps are at most twice
/// `(1 - u)` times the crossed squares (a step costs about what a square's
/// clip costs; measured on the horizon scene, the checker's uniform squares
/// make the descent faster there, the zoneplate's texels the outline).
pub fn family(fp: &Footprint, tables: &PrefixTables, g: i32) -> Option<Family> {
    let w = fp.bbox.x1 - fp.bbox.x0;
    let h = fp.bbox.y1 - fp.bbox.y0;
    // at level <= 0 every square has the tile mean: the descent takes the
    // footprint in one step
    if g <= 0 || g as usize > tables.finest() || !(w.min(h) >= MIN_EXTENT && w.max(h) <= MAX_TILES)
    {
        return None;
    }
    let lv = &tables.levels[g as usize];
    let (mut ds, mut dt) = (0.0, 0.0);
    for poly in fp.polys() {
        let p = poly.points();
        for (k, a) in p.iter().enumerate() {
            let b = p[(k + 1) % p.len()];
            ds += (b[0] - a[0]).abs();
            dt += (b[1] - a[1]).abs();
        }
    }
    let rows = dt * lv.rows.across.cells() as f64 + 8.0;
    let cols = ds * lv.cols.across.cells() as f64 + 8.0;
    let (steps, fam) = if rows <= cols {
        (rows, Family::Gz)
    } else {
        (cols, Family::Gx)
    };
    let descent = 2.0 * (1.0 - lv.uniform) * crate::level::crossed_squares(g, fp.perimeter);
    (steps <= descent).then_some(fam)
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

/// One level's evaluation context for a footprint.
///
/// Axes are the strips' own: `[along, across]` (`[s, t]` for rows, `[t, s]`
/// for columns), and so are the points passed in.
struct Eval<'a> {
    st: &'a Strips,
    ch: usize,
    /// Mirror, and the origin tile's parity, per axis `[along, across]`.
    mirror: [bool; 2],
    odd: [bool; 2],
}

impl Eval<'_> {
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

    /// `[F, G]` inside the unit tile at texture coordinate `u` in `[0, 1]`,
    /// row `r`, for every channel.
    #[inline]
    fn unit(&self, r: usize, u: f64) -> ([f64; 4], [f64; 4]) {
        let x = &self.st.along;
        let j = x.cell(u);
        let e0 = x.edges[j];
        let w = x.edges[j + 1] - e0;
        let d = u - e0;
        let (i0, i1) = (self.st.index(r, j), self.st.index(r, j + 1));
        let (mut f, mut g) = ([0.0; 4], [0.0; 4]);
        for c in 0..self.ch {
            let [f0, g0] = self.st.fg[i0 + c];
            let f1 = self.st.fg[i1 + c][0];
            let v = (f1 - f0) / w;
            f[c] = f0 + v * d;
            g[c] = g0 + d * (f0 + 0.5 * v * d);
        }
        (f, g)
    }

    /// `[F, G]` at plane coordinate `sigma` (tile units from the origin
    /// tile's left edge), row `r`.
    fn plane(&self, r: usize, sigma: f64) -> ([f64; 4], [f64; 4]) {
        let last = r * self.ch;
        let mf = floor(sigma);
        let m = mf as i64;
        let u = sigma - mf;
        let refl = self.reflected(0, m);
        let (fu, gu) = if refl {
            self.unit(r, 1.0 - u)
        } else {
            self.unit(r, u)
        };
        let nref = self.reflected_before(m);
        let (mut f, mut g) = ([0.0; 4], [0.0; 4]);
        for c in 0..self.ch {
            let [t, g1] = self.st.total[last + c];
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

    /// Mean of `F` over `[sa, sb]` along row `r`, per channel.
    fn mean_f(&self, r: usize, sa: f64, sb: f64) -> [f64; 4] {
        let d = sb - sa;
        let mut out = [0.0; 4];
        if d.abs() >= self.st.along.min_width {
            let (_, ga) = self.plane(r, sa);
            let (_, gb) = self.plane(r, sb);
            for c in 0..self.ch {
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
            for c in 0..self.ch {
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
    fn edge(&self, p: Pt, q: Pt, acc: &mut Outline) -> [f64; 4] {
        let mut out = [0.0; 4];
        let dt = q[1] - p[1];
        if dt == 0.0 {
            return out;
        }
        let (lo, hi, sign) = if dt > 0.0 {
            (p[1], q[1], 1.0)
        } else {
            (q[1], p[1], -1.0)
        };
        let slope = (q[0] - p[0]) / dt;
        let at = |t: f64| p[0] + (t - p[1]) * slope;
        let ny = self.st.across.cells();
        let (mut mt, mut i) = self.band_of(lo);
        loop {
            let (b0, b1, r) = self.band(mt, i);
            let (ta, tb) = (b0.max(lo), b1.min(hi));
            if tb > ta {
                acc.steps = acc.steps.saturating_add(1);
                let m = self.mean_f(r, at(ta), at(tb));
                for c in 0..self.ch {
                    out[c] += sign * (tb - ta) * m[c];
                }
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
        out
    }
}

/// Integrate `f_g` over the footprint along its outline with strips of
/// `family`, adding `weight × Σ colour × area` to `acc`. `wrap` is per axis
/// `[s, t]`; only mirror vs anything else matters (clamp and black must
/// have been reduced to a tiled plane by [`crate::wrap::pieces`], whose
/// pieces lie in one tile). The caller picks `family` with [`family`].
pub fn integrate(
    tables: &PrefixTables,
    g: usize,
    family: Family,
    fp: &Footprint,
    wrap: [Wrap; 2],
    weight: f64,
    acc: &mut Outline,
) {
    let lv = &tables.levels[g];
    // strips' own axes: rows run along s, columns along t; swapping the
    // axes reverses the outline's orientation, hence the sign
    let (st, ax, sign) = match family {
        Family::Gz => (&lv.rows, [0, 1], 1.0),
        Family::Gx => (&lv.cols, [1, 0], -1.0),
    };
    let ev = Eval {
        st,
        ch: tables.channels,
        mirror: ax.map(|a| wrap[a] == Wrap::Mirror),
        odd: ax.map(|a| fp.origin.tile[a].rem_euclid(2) == 1),
    };
    let frac = ax.map(|a| fp.origin.frac[a]);
    let n_across = st.across.cells() as i64;
    let mut sum = [0.0; 4];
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
            for c in 0..ev.ch {
                sum[c] += e[c];
            }
        }
        let (m0, i0) = ev.band_of(tmin);
        let (m1, i1) = ev.band_of(tmax);
        let strips = (m1 - m0) * n_across + i1 as i64 - i0 as i64 + 1;
        let tiles = smax.floor() - smin.floor() + 1.0;
        acc.strips = acc
            .strips
            .saturating_add(strips.clamp(0, u32::MAX as i64) as u32);
        acc.daughters = acc
            .daughters
            .saturating_add((strips as f64 * tiles).min(u64::MAX as f64) as u64);
    }
    for (a, v) in acc.sum.iter_mut().zip(sum) {
        *a += sign * weight * v;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::raster::{Texels, build_tree};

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
    fn axis_cell_finds_the_half_open_cell() {
        let a = Axis::new(&[(0, 2), (2, 3), (3, 5)], 0.2);
        assert!(!a.uniform);
        assert_eq!(a.cell(0.0), 0);
        assert_eq!(a.cell(0.39), 0);
        assert_eq!(a.cell(0.4), 1);
        assert_eq!(a.cell(0.61), 2);
        assert_eq!(a.cell(1.0), 2);
        let u = Axis::new(&[(0, 1), (1, 2), (2, 3), (3, 4)], 0.25);
        assert!(u.uniform);
        assert_eq!(u.cell(0.25), 1);
        assert_eq!(u.cell(0.2499999), 0);
    }

    #[test]
    fn row_totals_are_the_row_means() {
        let t = tree(5, 3);
        let p = PrefixTables::build_with(&t, usize::MAX, 2.0).unwrap();
        let lv = &p.levels[p.finest()].rows;
        assert_eq!(lv.along.cells(), 5);
        for r in 0..3u32 {
            let mut want = 0.0;
            for x in 0..5 {
                want += f64::from(t.cell(x, r)[0]) / 5.0;
            }
            let got = lv.total[r as usize * 3][0];
            assert_eq!(lv.fg[lv.index(r as usize, 5)], lv.total[r as usize * 3]);
            assert!((got - want).abs() < 1e-12, "row {r}: {got} vs {want}");
        }
    }

    #[test]
    fn mostly_uniform_levels_get_no_tables() {
        // 64 x 64 texels in 8 x 8 uniform squares: levels 4.. are uniform
        let mut v = Vec::new();
        for y in 0..64u32 {
            for x in 0..64u32 {
                v.push(((x / 8 + y / 8) % 2) as f32);
            }
        }
        let t = build_tree(
            &Texels::from_linear_premultiplied(v, 64, 64, 1).unwrap(),
            None,
        )
        .unwrap();
        let u = uniform_shares(&t);
        assert_eq!(u, vec![0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0]);
        assert_eq!(PrefixTables::build(&t, usize::MAX).unwrap().finest(), 3);
        assert_eq!(t.prefix_tables().unwrap().finest(), 3);
    }

    #[test]
    fn byte_limit_drops_the_finest_levels() {
        let t = tree(64, 64);
        let all = PrefixTables::build(&t, usize::MAX).unwrap();
        assert_eq!(all.finest(), 6);
        let some = PrefixTables::build(&t, all.bytes() / 2).unwrap();
        assert!(some.finest() < 6);
        assert!(some.bytes() <= all.bytes() / 2);
        assert!(PrefixTables::build(&t, 8).is_none());
    }

    #[test]
    fn mirror_reflected_tile_counts() {
        let lv = PrefixTables::build(&tree(2, 2), usize::MAX).unwrap();
        for odd in [false, true] {
            let ev = Eval {
                st: &lv.levels[0].rows,
                ch: 3,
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
        use crate::filter::{FilterOptions, Mode, filter_footprint};
        use crate::reference::SplitMix;
        let trees = [tree(16, 16), tree(13, 7)];
        let mut rng = SplitMix(7);
        let wraps = [Wrap::Repeat, Wrap::Mirror, Wrap::Clamp, Wrap::Black];
        let mut outlined = 0;
        let mut families = [0, 0];
        for n in 0..4000 {
            let t = trees[n % 2].clone().with_prefix_tables(usize::MAX);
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
