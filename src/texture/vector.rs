//! Vector textures: filled shapes over one unit texture, and the exact
//! classification-square tree built from them.
//!
//! Pure numeric code; reading SVG files is in [`crate::texture::svg`].
//!
//! # Space
//! Shapes live in unit-texture coordinates `(s, t)` (see [`crate::texture::tree`]:
//! `s` to the right, `t` down, the texture is the unit square `[0, 1)^2`).
//! Points are `[s, t]` pairs. Shapes may extend outside the unit square; only
//! the part inside it is stored.
//!
//! # Colour
//! Every colour is linear light with premultiplied alpha, `channels` values
//! used (the rest ignored). With 2 or 4 channels the last one is alpha and
//! shapes composite in painter's order with premultiplied "over",
//! `c = s + (1 - s_alpha) c`; with 1 or 3 channels there is no alpha and every
//! shape is opaque ("over" is "replace").
//!
//! # The tree
//! [`build_vector_tree`] makes a `2^depth x 2^depth` grid tree
//! ([`Source::Vector`]) with these properties, which hold exactly:
//! - a square that no *visible* edge crosses is a **uniform leaf** whose
//!   colour is the exact composite there ("visible": the colours on its two
//!   sides differ, so an edge hidden under an opaque shape, an inner edge of
//!   a self-overlapping nonzero shape or an edge between two equal colours is
//!   not visible);
//! - any other square is mixed and subdivided, down to full depth, where the
//!   leaf's mean is the exact area-weighted mean of the composite over its
//!   square (areas from the exact polygon geometry, never from samples);
//! - every node's mean is the exact mean over its square (a mixed node: the
//!   average of its four children, accumulated in `f64`).
//!
//! So the node count grows with the length of the visible outlines times
//! `2^depth`, not with `4^depth`.
//!
//! Visibility is decided exactly on the geometry (see below) with one
//! conservative exception: edges of different shapes that coincide only up
//! to rounding (not bit for bit) may leave a truly uniform square mixed. Its
//! means are exact all the same; only the tree is a little larger.
//!
//! # How it is built (and why it is fast)
//! Depth-first. Each node gets, per shape that is not constant over it, only
//! the pieces of that shape's edges that cross the node's open interior, plus
//! a **left border**: the winding number the rest of the outline (everything
//! to the left of the node) contributes, a piecewise-constant function of `t`
//! along the node's left side. The winding number at a point of the node is
//! then its border value plus the signed crossings of a ray from the point to
//! the left with the node's own pieces, so the node is self-contained: its
//! children are made from its pieces alone. A shape without pieces in a node
//! is constant there (covering or not); constant shapes fold into the
//! background, and a constant opaque shape hides every shape below it, which
//! is dropped. Full-depth leaves crossed by one simple chain of one shape use
//! the exact winding integral of that chain (two winding values only); other
//! leaves use an exact trapezoid sweep of all pieces.
//!
//! Whether a node is mixed: first a cheap *witness*, a piece whose two sides
//! (just left and right of its midpoint, winding numbers counted exactly)
//! composite to different colours, which proves it; failing that, for nodes
//! with few pieces, the trapezoid sweep, which lists every region's colour;
//! bigger nodes are split, and four equal uniform children collapse back
//! into one uniform leaf.

use crate::error::{Error, Result};
use crate::polygon::Rect;
use crate::texture::raster::Progress;
use crate::texture::tree::{Node, NodeArray, Source, Tree};

/// Default tree depth for vector textures: a `4096 x 4096` grid.
///
/// Cells of `2^-12` of the tile are finer than the texels of the largest
/// raster textures in common use (4K), so a vector texture is at least as
/// sharp as any raster version of it, while the tree stays small: for
/// outlines of total length `L` (in tile widths) a tree has roughly
/// `5 L 2^depth` nodes of 20 bytes, about 1 MB for a disc of radius 0.4.
/// Deeper trees are exact too (up to [`MAX_DEPTH`]) but each level doubles
/// the node count.
pub const DEFAULT_DEPTH: u8 = 12;

/// Deepest tree accepted: a `2^24` grid, the largest [`crate::texture::tree::Tree`]
/// supports ([`crate::texture::tree::MAX_GRID_SIDE`]). Cell sides are then `2^-24`,
/// still more than `2^28` times the `f64` resolution of unit coordinates.
pub const MAX_DEPTH: u8 = 24;

/// Largest coordinate magnitude accepted in a shape (a million unit tiles):
/// far outside the tile is meaningless, and the bound keeps every product in
/// the geometry far from overflow.
pub const MAX_COORD: f64 = 1.0e6;

/// How the winding number of a point decides whether a shape covers it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum FillRule {
    /// Covered where the winding number is not zero (SVG `nonzero`).
    #[default]
    NonZero,
    /// Covered where the winding number is odd (SVG `evenodd`).
    EvenOdd,
}

impl FillRule {
    /// Whether a point of winding number `winding` is covered.
    #[inline]
    pub fn fills(self, winding: i32) -> bool {
        match self {
            FillRule::NonZero => winding != 0,
            FillRule::EvenOdd => winding & 1 != 0,
        }
    }
}

/// One filled shape: closed contours under a fill rule, one colour.
#[derive(Clone, Debug)]
pub struct Shape {
    /// Closed polylines in unit-texture coordinates `[s, t]` (the last point
    /// joins the first; repeating the first point at the end is allowed).
    pub contours: Vec<Vec<[f64; 2]>>,
    pub fill_rule: FillRule,
    /// Linear light, premultiplied alpha, `channels` values used.
    pub colour: [f32; 4],
}

impl Shape {
    pub fn new(contours: Vec<Vec<[f64; 2]>>, fill_rule: FillRule, colour: [f32; 4]) -> Shape {
        Shape {
            contours,
            fill_rule,
            colour,
        }
    }

    /// A single polygon (nonzero rule; for a simple polygon both rules agree).
    pub fn polygon(points: &[[f64; 2]], colour: [f32; 4]) -> Shape {
        Shape {
            contours: vec![points.to_vec()],
            fill_rule: FillRule::NonZero,
            colour,
        }
    }

    /// Bounding box of all contour points, `None` without points.
    pub fn bounds(&self) -> Option<Rect> {
        let r = Rect::bounding(&self.contours.iter().flatten().copied().collect::<Vec<_>>());
        (r.x0 <= r.x1).then_some(r)
    }
}

/// Filled shapes over a background: one unit texture.
#[derive(Clone, Debug)]
pub struct VectorTexture {
    /// Channels used in every colour (1 grey, 2 grey+alpha, 3 RGB, 4 RGBA).
    pub channels: u8,
    /// Colour under all shapes (linear, premultiplied).
    pub background: [f32; 4],
    /// Painter's order: later shapes composite over earlier ones.
    pub shapes: Vec<Shape>,
}

/// The vertices of a regular polygon inscribed in a circle, counter-clockwise
/// in `(s, t)` starting at angle 0 (`segments` is raised to at least 3).
pub fn regular_polygon(centre: [f64; 2], radius: f64, segments: u32) -> Vec<[f64; 2]> {
    let n = segments.max(3);
    (0..n)
        .map(|i| {
            let a = std::f64::consts::TAU * f64::from(i) / f64::from(n);
            [centre[0] + radius * a.cos(), centre[1] + radius * a.sin()]
        })
        .collect()
}

