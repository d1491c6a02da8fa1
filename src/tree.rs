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
//!   node array has no cycles.

use std::sync::Arc;

use crate::error::{Error, Result};
use crate::prefix::PrefixTables;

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

    /// Whether the node has no children (its colour is exact over it).
    #[inline]
    pub fn is_leaf(&self) -> bool {
        self.first_child == Self::LEAF
    }
}

/// Where the tree came from: kept for inspection and for the C ABI queries.
#[derive(Clone, Debug, PartialEq)]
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
    pub index: u32,
    pub level: u8,
    pub rect: CellRect,
}

/// An immutable texture tree. `Send + Sync`: share one across threads.
#[derive(Clone, Debug)]
pub struct Tree {
    channels: u8,
    width: u32,
    height: u32,
    /// `1/width`, `1/height`: cell edges are `x * inv` everywhere, so
    /// neighbouring squares share bit-identical edges.
    inv: [f64; 2],
    depth: u8,
    nodes: Vec<Node>,
    source: Source,
    /// Optional row prefix tables for the outline path of lookups.
    prefix: Option<Arc<PrefixTables>>,
}

impl Tree {
    /// Assemble a tree from its node array, checking every invariant the
    /// lookups rely on (so a bad builder or a bad file cannot cause a panic or
    /// an endless traversal later).
    pub fn from_parts(
        channels: u8,
        width: u32,
        height: u32,
        nodes: Vec<Node>,
        source: Source,
    ) -> Result<Self> {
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
        if nodes.is_empty() || nodes.len() > u32::MAX as usize {
            return Err(Error::InvalidArgument("node count out of range".into()));
        }
        let depth = depth_for(width, height);
        let tree = Tree {
            channels,
            width,
            height,
            inv: [1.0 / f64::from(width), 1.0 / f64::from(height)],
            depth,
            nodes,
            source,
            prefix: None,
        };
        tree.validate()?;
        Ok(tree)
    }

    fn validate(&self) -> Result<()> {
        // Walk from the root; every child block must lie after its parent and
        // inside the array, leaves with more than one cell are fine (uniform),
        // and nodes deeper than `depth` cannot exist (a one-cell node is a leaf).
        let n = self.nodes.len() as u64;
        let mut stack = vec![self.root()];
        let mut visited: u64 = 0;
        while let Some(node) = stack.pop() {
            visited += 1;
            if visited > n {
                return Err(Error::InvalidArgument("node graph is not a tree".into()));
            }
            let nd = self.nodes[node.index as usize];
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
            if first <= u64::from(node.index) || first + 4 > n {
                return Err(Error::InvalidArgument(format!(
                    "node {} has children out of range",
                    node.index
                )));
            }
            for (i, rect) in node.rect.split().into_iter().enumerate() {
                stack.push(NodeRef {
                    index: nd.first_child + i as u32,
                    level: node.level + 1,
                    rect,
                });
            }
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

    /// Number of stored nodes.
    #[inline]
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// Bytes this tree occupies in memory (node array, prefix tables and
    /// the struct).
    pub fn bytes(&self) -> usize {
        std::mem::size_of::<Self>()
            + self.nodes.len() * std::mem::size_of::<Node>()
            + self.prefix.as_ref().map_or(0, |p| p.bytes())
    }

    /// Attach row prefix tables ([`crate::prefix`]) for as many levels as
    /// fit in `max_bytes` (none if not even level 0 fits; `0` removes them).
    /// Lookups whose level has tables integrate along the outline.
    pub fn with_prefix_tables(mut self, max_bytes: usize) -> Tree {
        self.prefix = PrefixTables::build(&self, max_bytes).map(Arc::new);
        self
    }

    /// The attached prefix tables, if any.
    #[inline]
    pub fn prefix_tables(&self) -> Option<&PrefixTables> {
        self.prefix.as_deref()
    }

    /// The node array (depth-first, children in blocks of four).
    #[inline]
    pub fn nodes(&self) -> &[Node] {
        &self.nodes
    }

    #[inline]
    pub fn node(&self, index: u32) -> &Node {
        &self.nodes[index as usize]
    }

    /// Mean colour of the whole unit texture.
    #[inline]
    pub fn mean(&self) -> [f32; 4] {
        self.nodes[0].mean
    }

    #[inline]
    pub fn root(&self) -> NodeRef {
        NodeRef {
            index: 0,
            level: 0,
            rect: CellRect {
                x0: 0,
                y0: 0,
                x1: self.width,
                y1: self.height,
            },
        }
    }

    /// The four children of a mixed node, or `None` for a leaf.
    #[inline]
    pub fn children(&self, node: &NodeRef) -> Option<[NodeRef; 4]> {
        let nd = self.nodes[node.index as usize];
        if nd.is_leaf() {
            return None;
        }
        let r = node.rect.split();
        let l = node.level + 1;
        let f = nd.first_child;
        Some([
            NodeRef {
                index: f,
                level: l,
                rect: r[0],
            },
            NodeRef {
                index: f + 1,
                level: l,
                rect: r[1],
            },
            NodeRef {
                index: f + 2,
                level: l,
                rect: r[2],
            },
            NodeRef {
                index: f + 3,
                level: l,
                rect: r[3],
            },
        ])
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
        self.nodes[self.leaf_at(x, y).index as usize].mean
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
