//! Fragments by the paper's strip construction (the reference mode).
//!
//! At level `k`, the lines `s = i 2^-k` (one family) or `t = i 2^-k` (the
//! other) cut the plane into strips. For one family, the footprint's
//! vertices and the points where its sides cross the family's lines are
//! grouped by strip; the smallest axis-aligned rectangle around each group is
//! a fragment. That gives the set **GX** (strips across `s`, bounded by lines
//! of constant `s`) and **GZ** (strips across `t`); the set of smaller total
//! area is kept (algorithm steps 3-8).
//!
//! Why this covers the footprint without overlap: inside a strip, the
//! extremes of the footprint's part lie at its vertices in the strip or where
//! its sides meet the strip's lines, so the group's rectangle contains that
//! part (rule 1); rectangles of different strips share at most a line
//! (rule 2).
//!
//! Bound: in a strip of width `l`, the rectangle exceeds the part by at most
//! `l` times the distance the outline travels across the strip's direction
//! inside it, so the excess of family GX is at most `l Σ|Δt|` and of GZ
//! `l Σ|Δs|`, summed over the outline's sides. For a convex quad of bounding
//! box `w x h` these sums are `2h` and `2w`, and `min(2w, 2h) <= w + h <= P/2`,
//! so the kept set has `excess / S <= l P / (2 S)`: estimate (8) itself is a
//! bound. For non-convex or bow-tie quads `min(Σ|Δs|, Σ|Δt|) <= P / sqrt 2`,
//! so the bound is `sqrt 2` times (8).
//!
//! Coordinates: rectangles are in the footprint's local frame; the grid lines
//! are placed in absolute coordinates through its [`Origin`].

use crate::lookup::level::{LEVEL_RANGE, estimated_error, side};
use crate::lookup::quad::{Footprint, Origin};
use crate::polygon::Rect;

/// Which family of strips a fragment set was cut by.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Family {
    /// Strips between lines of constant `s` (the paper's GX).
    Gx,
    /// Strips between lines of constant `t` (the paper's GZ).
    Gz,
}

impl Family {
    fn axis(self) -> usize {
        match self {
            Family::Gx => 0,
            Family::Gz => 1,
        }
    }
}

/// Offset to add to a local coordinate on `axis` so that level-`k` grid
/// lines fall on multiples of `l(k)`: for `k >= 0` the tile fraction modulo
/// `l(k)`, for `k < 0` the fraction plus the tile index modulo the
/// super-square size.
///
/// Modulo `l(k)`, so that `(x + offset) / l(k)` keeps a tiny footprint's
/// local coordinates: with the whole fraction (about 0.5) added, `x` below
/// its ulp (2^-53) vanished and deep strips were placed 2^-53 apart. The
/// remainder is exact: `frac / l` is a power-of-two scaling and
/// `frac - floor(frac / l) l` is `frac`'s own low bits.
pub fn grid_offset(origin: &Origin, axis: usize, k: i32) -> f64 {
    let frac = origin.frac[axis];
    if k >= 0 {
        let l = side(k);
        return frac - (frac / l).floor() * l;
    }
    let m = (-k).min(62) as u32;
    frac + origin.tile[axis].rem_euclid(1i64 << m) as f64
}

/// Number of strips of `family` at level `k` the footprint spans.
pub fn strip_count(fp: &Footprint, family: Family, k: i32) -> f64 {
    let a = family.axis();
    let l = side(k);
    let off = grid_offset(&fp.origin, a, k);
    let (lo, hi) = if a == 0 {
        (fp.bbox.x0, fp.bbox.x1)
    } else {
        (fp.bbox.y0, fp.bbox.y1)
    };
    ((hi + off) / l).floor() - ((lo + off) / l).floor() + 1.0
}

