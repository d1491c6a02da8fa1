//! # fragtex
//!
//! Anti-aliased texture lookup for ray tracers by integrating the texture over
//! the real shape of a pixel's footprint (the fragment method).
//!
//! Data flow, one module per term of the method:
//! - [`tree`]: the classification-square texture tree over one unit texture;
//!   built from texels by [`raster`] (files read by [`load`]) or from filled
//!   shapes by [`vector`] (SVG read by [`svg`]).
//! - [`quad`]: the pixel's footprint `abcd` in texture-plane coordinates,
//!   checked and normalised into simple counter-clockwise polygons.
//! - [`level`]: the split level `k` of formula (9) and the work budget.
//! - [`fragment`]: the paper's GX/GZ strip construction (reference mode).
//! - [`daughter`]: daughter fragments, the pieces of a fragment in each unit
//!   tile, under the wrap modes of [`wrap`].
//! - [`filter`]: `filter_footprint`, the lookup: colour by formulas (3)-(4).
//! - [`reference`]: the exact and supersampled yardsticks.
//! - [`packed`]: trees saved to `.ftree` files and opened in place (mmap).
//!
//! Pure numeric code ([`polygon`], [`tree`], [`filter`] ...) never touches
//! files; I/O lives in [`load`] and [`svg`].

pub mod adaptive;
pub mod colour;
pub mod daughter;
pub mod error;
pub mod filter;
pub mod fragment;
pub mod level;
pub mod load;
pub mod magnify;
pub mod packed;
pub mod polygon;
pub mod prefix;
pub mod quad;
pub mod raster;
pub mod reference;
pub mod tree;
pub mod wrap;

pub use colour::ColourSpace;
pub use error::{Error, Result};
pub use filter::{FilterOptions, Filtered, Magnification, Mode, filter_footprint};
pub use fragment::Family;
pub use quad::{Kind, Quad};
pub use raster::{Texels, build_tree};
pub use tree::Tree;
pub use wrap::Wrap;
pub mod svg;
pub mod vector;
pub use vector::{VectorTexture, build_vector_tree};
#[cfg(feature = "render")]
pub mod camera;
pub mod ewa;
#[cfg(feature = "render")]
pub mod mapping;
pub mod mip;
#[cfg(feature = "render")]
pub mod output;
#[cfg(feature = "render")]
pub mod render;
#[cfg(feature = "render")]
pub mod scene;
#[cfg(feature = "study")]
pub mod study;
#[cfg(feature = "render")]
pub mod trace;
