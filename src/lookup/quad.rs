//! The pixel quad `abcd`: a pixel's footprint on the texture plane.
//!
//! # Space
//! Corners are in texture-plane coordinates `(s, t)` in **tile units** (one
//! unit texture per unit square, OpenImageIO's orientation: `t` down), in
//! order around the pixel. Either winding is accepted.
//!
//! # Normalisation
//! [`Footprint::new`] checks the corners and turns the quad into one or two
//! *simple, counter-clockwise* polygons (in a y-up sense; the sign convention
//! only matters for the area's sign) in a **local frame** whose origin is
//! corner `a`:
//! - a simple quad (convex or not) stays one polygon;
//! - a self-intersecting (bow-tie) quad becomes its two triangular lobes,
//!   split at the crossing point, each counted with positive area: the
//!   footprint is the set of points the quad's outline winds around.
//!
//! Coordinates relative to `a` keep the footprint's own precision however far
//! it is from the origin; the integer tile of `a` and `a`'s offset within it
//! are kept separately ([`Origin`]) so grid lines can be placed exactly.

use crate::error::{Error, Result};
use crate::polygon::{Poly, Pt, Rect, perimeter, signed_area};

/// Four corners `a, b, c, d` in texture-plane coordinates (tile units).
pub type Quad = [[f64; 2]; 4];

/// Where the local frame sits: `absolute = tile + frac + local` per axis,
/// with `tile` an integer and `frac` in `[0, 1)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Origin {
    pub tile: [i64; 2],
    pub frac: [f64; 2],
}

impl Origin {
    /// The origin at point `p`, split into integer tile and fraction.
    ///
    /// A coordinate a hair below an integer (`-4.9e-63`) has `p - floor(p)
    /// = 1 - 4.9e-63`, which rounds to 1, outside `[0, 1)`: the local frame
    /// then sat a tile edge too high and the deep levels tiny footprints
    /// read took their cells one off (fuzzing,
    /// `fuzz/regressions/filter_extreme/frac-rounds-to-one`). The fraction
    /// is kept below 1 (`1 - 2^-53`): the origin moves by at most 2^-53 of
    /// a tile, less than the spacing of coordinates beyond 1, and stays in
    /// its tile.
    pub fn at(p: Pt) -> Origin {
        const BELOW_ONE: f64 = 1.0 - f64::EPSILON / 2.0;
        let f = [p[0].floor(), p[1].floor()];
        Origin {
            // Saturating casts: beyond 2^63 tiles nothing is precise anyway,
            // and only the parity of the tile index is ever used from it.
            tile: [f[0] as i64, f[1] as i64],
            frac: [(p[0] - f[0]).min(BELOW_ONE), (p[1] - f[1]).min(BELOW_ONE)],
        }
    }

    /// This origin moved by `d` (local coordinates): the frame for a small
    /// piece far from the footprint's first corner, so the piece's own
    /// coordinates are small and keep their precision.
    pub fn shifted(&self, d: Pt) -> Origin {
        let o = Origin::at([self.frac[0] + d[0], self.frac[1] + d[1]]);
        Origin {
            tile: [
                self.tile[0].saturating_add(o.tile[0]),
                self.tile[1].saturating_add(o.tile[1]),
            ],
            frac: o.frac,
        }
    }
}

/// What kind of footprint the quad turned out to be.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A proper area footprint.
    Area,
    /// All corners collinear (zero area): filtered as a line sample.
    Line,
    /// All corners coincide: filtered as a point sample.
    Point,
}

/// Relative area below which a quad counts as degenerate: a quad whose area
/// is under `1e-10` of its bounding box's squared extent is a line for every
/// practical purpose, and its area could not be computed to better than a
/// few digits anyway.
pub const DEGENERATE_AREA: f64 = 1e-10;

/// Extent (tiles) below which a quad is a point sample. Far below any
/// texel, and large enough that a line sample's area (`~ 2e-7 ext^2`) stays
/// a normal float: a 1e-299-long quad used to give an area of 0 and a NaN
/// colour (found by fuzzing, `fuzz/regressions/filter/`).
pub const MIN_EXTENT: f64 = 1e-100;

/// Half-width, relative to its length, of the thin rectangle a line sample
/// is integrated over.
pub const LINE_HALF_WIDTH: f64 = 1e-7;

