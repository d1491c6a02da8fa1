//! Ray intersection: an `obvhs` BVH over all mesh triangles (world space)
//! plus analytic spheres, cylinders and planes (intersected in their local
//! space, double precision).
//!
//! Instancing: each [`crate::scene::Prototype`] gets its own BVH (its
//! triangles in prototype space) and list of analytic prims; a top-level
//! BVH (obvhs over the instances' world boxes) finds the instances a ray
//! may hit, and the ray, transformed into each one's prototype space
//! (direction not renormalised, so `t` is the world ray's), is traced
//! there. No instance's triangles are copied.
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

/// [`Hit::instance`] of a hit on a prim placed directly in the world.
pub const NO_INSTANCE: u32 = u32::MAX;

/// A ray hit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Ray parameter.
    pub t: f64,
    /// Index into [`Scene::prims`].
    pub prim: u32,
    /// Index into [`Scene::instances`] of the instance hit, or
    /// [`NO_INSTANCE`].
    pub instance: u32,
    /// The mesh triangle hit (0 for analytic shapes).
    pub element: u32,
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

/// The geometry of one prototype (or of the world): a BVH over its
/// triangles and its analytic prims.
struct Level {
    bvh: Option<Bvh2>,
    tris: Vec<WorldTri>,
    analytic: Vec<u32>,
}

/// An instance ready to trace.
struct Placed {
    prototype: u32,
    /// World to prototype space.
    to_local: DMat4,
    /// Prototype-space normals to world.
    normal: DMat3,
    /// Prototype space to world.
    to_world: DMat4,
}

/// The ray tracer over a scene.
pub struct Tracer<'s> {
    scene: &'s Scene,
    bvh: Option<Bvh2>,
    tris: Vec<WorldTri>,
    locals: Vec<Local>,
    analytic: Vec<u32>,
    /// Per prototype (empty without instancing).
    prototypes: Vec<Level>,
    /// The instances that place a non-empty prototype.
    placed: Vec<Placed>,
    /// Index into `scene.instances` of each `placed` entry.
    placed_index: Vec<u32>,
    /// Index into `placed` of each scene instance (`u32::MAX`: not placed).
    placed_of: Vec<u32>,
    /// Top-level BVH over `placed` (world boxes).
    top: Option<Bvh2>,
}

/// A closest-hit candidate: `t`, the prim, and for a mesh its triangle and
/// barycentrics (for an analytic prim its chart).
type Candidate = (f64, u32, Option<(u32, DVec2)>);

/// Triangles (in their level's space) of a prim with transform `m`.
fn tris_of(prim: u32, mesh: &crate::scene::MeshData, m: DMat4, out: &mut Vec<WorldTri>) {
    let wp: Vec<DVec3> = mesh.points.iter().map(|q| m.transform_point3(*q)).collect();
    for (k, t) in mesh.triangles.iter().enumerate() {
        out.push(WorldTri {
            v: t.map(|j| wp[j as usize]),
            prim,
            tri: k as u32,
        });
    }
}

/// The obvhs BVH over triangles (f32 boxes padded to contain the f64
/// triangles).
fn tri_bvh(tris: &[WorldTri]) -> Option<Bvh2> {
    if tris.is_empty() {
        return None;
    }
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
}

impl<'s> Tracer<'s> {
    /// Build the acceleration structures. Errors name the prim whose
    /// transform is singular or not finite.
    pub fn new(scene: &'s Scene) -> Result<Tracer<'s>, String> {
        let mut tris = Vec::new();
        let mut locals = Vec::new();
        let mut analytic = Vec::new();
        let members = scene.prototype_members();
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
            if members[i as usize] {
                continue;
            }
            match &p.shape {
                Shape::Mesh(mesh) => tris_of(i, mesh, m, &mut tris),
                _ => analytic.push(i),
            }
        }
        let bvh = tri_bvh(&tris);
        let mut t = Tracer {
            scene,
            bvh,
            tris,
            locals,
            analytic,
            prototypes: Vec::new(),
            placed: Vec::new(),
            placed_index: Vec::new(),
            placed_of: Vec::new(),
            top: None,
        };
        if !scene.instances.is_empty() {
            t.build_instances()?;
        }
        Ok(t)
    }

