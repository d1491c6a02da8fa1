//! # fragtex C ABI
//!
//! A thin C interface to the `fragtex` crate: it checks and converts
//! arguments, calls the Rust API and turns every outcome into a
//! [`FragtexStatus`]. The header `include/fragtex.h` is generated from these
//! files by cbindgen 0.29.4 (`ffi/cbindgen.toml`, checked by
//! `ffi/check-header.sh`); the doc comments on the items below are the
//! header's documentation. Conventions, ownership and threading are described
//! in the header preamble and in `docs/c-abi.md`.
//!
//! One file per C object type, as rustls-ffi does, on shared pieces:
//! - [`tree`]: `FragtexTree`, built from pixels or files, queried, freed;
//! - [`lookup`]: `fragtex_filter_*`, the lookups, their options and stats;
//! - [`packed`]: `.ftree` files opened in place and saved;
//! - [`texture_system`]: `FragtexTextureSystem`, textures by file name
//!   (search path, UDIM, handles, invalidation, stats), OpenImageIO-style
//!   lookups;
//! - [`scene`] and [`render`] (feature `render`): USD scenes and renders;
//! - shared: [`error`] (status codes, the last error), [`panic`] (the
//!   boundary every entry point runs inside), [`ptr`] (pointer checks),
//!   [`convert`] (C values to Rust ones).

mod convert;
pub mod error;
pub mod lookup;
pub mod packed;
mod panic;
mod ptr;
#[cfg(feature = "render")]
pub mod render;
#[cfg(feature = "render")]
pub mod scene;
pub mod texture_system;
pub mod tree;

pub use error::*;
pub use lookup::*;
pub use packed::*;
#[cfg(feature = "render")]
pub use render::*;
#[cfg(feature = "render")]
pub use scene::*;
pub use texture_system::*;
pub use tree::*;

#[cfg(test)]
mod tests;

use std::ffi::{CStr, c_char, c_int};
use std::panic::catch_unwind;

/// Version of this ABI: bumped only on incompatible changes. Compare it with
/// `fragtex_abi_version()` to detect a header/library mismatch.
pub const FRAGTEX_ABI_VERSION: u32 = 1;

/// The library version, e.g. "0.1.0": a static NUL-terminated string, never
/// NULL, never to be freed.
#[unsafe(no_mangle)]
pub extern "C" fn fragtex_version() -> *const c_char {
    // Nothing here can panic; the guard keeps the every-entry-point rule.
    catch_unwind(|| {
        static VERSION: &CStr =
            match CStr::from_bytes_with_nul(concat!(env!("CARGO_PKG_VERSION"), "\0").as_bytes()) {
                Ok(v) => v,
                Err(_) => c"unknown",
            };
        VERSION.as_ptr()
    })
    .unwrap_or(c"unknown".as_ptr())
}

/// The ABI version the library was built with (`FRAGTEX_ABI_VERSION` of its
/// header). A host may refuse to run when it differs from the header's.
#[unsafe(no_mangle)]
pub extern "C" fn fragtex_abi_version() -> u32 {
    catch_unwind(|| FRAGTEX_ABI_VERSION).unwrap_or(FRAGTEX_ABI_VERSION)
}

/// 1 when this library was built with the renderer's entry points
/// (`fragtex_scene_*`, `fragtex_render*`, `fragtex_image_write`: the ffi
/// crate's default `render` feature), 0 when it was built without them.
#[unsafe(no_mangle)]
pub extern "C" fn fragtex_has_render() -> c_int {
    catch_unwind(|| c_int::from(cfg!(feature = "render"))).unwrap_or(0)
}

// Compile-time guarantees the ABI relies on.
const _: () = {
    const fn sync<T: Sync + Send>() {}
    sync::<FragtexTree>();
    sync::<FragtexTextureSystem>();
    assert!(size_of::<FragtexStatus>() == size_of::<c_int>());
};
