//! Textures and helpers shared by the integration tests.
#![allow(dead_code, unused_imports)]

use fragtex::Texture;

// The grey and photo-like textures are the bench's and the accuracy table's
// own, so every figure in docs/ and every test uses one definition.
#[path = "../../benches/common/mod.rs"]
mod shared;
pub use shared::{grey, horizon_quads, horizon_uv, photo};

/// The horizon scene's checker: 1024^2, squares of 128 texels, texel (0,0) white.
pub fn checker_1024() -> Texture {
    grey(1024, 1024, |s, t| {
        if ((s >> 7) + (t >> 7)) % 2 == 0 {
            1.0
        } else {
            0.0
        }
    })
}

/// Parallelogram with centre `c` and edge vectors `e1`, `e2` (tile units).
pub fn parallelogram(c: [f64; 2], e1: [f64; 2], e2: [f64; 2]) -> [[f64; 2]; 4] {
    let p = |a: f64, b: f64| [c[0] + a * e1[0] + b * e2[0], c[1] + a * e1[1] + b * e2[1]];
    [p(-0.5, -0.5), p(0.5, -0.5), p(0.5, 0.5), p(-0.5, 0.5)]
}
