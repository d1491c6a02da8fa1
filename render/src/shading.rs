//! Diffuse shading: the factor that multiplies a surface's albedo at a
//! shaded point `x` with shading normal `n` (the geometric normal, or the
//! normal-mapped one), Lambert and two-sided (normals face the viewer).
//! Only the lights the scene has are evaluated; shadow rays only for
//! lights that cast shadows.
//!
//! - **Distant light** of radiance `L` towards `l`: `L max(0, n·l)` times
//!   its visibility, one shadow ray (a hard shadow).
//! - **Area lights** (sphere, rect, disk of radiance `L`): the exact factor
//!   is `(1/π) ∫ L V(ω) max(0, n·ω) dω` over the light's solid angle,
//!   estimated with `light_samples` stratified samples (an `n x m` grid,
//!   `n = floor(sqrt(N))`, jittered per point by a hash of it, so renders
//!   are deterministic), one shadow ray each: soft shadows. A sphere is
//!   sampled uniformly over the cone it subtends (`Ω = 2π (1 - cos α)`,
//!   each sample weighted `L (n·ω) Ω / N π`); a rect or disk over its
//!   area (`L (n·ω)(−e·ω) A / d² N π`, `e` its emitting direction, local
//!   `−Z`, one-sided). A point inside a sphere light gets `L`.
//! - **Dome** ([`crate::environment`]): the unoccluded irradiance from its
//!   spherical harmonics, `E(n)/π`, times the fraction of `dome_samples`
//!   stratified cosine-weighted rays around `n` that escape to infinity
//!   (ambient occlusion weighting: exact for a constant dome, an
//!   approximation for a map whose bright part is occluded differently
//!   from its mean). Without dome shadows (or with `dome_samples = 0`) the
//!   ambient term is unoccluded.
//!
//! Visibility sees cutouts and transparency: a shadow ray through a
//! surface of coverage `a` at its hit carries `1 - a` on (up to
//! [`crate::frame::MAX_LAYERS`] surfaces); scenes without such surfaces
//! use the cheaper any-hit test. Rays that would leave below the geometric
//! surface are not traced (no light).

use glam::DVec3;

use crate::camera::Ray;
use crate::frame::{Counts, Ctx, MAX_LAYERS};
use crate::scene::LightKind;
use crate::trace::{Hit, shadow_origin};
use fragtex::yardstick::reference::SplitMix;

/// The `n x m` strata of `samples` (at least 1 x 1): `n = floor(sqrt)`,
/// `m = floor(samples / n)`.
pub fn strata(samples: u32) -> (u32, u32) {
    let s = samples.max(1);
    let n = s.isqrt().max(1);
    (n, (s / n).max(1))
}

/// The samples of a part `depth` subdivisions deep: `samples / 4^depth`,
/// at least 1.
pub fn share(samples: u32, depth: u32) -> u32 {
    (samples >> (2 * depth).min(31)).max(1)
}

/// A deterministic jitter source for a shaded point.
fn rng_at(p: DVec3, salt: u64) -> SplitMix {
    SplitMix(
        p.x.to_bits().wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ p.y.to_bits().rotate_left(21)
            ^ p.z.to_bits().rotate_left(42)
            ^ salt.wrapping_mul(0xD6E8_FEB8_6659_FD93),
    )
}

/// An orthonormal pair completing the unit vector `a`.
fn basis(a: DVec3) -> (DVec3, DVec3) {
    let t = a.any_orthonormal_vector();
    (t, a.cross(t))
}

/// Shirley and Chiu's concentric map of the unit square onto the unit
/// disk (area-preserving, so strata stay equal in area).
fn concentric(u: f64, v: f64) -> (f64, f64) {
    let (a, b) = (2.0 * u - 1.0, 2.0 * v - 1.0);
    if a == 0.0 && b == 0.0 {
        return (0.0, 0.0);
    }
    let q = std::f64::consts::FRAC_PI_4;
    let (r, phi) = if a.abs() > b.abs() {
        (a, q * (b / a))
    } else {
        (b, 2.0 * q - q * (a / b))
    };
    (r * phi.cos(), r * phi.sin())
}

