//! The projective weighting's bands seen from the texture plane, so one
//! descent can integrate all of a pixel's bands at once.
//!
//! Band `i` of the pixel square lies between the level lines
//! `ω = b_i` and `ω = b_(i+1)` of `ω(x, y) = 1 + g x + h y`
//! ([`Homography`]). Its image is where `λ = 1/ω` lies between `1/b_(i+1)`
//! and `1/b_i`, and `λ` is **affine in the texture plane**: from
//! `u = M p / (1 + w·p)`, `q = M⁻¹ u` gives `w·p = w·q / (1 - w·q)`, so
//! `λ(u) = 1 - w·M⁻¹u = 1 - v·u` with `v = M⁻ᵀ w`. A square of the tree
//! therefore knows from `λ` at its corners which bands it meets, and a piece
//! of the footprint is cut into its bands by half-planes.
//!
//! Each band carries its weight `W_i` (screen area over texture-plane area,
//! so `Σ W_i · area_i` is the pixel's screen area, 1): a square inside one
//! band adds `mean · W_i · area`, exactly what that band's own lookup adds
//! for it; a square that straddles a band line is descended to the stop
//! level like the per-band lookups do, and its covered part is then split
//! by the band lines. The sum is the bands' lookups at the quad's level, for
//! one traversal of the tree instead of one per band.
//!
//! Coordinates: the footprint's local frame (texture units, origin at the
//! quad's first corner), the frame [`Homography`] maps into.

use crate::lookup::weighting::{Homography, MAX_CELLS};
use crate::polygon::{Poly, Pt, Rect};

/// The bands of one pixel in the texture plane (local frame).
#[derive(Clone, Debug)]
pub struct Bands {
    /// `λ(u) = 1 - v·u`, the reciprocal of `ω` at the pixel point mapping
    /// to `u`.
    v: [f64; 2],
    /// The interior cuts `c_k = 1/b_k`, `k = 1 .. n-1`, decreasing: band
    /// `i` is `c_(i+1) <= λ <= c_i` (band 0 has no upper cut, band `n-1` no
    /// lower one, so nothing of the quad is lost to rounding at its ends).
    cuts: [f64; MAX_CELLS as usize],
    /// Band count `n`.
    n: usize,
    /// `W_i`: band `i`'s screen area over its area in the texture plane
    /// (0 for a band with no area in either).
    weights: [f64; MAX_CELLS as usize],
    /// `Σ W_i · area_i`: the screen area the bands cover (1 up to rounding).
    pub total: f64,
}

impl Bands {
    /// The bands between `bounds` (`ω` values, increasing, `n + 1` of them,
    /// `n <= MAX_CELLS`), with `areas[i] = (screen, texture)`: band `i`'s
    /// exact screen area and its image's area in the texture plane. `None`
    /// where the map is not invertible or a weight is not finite.
    pub fn new(hm: &Homography, bounds: &[f64], areas: &[(f64, f64)]) -> Option<Bands> {
        let n = bounds.len().checked_sub(1)?;
        if n == 0 || n > MAX_CELLS as usize || areas.len() != n {
            return None;
        }
        let [a, b, d, e] = hm.m;
        let det = a * e - b * d;
        let [g, h] = hm.w;
        let v = [(g * e - h * d) / det, (h * a - g * b) / det];
        if !(v[0].is_finite() && v[1].is_finite()) {
            return None;
        }
        let mut bands = Bands {
            v,
            cuts: [0.0; MAX_CELLS as usize],
            n,
            weights: [0.0; MAX_CELLS as usize],
            total: 0.0,
        };
        for (c, b) in bands.cuts.iter_mut().zip(&bounds[1..n]) {
            *c = 1.0 / b;
        }
        for (i, &(s, area)) in areas.iter().enumerate() {
            if s > 0.0 && area > 0.0 {
                bands.weights[i] = s / area;
                bands.total += s;
            }
        }
        (bands.total > 0.0 && bands.weights.iter().all(|w| w.is_finite())).then_some(bands)
    }

    /// `λ` at a texture-plane point.
    #[inline]
    fn lambda(&self, u: Pt) -> f64 {
        1.0 - (self.v[0] * u[0] + self.v[1] * u[1])
    }

    /// The band holding a point where `λ` has value `l`.
    #[inline]
    fn index(&self, l: f64) -> usize {
        self.cuts[..self.n - 1].iter().filter(|&&c| l <= c).count()
    }

