//! Wrap modes: what the texture plane holds outside the unit square.
//!
//! Names follow OpenImageIO / UsdUVTexture:
//! - **repeat** (`periodic`, USD `repeat`): the paper's tiling by unit textures;
//! - **mirror**: tiles alternate with their reflections;
//! - **clamp**: the edge texels extend to infinity;
//! - **black**: zero (transparent black) outside the unit square.
//!
//! Repeat and mirror are handled by the integrators as a tiling. Clamp and
//! black are reduced to it here, geometrically, before integration:
//! - black: the footprint is clipped to the unit square on that axis (the cut
//!   off area still counts in the denominator of formula (4));
//! - clamp: the parts beyond an edge are **squashed** affinely into a strip
//!   narrower than the edge texel, and weighted by the inverse of the squash.
//!   Beyond the edge the texture does not vary along that axis, so
//!   `∫_P f = (len / eps) ∫_{squash(P)} f` exactly.

use crate::lookup::quad::{Footprint, Origin};
use crate::polygon::{Poly, Rect};

/// Wrap mode of one texture axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[repr(u8)]
pub enum Wrap {
    #[default]
    Repeat = 0,
    Clamp = 1,
    Mirror = 2,
    Black = 3,
}

impl Wrap {
    /// Whether the plane is tiled on this axis (repeat or mirror).
    #[inline]
    pub fn is_tiled(self) -> bool {
        matches!(self, Wrap::Repeat | Wrap::Mirror)
    }

    /// Grid index on an axis of `n` cells after wrapping, or `None` for black.
    #[inline]
    pub fn cell_index(self, i: i64, n: u32) -> Option<u32> {
        let n64 = i64::from(n);
        match self {
            Wrap::Repeat => Some(i.rem_euclid(n64) as u32),
            Wrap::Clamp => Some(i.clamp(0, n64 - 1) as u32),
            Wrap::Black => (0..n64).contains(&i).then_some(i as u32),
            Wrap::Mirror => {
                let p = i.rem_euclid(2 * n64);
                Some(if p < n64 { p } else { 2 * n64 - 1 - p } as u32)
            }
        }
    }

    /// Parse OpenImageIO / USD names: `periodic`/`repeat`, `clamp`, `mirror`,
    /// `black`. (USD's `useMetadata` must be resolved by the caller.)
    pub fn from_name(name: &str) -> Option<Wrap> {
        match name.to_ascii_lowercase().as_str() {
            "repeat" | "periodic" => Some(Wrap::Repeat),
            "clamp" => Some(Wrap::Clamp),
            "mirror" => Some(Wrap::Mirror),
            "black" => Some(Wrap::Black),
            _ => None,
        }
    }
}

/// Width (tile units) of the strip beyond-edge parts are squashed into under
/// clamp: half of the edge cell, so the strip never reaches the next cell.
#[inline]
pub fn squash_width(cells: u32) -> f64 {
    0.5 / f64::from(cells)
}

/// A part of a footprint after clamp/black reduction: integrate `footprint`
/// over the tiled plane and multiply by `weight`.
#[derive(Clone, Copy, Debug)]
pub struct Piece {
    pub footprint: Footprint,
    pub weight: f64,
}

/// One axis's regions: (local lo, local hi, squash target) with `None` for
/// "keep as is".
fn regions(wrap: Wrap, origin: &Origin, axis: usize) -> Vec<(f64, f64, Option<f64>)> {
    // local coordinate of absolute 0 and 1 on this axis
    let b0 = -(origin.tile[axis] as f64) - origin.frac[axis];
    let b1 = b0 + 1.0;
    match wrap {
        Wrap::Repeat | Wrap::Mirror => vec![(f64::NEG_INFINITY, f64::INFINITY, None)],
        Wrap::Black => vec![(b0, b1, None)],
        Wrap::Clamp => vec![
            (f64::NEG_INFINITY, b0, Some(0.0)),
            (b0, b1, None),
            (b1, f64::INFINITY, Some(1.0)),
        ],
    }
}

/// Reduce a footprint under per-axis wrap modes to pieces on a tiled plane.
/// `cells` is the tree's grid size per axis (for the squash width).
pub fn pieces(fp: &Footprint, wrap: [Wrap; 2], cells: [u32; 2]) -> Vec<Piece> {
    if wrap[0].is_tiled() && wrap[1].is_tiled() {
        return vec![Piece {
            footprint: *fp,
            weight: 1.0,
        }];
    }
    let rs = regions(wrap[0], &fp.origin, 0);
    let rt = regions(wrap[1], &fp.origin, 1);
    let mut out = Vec::new();
    for &(s0, s1, ss) in &rs {
        for &(t0, t1, st) in &rt {
            let r = Rect {
                x0: s0,
                y0: t0,
                x1: s1,
                y1: t1,
            };
            if r.is_empty() {
                continue;
            }
            let polys = fp.clip(&r);
            if polys.is_empty() {
                continue;
            }
            if let Some(p) = squash(fp, polys, [ss, st], cells) {
                out.push(p);
            }
        }
    }
    out
}

