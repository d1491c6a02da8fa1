//! The dense layout of a raster tree: every classification square of every
//! level stored in a per-level array, instead of one record per node.
//!
//! # What is stored
//! The squares are exactly those of the record layout ([`super::tree`]):
//! level `g`'s squares are the products of each axis's level-`g` cell
//! ranges (every range split at `lo + ceil(n/2)`, one-cell ranges not
//! split), so a square's rectangle, children and mean are the same in both
//! layouts. Per square the layout keeps
//! - its **mean** (`channels` f32, linear, premultiplied): for one-cell
//!   squares the texel, for larger ones the exact mean of its children,
//!   computed as the record builder does (f64 sums of the f32 child means,
//!   children in storage order) so the two layouts hold bit-identical means;
//! - a **leaf bit**: set for one-cell squares and for uniform squares (all
//!   non-empty children leaves of one colour). A uniform square's
//!   descendants are stored too, with its colour: lookups that stop at the
//!   leaf never read them, and the outline integrator, which reads level-`g`
//!   squares anywhere, finds the right value there.
//!
//! There are no child links: a square's children follow from its level
//! coordinates `(i, j)` (for power-of-two grids `2i, 2i+1`; otherwise from a
//! per-level table of where each range's children start).
//!
//! # Addressing
//! Level `g` (`nx x ny` squares) is cut into square **tiles** of `S = min(64,
//! 2^ceil(log2 max(nx, ny)))` squares on a side, stored one after another
//! (row of tiles by row of tiles), each tile into **blocks** of `b =
//! min(16, S)` squares on a side, row-major; inside a block, row-major. So a
//! run of up to `b` squares along a row is contiguous and one along a column
//! has stride `b`: the prefix-table integrator reads such runs
//! ([`crate::texture::prefix_tables::CHECKPOINT`] is `b / 2`). A tile is the
//! unit a texture cache pages in and out.
//!
//! # Memory
//! 4 bytes per square and channel (4/3 of the texel count over all levels,
//! plus padding to whole tiles), and one bit per square: 5.5 bytes per texel
//! for a grey texture against about 10.7 for the record layout (whose child
//! links and per-node records cost more than the means themselves).

use crate::error::{Error, Result};
use crate::texture::storage::Storage;
use crate::texture::tree::{CellRect, NodeRef, depth_for, split_point};

/// Side, in squares, of the blocks inside a tile (and the spacing of the
/// prefix tables' checkpoints).
pub const BLOCK: u32 = 16;
/// Side, in squares, of a tile.
pub const TILE: u32 = 64;

/// Validation passes over a mapped file drop its pages every this many
/// bytes read (see [`Dense::pace`]).
pub(crate) const PACE_BYTES: u64 = 32 << 20;

/// The bytes a validation pass has read since it last dropped a mapped
/// file's pages, counted by all the threads of the pass together: however
/// many read, the pages are dropped every [`PACE_BYTES`] read in all, so
/// the pass keeps about as much resident as one thread does.
#[derive(Debug, Default)]
pub(crate) struct Pace(std::sync::atomic::AtomicU64);

impl Pace {
    /// Count `bytes` more read; true (to one thread) once [`PACE_BYTES`]
    /// are counted, and the count starts again.
    pub(crate) fn read(&self, bytes: u64) -> bool {
        use std::sync::atomic::Ordering::Relaxed;
        // of the threads that see the count cross the limit, the one that
        // resets it drops the pages
        self.0.fetch_add(bytes, Relaxed) + bytes >= PACE_BYTES
            && self.0.swap(0, Relaxed) >= PACE_BYTES
    }
}

/// [`Dense::validate`] checks the texels for finite values in runs of this
/// many bytes of means, a run a chunk of work for one thread.
const TEXEL_RUN_BYTES: u64 = 4 << 20;

/// ... and a coarser level in bands of about this many squares (whole
/// rows, at least one), a band a chunk of work.
const BAND_SQUARES: u32 = 1 << 18;

/// Largest number of stored squares (flat indices are `u32`).
pub const MAX_SQUARES: u64 = u32::MAX as u64;

/// The cell ranges of one axis at every level.
#[derive(Clone, Debug)]
pub(crate) struct Axis {
    /// `2^depth == n` at every level's split: ranges are `[i 2^m, (i+1) 2^m)`
    /// with `m = depth - g`, children `2i, 2i+1`; no tables needed.
    regular: bool,
    depth: u8,
    /// Irregular axes: per level, the ranges' starts (`n_g + 1` entries, the
    /// last `n`) and where each range's children start at the next level.
    starts: Vec<Vec<u32>>,
    child: Vec<Vec<u32>>,
}

impl Axis {
    fn new(n: u32, depth: u8) -> Axis {
        let regular = n.is_power_of_two() && 1u32.checked_shl(u32::from(depth)) == Some(n);
        let mut starts = Vec::new();
        let mut child = Vec::new();
        if !regular {
            let mut ranges = vec![(0u32, n)];
            for _ in 0..=depth {
                let mut s: Vec<u32> = ranges.iter().map(|r| r.0).collect();
                s.push(n);
                starts.push(s);
                let mut next = Vec::with_capacity(ranges.len() * 2);
                let mut c = Vec::with_capacity(ranges.len());
                for &(lo, hi) in &ranges {
                    c.push(next.len() as u32);
                    let m = split_point(lo, hi);
                    next.push((lo, m));
                    if hi > m {
                        next.push((m, hi));
                    }
                }
                child.push(c);
                ranges = next;
            }
        }
        Axis {
            regular,
            depth,
            starts,
            child,
        }
    }

