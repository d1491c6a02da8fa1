//! The dome light at render time: a lat-long environment map, the visible
//! background of pixels that miss everything, and the ambient light it
//! gives diffuse surfaces.
//!
//! Spaces: world directions are turned into the dome's local space by the
//! inverse of its rotation; there the map follows OpenEXR's lat-long
//! convention ([`crate::scene::lights`]): for a unit direction `d`,
//! latitude `asin(d.y)`, longitude `atan2(d.x, d.z)`, and the map point in
//! fragtex's texture-plane coordinates (`t` down, the top row first) is
//! `u = 1/2 - longitude / 2π`, `v = 1/2 - latitude / π`: `u` runs over
//! `[0, 1]` with the ±180° seam at `u = 0 = 1`, `v = 0` is the `+Y` pole.
//!
//! **Background.** A pixel whose four corner rays all miss gets the map
//! integrated over the quad its four corner directions make in `(u, v)`,
//! by `filter_footprint` (wrap repeat in `u`, clamp in `v`), as a surface
//! quad is. The hard cases:
//! - the seam: corners are unwrapped to lie within half a turn of a
//!   reference corner, so a quad across `u = 0 = 1` is one quad reaching
//!   past 1 (or below 0), which the repeat wrap integrates across the seam;
//! - a pole inside the quad (its corners wind once around the pole, e.g. a
//!   camera looking straight up): the footprint is a polar cap, the band
//!   of every longitude from the pole down to the colatitude `θc` of the cap
//!   with the quad's solid angle (`Ω = 2π (1 - cos θc)`), integrated as the
//!   rectangle `[u0, u0 + 1] x [0, θc / π]` (or its mirror at the `-Y`
//!   pole);
//! - a corner on a pole (longitude undefined) takes the mean longitude of
//!   its two neighbours, so the quad meets the pole row in an edge.
//!
//! The lookup averages over map area, not solid angle; near a pole the two
//! differ by the `cos(latitude)` of the map's rows, a bounded difference
//! for maps that vary smoothly there (always the case at the pole itself,
//! where every column is one direction).
//!
//! **Ambient light.** The irradiance from the dome on a surface of normal
//! `n`, without occlusion, is evaluated from the map's 9 spherical-harmonic
//! coefficients (order 2, Ramamoorthi and Hanrahan 2001: within a few
//! percent of the exact irradiance for any map, exact for a constant one),
//! computed once from the map's tree (cells of at most 1/128 of the width
//! and 1/64 of the height, each weighted by its exact solid angle). The
//! shading factor (what multiplies the albedo) is `E(n) / π`; a constant
//! dome of radiance `L` gives `L`. Occlusion is [`crate::shading`]'s.

use std::sync::Arc;

use glam::{DMat3, DVec2, DVec3};

use crate::scene::DomeLight;
use crate::surfaces::straight_rgb;
use crate::textures::read_texture;
use fragtex::Texture;
use fragtex::texture::tree::Tree;
use fragtex::yardstick::mip::Mip;

/// The dome at render time (module docs).
pub(crate) struct Environment {
    /// Dome radiance (colour, intensity, exposure): multiplies the map.
    pub radiance: [f64; 3],
    /// The lat-long map and its pyramid (MIP-based filters); `None`: a
    /// constant dome.
    pub map: Option<(Arc<Texture>, Option<Arc<Mip>>)>,
    /// World direction to dome-local (a rotation).
    to_local: DMat3,
    /// Spherical-harmonic coefficients of the radiance (`radiance` included),
    /// dome-local directions, RGB.
    sh: [[f64; 3]; 9],
    /// The dome's `inputs:shadow:enable`.
    pub shadows: bool,
}

impl Environment {
    /// The environment of `dome`; an unreadable map warns and leaves the
    /// dome constant (its colour alone).
    pub fn new(dome: &DomeLight, mip: bool, warnings: &mut Vec<String>) -> Environment {
        let m = DMat3::from_mat4(dome.to_world);
        // the rotation of the dome's transform (scale and shear dropped;
        // a mirroring transform mirrors the map)
        let x = m.x_axis.try_normalize().unwrap_or(DVec3::X);
        let y = (m.y_axis - x * m.y_axis.dot(x))
            .try_normalize()
            .unwrap_or_else(|| x.any_orthonormal_vector());
        let z = if m.determinant() < 0.0 {
            y.cross(x)
        } else {
            x.cross(y)
        };
        let rot = DMat3::from_cols(x, y, z);
        let map = dome.texture.as_ref().and_then(|t| match read_texture(t) {
            Ok(tex) => {
                let mp = mip.then(|| Arc::new(Mip::from_tree(tex.tree())));
                Some((Arc::new(tex), mp))
            }
            Err(e) => {
                warnings.push(format!(
                    "{}: dome texture {:?} can't be read ({e}); the dome's colour alone is used",
                    t.shader, t.authored
                ));
                None
            }
        });
        let mut sh = [[0.0; 3]; 9];
        match &map {
            Some((tex, _)) => project_sh(tex.tree(), &mut sh),
            None => {
                // constant unit radiance: L00 = sqrt(4 pi)
                sh[0] = [(4.0 * std::f64::consts::PI).sqrt(); 3];
            }
        }
        for c in &mut sh {
            for (v, r) in c.iter_mut().zip(dome.radiance) {
                *v *= r;
            }
        }
        Environment {
            radiance: dome.radiance,
            map,
            to_local: rot.transpose(),
            sh,
            shadows: dome.shadows,
        }
    }