impl VectorTexture {
    /// An empty texture: the background alone.
    pub fn new(channels: u8, background: [f32; 4]) -> Self {
        VectorTexture {
            channels,
            background,
            shapes: Vec::new(),
        }
    }

    /// Add a shape on top of the others.
    pub fn push(&mut self, shape: Shape) -> &mut Self {
        self.shapes.push(shape);
        self
    }

    /// Add a polygon (nonzero rule) on top of the others.
    pub fn add_polygon(&mut self, points: &[[f64; 2]], colour: [f32; 4]) -> &mut Self {
        self.push(Shape::polygon(points, colour))
    }

    /// Builder form of [`Self::push`].
    pub fn with_shape(mut self, shape: Shape) -> Self {
        self.shapes.push(shape);
        self
    }

    /// Builder form of [`Self::add_polygon`].
    pub fn with_polygon(self, points: &[[f64; 2]], colour: [f32; 4]) -> Self {
        self.with_shape(Shape::polygon(points, colour))
    }

    /// An `n x n` checkerboard: square `(i, j)` covers
    /// `s in [i/n, (i+1)/n)`, `t in [j/n, (j+1)/n)` and has colour `a` when
    /// `i + j` is even (so square (0, 0) is `a`), else `b`. Stored as the
    /// background `a` and one shape of `b` squares. `n = 0` is taken as 1.
    pub fn checker(n: u32, a: [f32; 4], b: [f32; 4], channels: u8) -> Self {
        let n = n.max(1);
        let step = 1.0 / f64::from(n);
        let mut contours = Vec::new();
        for j in 0..n {
            for i in 0..n {
                if (i + j) % 2 == 1 {
                    let (s0, t0) = (f64::from(i) * step, f64::from(j) * step);
                    let (s1, t1) = (f64::from(i + 1) * step, f64::from(j + 1) * step);
                    contours.push(vec![[s0, t0], [s1, t0], [s1, t1], [s0, t1]]);
                }
            }
        }
        let mut tex = VectorTexture::new(channels, a);
        if !contours.is_empty() {
            tex.push(Shape::new(contours, FillRule::NonZero, b));
        }
        tex
    }

    /// A disc approximated by a regular `segments`-gon inscribed in the circle
    /// (see [`regular_polygon`]); the polygon is the true shape, so exact
    /// results are those of the polygon.
    pub fn disc(
        centre: [f64; 2],
        radius: f64,
        segments: u32,
        inside: [f32; 4],
        outside: [f32; 4],
        channels: u8,
    ) -> Self {
        VectorTexture::new(channels, outside)
            .with_polygon(&regular_polygon(centre, radius, segments), inside)
    }

