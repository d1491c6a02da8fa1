//! Prefix tables: per level, the prefix integrals of the level-`g` means
//! along every row and every column of the level's grid, which the outline
//! integrator ([`crate::lookup::outline`]) reads to integrate a strip in O(1).
//!
//! # What is computed
//! For level `g`, `f_g` is the texture replaced by its level-`g` means (a
//! piecewise-constant function on the level-`g` grid; uniform leaves above
//! `g` stand for all their level-`g` squares). Along row `r`,
//!
//! ```text
//! F_r(s) = ∫_0^s f_g(u, r) du          (the row prefix integral)
//! G_r(s) = ∫_0^s F_r(u) du              (its prefix integral)
//! ```
//!
//! and the same along every column (`s` and `t` swapped).
//!
//! # What is stored: checkpoints
//! `F` and `G` are stored only at every [`CHECKPOINT`]-th cell edge of each
//! strip (and at its far end), in f64. Between checkpoints they are
//! rebuilt from the level-`g` means themselves, which the tree's dense
//! layout already holds in O(1)-addressable runs ([`crate::texture::dense`]):
//! at most `CHECKPOINT / 2` cells of one block (contiguous along a row, of
//! the block's stride along a column), from the nearer checkpoint: forward
//! with exactly the recurrence the builder used (`G += F w + w² v / 2`, `F
//! += v w`), so the value is bit-identical to a table holding `F` and `G`
//! at every edge, or backward with its inverse, equal to f64 rounding (a
//! few ulps of the strip's integral, 10^-16 relative: far below the f32
//! results). The means a
//! record-layout tree keeps in its nodes are copied into the same dense
//! arrays for the tabled levels.
//!
//! # Space and units
//! **Tile units**: `s` from 0 to 1 across the unit texture, the colour in
//! linear premultiplied values. `F` at the right edge is the row's integral
//! `T` over one tile, `G` at most `T / 2`. The integrator continues them
//! over the tiled plane.
//!
//! # Memory
//! 2 families x 16 bytes (`F`, `G`) per channel every 8 cells: 4 bytes
//! per cell and channel per level, 5.3 over all levels, where the previous
//! tables stored 32 at every edge (42.7); the means are the tree's own.
//! [`PrefixTables::build`] includes levels from 0 down while they fit a
//! byte limit (none by default: [`DEFAULT_PREFIX_BYTES`]) and are not
//! mostly covered by uniform squares ([`MAX_UNIFORM_SHARE`]); lookups at
//! finer levels use the descent.
//!
//! The tables are built from a [`Tree`] and know its grid; the tree knows
//! nothing of them: a [`crate::Texture`] holds the two together.

use crate::texture::dense::{self, BLOCK, Dense, means};
use crate::texture::storage::{Storage, f64_at, f64_bytes};
use crate::texture::tree::Tree;

/// Cells between stored `F`, `G` values along a strip: half the dense
/// layout's block side, so a run between checkpoints lies in one block.
pub const CHECKPOINT: usize = BLOCK as usize / 2;

/// Strips per block of the checkpoints' layout: a block stores its strips'
/// checkpoint `c` side by side (strip-minor), so an outline walking from
/// one strip to the next near the same place reads adjacent bytes, not one
/// page a strip (a 16384-cell row's checkpoints are 32 KiB a channel).
/// Files of format version 2 have blocks of one strip (strip-major).
pub const BLOCK_STRIPS: usize = 64;

/// [`PrefixTables::validate`] recomputes the strips in bands of about this
/// many cells (whole strips, at least one), a band a chunk of work for one
/// thread.
const BAND_CELLS: usize = 1 << 20;

/// Default limit on the bytes of prefix tables built with a texture: none
/// (every level that is not mostly uniform).
pub const DEFAULT_PREFIX_BYTES: usize = usize::MAX;

/// Cell edges of one axis at one level, in tile units, ascending from 0 to 1.
#[derive(Clone, Debug)]
pub(crate) struct Edges {
    pub(crate) edges: Vec<f64>,
    /// Edges are `j / n` (a power-of-two grid): the cell is found by one
    /// multiplication.
    pub(crate) uniform: bool,
    /// Narrowest cell.
    pub(crate) min_width: f64,
    /// The cell count, as f64, and whether it is a power of two (with
    /// `uniform`: `u n` is then exact, so its floor is the cell, and every
    /// cell's width `e[j + 1] - e[j]` is exactly `1 / n`).
    n_f: f64,
    pow2: bool,
}

impl Edges {
    fn new(axis: &dense::Axis, g: u8, inv: f64) -> Edges {
        let n = axis.count(g);
        let mut edges: Vec<f64> = (0..n)
            .map(|i| f64::from(axis.range(g, i).0) * inv)
            .collect();
        edges.push(1.0);
        let uniform = edges
            .iter()
            .enumerate()
            .all(|(j, e)| *e == j as f64 / f64::from(n));
        let min_width = edges
            .windows(2)
            .map(|w| w[1] - w[0])
            .fold(f64::INFINITY, f64::min);
        Edges {
            edges,
            uniform,
            min_width,
            n_f: f64::from(n),
            pow2: uniform && n.is_power_of_two(),
        }
    }

    #[inline]
    pub(crate) fn cells(&self) -> usize {
        self.edges.len() - 1
    }