/// A checked, normalised footprint.
///
/// Its parts are one or two **convex** CCW polygons: a convex quad stays
/// whole; a non-convex simple quad is split along the diagonal from its
/// reflex corner (which always lies inside it); a bow-tie becomes its two
/// lobes. Convex parts keep every clipped polygon small (a convex polygon
/// gains at most one vertex per cut) and the clipping exact.
#[derive(Clone, Copy, Debug)]
pub struct Footprint {
    pub origin: Origin,
    parts: [Poly; 2],
    count: usize,
    bounds: [Rect; 2],
    areas: [f64; 2],
    /// Bounding box of the whole footprint (local).
    pub bbox: Rect,
    /// Total area `S_pp` (tile units squared).
    pub area: f64,
    /// Perimeter `P_pp` of the quad's outline (tile units).
    pub perimeter: f64,
    pub kind: Kind,
    /// The quad's corners `a b c d` in the local frame (`a` at the
    /// origin), for an area footprint: its polygons' points are these
    /// values, so an outline can tell the quad's sides
    /// ([`crate::lookup::shared_sides`]).
    pub(crate) corners: Option<[Pt; 4]>,
}

/// Orientation of `c` against the line `a -> b`: positive when `a, b, c`
/// turn counter-clockwise (y up), negative clockwise, 0 collinear. The sign
/// is exact (Shewchuk's adaptive predicate); the value is the determinant
/// to about the last bit.
fn orient(a: Pt, b: Pt, c: Pt) -> f64 {
    let p = |p: Pt| robust::Coord { x: p[0], y: p[1] };
    robust::orient2d(p(a), p(b), p(c))
}

/// Strictly opposite signs (a zero is on neither side).
fn opposite(a: f64, b: f64) -> bool {
    (a < 0.0 && b > 0.0) || (a > 0.0 && b < 0.0)
}

/// Proper crossing point of segments `p0-p1` and `q0-q1`, if they cross in
/// their interiors. Decided by exact orientation signs: a crossing a hair
/// from a segment's end is still one (the ratio test `0 < u < 1` rounded
/// such a `u` to 1, and the bow-tie was then split as a simple quad into
/// overlapping triangles: found by fuzzing,
/// `fuzz/regressions/filter_extreme/near-crossing-bow-tie-area`). The point
/// is placed by the parameter along `p0-p1`, which the signs keep in
/// `[0, 1]`.
fn crossing(p0: Pt, p1: Pt, q0: Pt, q1: Pt) -> Option<Pt> {
    if !opposite(orient(p0, p1, q0), orient(p0, p1, q1)) {
        return None;
    }
    let (d0, d1) = (orient(q0, q1, p0), orient(q0, q1, p1));
    if !opposite(d0, d1) {
        return None;
    }
    let t = d0 / (d0 - d1);
    Some([p0[0] + t * (p1[0] - p0[0]), p0[1] + t * (p1[1] - p0[1])])
}

/// Write `pts` into `out` counter-clockwise; returns its signed area,
/// computed on the points as stored (a reversed polygon's fan starts at
/// another vertex, so its area is recomputed, not negated: every later
/// `signed_area()` of the part gives this same value).
fn ccw_into(pts: &[Pt], out: &mut Poly) -> f64 {
    out.len = pts.len();
    out.pts[..pts.len()].copy_from_slice(pts);
    let a = out.signed_area();
    if a < 0.0 {
        out.pts[..pts.len()].reverse();
        return out.signed_area();
    }
    a
}

fn ccw(pts: &[Pt]) -> Poly {
    let mut p = Poly::EMPTY;
    ccw_into(pts, &mut p);
    p
}

/// The quad's parts as one or two convex CCW polygons, written into
/// `parts` with their signed areas in `areas`; returns how many. A
/// bow-tie gives its two lobes split at the crossing point; a simple quad
/// gives itself, or two triangles split at the reflex corner (found by
/// exact orientation, so a corner a hair from straight is classified
/// right). Written in place: the parts are built for every lookup, and a
/// pair of [`Poly`]s is half a kilobyte to move.
fn convex_parts(q: &[Pt; 4], parts: &mut [Poly; 2], areas: &mut [f64; 2]) -> usize {
    let [la, lb, lc, ld] = *q;
    let mut two = |p0: &[Pt], p1: &[Pt]| {
        let [a0, a1] = parts;
        areas[0] = ccw_into(p0, a0);
        areas[1] = ccw_into(p1, a1);
        2
    };
    if let Some(x) = crossing(la, lb, lc, ld) {
        return two(&[x, lb, lc], &[x, ld, la]);
    }
    if let Some(x) = crossing(lb, lc, ld, la) {
        return two(&[la, lb, x], &[x, lc, ld]);
    }
    let area = signed_area(q);
    // a straight corner (turn 0) is not reflex
    let reflex = |i: usize| opposite(orient(q[(i + 3) % 4], q[i], q[(i + 1) % 4]), area);
    match (0..4).find(|&i| reflex(i)) {
        None => {
            areas[0] = ccw_into(q, &mut parts[0]);
            1
        }
        Some(r) => two(
            &[q[r], q[(r + 1) % 4], q[(r + 2) % 4]],
            &[q[(r + 2) % 4], q[(r + 3) % 4], q[r]],
        ),
    }
}