    /// Ranges at level `g`.
    #[inline]
    pub(crate) fn count(&self, g: u8) -> u32 {
        if self.regular {
            1 << g
        } else {
            self.starts[usize::from(g)].len() as u32 - 1
        }
    }

    /// Range `i` at level `g`: `[lo, hi)` in cells.
    #[inline]
    pub(crate) fn range(&self, g: u8, i: u32) -> (u32, u32) {
        if self.regular {
            let m = self.depth - g;
            (i << m, (i + 1) << m)
        } else {
            let s = &self.starts[usize::from(g)];
            (s[i as usize], s[i as usize + 1])
        }
    }

    /// The level-`g + 1` index of range `i`'s first child.
    #[inline]
    fn first_child(&self, g: u8, i: u32) -> u32 {
        if self.regular {
            2 * i
        } else {
            self.child[usize::from(g)][i as usize]
        }
    }

    fn bytes(&self) -> usize {
        (self.starts.iter().map(Vec::len).sum::<usize>()
            + self.child.iter().map(Vec::len).sum::<usize>())
            * 4
    }
}

/// Where one level's squares lie in the flat arrays.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Level {
    pub(crate) nx: u32,
    pub(crate) ny: u32,
    /// `log2` of the tile and block sides.
    tile_log: u32,
    block_log: u32,
    tiles_x: u32,
    tiles_y: u32,
    /// Flat index of the level's first square.
    base: u32,
}

impl Level {
    fn new(nx: u32, ny: u32, base: u64) -> Level {
        let side = nx.max(ny).next_power_of_two().min(TILE);
        let tile_log = side.trailing_zeros();
        let block_log = side.min(BLOCK).trailing_zeros();
        Level {
            nx,
            ny,
            tile_log,
            block_log,
            tiles_x: nx.div_ceil(side),
            tiles_y: ny.div_ceil(side),
            base: base as u32,
        }
    }

    /// Flat index of the level's first square.
    #[inline]
    pub(crate) fn base(&self) -> u32 {
        self.base
    }

    /// Flat index one past the level's last stored square.
    #[inline]
    pub(crate) fn base_after(&self) -> u64 {
        u64::from(self.base) + self.stored()
    }

    /// Squares stored for this level (whole tiles).
    fn stored(&self) -> u64 {
        (u64::from(self.tiles_x) * u64::from(self.tiles_y)) << (2 * self.tile_log)
    }

    /// Flat index of square `(i, j)` (column, row) of this level.
    #[inline]
    pub(crate) fn index(&self, i: u32, j: u32) -> u32 {
        let (tl, bl) = (self.tile_log, self.block_log);
        let tmask = (1 << tl) - 1;
        let bmask = (1 << bl) - 1;
        let tile = (j >> tl) * self.tiles_x + (i >> tl);
        let block = (((j & tmask) >> bl) << (tl - bl)) | ((i & tmask) >> bl);
        self.base + (tile << (2 * tl)) + (block << (2 * bl)) + ((j & bmask) << bl) + (i & bmask)
    }

    /// The square `(i, j)` stored `r` places after the level's first
    /// ([`Level::index`] inverted; padding squares come out past `nx` or
    /// `ny`).
    pub(crate) fn square_of(&self, r: u32) -> (u32, u32) {
        let (tl, bl) = (self.tile_log, self.block_log);
        let (tile, in_tile) = (r >> (2 * tl), r & ((1 << (2 * tl)) - 1));
        let (block, in_block) = (in_tile >> (2 * bl), in_tile & ((1 << (2 * bl)) - 1));
        let (tx, ty) = (tile % self.tiles_x, tile / self.tiles_x);
        let (bx, by) = (block & ((1 << (tl - bl)) - 1), block >> (tl - bl));
        let (ix, iy) = (in_block & ((1 << bl) - 1), in_block >> bl);
        ((tx << tl) + (bx << bl) + ix, (ty << tl) + (by << bl) + iy)
    }

    /// Side of the blocks (the stride of a column run).
    #[inline]
    pub(crate) fn block(&self) -> u32 {
        1 << self.block_log
    }
}

/// The dense layout of one raster grid. See the module docs.
#[derive(Clone, Debug)]
pub(crate) struct Dense {
    channels: u8,
    depth: u8,
    axes: [Axis; 2],
    levels: Vec<Level>,
    squares: u32,
    /// `channels` little-endian f32 per flat index.
    means: Storage,
    /// One bit per flat index (bit `k % 8` of byte `k / 8`): leaf.
    leaves: Storage,
}

impl Dense {
    /// The axes and levels of a `width x height` grid in this layout (for
    /// tables over a record-layout tree); an error past [`MAX_SQUARES`].
    pub(crate) fn geometry_for(width: u32, height: u32) -> Result<([Axis; 2], Vec<Level>)> {
        Self::geometry(width, height).map(|(a, l, _)| (a, l))
    }

    /// The cell ranges of a `width x height` grid's two axes at every level.
    pub(crate) fn axes_for(width: u32, height: u32) -> [Axis; 2] {
        let depth = depth_for(width, height);
        [Axis::new(width, depth), Axis::new(height, depth)]
    }