    /// The cell `j` with `edges[j] <= u < edges[j + 1]`, for `u` in `[0, 1]`
    /// (1 and anything beyond fall in the last cell, below 0 in the first).
    #[inline(always)]
    pub(crate) fn cell(&self, u: f64) -> usize {
        let n = self.cells();
        if self.uniform {
            // a signed cast: cheaper than to usize, and the clamp gives
            // the same cell for every `u`, NaN included (cell 0)
            let mut j = ((u * self.n_f) as i64).clamp(0, n as i64 - 1) as usize;
            if self.pow2 {
                // `u n` and the edges `j / n` are exact: no rounding to guard
                return j;
            }
            // guard the product's rounding at an edge
            if j > 0 && self.edges[j] > u {
                j -= 1;
            } else if j + 1 < n && self.edges[j + 1] <= u {
                j += 1;
            }
            j
        } else {
            self.search(u)
        }
    }

    /// [`Edges::cell`] on a non-uniform grid: a binary search, kept out of
    /// line so the uniform grids' arithmetic inlines into every step.
    #[inline(never)]
    fn search(&self, u: f64) -> usize {
        self.edges
            .partition_point(|e| *e <= u)
            .saturating_sub(1)
            .min(self.cells() - 1)
    }
}

/// Prefix integrals along one family of strips at one level: `along` is
/// the axis a strip runs along, `across` the one it is stacked on.
#[derive(Clone, Debug)]
pub(crate) struct Strips {
    pub(crate) along: Edges,
    pub(crate) across: Edges,
    /// Strips run along `s` (rows: strip `r` holds squares `(i, r)`), else
    /// along `t` (columns: squares `(r, i)`).
    rows: bool,
    /// Checkpoints per strip: edges `0, CHECKPOINT, 2 CHECKPOINT, ...` below
    /// the strip's length.
    per_strip: usize,
    /// Strips per block of the checkpoints' layout: [`BLOCK_STRIPS`], or 1
    /// (a version-2 file). A power of two.
    block: usize,
    /// `[F, G]` (little-endian f64 pairs) at checkpoint `c` of strip `r`,
    /// channel `k`: pair [`Strips::checkpoint`]`(r, c) + k`.
    checkpoints: Storage,
    /// `[F, G]` at the strip's far end (one tile along): pair `r * ch + k`.
    totals: Storage,
    ch: usize,
}

/// Pairs `i .. i + CH` of little-endian `[f64; 2]` values (one channel's
/// `[F, G]` each), as `(F, G)` per channel: one bounds check for all.
#[inline(always)]
fn pairs<const CH: usize>(bytes: &[u8], i: usize) -> ([f64; CH], [f64; CH]) {
    let b = &bytes[16 * i..16 * (i + CH)];
    let at = |o: usize| f64::from_le_bytes(std::array::from_fn(|x| b[o + x]));
    (
        std::array::from_fn(|k| at(16 * k)),
        std::array::from_fn(|k| at(16 * k + 8)),
    )
}

/// A strip family's stored `[F, G]` values as byte slices, resolved once a
/// lookup (a mapped file's range is then not re-derived per read).
#[derive(Clone, Copy)]
pub(crate) struct StripBytes<'a> {
    checkpoints: &'a [u8],
    totals: &'a [u8],
}

impl StripBytes<'_> {
    /// `([F], [G])` per channel at the far end of strip `r` (`CH` channels).
    #[inline(always)]
    pub(crate) fn totals<const CH: usize>(&self, r: usize) -> ([f64; CH], [f64; CH]) {
        pairs::<CH>(self.totals, r * CH)
    }
}

/// Where the level-`g` means are read: flat dense indices of the level.
#[derive(Clone, Copy)]
pub(crate) struct Cells<'a> {
    pub(crate) bytes: &'a [u8],
    pub(crate) level: &'a dense::Level,
    pub(crate) channels: u8,
}

impl Strips {
    /// Pair index of channel 0's `[F, G]` at checkpoint `c` of strip `r`:
    /// strip `r` lies in the block of strips `b0 .. b0 + h` (`h` is
    /// `block`, less in the last block), which stores checkpoint 0 of its
    /// `h` strips, then checkpoint 1, and so on.
    #[inline(always)]
    fn checkpoint(&self, r: usize, c: usize) -> usize {
        self.checkpoint_in(self.block, r, c)
    }

    /// [`Strips::checkpoint`] in a layout of `block` strips a block (a
    /// power of two), whatever these strips' own.
    #[inline(always)]
    fn checkpoint_in(&self, block: usize, r: usize, c: usize) -> usize {
        let b0 = r & !(block - 1);
        let h = block.min(self.across.cells() - b0);
        (b0 * self.per_strip + c * h + (r - b0)) * self.ch
    }

    fn new(x: Edges, y: Edges, cells: Cells<'_>, rows: bool) -> Strips {
        let ch = usize::from(cells.channels);
        let (along, across) = if rows { (x, y) } else { (y, x) };
        let na = along.cells();
        let per_strip = na.div_ceil(CHECKPOINT);
        let mut st = Strips {
            along,
            across,
            rows,
            per_strip,
            block: BLOCK_STRIPS,
            checkpoints: Storage::Owned(Vec::new()),
            totals: Storage::Owned(Vec::new()),
            ch,
        };
        let (cp, tot) = st.compute(cells);
        st.checkpoints = Storage::Owned(f64_bytes(&cp));
        st.totals = Storage::Owned(f64_bytes(&tot));
        st
    }