    /// Dome-local unit direction of a world direction (not necessarily
    /// unit); `None` if it is zero or not finite.
    pub fn local(&self, d: DVec3) -> Option<DVec3> {
        (self.to_local * d).try_normalize()
    }

    /// The footprint in map coordinates `(u, v)` (`v` down) of the four
    /// corner directions (world) of a pixel, in order around it (module
    /// docs: seam, poles). Directions that are zero give a point at the
    /// map's centre.
    pub fn footprint(&self, dirs: [DVec3; 4]) -> [[f64; 2]; 4] {
        let Some(l) = dirs
            .iter()
            .map(|d| self.local(*d))
            .collect::<Option<Vec<DVec3>>>()
        else {
            return [[0.5, 0.5]; 4];
        };
        let l = [l[0], l[1], l[2], l[3]];
        footprint_of(l)
    }

    /// Map point `(u, v)` of a world direction.
    pub fn point(&self, d: DVec3) -> [f64; 2] {
        match self.local(d) {
            Some(l) => {
                let uv = lat_long(l);
                [uv.x, uv.y]
            }
            None => [0.5, 0.5],
        }
    }

    /// Radiance for a map colour (tree channels, premultiplied): the
    /// straight RGB times the dome radiance.
    pub fn radiance_of(&self, raw: [f64; 4]) -> [f64; 3] {
        match &self.map {
            Some((tex, _)) => {
                let c = straight_rgb(raw.map(|v| v as f32), tex.tree().channels());
                [
                    c[0] * self.radiance[0],
                    c[1] * self.radiance[1],
                    c[2] * self.radiance[2],
                ]
            }
            None => self.radiance,
        }
    }

    /// The unoccluded diffuse shading factor `E(n) / π` for a world normal
    /// `n` (module docs), RGB, clamped at 0 (the truncated series may ring
    /// slightly negative for a dark side facing a tiny bright source).
    pub fn irradiance(&self, n: DVec3) -> [f64; 3] {
        let Some(d) = self.local(n) else {
            return [0.0; 3];
        };
        let y = sh_basis(d);
        // convolution with the clamped cosine: A0 = π, A1 = 2π/3, A2 = π/4,
        // divided by π
        let band = [
            1.0,
            2.0 / 3.0,
            2.0 / 3.0,
            2.0 / 3.0,
            0.25,
            0.25,
            0.25,
            0.25,
            0.25,
        ];
        let mut out = [0.0; 3];
        for k in 0..9 {
            for (o, c) in out.iter_mut().zip(self.sh[k]) {
                *o += band[k] * c * y[k];
            }
        }
        out.map(|v| v.max(0.0))
    }
}

/// `(u, v)` of a dome-local unit direction (module docs).
pub fn lat_long(d: DVec3) -> DVec2 {
    let lat = d.y.clamp(-1.0, 1.0).asin();
    let lon = d.x.atan2(d.z);
    DVec2::new(
        0.5 - lon / std::f64::consts::TAU,
        0.5 - lat / std::f64::consts::PI,
    )
}

/// Whether a unit direction is (numerically) a pole, where longitude is
/// undefined.
fn on_pole(d: DVec3) -> bool {
    d.x.hypot(d.z) <= 1e-12
}