impl Ctx<'_> {
    /// The shading factor at `h` with shading normal `n` (module docs),
    /// for a part of a pixel at subdivision `depth`: area-light and dome
    /// samples are `N / 4^depth` there (at least 1), the part's share.
    pub(crate) fn shade_at(&self, h: &Hit, n: DVec3, depth: u32, c: &mut Counts) -> [f64; 3] {
        let mut out = [0.0; 3];
        for (li, l) in self.scene.lights.iter().enumerate() {
            let k = match &l.kind {
                LightKind::Distant { to_light } => {
                    let dir = *to_light;
                    let ndl = n.dot(dir);
                    if ndl <= 0.0 || h.normal.dot(dir) <= 0.0 {
                        continue;
                    }
                    let v = if l.shadows {
                        c.shadow += 1;
                        let ray = Ray {
                            origin: shadow_origin(h),
                            dir,
                            tmin: 0.0,
                            tmax: f64::INFINITY,
                        };
                        self.visibility(&ray, c)
                    } else {
                        1.0
                    };
                    if v <= 0.0 {
                        continue;
                    }
                    ndl * v
                }
                kind => self.area_light(h, n, kind, l.shadows, li as u64, depth, c),
            };
            for (o, r) in out.iter_mut().zip(l.radiance) {
                *o += r * k;
            }
        }
        if let Some(env) = &self.env {
            let e = env.irradiance(n);
            let v = if env.shadows && self.opts.dome_samples > 0 {
                self.dome_visibility(h, n, depth, c)
            } else {
                1.0
            };
            for (o, x) in out.iter_mut().zip(e) {
                *o += x * v;
            }
        }
        out
    }

    /// `(1/π) ∫ V max(0, n·ω) dω` over an area light (module docs), per
    /// unit radiance.
    #[allow(clippy::too_many_arguments)]
    fn area_light(
        &self,
        h: &Hit,
        n: DVec3,
        kind: &LightKind,
        shadows: bool,
        salt: u64,
        depth: u32,
        c: &mut Counts,
    ) -> f64 {
        let x = h.point;
        let (sn, sm) = strata(share(self.opts.light_samples, depth));
        let count = f64::from(sn * sm);
        let mut rng = rng_at(x, salt);
        let origin = shadow_origin(h);
        let mut sum = 0.0;
        let mut sample = |w: DVec3, dist: f64, weight: f64, c: &mut Counts| {
            let cs = n.dot(w);
            if cs <= 0.0 || h.normal.dot(w) <= 0.0 || weight <= 0.0 {
                return;
            }
            let v = if shadows {
                c.shadow += 1;
                let ray = Ray {
                    origin,
                    dir: w,
                    tmin: 0.0,
                    tmax: dist * (1.0 - 1e-9),
                };
                self.visibility(&ray, c)
            } else {
                1.0
            };
            sum += cs * weight * v;
        };
        match kind {
            LightKind::Distant { .. } => return 0.0,
            LightKind::Sphere { position, radius } => {
                let v = *position - x;
                let d2 = v.length_squared();
                let d = d2.sqrt();
                if d <= *radius {
                    // inside the light: radiance from every direction
                    return 1.0;
                }
                let axis = v / d;
                let cos_a = (1.0 - radius * radius / d2).max(0.0).sqrt();
                let omega = std::f64::consts::TAU * (1.0 - cos_a);
                let (t1, t2) = basis(axis);
                for i in 0..sn {
                    for j in 0..sm {
                        let u1 = (f64::from(i) + rng.next_f64()) / f64::from(sn);
                        let u2 = (f64::from(j) + rng.next_f64()) / f64::from(sm);
                        let ct = 1.0 - u1 * (1.0 - cos_a);
                        let st = (1.0 - ct * ct).max(0.0).sqrt();
                        let phi = std::f64::consts::TAU * u2;
                        let w = axis * ct + t1 * (st * phi.cos()) + t2 * (st * phi.sin());
                        // distance to the sphere's near surface along w
                        let dist = d * ct - (radius * radius - d2 * st * st).max(0.0).sqrt();
                        sample(w, dist, omega, c);
                    }
                }
            }
            LightKind::Rect {
                to_world,
                width,
                height,
            } => {
                let (ex, ey) = (to_world.x_axis.truncate(), to_world.y_axis.truncate());
                let centre = to_world.w_axis.truncate();
                let Some((e, area)) = emitter(ex, ey, to_world.z_axis.truncate()) else {
                    return 0.0;
                };
                let area = area * width * height;
                for i in 0..sn {
                    for j in 0..sm {
                        let a = (f64::from(i) + rng.next_f64()) / f64::from(sn) - 0.5;
                        let b = (f64::from(j) + rng.next_f64()) / f64::from(sm) - 0.5;
                        let p = centre + ex * (a * width) + ey * (b * height);
                        let (w, dist, weight) = towards(x, p, e, area);
                        sample(w, dist, weight, c);
                    }
                }
            }
            LightKind::Disk { to_world, radius } => {
                let (ex, ey) = (to_world.x_axis.truncate(), to_world.y_axis.truncate());
                let centre = to_world.w_axis.truncate();
                let Some((e, area)) = emitter(ex, ey, to_world.z_axis.truncate()) else {
                    return 0.0;
                };
                let area = area * std::f64::consts::PI * radius * radius;
                for i in 0..sn {
                    for j in 0..sm {
                        let (a, b) = concentric(
                            (f64::from(i) + rng.next_f64()) / f64::from(sn),
                            (f64::from(j) + rng.next_f64()) / f64::from(sm),
                        );
                        let p = centre + ex * (a * radius) + ey * (b * radius);
                        let (w, dist, weight) = towards(x, p, e, area);
                        sample(w, dist, weight, c);
                    }
                }
            }
        }
        sum / (count * std::f64::consts::PI)
    }

    /// Fraction of cosine-weighted directions about `n` that escape to the
    /// dome (module docs).
    fn dome_visibility(&self, h: &Hit, n: DVec3, depth: u32, c: &mut Counts) -> f64 {
        let (sn, sm) = strata(share(self.opts.dome_samples, depth));
        let mut rng = rng_at(h.point, u64::MAX);
        let (t1, t2) = basis(n);
        let origin = shadow_origin(h);
        let mut sum = 0.0;
        for i in 0..sn {
            for j in 0..sm {
                let u1 = (f64::from(i) + rng.next_f64()) / f64::from(sn);
                let u2 = (f64::from(j) + rng.next_f64()) / f64::from(sm);
                let r = u1.sqrt();
                let phi = std::f64::consts::TAU * u2;
                let w =
                    t1 * (r * phi.cos()) + t2 * (r * phi.sin()) + n * (1.0 - u1).max(0.0).sqrt();
                if h.normal.dot(w) <= 0.0 {
                    continue;
                }
                c.ambient += 1;
                let ray = Ray {
                    origin,
                    dir: w,
                    tmin: 0.0,
                    tmax: f64::INFINITY,
                };
                sum += self.visibility(&ray, c);
            }
        }
        sum / f64::from(sn * sm)
    }

    /// The fraction of light that gets through along a shadow ray: 0 or 1
    /// past opaque surfaces; through cutouts and transparent surfaces, the
    /// product of `1 - coverage` of each surface it crosses (module docs).
    pub(crate) fn visibility(&self, ray: &Ray, c: &mut Counts) -> f64 {
        if !self.transparent {
            return if self.tracer.occluded(ray) { 0.0 } else { 1.0 };
        }
        let mut r = *ray;
        let mut through = 1.0;
        for _ in 0..MAX_LAYERS {
            let Some(h) = self.tracer.closest(&r) else {
                return through;
            };
            let a = self.coverage_at(&h, c);
            if a >= 1.0 {
                return 0.0;
            }
            through *= 1.0 - a;
            if through <= 1e-6 {
                return 0.0;
            }
            r.tmin = h.t + h.t.abs() * 1e-9 + 1e-12;
        }
        0.0
    }
}

