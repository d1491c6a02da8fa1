//! The exact box-filtered reference of the horizon scene
//! (`../shared/docs/horizon.md`): per pixel, the mean over the pixel's
//! square in **screen** space of the box-reconstructed texture (texel
//! `(s, t)` constant over its cell, repeat wrap) hit by the ray, `0` where
//! the ray misses the plane. Pure arithmetic, no I/O, deterministic.
//!
//! Spaces and units: image coordinates `(x, y)` in pixels, `y` down, pixel
//! `(i, j)` the square `[i, i+1) x [j, j+1)` (see [`crate::camera`]); texture
//! coordinates `(u, v) = (P.x / 4, P.z / 4)` in tiles, texel column
//! `floor(W u) mod W`, row `floor(H v) mod H`.
//!
//! # The math
//!
//! The camera has no roll and looks at the plane `y = 0` from above:
//! `r = (±1, 0, 0)`, `f.x = u'.x = 0`. Then `D(x, y) = f + a(x) r + b(y) u'`
//! has `D.x = a(x) r.x` (screen `x` only) while `D.y` and `D.z` depend on the
//! screen `y` only, linearly. Write `δ = y - y_h` (`y_h` the horizon) so
//! `D.y = s1 δ` with `s1 < 0`. With `t = -E.y / D.y`:
//!
//! - `v(δ) = v∞ + γ / δ`: texel **rows** are horizontal screen lines;
//! - `u(x, δ) = u0 + G(x) / δ` with `u0 = E.x / 4`, `G(x) = -E.y r.x a(x) / (4 s1)`:
//!   for a fixed `δ`, `u` is linear in `x` with slope `α = G'(x) / δ`.
//!
//! The pixel integral over `x` is then `(C_r(u(i+1)) - C_r(u(i))) / α` where
//! `C_r(u) = ∫_0^u f(u', row r) du'`. Split `C_r(u) = u S_r + p_r(frac u)`
//! (`S_r` the row mean, `p_r` periodic and bounded). Since `1/α = Λ δ` with
//! `Λ δ · (u(i+1) - u(i)) = 1` exactly, the `u S_r` part of a pixel is
//! `∫ S_{r(δ)} dδ`, the same for every pixel of the row: a sum over texel-row
//! crossings (`v = q / H` is a linear equation in `δ`). The `p` part is an
//! **edge** integral `P(i) = ∫ Λ δ p_r(frac u(i, δ)) dδ` along the screen line
//! `x = i`, shared by the two pixels beside it: `pixel = ∫ S + P(i+1) - P(i)`.
//! On a `δ` interval where both the texel row `r` and the texel column `N`
//! are constant, `p_r = Q_{r,c} + B_{r,c} (u - n)` (`c = N mod W`,
//! `n = floor(N / W)`, `B = f - S_r`, `Q` from the row's prefix sums), and
//! `Λ δ u = Λ u0 δ + L(i)` with `L(i) = Λ G(i) = a(i) / (da/dx)` (about
//! `i - W/2`), so the piece is closed form:
//! `Λ (Q - B (n - u0)) (δb² - δa²) / 2 + B L(i) (δb - δa)`. Column crossings
//! (`u = N / W`) are again linear in `δ`; each edge merges them with the row
//! crossings.
//!
//! Near the horizon the crossings explode (`u` and `v` grow like `1/δ`), so:
//!
//! - a texel-row piece whose `p` part is small for *any* edge,
//!   `b = R_r |Λ| (δb² - δa²) / 2` (`R_r = max p_r - min p_r`), may be left
//!   unresolved into columns: the `p` parts of the two edges of a pixel then
//!   differ by at most `b`, which is added to the pixel row's certified
//!   bound (the same for every edge, so one decision per row piece). Rows
//!   wholly below the horizon do so while their summed bound stays within
//!   `tol`; the row straddling `y_h + eta` for every piece with `b <= tol`
//!   (resolving it all would cost ~`1/eta` texel rows per edge);
//! - on `δ in [0, eta]` (infinitely many texel rows) the texture mean is used,
//!   and `eta (max - min)` goes into the bound.
//!
//! Everything else is exact up to f64 rounding (about `1e-13` here: the `p`
//! pieces cancel terms of size `|u Λ δ| ~ W` against results of size 1).