/// The footprint of four dome-local unit directions (module docs).
pub fn footprint_of(l: [DVec3; 4]) -> [[f64; 2]; 4] {
    let pole: [bool; 4] = l.map(on_pole);
    let mut uv = l.map(lat_long);
    let Some(r) = (0..4).find(|&k| !pole[k]) else {
        // every corner on a pole: a point
        return [[0.5, uv[0].y]; 4];
    };
    let u0 = uv[r].x;
    // winding of the corner loop around the pole axis: sum of wrapped steps
    let mut wind = 0.0;
    if !pole.iter().any(|&p| p) {
        for k in 0..4 {
            let d = uv[(k + 1) % 4].x - uv[k].x;
            wind += d - d.round();
        }
    }
    if wind.abs() > 0.5 {
        // a pole inside: the polar cap of the quad's solid angle
        let omega = solid_angle(l[0], l[1], l[2]) + solid_angle(l[0], l[2], l[3]);
        let cos_c = (1.0 - omega / std::f64::consts::TAU).clamp(-1.0, 1.0);
        let vc = cos_c.acos() / std::f64::consts::PI;
        let north = l.iter().map(|d| d.y).sum::<f64>() > 0.0;
        let (va, vb) = if north { (0.0, vc) } else { (1.0 - vc, 1.0) };
        let a = u0 - 0.5;
        return [[a, va], [a + 1.0, va], [a + 1.0, vb], [a, vb]];
    }
    for k in 0..4 {
        if !pole[k] {
            uv[k].x -= (uv[k].x - u0).round();
        }
    }
    for k in 0..4 {
        if pole[k] {
            // the mean longitude of its neighbours (unwrapped already)
            let (a, b) = ((k + 3) % 4, (k + 1) % 4);
            uv[k].x = match (pole[a], pole[b]) {
                (false, false) => 0.5 * (uv[a].x + uv[b].x),
                (false, true) => uv[a].x,
                (true, false) => uv[b].x,
                (true, true) => u0,
            };
        }
    }
    uv.map(|p| [p.x, p.y])
}

/// Solid angle of the spherical triangle of three unit vectors (Van
/// Oosterom and Strackee).
fn solid_angle(a: DVec3, b: DVec3, c: DVec3) -> f64 {
    let det = a.dot(b.cross(c)).abs();
    let den = 1.0 + a.dot(b) + b.dot(c) + c.dot(a);
    2.0 * det.atan2(den)
}

/// The 9 real spherical harmonics of order <= 2 at a unit direction.
fn sh_basis(d: DVec3) -> [f64; 9] {
    let (x, y, z) = (d.x, d.y, d.z);
    [
        0.282_094_791_773_878_1,
        0.488_602_511_902_919_9 * y,
        0.488_602_511_902_919_9 * z,
        0.488_602_511_902_919_9 * x,
        1.092_548_430_592_079_2 * x * y,
        1.092_548_430_592_079_2 * y * z,
        0.315_391_565_252_520_05 * (3.0 * z * z - 1.0),
        1.092_548_430_592_079_2 * x * z,
        0.546_274_215_296_039_6 * (x * x - y * y),
    ]
}

