//! Ray intersection: an `obvhs` BVH over all mesh triangles (world space)
//! plus analytic spheres, cylinders and planes (intersected in their local
//! space, double precision).
//!
//! Robustness: triangle hits are computed in `f64` with the watertight test
//! of Woop, Benthin and Wald (2013), so rays through a shared edge hit one of
//! its triangles; the BVH (in `f32`) only culls, its boxes padded by a
//! relative epsilon. Quadrics and the plane solve in local space with ray
//! directions **not** renormalised, so `t` is the same parameter as the world
//! ray's. Shadow rays start on the surface offset along the facing normal.

use glam::{DMat3, DMat4, DVec2, DVec3, Vec3A};
use obvhs::bvh2::Bvh2;
use obvhs::triangle::Triangle;

use crate::camera::Ray;
use crate::mapping::{self, Chart, Mapping};
use crate::scene::{Scene, Shape};

/// A ray hit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Ray parameter.
    pub t: f64,
    /// Index into [`Scene::prims`].
    pub prim: u32,
    /// World-space point.
    pub point: DVec3,
    /// Unit geometric normal, world, facing the ray origin.
    pub normal: DVec3,
    /// `F1` of the hit (USD `st`) and its chart.
    pub chart: Chart,
}

#[derive(Clone, Debug)]
struct WorldTri {
    v: [DVec3; 3],
    prim: u32,
    tri: u32,
}

#[derive(Clone, Debug)]
struct Local {
    to_local: DMat4,
    /// Normal matrix local → world.
    normal: DMat3,
}

/// The ray tracer over a scene.
pub struct Tracer<'s> {
    scene: &'s Scene,
    bvh: Option<Bvh2>,
    tris: Vec<WorldTri>,
    locals: Vec<Local>,
    analytic: Vec<u32>,
}

