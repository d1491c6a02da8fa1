//! Planar polygon geometry in f64: clipping to axis-aligned rectangles, area
//! and first/second moments.
//!
//! Coordinates are whatever space the caller works in (the integrator uses
//! texture-plane coordinates relative to a local origin near the footprint so
//! that small footprints keep full precision far from the origin).
//!
//! # Exactness
//! Clipping a *simple* polygon (convex or not) against a rectangle with
//! Sutherland–Hodgman may leave zero-width "bridges" along the rectangle's
//! sides where the true intersection has several pieces, but the signed area
//! and every moment of the result equal those of the true intersection,
//! because bridges are traversed once in each direction. Areas and moments are
//! all the integrator takes from a clipped polygon.

/// A point in the plane.
pub type Pt = [f64; 2];

/// An axis-aligned rectangle `[x0, x1] x [y0, y1]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rect {
    pub x0: f64,
    pub y0: f64,
    pub x1: f64,
    pub y1: f64,
}

impl Rect {
    #[inline]
    pub fn area(&self) -> f64 {
        (self.x1 - self.x0).max(0.0) * (self.y1 - self.y0).max(0.0)
    }

    #[inline]
    pub fn intersect(&self, o: &Rect) -> Rect {
        Rect {
            x0: self.x0.max(o.x0),
            y0: self.y0.max(o.y0),
            x1: self.x1.min(o.x1),
            y1: self.y1.min(o.y1),
        }
    }

    #[inline]
    pub fn is_empty(&self) -> bool {
        !(self.x1 > self.x0 && self.y1 > self.y0)
    }

    /// Bounding box of points (empty input gives an inverted box).
    pub fn bounding(pts: &[Pt]) -> Rect {
        let mut r = Rect {
            x0: f64::INFINITY,
            y0: f64::INFINITY,
            x1: f64::NEG_INFINITY,
            y1: f64::NEG_INFINITY,
        };
        for p in pts {
            r.x0 = r.x0.min(p[0]);
            r.y0 = r.y0.min(p[1]);
            r.x1 = r.x1.max(p[0]);
            r.y1 = r.y1.max(p[1]);
        }
        r
    }

    #[inline]
    pub fn contains_rect(&self, o: &Rect) -> bool {
        o.x0 >= self.x0 && o.x1 <= self.x1 && o.y0 >= self.y0 && o.y1 <= self.y1
    }
}

/// Capacity of a [`Poly`].
///
/// The integrator clips only convex polygons (footprints are split into
/// convex parts), and a half-plane cut adds at most one vertex to a convex
/// polygon: a quad cut by up to 4 wrap half-planes and a rectangle's 4 sides
/// has at most 4 + 8 = 12 vertices. Pushing past capacity (only a caller
/// clipping a non-convex polygon could) drops vertices instead of indexing
/// out of bounds.
pub const MAX_CLIPPED: usize = 16;

/// A small fixed-capacity polygon, so clipping in the hot loop allocates
/// nothing.
#[derive(Clone, Copy, Debug)]
pub struct Poly {
    pub len: usize,
    pub pts: [Pt; MAX_CLIPPED],
}

impl Poly {
    /// No vertices.
    pub const EMPTY: Poly = Poly {
        len: 0,
        pts: [[0.0; 2]; MAX_CLIPPED],
    };

    pub fn new(pts: &[Pt]) -> Poly {
        let mut p = Poly {
            len: pts.len().min(MAX_CLIPPED),
            ..Poly::EMPTY
        };
        p.pts[..p.len].copy_from_slice(&pts[..p.len]);
        p
    }

    #[inline]
    pub fn points(&self) -> &[Pt] {
        &self.pts[..self.len]
    }

    #[inline]
    fn push(&mut self, p: Pt) {
        // Capacity is sized for <= 4 input vertices and 4 cuts; a longer
        // result cannot arise, but never index out of bounds if it did.
        if self.len < MAX_CLIPPED {
            self.pts[self.len] = p;
            self.len += 1;
        }
    }

    /// Clip against one axis-aligned half-plane into `out` (overwritten):
    /// keep `coord(p, axis) >= v` when `keep_above`, else `<= v`.
    fn clip_axis_into(&self, out: &mut Poly, axis: usize, v: f64, keep_above: bool) {
        out.len = 0;
        let n = self.len;
        if n == 0 {
            return;
        }
        let inside = |p: &Pt| {
            if keep_above {
                p[axis] >= v
            } else {
                p[axis] <= v
            }
        };
        let mut prev = self.pts[n - 1];
        let mut prev_in = inside(&prev);
        for &cur in &self.pts[..n] {
            let cur_in = inside(&cur);
            if cur_in != prev_in {
                out.push(cross_axis(prev, cur, axis, v));
            }
            if cur_in {
                out.push(cur);
            }
            prev = cur;
            prev_in = cur_in;
        }
    }