/// Project a lat-long map (straight RGB) onto the 9 harmonics, adding into
/// `sh` (module docs).
fn project_sh(tree: &Tree, sh: &mut [[f64; 3]; 9]) {
    let (w, h) = (tree.width(), tree.height());
    let max_w = (w / 128).max(1);
    let max_h = (h / 64).max(1);
    let channels = tree.channels();
    let mut add_rect = |x0: u32, y0: u32, x1: u32, y1: u32, mean: [f32; 4]| {
        let c = straight_rgb(mean, channels);
        // tiles of at most max_w x max_h cells, each at its centre with its
        // exact solid angle
        let mut y = y0;
        while y < y1 {
            let yb = (y + max_h).min(y1);
            let (t0, t1) = (
                std::f64::consts::PI * f64::from(y) / f64::from(h),
                std::f64::consts::PI * f64::from(yb) / f64::from(h),
            );
            let mut x = x0;
            while x < x1 {
                let xb = (x + max_w).min(x1);
                let dphi = std::f64::consts::TAU * f64::from(xb - x) / f64::from(w);
                let omega = dphi * (t0.cos() - t1.cos());
                let u = (f64::from(x) + f64::from(xb)) * 0.5 / f64::from(w);
                let theta = 0.5 * (t0 + t1);
                // u = 1/2 - lon / 2π; colatitude theta from +Y
                let lon = std::f64::consts::PI * (1.0 - 2.0 * u);
                let d = DVec3::new(
                    theta.sin() * lon.sin(),
                    theta.cos(),
                    theta.sin() * lon.cos(),
                );
                let y9 = sh_basis(d);
                for k in 0..9 {
                    for (s, v) in sh[k].iter_mut().zip(c) {
                        *s += v * y9[k] * omega;
                    }
                }
                x = xb;
            }
            y = yb;
        }
    };
    let mut stack = vec![tree.root()];
    while let Some(node) = stack.pop() {
        let r = node.rect;
        if r.is_empty() {
            continue;
        }
        let small = r.x1 - r.x0 <= max_w && r.y1 - r.y0 <= max_h;
        match (small, tree.children(&node)) {
            (false, Some(c)) => stack.extend(c),
            _ => add_rect(r.x0, r.y0, r.x1, r.y1, tree.node(node.index).mean),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fragtex::Texels;

    fn dir(u: f64, v: f64) -> DVec3 {
        let lon = std::f64::consts::PI * (1.0 - 2.0 * u);
        let theta = std::f64::consts::PI * v;
        DVec3::new(
            theta.sin() * lon.sin(),
            theta.cos(),
            theta.sin() * lon.cos(),
        )
    }

    #[test]
    fn lat_long_follows_openexr() {
        let uv = lat_long(DVec3::Z);
        assert!((uv - DVec2::new(0.5, 0.5)).length() < 1e-12);
        let uv = lat_long(DVec3::X);
        assert!((uv - DVec2::new(0.25, 0.5)).length() < 1e-12);
        assert!(lat_long(DVec3::Y).y.abs() < 1e-12);
        for (u, v) in [(0.1, 0.3), (0.7, 0.9), (0.45, 0.05)] {
            let p = lat_long(dir(u, v));
            assert!((p - DVec2::new(u, v)).length() < 1e-12, "{p:?}");
        }
    }

    #[test]
    fn seam_quads_unwrap_and_pole_quads_become_caps() {
        // across the seam: u 0.98 .. 1.02
        let q = footprint_of([
            dir(0.98, 0.4),
            dir(0.02, 0.4),
            dir(0.02, 0.45),
            dir(0.98, 0.45),
        ]);
        assert!((q[1][0] - q[0][0] - 0.04).abs() < 1e-9, "{q:?}");
        // around the +Y pole: four directions 90 degrees apart at v = 0.02
        let q = footprint_of([
            dir(0.0, 0.02),
            dir(0.25, 0.02),
            dir(0.5, 0.02),
            dir(0.75, 0.02),
        ]);
        assert_eq!(q[0][1], 0.0);
        assert!((q[1][0] - q[0][0] - 1.0).abs() < 1e-12);
        // the cap has the square's solid angle: a bit less than the
        // circumscribed cap at v = 0.02
        assert!(q[2][1] > 0.0 && q[2][1] < 0.02, "{q:?}");
        // a corner on the pole takes its neighbours' mean longitude
        let q = footprint_of([DVec3::Y, dir(0.2, 0.05), dir(0.25, 0.05), dir(0.3, 0.05)]);
        assert!(
            (q[0][0] - 0.25).abs() < 1e-9 && q[0][1].abs() < 1e-12,
            "{q:?}"
        );
    }

    #[test]
    fn harmonics_give_the_irradiance_of_simple_domes() {
        // constant map: E / π = its value in every direction
        let t = Texels::from_linear_premultiplied(vec![0.5; 64 * 32 * 3], 64, 32, 3).unwrap();
        let tree = fragtex::build_tree(&t, None).unwrap();
        let mut sh = [[0.0; 3]; 9];
        project_sh(&tree, &mut sh);
        let band = [
            1.0,
            2.0 / 3.0,
            2.0 / 3.0,
            2.0 / 3.0,
            0.25,
            0.25,
            0.25,
            0.25,
            0.25,
        ];
        for n in [DVec3::X, DVec3::Y, DVec3::new(0.3, -0.5, 0.8).normalize()] {
            let y = sh_basis(n);
            let e: f64 = (0..9).map(|k| band[k] * sh[k][0] * y[k]).sum();
            assert!((e - 0.5).abs() < 1e-3, "{e}");
        }
        // upper hemisphere 1, lower 0: E/π = (1 + n.y) / 2 exactly for the
        // first two bands; the order-2 series is within 0.03 of it
        let mut data = vec![0.0f32; 64 * 32];
        for y in 0..16 {
            for x in 0..64 {
                data[y * 64 + x] = 1.0;
            }
        }
        let t = Texels::from_linear_premultiplied(data, 64, 32, 1).unwrap();
        let tree = fragtex::build_tree(&t, None).unwrap();
        let mut sh = [[0.0; 3]; 9];
        project_sh(&tree, &mut sh);
        for ny in [-1.0, -0.5, 0.0, 0.5, 1.0f64] {
            let n = DVec3::new((1.0 - ny * ny).sqrt(), ny, 0.0);
            let y = sh_basis(n);
            let e: f64 = (0..9).map(|k| band[k] * sh[k][0] * y[k]).sum();
            assert!((e - 0.5 * (1.0 + ny)).abs() < 0.03, "{ny}: {e}");
        }
    }
}
