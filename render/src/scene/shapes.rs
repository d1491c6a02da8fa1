//! `UsdGeom` shapes the renderer traces as meshes: `Cube` (exactly: six
//! planar faces), `Cone` and `Capsule` (tessellated), each with the natural
//! texture mapping `F1` it gets here, as USD `st` (tile units, `t` up) per
//! triangle corner. Local space is the prim's; `(e1, e2, axis)` is the
//! right-handed frame of [`Axis::frame`].
//!
//! - **Cube** (`size`, centred on the origin, axis-aligned): every face
//!   carries the whole unit texture, seen upright from outside: `s` to the
//!   right, `t` up, with "up" `+Y` on the four side faces, `-Z` on the top
//!   (`+Y`) face and `+Z` on the bottom face (so the top reads upright from
//!   the front `+Z` side tilted over it). One chart per face.
//! - **Cone** (`radius`, `height`, `axis`; apex at `+height/2`, base
//!   capped at `-height/2`): side `s = atan2(e2, e1) / 2π + 1/2` (seam at
//!   `-e1`, as the cylinder), `t = a / height + 1/2` (`a` along the axis; 0
//!   at the base, 1 at the apex); base cap planar `s = 1/2 + e1 / 2r`,
//!   `t = 1/2 + e2 / 2r` as the cylinder's caps.
//! - **Capsule** (`radius`, `height` of the cylinder part, `axis`;
//!   hemispheres on both ends): `s` as the cone's, `t = (a + height/2 + r) /
//!   (height + 2r)`, linear along the axis from the bottom pole (0) to the
//!   top pole (1).
//!
//! Tessellation: [`SEGMENTS`] facets around, [`RINGS`] latitude bands per
//! capsule hemisphere. The side of a cone or capsule is split into two
//! charts (the halves `s < 1/2` and `s >= 1/2`), so that a pixel across the
//! `s` seam is never one quad (it is subdivided), as for the analytic
//! quadrics.

use glam::{DVec2, DVec3};

use super::MeshData;
use crate::mapping::Axis;

/// Facets around the axis of a cone or capsule.
pub const SEGMENTS: u32 = 64;
/// Latitude bands per capsule hemisphere.
pub const RINGS: u32 = 16;

/// An axis-aligned cube of edge `size` about the origin (module docs).
pub fn cube(size: f64) -> MeshData {
    let h = 0.5 * size;
    // (outward normal, right, up) with right x up = normal
    let faces: [[DVec3; 3]; 6] = [
        [DVec3::X, DVec3::NEG_Z, DVec3::Y],
        [DVec3::NEG_X, DVec3::Z, DVec3::Y],
        [DVec3::Z, DVec3::X, DVec3::Y],
        [DVec3::NEG_Z, DVec3::NEG_X, DVec3::Y],
        [DVec3::Y, DVec3::X, DVec3::NEG_Z],
        [DVec3::NEG_Y, DVec3::X, DVec3::Z],
    ];
    let mut m = MeshData::default();
    let corner_st = [
        DVec2::new(0.0, 0.0),
        DVec2::new(1.0, 0.0),
        DVec2::new(1.0, 1.0),
        DVec2::new(0.0, 1.0),
    ];
    let mut st = Vec::new();
    for (k, [n, r, u]) in faces.into_iter().enumerate() {
        let base = m.points.len() as u32;
        for (dr, du) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            m.points.push(h * (n + dr * r + du * u));
        }
        // counter-clockwise seen from outside
        for tri in [[0, 1, 2], [0, 2, 3]] {
            m.triangles.push(tri.map(|i| base + i));
            st.push(tri.map(|i| corner_st[i as usize]));
            m.charts.push(k as u32);
        }
    }
    m.st = Some(st);
    m
}

/// Profile point of a lathe: radius from the axis, coordinate along it,
/// and `t` there.
#[derive(Clone, Copy)]
struct Ring {
    radius: f64,
    along: f64,
    t: f64,
}

/// Surface of revolution of `rings` (bottom to top) about `axis`, side charts
/// 0 and 1 (the `s` halves); rings of radius 0 are poles.
fn lathe(rings: &[Ring], axis: Axis, m: &mut MeshData, st: &mut Vec<[DVec2; 3]>) {
    let n = SEGMENTS;
    let mut index = Vec::with_capacity(rings.len());
    for ring in rings {
        let base = m.points.len() as u32;
        let pole = ring.radius == 0.0;
        let mut row = Vec::with_capacity(n as usize + 1);
        for j in 0..=n {
            // poles: one point per segment, in its middle, so each pole
            // triangle's s spans its own facet
            let s = if pole {
                (f64::from(j) + 0.5) / f64::from(n)
            } else {
                f64::from(j) / f64::from(n)
            };
            // s = atan2(e2, e1) / 2π + 1/2  <=>  angle = 2π (s - 1/2)
            let phi = std::f64::consts::TAU * (s - 0.5);
            let p = DVec3::new(ring.radius * phi.cos(), ring.radius * phi.sin(), ring.along);
            m.points.push(axis.unframe(p));
            row.push((base + j, DVec2::new(s, ring.t)));
        }
        index.push(row);
    }
    for k in 0..rings.len() - 1 {
        let (lo, hi) = (&index[k], &index[k + 1]);
        let (lo_pole, hi_pole) = (rings[k].radius == 0.0, rings[k + 1].radius == 0.0);
        for j in 0..n as usize {
            let chart = u32::from(2 * j >= n as usize);
            // counter-clockwise seen from outside: increasing angle is to the
            // right when the axis points up
            let (a, b, c, d) = (lo[j], lo[j + 1], hi[j + 1], hi[j]);
            if !hi_pole {
                if !lo_pole {
                    m.triangles.push([a.0, b.0, c.0]);
                    st.push([a.1, b.1, c.1]);
                    m.charts.push(chart);
                }
                m.triangles.push([a.0, c.0, d.0]);
                st.push([a.1, c.1, d.1]);
                m.charts.push(chart);
            } else if !lo_pole {
                m.triangles.push([a.0, b.0, d.0]);
                st.push([a.1, b.1, d.1]);
                m.charts.push(chart);
            }
        }
    }
}