use std::ops::Range;

use rayon::prelude::*;

use crate::camera::{Camera, Projection};

/// A grey texture as linear values, row-major, top row (`t = 0`) first.
#[derive(Clone, Debug)]
pub struct Texels {
    pub width: u32,
    pub height: u32,
    pub values: Vec<f64>,
}

impl Texels {
    /// From 8-bit codes (value = code / 255, linear data, as the study's
    /// PNGs). Errors on a size mismatch or an empty texture.
    pub fn from_codes(width: u32, height: u32, codes: &[u8]) -> Result<Texels, String> {
        if width == 0 || height == 0 || codes.len() != width as usize * height as usize {
            return Err(format!(
                "texture {width}x{height} with {} codes",
                codes.len()
            ));
        }
        Ok(Texels {
            width,
            height,
            values: codes.iter().map(|&c| f64::from(c) / 255.0).collect(),
        })
    }
}

/// Accuracy knobs (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExactOptions {
    /// `p`-term bound (pixel value units) that unresolved texel-row pieces
    /// may add: per pixel row for rows wholly below `y_h + eta`, per piece in
    /// the row that straddles it (there the pieces number ~`1/eta` and the
    /// sum is that row's bound). Smaller: tighter bound, slower rows next to
    /// the horizon.
    pub tol: f64,
    /// Band `[y_h, y_h + eta]` (pixels) under the horizon given the texture
    /// mean. Smaller: tighter bound, more texel rows to walk (about
    /// `H γ / eta`: ~1e9 at 512x384 for 1e-4).
    pub eta: f64,
}

impl Default for ExactOptions {
    fn default() -> Self {
        ExactOptions {
            tol: 1e-9,
            eta: 1e-4,
        }
    }
}

/// The reference image and its certified error bound.
#[derive(Clone, Debug)]
pub struct Exact {
    pub width: u32,
    pub height: u32,
    /// Pixel values, row-major, top row first.
    pub values: Vec<f64>,
    /// Per pixel row: a bound on `|value - exact box integral|` valid for
    /// every pixel of the row (f64 rounding aside).
    pub row_bound: Vec<f64>,
    /// Continuous image `y` of the horizon.
    pub horizon_y: f64,
}

impl Exact {
    pub fn grey_f32(&self) -> Vec<f32> {
        self.values.iter().map(|&v| v as f32).collect()
    }

    /// The largest certified bound over pixel rows `rows` (0 for none).
    pub fn max_bound(&self, rows: Range<u32>) -> f64 {
        self.row_bound
            .get(rows.start as usize..(rows.end as usize).min(self.row_bound.len()))
            .unwrap_or(&[])
            .iter()
            .fold(0.0, |a, &b| a.max(b))
    }
}

/// The camera-derived constants of the module docs.
struct Geometry {
    /// Horizon, continuous image `y`.
    y_h: f64,
    /// `1/α = Λ δ`.
    lam: f64,
    u0: f64,
    v_inf: f64,
    gamma: f64,
    /// `L(i) = a(i) / (da/dx)` of every edge `x = i`, `i in 0..=width`.
    l: Vec<f64>,
}

/// Components that must vanish are taken as 0 below this (the study's
/// camera has them exactly 0).
const FLAT: f64 = 1e-12;

