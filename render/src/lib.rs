//! # fragtex-render
//!
//! A corner-ray renderer that shows off the fragtex lookup: rays through
//! every pixel **corner**, the four hits of a pixel mapped to texture space
//! as the quad `abcd`, one [`fragtex::filter_footprint`] per quad. It
//! simulates only what a scene calls for: no lights, no shading and no
//! shadow rays.
//!
//! ```no_run
//! use fragtex_render::{RenderOptions, render, scene};
//!
//! let scene = scene::usd::load("examples/scenes/horizon.usda".as_ref())?;
//! let (width, height) = scene.image_size(None, None);
//! let opts = RenderOptions { width, height, ..RenderOptions::default() };
//! let (image, stats) = render(&scene, &opts, None)?;
//! println!("{} x {}: {} corner rays", image.width, image.height, stats.rays.corner);
//! # Ok::<(), String>(())
//! ```

// The public API.
pub use frame::{Filter, Image, RenderOptions, Stats, render};

// The folders, in data-flow order.

/// The pinhole and orthographic cameras: continuous image coordinates to
/// rays.
pub mod camera;
/// The dome light's lat-long map: background footprints, ambient light.
pub mod environment;
/// One frame: shared corner rays, pixel quads, subdivision, lookups.
pub mod frame;
/// Texture mappings: `F = F2 ∘ F1`, from a hit to texture coordinates.
pub mod mapping;
/// Writing rendered images (PNG, EXR).
pub mod output;
/// USD scenes to the renderer's flat description (prims, materials,
/// camera, lights).
pub mod scene;
/// Diffuse shading: distant, area and dome lights, shadow visibility.
pub mod shading;
/// `fragtex study`: what accuracy costs in time, against the peers.
#[cfg(feature = "cli")]
pub mod study;
/// What materials add to the diffuse colour at render time: coverage,
/// emission and normal-map layers.
pub mod surfaces;
/// The scene's texture files, loaded once per frame.
pub mod textures;
/// Ray casting: a BVH of triangles (obvhs) and analytic quadrics and planes.
pub mod trace;