    fn clip_axis(&self, axis: usize, v: f64, keep_above: bool) -> Poly {
        let mut out = Poly::EMPTY;
        self.clip_axis_into(&mut out, axis, v, keep_above);
        out
    }

    /// The polygon clipped to a rectangle (Sutherland–Hodgman).
    pub fn clip_rect(&self, r: &Rect) -> Poly {
        let mut out = Poly::EMPTY;
        self.clip_rect_into(r, &mut out);
        out
    }

    /// [`Poly::clip_rect`] into `out` (overwritten). Passes whose line the
    /// polygon does not cross are skipped, and the passes alternate between
    /// `out` and one scratch buffer, ordered so the last lands in `out`:
    /// the descent clips a part per tree square, and copying the 264-byte
    /// polygons between buffers was a tenth of a lookup's time.
    pub fn clip_rect_into(&self, r: &Rect, out: &mut Poly) {
        let b = Rect::bounding(self.points());
        let cuts = [
            (b.x0 < r.x0, 0, r.x0, true),
            (b.x1 > r.x1, 0, r.x1, false),
            (b.y0 < r.y0, 1, r.y0, true),
            (b.y1 > r.y1, 1, r.y1, false),
        ];
        let mut left = cuts.iter().filter(|c| c.0).count();
        if left == 0 {
            // the points only: `out`'s slots past `len` are never read
            out.len = self.len;
            out.pts[..self.len].copy_from_slice(self.points());
            return;
        }
        if left == 1 {
            // one pass, straight into `out`: no scratch polygon to clear
            if let Some(&(_, axis, v, above)) = cuts.iter().find(|c| c.0) {
                self.clip_axis_into(out, axis, v, above);
            }
            return;
        }
        let mut scratch = Poly::EMPTY;
        let mut from_self = true;
        for &(needed, axis, v, above) in &cuts {
            if !needed {
                continue;
            }
            // an odd number of passes left ends in `out`; after the first,
            // the source is the buffer the previous pass wrote, the other one
            let to_out = left % 2 == 1;
            match (from_self, to_out) {
                (true, true) => self.clip_axis_into(out, axis, v, above),
                (true, false) => self.clip_axis_into(&mut scratch, axis, v, above),
                (false, true) => scratch.clip_axis_into(out, axis, v, above),
                (false, false) => out.clip_axis_into(&mut scratch, axis, v, above),
            }
            from_self = false;
            left -= 1;
        }
    }

    /// Area of the part of the polygon inside `r`, without building it when
    /// the answer is trivial (disjoint, or polygon inside `r`).
    pub fn area_in(&self, r: &Rect) -> f64 {
        let b = Rect::bounding(self.points());
        if b.x0 >= r.x1 || b.x1 <= r.x0 || b.y0 >= r.y1 || b.y1 <= r.y0 {
            return 0.0;
        }
        if r.contains_rect(&b) {
            return self.signed_area();
        }
        self.clip_rect(r).signed_area()
    }

    /// The part of a convex polygon where the affine function `f` is `>= 0`
    /// (Sutherland–Hodgman against one line; a convex polygon gains at most
    /// one vertex a cut).
    pub fn clip_side(&self, f: impl Fn(Pt) -> f64) -> Poly {
        let mut out = Poly::EMPTY;
        let pts = self.points();
        for (i, &a) in pts.iter().enumerate() {
            let b = pts[(i + 1) % pts.len()];
            let (fa, fb) = (f(a), f(b));
            if fa >= 0.0 {
                out.push(a);
            }
            if (fa < 0.0) != (fb < 0.0) {
                out.push(crossing(a, b, fa, fb));
            }
        }
        out
    }

    /// A convex polygon cut by the zero line of the affine function `f`:
    /// `(f <= 0 part, f >= 0 part)`, each as [`Poly::clip_side`] would give
    /// it, for one pass. The crossing points are computed once and shared,
    /// so the two parts meet exactly; a vertex on the line goes to both.
    pub fn split_side(&self, f: impl Fn(Pt) -> f64) -> (Poly, Poly) {
        let (mut below, mut above) = (Poly::EMPTY, Poly::EMPTY);
        let pts = self.points();
        for (i, &a) in pts.iter().enumerate() {
            let b = pts[(i + 1) % pts.len()];
            let (fa, fb) = (f(a), f(b));
            if fa <= 0.0 {
                below.push(a);
            }
            if fa >= 0.0 {
                above.push(a);
            }
            if (fa < 0.0 && fb > 0.0) || (fa > 0.0 && fb < 0.0) {
                let x = crossing(a, b, fa, fb);
                below.push(x);
                above.push(x);
            }
        }
        (below, above)
    }

