//! The mapping `F = F2 ∘ F1` from a surface point to the texture plane.
//!
//! Spaces:
//! - `F1` takes a point in the primitive's **local** space (USD prim space,
//!   before its world transform) to USD texture coordinates `st`: tile units,
//!   `t` **up** (`st = (0, 0)` is the bottom-left of the image, as
//!   `UsdUVTexture` defines).
//! - `F2` is the affine `UsdTransform2d`: `st' = R(rotation) (scale * st) +
//!   translation`, still USD `st`.
//! - [`to_filter`] turns USD `st` into fragtex's texture-plane coordinates
//!   `(s, t_down) = (s, 1 - t)`, the coordinates of `filter_footprint`
//!   (`t = 0` is the top row of the file).
//!
//! Natural `F1` of the analytic primitives (all about the local origin, the
//! axis the prim's `axis`, `Z` for the sphere):
//! - sphere: `s = atan2(y, x) / 2π + 1/2` (seam at `-X`), `t = acos(-z / |p|) / π`
//!   (`t = 0` at the `-Z` pole); one periodic chart;
//! - cylinder side: `s` as for the sphere around the axis, `t = h / height + 1/2`
//!   (`h` the coordinate along the axis); caps are planar charts
//!   `s = 1/2 + e1 / 2r`, `t = 1/2 + e2 / 2r`;
//! - plane: `s = 1/2 + e1 / width`, `t = 1/2 + e2 / length`;
//!
//! where `(e1, e2, axis)` is right-handed: axis `Z` → `(x, y)`, `X` → `(y, z)`,
//! `Y` → `(z, x)`. A documented scene attribute overrides `F1` (see
//! [`Mapping::Planar`]).

use glam::{DVec2, DVec3, DVec4};

/// A primitive's axis (`UsdGeom` `axis` token).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum Axis {
    X,
    Y,
    #[default]
    Z,
}

impl Axis {
    pub fn from_token(s: &str) -> Option<Axis> {
        match s {
            "X" => Some(Axis::X),
            "Y" => Some(Axis::Y),
            "Z" => Some(Axis::Z),
            _ => None,
        }
    }

    /// `(e1, e2, axis)` coordinates of a local point: a right-handed frame.
    #[inline]
    pub fn frame(self, p: DVec3) -> DVec3 {
        match self {
            Axis::Z => DVec3::new(p.x, p.y, p.z),
            Axis::X => DVec3::new(p.y, p.z, p.x),
            Axis::Y => DVec3::new(p.z, p.x, p.y),
        }
    }

    /// Inverse of [`Axis::frame`] for vectors.
    #[inline]
    pub fn unframe(self, q: DVec3) -> DVec3 {
        match self {
            Axis::Z => q,
            Axis::X => DVec3::new(q.z, q.x, q.y),
            Axis::Y => DVec3::new(q.y, q.z, q.x),
        }
    }
}

/// Which `F1` a primitive uses.
#[derive(Clone, Debug, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub enum Mapping {
    /// The primitive's own: spherical, cylindrical, planar for the quadrics
    /// and the plane, the `st` primvar for meshes.
    #[default]
    Natural,
    /// Override by the scene attributes `fragtex:mapping = "planar"`,
    /// `double4 fragtex:planarS`, `double4 fragtex:planarT`:
    /// `s = S.xyz · p + S.w`, `t = T.xyz · p + T.w`, `p` local, USD `st`.
    Planar { s: [f64; 4], t: [f64; 4] },
}

impl Mapping {
    /// Planar mapping of a local point.
    pub fn planar(s: [f64; 4], t: [f64; 4], p: DVec3) -> DVec2 {
        let (s, t) = (DVec4::from_array(s), DVec4::from_array(t));
        DVec2::new(s.truncate().dot(p) + s.w, t.truncate().dot(p) + t.w)
    }
}

/// Result of `F1` at a hit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Chart {
    /// USD `st`, tile units, `t` up.
    pub st: DVec2,
    /// Chart id within the primitive (a cylinder's side and caps, a mesh's
    /// UV islands): quads are only formed inside one chart.
    pub chart: u32,
    /// `s` is periodic with period 1 in this chart (sphere, cylinder side).
    pub periodic: bool,
}

/// Spherical `F1` (see the module docs). Finite everywhere (the poles give
/// `s = 1/2`).
pub fn spherical(p: DVec3) -> Chart {
    let r = p.length();
    let s = p.y.atan2(p.x) / std::f64::consts::TAU + 0.5;
    let t = if r > 0.0 {
        (-p.z / r).clamp(-1.0, 1.0).acos() / std::f64::consts::PI
    } else {
        0.5
    };
    Chart {
        st: DVec2::new(s, t),
        chart: 0,
        periodic: true,
    }
}

