//! [`Mode::Strips`](crate::Mode::Strips): the paper's construction,
//! literally. GX/GZ fragments at level `k` ([`crate::lookup::fragment`]),
//! the family of smaller area kept; each fragment split at tile borders into
//! daughter fragments ([`crate::lookup::daughter`]), each integrated over the
//! tree to level `min(k, depth)` (formulas (3)-(4)).

use crate::lookup::daughter::{axis_parts, integrate_rect};
use crate::lookup::filter::{FilterOptions, Filtered, STRIPS_VISITS_PER_FRAGMENT};
use crate::lookup::fragment::{Family, fragments, strip_count, total_area};
use crate::lookup::level::{self, estimated_error};
use crate::lookup::quad::Footprint;
use crate::polygon::Rect;
use crate::texture::tree::Tree;

/// Strips mode; returns `(Σ colour x area, total fragment area)`.
pub(crate) fn integrate(
    fp: &Footprint,
    tree: &Tree,
    k: i32,
    o: &FilterOptions,
    out: &mut Filtered,
) -> ([f64; 4], f64) {
    let cells = [tree.width(), tree.height()];
    let mut k_used = k;
    let fits = |k: i32| {
        strip_count(fp, Family::Gx, k).min(strip_count(fp, Family::Gz, k)) <= f64::from(o.budget)
    };
    while !fits(k_used) && k_used > *level::LEVEL_RANGE.start() {
        k_used -= 1;
    }
    let Some((family, frags)) = fragments(fp, k_used, o.budget) else {
        // cannot happen once `fits` holds; fall back to the tile mean
        let m = tree.mean();
        return (m.map(|v| f64::from(v) * fp.area), fp.area);
    };
    let stop = k_used.min(i32::from(tree.depth()));
    // Each daughter fragment's traversal is bounded by its outline in
    // level-`stop` squares; this caps their total, so even `budget` long
    // strips cannot take unbounded time: past it, daughters use tile means.
    let cap = o.budget.saturating_mul(STRIPS_VISITS_PER_FRAGMENT);
    let mut capped = false;
    let mut sum = [0.0f64; 4];
    let mut visited = 0u32;
    let mut dfs = 0u64;
    let org = fp.origin;
    for f in &frags {
        let (ps, ns) = axis_parts(o.wrap[0], org.tile[0], org.frac[0], f.x0, f.x1, cells[0]);
        let (pt, nt) = axis_parts(o.wrap[1], org.tile[1], org.frac[1], f.y0, f.y1, cells[1]);
        for a in &ps[..ns] {
            for b in &pt[..nt] {
                let r = Rect {
                    x0: a.lo,
                    y0: b.lo,
                    x1: a.hi,
                    y1: b.hi,
                };
                let st = if visited >= cap {
                    capped = true;
                    0
                } else {
                    stop
                };
                // formula (3): the daughter's mean colour C* (a ratio of two
                // quantities in tile coordinates, so their rounding cancels)
                // times its area S measured in the local frame
                let mean: [f64; 4] = if r.area() > 0.0 {
                    let (s, v) = integrate_rect(tree, &r, st);
                    visited = visited.saturating_add(v);
                    s.map(|x| x / r.area())
                } else {
                    tree.point(a.lo, b.lo).map(f64::from)
                };
                let area = a.length * b.length;
                for (acc, x) in sum.iter_mut().zip(mean) {
                    *acc += x * area;
                }
                dfs = dfs.saturating_add(a.tiles.saturating_mul(b.tiles));
            }
        }
    }
    let frag_area = total_area(&frags);
    out.coarsened = k_used < k || capped;
    out.level_used = k_used;
    out.traversal_level = stop;
    out.estimated_error = estimated_error(k_used, fp.area, fp.perimeter);
    out.family = Some(family);
    out.fragments = frags.len() as u32;
    out.daughter_fragments = dfs;
    out.nodes_visited = visited;
    out.area_ratio = frag_area / fp.area;
    (sum, frag_area)
}
