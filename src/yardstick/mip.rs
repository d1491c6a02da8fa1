//! A trilinear MIP-map baseline, for comparisons with the fragment filter.
//!
//! Box-downsampled pyramid built from a tree's texels (linear, premultiplied);
//! a lookup takes an isotropic footprint from the quad's extent (the longer
//! of its two mid-line vectors, in texels, like the larger screen derivative
//! of a classic MIP lookup), blends bilinear lookups of the two nearest
//! levels. Coordinates are fragtex texture-plane `(s, t_down)`, tile units.

use crate::lookup::wrap::Wrap;
use crate::texture::tree::Tree;

/// One level: `w x h` texels of 4 channels.
#[derive(Clone, Debug)]
struct Level {
    w: u32,
    h: u32,
    px: Vec<[f32; 4]>,
}

/// The pyramid.
#[derive(Clone, Debug)]
pub struct Mip {
    levels: Vec<Level>,
}

impl Mip {
    /// Build from a tree's finest cells.
    pub fn from_tree(tree: &Tree) -> Mip {
        let (w, h) = (tree.width().max(1), tree.height().max(1));
        let mut px = Vec::with_capacity(w as usize * h as usize);
        for y in 0..h {
            for x in 0..w {
                px.push(tree.cell(x, y));
            }
        }
        let mut levels = vec![Level { w, h, px }];
        while let Some(l) = levels.last() {
            if l.w == 1 && l.h == 1 {
                break;
            }
            let (nw, nh) = ((l.w / 2).max(1), (l.h / 2).max(1));
            let mut px = Vec::with_capacity(nw as usize * nh as usize);
            for y in 0..nh {
                for x in 0..nw {
                    let mut s = [0.0f32; 4];
                    let xs = if l.w > 1 { [2 * x, 2 * x + 1] } else { [0, 0] };
                    let ys = if l.h > 1 { [2 * y, 2 * y + 1] } else { [0, 0] };
                    for yy in ys {
                        for xx in xs {
                            let p = l.px[(yy.min(l.h - 1) * l.w + xx.min(l.w - 1)) as usize];
                            for (a, b) in s.iter_mut().zip(p) {
                                *a += 0.25 * b;
                            }
                        }
                    }
                    px.push(s);
                }
            }
            levels.push(Level { w: nw, h: nh, px });
        }
        Mip { levels }
    }

    fn bilinear(&self, li: usize, p: [f64; 2], wrap: [Wrap; 2]) -> [f64; 4] {
        let l = &self.levels[li];
        let x = p[0] * f64::from(l.w) - 0.5;
        let y = p[1] * f64::from(l.h) - 0.5;
        let (fx, fy) = (x.floor(), y.floor());
        let (ax, ay) = (x - fx, y - fy);
        let mut out = [0.0f64; 4];
        for (dy, wy) in [(0i64, 1.0 - ay), (1, ay)] {
            for (dx, wx) in [(0i64, 1.0 - ax), (1, ax)] {
                let ix = wrap[0].cell_index((fx as i64).saturating_add(dx), l.w);
                let iy = wrap[1].cell_index((fy as i64).saturating_add(dy), l.h);
                if let (Some(ix), Some(iy)) = (ix, iy) {
                    let c = l.px[(iy * l.w + ix) as usize];
                    for (o, v) in out.iter_mut().zip(c) {
                        *o += wx * wy * f64::from(v);
                    }
                }
            }
        }
        out
    }

    /// Number of levels (level 0 the finest, the last `1 x 1`).
    pub fn level_count(&self) -> usize {
        self.levels.len()
    }

    /// Level `i`: `(width, height, texels)` row-major, top row first, linear
    /// premultiplied RGBA (`None` past the coarsest level).
    pub fn level(&self, i: usize) -> Option<(u32, u32, &[[f32; 4]])> {
        self.levels.get(i).map(|l| (l.w, l.h, l.px.as_slice()))
    }

    /// Bytes of texel data over all levels.
    pub fn bytes(&self) -> usize {
        self.levels
            .iter()
            .map(|l| l.px.len() * std::mem::size_of::<[f32; 4]>())
            .sum()
    }