/// Largest `|s|`, `|t|` of a quad corner accepted, in tiles: 2^53. Beyond
/// it an `f64` holds no position inside a tile, so no footprint there can
/// be placed on the texture; accepting such corners let the descent over
/// super-tile squares run without end (found by fuzzing,
/// `fuzz/regressions/filter/`).
pub const MAX_COORD: f64 = 9_007_199_254_740_992.0;

impl Footprint {
    /// Check a quad and normalise it. Non-finite corners are an error;
    /// corners beyond [`MAX_COORD`] are an invalid argument.
    #[inline]
    pub fn new(quad: &Quad) -> Result<Footprint> {
        if quad.iter().flatten().any(|v| !v.is_finite()) {
            return Err(Error::NonFinite("quad corner"));
        }
        if quad.iter().flatten().any(|v| v.abs() > MAX_COORD) {
            return Err(Error::InvalidArgument(
                "quad corner beyond 2^53 tiles from the origin".into(),
            ));
        }
        let origin = Origin::at(quad[0]);
        let a = quad[0];
        let local: [Pt; 4] = quad.map(|p| [p[0] - a[0], p[1] - a[1]]);
        if local.iter().flatten().any(|v| !v.is_finite()) {
            // corners at opposite ends of the f64 range overflow the difference
            return Err(Error::InvalidArgument("quad corners too far apart".into()));
        }
        let bbox = Rect::bounding(&local);
        let ext = (bbox.x1 - bbox.x0).max(bbox.y1 - bbox.y0);
        let mut fp = Footprint {
            origin,
            parts: [Poly::EMPTY; 2],
            count: 0,
            bounds: [bbox; 2],
            areas: [0.0; 2],
            bbox,
            area: 0.0,
            perimeter: perimeter(&local),
            kind: Kind::Area,
            corners: Some(local),
        };
        let mut areas = [0.0; 2];
        let n = convex_parts(&local, &mut fp.parts, &mut areas);
        let area: f64 = areas[..n].iter().map(|a| a.abs()).sum();
        if ext < MIN_EXTENT {
            return Ok(Self::point(origin));
        }
        if area.is_nan() || area <= DEGENERATE_AREA * ext * ext {
            return Ok(Self::line(origin, &local));
        }
        // keep the parts of positive area, in order (as `from_polys`)
        for (i, &a) in areas[..n].iter().enumerate() {
            if a > 0.0 {
                if fp.count < i {
                    fp.parts[fp.count] = fp.parts[i];
                }
                fp.bounds[fp.count] = Rect::bounding(fp.parts[fp.count].points());
                fp.areas[fp.count] = a;
                fp.area += a;
                fp.count += 1;
            }
        }
        if fp.count == 0 {
            return Err(Error::InvalidArgument("quad has no area".into()));
        }
        Ok(fp)
    }

    /// A point sample at the local origin: a square far below any texel so
    /// it picks the one cell containing the point.
    fn point(origin: Origin) -> Footprint {
        let e = 1e-12;
        let sq = [[0.0, 0.0], [e, 0.0], [e, e], [0.0, e]];
        Self::from_rect_pts(origin, &sq, Kind::Point)
    }

    /// A line sample: the segment between the two corners farthest apart,
    /// widened to a rectangle of half-width [`LINE_HALF_WIDTH`] x length.
    pub(crate) fn line(origin: Origin, local: &[Pt]) -> Footprint {
        let mut best = (0.0, 0, 1);
        for i in 0..local.len() {
            for j in i + 1..local.len() {
                let d = (local[j][0] - local[i][0]).hypot(local[j][1] - local[i][1]);
                if d > best.0 {
                    best = (d, i, j);
                }
            }
        }
        let (len, i, j) = best;
        let (p, q) = (local[i], local[j]);
        let h = LINE_HALF_WIDTH * len;
        let n = [-(q[1] - p[1]) / len * h, (q[0] - p[0]) / len * h];
        let pts = [
            [p[0] - n[0], p[1] - n[1]],
            [q[0] - n[0], q[1] - n[1]],
            [q[0] + n[0], q[1] + n[1]],
            [p[0] + n[0], p[1] + n[1]],
        ];
        Self::from_rect_pts(origin, &pts, Kind::Line)
    }