    /// One level per prototype, the placed instances and the top-level BVH.
    fn build_instances(&mut self) -> Result<(), String> {
        let scene = self.scene;
        let mut bounds = Vec::new();
        for proto in &scene.prototypes {
            let mut level = Level {
                bvh: None,
                tris: Vec::new(),
                analytic: Vec::new(),
            };
            let mut lo = DVec3::splat(f64::INFINITY);
            let mut hi = DVec3::splat(f64::NEG_INFINITY);
            for &i in &proto.prims {
                let Some(p) = scene.prims.get(i as usize) else {
                    return Err(format!("{}: prototype prim {i} does not exist", proto.path));
                };
                match &p.shape {
                    Shape::Mesh(mesh) => tris_of(i, mesh, p.to_world, &mut level.tris),
                    _ => level.analytic.push(i),
                }
                match crate::scene::framing::local_bounds(&p.shape) {
                    Some(b) => {
                        let (l, h) = crate::scene::framing::transform_box(p.to_world, b);
                        lo = lo.min(l);
                        hi = hi.max(h);
                    }
                    // an infinite plane: unbounded
                    None if !matches!(p.shape, Shape::Mesh(_)) => {
                        lo = DVec3::splat(-1e300);
                        hi = DVec3::splat(1e300);
                    }
                    None => {}
                }
            }
            level.bvh = tri_bvh(&level.tris);
            self.prototypes.push(level);
            bounds.push((lo, hi));
        }
        let mut boxes = Vec::new();
        for (k, inst) in scene.instances.iter().enumerate() {
            let Some(&(lo, hi)) = bounds.get(inst.prototype as usize) else {
                return Err(format!(
                    "{}: prototype {} does not exist",
                    inst.path, inst.prototype
                ));
            };
            if lo.x > hi.x {
                continue;
            }
            let m = inst.to_world;
            if !m.is_finite() || m.determinant().abs() < 1e-300 {
                return Err(format!(
                    "{}: instance transform is singular or not finite",
                    inst.path
                ));
            }
            let (l, h) = crate::scene::framing::transform_box(m, (lo, hi));
            let pad = (h - l).abs() * 1e-6 + (l.abs().max(h.abs())) * 1e-6;
            let (l, h) = (l - pad, h + pad);
            let f = |p: DVec3| Vec3A::new(p.x as f32, p.y as f32, p.z as f32);
            boxes.push(obvhs::aabb::Aabb::new(f(l), f(h)));
            self.placed.push(Placed {
                prototype: inst.prototype,
                to_local: m.inverse(),
                normal: DMat3::from_mat4(m).inverse().transpose(),
                to_world: m,
            });
            self.placed_index.push(k as u32);
        }
        self.placed_of = vec![u32::MAX; scene.instances.len()];
        for (i, &k) in self.placed_index.iter().enumerate() {
            self.placed_of[k as usize] = i as u32;
        }
        if !boxes.is_empty() {
            self.top = Some(obvhs::bvh2::builder::build_bvh2(
                &boxes,
                obvhs::BvhBuildParams::medium_build(),
                &mut std::time::Duration::default(),
            ));
        }
        Ok(())
    }

    /// Triangles in the world BVH plus one copy of each prototype's.
    pub fn triangle_count(&self) -> usize {
        self.tris.len() + self.prototypes.iter().map(|l| l.tris.len()).sum::<usize>()
    }