    /// Bilinear lookup on the finest level at `p`.
    pub fn bilinear_point(&self, p: [f64; 2], wrap: [Wrap; 2]) -> [f64; 4] {
        self.bilinear(0, p, wrap)
    }

    /// Nearest texel of level 0 at plane point `p` (tile units): the box
    /// reconstruction's point sample, from a flat array (what a
    /// supersampling renderer does; the tree's own `point` walks from the
    /// root). Black outside under black wrap; non-finite points are black.
    pub fn point(&self, p: [f64; 2], wrap: [Wrap; 2]) -> [f64; 4] {
        let l = &self.levels[0];
        let x = (p[0] * f64::from(l.w)).floor();
        let y = (p[1] * f64::from(l.h)).floor();
        if !x.is_finite() || !y.is_finite() {
            return [0.0; 4];
        }
        match (
            wrap[0].cell_index(x as i64, l.w),
            wrap[1].cell_index(y as i64, l.h),
        ) {
            (Some(ix), Some(iy)) => l.px[(iy * l.w + ix) as usize].map(f64::from),
            _ => [0.0; 4],
        }
    }

    /// Trilinear lookup over the quad `q` (corners in order, tile units).
    pub fn lookup(&self, q: &[[f64; 2]; 4], wrap: [Wrap; 2]) -> [f64; 4] {
        let l0 = &self.levels[0];
        let (w, h) = (f64::from(l0.w), f64::from(l0.h));
        let c = [
            (q[0][0] + q[1][0] + q[2][0] + q[3][0]) * 0.25,
            (q[0][1] + q[1][1] + q[2][1] + q[3][1]) * 0.25,
        ];
        let e1 = [
            ((q[1][0] - q[0][0]) + (q[2][0] - q[3][0])) * 0.5 * w,
            ((q[1][1] - q[0][1]) + (q[2][1] - q[3][1])) * 0.5 * h,
        ];
        let e2 = [
            ((q[3][0] - q[0][0]) + (q[2][0] - q[1][0])) * 0.5 * w,
            ((q[3][1] - q[0][1]) + (q[2][1] - q[1][1])) * 0.5 * h,
        ];
        let ext = e1[0].hypot(e1[1]).max(e2[0].hypot(e2[1]));
        if !c[0].is_finite() || !c[1].is_finite() || !ext.is_finite() {
            // unbounded footprint: the coarsest level (the mean)
            let p = self.levels.last().map_or([0.0; 4], |l| l.px[0]);
            return p.map(f64::from);
        }
        let lod = ext.max(1.0).log2().min((self.levels.len() - 1) as f64);
        let lo = lod.floor() as usize;
        let hi = (lo + 1).min(self.levels.len() - 1);
        let f = lod - lo as f64;
        let a = self.bilinear(lo, c, wrap);
        if f == 0.0 || hi == lo {
            return a;
        }
        let b = self.bilinear(hi, c, wrap);
        let mut out = [0.0; 4];
        for i in 0..4 {
            out[i] = a[i] * (1.0 - f) + b[i] * f;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::texture::raster::{Texels, build_tree};
    use crate::yardstick::reference::{SplitMix, point};

    #[test]
    fn flat_point_matches_the_trees_point_under_every_wrap() {
        let v: Vec<f32> = (0..7 * 5).map(|i| ((i * 37) % 17) as f32 / 16.0).collect();
        let tree = build_tree(
            &Texels::from_linear_premultiplied(v, 7, 5, 1).unwrap(),
            None,
        )
        .unwrap();
        let mip = Mip::from_tree(&tree);
        let mut rng = SplitMix(3);
        let all = [Wrap::Repeat, Wrap::Clamp, Wrap::Mirror, Wrap::Black];
        for n in 0..4000 {
            let p = [8.0 * rng.next_f64() - 4.0, 8.0 * rng.next_f64() - 4.0];
            let wrap = [all[n % 4], all[(n / 4) % 4]];
            let want = point(&tree, p, wrap).map(f64::from);
            assert_eq!(mip.point(p, wrap), want, "{p:?} {wrap:?}");
        }
        assert_eq!(mip.point([f64::NAN, 0.0], [Wrap::Repeat; 2]), [0.0; 4]);
    }
}