    /// The checkpoints and totals of these strips over `cells`, as flat f64
    /// (`[F, G]` pairs in storage order): what [`Strips::new`] stores.
    fn compute(&self, cells: Cells<'_>) -> (Vec<f64>, Vec<f64>) {
        let ch = self.ch;
        let nc = self.across.cells();
        let (per_cp, per_tot) = (2 * self.per_strip * ch, 2 * ch);
        let mut cp = vec![0.0; nc * per_cp];
        let mut tot = vec![0.0; nc * per_tot];
        let mut strip = vec![0.0; per_cp];
        for r in 0..nc {
            self.compute_strip(
                cells,
                r,
                &mut strip,
                &mut tot[r * per_tot..(r + 1) * per_tot],
            );
            for c in 0..self.per_strip {
                let at = 2 * self.checkpoint(r, c);
                cp[at..at + 2 * ch].copy_from_slice(&strip[2 * c * ch..2 * (c + 1) * ch]);
            }
        }
        (cp, tot)
    }

    /// Strip `r`'s checkpoints and total into `cp` (`2 per_strip ch`
    /// values) and `tot` (`2 ch`).
    fn compute_strip(&self, cells: Cells<'_>, r: usize, cp: &mut [f64], tot: &mut [f64]) {
        match self.ch {
            1 => self.compute_strip_for::<1>(cells, r, cp, tot),
            2 => self.compute_strip_for::<2>(cells, r, cp, tot),
            3 => self.compute_strip_for::<3>(cells, r, cp, tot),
            _ => self.compute_strip_for::<4>(cells, r, cp, tot),
        }
    }

    /// [`Strips::compute_strip`] for exactly `CH` channels, the strip read
    /// checkpoint run by checkpoint run (each inside one dense block, as
    /// [`Strips::at_edge`] reads it).
    fn compute_strip_for<const CH: usize>(
        &self,
        cells: Cells<'_>,
        r: usize,
        cp: &mut [f64],
        tot: &mut [f64],
    ) {
        debug_assert_eq!(CH, self.ch);
        let na = self.along.cells();
        let mut f = [0.0f64; CH];
        let mut g = [0.0f64; CH];
        for start in (0..na).step_by(CHECKPOINT) {
            let at = start / CHECKPOINT * CH;
            for k in 0..CH {
                cp[2 * (at + k)] = f[k];
                cp[2 * (at + k) + 1] = g[k];
            }
            let (k0, stride) = self.index(cells, r, start);
            let end = (start + CHECKPOINT).min(na);
            let e = &self.along.edges[start..=end];
            for m in 0..end - start {
                let w = e[m + 1] - e[m];
                let v = means::<CH>(cells.bytes, k0 + m as u32 * stride);
                for k in 0..CH {
                    let vk = f64::from(v[k]);
                    g[k] += f[k] * w + 0.5 * vk * w * w;
                    f[k] += vk * w;
                }
            }
        }
        for k in 0..CH {
            tot[2 * k] = f[k];
            tot[2 * k + 1] = g[k];
        }
    }

    /// Whether the stored checkpoints and totals of strips `strips` are
    /// exactly (bit for bit) what the means give, strip by strip, into the
    /// scratch `cp` and `tot` (resized to a strip's values). `since` counts
    /// the bytes the pass reads; every [`dense::PACE_BYTES`] `pace` drops
    /// the means' mapped pages and the checkpoints' are dropped too.
    fn matches(
        &self,
        cells: Cells<'_>,
        strips: std::ops::Range<usize>,
        since: &dense::Pace,
        (cp, tot): &mut (Vec<f64>, Vec<f64>),
        pace: &dyn Fn(),
    ) -> bool {
        let ch = self.ch;
        let (per_cp, per_tot) = (2 * self.per_strip * ch, 2 * ch);
        cp.resize(per_cp, 0.0);
        tot.resize(per_tot, 0.0);
        let (scp, stot) = (self.checkpoints.bytes(), self.totals.bytes());
        let same = |want: &[f64], stored: &[u8], from: usize| {
            want.iter()
                .enumerate()
                .all(|(i, v)| v.to_bits() == f64_at(stored, from + i).to_bits())
        };
        strips.into_iter().all(|r| {
            self.compute_strip(cells, r, cp, tot);
            if since.read((self.along.cells() * ch * 4 + per_cp * 8) as u64) {
                pace();
                self.checkpoints.release();
            }
            (0..self.per_strip).all(|c| {
                let want = &cp[2 * c * ch..2 * (c + 1) * ch];
                same(want, scp, 2 * self.checkpoint(r, c))
            }) && same(tot, stot, r * per_tot)
        })
    }

    /// The checkpoints in [`BLOCK_STRIPS`] blocks (the packed format's
    /// order since version 3), appended to `out`: as stored, or reordered
    /// from a version-2 file's strip order.
    fn write_blocked(&self, out: &mut Vec<u8>) {
        let bytes = self.checkpoints.bytes();
        if self.block == BLOCK_STRIPS {
            out.extend_from_slice(bytes);
            return;
        }
        let start = out.len();
        out.resize(start + bytes.len(), 0);
        let pair = 16 * self.ch;
        for r in 0..self.across.cells() {
            for c in 0..self.per_strip {
                let from = 16 * self.checkpoint(r, c);
                let to = 16 * self.checkpoint_in(BLOCK_STRIPS, r, c);
                out[start + to..start + to + pair].copy_from_slice(&bytes[from..from + pair]);
            }
        }
    }