/// Chart ids of the cylinder.
pub const CYL_SIDE: u32 = 0;
pub const CYL_TOP: u32 = 1;
pub const CYL_BOTTOM: u32 = 2;

/// Cylindrical `F1` for a point on the side (`chart` [`CYL_SIDE`]) or a cap.
pub fn cylindrical(p: DVec3, radius: f64, height: f64, axis: Axis, chart: u32) -> Chart {
    let q = axis.frame(p);
    if chart == CYL_SIDE {
        let s = q.y.atan2(q.x) / std::f64::consts::TAU + 0.5;
        let t = if height > 0.0 {
            q.z / height + 0.5
        } else {
            0.5
        };
        Chart {
            st: DVec2::new(s, t),
            chart,
            periodic: true,
        }
    } else {
        let d = if radius > 0.0 { 0.5 / radius } else { 0.0 };
        Chart {
            st: DVec2::new(0.5 + q.x * d, 0.5 + q.y * d),
            chart,
            periodic: false,
        }
    }
}

/// Planar `F1` of the USD plane.
pub fn plane(p: DVec3, width: f64, length: f64, axis: Axis) -> Chart {
    let q = axis.frame(p);
    let s = if width > 0.0 { 0.5 + q.x / width } else { 0.5 };
    let t = if length > 0.0 {
        0.5 + q.y / length
    } else {
        0.5
    };
    Chart {
        st: DVec2::new(s, t),
        chart: 0,
        periodic: false,
    }
}

/// `F2`: the affine `UsdTransform2d`, USD `st` to USD `st`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Affine2 {
    /// Column-major 2x2 linear part `[m00, m10, m01, m11]`.
    pub linear: [f64; 4],
    pub translation: [f64; 2],
}

impl Default for Affine2 {
    fn default() -> Self {
        Affine2 {
            linear: [1.0, 0.0, 0.0, 1.0],
            translation: [0.0, 0.0],
        }
    }
}

impl Affine2 {
    /// `UsdTransform2d`: scale, then rotate counter-clockwise by `rotation`
    /// degrees, then translate.
    pub fn usd_transform2d(scale: [f64; 2], rotation_deg: f64, translation: [f64; 2]) -> Affine2 {
        let (sn, cs) = rotation_deg.to_radians().sin_cos();
        Affine2 {
            linear: [cs * scale[0], sn * scale[0], -sn * scale[1], cs * scale[1]],
            translation,
        }
    }

    #[inline]
    pub fn apply(&self, p: DVec2) -> DVec2 {
        let m = &self.linear;
        DVec2::new(
            m[0] * p.x + m[2] * p.y + self.translation[0],
            m[1] * p.x + m[3] * p.y + self.translation[1],
        )
    }
}

/// USD `st` (t up) to fragtex texture-plane `(s, t_down)`.
#[inline]
pub fn to_filter(st: DVec2) -> [f64; 2] {
    [st.x, 1.0 - st.y]
}

/// Largest `|Δs|` between unwrapped corners for which a periodic chart's quad
/// is trusted; beyond it the pixel is subdivided (it crosses a pole, or
/// spans too much of the circumference for a quad to describe it).
pub const MAX_PERIODIC_SPREAD: f64 = 0.25;

/// Unwrap the `s` of corners in a periodic chart so they stay in one
/// branch: each corner is shifted by a whole period to lie within 1/2 of
/// corner 0. Returns `false` (subdivide) when the corners wind around a pole
/// of the chart or still spread more than [`MAX_PERIODIC_SPREAD`].
pub fn unwrap_periodic(st: &mut [DVec2; 4]) -> bool {
    let s0 = st[0].x;
    for p in st.iter_mut().skip(1) {
        p.x -= (p.x - s0).round();
    }
    // winding of the corner loop around the pole (sum of wrapped steps)
    let mut wind = 0.0;
    for i in 0..4 {
        let d = st[(i + 1) % 4].x - st[i].x;
        wind += d - d.round();
    }
    let (lo, hi) = st
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| {
            (l.min(p.x), h.max(p.x))
        });
    wind.abs() < 0.5 && hi - lo <= MAX_PERIODIC_SPREAD && lo.is_finite()
}