    /// The geometry of a `width x height` grid: its axes and levels, and the
    /// number of squares stored (an error past [`MAX_SQUARES`]).
    fn geometry(width: u32, height: u32) -> Result<([Axis; 2], Vec<Level>, u32)> {
        let depth = depth_for(width, height);
        let axes = [Axis::new(width, depth), Axis::new(height, depth)];
        let mut levels = Vec::with_capacity(usize::from(depth) + 1);
        let mut total = 0u64;
        for g in 0..=depth {
            let l = Level::new(axes[0].count(g), axes[1].count(g), total);
            total += l.stored();
            if total > MAX_SQUARES {
                return Err(Error::InvalidTexels(format!(
                    "{width} x {height} needs more than 2^32 squares in the dense layout"
                )));
            }
            levels.push(l);
        }
        Ok((axes, levels, total as u32))
    }

    /// Build from texels: `texel(x, y)` is cell `(x, y)`'s linear,
    /// premultiplied colour (unused channels 0). `progress` gets the share of
    /// the finest level filled.
    pub(crate) fn build(
        width: u32,
        height: u32,
        channels: u8,
        texel: impl Fn(u32, u32) -> [f32; 4],
        mut progress: Option<crate::texture::raster::Progress<'_>>,
    ) -> Result<Dense> {
        let (axes, levels, squares) = Self::geometry(width, height)?;
        let depth = (levels.len() - 1) as u8;
        let ch = usize::from(channels);
        let mut means = vec![0.0f32; squares as usize * ch];
        let mut leaves = vec![0u8; (squares as usize).div_ceil(8)];
        let set_leaf = |leaves: &mut Vec<u8>, k: u32| leaves[(k / 8) as usize] |= 1 << (k % 8);
        let fine = levels[usize::from(depth)];
        for y in 0..height {
            if y % 256 == 0
                && let Some(p) = progress.as_deref_mut()
                && !p(f64::from(y) / f64::from(height))
            {
                return Err(Error::Cancelled);
            }
            for x in 0..width {
                let k = fine.index(x, y);
                let v = texel(x, y);
                means[k as usize * ch..(k as usize + 1) * ch].copy_from_slice(&v[..ch]);
                set_leaf(&mut leaves, k);
            }
        }
        // coarser levels from their children, as the record builder does
        for g in (0..depth).rev() {
            let lv = levels[usize::from(g)];
            for j in 0..lv.ny {
                for i in 0..lv.nx {
                    let (mean, leaf) = square(&axes, &levels, g, i, j, ch, |k| {
                        let mut m = [0.0f32; 4];
                        m[..ch].copy_from_slice(&means[k as usize * ch..(k as usize + 1) * ch]);
                        (m, leaf_bit(&leaves, k))
                    });
                    let k = lv.index(i, j);
                    means[k as usize * ch..(k as usize + 1) * ch].copy_from_slice(&mean[..ch]);
                    if leaf {
                        set_leaf(&mut leaves, k);
                    }
                }
            }
        }
        if let Some(p) = progress {
            p(1.0);
        }
        let bytes: Vec<u8> = means.iter().flat_map(|v| v.to_le_bytes()).collect();
        Ok(Dense {
            channels,
            depth,
            axes,
            levels,
            squares,
            means: Storage::Owned(bytes),
            leaves: Storage::Owned(leaves),
        })
    }

    /// The layout of a `width x height` grid over stored `means` and
    /// `leaves` (as [`Dense::mean_bytes`] and [`Dense::leaf_bytes`] give
    /// them), their lengths checked; [`Dense::validate`] checks the content.
    pub(crate) fn from_parts(
        width: u32,
        height: u32,
        channels: u8,
        means: Storage,
        leaves: Storage,
    ) -> std::result::Result<Dense, String> {
        let (axes, levels, squares) = Self::geometry(width, height).map_err(|e| e.to_string())?;
        let (want_m, want_l) = Self::lengths(squares, channels);
        let (got_m, got_l) = (means.bytes().len(), leaves.bytes().len());
        if (got_m, got_l) != (want_m, want_l) {
            return Err(format!(
                "dense arrays of {got_m} and {got_l} bytes, the {width} x {height} grid \
                 needs {want_m} and {want_l}"
            ));
        }
        Ok(Dense {
            channels,
            depth: (levels.len() - 1) as u8,
            axes,
            levels,
            squares,
            means,
            leaves,
        })
    }

    /// Bytes of the means and of the leaf bits for `squares` squares.
    pub(crate) fn lengths(squares: u32, channels: u8) -> (usize, usize) {
        (
            squares as usize * 4 * usize::from(channels),
            (squares as usize).div_ceil(8),
        )
    }

    /// Bytes the means and leaf bits of a `width x height` grid take.
    pub(crate) fn lengths_for(
        width: u32,
        height: u32,
        channels: u8,
    ) -> std::result::Result<(usize, usize), String> {
        let (_, _, squares) = Self::geometry(width, height).map_err(|e| e.to_string())?;
        Ok(Self::lengths(squares, channels))
    }

    /// Check that the arrays hold exactly what [`Dense::build`] makes from
    /// their finest level: finite texels, every coarser square's mean and
    /// leaf bit as computed from its children, padding squares zero. Reads
    /// every square about twice (as itself, then as a child), finest level
    /// first, releasing mapped pages level by level as they are done with.
    ///
    /// On up to `threads` threads (1: the calling thread alone): the texels
    /// in runs of [`TEXEL_RUN_BYTES`] and the coarser levels in bands of
    /// rows, checked concurrently; the error is the one a single pass
    /// meets first, whatever the thread count.
    pub(crate) fn validate(&self, threads: usize) -> std::result::Result<(), String> {
        match self.channels {
            1 => self.validate_for::<1>(threads),
            2 => self.validate_for::<2>(threads),
            3 => self.validate_for::<3>(threads),
            4 => self.validate_for::<4>(threads),
            c => Err(format!("{c} channels (1 to 4 are stored)")),
        }
    }