    /// Instances traced (those whose prototype has geometry).
    pub fn instance_count(&self) -> usize {
        self.placed.len()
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
        if let Some(top) = &self.top {
            let mut found: Option<(Candidate, usize)> = None;
            let mut hit = obvhs::ray::RayHit::none();
            top.ray_traverse(f32_ray(&Ray { tmax, ..*ray }), &mut hit, |_r, id| {
                let k = top.primitive_indices[id] as usize;
                let p = &self.placed[k];
                let local = local_ray(ray, &p.to_local);
                match self.closest_in(&self.prototypes[p.prototype as usize], &local, tmax) {
                    Some((t, prim, extra)) => {
                        tmax = t;
                        found = Some(((t, prim, extra), k));
                        t as f32
                    }
                    None => f32::INFINITY,
                }
            });
            if let Some(((t, prim, extra), k)) = found {
                let p = &self.placed[k];
                let local = local_ray(ray, &p.to_local);
                let h = self.make_hit(&local, t, prim, extra)?;
                let point = ray.origin + t * ray.dir;
                let mut n = (p.normal * h.normal).try_normalize().unwrap_or(DVec3::Y);
                if n.dot(ray.dir) > 0.0 {
                    n = -n;
                }
                return point.is_finite().then_some(Hit {
                    point,
                    normal: n,
                    instance: self.placed_index[k],
                    ..h
                });
            }
        }
        let (t, prim, extra) = best?;
        self.make_hit(ray, t, prim, extra)
    }

