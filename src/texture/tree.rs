//! The texture tree: "classification squares" over one unit texture.
//!
//! # Space and layout
//! A tree covers one unit texture, the square `[0,1)^2` in texture
//! coordinates `(s, t)` (OpenImageIO's convention: `s` to the right, `t`
//! down, `(0, 0)` the upper-left corner of the image). At full depth the square
//! is cut into a **grid** of `width x height` cells; for a raster texture the
//! cells are its texels (cell `(0, 0)` is the first row of the file and covers
//! `s in [0, 1/W)`, `t in [0, 1/H)`), for a vector texture the grid is
//! `2^depth x 2^depth`.
//!
//! Every node covers a rectangle of whole grid cells. The root covers the whole
//! grid; a node is split at the middle of each axis (`mid = lo + ceil(n/2)`),
//! giving four children in the order (low s, low t), (high s, low t),
//! (low s, high t), (high s, high t). When an axis is one cell wide it is not
//! split and the "high" children on that axis are empty (zero area; they are
//! stored but never contribute). For a power-of-two square grid these are
//! exactly the dyadic squares of the method: a node of level `k` has side
//! `2^-k`. For other sizes a level-`k` node has sides within one cell of
//! `2^-k`, so the level arithmetic of formula (9) still holds, and every node
//! stays cell-aligned, which is what makes integrals over cell-aligned
//! rectangles exact.
//!
//! # Node contents (invariants)
//! - `mean` is the exact mean colour over the node's rectangle: linear light,
//!   alpha premultiplied, `channels` values used (the rest are 0).
//! - A node without children is a **leaf**: its colour is exact over its whole
//!   rectangle. That is either a **uniform** square (one colour covers it) or a
//!   node at full depth (one grid cell), whose texture is, by definition of the
//!   box reconstruction, constant over the cell.
//! - A node with children (**mixed**) has its four children stored
//!   consecutively at `first_child .. first_child + 4`, always after it, so the
//!   node array has no cycles. Blocks are allocated in canonical depth-first
//!   order (the root's block is at 1; walking depth-first, child 0 first,
//!   each mixed node takes the next free block), so every subtree is one
//!   contiguous range and every node is reached exactly once.
//!
//! # Storage
//! Nodes are stored as compact little-endian records ([`record_size`]
//! bytes: `first_child`, then `channels` means), in memory or in place in a
//! memory-mapped packed file (`docs/format.md`); [`Tree::node`] returns a
//! [`Node`] by value from either.

use crate::error::{Error, Result};
use crate::texture::dense::Dense;
use crate::texture::storage::Storage;

fn check_shape(channels: u8, width: u32, height: u32) -> Result<()> {
    if !(1..=4).contains(&channels) {
        return Err(Error::InvalidArgument(format!(
            "channels must be 1 to 4, got {channels}"
        )));
    }
    if width == 0 || height == 0 || width > MAX_GRID_SIDE || height > MAX_GRID_SIDE {
        return Err(Error::InvalidArgument(format!(
            "grid {width} x {height} outside 1..={MAX_GRID_SIDE}"
        )));
    }
    Ok(())
}

/// Largest grid side accepted (2^24 cells), so grid coordinates and node
/// indices fit comfortably in `u32` and depth in `u8`.
pub const MAX_GRID_SIDE: u32 = 1 << 24;

/// One stored square. See the module docs for the invariants.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct Node {
    /// Mean colour over the node: linear, premultiplied alpha.
    pub mean: [f32; 4],
    /// Index of the first of four consecutive children, or [`Node::LEAF`].
    pub first_child: u32,
}

impl Node {
    /// Marker for "no children": the root is node 0, so no child can be 0.
    pub const LEAF: u32 = 0;
    /// A dense tree's marker for "has children" (found by
    /// [`Tree::children`], not by index).
    pub const MIXED: u32 = u32::MAX;