    /// The stored values' bytes, for [`Strips::at_edge`].
    #[inline]
    pub(crate) fn resolved(&self) -> StripBytes<'_> {
        StripBytes {
            checkpoints: self.checkpoints.bytes(),
            totals: self.totals.bytes(),
        }
    }

    /// Flat index of cell `j` of strip `r`, and the stride to cell `j + 1`
    /// while inside one dense block.
    #[inline]
    fn index(&self, cells: Cells<'_>, r: usize, j: usize) -> (u32, u32) {
        if self.rows {
            (cells.level.index(j as u32, r as u32), 1)
        } else {
            (cells.level.index(r as u32, j as u32), cells.level.block())
        }
    }

    /// `F`, `G` at edge `j` of strip `r` (`j` below the strip's length) and
    /// the mean of cell `j`, per channel (`CH` is the tables' channel
    /// count): from the nearer of the checkpoints around `j` (or the
    /// strip's far end), over the cells between. Forward with the builder's
    /// recurrence (bit-identical to a full table), backward with its
    /// inverse (`F -= v w`, `G -= F w + w² v / 2`: equal to f64 rounding, a
    /// few ulps of the strip's `G`).
    #[inline(always)]
    pub(crate) fn at_edge<const CH: usize>(
        &self,
        cells: Cells<'_>,
        stored: StripBytes<'_>,
        r: usize,
        j: usize,
    ) -> ([f64; CH], [f64; CH], [f64; CH]) {
        debug_assert_eq!(CH, self.ch);
        let na = self.along.cells();
        let c = j / CHECKPOINT;
        let start = c * CHECKPOINT;
        let end = (start + CHECKPOINT).min(na);
        // the run's edges, checked once
        let e = &self.along.edges[start..=end];
        let (k0, stride) = self.index(cells, r, start);
        let value = |m: usize| means::<CH>(cells.bytes, k0 + m as u32 * stride);
        // the same widths either way (see `Edges::pow2`), without the loads
        let unit = 1.0 / self.along.n_f;
        let width = |m: usize| {
            if self.along.pow2 {
                unit
            } else {
                e[m + 1] - e[m]
            }
        };
        let n = j - start;
        if 2 * n <= end - start {
            let (mut f, mut g) = pairs::<CH>(stored.checkpoints, self.checkpoint(r, c));
            for m in 0..n {
                let v = value(m);
                let w = width(m);
                for k in 0..CH {
                    let vk = f64::from(v[k]);
                    g[k] += f[k] * w + 0.5 * vk * w * w;
                    f[k] += vk * w;
                }
            }
            (f, g, value(n).map(f64::from))
        } else {
            let (mut f, mut g) = if end == na {
                stored.totals::<CH>(r)
            } else {
                pairs::<CH>(stored.checkpoints, self.checkpoint(r, c + 1))
            };
            let mut v = [0.0f32; CH];
            for m in (n..end - start).rev() {
                v = value(m);
                let w = width(m);
                for k in 0..CH {
                    let vk = f64::from(v[k]);
                    f[k] -= vk * w;
                    g[k] -= f[k] * w + 0.5 * vk * w * w;
                }
            }
            // the loop's last mean is cell `j`'s own (it runs at least once)
            (f, g, v.map(f64::from))
        }
    }

    fn bytes(&self) -> usize {
        self.checkpoints.bytes().len()
            + self.totals.bytes().len()
            + (self.along.edges.len() + self.across.edges.len()) * 8
    }
}

/// The tables of one level: rows (strips between lines of constant `t`,
/// the paper's GZ) and columns (constant `s`, GX).
#[derive(Clone, Debug)]
pub(crate) struct Level {
    pub(crate) rows: Strips,
    pub(crate) cols: Strips,
    /// Share of this level's cells that lie in uniform leaves of a coarser
    /// level (where the descent takes whole squares and the outline saves
    /// nothing).
    pub(crate) uniform: f64,
    /// Where the level's means lie in the flat dense arrays.
    pub(crate) geometry: dense::Level,
}

/// Prefix tables for levels `0..=finest` of one tree. Immutable, shared.
#[derive(Clone, Debug)]
pub struct PrefixTables {
    /// Unique among the process's tables: what
    /// [`crate::lookup::shared_sides`] keys a recorded side by (a clone
    /// keeps it: the same values).
    pub(crate) uid: u64,
    pub(crate) channels: usize,
    pub(crate) levels: Vec<Level>,
    /// The tabled levels' means in the dense layout's flat arrays, for a
    /// record-layout tree (a dense tree's own are read instead).
    own: Option<Storage>,
}

/// A fresh [`PrefixTables::uid`].
fn next_uid() -> u64 {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
    NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
}

/// Levels whose uniform share (see [`uniform_shares`]) reaches this get no
/// tables: the descent takes their uniform squares whole and is the faster
/// path there, so the tables would be memory spent for nothing.
pub const MAX_UNIFORM_SHARE: f64 = 0.5;

/// Per level `0..=depth`, the share of the texture's area lying in leaves
/// of a coarser level (uniform squares, exact over all their finer squares).
/// Non-decreasing with the level.
pub fn uniform_shares(tree: &Tree) -> Vec<f64> {
    let Some(d) = tree.dense() else {
        return walked_shares(tree);
    };
    // level g's share is the area of level g - 1's leaves: the walk's
    // integers, from the leaf bits alone
    let total = (u64::from(tree.width()) * u64::from(tree.height())) as f64;
    std::iter::once(0.0)
        .chain(
            d.leaf_cells_above_texels()
                .into_iter()
                .map(|a| a as f64 / total),
        )
        .collect()
}

