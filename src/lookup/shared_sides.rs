//! Sides that neighbouring pixels share: one outline integral for both.
//!
//! # Why
//! A renderer that traces rays through pixel **corners** gives pixel `i` of
//! a row the quad `a b c d` and pixel `i + 1` the quad whose side `d a` is
//! pixel `i`'s side `b c`, the same two corner hits. The outline
//! integrator ([`crate::lookup::outline`]) sums `∮ F dt` over a quad's
//! sides, and a side's term costs one step per strip it crosses. Under
//! perspective the sides `b c` and `d a` are the long ones (they run
//! towards the horizon), so sharing them halves an anisotropic
//! footprint's steps.
//!
//! # What is shared
//! [`SharedSides`] keeps, for the last lookup of each texture, the values of
//! its side `b c` (corners 1 to 2), piece by piece: the projective
//! weighting cuts a side where band lines cross it, and a piece may carry
//! a split point (the two-band outline). Each piece holds its end points
//! and split in the lookup's strip frame (tile units, relative to the
//! footprint's origin tile, axes `[along, across]` of the strip family)
//! and its `∫ F dt` below and above the split (see
//! `outline::Eval::edge_split`). The next lookup's side `d a` (corners 3
//! to 0) may take a recorded piece only where the key agrees: the same
//! tables, level, strip family, origin tile and wraps, so the same
//! function `F` of the same frame. The uniform outline (one convex
//! polygon of the quad's own corners) and the projective one (the bands
//! in one pass) both share; the descent, clamp and black wraps, and quads
//! cut into two polygons do not.
//!
//! # Why it stays exact
//! The two pixels compute one corner hit's position through different
//! local frames and homographies, so the side's end points and band cuts
//! differ by rounding. Three cases, tried in order:
//!
//! - **Snapped** (the usual case: a camera whose rows are level lines of
//!   the perspective, as on the horizon): every end point and split of a
//!   piece is within `near` (64 units in the last place) of the recorded one. Those points are moved
//!   onto the recorded ones in every edge through them (so every band's
//!   outline stays closed), and the piece is the recorded one reversed,
//!   with nothing added. That moves the quad's corners and cuts by
//!   rounding, as its own frame's arithmetic does anyway.
//! - **Split elsewhere** (a rolled camera: the band line crosses the shared
//!   side at different heights for the two pixels): the recorded piece
//!   plus `∫ F dt` along the gaps between its ends and the lookup's, with
//!   the part between the two split points moved across the split.
//! - **Cut elsewhere** (several bands, cuts not aligned): the recorded
//!   pieces between the recorded points nearest the lookup's piece's ends,
//!   plus the pieces out to those ends.
//!
//! Every added piece runs along the side's own line (`on_line`), so by
//! Green's theorem the sum is the lookup's own side integral up to the
//! sliver between two paths a rounding apart. The last two cases are used
//! only where the additions cost well under what they save.
//!
//! Results are therefore the lookups' own to f64 rounding, not bit for
//! bit (a value computed from the other end of a side rounds differently):
//! on the horizon's 140,800 quads, and in `tests/shared_sides.rs`, every
//! f32 colour came out the same.
//!
//! # Use
//! One [`SharedSides`] per row of pixels, passed to
//! [`crate::lookup::filter::filter_footprint_shared`] for the row's
//! whole-pixel quads from left to right, corners in the order `a b c d`
//! (`b` right of `a`, `d` below `a`). Any other order, or a quad that
//! does not share a side with the last one, is still looked up exactly:
//! nothing matches, and nothing is reused. A host that renders a frame in
//! tiles and wants each tile to be the frame's pixels bit for bit looks up
//! the pixel left of a tile's row first (its result dropped), as
//! `fragtex render` does for a region: the tile's first pixel then takes
//! its side from the same lookup as in the whole frame.

use crate::lookup::fragment::Family;
use crate::polygon::Pt;

/// Textures remembered at once (a pixel with several textured layers looks
/// each up in turn).
const SLOTS: usize = 4;

/// Which side of a pixel quad an outline edge lies on, for
/// [`SharedSides`]: `Right(i)` is piece `i` (counted in the band order) of
/// side `b c`, which the next pixel shares; `Left(i)` the same piece of
/// side `d a`, which the last pixel recorded.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Side {
    #[default]
    Inner,
    Right(u8),
    Left(u8),
}

/// What makes two lookups' `F` the same function of the strip frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Key {
    /// [`crate::texture::prefix_tables::PrefixTables::uid`].
    pub tables: u64,
    pub level: usize,
    pub family: Family,
    /// The footprint's origin tile, `[s, t]`.
    pub tile: [i64; 2],
    /// Mirror wrap per axis `[s, t]`.
    pub mirror: [bool; 2],
}

/// One recorded piece of a side, in its lookup's strip frame.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Piece {
    pub band: u8,
    pub a: Pt,
    pub b: Pt,
    pub split: Option<Pt>,
    /// `∫ F dt` from `a` to `b` over `t` below and above the split's `t`
    /// (all in `low` without a split), per channel.
    pub low: [f64; 4],
    pub high: [f64; 4],
    /// Steps the piece took.
    pub steps: u32,
}