fn geometry(cam: &Camera) -> Result<Geometry, String> {
    if cam.projection != Projection::Perspective {
        return Err("exact reference: needs a perspective camera".into());
    }
    let (f, r, up, e) = (cam.forward, cam.right, cam.up, cam.eye);
    if r.y.abs() > FLAT || r.z.abs() > FLAT || f.x.abs() > FLAT || up.x.abs() > FLAT {
        return Err(format!(
            "exact reference: the camera must have no roll or yaw (right {r}, forward {f}, up {up})"
        ));
    }
    if !(e.y > 0.0 && up.y > 0.0 && e.is_finite()) {
        return Err(format!(
            "exact reference: the camera must be above the plane y = 0 and upright (eye {e}, up {up})"
        ));
    }
    let (w, h) = (f64::from(cam.width), f64::from(cam.height));
    let (tw, th) = (cam.tan_half_w, cam.tan_half_h);
    if !(tw > 0.0 && th > 0.0 && tw.is_finite() && th.is_finite()) {
        return Err("exact reference: degenerate image window".into());
    }
    // D.y = f.y + b u'.y with b = (1 - 2y/H) th + off_b: linear in y
    let s1 = -2.0 * th * up.y / h;
    let b_h = -f.y / up.y; // b on the horizon
    let y_h = 0.5 * h * (1.0 - (b_h - cam.offset[1]) / th);
    let z_h = f.z + b_h * up.z; // D.z on the horizon
    let z1 = -2.0 * th * up.z / h;
    // v = (E.z - E.y D.z / D.y) / 4 with D.z = z_h + z1 δ, D.y = s1 δ
    let v_inf = (e.z - e.y * z1 / s1) / 4.0;
    let gamma = -e.y * z_h / (4.0 * s1);
    // u = (E.x + t D.x) / 4 = u0 + G / δ, G = -E.y r.x a / (4 s1);
    // 1/α = 1 / (dG/dx / δ) = Λ δ with dG/dx = -E.y r.x k / (4 s1)
    let k = 2.0 * tw / w; // da/dx
    let rx = r.x.signum();
    let lam = -4.0 * s1 / (e.y * rx * k);
    let l = (0..=cam.width)
        .map(|i| f64::from(i) - 0.5 * w + cam.offset[0] / k)
        .collect();
    let g = Geometry {
        y_h,
        lam,
        u0: e.x / 4.0,
        v_inf,
        gamma,
        l,
    };
    if ![g.y_h, g.lam, g.v_inf, g.gamma]
        .iter()
        .all(|v| v.is_finite())
    {
        return Err("exact reference: camera constants are not finite".into());
    }
    Ok(g)
}

/// Per texel row: mean `S_r`, range `R_r` of `p_r`, and per texel `[Q, B]`
/// (`p_r(φ) = Q + B φ` on the texel's `φ` interval, `φ` in tiles).
struct Rows {
    w: usize,
    h: usize,
    mean: Vec<f64>,
    range: Vec<f64>,
    qb: Vec<[f64; 2]>,
    all_mean: f64,
    spread: f64,
}

fn rows_of(t: &Texels) -> Result<Rows, String> {
    let (w, h) = (t.width as usize, t.height as usize);
    if w == 0 || h == 0 || t.values.len() != w * h || !t.values.iter().all(|v| v.is_finite()) {
        return Err("exact reference: texture size or values invalid".into());
    }
    let wf = w as f64;
    let (mut mean, mut range, mut qb) = (
        Vec::with_capacity(h),
        Vec::with_capacity(h),
        Vec::with_capacity(w * h),
    );
    for row in t.values.chunks_exact(w) {
        let s: f64 = row.iter().sum::<f64>() / wf;
        let (mut pre, mut lo, mut hi) = (0.0f64, 0.0f64, 0.0f64);
        for (c, &fv) in row.iter().enumerate() {
            let phi = c as f64 / wf;
            // c_r(φ) = pre + f (φ - c/W) = Q + f φ;  p = c_r - S φ
            qb.push([pre - fv * phi, fv - s]);
            pre += fv / wf;
            let p = pre - (c + 1) as f64 / wf * s;
            lo = lo.min(p);
            hi = hi.max(p);
        }
        mean.push(s);
        range.push(hi - lo);
    }
    let all_mean = mean.iter().sum::<f64>() / h as f64;
    let (mn, mx) = t
        .values
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    Ok(Rows {
        w,
        h,
        mean,
        range,
        qb,
        all_mean,
        spread: mx - mn,
    })
}

/// Texel-row walks longer than this are refused (an `eta` far too small).
const MAX_ROW_PIECES: f64 = 2e10;

/// The exact reference of the horizon scene seen by `cam` (see the module
/// docs). Errors (never panics) on a camera it does not model, an invalid
/// texture or options.
pub fn exact_reference(cam: &Camera, tex: &Texels, opt: &ExactOptions) -> Result<Exact, String> {
    let (values, row_bound, horizon_y) = exact_rows(cam, tex, opt, 0..cam.height)?;
    Ok(Exact {
        width: cam.width,
        height: cam.height,
        values,
        row_bound,
        horizon_y,
    })
}