/// The fragments of one family at level `k`. The caller keeps
/// [`strip_count`] within its budget.
pub fn strips(fp: &Footprint, family: Family, k: i32) -> Vec<Rect> {
    let a = family.axis();
    let b = 1 - a;
    let l = side(k);
    let off = grid_offset(&fp.origin, a, k);
    let lo = if a == 0 { fp.bbox.x0 } else { fp.bbox.y0 };
    let first = ((lo + off) / l).floor();
    let n = strip_count(fp, family, k).max(0.0) as usize;
    // per strip: [min along a, max along a, min along b, max along b]
    let mut acc = vec![
        [
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY
        ];
        n
    ];
    let strip_of =
        |x: f64| -> usize { ((((x + off) / l).floor() - first).max(0.0) as usize).min(n - 1) };
    let line = |j: usize| (first + j as f64) * l - off;
    let mut add = |j: usize, p: [f64; 2]| {
        let e = &mut acc[j];
        e[0] = e[0].min(p[a]);
        e[1] = e[1].max(p[a]);
        e[2] = e[2].min(p[b]);
        e[3] = e[3].max(p[b]);
    };
    for poly in fp.polys() {
        let pts = poly.points();
        for i in 0..pts.len() {
            let (mut p, mut q) = (pts[i], pts[(i + 1) % pts.len()]);
            if p[a] > q[a] {
                std::mem::swap(&mut p, &mut q);
            }
            let (jp, jq) = (strip_of(p[a]), strip_of(q[a]));
            if jp == jq {
                add(jp, p);
                add(jp, q);
                continue;
            }
            // the side crosses lines jp+1 ..= jq: each crossing point ends
            // the side's piece in one strip and starts it in the next
            // the crossing by the edge parameter, not a slope: db / da
            // overflows when da is subnormal (or below |db| / f64::MAX)
            let (da, db) = (q[a] - p[a], q[b] - p[b]);
            add(jp, p);
            for j in jp + 1..=jq {
                let x = line(j);
                let mut c = [0.0; 2];
                c[a] = x;
                c[b] = p[b] + db * ((x - p[a]) / da).clamp(0.0, 1.0);
                add(j - 1, c);
                add(j, c);
            }
            add(jq, q);
        }
    }
    acc.into_iter()
        .filter(|e| e[1] > e[0] && e[3] > e[2])
        .map(|e| {
            if a == 0 {
                Rect {
                    x0: e[0],
                    x1: e[1],
                    y0: e[2],
                    y1: e[3],
                }
            } else {
                Rect {
                    x0: e[2],
                    x1: e[3],
                    y0: e[0],
                    y1: e[1],
                }
            }
        })
        .collect()
}

/// Total area of a fragment set.
pub fn total_area(frags: &[Rect]) -> f64 {
    frags.iter().map(Rect::area).sum()
}

/// Steps 3-8: both families at level `k` (a family whose strip count exceeds
/// `budget` is skipped), keeping the one of smaller total area. `None` when
/// both exceed the budget.
pub fn fragments(fp: &Footprint, k: i32, budget: u32) -> Option<(Family, Vec<Rect>)> {
    kept_family(fp, k, budget).map(|kept| (kept.family, kept.frags))
}

/// What [`fragments`] keeps at one level, with what
/// [`fragments_within_budget`] decides on.
struct Kept {
    family: Family,
    frags: Vec<Rect>,
    /// Total fragment area, in tile units squared.
    area: f64,
    /// Whether both families fit the budget (where the proof holds).
    both_fit: bool,
}

fn kept_family(fp: &Footprint, k: i32, budget: u32) -> Option<Kept> {
    let mut best: Option<(Family, Vec<Rect>, f64)> = None;
    let mut fitting = 0;
    for family in [Family::Gx, Family::Gz] {
        if strip_count(fp, family, k) > f64::from(budget) {
            continue;
        }
        fitting += 1;
        let frags = strips(fp, family, k);
        let area = total_area(&frags);
        if best.as_ref().is_none_or(|b| area < b.2) {
            best = Some((family, frags, area));
        }
    }
    best.map(|(family, frags, area)| Kept {
        family,
        frags,
        area,
        both_fit: fitting == 2,
    })
}