    /// [`Dense::validate`] for exactly `CH` channels (the reads unrolled).
    fn validate_for<const CH: usize>(&self, threads: usize) -> std::result::Result<(), String> {
        let depth = self.depth;
        let (bytes, bits) = (self.means.bytes(), self.leaves.bytes());
        let read = |k: u32| {
            let mut m = [0.0f32; 4];
            m[..CH].copy_from_slice(&means::<CH>(bytes, k));
            (m, leaf_bit(bits, k))
        };
        let read_since = Pace::default();
        // the last byte's bits past the last square are zero
        if !self.squares.is_multiple_of(8) {
            let last = bits[(self.squares / 8) as usize];
            if last >> (self.squares % 8) != 0 {
                return Err("leaf bits past the last square are not zero".into());
            }
        }
        // padding (the stored squares of a level's whole tiles past its real
        // ones: `index` maps the padded grid one-to-one onto the level's
        // range) is zero (a level pads less than a tile's width of rows and
        // columns: one thread)
        for (g, l) in self.levels.iter().enumerate() {
            let side = 1u32 << l.tile_log;
            let (px, py) = (l.tiles_x * side, l.tiles_y * side);
            for j in 0..py {
                self.pace(&read_since, u64::from(px));
                let from = if j < l.ny { l.nx } else { 0 };
                for i in from..px {
                    let k = l.index(i, j);
                    if read(k) != ([0.0; 4], false) {
                        return Err(format!("level {g} padding square ({i}, {j}) is not zero"));
                    }
                }
            }
        }
        // The texels, in storage order: with the padding zero, every texel
        // is finite and a leaf exactly when the level's whole range is
        // finite and holds `nx ny` leaf bits. Only on failure is the level
        // walked again, row by row (one thread), to name the first bad
        // texel.
        let fine = self.levels[usize::from(depth)];
        let (lo, hi) = (u64::from(fine.base), fine.base_after());
        let run = (TEXEL_RUN_BYTES / (4 * CH as u64)).max(1);
        let finite = crate::texture::parallel::first_failure(
            threads,
            (hi - lo).div_ceil(run) as usize,
            || (),
            |r, _| {
                let k = lo + r as u64 * run;
                let end = (k + run).min(hi);
                let finite = bytes[k as usize * 4 * CH..end as usize * 4 * CH]
                    .chunks_exact(4)
                    .all(|w| f32::from_le_bytes([w[0], w[1], w[2], w[3]]).is_finite());
                self.pace(&read_since, end - k);
                if finite { Ok(()) } else { Err(()) }
            },
        )
        .is_ok();
        if !finite || count_bits(bits, lo, hi) != u64::from(fine.nx) * u64::from(fine.ny) {
            for j in 0..fine.ny {
                self.pace(&read_since, u64::from(fine.nx));
                for i in 0..fine.nx {
                    let (m, leaf) = read(fine.index(i, j));
                    if !leaf {
                        return Err(format!("texel ({i}, {j}) is not a leaf"));
                    }
                    if m[..CH].iter().any(|v| !v.is_finite()) {
                        return Err(format!("texel ({i}, {j}) is not finite"));
                    }
                }
            }
            // unreachable with the padding checked, but never accept
            return Err("the texels' level disagrees with its leaf bits".into());
        }
        // The coarser levels, finest first, each in bands of rows: the
        // order of one pass, row by row, a level after the finer one (a
        // level reads its children's stored means, not their checks, so
        // bands of any levels may run at once).
        let mut bands: Vec<(u8, u32, u32)> = Vec::new();
        for g in (0..depth).rev() {
            let lv = self.levels[usize::from(g)];
            let rows = (BAND_SQUARES / lv.nx).max(1);
            bands.extend(
                (0..lv.ny)
                    .step_by(rows as usize)
                    .map(|j| (g, j, (j + rows).min(lv.ny))),
            );
        }
        crate::texture::parallel::first_failure(
            threads,
            bands.len(),
            || (),
            |b, _| {
                let (g, j0, j1) = bands[b];
                self.check_band::<CH>(g, j0..j1, &read_since)?;
                // the level's last band: its children's level is done with
                // (by one thread; others may still fault a page back)
                if j1 == self.levels[usize::from(g)].ny {
                    self.release_level(g + 1);
                }
                Ok::<(), String>(())
            },
        )?;
        self.release_level(0);
        Ok(())
    }

    /// Check rows `rows` of level `g < depth` against their children:
    /// every square finite, its mean and leaf bit what [`square`] computes,
    /// the first failure in row order named. `since` counts the bytes read
    /// by the pass (see [`Dense::pace`]).
    // Out of line and on its own so that the compiler inlines `square`'s
    // reads into the loop as it does in one function, not in a closure.
    #[inline(never)]
    fn check_band<const CH: usize>(
        &self,
        g: u8,
        rows: std::ops::Range<u32>,
        since: &Pace,
    ) -> std::result::Result<(), String> {
        let (bytes, bits) = (self.means.bytes(), self.leaves.bytes());
        let read = |k: u32| {
            let mut m = [0.0f32; 4];
            m[..CH].copy_from_slice(&means::<CH>(bytes, k));
            (m, leaf_bit(bits, k))
        };
        let lv = self.levels[usize::from(g)];
        for j in rows {
            // a square reads up to 4 children
            self.pace(since, 5 * u64::from(lv.nx));
            for i in 0..lv.nx {
                let want = square(&self.axes, &self.levels, g, i, j, CH, read);
                let got = read(lv.index(i, j));
                if got.0.iter().any(|v| !v.is_finite()) {
                    return Err(format!("level {g} square ({i}, {j}) is not finite"));
                }
                if got.0.map(f32::to_bits) != want.0.map(f32::to_bits) || got.1 != want.1 {
                    return Err(format!(
                        "level {g} square ({i}, {j}) disagrees with its children"
                    ));
                }
            }
        }
        Ok(())
    }