    /// Whether the node has no children (its colour is exact over it).
    #[inline]
    pub fn is_leaf(&self) -> bool {
        self.first_child == Self::LEAF
    }
}

/// Where the tree came from: kept for inspection and for the C ABI queries.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    /// A raster image of `width x height` texels.
    Raster,
    /// Filled vector shapes, sampled exactly down to `2^-depth`.
    Vector,
}

/// A node's rectangle in grid cells: `x0..x1` columns (s), `y0..y1` rows (t).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CellRect {
    pub x0: u32,
    pub y0: u32,
    pub x1: u32,
    pub y1: u32,
}

impl CellRect {
    /// Number of grid cells covered.
    #[inline]
    pub fn cells(&self) -> u64 {
        u64::from(self.x1 - self.x0) * u64::from(self.y1 - self.y0)
    }

    #[inline]
    pub fn is_empty(&self) -> bool {
        self.x0 >= self.x1 || self.y0 >= self.y1
    }

    /// The four children of this rectangle, in storage order.
    #[inline]
    pub fn split(&self) -> [CellRect; 4] {
        let mx = split_point(self.x0, self.x1);
        let my = split_point(self.y0, self.y1);
        [
            CellRect {
                x0: self.x0,
                y0: self.y0,
                x1: mx,
                y1: my,
            },
            CellRect {
                x0: mx,
                y0: self.y0,
                x1: self.x1,
                y1: my,
            },
            CellRect {
                x0: self.x0,
                y0: my,
                x1: mx,
                y1: self.y1,
            },
            CellRect {
                x0: mx,
                y0: my,
                x1: self.x1,
                y1: self.y1,
            },
        ]
    }
}

/// Where a range of cells `lo..hi` is split: `lo + ceil(n/2)`; a range of one
/// cell is not split (its high half is empty).
#[inline]
pub fn split_point(lo: u32, hi: u32) -> u32 {
    let n = hi - lo;
    if n <= 1 { hi } else { lo + n.div_ceil(2) }
}

/// Levels needed until every node is one cell: `ceil(log2(max(w, h)))`.
pub fn depth_for(width: u32, height: u32) -> u8 {
    let n = width.max(height).max(1);
    (32 - (n - 1).leading_zeros()) as u8
}

/// A node reached during a traversal: its index, level and rectangle.
#[derive(Clone, Copy, Debug)]
pub struct NodeRef {
    /// The square's index in its tree's layout (a record, or a flat dense
    /// index): pass it back to [`Tree::node`].
    pub index: u32,
    pub level: u8,
    pub rect: CellRect,
    /// Dense layout: the square's column and row among its level's squares
    /// (unused by the record layout).
    pub(crate) at: [u32; 2],
}

/// Bytes of one stored node record for `channels` channels: the child index
/// then the mean, each a little-endian 32-bit word (see `docs/format.md`).
#[inline]
pub const fn record_size(channels: u8) -> usize {
    4 * (channels as usize + 1)
}

/// Compact node records being assembled by a builder, in the exact layout of
/// a packed file's node array: per node, `first_child` (u32) then
/// `channels` means (f32), little-endian. Unused channels are not stored.
#[derive(Clone, Debug)]
pub struct NodeArray {
    channels: u8,
    bytes: Vec<u8>,
}

impl NodeArray {
    /// An empty array for `channels` (1 to 4) channels.
    pub fn new(channels: u8) -> Self {
        NodeArray {
            channels: channels.clamp(1, 4),
            bytes: Vec::new(),
        }
    }

    /// Number of nodes stored.
    #[inline]
    pub fn len(&self) -> usize {
        self.bytes.len() / record_size(self.channels)
    }

    #[inline]
    pub fn is_empty(&self) -> bool {
        self.bytes.is_empty()
    }

    /// Append a node (only its first `channels` means are kept).
    #[inline]
    pub fn push(&mut self, node: Node) {
        let at = self.bytes.len();
        self.bytes.resize(at + record_size(self.channels), 0);
        self.set(at / record_size(self.channels), node);
    }

