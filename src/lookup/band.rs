//! The projective weighting's bands seen from the texture plane, so one
//! descent can integrate all of a pixel's bands at once.
//!
//! Band `i` of the pixel square lies between the level lines
//! `ω = b_i` and `ω = b_(i+1)` of `ω(x, y) = 1 + g x + h y`
//! ([`Homography`]). Its image is where `λ = 1/ω` lies between `1/b_(i+1)`
//! and `1/b_i`, and `λ` is **affine in the texture plane**: from
//! `u = M p / (1 + w·p)`, `q = M⁻¹ u` gives `w·p = w·q / (1 - w·q)`, so
//! `λ(u) = 1 - w·M⁻¹u = 1 - v·u` with `v = M⁻ᵀ w`, and the screen point of
//! `u` is `p = M⁻¹ u / λ(u)`.
//!
//! So the descent needs no band lines at all:
//! - **a piece's weight is its screen area, exactly:** `H⁻¹` is a
//!   homography, so it maps a convex piece of the footprint (straight
//!   edges) to a convex polygon of the pixel square, whose area is the
//!   piece's exact measure under the pixel's box filter. A square's mean
//!   times that area is exact where the square is uniform (a leaf), and
//!   elsewhere off by at most what the bands' own bound allows;
//! - **a square is taken whole only where the weight varies as little as
//!   across one band:** `λ`'s extremes over a rectangle are at opposite
//!   corners, and a square whose `λ` varies by at most a band's factor
//!   `b_(i+1) / b_i` has a weight (`∝ λ⁻³`) varying by at most the band's
//!   `ρ`, so the module bound of [`crate::lookup::weighting`] holds for it
//!   as for a square inside one band. Wider squares are descended to the
//!   stop level, as the bands' own descents would.
//!
//! Coordinates: the footprint's local frame (texture units, origin at the
//! quad's first corner), the frame [`Homography`] maps into; screen areas in
//! pixel units (the whole pixel is 1).

use crate::lookup::weighting::Homography;
use crate::polygon::{Poly, Pt, Rect};

/// A pixel's measure in the texture plane (local frame), for the descent.
#[derive(Clone, Debug)]
pub struct Bands {
    /// `λ(u) = 1 - v·u`, the reciprocal of `ω` at the pixel point mapping
    /// to `u`.
    v: [f64; 2],
    /// `M⁻¹`, row-major: the screen point of `u` is `M⁻¹ u / λ(u)`.
    inv: [f64; 4],
    /// Largest ratio of `λ` across a square taken whole: one band's.
    ratio: f64,
    /// The pixel's screen area the bands cover (1 up to rounding).
    pub total: f64,
}

impl Bands {
    /// The measure of `hm`, with squares taken whole where `λ` varies by at
    /// most the largest ratio of neighbouring `bounds` (`ω` values,
    /// increasing, at least two) and `total` the bands' summed screen area.
    /// `None` where the map is not invertible or a value is not finite.
    pub fn new(hm: &Homography, bounds: &[f64], total: f64) -> Option<Bands> {
        let ratio = bounds
            .windows(2)
            .map(|w| w[1] / w[0])
            .fold(f64::NAN, f64::max);
        let [a, b, d, e] = hm.m;
        let det = a * e - b * d;
        let [g, h] = hm.w;
        let v = [(g * e - h * d) / det, (h * a - g * b) / det];
        let inv = [e / det, -b / det, -d / det, a / det];
        let ok = v.iter().chain(&inv).all(|x| x.is_finite())
            && ratio.is_finite()
            && ratio >= 1.0
            && total.is_finite()
            && total > 0.0;
        ok.then_some(Bands {
            v,
            inv,
            ratio,
            total,
        })
    }

    /// `λ` at a texture-plane point.
    #[inline]
    fn lambda(&self, u: Pt) -> f64 {
        1.0 - (self.v[0] * u[0] + self.v[1] * u[1])
    }

    /// The screen point (pixel units) a texture-plane point comes from.
    #[inline]
    pub fn screen(&self, u: Pt) -> Pt {
        let l = self.lambda(u);
        let [a, b, c, d] = self.inv;
        [(a * u[0] + b * u[1]) / l, (c * u[0] + d * u[1]) / l]
    }

