//! Daughter fragments: the pieces of an axis-aligned fragment in each unit
//! tile, moved into the tile's own coordinates `[0,1)^2`, and their
//! integral against the tree (the `C*_ij S_ij` of formula (3)).
//!
//! A fragment may span very many tiles. Along one axis its tiles are a first
//! partial tile, a run of whole tiles and a last partial tile; a whole tile
//! covers `[0, 1]` on that axis whatever its reflection, so the run's tiles
//! all integrate alike and are taken once, times their number. A fragment
//! over `10^6` tiles therefore costs the same as one over ten: at most
//! 3 x 3 classes of daughter fragments.

use crate::lookup::wrap::{Wrap, squash_width};
use crate::polygon::Rect;
use crate::texture::tree::Tree;

/// A fragment's extent on one axis within one class of tiles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisPart {
    /// Extent inside the tile, `0 <= lo <= hi <= 1`, in the tile's own
    /// (reflected where mirrored) coordinates: where to read the tree.
    pub lo: f64,
    pub hi: f64,
    /// Total length this class stands for on the plane (local coordinates:
    /// the piece's own length, times the number of whole tiles in a run, or
    /// the full beyond-edge length under clamp). Measured in the local frame,
    /// not from `hi - lo`, so a tiny fragment keeps its precision.
    pub length: f64,
    /// Tiles this class stands for (for the daughter-fragment count).
    pub tiles: u64,
}

/// Up to three classes along an axis (first partial, whole run, last
/// partial; or below-edge, inside, above-edge under clamp).
pub type AxisParts = ([AxisPart; 3], usize);

/// Split the local extent `lo..hi` of a fragment on one axis. `tile` and
/// `frac` place the local origin (absolute = tile + frac + local); `cells` is
/// the grid size on this axis (for clamp's squash).
pub fn axis_parts(wrap: Wrap, tile: i64, frac: f64, lo: f64, hi: f64, cells: u32) -> AxisParts {
    let mut out = [AxisPart {
        lo: 0.0,
        hi: 0.0,
        length: 0.0,
        tiles: 0,
    }; 3];
    let mut n = 0;
    let mut push = |u0: f64, u1: f64, mirrored: bool, length: f64, tiles: u64| {
        if length > 0.0 {
            let (u0, u1) = if mirrored {
                (1.0 - u1, 1.0 - u0)
            } else {
                (u0, u1)
            };
            out[n] = AxisPart {
                lo: u0.clamp(0.0, 1.0),
                hi: u1.clamp(0.0, 1.0),
                length,
                tiles,
            };
            n += 1;
        }
    };
    match wrap {
        Wrap::Repeat | Wrap::Mirror => {
            let mirror = wrap == Wrap::Mirror;
            // tile-relative coordinates: tile index i covers [i, i + 1)
            let u0 = lo + frac;
            let u1 = hi + frac;
            let i0 = u0.floor();
            let i1 = (u1.ceil() - 1.0).max(i0);
            let odd = |i: f64| mirror && (tile.wrapping_add(i as i64)).rem_euclid(2) == 1;
            if i0 == i1 {
                push(u0 - i0, u1 - i0, odd(i0), hi - lo, 1);
            } else {
                push(u0 - i0, 1.0, odd(i0), (i0 + 1.0 - frac) - lo, 1);
                let run = i1 - i0 - 1.0;
                if run > 0.0 {
                    push(0.0, 1.0, false, run, run.min(u64::MAX as f64) as u64);
                }
                push(0.0, u1 - i1, odd(i1), hi - (i1 - frac), 1);
            }
        }
        Wrap::Clamp | Wrap::Black => {
            // local position of absolute 0 and 1
            let b0 = -(tile as f64) - frac;
            let b1 = b0 + 1.0;
            let (ilo, ihi) = (lo.max(b0), hi.min(b1));
            if wrap == Wrap::Clamp {
                // beyond an edge the texture is the edge texel's: read it
                // from a strip inside that texel
                let eps = squash_width(cells);
                push(0.0, eps, false, hi.min(b0) - lo, 1);
                push(ilo - b0, ihi - b0, false, ihi - ilo, 1);
                push(1.0 - eps, 1.0, false, hi - lo.max(b1), 1);
            } else {
                push(ilo - b0, ihi - b0, false, ihi - ilo, 1);
            }
        }
    }
    (out, n)
}

