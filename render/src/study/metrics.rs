//! Error figures of an image against a reference: pure arithmetic, no I/O.
//!
//! Images are row-major, top row first, `width x height` pixels of linear
//! RGBA; errors are taken over the first `channels` channels (1 for the
//! grey horizon textures, 3 for colour scenes). Pixel values are in `[0, 1]`,
//! so PSNR uses peak 1: `PSNR = -10 log10(MSE)`.

use std::ops::Range;

/// Root-mean-square difference over the pixel rows `rows` (all columns).
/// `NaN` for an empty row range or mismatched sizes.
pub fn rmse(a: &[[f32; 4]], b: &[[f32; 4]], width: u32, rows: Range<u32>, channels: usize) -> f64 {
    let w = width as usize;
    if a.len() != b.len() || w == 0 || rows.is_empty() || channels == 0 || channels > 4 {
        return f64::NAN;
    }
    let (mut s, mut n) = (0.0f64, 0u64);
    for j in rows {
        let lo = j as usize * w;
        let (Some(ra), Some(rb)) = (a.get(lo..lo + w), b.get(lo..lo + w)) else {
            return f64::NAN;
        };
        for (p, q) in ra.iter().zip(rb) {
            for c in 0..channels {
                let d = f64::from(p[c]) - f64::from(q[c]);
                s += d * d;
                n += 1;
            }
        }
    }
    (s / n as f64).sqrt()
}

/// PSNR in dB for peak 1 from an RMSE (`inf` for 0).
pub fn psnr(rmse: f64) -> f64 {
    -20.0 * rmse.log10()
}

/// Self-error of a Monte-Carlo estimate from two independent estimates `a`,
/// `b` of the same quantity: `RMS(a - b) / sqrt 2`, the RMSE of either one
/// against the exact value (their errors are independent, equal in spread).
pub fn self_error(
    a: &[[f32; 4]],
    b: &[[f32; 4]],
    width: u32,
    rows: Range<u32>,
    channels: usize,
) -> f64 {
    rmse(a, b, width, rows, channels) / std::f64::consts::SQRT_2
}

/// Pixel-row bands of the horizon scene where the figures are taken.
#[derive(Clone, Debug, PartialEq)]
pub struct Bands {
    /// Continuous image `y` of the horizon line.
    pub horizon_y: f64,
    /// Rows wholly below the horizon: `ceil(horizon_y)..height`.
    pub below: Range<u32>,
    /// The rows nearest the horizon: `below.start .. below.start + max(2,
    /// height / 24)` (16 rows at 384): footprints hundreds of texels long,
    /// where supersampling aliases and MIP turns grey.
    pub near: Range<u32>,
    /// Mid-distance rows (after the near band) whose centre pixel's
    /// footprint has anisotropy (major/minor extent) 2 to 4: an isotropic
    /// filter sized by the major extent (trilinear MIP) blurs detail there
    /// that the minor extent still resolves.
    pub mid: Range<u32>,
}

/// Extents of a footprint quad along its two mid-lines, in texels
/// (`[major, minor]`), for a quad in tile units of a `size x size` texture.
pub fn quad_extents(q: &[[f64; 2]; 4], size: f64) -> [f64; 2] {
    let e1 = [
        ((q[1][0] - q[0][0]) + (q[2][0] - q[3][0])) * 0.5 * size,
        ((q[1][1] - q[0][1]) + (q[2][1] - q[3][1])) * 0.5 * size,
    ];
    let e2 = [
        ((q[3][0] - q[0][0]) + (q[2][0] - q[1][0])) * 0.5 * size,
        ((q[3][1] - q[0][1]) + (q[2][1] - q[1][1])) * 0.5 * size,
    ];
    let (a, b) = (e1[0].hypot(e1[1]), e2[0].hypot(e2[1]));
    [a.max(b), a.min(b)]
}

/// Bands of an image of `height` rows whose horizon is at `horizon_y`, from
/// `extents(j)`: the `[major, minor]` footprint extents (texels) of the
/// centre pixel of row `j` (rows below the horizon only).
pub fn bands(height: u32, horizon_y: f64, extents: impl Fn(u32) -> [f64; 2]) -> Bands {
    let first = (horizon_y.max(0.0).ceil() as u32).min(height);
    let near_end = (first + (height / 24).max(2)).min(height);
    let mid_rows: Vec<u32> = (near_end..height)
        .filter(|&j| {
            let [maj, min] = extents(j);
            maj >= 2.0 * min && maj <= 4.0 * min
        })
        .collect();
    let mid = match (mid_rows.first(), mid_rows.last()) {
        (Some(&a), Some(&b)) => a..b + 1,
        _ => near_end..near_end,
    };
    Bands {
        horizon_y,
        below: first..height,
        near: first..near_end,
        mid,
    }
}