    /// The first and last band a rectangle meets (`λ` is affine: its
    /// extremes are at opposite corners).
    #[inline]
    pub fn span(&self, r: &Rect) -> (usize, usize) {
        let hi = self.lambda([
            if self.v[0] > 0.0 { r.x0 } else { r.x1 },
            if self.v[1] > 0.0 { r.y0 } else { r.y1 },
        ]);
        let lo = self.lambda([
            if self.v[0] > 0.0 { r.x1 } else { r.x0 },
            if self.v[1] > 0.0 { r.y1 } else { r.y0 },
        ]);
        (self.index(hi), self.index(lo))
    }

    /// `W_i`.
    #[inline]
    pub fn weight(&self, i: usize) -> f64 {
        self.weights[i]
    }

    /// `Σ_i W_i · area(polys ∩ band i)` over bands `lo ..= hi`, the only
    /// ones the convex pieces meet: each piece is cut along the band lines
    /// in turn, band `i` taking what lies on its side of cut `c_(i+1)`.
    pub fn weighted_area(&self, polys: &[Poly], lo: usize, hi: usize) -> f64 {
        let mut sum = 0.0;
        for p in polys {
            let mut rest = *p;
            for i in lo..hi {
                let c = self.cuts[i];
                let piece = rest.clip_side(|u| self.lambda(u) - c);
                sum += self.weights[i] * piece.signed_area().max(0.0);
                rest = rest.clip_side(|u| c - self.lambda(u));
            }
            sum += self.weights[hi] * rest.signed_area().max(0.0);
        }
        sum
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
    fn lambda_is_the_reciprocal_of_omega_on_the_image() {
        let hm = hm();
        // no area: no bands
        assert!(Bands::new(&hm, &[1.0, 2.0], &[(1.0, 0.0)]).is_none());
        let sq = Poly::new(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
        let quad = sq.map(|p| hm.map(p));
        let (lo, hi) = (
            hm.omega([0.0, 0.0]),
            hm.omega([1.0, 1.0]).max(hm.omega([0.0, 1.0])),
        );
        let b = Bands::new(&hm, &[lo, hi], &[(1.0, quad.signed_area())]).unwrap();
        for p in [[0.2, 0.3], [0.9, 0.1], [0.5, 0.95], [1.0, 1.0]] {
            let l = b.lambda(hm.map(p));
            assert!((l * hm.omega(p) - 1.0).abs() < 1e-12, "{p:?}: {l}");
        }
    }

    #[test]
    fn weighted_areas_add_up_to_the_screen_area() {
        let hm = hm();
        let sq = Poly::new(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
        let quad = sq.map(|p| hm.map(p));
        let (lo, hi) = (1.0, hm.omega([1.0, 1.0]));
        let n = 5;
        let bounds: Vec<f64> = (0..=n)
            .map(|i| lo * (hi / lo).powf(f64::from(i) / f64::from(n)))
            .collect();
        // screen areas of the bands: ω is linear in y here (g = 0)
        assert!(hm.w[0].abs() < 1e-12);
        let screen: Vec<f64> = bounds
            .windows(2)
            .map(|w| (w[1] - w[0]) / (hi - lo))
            .collect();
        // g = 0: a screen row maps to a texture row, so band i's image is
        // the trapezoid between the images of its two level lines
        let y_of = |w: f64| hm.map([0.0, (w - 1.0) / hm.w[1]])[1];
        let areas: Vec<(f64, f64)> = (0..n as usize)
            .map(|i| {
                let (y0, y1) = (y_of(bounds[i]), y_of(bounds[i + 1]));
                let piece = quad.clip_half(1, y0, true).clip_half(1, y1, false);
                (screen[i], piece.signed_area())
            })
            .collect();
        let b = Bands::new(&hm, &bounds, &areas).unwrap();
        assert!((b.total - 1.0).abs() < 1e-12);
        let whole = b.weighted_area(&[quad], 0, n as usize - 1);
        assert!((whole - 1.0).abs() < 1e-12, "{whole}");
        // the quad's bounding box meets every band
        let r = Rect::bounding(quad.points());
        assert_eq!(b.span(&r), (0, n as usize - 1));
        // weights grow away from corner a, as the pixel's density does
        assert!((1..n as usize).all(|i| b.weight(i) > b.weight(i - 1)));
        // a small square near corner a lies in band 0 only
        let r = Rect {
            x0: 0.4,
            y0: 0.01,
            x1: 0.41,
            y1: 0.02,
        };
        assert_eq!(b.span(&r), (0, 0));
    }
}