/// `∫ colour dA` of the tree's texture over a rectangle in unit-tile
/// coordinates, descending no deeper than level `stop`: squares of level
/// `stop` (or uniform leaves) that the rectangle covers only partly
/// contribute their mean times the covered area. Returns the integral and
/// the number of nodes visited.
pub fn integrate_rect(tree: &Tree, r: &Rect, stop: i32) -> ([f64; 4], u32) {
    let mut sum = [0.0f64; 4];
    let mut visited = 0u32;
    let mut stack = [tree.root(); 4 * 64];
    let mut top = 1;
    while top > 0 {
        top -= 1;
        let node = stack[top];
        let [s0, t0, s1, t1] = tree.unit_rect(&node.rect);
        let nr = Rect {
            x0: s0,
            y0: t0,
            x1: s1,
            y1: t1,
        };
        let ov = nr.intersect(r);
        if ov.is_empty() {
            continue;
        }
        visited += 1;
        let children = if i32::from(node.level) >= stop || r.contains_rect(&nr) {
            None
        } else {
            tree.children(&node)
        };
        match children {
            None => {
                let a = ov.area();
                let m = tree.node(node.index).mean;
                for (s, v) in sum.iter_mut().zip(m) {
                    *s += f64::from(v) * a;
                }
            }
            Some(c) => {
                for ch in c {
                    if !ch.rect.is_empty() && top < stack.len() {
                        stack[top] = ch;
                        top += 1;
                    }
                }
            }
        }
    }
    (sum, visited)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::texture::raster::{Texels, build_tree};

    #[test]
    fn parts_of_a_long_fragment_are_three_classes() {
        // from 0.25 to 1e6 + 0.5 under repeat: first [0.25,1], 999_999 whole, last [0,0.5]
        let (p, n) = axis_parts(Wrap::Repeat, 0, 0.25, 0.0, 1e6 + 0.25, 8);
        assert_eq!(n, 3);
        assert_eq!((p[0].lo, p[0].hi), (0.25, 1.0));
        assert_eq!((p[1].length, p[1].tiles), (999_999.0, 999_999));
        assert_eq!((p[2].lo, p[2].hi), (0.0, 0.5));
        let len: f64 = p[..n].iter().map(|a| a.length).sum();
        assert!((len - (1e6 + 0.25)).abs() < 1e-6);
    }

    #[test]
    fn mirror_reflects_odd_tiles() {
        let (p, n) = axis_parts(Wrap::Mirror, 1, 0.25, 0.0, 0.5, 8);
        assert_eq!(n, 1);
        assert_eq!((p[0].lo, p[0].hi), (0.25, 0.75));
        let (p, _) = axis_parts(Wrap::Mirror, 1, 0.0, 0.0, 0.25, 8);
        assert_eq!((p[0].lo, p[0].hi), (0.75, 1.0));
    }

    #[test]
    fn clamp_and_black_outside() {
        let (p, n) = axis_parts(Wrap::Clamp, -3, 0.0, 0.0, 3.5, 4);
        assert_eq!(n, 2);
        assert_eq!((p[0].lo, p[0].hi), (0.0, 0.125));
        assert_eq!(p[0].length, 3.0);
        assert_eq!((p[1].lo, p[1].hi), (0.0, 0.5));
        let (_, n) = axis_parts(Wrap::Black, 5, 0.0, 0.0, 0.5, 4);
        assert_eq!(n, 0);
    }

    #[test]
    fn rect_integral_is_exact_on_texel_aligned_rects() {
        let w = 13;
        let h = 7;
        let data: Vec<f32> = (0..w * h).map(|i| ((i * 37) % 11) as f32 / 10.0).collect();
        let tex = Texels::from_linear_premultiplied(data.clone(), w, h, 1).unwrap();
        let tree = build_tree(&tex, None).unwrap();
        let (x0, x1, y0, y1) = (2u32, 11u32, 1u32, 6u32);
        let r = Rect {
            x0: f64::from(x0) / f64::from(w),
            x1: f64::from(x1) / f64::from(w),
            y0: f64::from(y0) / f64::from(h),
            y1: f64::from(y1) / f64::from(h),
        };
        let (got, _) = integrate_rect(&tree, &r, 99);
        let mut want = 0.0;
        for y in y0..y1 {
            for x in x0..x1 {
                want += f64::from(data[(y * w + x) as usize]) / f64::from(w * h);
            }
        }
        // mixed nodes store f32 means: f32 precision
        assert!((got[0] - want).abs() < 1e-6, "{} vs {want}", got[0]);
    }
}
