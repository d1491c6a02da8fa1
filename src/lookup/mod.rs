//! The lookup: a footprint quad in, its integral colour out.
//!
//! Data flow, one file a step of the method:
//! - [`quad`]: the quad `abcd` checked and normalised into 1-2 convex
//!   counter-clockwise polygons in a tile-relative frame ([`quad::Footprint`]);
//! - [`level`]: the split level `k` of formula (9) and the work budget;
//! - [`wrap`]: wrap modes per axis; clamp and black reduced to a tiled plane;
//! - [`filter`]: [`filter::filter_footprint`], the entry point, which hands
//!   the footprint to one of three constructions:
//!   - [`adaptive`] ([`filter::Mode::Adaptive`], the default): [`outline`]
//!     (exact strips integrated along the outline from prefix tables) or
//!     [`descent`], whichever its cost model says is cheaper;
//!   - [`descent`] ([`filter::Mode::Descent`]): the footprint cut by the
//!     tree's own squares;
//!   - [`strips`] ([`filter::Mode::Strips`]): the paper's GX/GZ
//!     [`fragment`]s split into [`daughter`] fragments at tile borders;
//! - [`magnify`]: the exact bilinear integral blended in under
//!   magnification;
//! - [`weighting`]: the pixel's own measure under perspective
//!   ([`weighting::Weighting::Projective`]): the pixel cut into bands, each
//!   looked up as above, or all at once: one outline pass, or one descent
//!   that knows each square's [`band`]s;
//! - [`shared_sides`]: a row's pixels share their sides `b c` / `d a`, so an
//!   outline integrates each once.

pub mod adaptive;
pub mod band;
pub mod daughter;
pub mod descent;
pub mod filter;
pub mod fragment;
pub mod level;
pub mod magnify;
pub mod outline;
pub mod quad;
pub mod shared_sides;
pub mod strips;
pub mod weighting;
pub mod wrap;