/// The pixel rows `rows` (clipped to the image) of [`exact_reference`]:
/// their values (row-major), per-row bounds and the horizon `y`. Pixel rows
/// are independent, so this is the same numbers as the whole frame's.
pub fn exact_rows(
    cam: &Camera,
    tex: &Texels,
    opt: &ExactOptions,
    rows: Range<u32>,
) -> Result<(Vec<f64>, Vec<f64>, f64), String> {
    if !(opt.tol >= 0.0 && opt.eta > 0.0 && opt.tol.is_finite() && opt.eta.is_finite()) {
        return Err(format!("exact reference: bad options {opt:?}"));
    }
    let g = geometry(cam)?;
    let t = rows_of(tex)?;
    // texel rows walked in the row nearest the horizon: refuse absurd ones
    if t.h as f64 * g.gamma.abs() / opt.eta > MAX_ROW_PIECES {
        return Err(format!(
            "exact reference: eta {} needs over {MAX_ROW_PIECES:e} texel rows",
            opt.eta
        ));
    }
    let w = cam.width as usize;
    let rows = rows.start.min(cam.height)..rows.end.min(cam.height);
    let per_row: Vec<(Vec<f64>, f64)> = rows
        .into_par_iter()
        .map(|j| pixel_row(&g, &t, opt, f64::from(j), w))
        .collect();
    let mut values = Vec::with_capacity(w * per_row.len());
    let mut bound = Vec::with_capacity(per_row.len());
    for (v, b) in per_row {
        values.extend(v);
        bound.push(b);
    }
    Ok((values, bound, g.y_h))
}

/// One pixel row `[j, j+1]`: its `w` values and its bound.
fn pixel_row(g: &Geometry, t: &Rows, opt: &ExactOptions, j: f64, w: usize) -> (Vec<f64>, f64) {
    let (da, db) = (j - g.y_h, j + 1.0 - g.y_h);
    if db <= 0.0 {
        // wholly above the horizon: every ray misses
        return (vec![0.0; w], 0.0);
    }
    let (mut shared, mut bound) = (0.0f64, 0.0f64);
    // [0, eta]: the texture mean, off by at most (max - min) per unit δ
    let (e0, e1) = (da.max(0.0), db.min(opt.eta));
    if e1 > e0 {
        shared += t.all_mean * (e1 - e0);
        bound += t.spread * (e1 - e0);
    }
    let start = da.max(opt.eta);
    let straddles = da < opt.eta;
    let mut exact: Vec<(f64, f64, usize)> = Vec::new();
    if start < db {
        let h_tex = t.h as f64;
        let v_of = |d: f64| g.v_inf + g.gamma / d;
        let m0 = (h_tex * v_of(start)).floor() as i64;
        let m1 = (h_tex * v_of(db)).floor() as i64;
        let step = if m1 >= m0 { 1 } else { -1 };
        let mut m = m0;
        let mut d0 = start;
        let mut sum = Kahan::default();
        let mut bsum = Kahan::default();
        loop {
            // leave texel row m at v = (m + 1) / H going up, m / H going down
            let d1 = if m == m1 {
                db
            } else {
                let vb = if step > 0 { m + 1 } else { m } as f64 / h_tex;
                // max/min rather than clamp: a NaN falls back to d0
                (g.gamma / (vb - g.v_inf)).max(d0).min(db)
            };
            let r = m.rem_euclid(t.h as i64) as usize;
            let dd = d1 - d0;
            sum.add(t.mean[r] * dd);
            let b = t.range[r] * g.lam.abs() * dd * (d1 + d0) * 0.5;
            // the straddling row: each piece within tol (their sum is its
            // bound); rows below: the whole row's bound within tol
            let ok = if straddles {
                b <= opt.tol
            } else {
                bsum.total() + b <= opt.tol
            };
            if ok {
                bsum.add(b);
            } else if dd > 0.0 {
                exact.push((d0, d1, r));
            }
            if m == m1 {
                break;
            }
            m += step;
            d0 = d1;
        }
        shared += sum.total();
        bound += bsum.total();
    }
    // the p parts along every edge x = i, then pixel = shared + P(i+1) - P(i)
    let p: Vec<f64> = g.l.par_iter().map(|&l| edge(g, t, &exact, l)).collect();
    let v = (0..w).map(|i| shared + p[i + 1] - p[i]).collect();
    (v, bound)
}

