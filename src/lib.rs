//! # fragtex
//!
//! Anti-aliased texture lookup for ray tracers by integrating the texture over
//! the real shape of a pixel's footprint (the fragment method,
//! `shared/docs/method.md`), for raster and vector textures alike.
//!
//! ```no_run
//! use fragtex::{FilterOptions, filter_footprint, load};
//!
//! let texture = load::load_texture("wood.png".as_ref(), &Default::default(), None)?;
//! // a pixel's four corners in texture coordinates (s, t), t down, in order
//! let quad = [[0.10, 0.20], [0.12, 0.20], [0.125, 0.23], [0.098, 0.231]];
//! let f = filter_footprint(&quad, &texture, 0.05, &FilterOptions::default())?;
//! println!("{:?} at level {}", f.colour, f.level_used);
//! # Ok::<(), fragtex::Error>(())
//! ```
//!
//! The corner-ray renderer, the `fragtex` command and the study are the
//! `fragtex-render` crate (`render/`); the C ABI is `ffi/`. This crate
//! reads files but knows nothing of scenes.

// The public API: the one call, what it takes and what it returns.
pub use error::{Error, Result};
pub use lookup::filter::{
    FilterOptions, Filtered, Magnification, Mode, filter_footprint, filter_footprint_shared,
};
pub use lookup::fragment::Family;
pub use lookup::quad::{Kind, Quad};
pub use lookup::shared_sides::SharedSides;
pub use lookup::weighting::Weighting;
pub use lookup::wrap::Wrap;
pub use system::{LookupOptions, PixelFootprint, SystemOptions, TextureSystem};
pub use texture::Texture;
pub use texture::colour::ColourSpace;
pub use texture::load;
pub use texture::packed;
pub use texture::raster::{Texels, build_texture, build_tree};
pub use texture::tree::Tree;
pub use texture::vector::{VectorTexture, build_vector_tree};

// The folders, in data-flow order.

/// Errors of every fallible call.
pub mod error;
/// The lookup: footprint quad → fragments → integral colour.
pub mod lookup;
/// Polygons and rectangles in the plane: clipping, area, moments (shared
/// by the lookup, the vector builder and the yardsticks).
pub mod polygon;
/// Textures by file name for hosts that ask as OpenImageIO's TextureSystem
/// does: search path, UDIM patterns, handles, invalidation, stats.
pub mod system;
/// Textures: the tree format, its prefix tables, builders from texels and
/// shapes, and the files they are loaded from and packed to.
pub mod texture;
/// Yardsticks and baselines: exact and supersampled references, MIP, EWA.
pub mod yardstick;