    /// Closest hit among one prototype's geometry, the ray in its space.
    fn closest_in(&self, level: &Level, ray: &Ray, tmax: f64) -> Option<Candidate> {
        let mut tmax = tmax;
        let mut best = None;
        if let Some(bvh) = &level.bvh {
            let mut hit = obvhs::ray::RayHit::none();
            let fr = f32_ray(&Ray { tmax, ..*ray });
            bvh.ray_traverse(fr, &mut hit, |_r, id| {
                let ti = bvh.primitive_indices[id] as usize;
                match tri_intersect(&level.tris[ti].v, ray, tmax) {
                    Some((t, bc)) => {
                        tmax = t;
                        best = Some((t, level.tris[ti].prim, Some((level.tris[ti].tri, bc))));
                        t as f32
                    }
                    None => f32::INFINITY,
                }
            });
        }
        for &pi in &level.analytic {
            if let Some(t) = self.analytic_t(pi, ray, tmax) {
                tmax = t.0;
                best = Some((t.0, pi, Some((t.1, DVec2::ZERO))));
            }
        }
        best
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
        if self
            .analytic
            .iter()
            .any(|&pi| self.analytic_t(pi, ray, ray.tmax).is_some())
        {
            return true;
        }
        let Some(top) = &self.top else {
            return false;
        };
        let mut blocked = false;
        top.ray_traverse_miss(f32_ray(ray), |_r, id| {
            let p = &self.placed[top.primitive_indices[id] as usize];
            let local = local_ray(ray, &p.to_local);
            let level = &self.prototypes[p.prototype as usize];
            let mut hit = false;
            if let Some(bvh) = &level.bvh {
                bvh.ray_traverse_miss(f32_ray(&local), |_r, id| {
                    let ti = bvh.primitive_indices[id] as usize;
                    if tri_intersect(&level.tris[ti].v, &local, local.tmax).is_some() {
                        hit = true;
                        0.0
                    } else {
                        f32::INFINITY
                    }
                });
            }
            hit = hit
                || level
                    .analytic
                    .iter()
                    .any(|&pi| self.analytic_t(pi, &local, local.tmax).is_some());
            if hit {
                blocked = true;
                0.0
            } else {
                f32::INFINITY
            }
        });
        blocked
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
            instance: NO_INSTANCE,
            element: extra.map_or(0, |e| e.0),
            point,
            normal: n,
            chart,
        })
    }

    /// The surface derivatives `(∂P/∂s, ∂P/∂t)` at a hit, world space, for
    /// its prim's `F1` (USD `st`, before `F2`): the tangent frame of normal
    /// maps. `None` where `st` does not vary (a mesh without `st`, a
    /// degenerate triangle in `st`).
    pub fn derivatives(&self, h: &Hit) -> Option<(DVec3, DVec3)> {
        let p = &self.scene.prims[h.prim as usize];
        let l = &self.locals[h.prim as usize];
        let inst = self
            .placed_of
            .get(h.instance as usize)
            .and_then(|&k| self.placed.get(k as usize));
        let proto_point = match inst {
            Some(i) => i.to_local.transform_point3(h.point),
            None => h.point,
        };
        let lp = l.to_local.transform_point3(proto_point);
        let (ds, dt) = match (&p.mapping, &p.shape) {
            (Mapping::Planar { s, t }, shape) => {
                let n = match shape {
                    Shape::Mesh(mesh) => {
                        let v = mesh
                            .triangles
                            .get(h.element as usize)?
                            .map(|j| mesh.points[j as usize]);
                        (v[1] - v[0]).cross(v[2] - v[0])
                    }
                    _ => {
                        DMat3::from_mat4(p.to_world).transpose()
                            * DMat3::from_mat4(inst.map_or(DMat4::IDENTITY, |i| i.to_world))
                                .transpose()
                            * h.normal
                    }
                };
                let n = n.try_normalize()?;
                let gs = DVec3::new(s[0], s[1], s[2]);
                let gt = DVec3::new(t[0], t[1], t[2]);
                dual(gs - n * n.dot(gs), gt - n * n.dot(gt))?
            }
            (_, Shape::Mesh(mesh)) => {
                let st = mesh.st.as_ref()?.get(h.element as usize)?;
                let v = mesh
                    .triangles
                    .get(h.element as usize)?
                    .map(|j| mesh.points[j as usize]);
                let (e1, e2) = (v[1] - v[0], v[2] - v[0]);
                let (d1, d2) = (st[1] - st[0], st[2] - st[0]);
                let det = d1.x * d2.y - d2.x * d1.y;
                if det.abs() < 1e-300 || !det.is_finite() {
                    return None;
                }
                ((e1 * d2.y - e2 * d1.y) / det, (e2 * d1.x - e1 * d2.x) / det)
            }
            (_, Shape::Sphere { .. }) => {
                let r = lp.length();
                let rho = lp.x.hypot(lp.y);
                if r <= 0.0 || rho <= 0.0 {
                    return None;
                }
                let (cos_t, sin_t) = (-lp.z / r, rho / r);
                let (cos_p, sin_p) = (lp.x / rho, lp.y / rho);
                (
                    std::f64::consts::TAU * DVec3::new(-lp.y, lp.x, 0.0),
                    std::f64::consts::PI * r * DVec3::new(cos_t * cos_p, cos_t * sin_p, sin_t),
                )
            }
            (
                _,
                Shape::Cylinder {
                    radius,
                    height,
                    axis,
                },
            ) => {
                let q = axis.frame(lp);
                if h.chart.chart == mapping::CYL_SIDE {
                    (
                        axis.unframe(std::f64::consts::TAU * DVec3::new(-q.y, q.x, 0.0)),
                        axis.unframe(DVec3::new(0.0, 0.0, *height)),
                    )
                } else {
                    (
                        axis.unframe(DVec3::new(2.0 * radius, 0.0, 0.0)),
                        axis.unframe(DVec3::new(0.0, 2.0 * radius, 0.0)),
                    )
                }
            }
            (
                _,
                Shape::Plane {
                    width,
                    length,
                    axis,
                    ..
                },
            ) => (
                axis.unframe(DVec3::new(*width, 0.0, 0.0)),
                axis.unframe(DVec3::new(0.0, *length, 0.0)),
            ),
        };
        let m = match inst {
            Some(i) => i.to_world * p.to_world,
            None => p.to_world,
        };
        let (ds, dt) = (m.transform_vector3(ds), m.transform_vector3(dt));
        (ds.is_finite() && dt.is_finite()).then_some((ds, dt))
    }
}

/// The tangent vectors dual to two surface gradients: `a·∇s = 1`,
/// `a·∇t = 0`, `b·∇s = 0`, `b·∇t = 1`, in their span.
fn dual(gs: DVec3, gt: DVec3) -> Option<(DVec3, DVec3)> {
    let (a, b, d) = (gs.dot(gs), gs.dot(gt), gt.dot(gt));
    let det = a * d - b * b;
    if det.abs() < 1e-300 || !det.is_finite() {
        return None;
    }
    Some(((gs * d - gt * b) / det, (gt * a - gs * b) / det))
}

/// A world ray in an instance's prototype space (`t` unchanged).
fn local_ray(ray: &Ray, to_local: &DMat4) -> Ray {
    Ray {
        origin: to_local.transform_point3(ray.origin),
        dir: to_local.transform_vector3(ray.dir),
        ..*ray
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