/// [`uniform_shares`] by a walk of the tree down to its leaves (any layout).
fn walked_shares(tree: &Tree) -> Vec<f64> {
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

/// Bytes of one level's tables, `nx x ny` cells and `ch` channels.
fn level_bytes(nx: usize, ny: usize, ch: usize) -> usize {
    let fam = |na: usize, nc: usize| {
        (nc.saturating_mul(na.div_ceil(CHECKPOINT)) + nc).saturating_mul(ch * 16)
            + (na + nc + 2) * 8
    };
    fam(nx, ny).saturating_add(fam(ny, nx))
}

/// The means of levels `0..=finest` of a record-layout tree, copied into
/// the dense layout's flat arrays (a leaf stands for all its squares at
/// every finer level).
fn own_cells(tree: &Tree, levels: &[dense::Level], finest: usize) -> Vec<u8> {
    let ch = usize::from(tree.channels());
    let end = levels.get(finest + 1).map_or_else(
        || levels[finest].base_after() as usize,
        |l| l.base() as usize,
    );
    let mut out = vec![0u8; end * 4 * ch];
    let axes = Dense::axes_for(tree.width(), tree.height());
    // per level and axis, the level index of each grid cell
    let index = |axis: &dense::Axis, g: u8, n: u32| {
        let mut v = vec![0u32; n as usize];
        for i in 0..axis.count(g) {
            let (lo, hi) = axis.range(g, i);
            v[lo as usize..hi as usize].fill(i);
        }
        v
    };
    let xi: Vec<Vec<u32>> = (0..=finest)
        .map(|g| index(&axes[0], g as u8, tree.width()))
        .collect();
    let yi: Vec<Vec<u32>> = (0..=finest)
        .map(|g| index(&axes[1], g as u8, tree.height()))
        .collect();
    let mut stack = vec![tree.root()];
    while let Some(n) = stack.pop() {
        let g0 = usize::from(n.level);
        if g0 > finest || n.rect.is_empty() {
            continue;
        }
        let mean = tree.node(n.index).mean;
        let children = tree.children(&n);
        let last = if children.is_none() { finest } else { g0 };
        for g in g0..=last {
            let (x0, x1) = (xi[g][n.rect.x0 as usize], xi[g][n.rect.x1 as usize - 1]);
            let (y0, y1) = (yi[g][n.rect.y0 as usize], yi[g][n.rect.y1 as usize - 1]);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let k = levels[g].index(x, y) as usize * 4 * ch;
                    for (c, m) in mean.iter().take(ch).enumerate() {
                        out[k + 4 * c..k + 4 * c + 4].copy_from_slice(&m.to_le_bytes());
                    }
                }
            }
        }
        if let Some(c) = children {
            stack.extend(c);
        }
    }
    out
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
        let (axes, geometry) = match tree.dense() {
            Some(d) => (d.axes().clone(), d.levels().to_vec()),
            // the record layout's grids have no dense geometry of their own
            None => Dense::geometry_for(tree.width(), tree.height()).ok()?,
        };
        let mut finest = None;
        let mut total = 0usize;
        for (g, l) in geometry.iter().enumerate().take(depth + 1) {
            let own = if tree.dense().is_some() {
                0
            } else {
                (l.base_after() - u64::from(l.base())) as usize * 4 * ch
            };
            total = total
                .saturating_add(level_bytes(l.nx as usize, l.ny as usize, ch))
                .saturating_add(own);
            if total > max_bytes {
                break;
            }
            finest = Some(g);
        }
        let finest = finest?;
        let own = tree
            .dense()
            .is_none()
            .then(|| Storage::Owned(own_cells(tree, &geometry, finest)));
        let bytes = match (&own, tree.dense()) {
            (Some(o), _) => o.bytes(),
            (None, Some(d)) => d.mean_bytes(),
            (None, None) => return None,
        };
        let [iw, ih] = [
            1.0 / f64::from(tree.width()),
            1.0 / f64::from(tree.height()),
        ];
        let levels = (0..=finest)
            .map(|g| {
                let cells = Cells {
                    bytes,
                    level: &geometry[g],
                    channels: tree.channels(),
                };
                let x = || Edges::new(&axes[0], g as u8, iw);
                let y = || Edges::new(&axes[1], g as u8, ih);
                Level {
                    rows: Strips::new(x(), y(), cells, true),
                    cols: Strips::new(x(), y(), cells, false),
                    uniform: shares[g],
                    geometry: geometry[g],
                }
            })
            .collect();
        Some(PrefixTables {
            uid: next_uid(),
            channels: ch,
            levels,
            own,
        })
    }

    /// Finest level with tables.
    #[inline]
    pub fn finest(&self) -> usize {
        self.levels.len() - 1
    }

    /// Where level `g`'s means are read, for `tree` (the tree these tables
    /// were built for).
    #[inline]
    pub(crate) fn cells<'a>(&'a self, tree: &'a Tree, g: usize) -> Cells<'a> {
        let bytes = match (&self.own, tree.dense()) {
            (Some(o), _) => o.bytes(),
            (None, Some(d)) => d.mean_bytes(),
            (None, None) => &[],
        };
        Cells {
            bytes,
            level: &self.levels[g].geometry,
            channels: self.channels as u8,
        }
    }

    /// The tables as a packed file's tables section (`docs/format.md`):
    /// the number of levels, the levels' uniform shares, then per level the
    /// rows' checkpoints and totals and the columns'.
    pub(crate) fn section_bytes(&self) -> Vec<u8> {
        let mut out = Vec::new();
        out.extend_from_slice(&(self.levels.len() as u32).to_le_bytes());
        out.extend_from_slice(&0u32.to_le_bytes());
        for l in &self.levels {
            out.extend_from_slice(&l.uniform.to_le_bytes());
        }
        for l in &self.levels {
            for st in [&l.rows, &l.cols] {
                st.write_blocked(&mut out);
                out.extend_from_slice(st.totals.bytes());
            }
        }
        out
    }

    /// The copied means of a record-layout tree's tabled levels (a packed
    /// file's table means section), `None` for a dense tree's tables.
    pub(crate) fn own_bytes(&self) -> Option<&[u8]> {
        self.own.as_ref().map(Storage::bytes)
    }

    /// Tables over `tree` from a packed file's tables section (and, for a
    /// record-layout tree, its table means section), every length checked
    /// against the grid; [`PrefixTables::validate`] checks the values.
    /// `block` is the file's strips per checkpoint block: [`BLOCK_STRIPS`]
    /// from version 3 on, 1 in version 2.
    pub(crate) fn from_section(
        tree: &Tree,
        section: Storage,
        own: Option<Storage>,
        block: usize,
    ) -> std::result::Result<PrefixTables, String> {
        debug_assert!(block.is_power_of_two());
        let b = section.bytes();
        if b.len() < 8 {
            return Err(format!("tables section of {} bytes", b.len()));
        }
        let n = u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize;
        if n == 0 || n > usize::from(tree.depth()) + 1 || b[4..8] != [0; 4] {
            return Err(format!(
                "tables for {n} levels, the tree has {}",
                usize::from(tree.depth()) + 1
            ));
        }
        let ch = usize::from(tree.channels());
        let (axes, geometry) = match tree.dense() {
            Some(d) => (d.axes().clone(), d.levels().to_vec()),
            None => Dense::geometry_for(tree.width(), tree.height()).map_err(|e| e.to_string())?,
        };
        let [iw, ih] = [
            1.0 / f64::from(tree.width()),
            1.0 / f64::from(tree.height()),
        ];
        let mut at = 8 + 8 * n;
        if b.len() < at {
            return Err("tables section truncated".into());
        }
        let mut levels = Vec::with_capacity(n);
        #[allow(clippy::needless_range_loop)] // g is also the level's number
        for g in 0..n {
            let uniform = f64_at(&b[8..], g);
            let mut fam = |rows: bool| -> std::result::Result<Strips, String> {
                let (x, y) = (
                    Edges::new(&axes[0], g as u8, iw),
                    Edges::new(&axes[1], g as u8, ih),
                );
                let (along, across) = if rows { (x, y) } else { (y, x) };
                let (na, nc) = (along.cells(), across.cells());
                let per_strip = na.div_ceil(CHECKPOINT);
                let cp_len = nc * per_strip * ch * 16;
                let tot_len = nc * ch * 16;
                if b.len() < at + cp_len + tot_len {
                    return Err(format!("tables section truncated at level {g}"));
                }
                let st = Strips {
                    along,
                    across,
                    rows,
                    per_strip,
                    block,
                    checkpoints: section.slice(at, cp_len),
                    totals: section.slice(at + cp_len, tot_len),
                    ch,
                };
                at += cp_len + tot_len;
                Ok(st)
            };
            let rows = fam(true)?;
            let cols = fam(false)?;
            levels.push(Level {
                rows,
                cols,
                uniform,
                geometry: geometry[g],
            });
        }
        if at != b.len() {
            return Err(format!(
                "tables section of {} bytes, {n} levels need {at}",
                b.len()
            ));
        }
        let want_own =
            (tree.dense().is_none()).then(|| geometry[n - 1].base_after() as usize * 4 * ch);
        match (&own, want_own) {
            (None, None) => {}
            (Some(o), Some(w)) if o.bytes().len() == w => {}
            (Some(o), Some(w)) => {
                return Err(format!(
                    "table means section of {} bytes, {n} levels need {w}",
                    o.bytes().len()
                ));
            }
            _ => return Err("table means section present exactly with the record layout".into()),
        }
        Ok(PrefixTables {
            uid: next_uid(),
            channels: ch,
            levels,
            own,
        })
    }

    /// Check that these tables hold exactly what [`PrefixTables::build`]
    /// computes for `tree` at the same levels: the uniform shares, the
    /// copied means of a record-layout tree, every checkpoint and total, bit
    /// for bit.
    ///
    /// The checkpoints and totals on up to `threads` threads (1: the
    /// calling thread alone), in bands of strips of about [`BAND_CELLS`]
    /// cells checked concurrently; the error is the one a single pass meets
    /// first (finest level last, rows before columns), whatever the thread
    /// count.
    pub(crate) fn validate(&self, tree: &Tree, threads: usize) -> std::result::Result<(), String> {
        let shares = uniform_shares(tree);
        for (g, l) in self.levels.iter().enumerate() {
            if l.uniform.to_bits() != shares[g].to_bits() {
                return Err(format!("level {g}'s uniform share disagrees with the tree"));
            }
        }
        if let Some(own) = &self.own {
            let geometry: Vec<dense::Level> = self.levels.iter().map(|l| l.geometry).collect();
            if own_cells(tree, &geometry, self.finest()).as_slice() != own.bytes() {
                return Err("table means disagree with the tree".into());
            }
        }
        // drop the means' mapped pages now and then (see `Dense::pace`)
        let since = dense::Pace::default();
        let pace = || match (&self.own, tree.dense()) {
            (Some(own), _) => own.release(),
            (None, Some(d)) => d.release_all(),
            (None, None) => {}
        };
        // Every level's rows, then its columns, each family in bands of
        // whole strips (a multiple of a checkpoint block where a band holds
        // one): the order of one pass, strip by strip.
        struct Band {
            g: usize,
            cols: bool,
            strips: std::ops::Range<usize>,
        }
        let mut bands = Vec::new();
        for (g, l) in self.levels.iter().enumerate() {
            for (cols, st) in [(false, &l.rows), (true, &l.cols)] {
                let mut per = (BAND_CELLS / st.along.cells()).max(1);
                if per >= BLOCK_STRIPS {
                    per -= per % BLOCK_STRIPS;
                }
                let n = st.across.cells();
                bands.extend((0..n).step_by(per).map(|r| Band {
                    g,
                    cols,
                    strips: r..(r + per).min(n),
                }));
            }
        }
        crate::texture::parallel::first_failure(
            threads,
            bands.len(),
            || (Vec::new(), Vec::new()),
            |b, scratch| {
                let Band { g, cols, strips } = &bands[b];
                let (g, l) = (*g, &self.levels[*g]);
                let (name, st) = if *cols {
                    ("column", &l.cols)
                } else {
                    ("row", &l.rows)
                };
                let last = strips.end == st.across.cells();
                if !st.matches(self.cells(tree, g), strips.clone(), &since, scratch, &pace) {
                    return Err(format!("level {g}'s {name} tables disagree with the means"));
                }
                // the family's last band (by one thread; others may still
                // fault a page back)
                if last {
                    st.checkpoints.release();
                    st.totals.release();
                }
                // and the level's means are done with too
                if last && *cols {
                    match (&self.own, tree.dense()) {
                        (Some(own), _) => {
                            let b = 4 * self.channels;
                            own.release_range(
                                l.geometry.base() as usize * b,
                                (l.geometry.base_after() - u64::from(l.geometry.base())) as usize
                                    * b,
                            );
                        }
                        (None, Some(d)) => d.release_level(g as u8),
                        (None, None) => {}
                    }
                }
                Ok(())
            },
        )
    }

    /// Drop mapped pages from the resident set (the next lookup faults back
    /// what it needs).
    pub(crate) fn release(&self) {
        if let Some(o) = &self.own {
            o.release();
        }
        for l in &self.levels {
            for st in [&l.rows, &l.cols] {
                st.checkpoints.release();
                st.totals.release();
            }
        }
    }

    /// Bytes held (the checkpoints, and for a record-layout tree the copied
    /// means).
    pub fn bytes(&self) -> usize {
        std::mem::size_of::<Self>()
            + self.own.as_ref().map_or(0, |o| o.bytes().len())
            + self
                .levels
                .iter()
                .map(|l| l.rows.bytes() + l.cols.bytes())
                .sum::<usize>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::texture::raster::{Texels, build_texture, build_tree};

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

    /// The dense layout's shares from its leaf bits are the tree walk's, to
    /// the bit: textures with uniform blocks of several sizes beside
    /// detail, power-of-two and irregular grids, one and three channels.
    #[test]
    fn leaf_bit_shares_are_the_walks() {
        for (w, h) in [
            (1, 1),
            (3, 70),
            (40, 37),
            (64, 16),
            (128, 128),
            (100, 1),
            (67, 129),
        ] {
            for ch in [1usize, 3] {
                let mut v = Vec::new();
                for y in 0..h {
                    for x in 0..w {
                        // 8x8 uniform blocks on the left, 2x2 in the middle,
                        // per-texel detail on the right
                        let a = if x < w / 3 {
                            ((x / 8 + y / 8) % 3) as f32 / 2.0
                        } else if x < 2 * w / 3 {
                            ((x / 2 * 5 + y / 2 * 3) % 7) as f32 / 6.0
                        } else {
                            ((x * 7 + y * 13) % 11) as f32 / 10.0
                        };
                        v.extend(std::iter::repeat_n(a, ch));
                    }
                }
                let texels = Texels::from_linear_premultiplied(v, w, h, ch as u32).unwrap();
                let texel = |x, y| texels.get(x, y);
                // the dense layout whatever its size (build_tree would pick
                // records for most of these)
                let d = Dense::build(w, h, ch as u8, texel, None).unwrap();
                let t = Tree::from_dense(ch as u8, w, h, d, crate::texture::tree::Source::Raster)
                    .unwrap();
                assert!(t.dense().is_some(), "{w}x{h}: the leaf-bit path");
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                let fast = uniform_shares(&t);
                let walked = walked_shares(&t);
                assert_eq!(
                    bits(&fast),
                    bits(&walked),
                    "{w}x{h}x{ch}: {fast:?} vs {walked:?}"
                );
                // and the record layout's walk
                let records = walked_shares(&t.to_records().unwrap());
                assert_eq!(bits(&fast), bits(&records), "{w}x{h}x{ch} records");
                assert!(
                    fast.iter().any(|&u| u > 0.0) || w * h < 64,
                    "{w}x{h}: {fast:?}"
                );
            }
        }
    }

    #[test]
    fn edges_cell_finds_the_half_open_cell() {
        // 5 cells at level 2: ranges [0,2), [2,3), [3,4), [4,5)
        let axis = &Dense::axes_for(5, 1)[0];
        let a = Edges::new(axis, 2, 0.2);
        assert!(!a.uniform);
        assert_eq!(a.edges.len(), 5);
        assert_eq!(a.cell(0.0), 0);
        assert_eq!(a.cell(0.39), 0);
        assert_eq!(a.cell(0.4), 1);
        assert_eq!(a.cell(0.61), 2);
        assert_eq!(a.cell(1.0), 3);
        let u = Edges::new(&Dense::axes_for(4, 1)[0], 2, 0.25);
        assert!(u.uniform);
        assert_eq!(u.cell(0.25), 1);
        assert_eq!(u.cell(0.2499999), 0);
    }

    /// The multiplication's cell (power-of-two grids unguarded) is the
    /// half-open search's for every `u`: at and next to every edge, out of
    /// `[0, 1]`, subnormal, infinite and NaN.
    #[test]
    fn uniform_cell_is_the_searched_cell() {
        use crate::yardstick::reference::SplitMix;
        let search = |e: &Edges, u: f64| {
            e.edges
                .partition_point(|x| *x <= u)
                .saturating_sub(1)
                .min(e.cells() - 1)
        };
        let mut rng = SplitMix(11);
        for n in [1u32, 2, 3, 5, 8, 12, 64, 1000, 1024, 16384] {
            let axis = &Dense::axes_for(n, 1)[0];
            for g in 0..=crate::texture::tree::depth_for(n, 1) {
                let e = Edges::new(axis, g, 1.0 / f64::from(n));
                let mut us = vec![
                    -1.0,
                    -0.0,
                    0.0,
                    5e-324,
                    1.0,
                    1.5,
                    f64::INFINITY,
                    f64::NEG_INFINITY,
                    f64::NAN,
                ];
                for x in &e.edges {
                    us.extend([*x, x.next_up(), x.next_down()]);
                }
                us.extend((0..1000).map(|_| rng.next_f64()));
                for u in us {
                    let want = if u.is_nan() { 0 } else { search(&e, u) };
                    assert_eq!(
                        e.cell(u),
                        want,
                        "n {n} level {g} uniform {} u {u:e}",
                        e.uniform
                    );
                }
            }
        }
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
            let got = lv.resolved().totals::<3>(r as usize).0[0];
            assert!((got - want).abs() < 1e-12, "row {r}: {got} vs {want}");
        }
    }

    /// Completing a checkpoint gives, bit for bit, the `F` and `G` of one
    /// accumulation along the whole strip, at every edge, for both
    /// families, irregular grids, dense and record trees.
    #[test]
    fn checkpoints_complete_to_every_edge_exactly() {
        // 137 rows: two whole blocks of strips and a part one
        for t in [tree(40, 37), tree(64, 16), tree(3, 70), tree(40, 137)] {
            for tree in [t.clone(), t.to_records().unwrap()] {
                let p = PrefixTables::build_with(&tree, usize::MAX, 2.0).unwrap();
                for g in 0..=p.finest() {
                    let cells = p.cells(&tree, g);
                    for st in [&p.levels[g].rows, &p.levels[g].cols] {
                        for r in 0..st.across.cells() {
                            let (mut f, mut gg) = ([0.0f64; 3], [0.0f64; 3]);
                            for j in 0..st.along.cells() {
                                let (fj, gj, v) = st.at_edge::<3>(cells, st.resolved(), r, j);
                                let end = (j / CHECKPOINT * CHECKPOINT + CHECKPOINT)
                                    .min(st.along.cells());
                                if 2 * (j % CHECKPOINT) <= end - j / CHECKPOINT * CHECKPOINT {
                                    // forward from a checkpoint: bit-identical
                                    assert_eq!((fj, gj), (f, gg), "level {g} strip {r} edge {j}");
                                } else {
                                    // backward from the next one: to f64 rounding
                                    let scale = st.resolved().totals::<3>(r).0[0].abs().max(1e-300);
                                    for k in 0..3 {
                                        assert!(
                                            (fj[k] - f[k]).abs() <= 1e-14 * scale
                                                && (gj[k] - gg[k]).abs() <= 1e-14 * scale,
                                            "level {g} strip {r} edge {j}: {fj:?} {f:?} {gj:?} {gg:?}"
                                        );
                                    }
                                    // keep the forward recurrence's own values
                                }
                                let w = st.along.edges[j + 1] - st.along.edges[j];
                                for k in 0..3 {
                                    gg[k] += f[k] * w + 0.5 * v[k] * w * w;
                                    f[k] += v[k] * w;
                                }
                            }
                            assert_eq!(st.resolved().totals::<3>(r), (f, gg));
                        }
                    }
                }
            }
        }
    }

    /// Every checkpoint of every strip has its own place, in blocks of
    /// [`BLOCK_STRIPS`] strips and in version 2's strip order alike, and
    /// strip-neighbours at one checkpoint are adjacent inside a block.
    #[test]
    fn checkpoint_places_are_a_permutation() {
        let t = tree(40, 137);
        let p = PrefixTables::build_with(&t, usize::MAX, 2.0).unwrap();
        let st = &p.levels[p.finest()].rows;
        assert!(st.across.cells() > 2 * BLOCK_STRIPS && st.per_strip > 1);
        for block in [1, BLOCK_STRIPS] {
            let n = st.across.cells() * st.per_strip;
            let mut seen = vec![false; n];
            for r in 0..st.across.cells() {
                for c in 0..st.per_strip {
                    let i = st.checkpoint_in(block, r, c) / st.ch;
                    assert!(!seen[i], "block {block}: strip {r} checkpoint {c}");
                    seen[i] = true;
                    if block > 1 && r % block != 0 {
                        assert_eq!(
                            st.checkpoint_in(block, r, c),
                            st.checkpoint_in(block, r - 1, c) + st.ch
                        );
                    }
                }
            }
            assert!(seen.iter().all(|s| *s));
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
        let t = build_texture(
            &Texels::from_linear_premultiplied(v, 64, 64, 1).unwrap(),
            None,
        )
        .unwrap();
        let u = uniform_shares(t.tree());
        assert_eq!(u, vec![0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0]);
        assert_eq!(
            PrefixTables::build(t.tree(), usize::MAX).unwrap().finest(),
            3
        );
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
}
