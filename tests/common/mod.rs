//! Textures and helpers shared by the integration tests.
#![allow(dead_code)]

use fragtex::{Texels, Tree, build_tree};

/// Grey texture from a function of texel (column, row).
pub fn grey(w: u32, h: u32, f: impl Fn(u32, u32) -> f32) -> Tree {
    let data = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .map(|(x, y)| f(x, y))
        .collect();
    build_tree(
        &Texels::from_linear_premultiplied(data, w, h, 1).unwrap(),
        None,
    )
    .unwrap()
}

/// The horizon scene's checker: 1024^2, squares of 128 texels, texel (0,0) white.
pub fn checker_1024() -> Tree {
    grey(1024, 1024, |s, t| {
        if ((s >> 7) + (t >> 7)) % 2 == 0 {
            1.0
        } else {
            0.0
        }
    })
}

/// A photo-like texture: smooth gradients plus noise-like detail, no flat regions.
pub fn photo(w: u32, h: u32) -> Tree {
    grey(w, h, |x, y| {
        let (u, v) = (x as f32 / w as f32, y as f32 / h as f32);
        let hash = ((x.wrapping_mul(73856093) ^ y.wrapping_mul(19349663)) % 1000) as f32 / 1000.0;
        (0.4 + 0.3 * (6.0 * u).sin() * (4.0 * v).cos() + 0.3 * hash).clamp(0.0, 1.0)
    })
}

/// Parallelogram with centre `c` and edge vectors `e1`, `e2` (tile units).
pub fn parallelogram(c: [f64; 2], e1: [f64; 2], e2: [f64; 2]) -> [[f64; 2]; 4] {
    let p = |a: f64, b: f64| [c[0] + a * e1[0] + b * e2[0], c[1] + a * e1[1] + b * e2[1]];
    [p(-0.5, -0.5), p(0.5, -0.5), p(0.5, 0.5), p(-0.5, 0.5)]
}
