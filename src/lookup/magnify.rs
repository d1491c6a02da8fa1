//! Smooth magnification: the exact integral of the **bilinear**
//! reconstruction over a small footprint.
//!
//! Under box reconstruction a footprint smaller than a texel returns that
//! texel's colour, so a magnified texture looks blocky. The bilinear
//! reconstruction interpolates between texel centres: on the dual cell whose
//! corners are the centres of texels `(p, q) .. (p+1, q+1)`, with `u, v` in
//! `[0, 1]` across it (texel units),
//!
//! ```text
//! f(u, v) = c00 + (c10 - c00) u + (c01 - c00) v + (c00 - c10 - c01 + c11) u v
//! ```
//!
//! so `∫ f` over the footprint's part in the dual cell needs only the part's
//! moments `∫1, ∫u, ∫v, ∫uv` ([`crate::polygon::moments`], Green's theorem):
//! the result is exact, with no sampling. Neighbours across the tile edge
//! follow the wrap mode (repeat: the opposite edge; mirror and clamp: the
//! edge texel itself; black: zero).
//!
//! Space: footprint-local tile units; texel indices are relative to the
//! footprint's origin tile.

use crate::lookup::quad::Footprint;
use crate::lookup::wrap::Wrap;
use crate::polygon::{Rect, moments};
use crate::texture::tree::Tree;

/// Footprints at most this many texels across use the bilinear integral...
pub const BILINEAR_FULL: f64 = 2.0;
/// ...and from this many on the box integral; in between the two are blended
/// linearly so the switch leaves no seam. Over a footprint four texels wide
/// the two reconstructions' integrals differ only in a half-texel band along
/// its outline.
pub const BILINEAR_NONE: f64 = 4.0;

/// Weight of the bilinear integral for a footprint `ext` texels across.
#[inline]
pub fn bilinear_weight(ext_texels: f64) -> f64 {
    ((BILINEAR_NONE - ext_texels) / (BILINEAR_NONE - BILINEAR_FULL)).clamp(0.0, 1.0)
}

/// Texel on the plane at grid index `(i, j)` relative to the origin tile
/// `tile` (index 0 is the first texel of that tile), under the wrap modes.
pub fn texel(tree: &Tree, wrap: [Wrap; 2], tile: [i64; 2], i: i64, j: i64) -> [f32; 4] {
    let (w, h) = (tree.width(), tree.height());
    let abs = |axis: usize, idx: i64, n: u32| -> i64 {
        let n = i64::from(n);
        match wrap[axis] {
            // only the tile's parity matters for mirror; none for repeat
            Wrap::Repeat => idx,
            Wrap::Mirror => tile[axis].rem_euclid(2) * n + idx,
            Wrap::Clamp | Wrap::Black => tile[axis].saturating_mul(n).saturating_add(idx),
        }
    };
    match (
        wrap[0].cell_index(abs(0, i, w), w),
        wrap[1].cell_index(abs(1, j, h), h),
    ) {
        (Some(x), Some(y)) => tree.cell(x, y),
        _ => [0.0; 4],
    }
}

/// `∫ f dA` of the bilinear reconstruction over the footprint (per channel,
/// premultiplied). Work is proportional to the texels the bounding box
/// touches, so callers use it only for footprints a few texels across.
pub fn bilinear_integral(tree: &Tree, fp: &Footprint, wrap: [Wrap; 2]) -> [f64; 4] {
    let (w, h) = (f64::from(tree.width()), f64::from(tree.height()));
    let o = &fp.origin;
    let b = fp.bbox;
    // dual cell p spans texel centres p and p + 1: [(p + 1/2)/W, (p + 3/2)/W)
    // in tile-relative coordinates (x_local + frac)
    let p0 = ((b.x0 + o.frac[0]) * w - 0.5).floor();
    let p1 = ((b.x1 + o.frac[0]) * w - 0.5).floor();
    let q0 = ((b.y0 + o.frac[1]) * h - 0.5).floor();
    let q1 = ((b.y1 + o.frac[1]) * h - 0.5).floor();
    let mut sum = [0.0f64; 4];
    let mut q = q0;
    while q <= q1 {
        let mut p = p0;
        while p <= p1 {
            let x0 = (p + 0.5) / w - o.frac[0];
            let y0 = (q + 0.5) / h - o.frac[1];
            let r = Rect {
                x0,
                y0,
                x1: x0 + 1.0 / w,
                y1: y0 + 1.0 / h,
            };
            let parts = fp.clip(&r);
            if !parts.is_empty() {
                let mut m = [0.0; 4];
                for part in &parts {
                    let pm = moments(part.points(), [x0, y0]);
                    for (a, v) in m.iter_mut().zip(pm) {
                        *a += v;
                    }
                }
                // to texel units: u = (x - x0) W, v = (y - y0) H
                let (mu, mv, muv) = (m[1] * w, m[2] * h, m[3] * w * h);
                let (pi, qi) = (p as i64, q as i64);
                let c00 = texel(tree, wrap, o.tile, pi, qi);
                let c10 = texel(tree, wrap, o.tile, pi + 1, qi);
                let c01 = texel(tree, wrap, o.tile, pi, qi + 1);
                let c11 = texel(tree, wrap, o.tile, pi + 1, qi + 1);
                for c in 0..4 {
                    let (a, bb, cc, d) = (
                        f64::from(c00[c]),
                        f64::from(c10[c]),
                        f64::from(c01[c]),
                        f64::from(c11[c]),
                    );
                    sum[c] += a * m[0] + (bb - a) * mu + (cc - a) * mv + (a - bb - cc + d) * muv;
                }
            }
            p += 1.0;
        }
        q += 1.0;
    }
    sum
}
