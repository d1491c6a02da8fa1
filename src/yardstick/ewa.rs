//! Heckbert's elliptical weighted average (EWA) over a MIP pyramid: a
//! baseline for comparisons with the fragment filter.
//!
//! The ellipse comes from the pixel's footprint quad: its two mid-line
//! vectors (the quad's extent along the pixel's x and y, i.e. the screen
//! derivatives `d(s,t)/dx`, `d(s,t)/dy` of a ray-differential renderer) are
//! conjugate semi-axes of the ellipse, centred at the corners' mean. As in
//! Heckbert (1989) and pbrt's `MIPMap::EWA`: the minor axis is lengthened so
//! the eccentricity is at most [`MAX_ANISOTROPY`] (bounded work), the level
//! is chosen where the minor axis is about one texel, the reconstruction
//! filter adds one texel² to the ellipse, texels inside it are weighted by a
//! truncated Gaussian `exp(-α r²) - exp(-α)` (α = 2), and the two nearest
//! levels are blended. Coordinates are fragtex texture-plane `(s, t_down)`,
//! tile units; colours linear premultiplied.

use crate::lookup::wrap::Wrap;
use crate::yardstick::mip::Mip;

/// Largest major/minor axis ratio before the minor axis is lengthened.
pub const MAX_ANISOTROPY: f64 = 16.0;
/// Gaussian falloff of the weights (Heckbert's and pbrt's choice).
const ALPHA: f64 = 2.0;
/// Texels visited per level at most (guards against huge ellipses that the
/// anisotropy clamp already prevents; defensive only).
const MAX_TEXELS: i64 = 1 << 16;

/// EWA-filtered colour over the quad `q` (corners in order, tile units).
pub fn lookup(mip: &Mip, q: &[[f64; 2]; 4], wrap: [Wrap; 2]) -> [f64; 4] {
    let coarsest = mip
        .level(mip.level_count().saturating_sub(1))
        .map_or([0.0; 4], |(_, _, px)| px[0].map(f64::from));
    let Some((w0, h0, _)) = mip.level(0) else {
        return [0.0; 4];
    };
    let c = [
        (q[0][0] + q[1][0] + q[2][0] + q[3][0]) * 0.25,
        (q[0][1] + q[1][1] + q[2][1] + q[3][1]) * 0.25,
    ];
    // conjugate semi-axes in tile units: the mid-line vectors
    let mut a = [
        ((q[1][0] - q[0][0]) + (q[2][0] - q[3][0])) * 0.5,
        ((q[1][1] - q[0][1]) + (q[2][1] - q[3][1])) * 0.5,
    ];
    let mut b = [
        ((q[3][0] - q[0][0]) + (q[2][0] - q[1][0])) * 0.5,
        ((q[3][1] - q[0][1]) + (q[2][1] - q[1][1])) * 0.5,
    ];
    if ![c[0], c[1], a[0], a[1], b[0], b[1]]
        .iter()
        .all(|v| v.is_finite())
    {
        return coarsest;
    }
    let texels = |v: [f64; 2]| (v[0] * f64::from(w0)).hypot(v[1] * f64::from(h0));
    if texels(a) < texels(b) {
        std::mem::swap(&mut a, &mut b);
    }
    let (major, mut minor) = (texels(a), texels(b));
    if minor * MAX_ANISOTROPY < major && minor > 0.0 {
        let k = major / (minor * MAX_ANISOTROPY);
        b = [b[0] * k, b[1] * k];
        minor *= k;
    }
    if minor == 0.0 {
        // a line or a point: widen the minor axis to the anisotropy limit
        // (or to one texel) perpendicular to the major one
        let m = (major / MAX_ANISOTROPY).max(1.0) / major.max(1e-300);
        b = [-a[1] * m, a[0] * m];
        if major == 0.0 {
            b = [0.0, 0.0];
        }
        minor = texels(b);
    }
    let last = mip.level_count() - 1;
    let lod = minor.max(1.0).log2().min(last as f64);
    let lo = (lod.floor() as usize).min(last);
    let hi = (lo + 1).min(last);
    let f = lod - lo as f64;
    let ca = level_ewa(mip, lo, c, a, b, wrap).unwrap_or(coarsest);
    if f == 0.0 || hi == lo {
        return ca;
    }
    let cb = level_ewa(mip, hi, c, a, b, wrap).unwrap_or(coarsest);
    let mut out = [0.0; 4];
    for i in 0..4 {
        out[i] = ca[i] * (1.0 - f) + cb[i] * f;
    }
    out
}