/// Squash each axis that has a target edge into the strip beside it.
fn squash(
    fp: &Footprint,
    polys: Vec<Poly>,
    target: [Option<f64>; 2],
    cells: [u32; 2],
) -> Option<Piece> {
    let mut origin = fp.origin;
    let mut weight = 1.0;
    let bb = polys.iter().fold(Rect::bounding(&[]), |acc, p| {
        let b = Rect::bounding(p.points());
        Rect {
            x0: acc.x0.min(b.x0),
            y0: acc.y0.min(b.y0),
            x1: acc.x1.max(b.x1),
            y1: acc.y1.max(b.y1),
        }
    });
    let lo = [bb.x0, bb.y0];
    let len = [bb.x1 - bb.x0, bb.y1 - bb.y0];
    let mut scale = [1.0, 1.0];
    let mut shift = [0.0, 0.0];
    for axis in 0..2 {
        if let Some(edge) = target[axis] {
            if len[axis].is_nan() || len[axis] <= 0.0 {
                return None;
            }
            let eps = squash_width(cells[axis]);
            // lo..lo+len maps to [0, eps] (left edge) or [1-eps, 1] (right edge),
            // in absolute coordinates: the new local origin on this axis is 0.
            let start = if edge == 0.0 { 0.0 } else { 1.0 - eps };
            scale[axis] = eps / len[axis];
            shift[axis] = start - lo[axis] * scale[axis];
            weight *= len[axis] / eps;
            origin.tile[axis] = 0;
            origin.frac[axis] = 0.0;
        }
    }
    let polys: Vec<Poly> = polys
        .iter()
        .map(|p| p.map(|q| [q[0] * scale[0] + shift[0], q[1] * scale[1] + shift[1]]))
        .collect();
    Footprint::from_polys(origin, polys, fp.perimeter, fp.kind)
        .map(|footprint| Piece { footprint, weight })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cell_index_per_mode() {
        assert_eq!(Wrap::Repeat.cell_index(-1, 4), Some(3));
        assert_eq!(Wrap::Repeat.cell_index(9, 4), Some(1));
        assert_eq!(Wrap::Clamp.cell_index(-5, 4), Some(0));
        assert_eq!(Wrap::Clamp.cell_index(7, 4), Some(3));
        assert_eq!(Wrap::Black.cell_index(4, 4), None);
        assert_eq!(Wrap::Mirror.cell_index(-1, 4), Some(0));
        assert_eq!(Wrap::Mirror.cell_index(4, 4), Some(3));
        assert_eq!(Wrap::Mirror.cell_index(8, 4), Some(0));
        assert_eq!(Wrap::from_name("periodic"), Some(Wrap::Repeat));
        assert_eq!(Wrap::from_name("nope"), None);
    }

    #[test]
    fn clamp_pieces_conserve_area() {
        let q = [[-2.0, 0.25], [0.5, 0.25], [0.5, 0.75], [-2.0, 0.75]];
        let fp = Footprint::new(&q).unwrap();
        let ps = pieces(&fp, [Wrap::Clamp, Wrap::Repeat], [8, 8]);
        assert_eq!(ps.len(), 2);
        let total: f64 = ps.iter().map(|p| p.weight * p.footprint.area).sum();
        assert!((total - fp.area).abs() < 1e-12, "{total}");
        // the squashed piece lies within the first half cell
        let sq = ps.iter().find(|p| p.weight > 1.0).unwrap();
        assert!(sq.footprint.bbox.x1 + sq.footprint.origin.frac[0] <= 1.0 / 16.0 + 1e-15);
    }

    #[test]
    fn black_drops_the_outside() {
        let q = [[-1.0, 0.0], [1.0, 0.0], [1.0, 1.0], [-1.0, 1.0]];
        let fp = Footprint::new(&q).unwrap();
        let ps = pieces(&fp, [Wrap::Black, Wrap::Black], [8, 8]);
        let total: f64 = ps.iter().map(|p| p.weight * p.footprint.area).sum();
        assert!((total - 1.0).abs() < 1e-12);
    }
}