/// A planar light's emitting direction (its local `-Z`: opposite the side
/// `ez` points to) and the area of its unit square, from its local axes.
fn emitter(ex: DVec3, ey: DVec3, ez: DVec3) -> Option<(DVec3, f64)> {
    let nz = ex.cross(ey);
    let area = nz.length();
    let nz = nz.try_normalize()?;
    let up = if nz.dot(ez) >= 0.0 { nz } else { -nz };
    Some((-up, area))
}

/// Direction from `x` to a light point `p`, its distance and the sample's
/// weight `(−e·ω) A / d²` (0 behind a one-sided emitter).
fn towards(x: DVec3, p: DVec3, e: DVec3, area: f64) -> (DVec3, f64, f64) {
    let v = p - x;
    let d2 = v.length_squared();
    let d = d2.sqrt();
    if d <= 0.0 {
        return (DVec3::Z, 0.0, 0.0);
    }
    let w = v / d;
    let cl = -e.dot(w);
    (w, d, if cl > 0.0 { cl * area / d2 } else { 0.0 })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strata_and_disk_map() {
        assert_eq!(strata(16), (4, 4));
        assert_eq!(strata(8), (2, 4));
        assert_eq!(strata(0), (1, 1));
        for (u, v) in [(0.1, 0.9), (0.5, 0.5), (0.99, 0.01)] {
            let (a, b) = concentric(u, v);
            assert!(a * a + b * b <= 1.0 + 1e-12);
        }
    }
}