    /// Check channels, colours (finite; alpha in `[0, 1]`) and coordinates
    /// (finite, within [`MAX_COORD`]).
    pub fn validate(&self) -> Result<()> {
        if !(1..=4).contains(&self.channels) {
            return Err(Error::InvalidArgument(format!(
                "channels must be 1 to 4, got {}",
                self.channels
            )));
        }
        let c = usize::from(self.channels);
        let check_colour = |col: &[f32; 4], what: &str| -> Result<()> {
            if col[..c].iter().any(|v| !v.is_finite()) {
                return Err(Error::InvalidShapes(format!(
                    "{what}: non-finite colour {col:?}"
                )));
            }
            if (c == 2 || c == 4) && !(0.0..=1.0).contains(&col[c - 1]) {
                return Err(Error::InvalidShapes(format!(
                    "{what}: alpha {} outside [0, 1]",
                    col[c - 1]
                )));
            }
            Ok(())
        };
        check_colour(&self.background, "background")?;
        for (i, shape) in self.shapes.iter().enumerate() {
            check_colour(&shape.colour, &format!("shape {i}"))?;
            for (j, contour) in shape.contours.iter().enumerate() {
                if let Some(p) = contour
                    .iter()
                    .find(|p| p.iter().any(|v| !v.is_finite() || v.abs() > MAX_COORD))
                {
                    return Err(Error::InvalidShapes(format!(
                        "shape {i} contour {j}: coordinate {p:?} is not finite or beyond +-{MAX_COORD}"
                    )));
                }
            }
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------
// Prepared input
// ---------------------------------------------------------------------------

/// A directed edge piece `a -> b` in unit coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Seg {
    a: [f64; 2],
    b: [f64; 2],
}

impl Seg {
    /// Winding contribution to points to the right of the piece (a ray from
    /// such a point to the left crosses it): +1 going towards smaller `t`.
    #[inline]
    fn dir(&self) -> i32 {
        if self.a[1] > self.b[1] {
            1
        } else if self.a[1] < self.b[1] {
            -1
        } else {
            0
        }
    }

    #[inline]
    fn horizontal(&self) -> bool {
        self.a[1] == self.b[1]
    }

    #[inline]
    fn ylo(&self) -> f64 {
        self.a[1].min(self.b[1])
    }

    #[inline]
    fn yhi(&self) -> f64 {
        self.a[1].max(self.b[1])
    }

    /// `s` where the (non-horizontal) piece meets the line `t = y`, clamped
    /// to the piece.
    #[inline]
    fn x_at(&self, y: f64) -> f64 {
        let (p, q) = if self.a[1] <= self.b[1] {
            (self.a, self.b)
        } else {
            (self.b, self.a)
        };
        let x = p[0] + (y - p[1]) * (q[0] - p[0]) / (q[1] - p[1]);
        x.clamp(p[0].min(q[0]), p[0].max(q[0]))
    }
}

/// A shape ready for building: colour as `f64` (unused channels 0), its edges.
struct PShape {
    /// Index in `VectorTexture::shapes`.
    src: usize,
    colour: [f64; 4],
    opaque: bool,
    rule: FillRule,
    edges: Vec<Seg>,
}

/// A validated texture ready for building.
struct Prepared {
    channels: u8,
    /// Index of the alpha channel, `None` for 1 and 3 channels.
    alpha: Option<usize>,
    background: [f64; 4],
    shapes: Vec<PShape>,
}

fn to_f64_colour(c: &[f32; 4], channels: u8) -> [f64; 4] {
    let mut out = [0.0; 4];
    for (o, v) in out.iter_mut().zip(c).take(usize::from(channels)) {
        *o = f64::from(*v);
    }
    out
}

impl Prepared {
    fn new(tex: &VectorTexture) -> Result<Self> {
        tex.validate()?;
        let channels = tex.channels;
        let alpha = matches!(channels, 2 | 4).then(|| usize::from(channels) - 1);
        let mut shapes = Vec::new();
        for (src, shape) in tex.shapes.iter().enumerate() {
            let colour = to_f64_colour(&shape.colour, channels);
            // A fully transparent premultiplied colour (all zero) leaves
            // everything under it unchanged: drop it.
            if alpha.is_some() && colour.iter().all(|v| *v == 0.0) {
                continue;
            }
            let mut edges = Vec::new();
            for contour in &shape.contours {
                let n = contour.len();
                if n < 2 {
                    continue;
                }
                for i in 0..n {
                    let (a, b) = (contour[i], contour[(i + 1) % n]);
                    if a != b {
                        edges.push(Seg { a, b });
                    }
                }
            }
            if edges.is_empty() {
                continue;
            }
            let opaque = alpha.is_none_or(|ai| colour[ai] >= 1.0);
            shapes.push(PShape {
                src,
                colour,
                opaque,
                rule: shape.fill_rule,
                edges,
            });
        }
        Ok(Prepared {
            channels,
            alpha,
            background: to_f64_colour(&tex.background, channels),
            shapes,
        })
    }

    /// `dst = src over dst` (premultiplied), or `dst = src` without alpha.
    #[inline]
    fn over(&self, dst: &mut [f64; 4], src: &[f64; 4]) {
        match self.alpha {
            None => *dst = *src,
            Some(ai) => {
                let k = 1.0 - src[ai];
                for (d, s) in dst.iter_mut().zip(src) {
                    *d = s + k * *d;
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------
// Splitting and classifying edge pieces against a node
// ---------------------------------------------------------------------------

/// A piece of a winding-number border: value `w` for `t in [lo, hi)`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Span {
    lo: f64,
    hi: f64,
    w: i32,
}

/// Sum of the spans holding `y` (half-open, like the ray-crossing rule, so
/// the result is the exact winding contribution at height `y`).
#[inline]
fn span_value(spans: &[Span], y: f64) -> i32 {
    spans
        .iter()
        .filter(|s| s.lo <= y && y < s.hi)
        .map(|s| s.w)
        .sum()
}

/// Cut a piece where it crosses the lines `s = xs[i]` and `t = ys[i]`
/// (strictly inside the piece). Cut points are computed from the piece's
/// endpoints taken in a canonical order (lexicographically smaller first), so
/// the same segment gives bit-identical cut points whatever its direction and
/// whichever node asks; the cut coordinate is set exactly to the line.
/// Returns the sub-pieces in the piece's direction.
fn split_seg(seg: &Seg, xs: &[f64], ys: &[f64], out: &mut [Seg; 5]) -> usize {
    let forward = (seg.a[0], seg.a[1]) <= (seg.b[0], seg.b[1]);
    let (p, q) = if forward {
        (seg.a, seg.b)
    } else {
        (seg.b, seg.a)
    };
    let mut cuts: [(f64, [f64; 2]); 4] = [(0.0, [0.0; 2]); 4];
    let mut n = 0;
    let (xlo, xhi) = (p[0].min(q[0]), p[0].max(q[0]));
    let (ylo, yhi) = (p[1].min(q[1]), p[1].max(q[1]));
    for &x in xs {
        if xlo < x && x < xhi && n < 4 {
            let t = (x - p[0]) / (q[0] - p[0]);
            cuts[n] = (t, [x, (p[1] + t * (q[1] - p[1])).clamp(ylo, yhi)]);
            n += 1;
        }
    }
    for &y in ys {
        if ylo < y && y < yhi && n < 4 {
            let t = (y - p[1]) / (q[1] - p[1]);
            cuts[n] = (t, [(p[0] + t * (q[0] - p[0])).clamp(xlo, xhi), y]);
            n += 1;
        }
    }
    let cuts = &mut cuts[..n];
    cuts.sort_by(|u, v| u.0.total_cmp(&v.0));
    let mut pts = [[0.0; 2]; 6];
    pts[0] = p;
    for (i, c) in cuts.iter().enumerate() {
        pts[i + 1] = c.1;
    }
    pts[n + 1] = q;
    let pts = &mut pts[..n + 2];
    if !forward {
        pts.reverse();
    }
    let mut count = 0;
    for w in pts.windows(2) {
        if w[0] != w[1] {
            out[count] = Seg { a: w[0], b: w[1] };
            count += 1;
        }
    }
    count
}

/// Where a piece that crosses none of the node's lines belongs.
enum Class {
    /// Crosses the node's open interior.
    Interior,
    /// Left of the node, within its rows: part of the left border.
    Border,
    /// Above, below or right of the node, or horizontal on its border: no
    /// effect on the node's interior.
    Drop,
}

#[inline]
fn classify(s: &Seg, r: &Rect) -> Class {
    let ym = 0.5 * (s.a[1] + s.b[1]);
    if !(ym > r.y0 && ym < r.y1) {
        return Class::Drop;
    }
    let xm = 0.5 * (s.a[0] + s.b[0]);
    if xm >= r.x1 {
        Class::Drop
    } else if xm <= r.x0 {
        if s.horizontal() {
            Class::Drop
        } else {
            Class::Border
        }
    } else {
        Class::Interior
    }
}

#[inline]
fn clamp_pt(p: [f64; 2], r: &Rect) -> [f64; 2] {
    [p[0].clamp(r.x0, r.x1), p[1].clamp(r.y0, r.y1)]
}

/// Canonical border from spans that may overlap and cancel: sorted,
/// disjoint, non-zero, neighbours of equal value merged.
fn merge_spans(input: &[Span], events: &mut Vec<(f64, i32)>, out: &mut Vec<Span>) {
    events.clear();
    for s in input {
        if s.lo < s.hi && s.w != 0 {
            events.push((s.lo, s.w));
            events.push((s.hi, -s.w));
        }
    }
    events.sort_by(|u, v| u.0.total_cmp(&v.0));
    let start = out.len();
    let mut acc = 0;
    let mut i = 0;
    while i < events.len() {
        let y = events[i].0;
        while i < events.len() && events[i].0 == y {
            acc += events[i].1;
            i += 1;
        }
        if i == events.len() || acc == 0 {
            continue;
        }
        let next = events[i].0;
        let n = out.len();
        if n > start && out[n - 1].hi == y && out[n - 1].w == acc {
            out[n - 1].hi = next;
        } else {
            out.push(Span {
                lo: y,
                hi: next,
                w: acc,
            });
        }
    }
}

// ---------------------------------------------------------------------------
// The builder
// ---------------------------------------------------------------------------

/// What a node's layers are made of.
#[derive(Clone, Copy, Debug)]
enum Kind {
    /// A shape whose edges cross the node: index into `Prepared::shapes`.
    Edge(usize),
    /// Shapes covering the whole node, already composited together.
    Const { colour: [f64; 4], opaque: bool },
}

/// One layer of a node: its pieces `segs.0..segs.1` and left border
/// `spans.0..spans.1` in the builder's arenas (unused for `Const`).
#[derive(Clone, Copy, Debug)]
struct Layer {
    kind: Kind,
    segs: (usize, usize),
    spans: (usize, usize),
}

/// A node's content: background (everything constant below the first edge
/// layer) and layers `l0..l1` in painter's order.
#[derive(Clone, Copy, Debug)]
struct Ctx {
    bg: [f64; 4],
    l0: usize,
    l1: usize,
}

/// A built node: the stored node, its exact mean, and its colour if it is a
/// uniform leaf.
struct Built {
    node: Node,
    mean: [f64; 4],
    uniform: Option<[f64; 4]>,
}

/// Nodes with at most this many pieces that no cheap witness proves mixed
/// get an exact sweep to decide whether they are uniform; bigger ones are
/// subdivided (and collapse again if all four children are equal uniform
/// leaves).
const SWEEP_MAX: usize = 64;
/// Pieces tried as witnesses of a visible edge per node.
const WITNESS_TRIES: usize = 4;
/// Longest single chain the fast leaf path accepts.
const CHAIN_MAX: usize = 8;
/// Leaves between progress reports.
const REPORT_EVERY: u64 = 1 << 14;

struct Builder<'a, 'p> {
    prep: &'a Prepared,
    depth: u8,
    segs: Vec<Seg>,
    spans: Vec<Span>,
    layers: Vec<Layer>,
    out: NodeArray,
    // scratch, reused
    proj: Vec<Span>,
    events: Vec<(f64, i32)>,
    wind: Vec<i32>,
    /// (piece, layer position, input order)
    sweep_items: Vec<(Seg, usize, usize)>,
    /// indices into `sweep_items` whose `t` range is open
    sweep_open: Vec<usize>,
    sweep_ys: Vec<f64>,
    sweep_active: Vec<(f64, f64, f64, usize, i32)>,
    done_area: f64,
    leaves: u64,
    progress: Option<Progress<'p>>,
}

/// Build the exact classification-square tree of a vector texture over a
/// `2^depth x 2^depth` grid (`depth` in `1..=`[`MAX_DEPTH`]).
///
/// `progress` receives the fraction of the unit square finished, in `[0, 1]`;
/// returning `false` cancels with [`Error::Cancelled`]. Invalid input gives
/// [`Error::InvalidArgument`] (channels, depth) or [`Error::InvalidShapes`]
/// (colours, coordinates); a tree over `u32` node indices fails with
/// [`Error::InvalidArgument`].
pub fn build_vector_tree(
    tex: &VectorTexture,
    depth: u8,
    progress: Option<Progress<'_>>,
) -> Result<Tree> {
    if !(1..=MAX_DEPTH).contains(&depth) {
        return Err(Error::InvalidArgument(format!(
            "vector depth must be 1 to {MAX_DEPTH}, got {depth}"
        )));
    }
    let prep = Prepared::new(tex)?;
    let mut b = Builder {
        prep: &prep,
        depth,
        segs: Vec::new(),
        spans: Vec::new(),
        layers: Vec::new(),
        out: {
            let mut out = NodeArray::new(prep.channels);
            out.push(Node {
                mean: [0.0; 4],
                first_child: Node::LEAF,
            });
            out
        },
        proj: Vec::new(),
        events: Vec::new(),
        wind: Vec::new(),
        sweep_items: Vec::new(),
        sweep_open: Vec::new(),
        sweep_ys: Vec::new(),
        sweep_active: Vec::new(),
        done_area: 0.0,
        leaves: 0,
        progress,
    };
    let unit = Rect {
        x0: 0.0,
        y0: 0.0,
        x1: 1.0,
        y1: 1.0,
    };
    let ctx = b.root_ctx(&unit);
    let root = b.build(0, unit, ctx)?;
    b.out.set(0, root.node);
    if let Some(p) = b.progress.as_deref_mut()
        && !p(1.0)
    {
        return Err(Error::Cancelled);
    }
    let side = 1u32 << depth;
    // No prefix tables by default: they would grow with the grid, not with
    // the outlines, and uniform leaves make the descent the faster path on
    // vector trees anyway (`Texture::with_prefix_tables` adds them).
    Tree::from_array(side, side, b.out, Source::Vector)
}

impl Builder<'_, '_> {
    /// The root's layers: every shape's edges clipped to the unit square.
    fn root_ctx(&mut self, unit: &Rect) -> Ctx {
        let l0 = self.layers.len();
        for si in 0..self.prep.shapes.len() {
            let s0 = self.segs.len();
            self.segs.extend_from_slice(&self.prep.shapes[si].edges);
            let s1 = self.segs.len();
            self.derive_layer(l0, si, (s0, s1), (0, 0), unit, &[0.0, 1.0], &[0.0, 1.0]);
        }
        let mut bg = self.prep.background;
        self.prune(l0, &mut bg);
        Ctx {
            bg,
            l0,
            l1: self.layers.len(),
        }
    }

    /// Push the layer of shape `si` over rectangle `r` made from the pieces
    /// `src` (which cross none of `r`'s lines except `xs`, `ys`) and the
    /// parent border `pspans`: an edge layer if pieces cross `r`, a constant
    /// layer if the shape covers `r`, nothing if it misses it.
    #[allow(clippy::too_many_arguments)]
    fn derive_layer(
        &mut self,
        l0: usize,
        si: usize,
        src: (usize, usize),
        pspans: (usize, usize),
        r: &Rect,
        xs: &[f64],
        ys: &[f64],
    ) {
        let s0 = self.segs.len();
        let mut proj = std::mem::take(&mut self.proj);
        proj.clear();
        let mut sub = [Seg {
            a: [0.0; 2],
            b: [0.0; 2],
        }; 5];
        for i in src.0..src.1 {
            let seg = self.segs[i];
            let (ylo, yhi) = (seg.ylo(), seg.yhi());
            let (xlo, xhi) = (seg.a[0].min(seg.b[0]), seg.a[0].max(seg.b[0]));
            if yhi <= r.y0 || ylo >= r.y1 || xlo >= r.x1 {
                continue;
            }
            if xhi <= r.x0 {
                // Wholly left of the node: only its projection matters.
                if ylo < yhi {
                    proj.push(Span {
                        lo: ylo.max(r.y0),
                        hi: yhi.min(r.y1),
                        w: seg.dir(),
                    });
                }
                continue;
            }
            let n = if xlo >= r.x0 && xhi <= r.x1 && ylo >= r.y0 && yhi <= r.y1 {
                sub[0] = seg;
                1
            } else {
                split_seg(&seg, xs, ys, &mut sub)
            };
            for s in &sub[..n] {
                match classify(s, r) {
                    Class::Drop => {}
                    Class::Border => proj.push(Span {
                        lo: s.ylo().max(r.y0),
                        hi: s.yhi().min(r.y1),
                        w: s.dir(),
                    }),
                    Class::Interior => {
                        let c = Seg {
                            a: clamp_pt(s.a, r),
                            b: clamp_pt(s.b, r),
                        };
                        if c.a != c.b {
                            self.segs.push(c);
                        }
                    }
                }
            }
        }
        // The node's border: the parent's restricted to the node's rows, plus
        // the projections of the pieces left of the node.
        for j in pspans.0..pspans.1 {
            let s = self.spans[j];
            let (lo, hi) = (s.lo.max(r.y0), s.hi.min(r.y1));
            if lo < hi {
                proj.push(Span { lo, hi, w: s.w });
            }
        }
        let sp0 = self.spans.len();
        merge_spans(&proj, &mut self.events, &mut self.spans);
        self.proj = proj;
        let s1 = self.segs.len();
        if s1 > s0 {
            self.layers.push(Layer {
                kind: Kind::Edge(si),
                segs: (s0, s1),
                spans: (sp0, self.spans.len()),
            });
            return;
        }
        // No piece crosses the node: the winding number is the border's,
        // constant over the node's rows.
        let w = span_value(&self.spans[sp0..], 0.5 * (r.y0 + r.y1));
        self.spans.truncate(sp0);
        let shape = &self.prep.shapes[si];
        if shape.rule.fills(w) {
            self.push_const(l0, shape.colour, shape.opaque);
        }
    }

    /// Push a constant layer onto the node whose layers start at `l0`,
    /// merging it with a constant layer of that node right below ("over" is
    /// associative).
    fn push_const(&mut self, l0: usize, colour: [f64; 4], opaque: bool) {
        if self.layers.len() > l0
            && let Some(last) = self.layers.last_mut()
            && let Kind::Const {
                colour: below,
                opaque: below_opaque,
            } = last.kind
        {
            let mut merged = below;
            self.prep.over(&mut merged, &colour);
            last.kind = Kind::Const {
                colour: merged,
                opaque: opaque || below_opaque,
            };
            return;
        }
        self.layers.push(Layer {
            kind: Kind::Const { colour, opaque },
            segs: (0, 0),
            spans: (0, 0),
        });
    }

    /// Drop the layers hidden under the topmost opaque constant layer, then
    /// fold the constant layers at the bottom into the background.
    fn prune(&mut self, l0: usize, bg: &mut [f64; 4]) {
        if let Some(j) = (l0..self.layers.len())
            .rev()
            .find(|&i| matches!(self.layers[i].kind, Kind::Const { opaque: true, .. }))
        {
            if let Kind::Const { colour, .. } = self.layers[j].kind {
                *bg = colour;
            }
            self.layers.drain(l0..=j);
        }
        while l0 < self.layers.len() {
            let Kind::Const { colour, .. } = self.layers[l0].kind else {
                break;
            };
            self.prep.over(bg, &colour);
            self.layers.remove(l0);
        }
    }

    /// The composite at a point given which edge layers cover it
    /// (`filled(position in l0..l1)`).
    fn composite(&self, ctx: &Ctx, mut filled: impl FnMut(usize) -> bool) -> [f64; 4] {
        let mut c = ctx.bg;
        for (pos, layer) in self.layers[ctx.l0..ctx.l1].iter().enumerate() {
            match layer.kind {
                Kind::Const { colour, .. } => self.prep.over(&mut c, &colour),
                Kind::Edge(si) => {
                    if filled(pos) {
                        self.prep.over(&mut c, &self.prep.shapes[si].colour);
                    }
                }
            }
        }
        c
    }

    fn pieces(&self, ctx: &Ctx) -> usize {
        self.layers[ctx.l0..ctx.l1]
            .iter()
            .map(|l| l.segs.1 - l.segs.0)
            .sum()
    }

    fn leaf_done(&mut self, level: u8) -> Result<()> {
        self.done_area += 0.25f64.powi(i32::from(level));
        self.leaves += 1;
        if self.leaves.is_multiple_of(REPORT_EVERY)
            && let Some(p) = self.progress.as_deref_mut()
            && !p(self.done_area.min(1.0))
        {
            return Err(Error::Cancelled);
        }
        Ok(())
    }

    fn leaf(&mut self, level: u8, mean: [f64; 4], uniform: bool) -> Result<Built> {
        self.leaf_done(level)?;
        let node = Node {
            mean: mean.map(|v| v as f32),
            first_child: Node::LEAF,
        };
        Ok(Built {
            node,
            mean,
            uniform: uniform.then_some(mean),
        })
    }

    fn build(&mut self, level: u8, r: Rect, ctx: Ctx) -> Result<Built> {
        if ctx.l0 == ctx.l1 {
            return self.leaf(level, ctx.bg, true);
        }
        let mixed = self.witness(&ctx);
        if level == self.depth {
            if mixed {
                let mean = self.leaf_mean(&r, &ctx);
                return self.leaf(level, mean, false);
            }
            let (mean, uniform) = self.sweep(&r, &ctx);
            return match uniform {
                Some(c) => self.leaf(level, c, true),
                None => self.leaf(level, mean, false),
            };
        }
        if !mixed
            && self.pieces(&ctx) <= SWEEP_MAX
            && let (_, Some(c)) = self.sweep(&r, &ctx)
        {
            return self.leaf(level, c, true);
        }

        // Mixed: four children, stored as a block after everything so far.
        let base = self.out.len();
        if base + 4 > u32::MAX as usize {
            return Err(Error::InvalidArgument(
                "vector tree exceeds 2^32 nodes; use a smaller depth".into(),
            ));
        }
        for _ in 0..4 {
            self.out.push(Node {
                mean: [0.0; 4],
                first_child: Node::LEAF,
            });
        }
        let marks = (self.segs.len(), self.spans.len(), self.layers.len());
        let (mx, my) = (0.5 * (r.x0 + r.x1), 0.5 * (r.y0 + r.y1));
        let mut sum = [0.0f64; 4];
        let mut uniform: [Option<[f64; 4]>; 4] = [None; 4];
        for (k, u) in uniform.iter_mut().enumerate() {
            let cr = Rect {
                x0: if k & 1 == 0 { r.x0 } else { mx },
                x1: if k & 1 == 0 { mx } else { r.x1 },
                y0: if k & 2 == 0 { r.y0 } else { my },
                y1: if k & 2 == 0 { my } else { r.y1 },
            };
            let cctx = self.child_ctx(&ctx, &cr, mx, my);
            let child = self.build(level + 1, cr, cctx)?;
            self.segs.truncate(marks.0);
            self.spans.truncate(marks.1);
            self.layers.truncate(marks.2);
            self.out.set(base + k, child.node);
            for (s, m) in sum.iter_mut().zip(child.mean) {
                *s += 0.25 * m;
            }
            *u = child.uniform;
        }
        if let Some(c) = uniform[0]
            && uniform[1..].iter().all(|u| *u == Some(c))
        {
            // Four equal uniform leaves (edges that turned out invisible):
            // one uniform leaf. Leaves appended nothing beyond their block.
            self.out.truncate(base);
            return Ok(Built {
                node: Node {
                    mean: c.map(|v| v as f32),
                    first_child: Node::LEAF,
                },
                mean: c,
                uniform: Some(c),
            });
        }
        Ok(Built {
            node: Node {
                mean: sum.map(|v| v as f32),
                first_child: base as u32,
            },
            mean: sum,
            uniform: None,
        })
    }

    fn child_ctx(&mut self, ctx: &Ctx, cr: &Rect, mx: f64, my: f64) -> Ctx {
        let l0 = self.layers.len();
        for li in ctx.l0..ctx.l1 {
            let layer = self.layers[li];
            match layer.kind {
                Kind::Const { colour, opaque } => self.push_const(l0, colour, opaque),
                Kind::Edge(si) => {
                    self.derive_layer(l0, si, layer.segs, layer.spans, cr, &[mx], &[my])
                }
            }
        }
        let mut bg = ctx.bg;
        self.prune(l0, &mut bg);
        Ctx {
            bg,
            l0,
            l1: self.layers.len(),
        }
    }

    /// Winding numbers of every edge layer at the point just left of
    /// `(x, y)`, leaving out piece `skip`; `None` if a piece passes through
    /// `(x, y)` or runs along the ray there (the point is then ambiguous).
    fn windings_left_of(&mut self, ctx: &Ctx, x: f64, y: f64, skip: usize) -> Option<()> {
        self.wind.clear();
        for li in ctx.l0..ctx.l1 {
            let layer = self.layers[li];
            let mut w = span_value(&self.spans[layer.spans.0..layer.spans.1], y);
            for fi in layer.segs.0..layer.segs.1 {
                if fi == skip {
                    continue;
                }
                let f = self.segs[fi];
                if f.horizontal() {
                    if f.a[1] == y && f.a[0].min(f.b[0]) <= x && x <= f.a[0].max(f.b[0]) {
                        return None;
                    }
                    continue;
                }
                if f.ylo() <= y && y < f.yhi() {
                    let xf = f.x_at(y);
                    if xf < x {
                        w += f.dir();
                    } else if xf == x {
                        return None;
                    }
                }
            }
            self.wind.push(w);
        }
        Some(())
    }

    /// A cheap proof that the node is mixed: a piece whose two sides (at its
    /// midpoint) composite to different colours. `false` means "not proven".
    fn witness(&mut self, ctx: &Ctx) -> bool {
        let mut tries = 0;
        for li in (ctx.l0..ctx.l1).rev() {
            let layer = self.layers[li];
            if !matches!(layer.kind, Kind::Edge(_)) {
                continue;
            }
            let (s0, s1) = layer.segs;
            let mut cands = [s0, s0 + (s1 - s0) / 2, s1 - 1];
            cands.sort_unstable();
            for (ci, &e) in cands.iter().enumerate() {
                if ci > 0 && cands[ci - 1] == e {
                    continue;
                }
                let seg = self.segs[e];
                if seg.horizontal() {
                    continue;
                }
                if tries == WITNESS_TRIES {
                    return false;
                }
                tries += 1;
                let m = [0.5 * (seg.a[0] + seg.b[0]), 0.5 * (seg.a[1] + seg.b[1])];
                if self.windings_left_of(ctx, m[0], m[1], e).is_none() {
                    continue;
                }
                let wind = std::mem::take(&mut self.wind);
                let pos = li - ctx.l0;
                let left = self.composite(ctx, |p| self.layer_fills(ctx, p, wind[p]));
                let right = self.composite(ctx, |p| {
                    let w = if p == pos {
                        wind[p] + seg.dir()
                    } else {
                        wind[p]
                    };
                    self.layer_fills(ctx, p, w)
                });
                self.wind = wind;
                if left != right {
                    return true;
                }
            }
        }
        false
    }

    #[inline]
    fn layer_fills(&self, ctx: &Ctx, pos: usize, w: i32) -> bool {
        match self.layers[ctx.l0 + pos].kind {
            Kind::Edge(si) => self.prep.shapes[si].rule.fills(w),
            Kind::Const { .. } => true,
        }
    }

    /// Exact mean over a full-depth cell known to be mixed.
    fn leaf_mean(&mut self, r: &Rect, ctx: &Ctx) -> [f64; 4] {
        let mut edge = None;
        let mut count = 0;
        for (pos, l) in self.layers[ctx.l0..ctx.l1].iter().enumerate() {
            if matches!(l.kind, Kind::Edge(_)) {
                edge = Some(pos);
                count += 1;
            }
        }
        if count == 1
            && let Some(pos) = edge
            && let Some(f) = self.chain_coverage(r, &self.layers[ctx.l0 + pos])
        {
            let without = self.composite(ctx, |_| false);
            let with = self.composite(ctx, |_| true);
            let mut mean = [0.0; 4];
            for i in 0..4 {
                mean[i] = without[i] + f * (with[i] - without[i]);
            }
            return mean;
        }
        self.sweep(r, ctx).0
    }

    /// Fraction of `r` one layer covers, when its pieces form one simple
    /// chain (an arc from border to border, or a closed loop). Such a chain
    /// cuts the cell into regions of just two winding numbers `k` and `k+1`,
    /// so the exact winding integral `I = k A + A_{k+1}` gives both `k` and
    /// the area `A_{k+1}`. (Where `I/A` is an integer up to rounding the two
    /// readings differ only by a sliver of rounding size.)
    fn chain_coverage(&self, r: &Rect, layer: &Layer) -> Option<f64> {
        let Kind::Edge(si) = layer.kind else {
            return None;
        };
        let segs = &self.segs[layer.segs.0..layer.segs.1];
        let n = segs.len();
        if n == 0 || n > CHAIN_MAX {
            return None;
        }
        let breaks = (0..n).filter(|&i| segs[i].b != segs[(i + 1) % n].a).count();
        if breaks > 1 {
            return None;
        }
        if n >= 3 {
            for i in 0..n {
                for j in i + 2..n {
                    let adjacent = i == 0 && j == n - 1 && breaks == 0;
                    if !adjacent && segments_meet(&segs[i], &segs[j]) {
                        return None;
                    }
                }
            }
        }
        // I = integral of the winding number over the cell: each piece
        // contributes the signed trapezoid between it and the right side,
        // each border span a full-width band.
        let mut integral = 0.0;
        for s in segs {
            integral += (s.a[1] - s.b[1]) * (r.x1 - 0.5 * (s.a[0] + s.b[0]));
        }
        for s in &self.spans[layer.spans.0..layer.spans.1] {
            integral += f64::from(s.w) * (s.hi - s.lo) * (r.x1 - r.x0);
        }
        let q = integral / r.area();
        if !q.is_finite() || q.abs() > 1.0e6 {
            return None;
        }
        let k = q.floor();
        let frac = q - k;
        let rule = self.prep.shapes[si].rule;
        let k = k as i32;
        let f = |w: i32| if rule.fills(w) { 1.0 } else { 0.0 };
        Some(f(k) * (1.0 - frac) + f(k + 1) * frac)
    }

    /// Exact integral of the composite over `r` by a trapezoid sweep: cut
    /// `r` into horizontal slabs at every endpoint, border break and
    /// crossing, so that inside a slab the pieces are straight, ordered and
    /// disjoint; between consecutive pieces the fill state of every layer is
    /// constant. Returns the mean colour and, if every region of positive
    /// area has the same colour, that colour.
    fn sweep(&mut self, r: &Rect, ctx: &Ctx) -> ([f64; 4], Option<[f64; 4]>) {
        let mut items = std::mem::take(&mut self.sweep_items);
        let mut ys = std::mem::take(&mut self.sweep_ys);
        let mut active = std::mem::take(&mut self.sweep_active);
        let mut wind = std::mem::take(&mut self.wind);
        let mut open = std::mem::take(&mut self.sweep_open);
        items.clear();
        ys.clear();
        ys.extend([r.y0, r.y1]);
        for (pos, layer) in self.layers[ctx.l0..ctx.l1].iter().enumerate() {
            for s in &self.segs[layer.segs.0..layer.segs.1] {
                if !s.horizontal() {
                    items.push((*s, pos, items.len()));
                    ys.extend([s.ylo(), s.yhi()]);
                }
            }
            for sp in &self.spans[layer.spans.0..layer.spans.1] {
                ys.extend([sp.lo, sp.hi]);
            }
        }
        // Pieces in order of `ylo` (ties in input order): a crossing needs
        // overlapping `t` ranges, so each piece is tested only against the
        // earlier ones still open at its `ylo`. A chain of short pieces
        // (a flattened curve through the cell) costs O(n), not the O(n^2)
        // of all pairs: 7.9 s on fuzzing's `slow-huge-circle-8s`, whose
        // finest cells hold thousands of a circle's chords. Each pair is
        // tested in input order, so the crossings are the same as all pairs'.
        items.sort_by(|u, v| u.0.ylo().total_cmp(&v.0.ylo()).then(u.2.cmp(&v.2)));
        open.clear();
        for i in 0..items.len() {
            let ylo = items[i].0.ylo();
            open.retain(|&j| items[j].0.yhi() > ylo);
            for &j in open.iter() {
                let (p, q) = if items[j].2 < items[i].2 {
                    (j, i)
                } else {
                    (i, j)
                };
                if let Some(y) = crossing_y(&items[p].0, &items[q].0) {
                    ys.push(y);
                }
            }
            open.push(i);
        }
        for y in ys.iter_mut() {
            *y = y.clamp(r.y0, r.y1);
        }
        ys.sort_by(f64::total_cmp);
        ys.dedup();

        let mut acc = [0.0f64; 4];
        let mut first: Option<[f64; 4]> = None;
        let mut uniform = true;
        open.clear();
        let mut next = 0;
        for k in 0..ys.len().saturating_sub(1) {
            let (ya, yb) = (ys[k], ys[k + 1]);
            let h = yb - ya;
            if h <= 0.0 {
                continue;
            }
            let ym = 0.5 * (ya + yb);
            // the pieces with ylo < ym < yhi: `ym` only grows, so pieces
            // enter in `ylo` order and leave once `yhi <= ym`
            while next < items.len() && items[next].0.ylo() < ym {
                open.push(next);
                next += 1;
            }
            open.retain(|&j| items[j].0.yhi() > ym);
            active.clear();
            for &j in open.iter() {
                let (s, pos, _) = &items[j];
                active.push((s.x_at(ym), s.x_at(ya), s.x_at(yb), *pos, s.dir()));
            }
            active.sort_by(|u, v| {
                u.0.total_cmp(&v.0)
                    .then((u.1 + u.2).total_cmp(&(v.1 + v.2)))
            });
            wind.clear();
            for layer in &self.layers[ctx.l0..ctx.l1] {
                wind.push(span_value(&self.spans[layer.spans.0..layer.spans.1], ym));
            }
            let (mut pa, mut pb) = (r.x0, r.x0);
            for i in 0..=active.len() {
                let (xa, xb) = if i < active.len() {
                    (active[i].1, active[i].2)
                } else {
                    (r.x1, r.x1)
                };
                let area = 0.5 * h * ((xa - pa) + (xb - pb));
                let colour = self.composite(ctx, |p| self.layer_fills(ctx, p, wind[p]));
                for (a, c) in acc.iter_mut().zip(colour) {
                    *a += area * c;
                }
                if area > 0.0 {
                    match first {
                        None => first = Some(colour),
                        Some(f) => uniform &= f == colour,
                    }
                }
                if i < active.len() {
                    wind[active[i].3] += active[i].4;
                    (pa, pb) = (xa, xb);
                }
            }
        }
        self.sweep_items = items;
        self.sweep_ys = ys;
        self.sweep_active = active;
        self.sweep_open = open;
        self.wind = wind;
        let a = r.area();
        (acc.map(|v| v / a), if uniform { first } else { None })
    }
}

/// `t` of the proper crossing of two pieces strictly inside both, if any.
fn crossing_y(p: &Seg, q: &Seg) -> Option<f64> {
    if p.yhi() <= q.ylo() || q.yhi() <= p.ylo() {
        return None;
    }
    if p.a[0].max(p.b[0]) < q.a[0].min(q.b[0]) || q.a[0].max(q.b[0]) < p.a[0].min(p.b[0]) {
        return None;
    }
    let d1 = [p.b[0] - p.a[0], p.b[1] - p.a[1]];
    let d2 = [q.b[0] - q.a[0], q.b[1] - q.a[1]];
    let den = d1[0] * d2[1] - d1[1] * d2[0];
    if den == 0.0 {
        return None;
    }
    let w = [q.a[0] - p.a[0], q.a[1] - p.a[1]];
    let t = (w[0] * d2[1] - w[1] * d2[0]) / den;
    let u = (w[0] * d1[1] - w[1] * d1[0]) / den;
    (t > 0.0 && t < 1.0 && u > 0.0 && u < 1.0).then(|| p.a[1] + t * d1[1])
}

#[inline]
fn orient(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// Whether two closed segments share any point (touching counts).
fn segments_meet(p: &Seg, q: &Seg) -> bool {
    let (o1, o2) = (orient(p.a, p.b, q.a), orient(p.a, p.b, q.b));
    let (o3, o4) = (orient(q.a, q.b, p.a), orient(q.a, q.b, p.b));
    if ((o1 > 0.0 && o2 < 0.0) || (o1 < 0.0 && o2 > 0.0))
        && ((o3 > 0.0 && o4 < 0.0) || (o3 < 0.0 && o4 > 0.0))
    {
        return true;
    }
    let on = |a: [f64; 2], b: [f64; 2], c: [f64; 2], o: f64| {
        o == 0.0
            && c[0] >= a[0].min(b[0])
            && c[0] <= a[0].max(b[0])
            && c[1] >= a[1].min(b[1])
            && c[1] <= a[1].max(b[1])
    };
    on(p.a, p.b, q.a, o1) || on(p.a, p.b, q.b, o2) || on(q.a, q.b, p.a, o3) || on(q.a, q.b, p.b, o4)
}

// ---------------------------------------------------------------------------
// The yardstick: exact integrals by polygon booleans
// ---------------------------------------------------------------------------

type Shapes = Vec<Vec<Vec<[f64; 2]>>>;

fn shapes_area(shapes: &Shapes) -> f64 {
    shapes
        .iter()
        .map(|shape| {
            shape
                .iter()
                .map(|c| crate::polygon::signed_area(c))
                .sum::<f64>()
                .abs()
        })
        .sum()
}

fn shapes_bounds(shapes: &Shapes) -> Rect {
    let mut r = Rect {
        x0: f64::INFINITY,
        y0: f64::INFINITY,
        x1: f64::NEG_INFINITY,
        y1: f64::NEG_INFINITY,
    };
    for p in shapes.iter().flatten().flatten() {
        r.x0 = r.x0.min(p[0]);
        r.y0 = r.y0.min(p[1]);
        r.x1 = r.x1.max(p[0]);
        r.y1 = r.y1.max(p[1]);
    }
    r
}

fn disjoint(a: &Rect, b: &Rect) -> bool {
    a.x1 < b.x0 || b.x1 < a.x0 || a.y1 < b.y0 || b.y1 < a.y0
}

/// The exact integral of the composited texture over a polygon, and the
/// polygon's area: `(sum of colour x area, area)`, colour linear and
/// premultiplied, both in unit-texture area units (the whole tile has area 1).
///
/// The polygon is in unit-texture coordinates and should lie inside
/// `[0, 1]^2`; only its part inside the unit square counts (it is clipped to
/// it), and a self-intersecting polygon means its nonzero-filled region.
/// Computed by exact polygon booleans (`i_overlay` on its 64-bit integer
/// engine, so coordinates are snapped to a grid of `2^-62` of the polygon's
/// size): the polygon is cut by every shape in painter's order into regions
/// of one colour each, and the regions' areas are summed. No sampling, and
/// independent of the tree builder: the yardstick for both the tree and the
/// integrator. Cost grows with the number of shapes and edges involved; it
/// is meant for tests, not lookups.
///
/// An invalid texture or polygon (fewer than 3 points, non-finite or
/// out-of-range coordinates) gives `([0.0; 4], 0.0)`.
pub fn exact_integral(tex: &VectorTexture, polygon: &[[f64; 2]]) -> ([f64; 4], f64) {
    use i_overlay::core::fill_rule::FillRule as OFill;
    use i_overlay::core::overlay_rule::OverlayRule;
    use i_overlay::float::single::SingleFloatOverlay;

    let zero = ([0.0; 4], 0.0);
    if polygon.len() < 3
        || polygon
            .iter()
            .flatten()
            .any(|v| !v.is_finite() || v.abs() > MAX_COORD)
    {
        return zero;
    }
    let Ok(prep) = Prepared::new(tex) else {
        return zero;
    };
    let unit = vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
    let clip: Shapes =
        polygon
            .to_vec()
            .overlay_as::<i64>(&unit, OverlayRule::Intersect, OFill::NonZero);
    let area = shapes_area(&clip);
    if clip.is_empty() || area <= 0.0 {
        return zero;
    }
    let clip_box = shapes_bounds(&clip);
    let mut pieces: Vec<(Shapes, [f64; 4])> = vec![(clip.clone(), prep.background)];
    for shape in &prep.shapes {
        let src = &tex.shapes[shape.src];
        if src.bounds().is_none_or(|b| disjoint(&b, &clip_box)) {
            continue;
        }
        let rule = match shape.rule {
            FillRule::NonZero => OFill::NonZero,
            FillRule::EvenOdd => OFill::EvenOdd,
        };
        // The clip is a clean region (windings 0 and 1), so the shape's rule
        // can apply to both operands.
        let region: Shapes = src
            .contours
            .overlay_as::<i64>(&clip, OverlayRule::Intersect, rule);
        if region.is_empty() {
            continue;
        }
        let region_box = shapes_bounds(&region);
        let mut next = Vec::with_capacity(pieces.len() + 1);
        for (piece, colour) in pieces {
            if disjoint(&shapes_bounds(&piece), &region_box) {
                next.push((piece, colour));
                continue;
            }
            let inside: Shapes =
                piece.overlay_as::<i64>(&region, OverlayRule::Intersect, OFill::NonZero);
            let outside: Shapes =
                piece.overlay_as::<i64>(&region, OverlayRule::Difference, OFill::NonZero);
            if !outside.is_empty() {
                next.push((outside, colour));
            }
            if !inside.is_empty() {
                let mut c = colour;
                prep.over(&mut c, &shape.colour);
                next.push((inside, c));
            }
        }
        pieces = next;
    }
    let mut sum = [0.0; 4];
    for (piece, colour) in &pieces {
        let a = shapes_area(piece);
        for (s, c) in sum.iter_mut().zip(colour) {
            *s += a * c;
        }
    }
    (sum, area)
}

#[cfg(test)]
mod tests {
    use super::*;

    const UNIT: Rect = Rect {
        x0: 0.0,
        y0: 0.0,
        x1: 1.0,
        y1: 1.0,
    };

    #[test]
    fn split_points_are_canonical_and_exact() {
        let s = Seg {
            a: [0.1, 0.2],
            b: [0.9, 0.7],
        };
        let r = Seg { a: s.b, b: s.a };
        let mut o1 = [s; 5];
        let mut o2 = [s; 5];
        let n1 = split_seg(&s, &[0.5], &[0.5], &mut o1);
        let n2 = split_seg(&r, &[0.5], &[0.5], &mut o2);
        assert_eq!((n1, n2), (3, 3));
        // same points, opposite order
        for i in 0..3 {
            assert_eq!(o1[i].a, o2[2 - i].b);
            assert_eq!(o1[i].b, o2[2 - i].a);
        }
        assert_eq!(o1[0].a, s.a);
        assert_eq!(o1[2].b, s.b);
        assert!(o1.iter().take(3).any(|p| p.b[0] == 0.5));
        assert!(o1.iter().take(3).any(|p| p.b[1] == 0.5));
    }

    #[test]
    fn spans_cancel_and_merge() {
        let mut ev = Vec::new();
        let mut out = Vec::new();
        // up then down over the same range cancels; two adjacent +1 merge
        let input = [
            Span {
                lo: 0.0,
                hi: 0.5,
                w: 1,
            },
            Span {
                lo: 0.0,
                hi: 0.5,
                w: -1,
            },
            Span {
                lo: 0.1,
                hi: 0.2,
                w: 1,
            },
            Span {
                lo: 0.2,
                hi: 0.3,
                w: 1,
            },
        ];
        merge_spans(&input, &mut ev, &mut out);
        assert_eq!(
            out,
            vec![Span {
                lo: 0.1,
                hi: 0.3,
                w: 1
            }]
        );
        assert_eq!(span_value(&out, 0.1), 1);
        assert_eq!(span_value(&out, 0.3), 0);
    }

    #[test]
    fn classification_of_pieces() {
        let r = Rect {
            x0: 0.25,
            y0: 0.25,
            x1: 0.5,
            y1: 0.5,
        };
        let seg = |a: [f64; 2], b: [f64; 2]| Seg { a, b };
        assert!(matches!(
            classify(&seg([0.3, 0.3], [0.4, 0.4]), &r),
            Class::Interior
        ));
        assert!(matches!(
            classify(&seg([0.1, 0.3], [0.2, 0.4]), &r),
            Class::Border
        ));
        // vertical on the left side: border; on the right side: no effect
        assert!(matches!(
            classify(&seg([0.25, 0.3], [0.25, 0.4]), &r),
            Class::Border
        ));
        assert!(matches!(
            classify(&seg([0.5, 0.3], [0.5, 0.4]), &r),
            Class::Drop
        ));
        // horizontal on the top side, or left of the node: no effect
        assert!(matches!(
            classify(&seg([0.3, 0.25], [0.4, 0.25]), &r),
            Class::Drop
        ));
        assert!(matches!(
            classify(&seg([0.1, 0.3], [0.2, 0.3]), &r),
            Class::Drop
        ));
        assert!(matches!(
            classify(&seg([0.3, 0.6], [0.4, 0.7]), &r),
            Class::Drop
        ));
        let _ = UNIT;
    }

    #[test]
    fn chain_fast_path_matches_sweep() {
        // a triangle and an even-odd double square, cell by cell at depth 5,
        // both paths on every full-depth cell with one chain
        let tex = VectorTexture::new(1, [0.0; 4]).with_polygon(
            &[[0.13, 0.07], [0.91, 0.33], [0.41, 0.86]],
            [1.0, 0.0, 0.0, 0.0],
        );
        let prep = Prepared::new(&tex).unwrap();
        let mut b = Builder {
            prep: &prep,
            depth: 5,
            segs: Vec::new(),
            spans: Vec::new(),
            layers: Vec::new(),
            out: NodeArray::new(1),
            proj: Vec::new(),
            events: Vec::new(),
            wind: Vec::new(),
            sweep_items: Vec::new(),
            sweep_open: Vec::new(),
            sweep_ys: Vec::new(),
            sweep_active: Vec::new(),
            done_area: 0.0,
            leaves: 0,
            progress: None,
        };
        let root = b.root_ctx(&UNIT);
        let mut checked = 0;
        for j in 0..32 {
            for i in 0..32 {
                let h = 1.0 / 32.0;
                let r = Rect {
                    x0: i as f64 * h,
                    y0: j as f64 * h,
                    x1: (i + 1) as f64 * h,
                    y1: (j + 1) as f64 * h,
                };
                let marks = (b.segs.len(), b.spans.len(), b.layers.len());
                // derive straight from the root: split lines are the cell's
                let l0 = b.layers.len();
                let layer = b.layers[root.l0];
                let Kind::Edge(si) = layer.kind else { panic!() };
                b.derive_layer(
                    l0,
                    si,
                    layer.segs,
                    layer.spans,
                    &r,
                    &[r.x0, r.x1],
                    &[r.y0, r.y1],
                );
                let ctx = Ctx {
                    bg: root.bg,
                    l0,
                    l1: b.layers.len(),
                };
                if ctx.l1 > ctx.l0 && matches!(b.layers[l0].kind, Kind::Edge(_)) {
                    let sweep = b.sweep(&r, &ctx).0[0];
                    if let Some(f) = b.chain_coverage(&r, &b.layers[l0]) {
                        assert!((f - sweep).abs() < 1e-12, "cell {i},{j}: {f} vs {sweep}");
                        checked += 1;
                    }
                }
                b.segs.truncate(marks.0);
                b.spans.truncate(marks.1);
                b.layers.truncate(marks.2);
            }
        }
        assert!(checked > 40, "{checked}");
    }
}
