//! The default fragment set: the footprint cut by the classification squares
//! themselves.
//!
//! Instead of the paper's strip rectangles, the fragments here are the exact
//! pieces `footprint ∩ square` of the squares at which a descent stops:
//!
//! ```text
//! visit(square):
//!     a = area(footprint ∩ square)              exact, by polygon clipping
//!     if a == 0: skip
//!     if square is a leaf, or of level >= g, or a == area(square):
//!         sum += mean(square) * a                 a fragment (formula 3)
//!     else: visit each child
//! ```
//!
//! with `g = min(k, depth)`, `k` from formula (9). The guarantees of the
//! strip construction hold, and more:
//! - the pieces cover the footprint exactly and never overlap (squares are
//!   disjoint), so the area ratio is exactly 1;
//! - squares inside the footprint are taken whole at any level, so the work
//!   is proportional to the outline's length in level-`g` squares
//!   (formula (6)), not to the area;
//! - the only approximation is a partly covered square of level `g` standing
//!   in with its mean for the covered part; those squares cover about
//!   `sqrt 2 P l(g)` (formula (7)), so the colour error is at most about
//!   `sqrt 2 · delta` times the texture's local contrast; at `g = depth` the
//!   squares are texels and the result is the exact box-filtered integral.
//!
//! Above the tile (levels `< 0`, under repeat and mirror) a square spans
//! `2^m x 2^m` whole tiles and its mean is the tile mean, so quads spanning
//! millions of tiles cost what their outline costs.
//!
//! Coordinates: everything is in the footprint's local frame (tile units,
//! origin at its first corner); squares are placed through its [`Origin`]
//! so their edges are exact multiples of `2^-level` in absolute terms.
//!
//! [`Origin`]: crate::lookup::quad::Origin

use crate::lookup::band::Bands;
use crate::lookup::fragment::grid_offset;
use crate::lookup::level::{ceil_log2, side};
use crate::lookup::quad::Footprint;
use crate::lookup::wrap::Wrap;
use crate::polygon::{Poly, Rect};
use crate::texture::tree::{NodeRef, Tree};

/// Totals gathered by one descent (or several: one per wrap piece).
#[derive(Clone, Copy, Debug, Default)]
pub struct Accum {
    /// `Σ mean × covered area × weight`, per channel.
    pub sum: [f64; 4],
    /// `Σ covered area × weight`: the footprint's area, or with bands the
    /// screen area they cover, as the descent found it.
    pub weighted: f64,
    /// Fragments: squares the descent stopped at with a covered part.
    pub fragments: u32,
    /// Daughter fragments: tile pieces (whole tiles inside a coarse square
    /// counted by their area).
    pub daughters: u64,
    /// Squares whose covered area was computed.
    pub visited: u32,
    /// The hard visit cap stopped the descent somewhere above level `g`.
    pub capped: bool,
}

/// How a tile sits in the local frame.
#[derive(Clone, Copy, Debug)]
pub struct TilePlace {
    /// Local coordinates of the tile's low and high edge on `s` and on `t`
    /// (before reflection), each computed directly from its integer index,
    /// so neighbouring tiles share bit-identical edges however small the
    /// origin's tile fraction is (`-1 - frac + 1` would round to `0`, not
    /// `-frac`, and count a tiny footprint in two tiles).
    pub x: [f64; 2],
    pub y: [f64; 2],
    /// Mirrored on s / on t (odd tile under mirror wrap).
    pub mirrored: [bool; 2],
}

/// Local position of unit-tile coordinate `u` in `[0, 1]` on a tile spanning
/// `e[0]..e[1]`: measured from the nearer edge, so `u = 0` and `u = 1` land
/// exactly on the edges and equal `u` always gives the same position.
#[inline]
fn place(e: [f64; 2], u: f64) -> f64 {
    if u <= 0.5 { e[0] + u } else { e[1] - (1.0 - u) }
}

impl TilePlace {
    /// Unit-tile rectangle `[s0, t0, s1, t1]` in local coordinates.
    #[inline]
    pub fn rect(&self, u: [f64; 4]) -> Rect {
        let (x0, x1) = if self.mirrored[0] {
            (place(self.x, 1.0 - u[2]), place(self.x, 1.0 - u[0]))
        } else {
            (place(self.x, u[0]), place(self.x, u[2]))
        };
        let (y0, y1) = if self.mirrored[1] {
            (place(self.y, 1.0 - u[3]), place(self.y, 1.0 - u[1]))
        } else {
            (place(self.y, u[1]), place(self.y, u[3]))
        };
        Rect { x0, y0, x1, y1 }
    }
}

/// One descent over the tiled plane.
pub struct Descent<'a> {
    pub tree: &'a Tree,
    pub fp: &'a Footprint,
    /// Wrap modes; only repeat vs mirror matters here (clamp and black have
    /// been reduced to a tiled plane by [`crate::lookup::wrap::pieces`]).
    pub wrap: [Wrap; 2],
    /// Stop level `g`.
    pub stop: i32,
    /// Hard cap on visited squares.
    pub cap: u32,
    /// Multiplier of this piece (clamp squash).
    pub weight: f64,
    /// The projective weighting's measure ([`crate::lookup::band`]): a
    /// square is taken whole only where the weight varies as little as
    /// across one band, and its covered part counts with its exact screen
    /// area. Only on a tiled plane (repeat and mirror).
    pub bands: Option<&'a Bands>,
}

