//! [`Mode::Strips`](crate::Mode::Strips): the paper's construction,
//! literally. GX/GZ fragments at level `k` ([`crate::lookup::fragment`]),
//! the family of smaller area kept; each fragment split at tile borders into
//! daughter fragments ([`crate::lookup::daughter`]), each integrated over the
//! tree to level `min(k, depth)` (formulas (3)-(4)).
//!
//! Two limits keep the work bounded, and both coarsen (flagged in
//! [`Filtered::coarsened`]) rather than truncate:
//! - the strip count: [`fragments_within_budget`] lowers `k` until a set
//!   within the budget keeps the over-cover bound;
//! - the tree squares the daughters visit, `budget x`
//!   [`STRIPS_VISITS_PER_FRAGMENT`]: a pass that reaches it is abandoned and
//!   run again with a shallower traversal, the same level for every
//!   daughter, so the result is the texture's means at that level (as the
//!   budget's coarsening gives) and not a mix with tile means.

use crate::lookup::daughter::{axis_parts, integrate_rect};
use crate::lookup::filter::{FilterOptions, Filtered, STRIPS_VISITS_PER_FRAGMENT};
use crate::lookup::fragment::{fragments_within_budget, total_area};
use crate::lookup::level::{LEVEL_RANGE, estimated_error};
use crate::lookup::quad::Footprint;
use crate::polygon::Rect;
use crate::texture::tree::Tree;

/// The fewest strips the mode works with, whatever the budget: at the
/// coarsest level (strips 2^60 tiles wide) every footprint of a smaller
/// extent fits in 2 per family.
pub const MIN_STRIPS: u32 = 2;

/// Strips mode; returns `(Σ colour x area, total fragment area)`.
pub(crate) fn integrate(
    fp: &Footprint,
    tree: &Tree,
    k: i32,
    o: &FilterOptions,
    out: &mut Filtered,
) -> ([f64; 4], f64) {
    // A footprint across a grid line needs 2 strips at every level (the
    // line through 0 is one at every level): with a budget of 1 no level
    // would fit, and the quad near the origin took the tile mean
    // (filter_extreme, `fuzz/regressions/filter_extreme/`).
    let budget = o.budget.max(MIN_STRIPS);
    let Some((k_used, family, frags)) = fragments_within_budget(fp, k, budget) else {
        // no level fits (only footprints beyond 2^60 tiles): the tile mean,
        // the coarsest answer there is
        out.coarsened = true;
        out.level_used = *LEVEL_RANGE.start();
        let m = tree.mean();
        return (m.map(|v| f64::from(v) * fp.area), fp.area);
    };
    let cap = budget.saturating_mul(STRIPS_VISITS_PER_FRAGMENT);
    let full = k_used.min(i32::from(tree.depth()));
    let mut stop = full;
    let pass = loop {
        // at level 0 and above a daughter visits one square: no cap needed
        let limit = if stop <= 0 { u32::MAX } else { cap };
        match daughters(fp, tree, &frags, stop, o, limit) {
            Ok(p) => break p,
            Err(done) => {
                // Visits grow about 2x per level (a strip's outline in
                // level-`stop` squares); `done` is the share of the fragment
                // area the pass reached: drop enough levels for all of it.
                let drop = (1.0 / done.max(f64::MIN_POSITIVE)).log2().ceil().max(1.0);
                stop = (f64::from(stop) - drop).max(0.0) as i32;
            }
        }
    };
    let frag_area = total_area(&frags);
    out.coarsened = k_used < k || stop < full;
    out.level_used = k_used;
    out.traversal_level = stop;
    out.estimated_error = estimated_error(k_used, fp.area, fp.perimeter);
    out.family = Some(family);
    out.fragments = frags.len() as u32;
    out.daughter_fragments = pass.daughters;
    out.nodes_visited = pass.visited;
    out.area_ratio = frag_area / fp.area;
    (pass.sum, frag_area)
}

/// One pass over the daughter fragments.
struct Pass {
    /// `Σ C* S` (formula (3)), local frame.
    sum: [f64; 4],
    visited: u32,
    daughters: u64,
}

/// Integrate every daughter fragment of `frags` to level `stop`, or give up
/// once `limit` squares are visited, returning the share of the fragments'
/// area done by then.
fn daughters(
    fp: &Footprint,
    tree: &Tree,
    frags: &[Rect],
    stop: i32,
    o: &FilterOptions,
    limit: u32,
) -> Result<Pass, f64> {
    let cells = [tree.width(), tree.height()];
    let org = fp.origin;
    let mut p = Pass {
        sum: [0.0; 4],
        visited: 0,
        daughters: 0,
    };
    let mut area_done = 0.0;
    for f in frags {
        if p.visited >= limit {
            return Err(area_done / total_area(frags));
        }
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
                // formula (3): the daughter's mean colour C* (a ratio of two
                // quantities in tile coordinates, so their rounding cancels)
                // times its area S measured in the local frame
                let mean: [f64; 4] = if r.area() > 0.0 {
                    let (s, v) = integrate_rect(tree, &r, stop);
                    p.visited = p.visited.saturating_add(v);
                    s.map(|x| x / r.area())
                } else {
                    tree.point(a.lo, b.lo).map(f64::from)
                };
                let area = a.length * b.length;
                for (acc, x) in p.sum.iter_mut().zip(mean) {
                    *acc += x * area;
                }
                p.daughters = p.daughters.saturating_add(a.tiles.saturating_mul(b.tiles));
            }
        }
        area_done += f.area();
    }
    Ok(p)
}
