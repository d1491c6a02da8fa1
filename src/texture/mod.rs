//! Textures: the classification-square tree format, the tables lookups
//! attach to it, the builders that make trees from texels and shapes, and
//! the files they are read from and packed to.
//!
//! Layering inside (each imports only what is above it):
//! - [`tree`]: the format over one unit texture, in one of two layouts:
//!   node records, or [`dense`] per-level arrays; [`storage`] keeps the
//!   bytes (owned or memory-mapped);
//! - [`prefix_tables`]: per-level prefix integrals built from a tree, read
//!   by the outline integrator;
//! - [`Texture`]: a tree and its tables, what a lookup integrates against;
//! - builders: [`raster`] (texels), [`vector`] (filled shapes, exact), with
//!   [`colour`] (sRGB decoding, premultiplication);
//! - files: [`packed`] (`.ftree`, opened in place), [`svg`] (with
//!   [`svg_arcs`], the check before `usvg`), [`tiff`]
//!   (TIFF and OpenImageIO `.tx`), [`load`] (PNG, JPEG, EXR, TIFF, SVG,
//!   `.ftree`).

pub mod cache;
pub mod colour;
pub mod dense;
pub mod load;
pub mod packed;
pub(crate) mod parallel;
pub mod prefix_tables;
pub mod raster;
pub(crate) mod storage;
pub mod svg;
pub mod svg_arcs;
pub mod tiff;
pub mod tree;
pub mod vector;

use std::sync::Arc;

use prefix_tables::PrefixTables;
use tree::Tree;

/// What a lookup integrates against: a texture tree and, optionally, the
/// prefix tables that let [`crate::Mode::Adaptive`] integrate along a
/// footprint's outline. Immutable and `Send + Sync`; clones share the
/// tables (and a mapped tree's map).
#[derive(Clone, Debug)]
pub struct Texture {
    tree: Tree,
    tables: Option<Arc<PrefixTables>>,
    /// Set by a [`cache::TextureCache`]: lookups record their use here.
    usage: Option<Arc<cache::Usage>>,
}

impl Texture {
    /// A texture of `tree` alone: every lookup takes the descent (the same
    /// integral, a cost that follows the outline in tree squares).
    pub fn new(tree: Tree) -> Texture {
        Texture {
            tree,
            tables: None,
            usage: None,
        }
    }

    /// Attach prefix tables for as many levels as fit in `max_bytes` (none
    /// if not even level 0 fits; `0` removes them); see
    /// [`PrefixTables::build`]. Built from the tree's records, so a packed
    /// tree and its in-memory original get identical tables.
    pub fn with_prefix_tables(mut self, max_bytes: usize) -> Texture {
        self.tables = PrefixTables::build(&self.tree, max_bytes).map(Arc::new);
        self
    }

    /// The texture tree.
    #[inline]
    pub fn tree(&self) -> &Tree {
        &self.tree
    }

    /// The attached prefix tables, if any.
    #[inline]
    pub fn prefix_tables(&self) -> Option<&PrefixTables> {
        self.tables.as_deref()
    }

    /// A tree with tables built for it (a packed file's).
    pub(crate) fn from_parts(tree: Tree, tables: Option<PrefixTables>) -> Texture {
        Texture {
            tree,
            tables: tables.map(Arc::new),
            usage: None,
        }
    }

    /// This texture, its lookups recorded in `usage` (by the cache).
    pub(crate) fn with_usage(mut self, usage: Arc<cache::Usage>) -> Texture {
        self.usage = Some(usage);
        self
    }

    /// Record a lookup (for the cache's least-recently-used order).
    #[inline]
    pub(crate) fn touch(&self) {
        if let Some(u) = &self.usage {
            u.touch();
        }
    }

    /// The tree, dropping the tables.
    pub fn into_tree(self) -> Tree {
        self.tree
    }

    /// Bytes held: the tree's ([`Tree::bytes`]) plus the tables'.
    pub fn bytes(&self) -> usize {
        self.tree.bytes() + self.tables.as_ref().map_or(0, |p| p.bytes())
    }
}

impl From<Tree> for Texture {
    fn from(tree: Tree) -> Texture {
        Texture::new(tree)
    }
}