/// The footprint's parts inside one square: each square's parts are clipped
/// from its parent's, so a child is tested against the tight bounding box of
/// what actually reaches its parent (a slanted sliver's children mostly lie
/// outside it) and each clip starts from a polygon already inside the parent.
#[derive(Clone, Copy)]
struct Parts {
    polys: [Poly; 2],
    count: usize,
    bbox: Rect,
    area: f64,
}

impl Parts {
    const EMPTY: Parts = Parts {
        polys: [Poly::EMPTY; 2],
        count: 0,
        bbox: Rect {
            x0: 0.0,
            y0: 0.0,
            x1: 0.0,
            y1: 0.0,
        },
        area: 0.0,
    };

    fn of(fp: &Footprint) -> Parts {
        let mut p = Parts {
            bbox: fp.bbox,
            area: fp.area,
            ..Parts::EMPTY
        };
        for (i, poly) in fp.polys().iter().enumerate() {
            p.polys[i] = *poly;
            p.count = i + 1;
        }
        p
    }

    #[inline]
    fn misses(&self, r: &Rect) -> bool {
        let b = &self.bbox;
        b.x0 >= r.x1 || b.x1 <= r.x0 || b.y0 >= r.y1 || b.y1 <= r.y0
    }

    /// Write the parts inside `r` into `out` (whose polygons' old points
    /// are overwritten, so it need not be cleared: a node clips all its
    /// children into one buffer). The caller has checked `misses`, and
    /// that `r` does not contain the parts whole (then they are used as
    /// they are, not copied).
    fn clip_into(&self, r: &Rect, out: &mut Parts) {
        out.count = 0;
        out.bbox = Rect::bounding(&[]);
        out.area = 0.0;
        for poly in &self.polys[..self.count] {
            // clipped in place; a part that comes out empty is overwritten
            let c = &mut out.polys[out.count];
            poly.clip_rect_into(r, c);
            let a = c.signed_area();
            if c.len >= 3 && a > 0.0 {
                let b = Rect::bounding(c.points());
                out.bbox = Rect {
                    x0: out.bbox.x0.min(b.x0),
                    y0: out.bbox.y0.min(b.y0),
                    x1: out.bbox.x1.max(b.x1),
                    y1: out.bbox.y1.max(b.y1),
                };
                out.count += 1;
                out.area += a;
            }
        }
    }
}