/// The relative over-cover `(fragment area - S) / S` the kept family is
/// proven to stay within at level `k` (see the module note): estimate (8)
/// for a convex footprint (one part), `sqrt 2` times it otherwise.
pub fn excess_bound(fp: &Footprint, k: i32) -> f64 {
    let est = estimated_error(k, fp.area, fp.perimeter);
    if fp.polys().len() == 1 {
        est
    } else {
        std::f64::consts::SQRT_2 * est
    }
}

/// [`fragments`] at the finest level `<= k` where the budget allows a set
/// that keeps the bound: `(level, family, fragments)`.
///
/// The proof bounds the family of *smaller* area. A budget that admits only
/// one family usually admits the worse one: a footprint narrow in `s` and
/// long in `t` has few GX strips but each spans its whole slanted length,
/// while the good GZ set has many. Taking GX anyway over-covered a 0.23 x
/// 1.2 tile bow-tie by 30 % at `k = 11` against a bound of 0.9 % (CI,
/// `tests/filter.proptest-regressions`). So a single admitted family is
/// kept only if its excess is within [`excess_bound`]; otherwise the level
/// drops until it is, or until both families fit (where the proof holds).
/// `None` only if no level of [`LEVEL_RANGE`] fits the budget.
pub fn fragments_within_budget(
    fp: &Footprint,
    k: i32,
    budget: u32,
) -> Option<(i32, Family, Vec<Rect>)> {
    let lowest = *LEVEL_RANGE.start();
    let mut k = k.max(lowest);
    loop {
        if let Some(kept) = kept_family(fp, k, budget) {
            let within = kept.area <= fp.area * (1.0 + excess_bound(fp, k));
            if kept.both_fit || within || k == lowest {
                return Some((k, kept.family, kept.frags));
            }
        } else if k == lowest {
            return None;
        }
        k -= 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Worked example. A diamond with corners (0.5, 0), (1, 0.5), (0.5, 1),
    /// (0, 0.5) (tile units; area 0.5, perimeter 2 sqrt 2). At level 1
    /// (strips of width 1/2): GX has two strips [0, 0.5] and [0.5, 1], each
    /// with points spanning t in [0, 1], so two rectangles 0.5 x 1 of total
    /// area 1; GZ likewise. The ratio is 1 / 0.5 = 2. At level 2, GX strips
    /// [0, .25], [.25, .5], ...: t-extents 0.5, 1, 1, 0.5 (the outer strips
    /// hold the points (0, .5), (.25, .25), (.25, .75)), total area
    /// 0.25 * 3 = 0.75, ratio 1.5.
    #[test]
    fn diamond_worked_example() {
        let q = [[0.5, 0.0], [1.0, 0.5], [0.5, 1.0], [0.0, 0.5]];
        let fp = Footprint::new(&q).unwrap();
        let (_, f1) = fragments(&fp, 1, 100).unwrap();
        assert_eq!(f1.len(), 2);
        assert!((total_area(&f1) - 1.0).abs() < 1e-15);
        let (_, f2) = fragments(&fp, 2, 100).unwrap();
        assert_eq!(f2.len(), 4);
        assert!((total_area(&f2) - 0.75).abs() < 1e-15);
    }

    /// GX vs GZ: a rectangle 1 wide (s) and 0.1 tall (t), rotated slightly,
    /// cut at level 3 (l = 1/8). Strips across s (GX) follow the long sides,
    /// whose slant wastes little in each narrow strip; strips across t (GZ)
    /// are 1/8 tall, taller than the whole footprint's thickness, and each
    /// rectangle spans the full length: GX must win.
    #[test]
    fn keeps_the_family_of_smaller_area() {
        let (c, s) = (0.05f64.cos(), 0.05f64.sin());
        let rot = |x: f64, y: f64| [0.1 + c * x - s * y, 0.3 + s * x + c * y];
        let q = [rot(0.0, 0.0), rot(1.0, 0.0), rot(1.0, 0.1), rot(0.0, 0.1)];
        let fp = Footprint::new(&q).unwrap();
        let gx = total_area(&strips(&fp, Family::Gx, 3));
        let gz = total_area(&strips(&fp, Family::Gz, 3));
        assert!(gx < gz, "{gx} {gz}");
        assert_eq!(fragments(&fp, 3, 100).unwrap().0, Family::Gx);
    }

    /// The bow-tie CI's property test found (0.23 x 1.2 tiles, its long
    /// sides steep): at `k = 11` only the family of few strips fits a budget
    /// of 1024 and it over-covers by 30 %, far past the bound, so the level
    /// drops until the set keeps the bound.
    #[test]
    fn a_budget_admitting_only_the_worse_family_lowers_the_level() {
        let q = [
            [-3.195240488929641, -0.5633422347280492],
            [-3.261521647351902, 0.575520790819136],
            [-3.171904420710944, 0.618257390752972],
            [-3.404496144184346, -0.575520790819136],
        ];
        let fp = Footprint::new(&q).unwrap();
        let (k, budget) = (11, 1024);
        assert!(strip_count(&fp, Family::Gz, k) > f64::from(budget));
        let (fam, only) = fragments(&fp, k, budget).unwrap();
        assert_eq!(fam, Family::Gx);
        assert!(total_area(&only) > fp.area * (1.0 + excess_bound(&fp, k)));
        let (k_used, _, frags) = fragments_within_budget(&fp, k, budget).unwrap();
        assert!(k_used < k);
        assert!(frags.len() <= budget as usize);
        let ratio = total_area(&frags) / fp.area;
        assert!(ratio - 1.0 <= excess_bound(&fp, k_used), "{ratio}");
        // and the cover is still a cover
        let covered: f64 = frags.iter().map(|r| fp.area_in(r)).sum();
        assert!((covered - fp.area).abs() <= 1e-9 * fp.area);
    }

    /// A footprint 2^-48 tiles across at `(0.75, 0.4)`, cut at level 54
    /// (64 strips of 2^-54 across it, each narrower than the ulp of the
    /// tile fraction, 2^-53): the strips must be placed by the fraction
    /// modulo the strip width, not by the fraction added to the local
    /// coordinates, which rounded them away.
    #[test]
    fn deep_strips_keep_a_tiny_footprints_precision() {
        let e = 2f64.powi(-48);
        let (c, s) = (0.3f64.cos(), 0.3f64.sin());
        let p = |x: f64, y: f64| [0.75 + e * (c * x - s * y), 0.4 + e * (s * x + c * y)];
        let q = [p(0.0, 0.0), p(1.0, 0.0), p(1.0, 1.0), p(0.0, 1.0)];
        let fp = Footprint::new(&q).unwrap();
        for family in [Family::Gx, Family::Gz] {
            let f = strips(&fp, family, 54);
            let covered: f64 = f.iter().map(|r| fp.area_in(r)).sum();
            assert!(
                (covered - fp.area).abs() <= 1e-9 * fp.area,
                "{family:?}: {covered} of {}",
                fp.area
            );
            for r in &f {
                assert!(r.x1 - r.x0 <= side(54) * (1.0 + 1e-9) || family == Family::Gz);
                assert!(r.y1 - r.y0 <= side(54) * (1.0 + 1e-9) || family == Family::Gx);
            }
            let ratio = total_area(&f) / fp.area;
            assert!(
                ratio - 1.0 <= 2.0 * excess_bound(&fp, 54),
                "{family:?}: {ratio}"
            );
        }
    }

    #[test]
    fn huge_levels_below_zero_align_to_super_squares() {
        // tile 5, frac 0: at k = -2 lines are at multiples of 4 tiles, so a
        // footprint from 5 to 13 spans strips [4,8), [8,12), [12,16)
        let q = [[5.0, 0.0], [13.0, 0.0], [13.0, 1.0], [5.0, 1.0]];
        let fp = Footprint::new(&q).unwrap();
        assert_eq!(strip_count(&fp, Family::Gx, -2), 3.0);
        let f = strips(&fp, Family::Gx, -2);
        assert_eq!(f.len(), 3);
        assert!((total_area(&f) - 8.0).abs() < 1e-12);
    }
}