    /// Count `squares` more squares read by a validation pass and, every
    /// [`PACE_BYTES`] of means its threads read in all, drop all mapped
    /// pages: a pass over a file of any size, on any number of threads,
    /// keeps about that much resident (pages still needed, by this thread
    /// or another, fault back in from the page cache).
    pub(crate) fn pace(&self, since: &Pace, squares: u64) {
        if since.read(squares * 4 * u64::from(self.channels)) {
            self.release_all();
        }
    }

    /// Per level `0..depth` (the texels' level, all leaves, left out), the
    /// texels the level's leaf squares cover. A square is a leaf only if
    /// every child is a leaf of one mean ([`square`], which validation
    /// holds a file to), so a leaf's squares at every finer level are
    /// leaves too: this is also the area of the leaves at that level or
    /// coarser, what [`crate::texture::prefix_tables::uniform_shares`]
    /// gathers. Reads the leaf bits only, a byte at a time (a detailed
    /// texture's are nearly all zero above the texels).
    pub(crate) fn leaf_cells_above_texels(&self) -> Vec<u64> {
        let bits = self.leaves.bytes();
        let mut since = 0u64;
        let depth = usize::from(self.depth);
        let mut out = Vec::with_capacity(depth);
        for (g, l) in self.levels.iter().enumerate().take(depth) {
            let (lo, hi) = (u64::from(l.base), l.base_after());
            let mut cells = 0u64;
            let mut byte = lo / 8;
            while byte * 8 < hi {
                let mut b = u32::from(bits[byte as usize]);
                // the byte's bits inside [lo, hi)
                let start = byte * 8;
                if start < lo {
                    b &= !((1 << (lo - start)) - 1);
                }
                if hi - start < 8 {
                    b &= (1 << (hi - start)) - 1;
                }
                while b != 0 {
                    let k = start + u64::from(b.trailing_zeros());
                    b &= b - 1;
                    let (i, j) = l.square_of((k - lo) as u32);
                    // padding is never a leaf in a valid layout; skip it
                    if i < l.nx && j < l.ny {
                        let (x0, x1) = self.axes[0].range(g as u8, i);
                        let (y0, y1) = self.axes[1].range(g as u8, j);
                        cells += u64::from(x1 - x0) * u64::from(y1 - y0);
                    }
                }
                byte += 1;
                // a mapped file's leaf pages dropped as the scan goes
                since += 1;
                if since >= PACE_BYTES {
                    since = 0;
                    self.leaves.release();
                }
            }
            out.push(cells);
        }
        out
    }

    /// Drop all mapped pages from the resident set.
    pub(crate) fn release_all(&self) {
        self.means.release();
        self.leaves.release();
    }

    /// Drop level `g`'s mapped pages from the resident set.
    pub(crate) fn release_level(&self, g: u8) {
        let l = self.levels[usize::from(g)];
        let ch = 4 * usize::from(self.channels);
        let (a, b) = (l.base as usize, l.base_after() as usize);
        self.means.release_range(a * ch, (b - a) * ch);
        self.leaves.release_range(a / 8, (b - a).div_ceil(8));
    }

    /// The leaf bits (bit `k % 8` of byte `k / 8`).
    #[inline]
    pub(crate) fn leaf_bytes(&self) -> &[u8] {
        self.leaves.bytes()
    }

    /// Squares stored (over all levels, padding to whole tiles included).
    #[inline]
    pub(crate) fn squares(&self) -> u32 {
        self.squares
    }

    /// The levels' geometry, coarsest first.
    #[inline]
    pub(crate) fn levels(&self) -> &[Level] {
        &self.levels
    }

    /// The axis geometry: `[s, t]`.
    #[inline]
    pub(crate) fn axes(&self) -> &[Axis; 2] {
        &self.axes
    }

    /// Bytes held: means, leaf bits and the axis tables.
    pub(crate) fn bytes(&self) -> usize {
        self.means.bytes().len()
            + self.leaves.bytes().len()
            + self.axes[0].bytes()
            + self.axes[1].bytes()
    }

    /// Whether the arrays are read in place from a memory map.
    pub(crate) fn is_mapped(&self) -> bool {
        matches!(self.means, Storage::Mapped(_))
    }

    /// Whether flat square `k` is a leaf (one cell, or uniform).
    #[inline]
    pub(crate) fn is_leaf(&self, k: u32) -> bool {
        leaf_bit(self.leaves.bytes(), k)
    }

    /// The mean of flat square `k` (unused channels 0).
    #[inline]
    pub(crate) fn mean(&self, k: u32) -> [f32; 4] {
        mean_at(self.means.bytes(), self.channels, k)
    }

    /// The little-endian f32 means, `channels` per flat index.
    #[inline]
    pub(crate) fn mean_bytes(&self) -> &[u8] {
        self.means.bytes()
    }

    /// The root square.
    pub(crate) fn root(&self, width: u32, height: u32) -> NodeRef {
        NodeRef {
            index: self.levels[0].index(0, 0),
            level: 0,
            rect: CellRect {
                x0: 0,
                y0: 0,
                x1: width,
                y1: height,
            },
            at: [0, 0],
        }
    }