    fn from_rect_pts(origin: Origin, pts: &[Pt; 4], kind: Kind) -> Footprint {
        let poly = ccw(pts);
        let area = poly.signed_area().abs();
        let bbox = Rect::bounding(pts);
        Footprint {
            origin,
            parts: [poly, poly],
            count: 1,
            bounds: [bbox; 2],
            areas: [area, 0.0],
            bbox,
            area,
            perimeter: perimeter(pts),
            kind,
            corners: None,
        }
    }

    /// The convex CCW parts (local coordinates).
    #[inline]
    pub fn polys(&self) -> &[Poly] {
        &self.parts[..self.count]
    }

    /// A footprint from already-normalised CCW polygons (clipped or mapped
    /// pieces of another footprint), keeping its perimeter and kind for the
    /// level computation. `None` when nothing of positive area remains.
    pub fn from_polys(
        origin: Origin,
        polys: impl IntoIterator<Item = Poly>,
        perimeter: f64,
        kind: Kind,
    ) -> Option<Footprint> {
        let mut fp = Footprint {
            origin,
            parts: [Poly::EMPTY; 2],
            count: 0,
            bounds: [Rect {
                x0: 0.0,
                y0: 0.0,
                x1: 0.0,
                y1: 0.0,
            }; 2],
            areas: [0.0; 2],
            bbox: Rect::bounding(&[]),
            area: 0.0,
            perimeter,
            kind,
            corners: None,
        };
        for p in polys.into_iter().filter(|p| p.signed_area() > 0.0).take(2) {
            let b = Rect::bounding(p.points());
            fp.parts[fp.count] = p;
            fp.bounds[fp.count] = b;
            fp.areas[fp.count] = p.signed_area();
            fp.area += fp.areas[fp.count];
            fp.bbox = Rect {
                x0: fp.bbox.x0.min(b.x0),
                y0: fp.bbox.y0.min(b.y0),
                x1: fp.bbox.x1.max(b.x1),
                y1: fp.bbox.y1.max(b.y1),
            };
            fp.count += 1;
        }
        (fp.count > 0).then_some(fp)
    }

    /// Area of the footprint inside a rectangle (local coordinates).
    #[inline]
    pub fn area_in(&self, r: &Rect) -> f64 {
        let mut a = 0.0;
        for i in 0..self.count {
            let (p, b, ar) = (&self.parts[i], &self.bounds[i], &self.areas[i]);
            if b.x0 >= r.x1 || b.x1 <= r.x0 || b.y0 >= r.y1 || b.y1 <= r.y0 {
                continue;
            }
            a += if r.contains_rect(b) {
                *ar
            } else {
                p.clip_rect(r).signed_area()
            };
        }
        a.max(0.0)
    }

    /// The footprint's polygons clipped to a rectangle (local coordinates).
    pub fn clip(&self, r: &Rect) -> Vec<Poly> {
        self.polys()
            .iter()
            .map(|p| p.clip_rect(r))
            .filter(|p| p.len >= 3)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn convex_quad_either_winding() {
        let q: Quad = [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]];
        let f = Footprint::new(&q).unwrap();
        assert_eq!(f.kind, Kind::Area);
        assert_eq!(f.area, 2.0);
        assert_eq!(f.perimeter, 6.0);
        let r: Quad = [q[0], q[3], q[2], q[1]];
        assert_eq!(Footprint::new(&r).unwrap().area, 2.0);
    }

    #[test]
    fn bow_tie_splits_into_two_lobes() {
        // a-b-c-d crossing at (1, 0.5): two triangles of area 0.5 each
        let q: Quad = [[0.0, 0.0], [2.0, 1.0], [2.0, 0.0], [0.0, 1.0]];
        let f = Footprint::new(&q).unwrap();
        assert_eq!(f.polys().len(), 2);
        assert!((f.area - 1.0).abs() < 1e-15);
        assert!(f.areas.iter().all(|a| (a - 0.5).abs() < 1e-15));
    }

    #[test]
    fn origin_a_hair_below_a_tile_edge_keeps_frac_below_one() {
        let below_one = 1.0 - f64::EPSILON / 2.0;
        for (v, tile, frac) in [
            (-4.861_730_686_041_259e-63, -1, below_one),
            (-1e-300, -1, below_one),
            (-1e-17, -1, below_one),
            (-0.25, -1, 0.75),
            (3.0 - 1e-17, 3, 0.0),
            (2.5, 2, 0.5),
        ] {
            let o = Origin::at([v, 0.5]);
            assert_eq!((o.tile[0], o.frac[0]), (tile, frac), "{v:e}");
            assert!(o.frac[0] < 1.0 && o.frac[1] == 0.5);
        }
    }

