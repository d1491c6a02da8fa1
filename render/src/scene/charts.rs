//! UV charts of a mesh: the regions where `st` is continuous, so that a
//! pixel whose four corners hit one chart has a footprint quad in texture
//! space.
//!
//! Triangles sharing an edge (keyed by the edge's end **positions**, so
//! points duplicated along a UV seam still count as shared) whose two ends
//! carry the same `st` on both sides are joined (union-find). That alone
//! leaves a wrapped surface (a tessellated cylinder or sphere with a seam at
//! `s = 0 = 1`) as one chart: connected the long way round, yet cut by its
//! seam, so a pixel over the seam would get a quad spanning the whole
//! texture. Such a chart contains a **seam edge** (shared in space, not in
//! `st`); it is split at the middle of its range in the coordinate that
//! jumps across the seam, which leaves the seam between two charts. A pixel
//! over the new middle line is subdivided (correct, a little more work).

use std::collections::HashMap;

use glam::{DVec2, DVec3};

/// Chart id of each triangle (`tris` index `points`; `st` per triangle
/// corner). Ids are arbitrary but equal exactly within a chart.
pub fn charts(points: &[DVec3], tris: &[[u32; 3]], st: &[[DVec2; 3]]) -> Vec<u32> {
    let n = tris.len();
    let mut parent: Vec<u32> = (0..n as u32).collect();
    fn find(p: &mut [u32], mut i: u32) -> u32 {
        while p[i as usize] != i {
            p[i as usize] = p[p[i as usize] as usize];
            i = p[i as usize];
        }
        i
    }
    let key = |i: u32| {
        let p = points.get(i as usize).copied().unwrap_or(DVec3::NAN);
        [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]
    };
    type Key = [u64; 3];
    let mut edges: HashMap<(Key, Key), (u32, DVec2, DVec2)> = HashMap::new();
    // (triangle, triangle, |Δs| + |Δt| jump in s, in t) across seam edges
    let mut seams: Vec<(u32, u32, f64, f64)> = Vec::new();
    for (k, t) in tris.iter().enumerate() {
        for e in 0..3 {
            let (a, b) = (key(t[e]), key(t[(e + 1) % 3]));
            let (sa, sb) = (st[k][e], st[k][(e + 1) % 3]);
            let (key, sa, sb) = if a < b {
                ((a, b), sa, sb)
            } else {
                ((b, a), sb, sa)
            };
            match edges.get(&key) {
                Some(&(o, oa, ob)) => {
                    if oa == sa && ob == sb {
                        let (x, y) = (find(&mut parent, o), find(&mut parent, k as u32));
                        parent[x as usize] = y;
                    } else {
                        let ds = (oa.x - sa.x).abs() + (ob.x - sb.x).abs();
                        let dt = (oa.y - sa.y).abs() + (ob.y - sb.y).abs();
                        seams.push((o, k as u32, ds, dt));
                    }
                }
                None => {
                    edges.insert(key, (k as u32, sa, sb));
                }
            }
        }
    }
    let mut id: Vec<u32> = (0..n as u32).map(|i| find(&mut parent, i)).collect();
    // charts cut by their own seam, and the coordinate that jumps there
    let mut wrapped: HashMap<u32, (f64, f64)> = HashMap::new();
    for &(a, b, ds, dt) in &seams {
        if id[a as usize] == id[b as usize] {
            let w = wrapped.entry(id[a as usize]).or_insert((0.0, 0.0));
            w.0 += ds;
            w.1 += dt;
        }
    }
    if wrapped.is_empty() {
        return id;
    }
    let centroid = |k: usize| (st[k][0] + st[k][1] + st[k][2]) / 3.0;
    let mut range: HashMap<u32, (DVec2, DVec2)> = HashMap::new();
    for (k, &c_id) in id.iter().enumerate() {
        if wrapped.contains_key(&c_id) {
            let c = centroid(k);
            let r = range.entry(c_id).or_insert((c, c));
            *r = (r.0.min(c), r.1.max(c));
        }
    }
    for k in 0..n {
        let Some(&(ds, dt)) = wrapped.get(&id[k]) else {
            continue;
        };
        let (lo, hi) = range[&id[k]];
        let axis = usize::from(dt > ds);
        let mid = 0.5 * (lo[axis] + hi[axis]);
        if centroid(k)[axis] >= mid {
            // ids below n are roots; n + root names the upper half
            id[k] = id[k].saturating_add(n as u32);
        }
    }
    id
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A cylinder side of `m` facets, points duplicated at the seam
    /// (`s = 0` and `s = 1`), as modelling tools write it.
    fn cylinder(m: u32, shared_seam: bool) -> (Vec<DVec3>, Vec<[u32; 3]>, Vec<[DVec2; 3]>) {
        let mut pts = Vec::new();
        let cols = if shared_seam { m } else { m + 1 };
        for row in 0..2 {
            for i in 0..cols {
                let a = std::f64::consts::TAU * f64::from(i % m) / f64::from(m);
                pts.push(DVec3::new(a.cos(), f64::from(row), a.sin()));
            }
        }
        let (mut tris, mut st) = (Vec::new(), Vec::new());
        for i in 0..m {
            let j = if shared_seam { (i + 1) % m } else { i + 1 };
            let (a, b, c, d) = (i, j, cols + j, cols + i);
            let s = |k: u32| f64::from(k) / f64::from(m);
            let (s0, s1) = (s(i), s(i + 1));
            tris.push([a, b, c]);
            st.push([
                DVec2::new(s0, 0.0),
                DVec2::new(s1, 0.0),
                DVec2::new(s1, 1.0),
            ]);
            tris.push([a, c, d]);
            st.push([
                DVec2::new(s0, 0.0),
                DVec2::new(s1, 1.0),
                DVec2::new(s0, 1.0),
            ]);
        }
        (pts, tris, st)
    }

    #[test]
    fn a_seamed_cylinder_is_split_so_no_chart_spans_its_seam() {
        for shared in [false, true] {
            let (p, t, st) = cylinder(16, shared);
            let c = charts(&p, &t, &st);
            // first facet (s near 0) and last facet (s near 1) are neighbours
            // in space across the seam: different charts
            assert_ne!(c[0], c[31], "shared points: {shared}");
            // neighbours away from the seam and the middle stay together
            assert_eq!(c[0], c[2]);
            assert_eq!(c[31], c[29]);
            let distinct: std::collections::HashSet<_> = c.iter().collect();
            assert_eq!(distinct.len(), 2, "{c:?}");
        }
    }

    #[test]
    fn an_open_strip_stays_one_chart() {
        let (p, t, st) = cylinder(16, false);
        // drop the seam: move the last column away so nothing is shared there
        let mut p = p;
        let n = p.len();
        p[n / 2 - 1].x += 5.0;
        p[n - 1].x += 5.0;
        let c = charts(&p, &t, &st);
        assert!(c.iter().all(|&x| x == c[0]), "{c:?}");
    }
}