    /// Overwrite node `index` (which must exist).
    #[inline]
    pub fn set(&mut self, index: usize, node: Node) {
        let r = record_size(self.channels);
        let rec = &mut self.bytes[index * r..(index + 1) * r];
        let (child, mean) = rec.split_at_mut(4);
        child.copy_from_slice(&node.first_child.to_le_bytes());
        for (w, m) in mean.chunks_exact_mut(4).zip(node.mean) {
            w.copy_from_slice(&m.to_le_bytes());
        }
    }

    /// Drop every node from `len` on.
    #[inline]
    pub fn truncate(&mut self, len: usize) {
        self.bytes.truncate(len * record_size(self.channels));
    }
}

/// How often (in nodes visited) validation reports progress, so a packed
/// file's loader can drop the pages already checked from the resident set.
pub(crate) const VALIDATE_CHECKPOINT: u64 = 1 << 22;

/// An immutable texture tree. `Send + Sync`: share one across threads.
///
/// Two layouts hold the same squares behind one traversal API ([`Tree::root`],
/// [`Tree::children`], [`Tree::node`]):
/// - **records**: one compact record per node (`channels` floats and a child
///   index, [`record_size`] bytes), in memory or in place in a memory map;
///   small where uniform squares are many (a checker: a few hundred nodes)
///   and the only layout for vector trees, whose grids reach 2^20 a side;
/// - **dense** ([`crate::texture::dense`]): every square of every level in
///   per-level arrays, no links; half the bytes of records for detailed
///   raster textures, and what the prefix tables read in O(1).
///
/// What lookups attach to a tree (prefix tables) lives beside it, in a
/// [`crate::Texture`].
#[derive(Clone, Debug)]
pub struct Tree {
    channels: u8,
    width: u32,
    height: u32,
    /// `1/width`, `1/height`: cell edges are `x * inv` everywhere, so
    /// neighbouring squares share bit-identical edges.
    inv: [f64; 2],
    depth: u8,
    layout: Layout,
    source: Source,
}

/// How a tree's squares are stored.
#[derive(Clone, Debug)]
pub(crate) enum Layout {
    /// One record per node, depth-first, children in blocks of four.
    Records { count: usize, storage: Storage },
    /// Every square of every level, in per-level arrays.
    Dense(Box<Dense>),
}

impl Tree {
    /// Assemble a tree from its node array, checking every invariant the
    /// lookups rely on (so a bad builder or a bad file cannot cause a panic or
    /// an endless traversal later). Means beyond `channels` are dropped.
    pub fn from_parts(
        channels: u8,
        width: u32,
        height: u32,
        nodes: Vec<Node>,
        source: Source,
    ) -> Result<Self> {
        check_shape(channels, width, height)?;
        let mut array = NodeArray::new(channels);
        array
            .bytes
            .reserve_exact(nodes.len() * record_size(channels));
        for n in nodes {
            array.push(n);
        }
        Self::from_array(width, height, array, source)
    }

    /// Assemble a tree from compact records built by [`NodeArray`],
    /// validating as [`Tree::from_parts`] does.
    pub fn from_array(width: u32, height: u32, nodes: NodeArray, source: Source) -> Result<Self> {
        Self::from_storage(
            nodes.channels,
            width,
            height,
            Storage::Owned(nodes.bytes),
            source,
            &mut |_| {},
        )
    }

    /// A tree over a dense layout built for a `width x height` grid.
    pub(crate) fn from_dense(
        channels: u8,
        width: u32,
        height: u32,
        dense: Dense,
        source: Source,
    ) -> Result<Self> {
        check_shape(channels, width, height)?;
        Ok(Tree {
            channels,
            width,
            height,
            inv: [1.0 / f64::from(width), 1.0 / f64::from(height)],
            depth: depth_for(width, height),
            layout: Layout::Dense(Box::new(dense)),
            source,
        })
    }