/// `P = ∫ Λ δ p_r(frac u) dδ` along one edge (`L = Λ G`) over the resolved
/// texel-row pieces, each split at the edge's texel-column crossings.
fn edge(g: &Geometry, t: &Rows, pieces: &[(f64, f64, usize)], l: f64) -> f64 {
    if pieces.is_empty() {
        return 0.0;
    }
    let wt = t.w as f64;
    let gg = l / g.lam; // G: u = u0 + G / δ
    let u_of = |d: f64| g.u0 + gg / d;
    // du/dδ = -G / δ²: the column index moves by `dir` at each crossing
    let dir: i64 = if gg < 0.0 {
        1
    } else if gg > 0.0 {
        -1
    } else {
        0
    };
    // δ where column n is left (∞ if never)
    let cross = |n: i64| -> f64 {
        if dir == 0 {
            return f64::INFINITY;
        }
        let ub = if dir > 0 { n + 1 } else { n } as f64 / wt;
        let d = gg / (ub - g.u0);
        if d > 0.0 { d } else { f64::INFINITY }
    };
    let mut acc = Kahan::default();
    let mut at = f64::NAN; // where the column state below is valid
    let (mut n, mut next) = (0i64, f64::INFINITY);
    for &(d0, d1, r) in pieces {
        if d0 != at {
            n = (wt * u_of(d0)).floor() as i64;
            next = cross(n);
        }
        let row = &t.qb[r * t.w..(r + 1) * t.w];
        let mut cur = d0;
        loop {
            let end = next.min(d1);
            if end > cur {
                let c = n.rem_euclid(t.w as i64) as usize;
                let tile = n.div_euclid(t.w as i64) as f64;
                let [q, b] = row[c];
                let dd = end - cur;
                acc.add(g.lam * (q - b * (tile - g.u0)) * dd * (end + cur) * 0.5 + b * l * dd);
            }
            if next >= d1 {
                break;
            }
            cur = end.max(cur);
            n += dir;
            next = cross(n);
        }
        at = d1;
    }
    acc.total()
}

/// Compensated summation: the row walks add up to ~1e9 small terms.
#[derive(Default)]
struct Kahan {
    s: f64,
    c: f64,
}