impl Piece {
    /// `1` where the piece runs the way of the edge `a -> b` (same line),
    /// `-1` where it runs against it.
    #[inline]
    pub(crate) fn direction(&self, a: Pt, b: Pt) -> f64 {
        let along =
            (self.b[0] - self.a[0]) * (b[0] - a[0]) + (self.b[1] - self.a[1]) * (b[1] - a[1]);
        if along > 0.0 { 1.0 } else { -1.0 }
    }

    /// `(low, high)` for `CH` channels, taken in direction `dir` (`±1`:
    /// reversing an edge negates its integral).
    #[inline]
    pub(crate) fn values<const CH: usize>(&self, dir: f64) -> ([f64; CH], [f64; CH]) {
        (
            std::array::from_fn(|c| dir * self.low[c]),
            std::array::from_fn(|c| dir * self.high[c]),
        )
    }
}

/// A point of side `d a` moved onto a recorded one: `(own, recorded)`.
pub(crate) type Snap = (Pt, Pt);

/// A piece of side `d a` (own end points) that is a recorded piece once
/// snapped: its index and direction.
pub(crate) type Matched = (Pt, Pt, usize, f64);

#[derive(Clone, Debug)]
pub(crate) struct Record {
    pub key: Key,
    pub pieces: Vec<Piece>,
}

/// The right sides of the last lookups, one per texture (at most
/// [`SLOTS`]), for the next pixel of a row to reuse. See the module
/// documentation.
#[derive(Clone, Debug, Default)]
pub struct SharedSides {
    slots: [Option<Record>; SLOTS],
    next: usize,
    /// The next record's buffer (the one a stored record replaced).
    spare: Vec<Piece>,
    /// A lookup's snapped points and matched pieces, lent per lookup.
    scratch: (Vec<Snap>, Vec<Matched>),
    /// Pieces taken from a neighbour so far.
    pub(crate) reused: u64,
}

impl SharedSides {
    /// An empty memory: the first lookup reuses nothing.
    pub fn new() -> SharedSides {
        SharedSides::default()
    }

    /// Forget every recorded side (a new row).
    pub fn clear(&mut self) {
        self.slots = Default::default();
    }

    /// Side pieces taken from a neighbour instead of integrated, so far.
    pub fn reused_pieces(&self) -> u64 {
        self.reused
    }

    /// The slot holding the last lookup's record with `key`.
    pub(crate) fn find(&self, key: &Key) -> Option<usize> {
        self.slots
            .iter()
            .position(|r| r.as_ref().is_some_and(|r| r.key == *key))
    }

    /// The record in slot `i` (from [`SharedSides::find`]).
    pub(crate) fn record(&self, i: usize) -> Option<&Record> {
        self.slots.get(i)?.as_ref()
    }

    /// Empty buffers for a lookup's pieces, snapped points and matched
    /// pieces (no allocation once warm; kept here rather than in the
    /// lookup's frame, which would move them at every call).
    pub(crate) fn take_buffers(&mut self) -> (Vec<Piece>, Vec<Snap>, Vec<Matched>) {
        let mut v = std::mem::take(&mut self.spare);
        v.clear();
        let (mut s, mut m) = std::mem::take(&mut self.scratch);
        s.clear();
        m.clear();
        (v, s, m)
    }

    /// Return the buffers [`SharedSides::take_buffers`] lent.
    pub(crate) fn give_back(&mut self, snaps: Vec<Snap>, matched: Vec<Matched>) {
        self.scratch = (snaps, matched);
    }

    /// Keep `pieces` as the side `b c` of the last lookup with `key`, in its
    /// texture's slot (the same tables), or the oldest.
    pub(crate) fn store(&mut self, key: Key, pieces: Vec<Piece>) {
        let i = self
            .slots
            .iter()
            .position(|s| s.as_ref().is_some_and(|r| r.key.tables == key.tables))
            .unwrap_or_else(|| {
                let i = self.next;
                self.next = (self.next + 1) % SLOTS;
                i
            });
        if let Some(old) = self.slots[i].replace(Record { key, pieces }) {
            self.spare = old.pieces;
        }
    }
}

/// Whether point `p` lies on the line through `a` and `b` to rounding:
/// within 64 units in the last place of the largest coordinate, about
/// what two pixels' local frames and homographies make of one corner hit.
/// Off it, the recorded piece is another side's.
#[inline]
pub(crate) fn on_line(a: Pt, b: Pt, p: Pt) -> bool {
    let tol = rounding(&[a, b, p]);
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    // distance from the line, times the edge's length
    let cross = dx * (p[1] - a[1]) - dy * (p[0] - a[0]);
    cross.abs() <= tol * dx.abs().max(dy.abs())
}

/// Whether `p` and `q` are one point to rounding: within 64 units in the
/// last place of the larger coordinate per coordinate, about what two
/// pixels' local frames and homographies make of one corner hit.
#[inline]
pub(crate) fn near(p: Pt, q: Pt) -> bool {
    let tol = rounding(&[p, q]);
    (p[0] - q[0]).abs() <= tol && (p[1] - q[1]).abs() <= tol
}

/// 64 units in the last place of the largest coordinate of `pts`: what
/// two pixels' local frames and homographies make of one point.
#[inline]
fn rounding(pts: &[Pt]) -> f64 {
    let m = pts
        .iter()
        .fold(0.0f64, |m, q| m.max(q[0].abs()).max(q[1].abs()));
    64.0 * f64::EPSILON * m.max(f64::MIN_POSITIVE)
}