    /// Assemble and validate. `checkpoint` is called every
    /// [`VALIDATE_CHECKPOINT`] nodes visited (the packed loader uses it to
    /// release checked pages).
    pub(crate) fn from_storage(
        channels: u8,
        width: u32,
        height: u32,
        storage: Storage,
        source: Source,
        checkpoint: &mut dyn FnMut(u64),
    ) -> Result<Self> {
        check_shape(channels, width, height)?;
        let len = storage.bytes().len();
        let r = record_size(channels);
        if !len.is_multiple_of(r) {
            return Err(Error::InvalidArgument(format!(
                "node bytes {len} not a multiple of the record size {r}"
            )));
        }
        let count = len / r;
        if count == 0 || count > u32::MAX as usize {
            return Err(Error::InvalidArgument(format!(
                "node count {count} out of range 1..=2^32-1"
            )));
        }
        let depth = depth_for(width, height);
        let tree = Tree {
            channels,
            width,
            height,
            inv: [1.0 / f64::from(width), 1.0 / f64::from(height)],
            depth,
            layout: Layout::Records { count, storage },
            source,
        };
        tree.validate(checkpoint)?;
        Ok(tree)
    }

    fn validate(&self, checkpoint: &mut dyn FnMut(u64)) -> Result<()> {
        // Walk depth-first in storage order (children pushed in reverse so
        // child 0 is visited first), which is the order the builders allocate
        // child blocks in: every mixed node's block must be the next one
        // allocated. That one rule gives children after parents (no cycles),
        // every offset in bounds, every node reached exactly once and the
        // count consistent. Also: means finite, a one-cell or empty node is a
        // leaf (so no level exceeds `depth`). The stack holds at most
        // 3 * depth + 4 entries, whatever the file claims.
        let n = self.node_count() as u64;
        let mut next: u64 = 1;
        let mut stack = vec![self.root()];
        let mut visited: u64 = 0;
        while let Some(node) = stack.pop() {
            visited += 1;
            if visited.is_multiple_of(VALIDATE_CHECKPOINT) {
                checkpoint(visited);
            }
            let nd = self.node(node.index);
            if nd.mean.iter().any(|v| !v.is_finite()) {
                return Err(Error::InvalidArgument(format!(
                    "node {} has a non-finite mean",
                    node.index
                )));
            }
            if nd.is_leaf() {
                continue;
            }
            if node.rect.cells() <= 1 {
                return Err(Error::InvalidArgument(format!(
                    "node {} is one cell but has children",
                    node.index
                )));
            }
            let first = u64::from(nd.first_child);
            if first != next || first + 4 > n {
                return Err(Error::InvalidArgument(format!(
                    "node {} has children at {first}, expected {next} of {n} \
                     (blocks follow their parents depth-first, inside the array)",
                    node.index
                )));
            }
            next += 4;
            for (i, rect) in node.rect.split().into_iter().enumerate().rev() {
                stack.push(NodeRef {
                    index: nd.first_child + i as u32,
                    level: node.level + 1,
                    rect,
                    at: [0, 0],
                });
            }
        }
        if next != n {
            return Err(Error::InvalidArgument(format!(
                "{n} nodes stored but the tree uses {next}"
            )));
        }
        Ok(())
    }

    /// Channels used in every colour (1 grey, 2 grey+alpha, 3 RGB, 4 RGBA).
    #[inline]
    pub fn channels(&self) -> u8 {
        self.channels
    }

    /// Whether the last channel is (premultiplied) alpha.
    #[inline]
    pub fn has_alpha(&self) -> bool {
        self.channels == 2 || self.channels == 4
    }

    /// Grid width in cells (texels for a raster tree).
    #[inline]
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Grid height in cells.
    #[inline]
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Full depth: the level at which every node is one cell.
    #[inline]
    pub fn depth(&self) -> u8 {
        self.depth
    }