    /// Clip to a half-plane `x >= v` / `x <= v` (axis 0) or on `y` (axis 1).
    pub fn clip_half(&self, axis: usize, v: f64, keep_above: bool) -> Poly {
        self.clip_axis(axis, v, keep_above)
    }

    /// Signed area (positive counter-clockwise in a y-up frame).
    pub fn signed_area(&self) -> f64 {
        signed_area(self.points())
    }

    /// Signed area of the polygon with `f` applied to every vertex: the
    /// same sum as `self.map(f).signed_area()`, without building the copy.
    pub fn mapped_signed_area(&self, f: impl Fn(Pt) -> Pt) -> f64 {
        fan_area(self.points(), f)
    }

    /// Apply `f` to every vertex.
    pub fn map(&self, f: impl Fn(Pt) -> Pt) -> Poly {
        let mut p = *self;
        for q in &mut p.pts[..p.len] {
            *q = f(*q);
        }
        p
    }
}

/// The point where segment `a`-`b` crosses the line `coord[axis] == v`.
/// The crossing coordinate is set exactly to `v`, so clipped pieces tile the
/// plane without gaps.
#[inline]
fn cross_axis(a: Pt, b: Pt, axis: usize, v: f64) -> Pt {
    let other = 1 - axis;
    let t = (v - a[axis]) / (b[axis] - a[axis]);
    let mut p = [0.0; 2];
    p[axis] = v;
    p[other] = a[other] + t * (b[other] - a[other]);
    p
}

/// Shoelace area of a closed polygon, computed relative to its first vertex so
/// that the result keeps its relative precision for tiny polygons far from
/// the origin.
pub fn signed_area(pts: &[Pt]) -> f64 {
    fan_area(pts, |p| p)
}