    /// The four children of `node` (`None` for a leaf), as
    /// [`super::tree::Tree::children`] returns them: storage order, the high
    /// half of a one-cell axis empty (its index is its sibling's).
    #[inline]
    pub(crate) fn children(&self, node: &NodeRef) -> Option<[NodeRef; 4]> {
        if node.level >= self.depth || self.is_leaf(node.index) {
            return None;
        }
        let g = node.level;
        let next = &self.levels[usize::from(g) + 1];
        let r = node.rect.split();
        let cx = self.axes[0].first_child(g, node.at[0]);
        let cy = self.axes[1].first_child(g, node.at[1]);
        let hx = cx + u32::from(r[1].x1 > r[1].x0);
        let hy = cy + u32::from(r[2].y1 > r[2].y0);
        let at = [[cx, cy], [hx, cy], [cx, hy], [hx, hy]];
        Some(std::array::from_fn(|q| NodeRef {
            index: next.index(at[q][0], at[q][1]),
            level: g + 1,
            rect: r[q],
            at: at[q],
        }))
    }

    /// Flat index of the finest square holding cell `(x, y)`.
    #[inline]
    pub(crate) fn cell_index(&self, x: u32, y: u32) -> u32 {
        self.levels[usize::from(self.depth)].index(x, y)
    }
}

/// The mean and leaf bit of square `(i, j)` of level `g < depth`, from its
/// children at level `g + 1` (`child(k)` gives a flat square's mean and
/// leaf bit): what the record builder computes for the same rectangle. A
/// one-cell square is its one child; a square whose non-empty children are
/// leaves of one colour is a uniform leaf of that colour; any other holds
/// the area-weighted f64 mean of its children, children in storage order.
fn square(
    axes: &[Axis; 2],
    levels: &[Level],
    g: u8,
    i: u32,
    j: u32,
    ch: usize,
    child: impl Fn(u32) -> ([f32; 4], bool),
) -> ([f32; 4], bool) {
    let next = levels[usize::from(g) + 1];
    if axes[0].regular && axes[1].regular {
        // A square power-of-two grid: four children of `4^(depth - g - 1)`
        // cells each, `(2i, 2j)` and its right neighbour at the start of a
        // block row (blocks at level `g + 1 >= 1` are at least 2 wide and
        // start at even columns and rows), the other two a block row on.
        let k = next.index(2 * i, 2 * j);
        let b = next.block();
        let w = (1u64 << (2 * u32::from(axes[0].depth - g - 1))) as f64;
        return combine(
            [k, k + 1, k + b, k + b + 1].map(|k| (child(k), w)),
            4.0 * w,
            ch,
        );
    }
    let (x0, x1) = axes[0].range(g, i);
    let (y0, y1) = axes[1].range(g, j);
    let (cx, cy) = (axes[0].first_child(g, i), axes[1].first_child(g, j));
    let rect = CellRect { x0, y0, x1, y1 };
    if rect.cells() == 1 {
        return (child(next.index(cx, cy)).0, true);
    }
    let quads = rect.split();
    // empty children (an odd range's second half) weigh 0 and are skipped
    let kids = std::array::from_fn(|q| {
        let c = quads[q];
        if c.is_empty() {
            (([0.0; 4], true), 0.0)
        } else {
            let k = next.index(cx + (q & 1) as u32, cy + (q >> 1) as u32);
            (child(k), c.cells() as f64)
        }
    });
    combine(kids, rect.cells() as f64, ch)
}

/// A square from its four children in storage order, `(mean, leaf)` and
/// cell count each (0: no such child, left out): a uniform leaf if every
/// child there is a leaf of one colour, else the cell-weighted f64 mean
/// over `cells`, rounded to f32 once.
#[inline(always)]
fn combine(kids: [(([f32; 4], bool), f64); 4], cells: f64, ch: usize) -> ([f32; 4], bool) {
    let mut sum = [0.0f64; 4];
    let mut uniform: Option<[f32; 4]> = None;
    let mut all_uniform = true;
    for ((m, leaf), w) in kids {
        if w == 0.0 {
            continue;
        }
        for (s, v) in sum.iter_mut().zip(m) {
            *s += w * f64::from(v);
        }
        match (leaf, uniform) {
            (false, _) => all_uniform = false,
            (true, None) => uniform = Some(m),
            (true, Some(u)) => all_uniform &= u == m,
        }
    }
    match uniform {
        Some(u) if all_uniform => (u, true),
        _ => {
            let mut m = [0.0f32; 4];
            for (d, s) in m.iter_mut().zip(sum).take(ch) {
                *d = (s / cells) as f32;
            }
            (m, false)
        }
    }
}

/// Leaf bit `k` of `bits`: bit `k % 8` of byte `k / 8`.
#[inline(always)]
fn leaf_bit(bits: &[u8], k: u32) -> bool {
    bits[(k / 8) as usize] & (1 << (k % 8)) != 0
}

/// The set bits of `bits` (bit `k % 8` of byte `k / 8`) at indices
/// `lo..hi`.
fn count_bits(bits: &[u8], lo: u64, hi: u64) -> u64 {
    if lo >= hi {
        return 0;
    }
    let (first, last) = ((lo / 8) as usize, ((hi - 1) / 8) as usize);
    // the end bytes masked to the range's bits
    let head = 0xffu8 << (lo % 8);
    let tail = 0xffu8 >> (7 - (hi - 1) % 8);
    if first == last {
        return u64::from((bits[first] & head & tail).count_ones());
    }
    let mid = &bits[first + 1..last];
    let (words, rest) = mid.split_at(mid.len() / 8 * 8);
    let whole: u64 = words
        .chunks_exact(8)
        .map(|w| u64::from(u64::from_le_bytes(std::array::from_fn(|i| w[i])).count_ones()))
        .sum::<u64>()
        + rest.iter().map(|b| u64::from(b.count_ones())).sum::<u64>();
    u64::from((bits[first] & head).count_ones())
        + whole
        + u64::from((bits[last] & tail).count_ones())
}