impl Descent<'_> {
    pub fn run(&self, acc: &mut Accum) {
        let b = self.fp.bbox;
        let ext = (b.x1 - b.x0).max(b.y1 - b.y0);
        if ext.is_nan() || ext <= 0.0 {
            return;
        }
        if self.stop <= 0 && self.wrap.iter().all(|w| w.is_tiled()) {
            // Squares of level <= 0 are whole tiles or blocks of them: under
            // repeat and mirror every one has the tile mean, so the sum is
            // the mean times the area, whatever the footprint's shape (the
            // square-by-square walk would reach the same sum, up to the cap).
            let a = self.bands.map_or(self.fp.area, |b| b.total);
            self.add(acc, self.tree.mean(), a);
            acc.daughters = acc
                .daughters
                .saturating_add(self.fp.area.ceil().min(u64::MAX as f64) as u64);
            return;
        }
        // floor(-log2(ext)) = -ceil(log2(ext))
        let j0 = match ceil_log2(ext) {
            Some(c) => (-c).clamp(-60, 0),
            None => (-ext.log2()).floor().clamp(-60.0, 0.0) as i32,
        };
        // Start at the footprint's own size even when the stop level is
        // coarser: every square of level <= 0 contributes the tree's mean,
        // so the result is the same, but squares far larger than the
        // footprint cannot hold its tile fraction (x0 + l rounds it away),
        // which made neighbouring squares overlap and count it twice
        // (fuzz/regressions/filter/coarse-stop-overlap).
        let js = j0;
        let l = side(js);
        let offs = [
            grid_offset(&self.fp.origin, 0, js),
            grid_offset(&self.fp.origin, 1, js),
        ];
        let cx0 = ((b.x0 + offs[0]) / l).floor();
        let cx1 = ((b.x1 + offs[0]) / l).floor();
        let cy0 = ((b.y0 + offs[1]) / l).floor();
        let cy1 = ((b.y1 + offs[1]) / l).floor();
        let parts = Parts::of(self.fp);
        let mut cy = cy0;
        while cy <= cy1 {
            let mut cx = cx0;
            while cx <= cx1 {
                // both edges from their own index: neighbours share them
                let r = Rect {
                    x0: cx * l - offs[0],
                    y0: cy * l - offs[1],
                    x1: (cx + 1.0) * l - offs[0],
                    y1: (cy + 1.0) * l - offs[1],
                };
                self.square(js, r, &parts, acc);
                cx += 1.0;
            }
            cy += 1.0;
        }
    }

    fn add(&self, acc: &mut Accum, mean: [f32; 4], a: f64) {
        for (s, m) in acc.sum.iter_mut().zip(mean) {
            *s += f64::from(m) * a * self.weight;
        }
        acc.weighted += a * self.weight;
        acc.fragments = acc.fragments.saturating_add(1);
    }

    /// Whether the weight varies across the covered parts by more than
    /// across one band (never without bands): then a fully covered square
    /// is descended, not taken whole.
    #[inline]
    fn straddles(&self, parts: &Parts) -> bool {
        self.bands.is_some_and(|b| b.too_wide(&parts.bbox))
    }

    /// The covered area a square adds: with bands, its exact screen area.
    #[inline]
    fn covered(&self, parts: &Parts) -> f64 {
        match self.bands {
            None => parts.area,
            Some(b) => b.screen_area(&parts.polys[..parts.count]),
        }
    }

    /// A square of level `j <= 0` with lower corner `(x0, y0)` (local), side
    /// `l`; `parent` holds the footprint's parts in the enclosing square.
    fn square(&self, j: i32, r: Rect, parent: &Parts, acc: &mut Accum) {
        if parent.misses(&r) {
            return;
        }
        acc.visited = acc.visited.saturating_add(1);
        let mut clipped;
        let parts = if r.contains_rect(&parent.bbox) {
            parent
        } else {
            clipped = Parts::EMPTY;
            parent.clip_into(&r, &mut clipped);
            &clipped
        };
        let a = parts.area;
        if a <= 0.0 {
            return;
        }
        let full = a >= r.area() * (1.0 - 1e-12) && !self.straddles(parts);
        let capped = acc.visited >= self.cap;
        acc.capped |= capped && j < self.stop && !full;
        if j >= self.stop || full || capped {
            self.add(acc, self.tree.mean(), self.covered(parts));
            acc.daughters = acc
                .daughters
                .saturating_add(a.ceil().min(u64::MAX as f64) as u64);
            return;
        }
        if j < 0 {
            // children share the parent's edges and one midpoint per axis
            let (mx, my) = (r.x0 + 0.5 * (r.x1 - r.x0), r.y0 + 0.5 * (r.y1 - r.y0));
            for (xs, ys) in [
                ((r.x0, mx), (r.y0, my)),
                ((mx, r.x1), (r.y0, my)),
                ((r.x0, mx), (my, r.y1)),
                ((mx, r.x1), (my, r.y1)),
            ] {
                let c = Rect {
                    x0: xs.0,
                    y0: ys.0,
                    x1: xs.1,
                    y1: ys.1,
                };
                self.square(j + 1, c, parts, acc);
            }
            return;
        }
        // a tile: its absolute index decides mirroring
        let o = &self.fp.origin;
        let rel = [(r.x0 + o.frac[0]).round(), (r.y0 + o.frac[1]).round()];
        let odd = |axis: usize| {
            self.wrap[axis] == Wrap::Mirror
                && o.tile[axis].wrapping_add(rel[axis] as i64).rem_euclid(2) == 1
        };
        let place = TilePlace {
            x: [r.x0, r.x1],
            y: [r.y0, r.y1],
            mirrored: [odd(0), odd(1)],
        };
        acc.daughters = acc.daughters.saturating_add(1);
        let root = self.tree.root();
        let rr = place.rect(self.tree.unit_rect(&root.rect));
        self.node(root, rr, &place, parts, acc);
    }

    /// A tree square `node` at `r` (local coordinates) holding `parts` of
    /// the footprint (already clipped to it, area > 0).
    fn node(&self, node: NodeRef, r: Rect, place: &TilePlace, parts: &Parts, acc: &mut Accum) {
        let a = parts.area;
        let nd = self.tree.node(node.index);
        let full = a >= r.area() * (1.0 - 1e-12) && !self.straddles(parts);
        let at_stop = i32::from(node.level) >= self.stop;
        let capped = acc.visited >= self.cap;
        if nd.is_leaf() || at_stop || full || capped {
            acc.capped |= capped && !nd.is_leaf() && !at_stop && !full;
            self.add(acc, nd.mean, self.covered(parts));
            return;
        }
        if let Some(children) = self.tree.children(&node) {
            // the children's clipped parts, one at a time (made on the
            // first clip: most nodes pass their parts whole or not at all)
            let mut cp: Option<Parts> = None;
            for ch in children {
                if ch.rect.is_empty() {
                    continue;
                }
                let cr = place.rect(self.tree.unit_rect(&ch.rect));
                if parts.misses(&cr) {
                    continue;
                }
                // every clip counts against the cap, empty or not
                acc.visited = acc.visited.saturating_add(1);
                if cr.contains_rect(&parts.bbox) {
                    // all of it in this child: no clip, no copy
                    self.node(ch, cr, place, parts, acc);
                    continue;
                }
                let cp = cp.get_or_insert(Parts::EMPTY);
                parts.clip_into(&cr, cp);
                if cp.area > 0.0 {
                    self.node(ch, cr, place, cp, acc);
                }
            }
        }
    }
}