/// Whether `errors` (ordered by rising effort) falls overall: the last is
/// below the first, and no step rises by more than `slack` (relative) —
/// Monte-Carlo methods may wobble by their own noise.
pub fn falls_with_effort(errors: &[f64], slack: f64) -> bool {
    errors.len() >= 2
        && errors.iter().all(|e| e.is_finite())
        && errors[errors.len() - 1] < errors[0]
        && errors.windows(2).all(|w| w[1] <= w[0] * (1.0 + slack))
}

/// Points on the lower-left frontier of the (time, error) plane: those no
/// other point beats on both time and error. Returns their indices, by
/// rising time.
pub fn pareto(points: &[(f64, f64)]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..points.len())
        .filter(|&i| points[i].0.is_finite() && points[i].1.is_finite())
        .collect();
    idx.sort_by(|&a, &b| points[a].0.total_cmp(&points[b].0));
    let mut out = Vec::new();
    let mut best = f64::INFINITY;
    for i in idx {
        if points[i].1 < best {
            best = points[i].1;
            out.push(i);
        }
    }
    out
}

/// Time the cheapest point of `curve` (time, error) needs to reach `error`
/// or better, linearly interpolated in log-log between the points that
/// straddle it (`None` if the curve never gets there).
pub fn time_to_reach(curve: &[(f64, f64)], error: f64) -> Option<f64> {
    let mut pts: Vec<(f64, f64)> = curve
        .iter()
        .copied()
        .filter(|p| p.0 > 0.0 && p.1 > 0.0 && p.0.is_finite() && p.1.is_finite())
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut prev: Option<(f64, f64)> = None;
    for p in pts {
        if p.1 <= error {
            return Some(match prev {
                Some(q) if q.1 > error => {
                    let f = (error.ln() - q.1.ln()) / (p.1.ln() - q.1.ln());
                    (q.0.ln() + f * (p.0.ln() - q.0.ln())).exp()
                }
                _ => p.0,
            });
        }
        prev = Some(prev.map_or(p, |q: (f64, f64)| if p.1 < q.1 { p } else { q }));
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rmse_and_psnr() {
        let a = vec![[0.5f32, 0.0, 0.0, 1.0]; 6];
        let mut b = a.clone();
        b[3][0] = 0.8; // row 1, column 0 (width 3)
        assert_eq!(rmse(&a, &b, 3, 0..1, 1), 0.0);
        let e = rmse(&a, &b, 3, 1..2, 1);
        assert!((e - (0.09f64 / 3.0).sqrt()).abs() < 1e-6);
        assert!((psnr(0.1) - 20.0).abs() < 1e-12);
        assert!(rmse(&a, &b, 3, 2..2, 1).is_nan());
        assert!(rmse(&a, &b[..3], 3, 0..1, 1).is_nan());
    }

    #[test]
    fn bands_follow_the_extents() {
        // anisotropy falls towards the bottom: 12 / (j - 9)
        let b = bands(40, 9.3, |j| [12.0 / f64::from(j - 9), 1.0]);
        assert_eq!(b.below, 10..40);
        assert_eq!(b.near, 10..12);
        assert_eq!(b.mid.start, 12); // anisotropy 4 at j = 12
        assert_eq!(b.mid.end, 16); // anisotropy 2 at j = 15
    }

    #[test]
    fn effort_and_frontier() {
        assert!(falls_with_effort(&[0.1, 0.05, 0.051, 0.01], 0.05));
        assert!(!falls_with_effort(&[0.1, 0.2, 0.01], 0.05));
        assert!(!falls_with_effort(&[0.1], 0.05));
        let p = [(1.0, 0.5), (2.0, 0.6), (3.0, 0.1), (0.5, 0.9)];
        assert_eq!(pareto(&p), vec![3, 0, 2]);
        let t = time_to_reach(&[(1.0, 0.1), (10.0, 0.01)], 0.1 / 10f64.sqrt()).unwrap();
        assert!((t - 10f64.sqrt()).abs() < 1e-9, "{t}"); // halfway in log-log
        assert_eq!(time_to_reach(&[(1.0, 0.1)], 0.01), None);
    }
}