    /// Whether the weight varies across `r` by more than across one band
    /// (then a square there is not taken whole above the stop level).
    #[inline]
    pub fn too_wide(&self, r: &Rect) -> bool {
        let hi = self.lambda([
            if self.v[0] > 0.0 { r.x0 } else { r.x1 },
            if self.v[1] > 0.0 { r.y0 } else { r.y1 },
        ]);
        let lo = self.lambda([
            if self.v[0] > 0.0 { r.x1 } else { r.x0 },
            if self.v[1] > 0.0 { r.y1 } else { r.y0 },
        ]);
        // also true for NaN and for lo <= 0 (outside the pixel's image)
        !(hi <= self.ratio * lo && lo > 0.0)
    }

    /// The exact screen area of convex pieces of the footprint: each mapped
    /// vertex by vertex to the pixel square (see the module documentation).
    pub fn screen_area(&self, polys: &[Poly]) -> f64 {
        polys
            .iter()
            .map(|p| p.mapped_signed_area(|u| self.screen(u)).abs())
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hm() -> Homography {
        // a trapezoid narrowing away from corner a: strong perspective
        Homography::from_square(&[[0.0, 0.0], [1.0, 0.0], [0.7, 2.0], [0.3, 2.0]]).unwrap()
    }

    #[test]
    fn lambda_is_the_reciprocal_of_omega_and_screen_inverts_the_map() {
        let hm = hm();
        let b = Bands::new(&hm, &[1.0, 2.0], 1.0).unwrap();
        for p in [[0.2, 0.3], [0.9, 0.1], [0.5, 0.95], [1.0, 1.0], [0.0, 0.0]] {
            let u = hm.map(p);
            assert!((b.lambda(u) * hm.omega(p) - 1.0).abs() < 1e-12, "{p:?}");
            let q = b.screen(u);
            assert!((q[0] - p[0]).abs() < 1e-12 && (q[1] - p[1]).abs() < 1e-12);
        }
        // no finite ratio or no area: none
        assert!(Bands::new(&hm, &[1.0], 1.0).is_none());
        assert!(Bands::new(&hm, &[1.0, 2.0], 0.0).is_none());
    }

    #[test]
    fn screen_areas_are_exact_for_any_convex_piece() {
        let hm = hm();
        let b = Bands::new(&hm, &[1.0, 1.5, 2.0], 1.0).unwrap();
        let sq = Poly::new(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
        let quad = sq.map(|p| hm.map(p));
        assert!((b.screen_area(&[quad]) - 1.0).abs() < 1e-12);
        // pieces of the pixel square, mapped to the texture plane, come back
        // with their screen areas, however the perspective stretches them
        let tri = Poly::new(&[[0.1, 0.2], [0.9, 0.4], [0.3, 0.95]]);
        let strip = sq.clip_half(1, 0.7, true).clip_half(1, 0.8, false);
        for piece in [tri, strip] {
            let want = piece.signed_area().abs();
            let got = b.screen_area(&[piece.map(|p| hm.map(p))]);
            assert!(
                (got - want).abs() < 1e-12 * want.max(1.0),
                "{got} vs {want}"
            );
        }
        // their texture-plane areas are not the screen ones
        let far = strip.map(|p| hm.map(p)).signed_area().abs();
        assert!((far - strip.signed_area().abs()).abs() > 0.01);
    }

    #[test]
    fn squares_wider_than_a_band_are_too_wide() {
        let hm = hm();
        // bands of ω ratio 1.1
        let b = Bands::new(&hm, &[1.0, 1.1, 1.21], 1.0).unwrap();
        let sq = Poly::new(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
        let quad = sq.map(|p| hm.map(p));
        assert!(b.too_wide(&Rect::bounding(quad.points())));
        let small = Rect {
            x0: 0.4,
            y0: 0.01,
            x1: 0.41,
            y1: 0.02,
        };
        assert!(!b.too_wide(&small));
        // a rectangle reaching past the vanishing line (λ <= 0) is too wide
        let past = Rect {
            x0: 0.0,
            y0: 0.0,
            x1: 1.0,
            y1: 1e6,
        };
        assert!(b.too_wide(&past));
    }
}