/// The EWA sum on level `li`; `None` if no texel got weight (it can't
/// happen with the `+1` reconstruction term, but keep the division safe).
fn level_ewa(
    mip: &Mip,
    li: usize,
    c: [f64; 2],
    a: [f64; 2],
    b: [f64; 2],
    wrap: [Wrap; 2],
) -> Option<[f64; 4]> {
    let (w, h, px) = mip.level(li)?;
    let (wf, hf) = (f64::from(w), f64::from(h));
    // texel-centre coordinates of this level
    let s = c[0] * wf - 0.5;
    let t = c[1] * hf - 0.5;
    let (ax, ay) = (a[0] * wf, a[1] * hf);
    let (bx, by) = (b[0] * wf, b[1] * hf);
    // implicit ellipse A x² + B x y + C y² = F (Heckbert), plus one texel²
    // of reconstruction filter on both axes
    let ea = ay * ay + by * by + 1.0;
    let eb = -2.0 * (ax * ay + bx * by);
    let ec = ax * ax + bx * bx + 1.0;
    let inv_f = 1.0 / (ea * ec - eb * eb * 0.25);
    let (ea, eb, ec) = (ea * inv_f, eb * inv_f, ec * inv_f);
    let det = -eb * eb + 4.0 * ea * ec;
    if !(det > 0.0 && det.is_finite()) {
        return None;
    }
    let inv_det = 1.0 / det;
    let us = (det * ec).sqrt();
    let vs = (ea * det).sqrt();
    let s0 = (s - 2.0 * inv_det * us).ceil() as i64;
    let s1 = (s + 2.0 * inv_det * us).floor() as i64;
    let t0 = (t - 2.0 * inv_det * vs).ceil() as i64;
    let t1 = (t + 2.0 * inv_det * vs).floor() as i64;
    if (s1 - s0 + 1).saturating_mul(t1 - t0 + 1) > MAX_TEXELS {
        return None;
    }
    let floor_w = (-ALPHA).exp();
    let mut sum = [0.0f64; 4];
    let mut wsum = 0.0;
    for it in t0..=t1 {
        let tt = it as f64 - t;
        let Some(iy) = wrap[1].cell_index(it, h) else {
            // outside under `black`: weight counts, colour is 0
            for is in s0..=s1 {
                let ss = is as f64 - s;
                let r2 = ea * ss * ss + eb * ss * tt + ec * tt * tt;
                if r2 < 1.0 {
                    wsum += (-ALPHA * r2).exp() - floor_w;
                }
            }
            continue;
        };
        for is in s0..=s1 {
            let ss = is as f64 - s;
            let r2 = ea * ss * ss + eb * ss * tt + ec * tt * tt;
            if r2 >= 1.0 {
                continue;
            }
            let wgt = (-ALPHA * r2).exp() - floor_w;
            wsum += wgt;
            if let Some(ix) = wrap[0].cell_index(is, w) {
                let p = px[(iy * w + ix) as usize];
                for (o, v) in sum.iter_mut().zip(p) {
                    *o += wgt * f64::from(v);
                }
            }
        }
    }
    (wsum > 0.0).then(|| sum.map(|v| v / wsum))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Texels, build_tree};

    fn mip(w: u32, h: u32, f: impl Fn(u32, u32) -> f32) -> Mip {
        let data = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| f(x, y))
            .collect();
        let t = build_tree(
            &Texels::from_linear_premultiplied(data, w, h, 1).unwrap(),
            None,
        )
        .unwrap();
        Mip::from_tree(&t)
    }

    fn square(c: [f64; 2], r: f64) -> [[f64; 2]; 4] {
        [
            [c[0] - r, c[1] - r],
            [c[0] + r, c[1] - r],
            [c[0] + r, c[1] + r],
            [c[0] - r, c[1] + r],
        ]
    }

    #[test]
    fn constant_texture_stays_constant() {
        let m = mip(64, 64, |_, _| 0.3);
        for q in [
            square([0.3, 0.7], 0.001),
            square([0.5, 0.5], 0.2),
            [[0.0, 0.0], [3.0, 0.01], [3.0, 0.02], [0.0, 0.01]],
        ] {
            let c = lookup(&m, &q, [Wrap::Repeat; 2]);
            assert!((c[0] - 0.3).abs() < 1e-6, "{c:?} for {q:?}");
        }
    }

    #[test]
    fn large_footprint_gives_the_mean_and_degenerate_input_is_finite() {
        let m = mip(64, 64, |x, y| ((x / 8 + y / 8) % 2) as f32);
        let c = lookup(&m, &square([0.5, 0.5], 2.0), [Wrap::Repeat; 2]);
        assert!((c[0] - 0.5).abs() < 0.02, "{c:?}");
        let p = lookup(&m, &[[0.1, 0.1]; 4], [Wrap::Repeat; 2]);
        assert!(p[0].is_finite() && (0.0..=1.0).contains(&p[0]));
        let n = lookup(&m, &[[f64::NAN, 0.1]; 4], [Wrap::Repeat; 2]);
        assert!((n[0] - 0.5).abs() < 1e-6);
    }

    #[test]
    fn anisotropic_footprint_resolves_stripes_along_its_minor_axis() {
        // vertical stripes 4 texels wide; a footprint long in t, one texel
        // wide in s, stays on a stripe (a trilinear MIP would blur to grey)
        let m = mip(256, 256, |x, _| ((x / 4) % 2) as f32);
        let q = [
            [9.5 / 256.0, 0.2],
            [10.5 / 256.0, 0.2],
            [10.5 / 256.0, 0.3],
            [9.5 / 256.0, 0.3],
        ];
        let c = lookup(&m, &q, [Wrap::Repeat; 2]);
        assert!(c[0] < 0.25, "{c:?}");
    }
}
