//! Yardsticks: the integrals every accuracy figure is measured against.
//!
//! - [`exact`]: the integral of the box-reconstructed texture (each cell
//!   constant) over the footprint, by clipping the footprint against every
//!   cell its bounding box touches. No levels, no fragments, no shortcuts:
//!   cost is the number of cells in the bounding box.
//! - [`supersampled`]: the mean of stratified jittered point samples inside
//!   the quad's outline (nonzero winding), independent of all clipping code.
//!
//! Both return mean colours (linear, premultiplied) over the footprint.

use crate::error::{Error, Result};
use crate::lookup::magnify::texel;
use crate::lookup::quad::{Footprint, Quad};
use crate::lookup::wrap::Wrap;
use crate::polygon::{Rect, contains};
use crate::texture::tree::Tree;

/// Most cells [`exact`] will visit before refusing (it is a test tool).
pub const EXACT_MAX_CELLS: f64 = 5e7;

/// Exact mean of the box-reconstructed texture over the footprint.
pub fn exact(tree: &Tree, quad: &Quad, wrap: [Wrap; 2]) -> Result<[f64; 4]> {
    let fp = Footprint::new(quad)?;
    let (w, h) = (f64::from(tree.width()), f64::from(tree.height()));
    let o = fp.origin;
    let b = fp.bbox;
    let i0 = ((b.x0 + o.frac[0]) * w).floor();
    let i1 = ((b.x1 + o.frac[0]) * w).floor();
    let j0 = ((b.y0 + o.frac[1]) * h).floor();
    let j1 = ((b.y1 + o.frac[1]) * h).floor();
    if (i1 - i0 + 1.0) * (j1 - j0 + 1.0) > EXACT_MAX_CELLS {
        return Err(Error::InvalidArgument(
            "footprint too large for the exact reference".into(),
        ));
    }
    let mut sum = [0.0f64; 4];
    let mut j = j0;
    while j <= j1 {
        let mut i = i0;
        while i <= i1 {
            let r = Rect {
                x0: i / w - o.frac[0],
                x1: (i + 1.0) / w - o.frac[0],
                y0: j / h - o.frac[1],
                y1: (j + 1.0) / h - o.frac[1],
            };
            let a = fp.area_in(&r);
            if a > 0.0 {
                let c = texel(tree, wrap, o.tile, i as i64, j as i64);
                for (s, v) in sum.iter_mut().zip(c) {
                    *s += f64::from(v) * a;
                }
            }
            i += 1.0;
        }
        j += 1.0;
    }
    Ok(sum.map(|s| s / fp.area))
}

/// Point sample of the box-reconstructed texture at plane point `p` (tile
/// units) under the wrap modes.
pub fn point(tree: &Tree, p: [f64; 2], wrap: [Wrap; 2]) -> [f32; 4] {
    let (w, h) = (f64::from(tree.width()), f64::from(tree.height()));
    let (ti, tj) = (p[0].floor(), p[1].floor());
    let i = ((p[0] - ti) * w).floor();
    let j = ((p[1] - tj) * h).floor();
    texel(tree, wrap, [ti as i64, tj as i64], i as i64, j as i64)
}

/// SplitMix64: a small, good, dependency-free generator for jitter.
#[derive(Clone, Debug)]
pub struct SplitMix(pub u64);

impl SplitMix {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)`.
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

/// Mean of `n x n` stratified jittered samples over the quad's bounding box
/// that fall inside its outline. `None` if no sample fell inside.
pub fn supersampled(
    tree: &Tree,
    quad: &Quad,
    wrap: [Wrap; 2],
    n: u32,
    seed: u64,
) -> Option<[f64; 4]> {
    let b = Rect::bounding(quad);
    let mut rng = SplitMix(seed);
    let mut sum = [0.0f64; 4];
    let mut count = 0u64;
    let nf = f64::from(n);
    for j in 0..n {
        for i in 0..n {
            let u = (f64::from(i) + rng.next_f64()) / nf;
            let v = (f64::from(j) + rng.next_f64()) / nf;
            let p = [b.x0 + u * (b.x1 - b.x0), b.y0 + v * (b.y1 - b.y0)];
            if contains(quad, p) {
                let c = point(tree, p, wrap);
                for (s, x) in sum.iter_mut().zip(c) {
                    *s += f64::from(x);
                }
                count += 1;
            }
        }
    }
    (count > 0).then(|| sum.map(|s| s / count as f64))
}