    /// Raster or vector origin.
    #[inline]
    pub fn source(&self) -> &Source {
        &self.source
    }

    /// Number of stored squares: records, or the dense layout's squares
    /// (every level, padding to whole tiles included).
    #[inline]
    pub fn node_count(&self) -> usize {
        match &self.layout {
            Layout::Records { count, .. } => *count,
            Layout::Dense(d) => d.squares() as usize,
        }
    }

    /// Bytes this tree occupies in memory: its squares (for a mapped tree
    /// the mapped range's, resident only where touched) and the struct.
    pub fn bytes(&self) -> usize {
        std::mem::size_of::<Self>()
            + match &self.layout {
                Layout::Records { storage, .. } => storage.bytes().len(),
                Layout::Dense(d) => d.bytes(),
            }
    }

    /// Whether the squares are read in place from a memory map.
    pub fn is_mapped(&self) -> bool {
        match &self.layout {
            Layout::Records { storage, .. } => matches!(storage, Storage::Mapped(_)),
            Layout::Dense(d) => d.is_mapped(),
        }
    }

    /// Whether the tree uses the dense layout ([`crate::texture::dense`]).
    #[inline]
    pub fn is_dense(&self) -> bool {
        matches!(self.layout, Layout::Dense(_))
    }

    /// The dense layout, if the tree has it.
    #[inline]
    pub(crate) fn dense(&self) -> Option<&Dense> {
        match &self.layout {
            Layout::Dense(d) => Some(d),
            Layout::Records { .. } => None,
        }
    }

    /// The node records in packed-file layout ([`record_size`] bytes each,
    /// little-endian), depth-first with children in blocks of four; `None`
    /// for the dense layout.
    #[inline]
    pub fn records(&self) -> Option<&[u8]> {
        match &self.layout {
            Layout::Records { storage, .. } => Some(storage.bytes()),
            Layout::Dense(_) => None,
        }
    }