/// The mean of flat square `k` in little-endian f32 `bytes` of `channels`
/// values per square.
#[inline]
pub(crate) fn mean_at(bytes: &[u8], channels: u8, k: u32) -> [f32; 4] {
    let ch = usize::from(channels);
    let at = k as usize * 4 * ch;
    let mut m = [0.0f32; 4];
    for (c, v) in m.iter_mut().take(ch).enumerate() {
        let w = &bytes[at + 4 * c..at + 4 * c + 4];
        *v = f32::from_le_bytes([w[0], w[1], w[2], w[3]]);
    }
    m
}

/// [`mean_at`] for exactly `CH` channels: one bounds check, the loop
/// unrolled.
#[inline(always)]
pub(crate) fn means<const CH: usize>(bytes: &[u8], k: u32) -> [f32; CH] {
    let at = k as usize * 4 * CH;
    let b = &bytes[at..at + 4 * CH];
    std::array::from_fn(|c| {
        f32::from_le_bytes([b[4 * c], b[4 * c + 1], b[4 * c + 2], b[4 * c + 3]])
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `square_of` inverts `index` on every stored square, padding
    /// included, for grids smaller than, equal to and larger than a tile.
    #[test]
    fn square_of_inverts_index() {
        for (w, h) in [
            (1, 1),
            (3, 5),
            (16, 16),
            (17, 9),
            (100, 37),
            (TILE + 3, 2 * TILE + 1),
        ] {
            let (_, levels, _) = Dense::geometry(w, h).unwrap();
            for l in &levels {
                let side = 1u32 << l.tile_log;
                for j in 0..l.tiles_y * side {
                    for i in 0..l.tiles_x * side {
                        let r = l.index(i, j) - l.base;
                        assert_eq!(l.square_of(r), (i, j), "{w}x{h} level {}x{}", l.nx, l.ny);
                    }
                }
                assert_eq!(
                    u64::from(l.index(l.tiles_x * side - 1, l.tiles_y * side - 1)) + 1,
                    l.base_after()
                );
            }
        }
    }

    #[test]
    fn irregular_axes_follow_the_split_rule() {
        for n in 1..70u32 {
            let d = depth_for(n, 1);
            let a = Axis::new(n, d);
            for g in 0..=d {
                let mut covered = 0;
                for i in 0..a.count(g) {
                    let (lo, hi) = a.range(g, i);
                    assert_eq!(lo, covered, "n {n} level {g}");
                    assert!(hi > lo);
                    covered = hi;
                    if g < d {
                        let c = a.first_child(g, i);
                        let m = split_point(lo, hi);
                        assert_eq!(a.range(g + 1, c), (lo, m));
                        if hi > m {
                            assert_eq!(a.range(g + 1, c + 1), (m, hi));
                        }
                    }
                }
                assert_eq!(covered, n);
            }
            assert_eq!(a.count(d), n);
        }
    }

    #[test]
    fn flat_indices_are_distinct_and_in_range() {
        for (w, h) in [(1, 1), (3, 1), (13, 7), (64, 64), (100, 37), (300, 300)] {
            let (_, levels, total) = Dense::geometry(w, h).unwrap();
            let mut seen = vec![false; total as usize];
            for l in &levels {
                for j in 0..l.ny {
                    for i in 0..l.nx {
                        let k = l.index(i, j) as usize;
                        assert!(!seen[k], "{w}x{h}: {i},{j} twice");
                        seen[k] = true;
                    }
                }
                // a run along a row is contiguous inside a block
                if l.nx >= 2 {
                    assert_eq!(l.index(1, 0), l.index(0, 0) + 1);
                }
                if l.ny >= 2 {
                    assert_eq!(l.index(0, 1), l.index(0, 0) + l.block());
                }
            }
        }
    }

    /// The dense layout holds exactly the record builder's squares: the
    /// records made from it equal the record builder's byte for byte, on
    /// regular and irregular grids, detailed and uniform textures, every
    /// channel count.
    #[test]
    fn dense_records_equal_the_record_builder() {
        use crate::texture::raster::build_records_from_fn;
        use crate::texture::tree::{Source, Tree};
        type Texel = fn(u32, u32, u32) -> f32;
        let kinds: [(&str, Texel); 3] = [
            ("noise", |x, y, c| {
                ((x * 7 + y * 13 + c * 5) % 11) as f32 / 10.0
            }),
            ("blocks", |x, y, _| ((x / 4 + y / 4) % 2) as f32),
            ("flat", |_, _, _| 0.25),
        ];
        for (w, h) in [
            (1, 1),
            (2, 1),
            (3, 5),
            (16, 16),
            (37, 23),
            (64, 1),
            (130, 70),
            // regular past a block and a tile: the square fast path
            (128, 128),
        ] {
            for ch in 1..=4u8 {
                for (name, f) in kinds {
                    let texel = |x: u32, y: u32| {
                        let mut v = [0.0f32; 4];
                        for (c, t) in v.iter_mut().take(usize::from(ch)).enumerate() {
                            *t = f(x, y, c as u32);
                        }
                        v
                    };
                    let d = Dense::build(w, h, ch, texel, None).unwrap();
                    let dense = Tree::from_dense(ch, w, h, d, Source::Raster).unwrap();
                    let records = build_records_from_fn(w, h, ch, texel, None).unwrap();
                    let converted = dense.to_records().unwrap();
                    assert_eq!(
                        converted.records(),
                        records.records(),
                        "{name} {w}x{h}x{ch}"
                    );
                    assert_eq!(dense.record_count(), records.node_count(), "{name}");
                    for y in 0..h {
                        for x in 0..w {
                            assert_eq!(dense.cell(x, y), records.cell(x, y));
                        }
                    }
                    assert_eq!(dense.mean(), records.mean());
                }
            }
        }
    }

    /// `count_bits` counts exactly the set bits in `lo..hi`: every range of
    /// a pseudo-random 40-byte array, byte-aligned or not, and empty ones.
    #[test]
    fn count_bits_counts_the_range() {
        let bits: Vec<u8> = (0..40u32).map(|i| (i * 151 + 7) as u8 ^ 0x5a).collect();
        let bit = |k: u64| bits[(k / 8) as usize] & (1 << (k % 8)) != 0;
        let n = 8 * bits.len() as u64;
        for lo in 0..n {
            for hi in lo..=n.min(lo + 140) {
                let want = (lo..hi).filter(|&k| bit(k)).count() as u64;
                assert_eq!(count_bits(&bits, lo, hi), want, "{lo}..{hi}");
            }
        }
        assert_eq!(count_bits(&bits, 9, 3), 0);
    }

    /// Validation accepts what `build` makes and, for a texel made NaN or
    /// a texel's leaf bit cleared anywhere in the finest level (padded or
    /// not, one to four channels), names that texel.
    #[test]
    fn validation_names_the_bad_texel() {
        for (w, h) in [(1, 1), (5, 3), (60, 60), (64, 64), (130, 70)] {
            for ch in 1..=4u8 {
                let texel = |x: u32, y: u32| {
                    let mut v = [0.0f32; 4];
                    for (c, t) in v.iter_mut().take(usize::from(ch)).enumerate() {
                        *t = ((x * 7 + y * 13 + c as u32 * 5) % 11) as f32 / 10.0;
                    }
                    v
                };
                let d = Dense::build(w, h, ch, texel, None).unwrap();
                for threads in [1, 3] {
                    assert_eq!(d.validate(threads), Ok(()), "{w}x{h}x{ch}");
                }
                let fine = d.levels[usize::from(d.depth)];
                let (means, leaves) = (d.mean_bytes().to_vec(), d.leaf_bytes().to_vec());
                for (x, y) in [(0, 0), (w - 1, h - 1), (w / 2, h / 3)] {
                    let k = fine.index(x, y) as usize;
                    let c = (x + y) as usize % usize::from(ch);
                    let mut bad = means.clone();
                    let at = (k * usize::from(ch) + c) * 4;
                    bad[at..at + 4].copy_from_slice(&f32::INFINITY.to_le_bytes());
                    let mut cleared = leaves.clone();
                    cleared[k / 8] &= !(1 << (k % 8));
                    for threads in [1, 3] {
                        let e = Dense::from_parts(
                            w,
                            h,
                            ch,
                            Storage::Owned(bad.clone()),
                            Storage::Owned(leaves.clone()),
                        )
                        .unwrap()
                        .validate(threads);
                        assert_eq!(e, Err(format!("texel ({x}, {y}) is not finite")), "{w}x{h}");
                        let e = Dense::from_parts(
                            w,
                            h,
                            ch,
                            Storage::Owned(means.clone()),
                            Storage::Owned(cleared.clone()),
                        )
                        .unwrap()
                        .validate(threads);
                        assert_eq!(e, Err(format!("texel ({x}, {y}) is not a leaf")), "{w}x{h}");
                    }
                }
            }
        }
    }

    /// Squares changed at several levels and places: every thread count
    /// reports the one a single pass meets first (finest level first, row
    /// by row), and with it gone the next one.
    #[test]
    fn validation_reports_the_first_failure_whatever_the_threads() {
        let (w, h) = (300, 200);
        let texel = |x: u32, y: u32| [((x * 7 + y * 13) % 11) as f32 / 10.0, 0.0, 0.0, 0.0];
        let d = Dense::build(w, h, 1, texel, None).unwrap();
        let depth = d.depth;
        // (level, i, j), in the order one pass checks them
        let mut places = vec![
            (depth - 1, 3, 2),
            (depth - 1, 140, 90),
            (depth - 3, 30, 20),
            (2, 1, 3),
            (0, 0, 0),
        ];
        while !places.is_empty() {
            let mut bad = d.mean_bytes().to_vec();
            for &(g, i, j) in &places {
                let k = d.levels[usize::from(g)].index(i, j) as usize;
                let v = f32::from_le_bytes(bad[4 * k..4 * k + 4].try_into().unwrap());
                bad[4 * k..4 * k + 4].copy_from_slice(&(v + 0.25).to_le_bytes());
            }
            let (g, i, j) = places[0];
            let want = Err(format!(
                "level {g} square ({i}, {j}) disagrees with its children"
            ));
            for threads in [1, 2, 4, 7] {
                let e = Dense::from_parts(
                    w,
                    h,
                    1,
                    Storage::Owned(bad.clone()),
                    Storage::Owned(d.leaf_bytes().to_vec()),
                )
                .unwrap()
                .validate(threads);
                assert_eq!(e, want, "threads {threads}, {places:?}");
            }
            places.remove(0);
        }
    }
}
