//! Prefix tables: per level, the prefix integrals of the level-`g` means
//! along every row and every column of the level's grid, which the outline
//! integrator ([`crate::lookup::outline`]) reads to integrate a strip in O(1).
//!
//! # What is stored
//! For level `g`, `f_g` is the texture replaced by its level-`g` means (a
//! piecewise-constant function on the level-`g` grid; uniform leaves above
//! `g` stand for all their level-`g` squares). Along row `r`,
//!
//! ```text
//! F_r(s) = ∫_0^s f_g(u, r) du          (the row prefix integral)
//! G_r(s) = ∫_0^s F_r(u) du              (its prefix integral)
//! ```
//!
//! and the same along every column (`s` and `t` swapped). Both are stored
//! at each level-`g` cell edge, per row and channel.
//!
//! # Space and units
//! **Tile units**: `s` from 0 to 1 across the unit texture, the colour in
//! linear premultiplied values. `F` at the right edge is the row's integral
//! `T` over one tile, `G` at most `T / 2`. The integrator continues them
//! over the tiled plane.
//!
//! # Memory
//! 32 bytes per cell and channel and level (`F` and `G` in f64, for rows
//! and for columns), about 4/3 of the finest level's share over all levels:
//! 45 MB for a 1024² grey texture, 134 MB for RGB. [`PrefixTables::build`]
//! includes levels from 0 down while they fit a byte limit
//! ([`DEFAULT_PREFIX_BYTES`] by default) and are not mostly covered by
//! uniform squares ([`MAX_UNIFORM_SHARE`]); lookups at finer levels use the
//! descent.
//!
//! The tables are built from a [`Tree`]'s records and know its grid; the
//! tree knows nothing of them: a [`crate::Texture`] holds the two together.

use crate::texture::tree::{Tree, split_point};

/// Default limit on the bytes of prefix tables built with a tree.
pub const DEFAULT_PREFIX_BYTES: usize = 256 << 20;

/// Cell edges of one axis at one level, in tile units, ascending from 0 to 1.
#[derive(Clone, Debug)]
pub(crate) struct Axis {
    pub(crate) edges: Vec<f64>,
    /// Edges are `j / n` (a power-of-two grid): the cell is found by one
    /// multiplication.
    pub(crate) uniform: bool,
    /// Narrowest cell.
    pub(crate) min_width: f64,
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
    pub(crate) fn cells(&self) -> usize {
        self.edges.len() - 1
    }

    /// The cell `j` with `edges[j] <= u < edges[j + 1]`, for `u` in `[0, 1]`
    /// (1 and anything beyond fall in the last cell, below 0 in the first).
    #[inline]
    pub(crate) fn cell(&self, u: f64) -> usize {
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
pub(crate) struct Strips {
    pub(crate) along: Axis,
    pub(crate) across: Axis,
    /// Blocks per strip group (`ceil((n_along + 1) / BLOCK)`).
    pub(crate) blocks: usize,
    /// `[F, G]` at edge `j` of the `along` axis in strip `r`, channel `c`,
    /// at [`Strips::index`].
    pub(crate) fg: Vec<[f64; 2]>,
    /// `[F, G]` at the strip's far end (one tile along), at `r * ch + c`.
    pub(crate) total: Vec<[f64; 2]>,
    pub(crate) ch: usize,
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
    pub(crate) fn index(&self, r: usize, j: usize) -> usize {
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
pub(crate) struct Level {
    pub(crate) rows: Strips,
    pub(crate) cols: Strips,
    /// Share of this level's cells that lie in uniform leaves of a coarser
    /// level (where the descent takes whole squares and the outline saves
    /// nothing).
    pub(crate) uniform: f64,
}

/// Prefix tables for levels `0..=finest` of one tree. Immutable, shared.
#[derive(Clone, Debug)]
pub struct PrefixTables {
    pub(crate) channels: usize,
    pub(crate) levels: Vec<Level>,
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