/// A cone about `axis` (module docs).
pub fn cone(radius: f64, height: f64, axis: Axis) -> MeshData {
    let mut m = MeshData::default();
    let mut st = Vec::new();
    let h = 0.5 * height;
    lathe(
        &[
            Ring {
                radius,
                along: -h,
                t: 0.0,
            },
            Ring {
                radius: 0.0,
                along: h,
                t: 1.0,
            },
        ],
        axis,
        &mut m,
        &mut st,
    );
    // base cap: a fan about its centre, counter-clockwise seen from below
    let centre = m.points.len() as u32;
    m.points.push(axis.unframe(DVec3::new(0.0, 0.0, -h)));
    let cap_st = |p: DVec3| {
        let q = axis.frame(p);
        DVec2::new(0.5 + q.x / (2.0 * radius), 0.5 + q.y / (2.0 * radius))
    };
    let first = m.points.len() as u32;
    for j in 0..SEGMENTS {
        let phi = std::f64::consts::TAU * (f64::from(j) / f64::from(SEGMENTS) - 0.5);
        m.points
            .push(axis.unframe(DVec3::new(radius * phi.cos(), radius * phi.sin(), -h)));
    }
    for j in 0..SEGMENTS {
        let (a, b) = (first + j, first + (j + 1) % SEGMENTS);
        let tri = [centre, b, a];
        st.push(tri.map(|i| cap_st(m.points[i as usize])));
        m.triangles.push(tri);
        m.charts.push(2);
    }
    m.st = Some(st);
    m
}

/// A capsule about `axis` (module docs).
pub fn capsule(radius: f64, height: f64, axis: Axis) -> MeshData {
    let h = 0.5 * height;
    let total = height + 2.0 * radius;
    let mut rings = Vec::new();
    let t_of = |a: f64| (a + h + radius) / total;
    // bottom pole up to the bottom equator
    for k in 0..=RINGS {
        let theta = std::f64::consts::FRAC_PI_2 * f64::from(k) / f64::from(RINGS);
        let a = -h - radius * theta.cos();
        let r = if k == 0 { 0.0 } else { radius * theta.sin() };
        rings.push(Ring {
            radius: r,
            along: a,
            t: t_of(a),
        });
    }
    // top equator up to the top pole
    for k in 0..=RINGS {
        let theta = std::f64::consts::FRAC_PI_2 * f64::from(k) / f64::from(RINGS);
        let a = h + radius * theta.sin();
        let r = if k == RINGS {
            0.0
        } else {
            radius * theta.cos()
        };
        rings.push(Ring {
            radius: r,
            along: a,
            t: t_of(a),
        });
    }
    let mut m = MeshData::default();
    let mut st = Vec::new();
    lathe(&rings, axis, &mut m, &mut st);
    m.st = Some(st);
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(m: &MeshData) {
        let st = m.st.as_ref().unwrap();
        assert_eq!(st.len(), m.triangles.len());
        assert_eq!(m.charts.len(), m.triangles.len());
        for t in &m.triangles {
            assert!(t.iter().all(|&i| (i as usize) < m.points.len()));
            let [a, b, c] = t.map(|i| m.points[i as usize]);
            assert!((b - a).cross(c - a).length() > 0.0, "degenerate triangle");
        }
    }

    #[test]
    fn cube_faces_point_outwards_and_map_the_unit_square() {
        let m = cube(3.0);
        check(&m);
        assert_eq!(m.triangles.len(), 12);
        let st = m.st.as_ref().unwrap();
        for (t, s) in m.triangles.iter().zip(st) {
            let [a, b, c] = t.map(|i| m.points[i as usize]);
            let n = (b - a).cross(c - a);
            let centre = (a + b + c) / 3.0;
            assert!(
                n.dot(centre) > 0.0,
                "face not counter-clockwise from outside"
            );
            assert!(a.abs().max_element() == 1.5 && s.iter().all(|v| v.min_element() >= 0.0));
        }
    }

    #[test]
    fn cone_and_capsule_surfaces() {
        for axis in [Axis::X, Axis::Y, Axis::Z] {
            let c = cone(1.5, 4.0, axis);
            check(&c);
            for (t, s) in c.triangles.iter().zip(c.st.as_ref().unwrap()) {
                let [a, b, d] = t.map(|i| c.points[i as usize]);
                let n = (b - a).cross(d - a);
                // outward: away from the axis point at the same height
                let centre = (a + b + d) / 3.0;
                let on_axis = axis.unframe(DVec3::new(0.0, 0.0, axis.frame(centre).z));
                let out = if (axis.frame(centre).z + 2.0).abs() < 1e-12 {
                    -axis.unframe(DVec3::Z)
                } else {
                    centre - on_axis
                };
                assert!(n.dot(out) > 0.0, "{axis:?}");
                assert!(
                    s.iter()
                        .all(|v| (0.0..=1.0).contains(&v.x) && (0.0..=1.0).contains(&v.y))
                );
            }
            let p = capsule(0.5, 1.0, axis);
            check(&p);
            for q in &p.points {
                let f = axis.frame(*q);
                // on the surface: distance from the axis segment = radius
                let a = f.z.clamp(-0.5, 0.5);
                let d = (DVec3::new(f.x, f.y, f.z - a)).length();
                assert!((d - 0.5).abs() < 1e-12, "{d}");
            }
        }
    }
}