impl Kahan {
    #[inline]
    fn add(&mut self, x: f64) {
        let y = x - self.c;
        let t = self.s + y;
        self.c = (t - self.s) - y;
        self.s = t;
    }
    fn total(&self) -> f64 {
        self.s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    /// The horizon.md camera at `w x h`.
    fn horizon_cam(w: u32, h: u32) -> Camera {
        Camera::look(
            DVec3::new(0.0, 1.0, 0.0),
            DVec3::new(0.0, -0.25, 1.0),
            DVec3::Y,
            60.0,
            w,
            h,
        )
        .unwrap()
    }

    fn checker(size: u32) -> Texels {
        let codes = crate::study::textures::StudyTexture::Checker.codes(size);
        Texels::from_codes(size, size, &codes).unwrap()
    }

    fn zoneplate(size: u32) -> Texels {
        let codes = crate::study::textures::StudyTexture::Zoneplate.codes(size);
        Texels::from_codes(size, size, &codes).unwrap()
    }

    /// Deterministic uniform numbers in [0, 1) (splitmix64).
    fn rng(seed: u64) -> impl FnMut() -> f64 {
        let mut x = seed;
        move || {
            x = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = x;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// Texel value hit through image point (x, y), by the camera's own ray
    /// (independent of the module's algebra); 0 on a miss.
    fn point(cam: &Camera, t: &Texels, x: f64, y: f64) -> f64 {
        let d = cam.direction(x, y);
        if d.y >= 0.0 {
            return 0.0;
        }
        let p = cam.eye + (-cam.eye.y / d.y) * d;
        let (u, v) = (p.x / 4.0, p.z / 4.0);
        let c = ((u * f64::from(t.width)).floor() as i64).rem_euclid(i64::from(t.width));
        let r = ((v * f64::from(t.height)).floor() as i64).rem_euclid(i64::from(t.height));
        t.values[r as usize * t.width as usize + c as usize]
    }

    /// Area of the convex polygon `poly` clipped to the unit square
    /// (Sutherland-Hodgman, shoelace).
    fn clipped_area(poly: &[[f64; 2]]) -> f64 {
        let mut pts = poly.to_vec();
        // keep k-th coordinate >= 0 or <= 1
        for (k, keep_low) in [(0, false), (0, true), (1, false), (1, true)] {
            let inside = |p: &[f64; 2]| if keep_low { p[k] <= 1.0 } else { p[k] >= 0.0 };
            let edge = if keep_low { 1.0 } else { 0.0 };
            let mut out = Vec::new();
            for idx in 0..pts.len() {
                let a = pts[idx];
                let b = pts[(idx + 1) % pts.len()];
                let (ia, ib) = (inside(&a), inside(&b));
                if ia {
                    out.push(a);
                }
                if ia != ib {
                    let s = (edge - a[k]) / (b[k] - a[k]);
                    out.push([a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])]);
                }
            }
            pts = out;
            if pts.is_empty() {
                return 0.0;
            }
        }
        let mut a = 0.0;
        for idx in 0..pts.len() {
            let (p, q) = (pts[idx], pts[(idx + 1) % pts.len()]);
            a += p[0] * q[1] - q[0] * p[1];
        }
        0.5 * a.abs()
    }

    /// Brute force: every texel square of the pixel's footprint projected to
    /// the screen (a convex quad) and clipped to the pixel.
    fn brute(cam: &Camera, t: &Texels, i: u32, j: u32) -> f64 {
        let (x, y) = (f64::from(i), f64::from(j));
        let (wt, ht) = (f64::from(t.width), f64::from(t.height));
        let corners = [(x, y), (x + 1.0, y), (x + 1.0, y + 1.0), (x, y + 1.0)];
        let (mut c0, mut c1, mut r0, mut r1) = (i64::MAX, i64::MIN, i64::MAX, i64::MIN);
        for (cx, cy) in corners {
            let d = cam.direction(cx, cy);
            let p = cam.eye + (-cam.eye.y / d.y) * d;
            let (cu, cv) = (
                (p.x / 4.0 * wt).floor() as i64,
                (p.z / 4.0 * ht).floor() as i64,
            );
            c0 = c0.min(cu);
            c1 = c1.max(cu);
            r0 = r0.min(cv);
            r1 = r1.max(cv);
        }
        let mut sum = 0.0;
        for r in r0..=r1 {
            for c in c0..=c1 {
                let q: Vec<[f64; 2]> = [(c, r), (c + 1, r), (c + 1, r + 1), (c, r + 1)]
                    .iter()
                    .map(|&(a, b)| {
                        let s = cam
                            .project(DVec3::new(4.0 * a as f64 / wt, 0.0, 4.0 * b as f64 / ht))
                            .unwrap();
                        // relative to the pixel corner: small numbers, exact areas
                        [s[0] - x, s[1] - y]
                    })
                    .collect();
                let val = t.values[r.rem_euclid(i64::from(t.height)) as usize * t.width as usize
                    + c.rem_euclid(i64::from(t.width)) as usize];
                if val != 0.0 {
                    sum += val * clipped_area(&q);
                }
            }
        }
        sum
    }

    #[test]
    fn constant_texture_is_exact() {
        let cam = horizon_cam(512, 384);
        let t = Texels::from_codes(64, 64, &[200u8; 64 * 64]).unwrap();
        let e = exact_reference(&cam, &t, &ExactOptions::default()).unwrap();
        let c = 200.0 / 255.0;
        assert!((e.horizon_y - 108.861_561).abs() < 1e-6, "{}", e.horizon_y);
        for j in 0..384u32 {
            for i in 0..512u32 {
                let v = e.values[(j * 512 + i) as usize];
                if j >= 109 {
                    assert!((v - c).abs() < 1e-12, "({i}, {j}): {v}");
                } else if j < 108 {
                    assert_eq!(v, 0.0, "({i}, {j})");
                }
            }
        }
        // R_r is 0 up to the prefix sums' rounding
        assert!(e.max_bound(0..384) < 1e-12, "{}", e.max_bound(0..384));
    }

    #[test]
    fn matches_clipped_texel_quads() {
        let cam = horizon_cam(512, 384);
        for (name, t) in [("checker", checker(1024)), ("zoneplate", zoneplate(1024))] {
            let mut rnd = rng(7);
            let mut picks: Vec<(u32, u32)> = (0..20)
                .map(|_| ((rnd() * 512.0) as u32, 150 + (rnd() * 234.0) as u32))
                .collect();
            picks.extend([(3, 115), (256, 120), (500, 130), (77, 125)]);
            for (i, j) in picks {
                let b = brute(&cam, &t, i, j);
                let (row, _, _) = exact_rows(&cam, &t, &ExactOptions::default(), j..j + 1).unwrap();
                let v = row[i as usize];
                assert!(
                    (v - b).abs() <= 1e-9,
                    "{name} ({i}, {j}): exact {v} brute force {b}"
                );
            }
        }
    }

    #[test]
    fn near_horizon_matches_point_sampling() {
        let cam = horizon_cam(512, 384);
        for t in [checker(1024), zoneplate(1024)] {
            let (e, bound, _) = exact_rows(&cam, &t, &ExactOptions::default(), 109..113).unwrap();
            assert!(bound.iter().all(|&b| b <= 1e-9), "{bound:?}");
            let mut rnd = rng(11);
            for (i, j) in [(40u32, 109u32), (300, 110), (480, 112)] {
                let n = 512;
                let (mut s, mut s2) = (0.0, 0.0);
                for a in 0..n {
                    for b in 0..n {
                        let x = f64::from(i) + (f64::from(a) + rnd()) / f64::from(n);
                        let y = f64::from(j) + (f64::from(b) + rnd()) / f64::from(n);
                        let p = point(&cam, &t, x, y);
                        s += p;
                        s2 += p * p;
                    }
                }
                let m = f64::from(n * n);
                let mean = s / m;
                // iid sigma: an upper bound for the stratified estimate's
                let sigma = ((s2 / m - mean * mean).max(0.0) / m).sqrt();
                let v = e[((j - 109) * 512 + i) as usize];
                assert!(
                    (v - mean).abs() <= 5.0 * sigma + 1e-12,
                    "({i}, {j}): exact {v}, sampled {mean} ± {sigma}"
                );
            }
        }
    }

    #[test]
    fn study_camera_small_frame() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/scenes");
        let scene = crate::scene::usd::load(&dir.join("horizon.usda")).unwrap();
        let cam = Camera::from_usd(&scene.camera, 128, 96).unwrap();
        let e = exact_reference(&cam, &checker(1024), &ExactOptions::default()).unwrap();
        assert_eq!(e.values.len(), 128 * 96);
        let (lo, hi) = e
            .values
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        // [0, 1] up to f64 rounding (pixels of one checker colour)
        assert!(lo >= -1e-12 && hi <= 1.0 + 1e-12, "{lo} {hi}");
        assert!(e.values.iter().all(|v| v.is_finite()));
        // checker mean 0.5: far rows average out near it, near rows resolve
        let below = e.horizon_y.ceil() as u32;
        assert!(e.max_bound(below..96) < 1e-9);
        assert!(e.max_bound(0..96) < 1e-2, "{}", e.max_bound(0..96));
        eprintln!("128x96 checker: bound all {:e}", e.max_bound(0..96));
        // a rolled camera is refused, not approximated
        let mut rolled = cam;
        rolled.right = DVec3::new(-0.999, 0.0447, 0.0);
        assert!(exact_reference(&rolled, &checker(64), &ExactOptions::default()).is_err());
    }

    /// The full 512 x 384 checker frame on one thread, timed (run by hand:
    /// `cargo test --release -p fragtex-render --lib full_frame_time -- --ignored --nocapture`).
    #[test]
    #[ignore]
    fn full_frame_time() {
        let cam = horizon_cam(512, 384);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        for (name, t) in [("checker", checker(1024)), ("zoneplate", zoneplate(1024))] {
            let t0 = std::time::Instant::now();
            let e = pool
                .install(|| exact_reference(&cam, &t, &ExactOptions::default()))
                .unwrap();
            eprintln!(
                "{name} 512x384, one thread: {:.1} s; bound all {:e}, rows >= 109 {:e}",
                t0.elapsed().as_secs_f64(),
                e.max_bound(0..384),
                e.max_bound(109..384)
            );
        }
    }
}