impl<'s> Tracer<'s> {
    /// Build the acceleration structures. Errors name the prim whose
    /// transform is singular or not finite.
    pub fn new(scene: &'s Scene) -> Result<Tracer<'s>, String> {
        let mut tris = Vec::new();
        let mut locals = Vec::new();
        let mut analytic = Vec::new();
        for (i, p) in scene.prims.iter().enumerate() {
            let i = i as u32;
            let m = p.to_world;
            if !m.is_finite() || m.determinant().abs() < 1e-300 {
                return Err(format!("{}: transform is singular or not finite", p.path));
            }
            let inv = m.inverse();
            let m3 = DMat3::from_mat4(m);
            locals.push(Local {
                to_local: inv,
                normal: m3.inverse().transpose(),
            });
            match &p.shape {
                Shape::Mesh(mesh) => {
                    let wp: Vec<DVec3> =
                        mesh.points.iter().map(|q| m.transform_point3(*q)).collect();
                    for (k, t) in mesh.triangles.iter().enumerate() {
                        tris.push(WorldTri {
                            v: t.map(|j| wp[j as usize]),
                            prim: i,
                            tri: k as u32,
                        });
                    }
                }
                _ => analytic.push(i),
            }
        }
        let bvh = if tris.is_empty() {
            None
        } else {
            let ft: Vec<Triangle> = tris
                .iter()
                .map(|t| {
                    // pad so the f32 boxes contain the f64 triangle
                    let c = (t.v[0] + t.v[1] + t.v[2]) / 3.0;
                    let f = |p: DVec3| {
                        let q = p + (p - c) * 1e-6;
                        Vec3A::new(q.x as f32, q.y as f32, q.z as f32)
                    };
                    Triangle {
                        v0: f(t.v[0]),
                        v1: f(t.v[1]),
                        v2: f(t.v[2]),
                    }
                })
                .collect();
            Some(obvhs::bvh2::builder::build_bvh2_from_tris(
                &ft,
                obvhs::BvhBuildParams::medium_build(),
                &mut std::time::Duration::default(),
            ))
        };
        Ok(Tracer {
            scene,
            bvh,
            tris,
            locals,
            analytic,
        })
    }

    pub fn triangle_count(&self) -> usize {
        self.tris.len()
    }

    /// Closest hit in `[ray.tmin, ray.tmax]`.
    pub fn closest(&self, ray: &Ray) -> Option<Hit> {
        // (t, prim, (triangle or chart, barycentrics))
        type Best = Option<(f64, u32, Option<(u32, DVec2)>)>;
        let mut best: Best = None;
        let mut tmax = ray.tmax;
        if let Some(bvh) = &self.bvh {
            let fr = f32_ray(ray);
            let mut hit = obvhs::ray::RayHit::none();
            let mut found: Option<(f64, usize, DVec2)> = None;
            bvh.ray_traverse(fr, &mut hit, |_r, id| {
                let ti = bvh.primitive_indices[id] as usize;
                match tri_intersect(&self.tris[ti].v, ray, tmax) {
                    Some((t, bc)) => {
                        tmax = t;
                        found = Some((t, ti, bc));
                        t as f32
                    }
                    None => f32::INFINITY,
                }
            });
            if let Some((t, ti, bc)) = found {
                let wt = &self.tris[ti];
                best = Some((t, wt.prim, Some((wt.tri, bc))));
                tmax = t;
            }
        }
        for &pi in &self.analytic {
            if let Some(t) = self.analytic_t(pi, ray, tmax) {
                tmax = t.0;
                best = Some((t.0, pi, Some((t.1, DVec2::ZERO))));
            }
        }
        let (t, prim, extra) = best?;
        self.make_hit(ray, t, prim, extra)
    }

    /// Whether anything blocks the segment `origin + t dir`, `t` in
    /// `(tmin, tmax)`.
    pub fn occluded(&self, ray: &Ray) -> bool {
        if let Some(bvh) = &self.bvh {
            let fr = f32_ray(ray);
            let mut blocked = false;
            bvh.ray_traverse_miss(fr, |_r, id| {
                let ti = bvh.primitive_indices[id] as usize;
                if tri_intersect(&self.tris[ti].v, ray, ray.tmax).is_some() {
                    blocked = true;
                    0.0
                } else {
                    f32::INFINITY
                }
            });
            if blocked {
                return true;
            }
        }
        self.analytic
            .iter()
            .any(|&pi| self.analytic_t(pi, ray, ray.tmax).is_some())
    }

    /// Analytic hit `(t, chart)` of prim `pi` in `[ray.tmin, tmax)`.
    fn analytic_t(&self, pi: u32, ray: &Ray, tmax: f64) -> Option<(f64, u32)> {
        let l = &self.locals[pi as usize];
        let o = l.to_local.transform_point3(ray.origin);
        let d = l.to_local.transform_vector3(ray.dir);
        let ok = |t: f64| t >= ray.tmin && t < tmax && t.is_finite();
        match &self.scene.prims[pi as usize].shape {
            Shape::Sphere { radius } => {
                let (t0, t1) = quadratic(d.dot(d), o.dot(d), o.dot(o) - radius * radius)?;
                [t0, t1].into_iter().find(|&t| ok(t)).map(|t| (t, 0))
            }
            Shape::Cylinder {
                radius,
                height,
                axis,
            } => {
                let (o, d) = (axis.frame(o), axis.frame(d));
                let h2 = height * 0.5;
                let mut best: Option<(f64, u32)> = None;
                let mut take = |t: f64, c: u32| {
                    if ok(t) && best.is_none_or(|b| t < b.0) {
                        best = Some((t, c));
                    }
                };
                let a = d.x * d.x + d.y * d.y;
                if a > 0.0
                    && let Some((t0, t1)) = quadratic(
                        a,
                        o.x * d.x + o.y * d.y,
                        o.x * o.x + o.y * o.y - radius * radius,
                    )
                {
                    for t in [t0, t1] {
                        if (o.z + t * d.z).abs() <= h2 {
                            take(t, mapping::CYL_SIDE);
                        }
                    }
                }
                if d.z != 0.0 {
                    for (z, c) in [(h2, mapping::CYL_TOP), (-h2, mapping::CYL_BOTTOM)] {
                        let t = (z - o.z) / d.z;
                        let (x, y) = (o.x + t * d.x, o.y + t * d.y);
                        if x * x + y * y <= radius * radius {
                            take(t, c);
                        }
                    }
                }
                best
            }
            Shape::Plane {
                width,
                length,
                axis,
                infinite,
            } => {
                let (o, d) = (axis.frame(o), axis.frame(d));
                if d.z == 0.0 {
                    return None;
                }
                let t = -o.z / d.z;
                if !ok(t) {
                    return None;
                }
                if !infinite {
                    let (x, y) = (o.x + t * d.x, o.y + t * d.y);
                    if x.abs() > width * 0.5 || y.abs() > length * 0.5 {
                        return None;
                    }
                }
                Some((t, 0))
            }
            Shape::Mesh(_) => None,
        }
    }

    fn make_hit(&self, ray: &Ray, t: f64, prim: u32, extra: Option<(u32, DVec2)>) -> Option<Hit> {
        let p = &self.scene.prims[prim as usize];
        let l = &self.locals[prim as usize];
        let point = ray.origin + t * ray.dir;
        let lp = l.to_local.transform_point3(point);
        let (ln, mut chart) = match &p.shape {
            Shape::Mesh(mesh) => {
                let (tri, bc) = extra?;
                let ids = mesh.triangles[tri as usize];
                let v = ids.map(|j| mesh.points[j as usize]);
                let n = (v[1] - v[0]).cross(v[2] - v[0]);
                let w = [1.0 - bc.x - bc.y, bc.x, bc.y];
                let st = match &mesh.st {
                    Some(st) => {
                        let s = &st[tri as usize];
                        s[0] * w[0] + s[1] * w[1] + s[2] * w[2]
                    }
                    None => DVec2::ZERO,
                };
                let chart = Chart {
                    st,
                    chart: mesh.charts.get(tri as usize).copied().unwrap_or(0),
                    periodic: false,
                };
                (n, chart)
            }
            Shape::Sphere { .. } => (lp, mapping::spherical(lp)),
            Shape::Cylinder {
                radius,
                height,
                axis,
            } => {
                let c = extra.map_or(0, |e| e.0);
                let q = axis.frame(lp);
                let n = match c {
                    mapping::CYL_SIDE => DVec3::new(q.x, q.y, 0.0),
                    mapping::CYL_TOP => DVec3::Z,
                    _ => -DVec3::Z,
                };
                (
                    axis.unframe(n),
                    mapping::cylindrical(lp, *radius, *height, *axis, c),
                )
            }
            Shape::Plane {
                width,
                length,
                axis,
                ..
            } => (
                axis.unframe(DVec3::Z),
                mapping::plane(lp, *width, *length, *axis),
            ),
        };
        if let Mapping::Planar { s, t } = &p.mapping {
            chart = Chart {
                st: Mapping::planar(*s, *t, lp),
                chart: 0,
                periodic: false,
            };
        }
        let mut n = (l.normal * ln).try_normalize().unwrap_or(DVec3::Y);
        if n.dot(ray.dir) > 0.0 {
            n = -n;
        }
        (point.is_finite() && chart.st.is_finite()).then_some(Hit {
            t,
            prim,
            point,
            normal: n,
            chart,
        })
    }
}

/// Offset for shadow-ray origins: relative to the point's magnitude.
pub fn shadow_origin(hit: &Hit) -> DVec3 {
    let scale = 1.0 + hit.point.abs().max_element();
    hit.point + hit.normal * (1e-9 * scale)
}

fn f32_ray(ray: &Ray) -> obvhs::ray::Ray {
    let o = ray.origin;
    let d = ray.dir;
    let tmax = if ray.tmax.is_finite() {
        (ray.tmax * (1.0 + 1e-6)) as f32
    } else {
        f32::INFINITY
    };
    obvhs::ray::Ray::new(
        Vec3A::new(o.x as f32, o.y as f32, o.z as f32),
        Vec3A::new(d.x as f32, d.y as f32, d.z as f32),
        0.0,
        tmax,
    )
}

/// Real roots of `a t² + 2 b t + c = 0`, ascending.
fn quadratic(a: f64, b: f64, c: f64) -> Option<(f64, f64)> {
    if a == 0.0 {
        return None;
    }
    let disc = b * b - a * c;
    if disc < 0.0 || !disc.is_finite() {
        return None;
    }
    // numerically stable form
    let q = -(b + b.signum() * disc.sqrt());
    if q == 0.0 {
        return Some((0.0, 0.0));
    }
    let (t0, t1) = (q / a, c / q);
    Some(if t0 < t1 { (t0, t1) } else { (t1, t0) })
}

/// Watertight ray/triangle test (Woop et al. 2013) in f64. Returns `t` and
/// barycentrics `(b1, b2)` of `v1`, `v2`.
fn tri_intersect(v: &[DVec3; 3], ray: &Ray, tmax: f64) -> Option<(f64, DVec2)> {
    let d = ray.dir;
    let kz = d.abs().max_position();
    let mut kx = (kz + 1) % 3;
    let mut ky = (kx + 1) % 3;
    if d[kz] < 0.0 {
        std::mem::swap(&mut kx, &mut ky);
    }
    let sx = d[kx] / d[kz];
    let sy = d[ky] / d[kz];
    let sz = 1.0 / d[kz];
    let rel = |p: DVec3| p - ray.origin;
    let (a, b, c) = (rel(v[0]), rel(v[1]), rel(v[2]));
    let (ax, ay) = (a[kx] - sx * a[kz], a[ky] - sy * a[kz]);
    let (bx, by) = (b[kx] - sx * b[kz], b[ky] - sy * b[kz]);
    let (cx, cy) = (c[kx] - sx * c[kz], c[ky] - sy * c[kz]);
    let u = cx * by - cy * bx;
    let vv = ax * cy - ay * cx;
    let w = bx * ay - by * ax;
    if (u < 0.0 || vv < 0.0 || w < 0.0) && (u > 0.0 || vv > 0.0 || w > 0.0) {
        return None;
    }
    let det = u + vv + w;
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let (az, bz, cz) = (sz * a[kz], sz * b[kz], sz * c[kz]);
    let t = (u * az + vv * bz + w * cz) / det;
    if !(t >= ray.tmin && t < tmax) {
        return None;
    }
    Some((t, DVec2::new(vv / det, w / det)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn watertight_shared_edge() {
        let v1 = [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(0.0, 1.0, 0.0),
        ];
        let v2 = [
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(1.0, 1.0, 0.0),
            DVec3::new(0.0, 1.0, 0.0),
        ];
        for i in 0..1000 {
            let s = f64::from(i) / 1000.0;
            // rays through points of the shared edge (s, 1 - s)
            let ray = Ray {
                origin: DVec3::new(s + 0.013, 1.0 - s - 0.007, 1.0),
                dir: DVec3::new(-0.013, 0.007, -1.0),
                tmin: 0.0,
                tmax: f64::INFINITY,
            };
            assert!(
                tri_intersect(&v1, &ray, f64::INFINITY).is_some()
                    || tri_intersect(&v2, &ray, f64::INFINITY).is_some()
            );
        }
    }
}