    /// Every stored node by value, in storage order (records: depth-first;
    /// dense: flat index order, padding squares included).
    pub fn nodes(&self) -> impl ExactSizeIterator<Item = Node> + '_ {
        (0..self.node_count() as u32).map(|i| self.node(i))
    }

    /// Node `index` by value (means beyond `channels` are 0); for the dense
    /// layout `first_child` is [`Node::LEAF`] or [`Node::MIXED`], children
    /// come from [`Tree::children`]. Panics if `index >= node_count()`:
    /// indices come from this tree's own [`NodeRef`]s.
    #[inline]
    pub fn node(&self, index: u32) -> Node {
        match &self.layout {
            Layout::Records { storage, .. } => {
                let r = record_size(self.channels);
                let at = index as usize * r;
                let rec = &storage.bytes()[at..at + r];
                let (child, means) = rec.split_at(4);
                let mut mean = [0.0f32; 4];
                for (m, w) in mean.iter_mut().zip(means.chunks_exact(4)) {
                    *m = f32::from_le_bytes([w[0], w[1], w[2], w[3]]);
                }
                Node {
                    mean,
                    first_child: u32::from_le_bytes([child[0], child[1], child[2], child[3]]),
                }
            }
            Layout::Dense(d) => Node {
                mean: d.mean(index),
                first_child: if d.is_leaf(index) {
                    Node::LEAF
                } else {
                    Node::MIXED
                },
            },
        }
    }

    /// Mean colour of the whole unit texture.
    #[inline]
    pub fn mean(&self) -> [f32; 4] {
        self.node(self.root().index).mean
    }

    #[inline]
    pub fn root(&self) -> NodeRef {
        match &self.layout {
            Layout::Dense(d) => d.root(self.width, self.height),
            Layout::Records { .. } => NodeRef {
                index: 0,
                level: 0,
                rect: CellRect {
                    x0: 0,
                    y0: 0,
                    x1: self.width,
                    y1: self.height,
                },
                at: [0, 0],
            },
        }
    }

    /// The four children of a mixed node, or `None` for a leaf.
    #[inline]
    pub fn children(&self, node: &NodeRef) -> Option<[NodeRef; 4]> {
        let storage = match &self.layout {
            Layout::Dense(d) => return d.children(node),
            Layout::Records { storage, .. } => storage,
        };
        let at = node.index as usize * record_size(self.channels);
        let w = &storage.bytes()[at..at + 4];
        let f = u32::from_le_bytes([w[0], w[1], w[2], w[3]]);
        if f == Node::LEAF {
            return None;
        }
        let r = node.rect.split();
        let l = node.level + 1;
        Some(std::array::from_fn(|q| NodeRef {
            index: f + q as u32,
            level: l,
            rect: r[q],
            at: [0, 0],
        }))
    }

    /// The node rectangle in unit-texture coordinates `[s0, s1) x [t0, t1)`.
    #[inline]
    pub fn unit_rect(&self, rect: &CellRect) -> [f64; 4] {
        let [iw, ih] = self.inv;
        [
            f64::from(rect.x0) * iw,
            f64::from(rect.y0) * ih,
            f64::from(rect.x1) * iw,
            f64::from(rect.y1) * ih,
        ]
    }

    /// The leaf covering grid cell `(x, y)` (clamped into the grid).
    pub fn leaf_at(&self, x: u32, y: u32) -> NodeRef {
        let x = x.min(self.width - 1);
        let y = y.min(self.height - 1);
        let mut node = self.root();
        while let Some(children) = self.children(&node) {
            let r = children[0].rect;
            let i = usize::from(x >= r.x1) + 2 * usize::from(y >= r.y1);
            node = children[i];
        }
        node
    }

    /// Colour of grid cell `(x, y)` under box reconstruction.
    #[inline]
    pub fn cell(&self, x: u32, y: u32) -> [f32; 4] {
        if let Layout::Dense(d) = &self.layout {
            let x = x.min(self.width - 1);
            let y = y.min(self.height - 1);
            return d.mean(d.cell_index(x, y));
        }
        self.node(self.leaf_at(x, y).index).mean
    }

    /// Colour at unit-texture point `(s, t)` in `[0,1)^2` (nearest cell).
    pub fn point(&self, s: f64, t: f64) -> [f32; 4] {
        let x = (s * f64::from(self.width))
            .floor()
            .clamp(0.0, f64::from(self.width - 1));
        let y = (t * f64::from(self.height))
            .floor()
            .clamp(0.0, f64::from(self.height - 1));
        self.cell(x as u32, y as u32)
    }

    /// The same squares in the record layout: this tree's records (cloned)
    /// or, from the dense layout, the records the record builder makes for
    /// the same texels, byte for byte.
    pub fn to_records(&self) -> Result<Tree> {
        if let Layout::Records { .. } = self.layout {
            return Ok(self.clone());
        }
        let mut out = NodeArray::new(self.channels);
        out.push(self.node(self.root().index));
        self.emit_records(&self.root(), 0, &mut out)?;
        Tree::from_array(self.width, self.height, out, self.source)
    }

    /// Append `node`'s children (already stored at `at`) depth-first: each
    /// mixed node takes the next free block of four before its children
    /// are visited, as the record builder allocates them.
    fn emit_records(&self, node: &NodeRef, at: usize, out: &mut NodeArray) -> Result<()> {
        let Some(children) = self.children(node) else {
            return Ok(());
        };
        let base = out.len();
        if base + 4 > u32::MAX as usize {
            return Err(Error::InvalidArgument(
                "tree exceeds 2^32 nodes in the record layout".into(),
            ));
        }
        let mut me = self.node(node.index);
        me.first_child = base as u32;
        out.set(at, me);
        for c in &children {
            out.push(if c.rect.is_empty() {
                Node {
                    mean: [0.0; 4],
                    first_child: Node::LEAF,
                }
            } else {
                Node {
                    first_child: Node::LEAF,
                    ..self.node(c.index)
                }
            });
        }
        for (q, c) in children.iter().enumerate() {
            if !c.rect.is_empty() {
                self.emit_records(c, base + q, out)?;
            }
        }
        Ok(())
    }

    /// Nodes the record layout needs for this tree (its node count if it
    /// has that layout).
    pub fn record_count(&self) -> usize {
        if let Layout::Records { count, .. } = self.layout {
            return count;
        }
        let mut count = 1;
        let mut stack = vec![self.root()];
        while let Some(n) = stack.pop() {
            if let Some(c) = self.children(&n) {
                count += 4;
                stack.extend(c.into_iter().filter(|c| !c.rect.is_empty()));
            }
        }
        count
    }

    /// Count of leaves (uniform squares plus full-depth cells).
    pub fn leaf_count(&self) -> usize {
        let mut count = 0;
        let mut stack = vec![self.root()];
        while let Some(n) = stack.pop() {
            match self.children(&n) {
                None => count += usize::from(!n.rect.is_empty()),
                Some(c) => stack.extend(c),
            }
        }
        count
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn depth_matches_ceil_log2() {
        assert_eq!(depth_for(1, 1), 0);
        assert_eq!(depth_for(2, 1), 1);
        assert_eq!(depth_for(3, 3), 2);
        assert_eq!(depth_for(1024, 1024), 10);
        assert_eq!(depth_for(1025, 7), 11);
    }

    #[test]
    fn split_reaches_single_cells_in_depth_levels() {
        for n in 1..70u32 {
            let d = depth_for(n, 1);
            let mut ranges = vec![(0u32, n)];
            for _ in 0..d {
                ranges = ranges
                    .into_iter()
                    .flat_map(|(lo, hi)| {
                        let m = split_point(lo, hi);
                        [(lo, m), (m, hi)]
                    })
                    .filter(|(lo, hi)| hi > lo)
                    .collect();
            }
            assert!(ranges.iter().all(|(lo, hi)| hi - lo == 1), "n = {n}");
            assert_eq!(ranges.len() as u32, n);
        }
    }

    #[test]
    fn from_parts_rejects_bad_child_offsets() {
        let leaf = Node {
            mean: [0.5, 0.0, 0.0, 0.0],
            first_child: Node::LEAF,
        };
        let bad = Node {
            mean: [0.5, 0.0, 0.0, 0.0],
            first_child: 7,
        };
        assert!(
            Tree::from_parts(1, 2, 2, vec![bad, leaf, leaf, leaf, leaf], Source::Raster).is_err()
        );
        let ok = Node {
            first_child: 1,
            ..bad
        };
        let t =
            Tree::from_parts(1, 2, 2, vec![ok, leaf, leaf, leaf, leaf], Source::Raster).unwrap();
        assert_eq!(t.leaf_count(), 4);
        // a one-cell node cannot have children
        let deep = Node {
            first_child: 5,
            ..bad
        };
        let mut nodes = vec![ok, deep, leaf, leaf, leaf];
        nodes.extend([leaf; 4]);
        assert!(Tree::from_parts(1, 2, 2, nodes, Source::Raster).is_err());
        // a child block that does not lie after its parent
        let back = Node {
            first_child: 1,
            ..bad
        };
        let mut nodes = vec![ok, back, leaf, leaf, leaf];
        nodes.extend([leaf; 4]);
        assert!(Tree::from_parts(1, 4, 4, nodes, Source::Raster).is_err());
        let nan = Node {
            mean: [f32::NAN, 0.0, 0.0, 0.0],
            first_child: Node::LEAF,
        };
        assert!(Tree::from_parts(1, 1, 1, vec![nan], Source::Raster).is_err());
        assert!(Tree::from_parts(5, 1, 1, vec![leaf], Source::Raster).is_err());
    }
}