/// Where the segment `a -> b` crosses the zero line of an affine function
/// whose values at its ends, `fa` and `fb`, have opposite signs: the
/// Sutherland–Hodgman cut [`Poly::clip_side`] and [`Poly::split_side`]
/// make, for callers that must find the same point.
#[inline]
pub fn crossing(a: Pt, b: Pt, fa: f64, fb: f64) -> Pt {
    let t = fa / (fa - fb);
    [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
}

/// Shoelace sum over the fan from the first vertex (about it, so it keeps
/// its precision far from the origin), of the vertices mapped by `f`, each
/// once.
#[inline]
fn fan_area(pts: &[Pt], f: impl Fn(Pt) -> Pt) -> f64 {
    if pts.len() < 3 {
        return 0.0;
    }
    let o = f(pts[0]);
    let mut prev = f(pts[1]);
    let mut acc = 0.0;
    for &q in &pts[2..] {
        let cur = f(q);
        let (ax, ay) = (prev[0] - o[0], prev[1] - o[1]);
        let (bx, by) = (cur[0] - o[0], cur[1] - o[1]);
        acc += ax * by - bx * ay;
        prev = cur;
    }
    0.5 * acc
}

/// Perimeter of a closed polygon.
pub fn perimeter(pts: &[Pt]) -> f64 {
    let n = pts.len();
    (0..n)
        .map(|i| {
            let a = pts[i];
            let b = pts[(i + 1) % n];
            (b[0] - a[0]).hypot(b[1] - a[1])
        })
        .sum()
}

/// Moments `[∫1, ∫x, ∫y, ∫xy]` over a closed polygon, about the origin `o`
/// (coordinates are taken relative to `o`), by Green's theorem. Signed like
/// [`signed_area`].
///
/// Computed about the polygon's first vertex `p` and moved to `o` by the
/// parallel-axis rule, so a tiny polygon far from `o` keeps its precision:
/// `∫(x-o) = ∫(x-p) + (p-o) A`, and
/// `∫(x-o)(y-o) = ∫(x-p)(y-p) + (py-oy) ∫(x-p) + (px-ox) ∫(y-p) + (px-ox)(py-oy) A`.
pub fn moments(pts: &[Pt], o: Pt) -> [f64; 4] {
    let n = pts.len();
    if n < 3 {
        return [0.0; 4];
    }
    let p = pts[0];
    let mut m = [0.0; 4];
    for i in 0..n {
        let (x0, y0) = (pts[i][0] - p[0], pts[i][1] - p[1]);
        let j = (i + 1) % n;
        let (x1, y1) = (pts[j][0] - p[0], pts[j][1] - p[1]);
        let c = x0 * y1 - x1 * y0;
        m[0] += c;
        m[1] += (x0 + x1) * c;
        m[2] += (y0 + y1) * c;
        m[3] += (x0 * y1 + 2.0 * x0 * y0 + 2.0 * x1 * y1 + x1 * y0) * c;
    }
    let (a, mx, my, mxy) = (m[0] / 2.0, m[1] / 6.0, m[2] / 6.0, m[3] / 24.0);
    let (dx, dy) = (p[0] - o[0], p[1] - o[1]);
    [
        a,
        mx + dx * a,
        my + dy * a,
        mxy + dy * mx + dx * my + dx * dy * a,
    ]
}

/// Whether point `p` lies inside a closed polygon under the nonzero rule.
pub fn contains(pts: &[Pt], p: Pt) -> bool {
    let n = pts.len();
    let mut winding = 0i32;
    for i in 0..n {
        let a = pts[i];
        let b = pts[(i + 1) % n];
        let side = (b[0] - a[0]) * (p[1] - a[1]) - (p[0] - a[0]) * (b[1] - a[1]);
        if a[1] <= p[1] {
            if b[1] > p[1] && side > 0.0 {
                winding += 1;
            }
        } else if b[1] <= p[1] && side < 0.0 {
            winding -= 1;
        }
    }
    winding != 0
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Splitting gives both sides `clip_side` gives, sharing the crossing
    /// points: the parts' areas add up to the whole, and a line missing the
    /// polygon leaves it whole on one side and nothing on the other.
    #[test]
    fn split_side_is_both_clips() {
        let quad = Poly::new(&[[0.1, 0.2], [2.3, -0.4], [2.9, 1.7], [-0.6, 1.1]]);
        let whole = quad.signed_area();
        for (g, h, c) in [
            (1.0, 0.0, 1.0),
            (0.3, -0.8, 0.1),
            (-0.5, 1.0, 0.6),
            (1.0, 1.0, 0.3),  // through vertex [0.1, 0.2]
            (0.0, 1.0, -0.4), // along the vertex at y = -0.4
            (1.0, 0.0, 5.0),  // misses: all below
            (1.0, 0.0, -5.0), // misses: all above
        ] {
            let f = |p: Pt| g * p[0] + h * p[1] - c;
            let (below, above) = quad.split_side(f);
            let want_above = quad.clip_side(f).signed_area();
            let want_below = quad.clip_side(|p| -f(p)).signed_area();
            assert!(
                (above.signed_area() - want_above).abs() < 1e-12,
                "{g} {h} {c}"
            );
            assert!(
                (below.signed_area() - want_below).abs() < 1e-12,
                "{g} {h} {c}"
            );
            assert!(
                (below.signed_area() + above.signed_area() - whole).abs() < 1e-12,
                "{g} {h} {c}"
            );
            // where the line cuts the polygon the parts share two points,
            // bit for bit; every other vertex is on its own part's side
            let shared = below
                .points()
                .iter()
                .filter(|p| above.points().contains(p))
                .count();
            if want_above > 1e-9 && want_below > 1e-9 {
                assert_eq!(shared, 2, "{g} {h} {c}");
            }
            for p in below.points() {
                assert!(f(*p) < 0.0 || above.points().contains(p), "{p:?}");
            }
            for p in above.points() {
                assert!(f(*p) > 0.0 || below.points().contains(p), "{p:?}");
            }
        }
    }

    /// Clipping into a buffer gives the passes one by one, whatever the
    /// number of passes (the buffers alternate by its parity) and whatever
    /// the buffer held.
    #[test]
    fn clip_rect_into_is_the_passes_one_by_one() {
        let quad = Poly::new(&[[0.1, 0.2], [2.3, -0.4], [2.9, 1.7], [-0.6, 1.1]]);
        let mut dirty = Poly::new(&[[9.0, 9.0]; 7]);
        for r in [
            Rect {
                x0: -1.0,
                y0: -1.0,
                x1: 4.0,
                y1: 4.0,
            },
            Rect {
                x0: 0.5,
                y0: -1.0,
                x1: 4.0,
                y1: 4.0,
            },
            Rect {
                x0: 0.5,
                y0: -1.0,
                x1: 2.0,
                y1: 4.0,
            },
            Rect {
                x0: 0.5,
                y0: 0.0,
                x1: 2.0,
                y1: 4.0,
            },
            Rect {
                x0: 0.5,
                y0: 0.0,
                x1: 2.0,
                y1: 1.0,
            },
        ] {
            let want = quad
                .clip_half(0, r.x0, true)
                .clip_half(0, r.x1, false)
                .clip_half(1, r.y0, true)
                .clip_half(1, r.y1, false);
            quad.clip_rect_into(&r, &mut dirty);
            assert_eq!(dirty.points(), want.points(), "{r:?}");
        }
    }

    #[test]
    fn area_and_moments_of_unit_square() {
        let sq = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        assert_eq!(signed_area(&sq), 1.0);
        let m = moments(&sq, [0.0, 0.0]);
        assert!((m[0] - 1.0).abs() < 1e-15);
        assert!((m[1] - 0.5).abs() < 1e-15);
        assert!((m[2] - 0.5).abs() < 1e-15);
        assert!((m[3] - 0.25).abs() < 1e-15);
        assert_eq!(perimeter(&sq), 4.0);
    }

    #[test]
    fn clipping_a_triangle_to_a_rect() {
        // right triangle (0,0),(2,0),(0,2) clipped to [0,1]^2 keeps 1 - 0 = area 1
        let tri = Poly::new(&[[0.0, 0.0], [2.0, 0.0], [0.0, 2.0]]);
        let c = tri.clip_rect(&Rect {
            x0: 0.0,
            y0: 0.0,
            x1: 1.0,
            y1: 1.0,
        });
        assert!((c.signed_area() - 1.0).abs() < 1e-15);
        let c = tri.clip_rect(&Rect {
            x0: 1.0,
            y0: 1.0,
            x1: 2.0,
            y1: 2.0,
        });
        assert!(c.signed_area().abs() < 1e-15);
    }

    #[test]
    fn clipping_a_concave_quad_keeps_its_area() {
        // an arrowhead; clip by a window that cuts it into two pieces
        let q = Poly::new(&[[0.0, 0.0], [4.0, 2.0], [0.0, 4.0], [1.0, 2.0]]);
        let total = q.signed_area();
        let r1 = Rect {
            x0: -1.0,
            y0: -1.0,
            x1: 5.0,
            y1: 2.0,
        };
        let r2 = Rect {
            x0: -1.0,
            y0: 2.0,
            x1: 5.0,
            y1: 5.0,
        };
        let a = q.clip_rect(&r1).signed_area() + q.clip_rect(&r2).signed_area();
        assert!((a - total).abs() < 1e-12);
        // a window cutting the two prongs apart: for x in [0, 0.5] the line
        // at x crosses the quad in [x/2, 2x] and [4 - 2x, 4 - x/2], so the
        // clipped area is 2 * integral of 1.5x over [0, 0.5] = 0.375
        let w = Rect {
            x0: -1.0,
            y0: -1.0,
            x1: 0.5,
            y1: 5.0,
        };
        let inside = q.clip_rect(&w).signed_area();
        assert!((inside - 0.375).abs() < 1e-12, "{inside}");
        let outside = q.clip_half(0, 0.5, true).signed_area();
        assert!((inside + outside - total).abs() < 1e-12);
    }

    #[test]
    fn tiny_polygon_far_away_keeps_precision() {
        // 1e7 + 2^-20 is exact in f64 (ulp(1e7) = 2^-29), so the input
        // itself is precise and the area must be too
        let o = 1.0e7;
        let e = (-20f64).exp2();
        let sq = [[o, o], [o + e, o], [o + e, o + e], [o, o + e]];
        let a = signed_area(&sq);
        assert!((a - e * e).abs() / (e * e) < 1e-6, "{a}");
    }

    #[test]
    fn moments_about_a_far_origin_keep_precision() {
        // a 1e-9 square at (0.3, 0.7): ∫x = x_c A exactly enough
        let e = 1e-9;
        let sq = [
            [0.3, 0.7],
            [0.3 + e, 0.7],
            [0.3 + e, 0.7 + e],
            [0.3, 0.7 + e],
        ];
        let m = moments(&sq, [0.0, 0.0]);
        let a = e * e;
        assert!((m[0] - a).abs() / a < 1e-6);
        assert!((m[1] - (0.3 + e / 2.0) * a).abs() / (0.3 * a) < 1e-6);
        assert!((m[3] - (0.3 + e / 2.0) * (0.7 + e / 2.0) * a).abs() / (0.21 * a) < 1e-6);
    }

    #[test]
    fn point_in_polygon() {
        let q = [[0.0, 0.0], [4.0, 2.0], [0.0, 4.0], [1.0, 2.0]];
        assert!(contains(&q, [2.0, 2.0]));
        assert!(!contains(&q, [0.5, 2.0]));
        assert!(!contains(&q, [5.0, 2.0]));
    }
}