/// How far a pixel's quad misses the surface it stands for: the fraction
/// of the quad's area its model misplaces, estimated from one more ray.
///
/// `st` are a part's corner coordinates in the order of the pixel corners
/// (USD `st`, unwrapped), `centre` the coordinates the ray through the
/// part's screen centre hit. The lookup models the part's map to the
/// texture plane as the homography its corners fix, which sends the
/// screen centre to the crossing `X` of the quad's diagonals (a projective
/// map keeps lines and their intersections). On a plane with an affine
/// mapping the true centre is `X`; on a curved surface it is displaced by
/// the map's second-order term: for `u = L x + ½ xᵀ B x` over a part of side
/// `h`, by `(h² / 8) (u_xx + u_yy)`, while each edge bulges at its middle by
/// `(h² / 8) u_xx` (or `u_yy`), about half of it, and a parabolic bulge's
/// area is 2/3 of its height times its length. The true outline and the
/// quad's then differ by about `(2/3)(d/2) P = d P / 3` (perimeter `P`,
/// centre displacement `d`), and the result is that area over the quad's
/// area `A`, `|centre − X| · P / (3 A)`: dimensionless, the same measure as
/// the lookup's relative accuracy δ (formula (5)). Infinite for a quad
/// that is degenerate, not convex (its diagonals do not cross inside it),
/// or not finite.
pub fn quad_misfit(st: &[DVec2; 4], centre: DVec2) -> f64 {
    let (d0, d1) = (st[2] - st[0], st[3] - st[1]);
    let den = d0.perp_dot(d1);
    let area = 0.5 * den.abs();
    let perimeter: f64 = (0..4).map(|i| (st[(i + 1) % 4] - st[i]).length()).sum();
    let w = st[1] - st[0];
    // st[0] + a d0 = st[1] + b d1
    let (a, b) = (w.perp_dot(d1) / den, w.perp_dot(d0) / den);
    let inside = (0.0..=1.0).contains(&a) && (0.0..=1.0).contains(&b);
    let m = (centre - (st[0] + a * d0)).length() * perimeter / (3.0 * area);
    if inside && area > 0.0 && m.is_finite() {
        m
    } else {
        f64::INFINITY
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unwrap_across_seam() {
        let mut q = [
            DVec2::new(0.99, 0.5),
            DVec2::new(0.01, 0.5),
            DVec2::new(0.02, 0.6),
            DVec2::new(0.98, 0.6),
        ];
        assert!(unwrap_periodic(&mut q));
        assert!((q[1].x - 1.01).abs() < 1e-12 && (q[3].x - 0.98).abs() < 1e-12);
        // around a pole
        let mut q = [
            DVec2::new(0.1, 0.99),
            DVec2::new(0.35, 0.99),
            DVec2::new(0.6, 0.99),
            DVec2::new(0.85, 0.99),
        ];
        assert!(!unwrap_periodic(&mut q));
    }

    #[test]
    fn transform2d() {
        let a = Affine2::usd_transform2d([2.0, 3.0], 90.0, [0.5, 0.0]);
        let p = a.apply(DVec2::new(1.0, 1.0));
        assert!((p - DVec2::new(-2.5, 2.0)).length() < 1e-12);
    }

    #[test]
    fn quad_misfit_is_zero_for_a_homography_and_grows_with_the_bulge() {
        // a square seen in perspective: the corners of the unit square under
        // u = (x, y) / (1 + 0.5 x), the centre under the same map
        let h = |x: f64, y: f64| DVec2::new(x, y) / (1.0 + 0.5 * x);
        let q = [h(0.0, 0.0), h(1.0, 0.0), h(1.0, 1.0), h(0.0, 1.0)];
        assert!(quad_misfit(&q, h(0.5, 0.5)) < 1e-12);
        // the affine centre (the corners' mean) is not the projective one
        let mean = (q[0] + q[1] + q[2] + q[3]) / 4.0;
        assert!(quad_misfit(&q, mean) > 1e-3);
        // a unit square whose centre is off by 0.03: 0.03 * 4 / 3
        let sq = [
            DVec2::new(0.0, 0.0),
            DVec2::new(1.0, 0.0),
            DVec2::new(1.0, 1.0),
            DVec2::new(0.0, 1.0),
        ];
        assert!((quad_misfit(&sq, DVec2::new(0.53, 0.5)) - 0.04).abs() < 1e-12);
        // degenerate, bow-tie and non-finite quads never pass
        let line = [sq[0], sq[1], sq[1], sq[0]];
        assert_eq!(quad_misfit(&line, sq[0]), f64::INFINITY);
        let bow = [sq[0], sq[1], sq[3], sq[2]];
        assert_eq!(quad_misfit(&bow, DVec2::splat(0.5)), f64::INFINITY);
        let nan = [sq[0], sq[1], DVec2::NAN, sq[3]];
        assert_eq!(quad_misfit(&nan, DVec2::splat(0.5)), f64::INFINITY);
        assert_eq!(quad_misfit(&sq, DVec2::NAN), f64::INFINITY);
    }
}