    /// A bow-tie whose crossing lies 1e-63 from a corner (fuzzing's
    /// `near-crossing-bow-tie-area`): two lobes, the area of the triangle
    /// they nearly are, not the 11 times larger area of two overlapping
    /// triangles.
    #[test]
    fn bow_tie_crossing_a_hair_from_a_corner_is_a_bow_tie() {
        let q: Quad = [
            [0.300_000_000_000_010_5, 4.667_308_284_293_609e-62],
            [1.039_778_002_35e-312, 1.039_777_937_573e-312],
            [0.0, 0.299_999_999_813_735_5],
            [0.05, 5.388_205_013e-315],
        ];
        let f = Footprint::new(&q).unwrap();
        assert_eq!(f.kind, Kind::Area);
        // the triangle (0, 0), (0, c.t), (0.05, 0)
        let want = 0.5 * 0.05 * q[2][1];
        assert!((f.area - want).abs() < 1e-15, "{} vs {want}", f.area);
        // the same corners with the sliver gone: D on AB, the same triangle
        let clean: Quad = [[0.3, 0.0], [0.0, 0.0], [0.0, 0.3], [0.05, 0.0]];
        let f = Footprint::new(&clean).unwrap();
        assert!((f.area - 0.0075).abs() < 1e-15, "{}", f.area);
    }

    #[test]
    fn non_convex_quad_splits_at_its_reflex_corner() {
        // arrowhead with reflex corner d = (1, 2): area 4 (two triangles of 2)
        let q: Quad = [[0.0, 0.0], [4.0, 2.0], [0.0, 4.0], [1.0, 2.0]];
        let f = Footprint::new(&q).unwrap();
        assert_eq!(f.polys().len(), 2);
        assert!((f.area - 6.0).abs() < 1e-12, "{}", f.area);
        let convex: Quad = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        assert_eq!(Footprint::new(&convex).unwrap().polys().len(), 1);
    }

    #[test]
    fn degenerate_quads_become_line_or_point() {
        let p = [3.5, -2.25];
        assert_eq!(Footprint::new(&[p; 4]).unwrap().kind, Kind::Point);
        let line: Quad = [[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [0.5, 0.5]];
        let f = Footprint::new(&line).unwrap();
        assert_eq!(f.kind, Kind::Line);
        // a rectangle 2 * 1e-7 * len wide along the segment (len = 2 sqrt 2)
        assert!(
            (f.area - 2.0 * LINE_HALF_WIDTH * 8.0).abs() < 1e-12,
            "{}",
            f.area
        );
    }

    #[test]
    fn non_finite_is_an_error() {
        let mut q: Quad = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        q[2][1] = f64::NAN;
        assert!(matches!(Footprint::new(&q), Err(Error::NonFinite(_))));
        q[2][1] = f64::INFINITY;
        assert!(Footprint::new(&q).is_err());
        let far: Quad = [[-1e308, 0.0], [1e308, 0.0], [1e308, 1.0], [-1e308, 1.0]];
        assert!(Footprint::new(&far).is_err());
        // subnormal extents: a point sample, not a zero-area line
        let tiny: Quad = [
            [5e-312, 1e-311],
            [1e-315, 4.8e-299],
            [8.7e-311, 5e-312],
            [7e-304, 2e-312],
        ];
        let f = Footprint::new(&tiny).unwrap();
        assert_eq!(f.kind, Kind::Point);
        assert!(f.area > 0.0 && f.area.is_normal());
        let m = MAX_COORD;
        let edge: Quad = [[-m, 0.0], [m, 0.0], [m, 1.0], [-m, 1.0]];
        assert!(Footprint::new(&edge).is_ok());
        let beyond: Quad = [[0.0, 0.0], [1.0, 0.0], [2.0 * m, 1.0], [0.0, 1.0]];
        assert!(matches!(
            Footprint::new(&beyond),
            Err(Error::InvalidArgument(_))
        ));
    }

    #[test]
    fn far_from_origin_keeps_small_footprints_exact() {
        // offsets exactly representable next to 1e7 (ulp 2^-29)
        let o = 1.0e7 + 0.25;
        let e = (-25f64).exp2();
        let q: Quad = [[o, o], [o + e, o], [o + e, o + e], [o, o + e]];
        let f = Footprint::new(&q).unwrap();
        assert_eq!(f.origin.tile, [10_000_000, 10_000_000]);
        assert_eq!(f.origin.frac, [0.25, 0.25]);
        assert!((f.area - e * e).abs() / (e * e) < 1e-6);
    }
}
